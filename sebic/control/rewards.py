"""The per-stride reward of the paper (section 2-3), its three-phase weights (Table 2) and the
optional push stage's recovery term.

One stride (touchdown to the next touchdown) earns the paper's four terms and sebic's recovery
term R_r, computed when it ends (the "Rewards" section of the design page, docs/design.md):

======  ====================================================  ===========================================
term    value                                                 from :class:`~sebic.model.StrideResult`
======  ====================================================  ===========================================
R_s     ``2 / (int f_v dt + 1)``, at most 2; 0 when the       ``int_hip_surface`` (N s), ``status``
        stride is not ``ok`` (``failed_survival="zero"``)
R_f     ``sign(stride length)``: +1, -1 (0 if exactly 0)      ``stride_length`` (m, foot displacement)
R_v     ``-e^2`` while ``x_foot <= 1 m``, else                ``mean_velocity`` (m/s) and the foot's
        ``exp(-e^2)``, at most 1; ``e = (v - v_ref) / c``     world x at the stride's end (see below)
        with ``c`` = 1 m/s (the paper's speed scale)
R_e     ``2 / (E_t + 1)``, at most 2                          ``effort`` = int |F_ag| dt / |stride length|
R_r     ``exp(-(d / RECOVERY_SCALE)^2)``, in ``[0, 1]``; 0     ``impact_state`` (the end touchdown) and the
        when the stride is not ``ok`` or no fixed point is     gait's fixed point ``s*``
        given (not one of the paper's terms)
======  ====================================================  ===========================================

``d`` is the scaled distance :func:`sebic.model.scaled_distance` (the largest ``|s_i - s*_i| /
STATE_SCALE_i``) of the stride's end impact state to the gait's fixed point ``s*``: R_r is 1 on the
nominal gait and decays as the touchdowns drift away from it (``e^-1`` at ``d = RECOVERY_SCALE``).
It rewards a *return* to the nominal cycle after a push, which the paper's terms do not: a policy
that settles at another speed after a push loses only a little R_v. The push stage of training
passes the policy's own undisturbed cycle as the fixed point (:mod:`sebic.rl.push_stage`).

Weights ``(w_s, w_f, w_v, w_e, w_r)`` per training stage:

=========  ===========================  ====================================================
stage      weights                      source
=========  ===========================  ====================================================
phase 1    ``(1, 1, 0, 0, 0)``          the paper's Table 2
phase 2    ``(1, 0, 1, 1, 0)``          the paper's Table 2
phase 3    ``(1, 0, 4, 1, 0)``          the paper's Table 2
push       ``(1, 0, 4, 1, 2)``          sebic's optional fourth stage (:data:`PUSH_WEIGHTS`):
                                        phase 3 plus ``w_r = 2``, the scale of R_s and R_e
=========  ===========================  ====================================================

``w_r = 0`` in phases 1-3, and a zero ``w_r`` adds nothing (:func:`weighted_sum` skips it), so
their rewards are the paper's bit for bit.

Choices the paper leaves open, made here:

- ``v`` is the stride-mean hip speed, ``StrideResult.mean_velocity`` (hip x displacement over the
  stride time, m/s), not the touchdown ``v_x``.
- ``x_foot`` is the foot's world x at the **end** of the stride (its touchdown point):
  ``distance_before + stride_length``, ``distance_before`` (m) being the foot's x at the stride's
  start (the sum of the episode's earlier stride lengths). ``x_foot <= 1`` (not yet past 1 m)
  selects the penalty branch, as in the paper's Eq. 1.
- Non-finite metrics (only possible on a ``diverged`` partial stride) never leak into a reward:
  a non-finite ``int f_v dt`` or ``E_t`` gives R_s = 0 or R_e = 0 (their limits as the integral
  grows), a non-finite stride length gives R_f = 0 and adds nothing to ``x_foot``, and a
  non-finite speed is taken as ``v = 0``. ``E_t`` is infinite (R_e = 0) when the foot has not moved.

A failed stride (status not ``ok``: ``fell``, ``diverged``, ``no_liftoff``, ``timeout``) earns
**R_s = 0**, whatever its partial ``int f_v dt``: the stride never reached its next touchdown, so
its push of the virtual hip surface is a lower bound of an integral that a collapsing hip would make
grow without bound, and ``2 / (int f_v dt + 1) -> 0`` is the limit of the paper's R_s as the hip
collapses onto the surface. (Before, a diverged stride that stopped early with little push scored the
full R_s = 2, more than any ok stride with contact.) Its other terms are scored on its partial
metrics like any other stride's; the environment ends the episode there, with no further penalty.
``failed_survival="partial"`` keeps the rule sebic used before (and the paper's formula read
literally): a failed stride earns ``2 / (int f_v dt + 1)`` of its partial integral. The policy shipped
for the paper profile (``policy.pt``) was trained under it; training under ``"zero"`` is a different
learning problem, not a different random draw of the same one (see docs/design.md).

The total is a plain dot product, ``R_t = w . [R_s, R_f, R_v, R_e] + w_r R_r``
(:func:`weighted_sum`), so re-weighting stored terms (:func:`total`) reproduces the environment's
reward exactly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from sebic.model import StrideResult, scaled_distance
from sebic.model import validation as check

#: The paper's four term names.
PAPER_TERMS: tuple[str, ...] = ("R_s", "R_f", "R_v", "R_e")
#: How a failed stride's R_s is scored: ``"zero"`` (the default) or ``"partial"`` (its partial integral).
FAILED_SURVIVAL: tuple[str, ...] = ("zero", "partial")
#: Every term name, in the order of :class:`RewardWeights`' fields: the paper's and the recovery term.
TERMS: tuple[str, ...] = (*PAPER_TERMS, "R_r")
#: The paper's Table 2: phase -> ``(w_s, w_f, w_v, w_e)`` (``w_r = 0``).
PHASES: dict[int, tuple[float, float, float, float]] = {1: (1, 1, 0, 0), 2: (1, 0, 1, 1), 3: (1, 0, 4, 1)}
#: The push stage's default weights ``(w_s, w_f, w_v, w_e, w_r)``: phase 3's plus ``w_r = 2``.
PUSH_WEIGHTS: tuple[float, float, float, float, float] = (*PHASES[3], 2.0)
#: Foot distance (m) past which the speed term turns from a penalty into a reward (paper Eq. 1).
SWITCH_DISTANCE = 1.0
#: Scaled distance (STATE_SCALE units) to the fixed point at which R_r has fallen to ``e^-1``.
RECOVERY_SCALE = 2.0


@dataclass(frozen=True)
class RewardWeights:
    """Weights ``(w_s, w_f, w_v, w_e, w_r)`` of the stability, forward, speed, effort and recovery
    terms (finite, >= 0); ``w_r`` defaults to 0 (the paper's reward)."""

    w_s: float
    w_f: float
    w_v: float
    w_e: float
    w_r: float = 0.0

    def __post_init__(self) -> None:
        for name in ("w_s", "w_f", "w_v", "w_e", "w_r"):
            object.__setattr__(self, name, check.non_negative("RewardWeights", name, getattr(self, name)))

    @classmethod
    def phase(cls, phase: int) -> RewardWeights:
        """The paper's weights of training ``phase`` 1, 2 or 3 (:data:`PHASES`)."""
        if isinstance(phase, bool) or phase not in PHASES:
            raise ValueError(f"phase must be one of {sorted(PHASES)}, got {phase!r}")
        return cls(*PHASES[phase])

    @classmethod
    def of(cls, weights: RewardWeights | int | Sequence[float]) -> RewardWeights:
        """``weights`` as a :class:`RewardWeights`: itself, a phase number, or four or five numbers
        (``w_r = 0`` when four)."""
        if isinstance(weights, RewardWeights):
            return weights
        if isinstance(weights, int | np.integer) and not isinstance(weights, bool):
            return cls.phase(int(weights))
        if isinstance(weights, str | bytes | Mapping) or not isinstance(weights, Sequence | np.ndarray):
            raise ValueError(
                f"weights must be a RewardWeights, a phase (1, 2, 3) or four or five numbers, got {weights!r}"
            )
        values = list(weights)
        if len(values) not in (4, 5):
            raise ValueError(f"weights needs four or five numbers (w_s, w_f, w_v, w_e[, w_r]), got {len(values)}")
        return cls(*values)

    def as_array(self) -> np.ndarray:
        """``[w_s, w_f, w_v, w_e, w_r]``, shape (5,), in :data:`TERMS` order."""
        return np.array([self.w_s, self.w_f, self.w_v, self.w_e, self.w_r], dtype=float)


def _finite_or(value: float, fallback: float) -> float:
    return float(value) if math.isfinite(value) else fallback


def recovery_term(impact_state: np.ndarray, fixed_point: np.ndarray) -> float:
    """``R_r = exp(-(d / RECOVERY_SCALE)^2)`` of an end ``impact_state`` (6,) and the gait's
    ``fixed_point`` (6,), ``d`` their :func:`~sebic.model.scaled_distance`; 0 for a non-finite state."""
    state = np.asarray(impact_state, dtype=float).reshape(1, 6)
    if not np.all(np.isfinite(state)):
        return 0.0
    d = float(scaled_distance(state, np.asarray(fixed_point, dtype=float).reshape(1, 6))[0])
    return math.exp(-((d / RECOVERY_SCALE) ** 2))


def reward_terms(
    stride: StrideResult,
    distance_before: float,
    v_ref: float,
    fixed_point: np.ndarray | None = None,
    failed_survival: str = "zero",
    speed_scale: float = 1.0,
) -> dict[str, float]:
    """The reward terms of one stride (see the module docstring), as plain floats.

    ``distance_before`` (m) is the foot's world x at the stride's start, ``v_ref`` (m/s) the
    reference speed, ``fixed_point`` (6,) the gait's fixed point ``s*`` of R_r (``None``: R_r = 0),
    ``failed_survival`` (one of :data:`FAILED_SURVIVAL`) the R_s of a stride that is not ``ok``;
    ``speed_scale`` (m/s) divides the speed error in R_v (1, the paper's: the error in m/s).
    Returns ``{"R_s", "R_f", "R_v", "R_e", "R_r"}``.
    """
    if not isinstance(stride, StrideResult):
        raise ValueError(f"stride must be a StrideResult, got {type(stride).__name__}")
    check.choice("reward_terms", "failed_survival", failed_survival, FAILED_SURVIVAL)
    distance_before = check.finite("reward_terms", "distance_before", distance_before)
    v_ref = check.finite("reward_terms", "v_ref", v_ref)
    length = _finite_or(stride.stride_length, 0.0)
    int_f_v = stride.int_hip_surface
    effort = stride.effort
    # A stride that is not ok has no meaningful hip-surface integral: R_s = 0, its collapse limit.
    counted = stride.ok or failed_survival == "partial"
    r_s = 2.0 / (int_f_v + 1.0) if counted and math.isfinite(int_f_v) else 0.0
    r_e = 2.0 / (effort + 1.0) if math.isfinite(effort) else 0.0
    r_f = float(np.sign(length))
    speed_scale = check.positive("reward_terms", "speed_scale", speed_scale)
    err2 = ((_finite_or(stride.mean_velocity, 0.0) - v_ref) / speed_scale) ** 2
    r_v = -err2 if distance_before + length <= SWITCH_DISTANCE else math.exp(-err2)
    r_r = 0.0
    if fixed_point is not None and stride.ok:
        r_r = recovery_term(stride.impact_state, check.vector("reward_terms.fixed_point", fixed_point, 6))
    return {"R_s": r_s, "R_f": r_f, "R_v": r_v, "R_e": r_e, "R_r": r_r}


def weighted_sum(weights: np.ndarray, values: np.ndarray) -> float:
    """``w . values`` for ``weights`` and ``values`` of shape (5,) in :data:`TERMS` order: ``np.dot``
    of the paper's four, plus ``w_r R_r`` only when ``w_r != 0`` (so phases 1-3 are the paper's
    four-term dot product bit for bit). The one formula of the env and the replay buffer."""
    out = float(np.dot(weights[:4], values[:4]))
    return out + float(weights[4] * values[4]) if weights[4] != 0.0 else out


def total(terms: Mapping[str, float], weights: RewardWeights | int | Sequence[float]) -> float:
    """``R_t = w_s R_s + w_f R_f + w_v R_v + w_e R_e + w_r R_r`` for stored ``terms`` (a dict with
    :data:`TERMS`; ``R_r`` may be missing when ``w_r = 0``)."""
    w = RewardWeights.of(weights).as_array()
    needed = TERMS if w[4] != 0.0 else PAPER_TERMS
    missing = [name for name in needed if name not in terms]
    if missing:
        raise ValueError(f"terms lacks {missing}")
    values = np.array([terms.get(name, 0.0) for name in TERMS], dtype=float)
    return weighted_sum(w, values)
