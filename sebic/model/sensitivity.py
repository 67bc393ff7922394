"""Sensitivities of the stride map ``s_next = S(s, theta)`` by central finite differences.

The stride map's numerical version is smooth between discrete changes (events are located
continuously inside steps, so event times move smoothly with the inputs); central differences
over one batched call of ``2 * (6 + 6) + 1`` strides give its Jacobians. Steps are relative to each
input's scale (angles and rates for ``s``, the action bounds' span for ``theta``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sebic.model import validation as check
from sebic.model.leg import Leg
from sebic.model.results import StrideResult

#: Stride metrics whose derivatives are returned beside the state's, in this order.
METRIC_NAMES = ("stride_time", "stride_length", "mean_velocity", "int_actuation", "int_hip_surface")


@dataclass(frozen=True)
class StrideJacobian:
    """Jacobians at ``(s, theta)``: ``A = dS/ds`` (6, 6), ``B = dS/dtheta`` (6, 6), and the metrics'
    (``len(METRIC_NAMES)``, 6) each; ``nominal`` is the stride at the point itself; ``ok`` is
    False when any perturbed stride did not end ``ok`` (the Jacobians are then not valid)."""

    A: np.ndarray
    B: np.ndarray
    metrics_ds: np.ndarray
    metrics_dtheta: np.ndarray
    nominal: StrideResult
    ok: bool


def _metrics(r: StrideResult) -> np.ndarray:
    return np.array([getattr(r, n) for n in METRIC_NAMES])


def stride_jacobian(
    leg: Leg, impact_state: np.ndarray, theta: np.ndarray, *, rel_step: float = 1e-5
) -> StrideJacobian:
    """Central-difference Jacobians of the stride map and its metrics at ``(impact_state, theta)``."""
    s = check.vector("impact_state", impact_state, 6)
    th = check.vector("theta", theta, 6)
    step_s = rel_step * np.maximum(np.abs(s), 1.0)
    span = leg.actuation.bounds.high - leg.actuation.bounds.low
    step_t = rel_step * np.maximum(np.where(span > 0, span, 1.0), np.abs(th))
    steps = np.concatenate([step_s, step_t])
    base = np.concatenate([s, th])
    pts = [base]
    for i in range(12):
        for sign in (1.0, -1.0):
            p = base.copy()
            p[i] += sign * steps[i]
            pts.append(p)
    pts_arr = np.array(pts)
    results = leg.strides(pts_arr[:, :6], pts_arr[:, 6:])
    nominal = results[0]
    ok = all(r.ok for r in results)
    cols, mcols = [], []
    for i in range(12):
        rp, rm = results[1 + 2 * i], results[2 + 2 * i]
        cols.append((rp.impact_state - rm.impact_state) / (2 * steps[i]))
        mcols.append((_metrics(rp) - _metrics(rm)) / (2 * steps[i]))
    J = np.column_stack(cols)
    M = np.column_stack(mcols)
    return StrideJacobian(A=J[:, :6], B=J[:, 6:], metrics_ds=M[:, :6], metrics_dtheta=M[:, 6:], nominal=nominal, ok=ok)
