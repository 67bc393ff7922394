"""Baseline-gait solve times: the default gait from the default guess, a warm-started re-solve at
another speed, and the collocation NLP; each also in units of one AD stride Jacobian measured in
the same run (the optimiser's unit of work)."""

from __future__ import annotations

import time

from sebic.model import Leg
from sebic.optim import BaselineOptions, optimise_gait
from sebic.optim.baseline import DEFAULT_GUESS


def main() -> None:
    leg = Leg()
    leg.stride_jacobian(*DEFAULT_GUESS)  # build and load once
    t = time.perf_counter()
    for _ in range(5):
        leg.stride_jacobian(*DEFAULT_GUESS)
    jac = (time.perf_counter() - t) / 5

    t = time.perf_counter()
    g = optimise_gait(leg)
    cold = time.perf_counter() - t
    t = time.perf_counter()
    g16 = optimise_gait(leg, BaselineOptions(v_ref=1.6), guess=(g.impact_state, g.theta))
    warm = time.perf_counter() - t

    t = time.perf_counter()
    col = optimise_gait(leg, BaselineOptions(method="collocation"))
    col_time = time.perf_counter() - t
    print("== baseline optimiser ==")
    print(f"AD stride Jacobian (reference unit): {jac * 1e3:.0f} ms")
    print(
        f"default gait, default guess (simulator method): {cold:6.2f} s = {cold / jac:5.0f} Jacobians, "
        f"{g.polish['iterations']} outer iterations, E_t {g.metrics['effort']:.3f}  (target <= 10 s)"
    )
    print(
        f"warm re-solve v_ref 1.5 -> 1.6:                {warm:6.2f} s = {warm / jac:5.0f} Jacobians, "
        f"ok={g16.ok}, E_t {g16.metrics.get('effort', float('nan')):.3f}  (target <= 2 s)"
    )
    c = col.collocation
    print(
        f"collocation method (simulated kick -> NLP continuation -> optimum -> polish): {col_time:6.1f} s, "
        f"{c.get('iterations')} IPOPT iterations, collocated E_t {c.get('objective', float('nan')):.2f}, "
        f"collocated vs simulated next impact state {c.get('simulated_mismatch', float('nan')):.3f}, "
        f"polish {col.polish.get('iterations')} Newton steps -> E_t {col.metrics.get('effort', float('nan')):.2f}, "
        f"max |lambda| {col.max_multiplier:.4f}"
    )
