"""Push observer: a push-blind lookahead that estimates a lasting hip push from its own last stride.

The oracle (:class:`~sebic.control.lookahead.PushAwareLookahead`) is told the push; no robot is.
What a robot does know, at each touchdown, is its previous impact state ``s_prev``, the action
``theta_prev`` it applied there and the impact state ``s`` it has just reached. :func:`estimate_push`
fits the constant horizontal hip force ``F`` (N) that, acting over that whole stride, best
explains the difference between ``s`` and the stride map's prediction:

    F = argmin_F |(S(s_prev, theta_prev; F) - s) / STATE_SCALE|^2

by Gauss-Newton steps on the scalar ``F`` (at most :data:`GAUSS_NEWTON_STEPS`, until a step is below
:data:`STEP_TOL` body weights), each from one batched call of two strides: the prediction at ``F``
and a forward step of :data:`FD_STEP` body weights. Its ``unexplained`` share is the residual's norm
at ``F`` over the prediction error's without a push. An undisturbed stride gives no estimate (its
prediction error is rounding, below :data:`DEVIATION_TOL`); a constant push over the whole stride
is found to 1e-4 and explained (share below 1e-3); a 0.1 s pulse is not (share 0.66-0.92 on both
profiles, some estimates of the wrong sign).

:class:`PushObserver` (registry name ``observer``) is the lookahead with that estimate. A push is
seen when ``|F|`` exceeds ``threshold`` body weights and a constant push explains the stride
(``unexplained <= fit``, 0.1 by default: a push that acted over the whole stride; one that began or
ended within it leaves 0.18-0.37 unexplained); it is then assumed to go on, and the controller searches, near the gait
too, predicting each candidate's strides under a constant push ``F``, as the oracle does under a
constant push. Otherwise it is the lookahead, bit for bit. (Measured on the paper profile's cases:
assuming that every estimate persists loses the forward 100 % BW recovery, the leg settling at 2.5
m/s; hedging every candidate between ``F`` and no push loses the forward 60 % BW one, a runaway; the
fit test keeps both.)

A push seen for the first time may end within the next stride (a 0.4 s pulse seen over the first
stride ends 0.1 s into the second). ``hedge`` (:data:`HEDGES`) decides how the first detection
weighs that: ``"none"`` assumes the push goes on, as every later detection does; ``"safe"`` takes
the candidate of least cost without the push among those whose predicted strides survive it;
``"max"`` the least of the two costs' larger, ``"mean"`` of their mean. A detection is the first when
the row's last action is the one the lookahead would have chosen there (the last decision assumed
no push), so the observer stays stateless: each row is decided by itself. The default is
``"none"``: on the paper profile ``"safe"`` loses the forward 60 % BW recovery and both constant
pushes to the skyhook's runaways, while on the realisable profile it recovers from the backward
60 % BW pulse in 7 strides where ``"none"`` takes 10 (docs/api/control.md has the measurements).

A push that began or ended within the last stride leaves its estimate unexplained, and the
controller then assumes none. ``partial`` decides otherwise: with ``"safe"`` (:data:`PARTIALS`), where
``|F|`` exceeds ``threshold`` but not the fit and the state lies beyond ``trigger``, it takes the
candidate of least cost without the push among those whose predicted strides survive ``F`` as if it
went on (all of them when none does). The default, ``"ignore"``, assumes no push: on the paper
profile the guarded observer (below) with it fails to lift off after the 1.5 BW pulse for 0.8 s at a
touchdown, the decision 0.17 s before that pulse ended having assumed none (0.9 BW estimated, 0.27
unexplained); with ``"safe"`` it returns to its gait in 10 strides.

It sees only what a stride controller measures, so unlike the oracle and the planner it is a
controller a robot could run (given its model). Runs hand it each row's last stride
(:func:`sebic.analysis.robustness.runs.simulate_runs`, seeing :attr:`PushObserver.observes_strides`);
:meth:`PushObserver.actions` alone, with no last stride, is the lookahead's. Cost: 2 strides per
Gauss-Newton step and one more per touchdown for the estimate, plus the lookahead's search where a
push is seen.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from sebic.control.controllers import _states
from sebic.control.lookahead import LookaheadConfig, StrideLookahead, least
from sebic.model import STATE_SCALE, HipDisturbance, Leg
from sebic.model import validation as check
from sebic.optim import Gait

#: Most Gauss-Newton steps of the estimate, the step (body weights) that ends them, and its
#: finite-difference step (body weights).
GAUSS_NEWTON_STEPS = 6
STEP_TOL = 1e-7
FD_STEP = 0.01
#: A prediction error below this (STATE_SCALE units) is rounding (the run's clock enters the stride's
#: arithmetic): no push.
DEVIATION_TOL = 1e-9
#: How a push seen for the first time is weighed (module docstring).
HEDGES = ("none", "safe", "max", "mean")
#: How an estimate the constant push does not explain (a push that began or ended within the stride)
#: is weighed (module docstring).
PARTIALS = ("ignore", "safe")


@dataclass(frozen=True)
class PushEstimate:
    """A stride's push estimate: ``force`` (N, + forward), ``unexplained`` (the residual's share of the
    prediction error, 0 when the constant push explains the stride exactly; 0 with no error) and
    ``deviation`` (the prediction error without a push, STATE_SCALE units)."""

    force: float
    unexplained: float
    deviation: float


NO_ESTIMATE = PushEstimate(0.0, 0.0, 0.0)


def estimate_push(leg: Leg, s_prev: np.ndarray, theta_prev: np.ndarray, s: np.ndarray) -> PushEstimate:
    """The constant hip push over the stride from ``s_prev`` (6,) under ``theta_prev`` (6,) that best
    explains reaching ``s`` (6,) (module docstring). :data:`NO_ESTIMATE` when a predicted stride is not
    ok."""
    s_prev = check.vector("s_prev", s_prev, 6)
    theta_prev = check.vector("theta_prev", theta_prev, 6)
    s = check.vector("s", s, 6)
    step = FD_STEP * leg.body_weight

    def miss(forces: list[float]) -> list[np.ndarray] | None:
        """The predictions' errors (STATE_SCALE units) under constant pushes ``forces``, one batched call."""
        n = len(forces)
        pushes = [HipDisturbance(constant=f) if f else None for f in forces]
        results = leg.strides(np.repeat(s_prev[None], n, axis=0), theta_prev, disturbance=pushes, check_bounds=False)
        return [(r.impact_state - s) / STATE_SCALE for r in results] if all(r.ok for r in results) else None

    force, deviation = 0.0, 0.0
    for _ in range(GAUSS_NEWTON_STEPS):
        errors = miss([force, force + step])
        if errors is None:
            return NO_ESTIMATE
        r, g = errors[0], (errors[1] - errors[0]) / step
        deviation = deviation or float(np.linalg.norm(r))
        if deviation <= DEVIATION_TOL:
            return NO_ESTIMATE
        delta = float(g @ r) / float(g @ g)
        force -= delta
        if abs(delta) < STEP_TOL * leg.body_weight:
            break
    last = miss([force])
    if last is None:
        return NO_ESTIMATE
    return PushEstimate(force, float(np.linalg.norm(last[0])) / deviation, deviation)


@dataclass(eq=False)
class PushObserver(StrideLookahead):
    """The lookahead with a push estimate from each row's last stride (module docstring).

    ``threshold`` (>= 0, body weights) and ``fit`` (>= 0, the largest unexplained share) decide when a
    push is seen, ``hedge`` (:data:`HEDGES`) how its first detection is weighed and ``partial``
    (:data:`PARTIALS`) an unexplained one. :attr:`estimates` holds this object's :class:`PushEstimate`
    in decision order, :attr:`hedged` counts the hedged decisions (both kinds).
    """

    threshold: float = 0.01
    fit: float = 0.1
    hedge: str = "none"
    partial: str = "ignore"
    name: str = "observer"
    #: Runs hand this controller each row's last stride (:meth:`actions_observed`).
    observes_strides: ClassVar[bool] = True

    def __post_init__(self) -> None:
        super().__post_init__()
        self.threshold = check.non_negative("PushObserver", "threshold", self.threshold)
        self.fit = check.non_negative("PushObserver", "fit", self.fit)
        check.choice("PushObserver", "hedge", self.hedge, HEDGES)
        check.choice("PushObserver", "partial", self.partial, PARTIALS)
        self.estimates: list[PushEstimate] = []
        self.hedged = 0

    def actions_observed(self, states: np.ndarray, last_states: np.ndarray, last_actions: np.ndarray) -> np.ndarray:
        """Actions (n, 6) for impact states (n, 6) reached from ``last_states`` (n, 6) under
        ``last_actions`` (n, 6); a row whose last state is NaN (no stride yet) is the lookahead's."""
        S = _states("PushObserver", states)
        prev, acts = (np.asarray(a, dtype=float).reshape(-1, 6) for a in (last_states, last_actions))
        if len(prev) != len(S) or len(acts) != len(S):
            raise ValueError(f"PushObserver: {len(S)} states but {len(prev)} last states and {len(acts)} last actions")
        out = []
        for s, p, a in zip(S, prev, acts, strict=True):
            seen = np.all(np.isfinite(p)) and np.all(np.isfinite(a))
            est = estimate_push(self.gait.leg, p, a, s) if seen else NO_ESTIMATE
            self.estimates.append(est)
            push = HipDisturbance(constant=est.force)
            if not self.sees(est):
                partial = self.partial == "safe" and self.unexplained(est) and not self.near(s)
                out.append(self._hedged(s, push, "safe", partial=True) if partial else self._decide(s))
            elif self.hedge != "none" and np.array_equal(self.unassuming(p), a):
                out.append(self._hedged(s, push, self.hedge))
            else:
                out.append(self._decide(s, push, 0.0, search=True))
        return np.array(out).reshape(-1, 6)

    def unassuming(self, s: np.ndarray) -> np.ndarray:
        """The action (6,) the lookahead chooses at impact state ``s`` (6,), no push assumed (not counted
        as a decision)."""
        if self.near(s):
            return self.lqr.action(s)
        cands = self.candidate_actions(s)
        best = least(self.cost_to_go(s, cands))
        return self.lqr.action(s) if best is None else cands[best]

    def _hedged(self, s: np.ndarray, push: HipDisturbance, hedge: str, partial: bool = False) -> np.ndarray:
        """A hedged decision (``hedge`` of :data:`HEDGES`) from the candidates' costs with and without
        ``push``; a ``partial`` one (``"safe"``) takes every candidate's cost without it where none
        survives ``push``."""
        self.decisions += 1
        self.searched += 1
        self.hedged += 1
        cands = self.candidate_actions(s)
        pushed, free = self.cost_to_go(s, cands, disturbance=push), self.cost_to_go(s, cands)
        if hedge == "safe":
            cost = free if partial and not np.any(np.isfinite(pushed)) else np.where(np.isfinite(pushed), free, np.inf)
        else:
            cost = np.maximum(pushed, free) if hedge == "max" else 0.5 * (pushed + free)
        return self._pick(s, cands, cost)

    def sees(self, estimate: PushEstimate) -> bool:
        """Whether ``estimate`` is a lasting push: beyond ``threshold`` and explained within ``fit``."""
        return self._beyond(estimate) and estimate.unexplained <= self.fit

    def unexplained(self, estimate: PushEstimate) -> bool:
        """Whether ``estimate`` is a push that began or ended within its stride: beyond ``threshold``,
        not explained within ``fit``."""
        return self._beyond(estimate) and estimate.unexplained > self.fit

    def _beyond(self, estimate: PushEstimate) -> bool:
        return abs(estimate.force) > self.threshold * self.gait.leg.body_weight


def observer_controller(gait: Gait) -> PushObserver:
    """The registry's ``observer``: :class:`PushObserver` around ``gait`` with the default config."""
    return PushObserver(gait)


#: The guarded observer's speed guard (:class:`~sebic.control.lookahead.LookaheadConfig`): weight 1 on
#: the speed error beyond 0.5 m/s of each predicted stride, in units of 0.1 m/s, where a push is seen;
#: where none is, weight 10 on the speed above v_ref + 0.5 m/s alone.
GUARD = {"speed_weight": 1.0, "speed_margin": 0.5, "overspeed_weight": 10.0}


def guarded_controller(gait: Gait) -> PushObserver:
    """The registry's ``guarded``: :class:`PushObserver` around ``gait`` with the speed guard :data:`GUARD`
    and the safe hedge on a push that began or ended within the last stride (``partial="safe"``)."""
    return PushObserver(gait, LookaheadConfig(**GUARD), partial="safe", name="guarded")


__all__ = [
    "GUARD",
    "HEDGES",
    "NO_ESTIMATE",
    "PARTIALS",
    "PushEstimate",
    "PushObserver",
    "estimate_push",
    "guarded_controller",
    "observer_controller",
]
