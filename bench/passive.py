"""The default passive-design sweep (``sebic passive``): wall time on 2 cores against one baseline
solve measured in the same run (target: at least 25 designs in at most 3 minutes)."""

from __future__ import annotations

import time

from sebic.model import Leg
from sebic.optim import optimise_gait
from sebic.optim.passive_designs import DEFAULT_GRID, evaluate_designs


def main() -> None:
    t = time.perf_counter()
    optimise_gait(Leg())
    one = time.perf_counter() - t
    t = time.perf_counter()
    table = evaluate_designs(DEFAULT_GRID, n_jobs=2, progress=False)
    wall = time.perf_counter() - t
    print("== passive-design sweep ==")
    print(
        f"{len(table)} designs, {len(table.ok_rows())} feasible, {wall:.1f} s on 2 jobs (target <= 180 s); "
        f"one cold baseline solve {one:.1f} s; sweep = {wall / one:.1f} cold solves "
        f"({wall / len(table):.2f} s per design)"
    )
