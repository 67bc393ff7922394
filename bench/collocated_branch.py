"""The scheduled collocation's branch over each profile's speed family, against the shipped one.

From the cold collocated gait at 1.5 m/s, :class:`~sebic.optim.collocated_branch.CollocatedBranch`
walks (paper profile) up to 2.5 m/s and, from a second cold solve, down to 0.5 m/s in steps of
0.1 m/s, each speed from the last gait found; on the realisable profile only down (:data:`WALKS`).
Per speed: the time, whether the step was warm (the re-solve on the same NLP) or the cold path (and
why), and ``E_t`` against the shipped speed family (``sebic/data/speed_family_PROFILE.json``, the
simulator method's continuation in speed). Every gait here is polished onto a fixed point of the
simulator, so a lower ``E_t`` than the family's is a better gait of the same simulator.
"""

from __future__ import annotations

import json
import time
from importlib.resources import files

import numpy as np

from sebic import profiles
from sebic.optim.collocated_branch import CollocatedBranch
from sebic.optim.collocation_options import CollocationOptions

UP = tuple(np.round(np.arange(1.6, 2.51, 0.1), 2))
DOWN = tuple(np.round(np.arange(1.4, 0.49, -0.1), 2))
#: The walks per profile. The realisable optimum's branch ends near 1.55 m/s, where its ground friction
#: demand leaves the limit (the shipped family's faster gaits are on another branch).
WALKS = {"paper": (UP, DOWN), "realisable": (DOWN,)}


def _walk(name: str) -> None:
    print(f"== scheduled collocation along the speed family ({name} profile) ==")
    prof = profiles.load(name)
    rows = json.loads(files("sebic.data").joinpath(f"speed_family_{name}.json").read_text())["rows"]
    family = {round(r["v_ref"], 2): r for r in rows if r["ok"]}
    options = prof.gait.options(method="collocation", collocation=CollocationOptions(contact="scheduled"))
    warm_times, cold_times, diffs, failed = [], [], [], []
    for speeds in WALKS[name]:
        t = time.perf_counter()
        branch = CollocatedBranch.start(prof.leg, options, guess=prof.gait.start())
        print(f"  cold start at 1.5 m/s: {time.perf_counter() - t:.1f} s, ok={branch.gait.ok}")
        if not branch.gait.ok:
            continue
        for v in speeds:
            t = time.perf_counter()
            gait = branch.at(float(v))
            dt = time.perf_counter() - t
            warm = bool(gait.collocation.get("warm"))
            ref = family.get(float(v))
            line = f"  {v:.1f} m/s {dt:6.2f} s {'warm' if warm else 'cold'} ok={gait.ok}"
            if gait.ok and ref is not None:
                d = gait.metrics["effort"] / ref["effort"] - 1
                diffs.append((float(v), d))
                line += f", E_t {gait.metrics['effort']:.4f} vs family {ref['effort']:.4f} ({100 * d:+.2f} %)"
            if not gait.ok:
                failed.append(float(v))
            if not warm:
                line += f" [{gait.collocation.get('warm_failure')}]"
                cold_times.append(dt)
            else:
                warm_times.append(dt)
            print(line)
    d = np.array([x for _, x in diffs]) if diffs else np.full(1, np.nan)
    lower = [v for v, x in diffs if x < -0.01]
    span = f"median {np.median(warm_times):.2f} s, at most {max(warm_times):.2f} s" if warm_times else "none"
    print(
        f"  {len(warm_times)} warm steps ({span}; "
        f"target <= 1 s), {len(cold_times)} cold ({sum(cold_times):.0f} s in all), {len(failed)} speeds without a gait "
        f"{failed}; E_t against the family from {100 * d.min():+.2f} % to {100 * d.max():+.2f} %, "
        f"more than 1 % lower at {lower}"
    )


def main() -> None:
    for name in WALKS:
        _walk(name)
