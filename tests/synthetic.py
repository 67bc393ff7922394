"""Synthetic stride results for tests of what is computed from a stride (rewards, the env's bookkeeping)."""

from __future__ import annotations

import numpy as np

from sebic.model import Status, StrideResult


def synthetic_stride(**changes: object) -> StrideResult:
    """An ok stride: 0.5 m at 1.2 m/s, no hip-surface push, E_t = 10 / 0.5 = 20 N s/m; ``changes`` override fields."""
    fields = dict(
        status=Status.OK,
        impact_state=np.zeros(6),
        state=np.zeros(8),
        stride_time=0.4,
        stance_time=0.1,
        stride_length=0.5,
        mean_velocity=1.2,
        int_actuation=10.0,
        int_hip_surface=0.0,
        actuation_work=0.0,
        peak_friction=0.5,
        peak_grf=100.0,
        peak_actuation=1000.0,
        events=4,
    )
    fields.update(changes)
    return StrideResult(**fields)
