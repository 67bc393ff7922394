"""Both profiles' speed families (0.5 to 2.5 m/s in steps of 0.1, continued from the shipped
baseline) against the target of 3 minutes on 2 cores, as ``sebic family`` runs them and ``make
baseline`` made the shipped families (the walks in two processes, 10 outer iterations per speed;
the realisable one with its 16 and 12 BW branches started from the shipped frontier's rows), with
the time in units of one warm single-speed re-solve measured in the same run and the E_t of each
speed against the shipped family's."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from sebic import profiles
from sebic.optim import BaselineOptions, load_baseline, optimise_gait
from sebic.optim.gain_schedule import load_speed_family
from sebic.optim.speed_family import SpeedFamily, speed_family
from sebic.report.shipped import load_frontier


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
    _against_shipped(fam, "paper")
    _realisable(speeds)


def _against_shipped(fam: SpeedFamily, profile: str) -> None:
    shipped = {r["v_ref"]: r["effort"] for r in load_speed_family(profile).ok_rows()}
    diffs = [r["effort"] / shipped[r["v_ref"]] - 1 for r in fam.ok_rows() if r["v_ref"] in shipped]
    same = sum(abs(d) <= 1e-9 for d in diffs)
    print(
        f"E_t against the shipped family (speed_family_{profile}.json): {len(diffs)} speeds in both, {same} equal "
        f"to 1e-9, relative difference from {min(diffs):+.1e} to {max(diffs):+.1e}"
    )


def _realisable(speeds: list[float]) -> None:
    p = profiles.load("realisable")
    gait = p.baseline_gait()
    opts = dataclasses.replace(gait.options, max_iter=10)
    done = optimise_gait(gait.leg, gait.options, guess=(gait.impact_state, gait.theta))  # the family's start
    t = time.perf_counter()
    optimise_gait(gait.leg, dataclasses.replace(opts, v_ref=1.4), guess=(done.impact_state, done.theta))
    warm = time.perf_counter() - t
    front = load_frontier("realisable")
    fam = speed_family(gait, speeds, options=opts, peak_caps=(16.0, 12.0), frontier=front, n_jobs=2)
    print("== speed family (realisable profile, peak caps 16 and 12 BW) ==")
    print(f"warm re-solve 1.5 -> 1.4 m/s (reference unit): {warm:.2f} s")
    print(
        f"{len(speeds)} speeds, {len(fam.ok_rows())} gaits found: {fam.wall_time:.1f} s = {fam.wall_time / warm:.0f} "
        "warm re-solves (2 processes, 10 iterations per speed; target <= 180 s)"
    )
    _against_shipped(fam, "realisable")
