"""Tracking a speed schedule: a controller asked for one speed after another, stride by stride.

A *speed-aware* controller is a stride controller (:mod:`sebic.control.controllers`) with a
``set_v_ref(v)`` method: the gain-scheduled baseline (:class:`ScheduledFeedback`) and a
speed-conditioned policy (:class:`sebic.rl.policy.PolicyController` of a 7-D policy) are.

:func:`track_speeds` starts at the fixed point of the schedule's gait at the first speed and runs
``strides_per_speed`` strides at each speed of ``speeds`` in turn, with the reference changed at
the touchdown that starts each segment. Per segment it reports:

- ``settle``: strides until the stride's mean forward velocity (touchdown to touchdown) is within
  ``tolerance * v_ref`` of the reference and stays there to the segment's end; 0 when the first
  stride already is, ``None`` when the last stride is not (never settled);
- ``effort``: the mean E_t (N s/m) over the settled strides, beside ``optimum``, the speed family's
  E_t at the speed nearest (:meth:`~sebic.optim.gain_schedule.GainSchedule.effort`);
- ``ground_friction``: the largest ground friction demand of the segment's strides.

A stride that fails ends the run (``termination`` names its status); the segments it did not reach
have ``settle`` ``None``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sebic.control.controllers import validate_controller
from sebic.model import Leg
from sebic.model import validation as check
from sebic.optim.gain_schedule import GainSchedule

#: The issue's schedule: 1.0 -> 1.8 -> 1.2 m/s, 20 strides each.
DEFAULT_SCHEDULE: tuple[float, ...] = (1.0, 1.8, 1.2)
DEFAULT_STRIDES_PER_SPEED = 20
#: Settled means within 5 % of the reference speed.
DEFAULT_TOLERANCE = 0.05


@dataclass
class ScheduledFeedback:
    """The gain-scheduled baseline as a speed-aware stride controller: at reference speed ``v_ref``
    the LQR feedback of the schedule's gait nearest it (:class:`~sebic.optim.gain_schedule.GainSchedule`)."""

    schedule: GainSchedule
    v_ref: float = 1.5
    name: str = "gain schedule"

    def __post_init__(self) -> None:
        if not isinstance(self.schedule, GainSchedule):
            raise ValueError(f"ScheduledFeedback.schedule must be a GainSchedule, got {type(self.schedule).__name__}")
        self.set_v_ref(self.v_ref)

    def set_v_ref(self, v_ref: float) -> None:
        """Act for reference speed ``v_ref`` (m/s) from the next stride on."""
        self.v_ref = check.positive("ScheduledFeedback", "v_ref", v_ref)

    def actions(self, states: np.ndarray) -> np.ndarray:
        """Actions (n, 6) for impact states (n, 6) at the current ``v_ref``."""
        return self.schedule.action(check.batch("ScheduledFeedback.actions: states", states, 6), self.v_ref)


def settle_strides(velocities: np.ndarray, v_ref: float, tolerance: float = DEFAULT_TOLERANCE) -> int | None:
    """Strides before ``velocities`` (k,) enter ``|v - v_ref| <= tolerance * v_ref`` for good: the
    smallest ``j`` with every ``velocities[j:]`` within; ``None`` when the last one is not (or k = 0)."""
    v = np.asarray(velocities, dtype=float)
    inside = np.abs(v - v_ref) <= tolerance * v_ref
    if v.size == 0 or not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    return 0 if outside.size == 0 else int(outside[-1]) + 1


@dataclass(frozen=True)
class SpeedTracking:
    """One controller's run over a speed schedule: per stride ``v_ref``, ``velocity`` (mean forward
    velocity, m/s), ``effort`` (E_t, N s/m), ``ground_friction`` (k,); per segment (one per speed of
    ``speeds``) ``settle``, ``effort_settled``, ``optimum`` and ``peak_friction``; ``termination``
    ("" when every stride ran)."""

    controller: str
    speeds: tuple[float, ...]
    strides_per_speed: int
    tolerance: float
    v_ref: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    ground_friction: np.ndarray
    termination: str
    settle: tuple[int | None, ...]
    effort_settled: tuple[float, ...]
    optimum: tuple[float, ...]
    peak_friction: tuple[float, ...]

    @property
    def completed(self) -> bool:
        """Whether every stride of the schedule ran (no termination)."""
        return not self.termination

    def segments(self) -> list[dict[str, Any]]:
        """One JSON-ready dict per speed: ``v_ref``, ``settle``, ``final_velocity``, ``effort``,
        ``optimum``, ``effort_ratio`` and ``peak_ground_friction``."""
        out = []
        for i, v in enumerate(self.speeds):
            seg = self.velocity[i * self.strides_per_speed : (i + 1) * self.strides_per_speed]
            e, opt = self.effort_settled[i], self.optimum[i]
            out.append(
                {
                    "v_ref": v,
                    "settle": self.settle[i],
                    "final_velocity": float(seg[-1]) if seg.size else math.nan,
                    "effort": e,
                    "optimum": opt,
                    "effort_ratio": e / opt if math.isfinite(e) and opt > 0 else math.nan,
                    "peak_ground_friction": self.peak_friction[i],
                }
            )
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "controller": self.controller,
            "speeds": list(self.speeds),
            "strides_per_speed": self.strides_per_speed,
            "tolerance": self.tolerance,
            "termination": self.termination,
            "segments": self.segments(),
            "v_ref": self.v_ref.tolist(),
            "velocity": self.velocity.tolist(),
            "effort": self.effort.tolist(),
            "ground_friction": self.ground_friction.tolist(),
        }


#: The printed columns of a segment (:func:`segment_cells`) and their digits.
CELL_DIGITS: dict[str, int] = {
    "final_velocity": 3,
    "effort": 2,
    "optimum": 2,
    "effort_ratio": 3,
    "peak_ground_friction": 3,
}


def segment_cells(segment: dict[str, Any]) -> list[str]:
    """A segment of :meth:`SpeedTracking.segments` as printed cells: ``v_ref``, ``settle`` ("never"
    when it did not), then :data:`CELL_DIGITS`' entries ("-" where not a finite number)."""
    settle = "never" if segment["settle"] is None else str(segment["settle"])
    cells = [f"{segment['v_ref']:.2f}", settle]
    for key, digits in CELL_DIGITS.items():
        value = segment[key]
        cells.append(f"{value:.{digits}f}" if value is not None and math.isfinite(value) else "-")
    return cells


def check_schedule(speeds: Sequence[float], schedule: GainSchedule, owner: str = "speeds") -> tuple[float, ...]:
    """``speeds`` as a tuple of positive floats within the schedule's range; ``ValueError`` naming
    ``owner`` otherwise (a speed the speed family does not cover)."""
    values = tuple(check.positive(owner, "speed", v) for v in speeds)
    if not values:
        raise ValueError(f"{owner}: no speeds given")
    low, high = schedule.range
    outside = [v for v in values if not low - 1e-9 <= v <= high + 1e-9]
    if outside:
        raise ValueError(f"{owner}: {outside} m/s outside what the speed family covers here, [{low}, {high}] m/s")
    return values


def track_speeds(
    controller: Any,
    speeds: Sequence[float] = DEFAULT_SCHEDULE,
    *,
    schedule: GainSchedule,
    leg: Leg,
    strides_per_speed: int = DEFAULT_STRIDES_PER_SPEED,
    tolerance: float = DEFAULT_TOLERANCE,
) -> SpeedTracking:
    """Run the speed-aware ``controller`` over ``speeds`` (see the module docstring) on ``leg``.

    ``schedule`` gives the start (its fixed point at the first speed) and each speed's optimum.
    ``ValueError`` for a controller without ``set_v_ref``, speeds outside the schedule's range or
    a bad count or tolerance.
    """
    controller = validate_controller(controller)
    if not callable(getattr(controller, "set_v_ref", None)):
        raise ValueError(f"controller {controller.name!r} is not speed-aware (it has no set_v_ref)")
    values = check_schedule(speeds, schedule)
    n = check.integer("track_speeds", "strides_per_speed", strides_per_speed, 1)
    tol = check.real("track_speeds", "tolerance", tolerance, low=0.0, high=1.0)
    bounds = leg.actuation.bounds
    s = schedule.fixed_point(values[0])
    t0 = 0.0
    rows: list[tuple[float, float, float, float]] = []
    termination = ""
    for v in values:
        controller.set_v_ref(v)
        for _ in range(n):
            theta = bounds.clip(np.asarray(controller.actions(s[None, :]), dtype=float).reshape(6))
            result = leg.stride(s, theta, t0=t0)
            if not result.ok:
                termination = result.status.label
                break
            rows.append((v, result.mean_velocity, result.effort, result.ground_friction))
            s, t0 = np.asarray(result.impact_state, dtype=float), t0 + result.stride_time
        if termination:
            break
    table = np.array(rows, dtype=float).reshape(-1, 4)
    settle, effort, peak = [], [], []
    for i, v in enumerate(values):
        seg = table[i * n : (i + 1) * n]
        k = settle_strides(seg[:, 1], v, tol) if len(seg) == n else None
        settle.append(k)
        effort.append(float(np.mean(seg[k:, 2])) if k is not None else math.nan)
        peak.append(float(np.max(seg[:, 3])) if len(seg) else math.nan)
    return SpeedTracking(
        controller.name,
        values,
        n,
        tol,
        table[:, 0],
        table[:, 1],
        table[:, 2],
        table[:, 3],
        termination,
        tuple(settle),
        tuple(effort),
        tuple(schedule.effort(v) for v in values),
        tuple(peak),
    )
