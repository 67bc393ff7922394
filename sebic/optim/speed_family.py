"""Speed families: the optimal gait of a leg at each speed, by continuation from a known gait.

:func:`speed_family` starts from a gait at ``v0`` and walks up and down the requested speeds
(:func:`~sebic.optim.continuation.continue_gaits` on ``v_ref``: each speed warm-started from its
neighbour, smaller steps towards a speed that fails, the remaining speeds on that side reported as
failed, with the reason, when even those fail). Each row holds the gait's
``E_t``, stance fraction, friction demand and peak vertical force (of the contact force, and of the
ground's own with the force-bearing stance), largest Floquet multiplier and the cost of transport.

Cost of transport: the actuators' net work per stride over body weight times distance,
``actuation_work / (BW * stride_length)`` (dimensionless; it can be below zero where the pulses
take energy out).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sebic.model import validation as check
from sebic.optim.baseline import BaselineOptions, Gait
from sebic.optim.continuation import continue_gaits

#: Columns of :attr:`SpeedFamily.rows`, in order.
COLUMNS = (
    "v_ref",
    "ok",
    "effort",
    "stance_fraction",
    "peak_friction",
    "peak_grf_bw",
    "ground_friction",
    "peak_ground_bw",
    "bearing_fraction",
    "max_multiplier",
    "cost_of_transport",
    "message",
)


@dataclass(frozen=True)
class SpeedFamily:
    """The gaits of one leg over ``speeds`` (m/s): ``rows`` (one dict per speed, :data:`COLUMNS`
    plus ``impact_state``/``theta`` lists, None when failed), ``profile`` and ``wall_time`` (s)."""

    profile: str | None
    rows: tuple[dict, ...]
    wall_time: float

    def column(self, name: str) -> np.ndarray:
        return np.array([r[name] for r in self.rows])

    def ok_rows(self) -> list[dict]:
        return [r for r in self.rows if r["ok"]]

    def to_dict(self) -> dict:
        return {"profile": self.profile, "wall_time": self.wall_time, "columns": list(COLUMNS), "rows": list(self.rows)}

    @classmethod
    def from_dict(cls, data: dict) -> SpeedFamily:
        return cls(data.get("profile"), tuple(data["rows"]), float(data["wall_time"]))


def _row(v: float, gait: Gait) -> dict:
    if not gait.ok:
        out = dict.fromkeys(COLUMNS, math.nan)
        return {**out, "v_ref": v, "ok": False, "message": gait.message, "impact_state": None, "theta": None}
    m = gait.metrics
    cot = m["actuation_work"] / (gait.leg.body_weight * m["stride_length"]) if m["stride_length"] else math.nan
    return {
        "v_ref": v,
        "ok": True,
        "effort": m["effort"],
        "stance_fraction": m["stance_fraction"],
        "peak_friction": m["peak_friction"],
        "peak_grf_bw": m["peak_grf_bw"],
        "ground_friction": m.get("ground_friction", math.nan),
        "peak_ground_bw": m.get("peak_ground_bw", math.nan),
        "bearing_fraction": m.get("bearing_fraction", math.nan),
        "max_multiplier": gait.max_multiplier,
        "cost_of_transport": cot,
        "message": gait.polish.get("message", "ok"),
        "impact_state": gait.impact_state.tolist(),
        "theta": gait.theta.tolist(),
    }


def speed_family(
    start: Gait,
    speeds: Sequence[float],
    *,
    options: BaselineOptions | None = None,
    min_step: float = 0.025,
    progress: bool = False,
) -> SpeedFamily:
    """The optimal gait of ``start.leg`` at each of ``speeds`` (m/s), continued from ``start``.

    ``options`` (default: ``start.options``) set the method, limits and iterations; their ``v_ref``
    is replaced per speed. Rows come in the order of ``speeds``.
    """
    if not isinstance(start, Gait) or not start.ok:
        raise ValueError("speed_family needs an ok Gait to start from")
    values = [check.positive("speed_family", "speeds", v) for v in speeds]
    if not values:
        raise ValueError("speed_family: no speeds given")
    t0 = time.perf_counter()

    def report(v: float, gait: Gait) -> None:
        if progress:
            state = f"ok, E_t {gait.metrics['effort']:.2f}" if gait.ok else gait.message
            print(f"[speed family] {v:.2f} m/s: {state}", flush=True)

    gaits = continue_gaits(
        start,
        "v_ref",
        values,
        start_value=float(start.options.v_ref),
        options=options,
        min_step=min_step,
        report=report,
    )
    rows = {v: _row(v, g) for v, g in gaits.items()}
    return SpeedFamily(start.profile, tuple(rows[v] for v in values), time.perf_counter() - t0)
