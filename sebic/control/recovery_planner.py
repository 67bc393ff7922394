"""Recovery planner: the lookahead told the push, planning a whole recovery at the push's onset.

The oracle (:class:`~sebic.control.lookahead.PushAwareLookahead`) samples candidates and predicts two
strides. Where it misses a recovery target, the miss may lie in that search or in the action bounds.
:class:`RecoveryPlanner` (registry name ``planner``) removes most of the search's limits. At the first
touchdown of a vanishing push it chooses the actions of the next ``N = target + hold - 1`` strides at
once, predicted under the push from the run's clock, so that touchdowns ``target`` to ``N`` lie on the
gait and ``tail`` more strides of the LQR stay there. It minimises, by bounded nonlinear least
squares (SciPy's ``least_squares``, trust-region reflective, in the LQR's action scales ``a``,
:func:`~sebic.optim.stride_feedback.action_scales`; forward-difference Jacobians from one batched
rollout of ``1 + 6N`` rows):

    sum_{k = target}^{N + tail} |(s_k - s*) / STATE_SCALE|^2 + weight * sum_{k < N} |(theta_k - theta*) / a|^2

with the action bounds as hard bounds; after a stride that is not ``ok`` every residual is
:data:`FAIL`. Starts (:attr:`PlanConfig.starts`): ``beam``, a beam search over the oracle's
candidates (each stride extends the ``beam`` best sequences by every candidate, scored by the
oracle's cost-to-go under the push), and the actions registry controllers (``open-loop``, ``mpc``,
...) take under the push; the start of least cost after the least squares wins. Then it replays the
plan, matching each touchdown to the planned one (:data:`MATCH_TOL`). A push that still acts where
a plan runs out (the robustness protocol's constant push, a pulse of 1e6 s) gets a new plan from
that touchdown: receding plans, ``N`` strides each. Under a disturbance with a ``constant`` term it
is the oracle; without a push, or after the push and its plan, it is the lookahead, bit for bit.

It is a measuring device, like the oracle: a plan that recovers within a target proves the target
reachable within the bounds by a stride controller that knows the push; one that misses is evidence,
not proof, that the bounds limit it (the least squares is local, from a few starts). Cost: one plan
per vanishing push (one per ``N`` strides under a lasting one), about ``beam * candidates * 2 * N``
strides for the beam and ``(1 + 6N) * (N + tail)`` per least-squares iteration (minutes on one core).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from scipy.optimize import least_squares

from sebic.control.controllers import _states
from sebic.control.lookahead import PushAwareLookahead, _acting_after
from sebic.control.registry import resolve
from sebic.model import STATE_SCALE, HipDisturbance
from sebic.model import validation as check
from sebic.optim import Gait
from sebic.optim.stride_feedback import action_scales

#: Residual of every touchdown after a stride that did not end ok (STATE_SCALE units).
FAIL = 10.0
#: A touchdown is a plan's when its clock is within 1e-6 s and its state within this (STATE_SCALE units).
MATCH_TOL = 1e-9


@dataclass(frozen=True)
class PlanConfig:
    """A plan's numbers (module docstring): on the gait from touchdown ``target`` (>= 1) for ``hold``
    (>= 1) touchdowns, then ``tail`` (>= 0) LQR strides; action ``weight`` (>= 0); at most
    ``max_evaluations`` (>= 1) least-squares rollouts per start; finite-difference ``step`` (> 0,
    action scales); ``beam`` (>= 1) sequences kept per stride by the beam search; ``starts``: ``beam``
    and registry controller names."""

    target: int = 7
    hold: int = 3
    tail: int = 3
    weight: float = 1e-3
    max_evaluations: int = 40
    step: float = 1e-5
    beam: int = 32
    starts: tuple[str, ...] = ("beam", "open-loop", "mpc")

    def __post_init__(self) -> None:
        owner = "PlanConfig"
        for name, least in (("target", 1), ("hold", 1), ("tail", 0), ("max_evaluations", 1), ("beam", 1)):
            check.integer(owner, name, getattr(self, name), least)
        object.__setattr__(self, "weight", check.non_negative(owner, "weight", self.weight))
        object.__setattr__(self, "step", check.positive(owner, "step", self.step))
        if isinstance(self.starts, str) or not self.starts or not all(isinstance(s, str) for s in self.starts):
            raise ValueError(f"{owner}.starts must be a non-empty list of start names, got {self.starts!r}")
        object.__setattr__(self, "starts", tuple(self.starts))

    @property
    def strides(self) -> int:
        """Planned strides ``N = target + hold - 1``."""
        return self.target + self.hold - 1


@dataclass(frozen=True)
class RecoveryPlan:
    """One plan: ``thetas`` (N, 6) from the first touchdown; ``states`` (N + 1 + tail, 6) the predicted
    touchdowns (the first's first, NaN after a stride that is not ok); ``clocks`` (N,) the planned
    touchdowns' clocks (s); ``ok`` every predicted stride ended ok; ``cost`` the objective; ``start``
    the start it came from; ``evaluations`` rollouts in all; ``seconds`` wall time."""

    thetas: np.ndarray
    states: np.ndarray
    clocks: np.ndarray
    ok: bool
    cost: float
    start: str
    evaluations: int
    seconds: float


class _Rollouts:
    """Batched rollouts of action sequences under a push from one touchdown (module docstring)."""

    def __init__(self, gait: Gait, config: PlanConfig, disturbance: HipDisturbance, s0: np.ndarray, t0: float):
        self.gait, self.cfg, self.disturbance, self.s0, self.t0 = gait, config, disturbance, s0, t0
        self.s_star = np.asarray(gait.impact_state, dtype=float)
        self.theta_star = np.asarray(gait.theta, dtype=float)
        self.lqr = gait.controller()
        self.scales = action_scales(gait.leg.actuation.bounds, self.theta_star)
        self.evaluations = 0

    def run(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(states, clocks, ok)`` of sequences (m, N, 6): touchdowns (m, N + 1 + tail, 6), the
        planned touchdowns' clocks (m, N), whether every stride ended ok (m,)."""
        m, n = thetas.shape[:2]
        x = np.repeat(self.s0[None], m, axis=0)
        clock, ok = np.full(m, self.t0), np.ones(m, dtype=bool)
        states, clocks = [x.copy()], []
        for k in range(n + self.cfg.tail):
            if k < n:
                clocks.append(clock.copy())
            act = thetas[:, k] if k < n else self.lqr.action(x)
            results = self.gait.leg.strides(x, act, check_bounds=False, disturbance=self.disturbance, t0=clock)
            ok &= np.array([r.ok for r in results])
            x = np.array([r.impact_state if r.ok else xi for r, xi in zip(results, x, strict=True)])
            clock = clock + np.array([r.stride_time if r.ok else 0.0 for r in results])
            states.append(np.where(ok[:, None], x, np.nan))
        self.evaluations += m
        return np.stack(states, axis=1), np.stack(clocks, axis=1), ok

    def residuals(self, states: np.ndarray, thetas: np.ndarray) -> np.ndarray:
        """Residuals (m, r) of rollouts (module docstring)."""
        dev = (states[:, self.cfg.target :] - self.s_star) / STATE_SCALE
        dev = np.where(np.isfinite(dev), dev, FAIL)
        act = np.sqrt(self.cfg.weight) * (thetas - self.theta_star) / self.scales
        return np.concatenate([dev.reshape(len(dev), -1), act.reshape(len(act), -1)], axis=1)


def _beam_start(oracle: PushAwareLookahead, roll: _Rollouts) -> np.ndarray:
    """The ``beam`` start (N, 6): the beam search over the oracle's candidates (module docstring)."""
    cfg, d = roll.cfg, roll.disturbance
    beams = [(roll.s0, roll.t0, np.zeros((0, 6)))]
    for _ in range(cfg.strides):
        scored = []
        for s, clock, seq in beams:
            cands = oracle.candidate_actions(s)
            cost = oracle.cost_to_go(s, cands, disturbance=d, t0=clock)
            scored += [(c, s, clock, seq, th) for c, th in zip(cost, cands, strict=True) if np.isfinite(c)]
        if not scored:
            break
        kept = sorted(scored, key=lambda row: row[0])[: cfg.beam]
        results = oracle.gait.leg.strides(
            np.array([r[1] for r in kept]),
            np.array([r[4] for r in kept]),
            check_bounds=False,
            disturbance=d,
            t0=np.array([r[2] for r in kept]),
        )
        beams = [
            (r.impact_state, clock + r.stride_time, np.vstack([seq, theta]))
            for r, (_, _, clock, seq, theta) in zip(results, kept, strict=True)
            if r.ok
        ]
        if not beams:
            break
    seqs = np.repeat(roll.theta_star[None, None], max(1, len(beams)), axis=0).repeat(cfg.strides, axis=1)
    for i, (_, _, seq) in enumerate(beams):
        seqs[i, : len(seq)] = seq
    costs = np.sum(roll.residuals(roll.run(seqs)[0], seqs) ** 2, axis=1)
    return seqs[int(np.argmin(costs))]


def _controller_start(name: str, roll: _Rollouts) -> np.ndarray:
    """The actions (N, 6) registry controller ``name`` takes under the push (``theta*`` after a fall)."""
    ctrl = resolve(name, gait=roll.gait)
    n = roll.cfg.strides
    out = np.repeat(roll.theta_star[None], n, axis=0)
    x, clock = roll.s0.copy(), roll.t0
    for k in range(n):
        out[k] = np.asarray(ctrl.actions(x[None]), dtype=float)[0]
        (r,) = roll.gait.leg.strides(x[None], out[k][None], disturbance=roll.disturbance, t0=clock)
        if not r.ok:
            break
        x, clock = r.impact_state, clock + r.stride_time
    return out


def plan_recovery(
    gait: Gait,
    disturbance: HipDisturbance,
    state: np.ndarray,
    clock: float,
    config: PlanConfig | None = None,
    oracle: PushAwareLookahead | None = None,
) -> RecoveryPlan:
    """The plan (module docstring) from impact state ``state`` (6,) at clock ``clock`` (s) under
    ``disturbance`` around ``gait``; ``oracle`` (default: the registry's) gives the beam's candidates."""
    cfg = PlanConfig() if config is None else config
    if not isinstance(cfg, PlanConfig):
        raise ValueError(f"config must be a PlanConfig, got {type(cfg).__name__}")
    if not isinstance(disturbance, HipDisturbance):
        raise ValueError(f"plan_recovery: disturbance must be a HipDisturbance, got {disturbance!r}")
    t_start = time.perf_counter()
    oracle = PushAwareLookahead(gait) if oracle is None else oracle
    roll = _Rollouts(gait, cfg, disturbance, check.vector("state", state, 6), check.finite("plan", "clock", clock))
    n, bounds = cfg.strides, gait.leg.actuation.bounds
    lo = np.tile((bounds.low - roll.theta_star) / roll.scales, n)
    hi = np.tile((bounds.high - roll.theta_star) / roll.scales, n)

    def thetas_of(z: np.ndarray) -> np.ndarray:
        return roll.theta_star + z.reshape(-1, n, 6) * roll.scales

    def fun(z: np.ndarray) -> np.ndarray:
        th = thetas_of(z)
        return roll.residuals(roll.run(th)[0], th)[0]

    def jac(z: np.ndarray) -> np.ndarray:
        sign = np.where(z + cfg.step <= hi, 1.0, -1.0)
        zs = np.repeat(z[None], 1 + z.size, axis=0)
        zs[np.arange(1, z.size + 1), np.arange(z.size)] += sign * cfg.step
        th = thetas_of(zs)
        r = roll.residuals(roll.run(th)[0], th)
        return ((r[1:] - r[0]) / (sign[:, None] * cfg.step)).T

    best: tuple[float, np.ndarray, str] | None = None
    for name in cfg.starts:
        th0 = _beam_start(oracle, roll) if name == "beam" else _controller_start(name, roll)
        z0 = np.clip(((bounds.clip(th0) - roll.theta_star) / roll.scales).reshape(-1), lo, hi)
        sol = least_squares(fun, z0, jac=jac, bounds=(lo, hi), method="trf", max_nfev=cfg.max_evaluations)
        if best is None or sol.cost < best[0]:
            best = (float(sol.cost), sol.x, name)
    assert best is not None
    th = bounds.clip(thetas_of(best[1])[0])
    states, clocks, ok = roll.run(th[None])
    return RecoveryPlan(
        thetas=th,
        states=states[0],
        clocks=clocks[0],
        ok=bool(ok[0]),
        cost=float(0.5 * np.sum(roll.residuals(states, th[None])[0] ** 2)),
        start=best[2],
        evaluations=roll.evaluations,
        seconds=time.perf_counter() - t_start,
    )


@dataclass(eq=False)
class RecoveryPlanner(PushAwareLookahead):
    """The oracle that plans a whole recovery at a vanishing push's first touchdown (module docstring).

    :attr:`plans` holds this object's plans, oldest first, with the disturbance each was made for."""

    name: str = "planner"
    plan_config: PlanConfig = field(default_factory=PlanConfig)
    knows_push: ClassVar[bool] = True

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.plan_config, PlanConfig):
            raise ValueError(f"RecoveryPlanner.plan_config must be a PlanConfig, got {self.plan_config!r}")
        self.plans: list[tuple[HipDisturbance, RecoveryPlan]] = []

    def _planned(self, s: np.ndarray, t0: float, disturbance: HipDisturbance) -> np.ndarray | None:
        """The planned action at touchdown ``(s, t0)`` under ``disturbance``, None if no plan holds it."""
        for d, plan in self.plans:
            if d != disturbance:
                continue
            for k, c in enumerate(plan.clocks):
                if abs(c - t0) <= 1e-6 and float(np.max(np.abs(plan.states[k] - s) / STATE_SCALE)) <= MATCH_TOL:
                    return plan.thetas[k]
        return None

    def actions_under(self, states: np.ndarray, clocks: np.ndarray, disturbance: HipDisturbance | None) -> np.ndarray:
        """Actions (n, 6) at touchdown clocks (n,) (s) under ``disturbance`` (module docstring)."""
        S = _states("RecoveryPlanner", states)
        t = np.broadcast_to(np.asarray(clocks, dtype=float), (len(S),))
        if disturbance is None:
            return self.actions(S)
        if not isinstance(disturbance, HipDisturbance):
            raise ValueError(f"RecoveryPlanner: disturbance must be a HipDisturbance, got {disturbance!r}")
        out = []
        for s, t0 in zip(S, t, strict=True):
            planned = self._planned(s, float(t0), disturbance)
            if planned is None and disturbance.constant == 0.0 and _acting_after(disturbance, float(t0)):
                plan = plan_recovery(self.gait, disturbance, s, float(t0), self.plan_config, oracle=self)
                self.plans.append((disturbance, plan))
                planned = plan.thetas[0]
            if planned is not None:
                self.decisions += 1
                out.append(np.array(planned, dtype=float))
            else:
                out.append(self.actions_under_push(s, float(t0), disturbance))
        return np.array(out).reshape(-1, 6)

    def actions_under_push(self, s: np.ndarray, t0: float, disturbance: HipDisturbance) -> np.ndarray:
        """The oracle's action at one touchdown (a search under the push while it acts, else the lookahead's)."""
        return super().actions_under(s[None], np.array([t0]), disturbance)[0]


def planner_controller(gait: Gait) -> RecoveryPlanner:
    """The registry's ``planner``: :class:`RecoveryPlanner` around ``gait`` with the default configs."""
    return RecoveryPlanner(gait)


__all__ = ["FAIL", "MATCH_TOL", "PlanConfig", "RecoveryPlan", "RecoveryPlanner", "plan_recovery", "planner_controller"]
