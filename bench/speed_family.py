"""The paper profile's speed family (0.5 to 2.5 m/s in steps of 0.1, continued from the shipped
baseline) against the target of 3 minutes on 2 cores (the walks up and down from 1.5 m/s in two
processes and 10 outer iterations per speed, as ``sebic family`` runs them and ``make baseline``
made the shipped family), with the time in units of one warm single-speed re-solve measured in the
same run."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from sebic.optim import BaselineOptions, load_baseline, optimise_gait
from sebic.optim.gain_schedule import load_speed_family
from sebic.optim.speed_family import speed_family


def main() -> None:
    gait = load_baseline()
    optimise_gait(gait.leg, BaselineOptions(v_ref=1.6), guess=(gait.impact_state, gait.theta))  # load once
    t = time.perf_counter()
    optimise_gait(gait.leg, BaselineOptions(v_ref=1.6), guess=(gait.impact_state, gait.theta))
    warm = time.perf_counter() - t
    speeds = [round(float(v), 1) for v in np.arange(0.5, 2.51, 0.1)]
    fam = speed_family(gait, speeds, options=dataclasses.replace(gait.options, max_iter=10), n_jobs=2)
    n_ok = len(fam.ok_rows())
    print("== speed family (paper profile) ==")
    print(f"warm re-solve 1.5 -> 1.6 m/s (reference unit): {warm:.2f} s")
    print(
        f"{len(speeds)} speeds, {n_ok} gaits found: {fam.wall_time:.1f} s = {fam.wall_time / warm:.0f} warm re-solves "
        f"({fam.wall_time / len(speeds):.1f} s per speed, 2 processes, 10 iterations per speed; target <= 180 s)"
    )
    shipped = {r["v_ref"]: r["effort"] for r in load_speed_family("paper").ok_rows()}
    diffs = [abs(r["effort"] / shipped[r["v_ref"]] - 1) for r in fam.ok_rows() if r["v_ref"] in shipped]
    print(f"E_t against the shipped family (speed_family_paper.json): max relative difference {max(diffs):.1e}")
