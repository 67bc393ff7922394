"""The per-stride reward of the paper (section 2-3) and its three-phase weights (Table 2).

One stride (touchdown to the next touchdown) earns four terms, computed when it ends
(the "Rewards" section of the design page, docs/design.md):

======  ====================================================  ===========================================
term    value                                                 from :class:`~sebic.model.StrideResult`
======  ====================================================  ===========================================
R_s     ``2 / (int f_v dt + 1)``, at most 2; 0 when the       ``int_hip_surface`` (N s), ``status``
        stride is not ``ok``
R_f     ``sign(stride length)``: +1, -1 (0 if exactly 0)      ``stride_length`` (m, foot displacement)
R_v     ``-(v - v_ref)^2`` while ``x_foot <= 1 m``,            ``mean_velocity`` (m/s) and the foot's
        else ``exp(-(v - v_ref)^2)``, at most 1               world x at the stride's end (see below)
R_e     ``2 / (E_t + 1)``, at most 2                          ``effort`` = int |F_ag| dt / |stride length|
======  ====================================================  ===========================================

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

The total is a plain dot product, ``R_t = w . [R_s, R_f, R_v, R_e]``, so re-weighting stored
terms (:func:`total`) reproduces the environment's reward exactly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from sebic.model import StrideResult
from sebic.model import validation as check

#: Term names, in the order of :class:`RewardWeights`' fields.
TERMS: tuple[str, ...] = ("R_s", "R_f", "R_v", "R_e")
#: The paper's Table 2: phase -> ``(w_s, w_f, w_v, w_e)``.
PHASES: dict[int, tuple[float, float, float, float]] = {1: (1, 1, 0, 0), 2: (1, 0, 1, 1), 3: (1, 0, 4, 1)}
#: Foot distance (m) past which the speed term turns from a penalty into a reward (paper Eq. 1).
SWITCH_DISTANCE = 1.0


@dataclass(frozen=True)
class RewardWeights:
    """Weights ``(w_s, w_f, w_v, w_e)`` of the stability, forward, speed and effort terms (finite, >= 0)."""

    w_s: float
    w_f: float
    w_v: float
    w_e: float

    def __post_init__(self) -> None:
        for name in ("w_s", "w_f", "w_v", "w_e"):
            object.__setattr__(self, name, check.non_negative("RewardWeights", name, getattr(self, name)))

    @classmethod
    def phase(cls, phase: int) -> RewardWeights:
        """The paper's weights of training ``phase`` 1, 2 or 3 (:data:`PHASES`)."""
        if isinstance(phase, bool) or phase not in PHASES:
            raise ValueError(f"phase must be one of {sorted(PHASES)}, got {phase!r}")
        return cls(*PHASES[phase])

    @classmethod
    def of(cls, weights: RewardWeights | int | Sequence[float]) -> RewardWeights:
        """``weights`` as a :class:`RewardWeights`: itself, a phase number, or four numbers."""
        if isinstance(weights, RewardWeights):
            return weights
        if isinstance(weights, int | np.integer) and not isinstance(weights, bool):
            return cls.phase(int(weights))
        if isinstance(weights, str | bytes | Mapping) or not isinstance(weights, Sequence | np.ndarray):
            raise ValueError(f"weights must be a RewardWeights, a phase (1, 2, 3) or four numbers, got {weights!r}")
        values = list(weights)
        if len(values) != 4:
            raise ValueError(f"weights needs four numbers (w_s, w_f, w_v, w_e), got {len(values)}")
        return cls(*values)

    def as_array(self) -> np.ndarray:
        """``[w_s, w_f, w_v, w_e]``, shape (4,), in :data:`TERMS` order."""
        return np.array([self.w_s, self.w_f, self.w_v, self.w_e], dtype=float)


def _finite_or(value: float, fallback: float) -> float:
    return float(value) if math.isfinite(value) else fallback


def reward_terms(stride: StrideResult, distance_before: float, v_ref: float) -> dict[str, float]:
    """The four reward terms of one stride (see the module docstring), as plain floats.

    ``distance_before`` (m) is the foot's world x at the stride's start, ``v_ref`` (m/s) the
    reference speed. Returns ``{"R_s", "R_f", "R_v", "R_e"}``.
    """
    if not isinstance(stride, StrideResult):
        raise ValueError(f"stride must be a StrideResult, got {type(stride).__name__}")
    distance_before = check.finite("reward_terms", "distance_before", distance_before)
    v_ref = check.finite("reward_terms", "v_ref", v_ref)
    length = _finite_or(stride.stride_length, 0.0)
    int_f_v = stride.int_hip_surface
    effort = stride.effort
    # A stride that is not ok has no meaningful hip-surface integral: R_s = 0, its collapse limit.
    r_s = 2.0 / (int_f_v + 1.0) if stride.ok and math.isfinite(int_f_v) else 0.0
    r_e = 2.0 / (effort + 1.0) if math.isfinite(effort) else 0.0
    r_f = float(np.sign(length))
    err2 = (_finite_or(stride.mean_velocity, 0.0) - v_ref) ** 2
    r_v = -err2 if distance_before + length <= SWITCH_DISTANCE else math.exp(-err2)
    return {"R_s": r_s, "R_f": r_f, "R_v": r_v, "R_e": r_e}


def total(terms: Mapping[str, float], weights: RewardWeights | int | Sequence[float]) -> float:
    """``R_t = w_s R_s + w_f R_f + w_v R_v + w_e R_e`` for stored ``terms`` (a dict with :data:`TERMS`)."""
    missing = [name for name in TERMS if name not in terms]
    if missing:
        raise ValueError(f"terms lacks {missing}")
    values = np.array([terms[name] for name in TERMS], dtype=float)
    return float(np.dot(RewardWeights.of(weights).as_array(), values))
