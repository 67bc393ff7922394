"""The realisable profile's constrained baseline (SQP on the fixed-point family): cold from the
profile's start and warm at another speed, in seconds and in AD stride Jacobians measured in the
same run (the polish's unit of work), and the cost of the stability bound's check on that gait."""

from __future__ import annotations

import time

from sebic import profiles
from sebic.optim import optimise_gait
from sebic.optim.recovery import RecoveryBound


def main() -> None:
    p = profiles.load("realisable")
    leg, spec = p.leg, p.gait
    s0, th0 = spec.start()
    leg.stride_jacobian(s0, th0)  # build and load once
    t = time.perf_counter()
    for _ in range(3):
        leg.stride_jacobian(s0, th0)
    jac = (time.perf_counter() - t) / 3
    t = time.perf_counter()
    g = optimise_gait(leg, spec.options(), guess=(s0, th0))
    cold = time.perf_counter() - t
    t = time.perf_counter()
    g14 = optimise_gait(leg, spec.options(v_ref=1.4), guess=(g.impact_state, g.theta)) if g.ok else g
    warm = time.perf_counter() - t
    print("== constrained baseline (realisable profile) ==")
    print(f"AD stride Jacobian (reference unit): {jac * 1e3:.0f} ms")
    print(
        f"cold, from the profile's start: {cold:6.1f} s = {cold / jac:5.0f} Jacobians, ok={g.ok}, "
        f"E_t {g.metrics.get('effort', float('nan')):.3f}, stance {g.metrics.get('stance_fraction', float('nan')):.3f}"
        "  (target <= 10 s)"
    )
    print(
        f"warm, v_ref 1.5 -> 1.4:         {warm:6.1f} s = {warm / jac:5.0f} Jacobians, ok={g14.ok}, "
        f"E_t {g14.metrics.get('effort', float('nan')):.6f}  (target <= 1 s; {g14.polish.get('message', '')})"
    )
    for v in (1.3, 1.35, 1.45, 1.55):  # the active-set walk's cost varies with the speed
        t = time.perf_counter()
        gv = optimise_gait(leg, spec.options(v_ref=v), guess=(g.impact_state, g.theta)) if g.ok else g
        dt = time.perf_counter() - t
        e_t = gv.metrics.get("effort", float("nan"))
        print(f"warm, v_ref 1.5 -> {v}:        {dt:6.1f} s, ok={gv.ok}, E_t {e_t:.6f} ({gv.polish.get('message', '')})")
    if g.ok:  # the stability bound: 12 pushed starts, 30 strides each, one batched call per stride
        t = time.perf_counter()
        passes = RecoveryBound().violation(leg, g.impact_state, g.theta) is None
        rec = time.perf_counter() - t
        print(f"recovery bound check on the gait: {rec:6.2f} s = {rec / jac:5.0f} Jacobians, passes={passes}")
