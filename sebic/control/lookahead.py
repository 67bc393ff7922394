"""Sampled lookahead: a stride controller that searches the leg's own stride map when far from its gait.

Near its gait the LQR stride feedback is the best linear law. Far from it, after a push, its
clipped linear action can leave the leg unable to lift off although other actions within the
bounds would not (on the realisable profile after the 100 % BW, 0.1 s forward push, the LQR's
action fails the next stride where 92 % of uniformly drawn actions do not). So at a touchdown
whose impact state ``s`` lies farther than ``trigger`` from the gait's ``s*`` (scaled distance
``max_i |s_i - s*_i| / STATE_SCALE_i``, :func:`sebic.model.scaled_distance`, the robustness study's
recovery measure), :class:`StrideLookahead` simulates candidate actions on the
leg's stride map and applies the one of least LQR cost-to-go:

    J(theta) = (theta - theta*)' R (theta - theta*) + (s_m - s*)' P (s_m - s*)

``s_m`` the impact state after the candidate's stride and ``depth`` more strides of the LQR, ``P``
the LQR's Riccati solution (:func:`sebic.optim.stride_feedback.lqr_solution`) for Bryson's
weights ``Q``, ``R`` (:func:`~sebic.optim.stride_feedback.default_weights`), the LQR's own. An
optional *speed guard* (``speed_weight`` > 0, off by default) adds, for each predicted stride ``k``
of mean forward velocity ``v_k``,

    speed_weight * (max(|v_k - v_ref| - speed_margin, 0) / 0.1 m/s)^2

(``v_ref`` the gait's target speed, 0.1 m/s the velocity's state scale): the quadratic model of
``P`` is a local one, and far from the gait a candidate can look cheap while it speeds the leg up
(on the paper profile, where a horizontal pulse on a sliding foot is a thruster, the lookahead
runs away to 6-9 m/s after 19 of the 160 sweep pulses). With ``overspeed_weight`` set (None by
default) a search that predicts no push weighs speed above v_ref alone, and more,

    overspeed_weight * (max(v_k - v_ref - speed_margin, 0) / 0.1 m/s)^2

instead, against a leg that settles on a cycle too fast (on the paper profile a skating one at
2.3-2.7 m/s), while a search under an assumed push (the observer's, the oracle's) keeps the
two-sided term: its predictions carry the push's own speed-up, which no action undoes, and a
strong weight there trades the recovery for a slower speed-up (measured in docs/api/control.md). A
candidate any of whose predicted strides is not ``ok`` is discarded; when none is left the LQR
action is applied and counted in :attr:`StrideLookahead.fallbacks`. Within ``trigger`` the
controller *is* the LQR, bit for bit.

Candidates (:class:`LookaheadConfig`): the LQR's action, ``theta*``, ``samples`` Gaussian
perturbations of the LQR's action (standard deviation ``spread`` action scales,
:func:`~sebic.optim.stride_feedback.action_scales`; clipped to the bounds) and ``uniform`` draws
uniform in the bounds (the pulse widths ``sigma`` log-uniform). The perturbations are drawn once,
from ``seed``, at construction: the same state always gets the same action, and each row of a
batch is decided by itself (batch invariance, :mod:`sebic.control.controllers`).

The prediction is the undisturbed stride map: the controller does not know a push is acting, as
no stride controller does. :class:`PushAwareLookahead` (registry name ``oracle``) is the same search
told the push: an analysis bound, not a controller a robot could run. At every touchdown before
the push ends it searches (near the gait too), predicting each candidate's strides under the push
from the run's clock; after the push it is the lookahead, bit for bit. Where it returns to the
gait and the lookahead does not, what limits the lookahead is what it knows, not the action bounds.

Cost: ``(2 + samples + uniform) * (1 + depth)`` strides per searched decision, in ``1 + depth``
batched :meth:`~sebic.model.Leg.strides` calls (with the defaults 324 strides, about 0.7 s on one
core idle: ``python -m bench lookahead``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from sebic.control.controllers import _name, _states
from sebic.model import STATE_SCALE, HipDisturbance, Leg, scaled_distance
from sebic.model import validation as check
from sebic.optim import Gait
from sebic.optim.stride_feedback import StrideFeedback, action_scales, default_weights, lqr_solution

#: The speed guard's unit (m/s): the forward velocity's state scale (:data:`sebic.model.STATE_SCALE`).
SPEED_UNIT = float(STATE_SCALE[4])


@dataclass(frozen=True)
class LookaheadConfig:
    """Parameters of :class:`StrideLookahead` (module docstring): ``samples`` (>= 0) Gaussian and
    ``uniform`` (>= 0) uniform candidates, ``spread`` (> 0, action scales), ``trigger`` (>= 0, scaled
    distance from ``s*`` above which it searches; 0.5 is the robustness study's recovery tolerance),
    ``depth`` (>= 0) LQR strides predicted after the candidate's, ``seed`` of the candidates,
    ``speed_weight`` (>= 0; 0: no speed guard), ``speed_margin`` (>= 0, m/s) and ``overspeed_weight``
    (None, or >= 0: the one-sided weight of searches that predict no push) of the speed guard."""

    samples: int = 128
    uniform: int = 32
    spread: float = 1.0
    trigger: float = 0.5
    depth: int = 1
    seed: int = 0
    speed_weight: float = 0.0
    speed_margin: float = 0.5
    overspeed_weight: float | None = None

    def __post_init__(self) -> None:
        owner = "LookaheadConfig"
        check.integer(owner, "samples", self.samples, 0)
        check.integer(owner, "uniform", self.uniform, 0)
        check.integer(owner, "depth", self.depth, 0)
        check.integer(owner, "seed", self.seed, 0)
        object.__setattr__(self, "spread", check.positive(owner, "spread", self.spread))
        object.__setattr__(self, "trigger", check.non_negative(owner, "trigger", self.trigger))
        object.__setattr__(self, "speed_weight", check.non_negative(owner, "speed_weight", self.speed_weight))
        object.__setattr__(self, "speed_margin", check.non_negative(owner, "speed_margin", self.speed_margin))
        if self.overspeed_weight is not None:
            over = check.non_negative(owner, "overspeed_weight", self.overspeed_weight)
            object.__setattr__(self, "overspeed_weight", over)


@dataclass(eq=False)
class StrideLookahead:
    """The sampled lookahead around ``gait`` (module docstring); a stride controller.

    Construction computes the AD Jacobian at the gait (for the LQR's ``K`` and ``P``) and draws the
    candidates. :attr:`decisions` counts the rows decided, :attr:`searched` those that searched and
    :attr:`fallbacks` the searches no candidate survived (counts of this process's object).
    """

    gait: Gait
    config: LookaheadConfig = field(default_factory=LookaheadConfig)
    name: str = "lookahead"

    def __post_init__(self) -> None:
        if not isinstance(self.gait, Gait) or not self.gait.ok:
            raise ValueError("StrideLookahead.gait must be an ok sebic.optim.Gait")
        if not isinstance(self.config, LookaheadConfig):
            raise ValueError(f"StrideLookahead.config must be a LookaheadConfig, got {type(self.config).__name__}")
        _name("StrideLookahead", self.name)
        leg: Leg = self.gait.leg
        bounds = leg.actuation.bounds
        s_star = np.asarray(self.gait.impact_state, dtype=float)
        theta_star = np.asarray(self.gait.theta, dtype=float)
        jac = leg.stride_jacobian(s_star, theta_star)
        if not jac.ok:
            raise ValueError(f"StrideLookahead: the stride from the gait is not ok (status {jac.nominal.status.label})")
        scales = action_scales(bounds, theta_star)
        Q, self.R = default_weights(bounds, theta_star)
        K, self.P = lqr_solution(jac.A, jac.B, Q, self.R, scales)
        #: The LQR stride feedback it is within ``trigger`` and falls back to: the gait's own gain when
        #: it has one (the same weights; re-solved on another machine it may differ in the last bits).
        self.lqr = (
            self.gait.controller() if self.gait.lqr_gain is not None else StrideFeedback(s_star, theta_star, K, bounds)
        )
        cfg = self.config
        rng = np.random.default_rng(cfg.seed)
        self._offsets = rng.standard_normal((cfg.samples, 6)) * cfg.spread * scales
        u = rng.random((cfg.uniform, 6))
        uniform = bounds.low + u * (bounds.high - bounds.low)
        for j in (2, 3):  # sigma spans three decades: log-uniform
            lo, hi = np.log(bounds.low[j]), np.log(bounds.high[j])
            uniform[:, j] = np.exp(lo + u[:, j] * (hi - lo))
        self._uniform = uniform
        self.decisions = 0
        self.searched = 0
        self.fallbacks = 0

    @property
    def candidates(self) -> int:
        """Candidate actions per searched decision."""
        return 2 + self.config.samples + self.config.uniform

    def actions(self, states: np.ndarray) -> np.ndarray:
        """Actions (n, 6) for impact states (n, 6), each row decided by itself."""
        S = _states("StrideLookahead", states)
        return np.array([self._decide(s) for s in S]).reshape(-1, 6)

    def _decide(
        self, s: np.ndarray, disturbance: HipDisturbance | None = None, t0: float = 0.0, search: bool = False
    ) -> np.ndarray:
        self.decisions += 1
        if not search and self.near(s):
            return self.lqr.action(s)
        self.searched += 1
        cands = self.candidate_actions(s)
        return self._pick(s, cands, self.cost_to_go(s, cands, disturbance=disturbance, t0=t0))

    def _pick(self, s: np.ndarray, cands: np.ndarray, cost: np.ndarray) -> np.ndarray:
        """The candidate (of ``cands``, k x 6) of least ``cost`` (k,); the LQR's action at ``s``, counted
        in :attr:`fallbacks`, if every candidate falls."""
        best = least(cost)
        if best is None:
            self.fallbacks += 1
            return self.lqr.action(s)
        return cands[best]

    def near(self, s: np.ndarray) -> bool:
        """Whether impact state ``s`` (6,) lies within ``trigger`` of the gait (the LQR acts there)."""
        return float(scaled_distance(s[None], self.lqr.s_star[None])[0]) <= self.config.trigger

    def candidate_actions(self, s: np.ndarray) -> np.ndarray:
        """The candidates (:attr:`candidates`, 6) searched at impact state ``s`` (6,): the LQR's action
        first, then ``theta*``, the perturbations of the LQR's action and the uniform draws."""
        lqr = self.lqr.action(check.vector("s", s, 6))
        return np.vstack([lqr, self.lqr.theta_star, self.lqr.bounds.clip(lqr + self._offsets), self._uniform])

    def cost_to_go(
        self, s: np.ndarray, thetas: np.ndarray, *, disturbance: HipDisturbance | None = None, t0: float = 0.0
    ) -> np.ndarray:
        """``J`` (k,) of actions ``thetas`` (k, 6) from impact state ``s`` (6,) (module docstring);
        ``inf`` where a predicted stride is not ok. With ``disturbance`` the strides are predicted
        under it, the first from clock ``t0`` (s), each next from where its predecessor ended."""
        th = check.batch("StrideLookahead.cost_to_go: thetas", thetas, 6)
        x = np.repeat(check.vector("s", s, 6)[None], len(th), axis=0)
        ok = np.ones(len(th), dtype=bool)
        clock = np.full(len(th), check.finite("StrideLookahead.cost_to_go", "t0", t0))
        push = {} if disturbance is None else {"disturbance": disturbance}
        cfg, v_ref = self.config, float(self.gait.options.v_ref)
        one_sided = disturbance is None and cfg.overspeed_weight is not None
        weight = cfg.overspeed_weight if one_sided else cfg.speed_weight
        guard = np.zeros(len(th))
        for k in range(1 + cfg.depth):
            act = th if k == 0 else self.lqr.action(x)
            results = self.gait.leg.strides(x, act, check_bounds=False, **push, **({"t0": clock} if push else {}))
            ok &= np.array([r.ok for r in results])
            clock = clock + np.array([r.stride_time if r.ok else 0.0 for r in results])
            x = np.array([r.impact_state if r.ok else s for r in results])
            if weight > 0:
                v = np.array([r.mean_velocity if r.ok else v_ref for r in results])
                excess = v - v_ref if one_sided else np.abs(v - v_ref)
                guard += (np.maximum(excess - cfg.speed_margin, 0.0) / SPEED_UNIT) ** 2
        dx, dth = x - self.lqr.s_star, th - self.lqr.theta_star
        cost = np.einsum("ij,jk,ik->i", dx, self.P, dx) + np.einsum("ij,jk,ik->i", dth, self.R, dth)
        if weight > 0:
            cost = cost + weight * guard
        return np.where(ok, cost, np.inf)


@dataclass(eq=False)
class PushAwareLookahead(StrideLookahead):
    """:class:`StrideLookahead` told the push (module docstring): an oracle bound for analysis.

    A run that knows the disturbance and its clock (:func:`sebic.analysis.robustness.runs.simulate_runs`,
    seeing :attr:`knows_push`) calls :meth:`actions_under`; :meth:`actions` alone is the lookahead's.
    """

    name: str = "oracle"
    #: Runs hand this controller the push and the clock (:meth:`actions_under`).
    knows_push: ClassVar[bool] = True

    def actions_under(self, states: np.ndarray, clocks: np.ndarray, disturbance: HipDisturbance | None) -> np.ndarray:
        """Actions (n, 6) for impact states (n, 6) at touchdown clocks (n,) (s) under ``disturbance``:
        a row whose clock is before the push's end searches with the push in its predictions."""
        S = _states("PushAwareLookahead", states)
        t = np.broadcast_to(np.asarray(clocks, dtype=float), (len(S),))
        if disturbance is not None and not isinstance(disturbance, HipDisturbance):
            raise ValueError(f"PushAwareLookahead: disturbance must be a HipDisturbance, got {disturbance!r}")
        out = []
        for s, t0 in zip(S, t, strict=True):
            acting = disturbance is not None and _acting_after(disturbance, float(t0))
            out.append(self._decide(s, disturbance, float(t0), search=True) if acting else self._decide(s))
        return np.array(out).reshape(-1, 6)


def least(cost: np.ndarray) -> int | None:
    """The index of the least of the candidates' costs (k,), None if none is finite (all fall)."""
    best = int(np.argmin(cost))
    return best if np.isfinite(cost[best]) else None


def _acting_after(disturbance: HipDisturbance, t: float) -> bool:
    """Whether ``disturbance`` pushes at any time from ``t`` (s) on."""
    return disturbance.constant != 0.0 or any(p.onset + p.width > t and p.amplitude != 0.0 for p in disturbance.pulses)


def lookahead_controller(gait: Gait) -> StrideLookahead:
    """The registry's ``lookahead``: :class:`StrideLookahead` around ``gait`` with the default config."""
    return StrideLookahead(gait)


def oracle_controller(gait: Gait) -> PushAwareLookahead:
    """The registry's ``oracle``: :class:`PushAwareLookahead` around ``gait`` with the default config."""
    return PushAwareLookahead(gait)


__all__ = [
    "SPEED_UNIT",
    "LookaheadConfig",
    "PushAwareLookahead",
    "StrideLookahead",
    "least",
    "lookahead_controller",
    "oracle_controller",
]
