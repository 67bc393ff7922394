"""The robustness survival rate of each seed's policy, for the statistics over seeds.

:func:`seed_survival` runs the robustness study (:func:`~sebic.analysis.robustness.compute_robustness`)
on each seed's ``policy.pt`` of a multi-seed training (``sebic train --seeds``) around the
profile's baseline, as the shipped robustness studies do, and takes the share of its cases (the
paper's pushes both ways and the pulse sweep) the policy survived
(:func:`~sebic.rl.seed_statistics.survival_rate`). A policy that does not walk undisturbed
survives nothing: its rate is 0. :func:`with_survival` adds the rates and their IQM and interval
to the aggregate (``seeds.json``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sebic.analysis.robustness import compute_robustness
from sebic.control import resolve
from sebic.optim import Gait
from sebic.rl.seed_statistics import seed_statistics, survival_rate
from sebic.rl.seeds import seed_dir


def seed_survival(
    aggregate: Mapping[str, Any], out_dir: str | Path, gait: Gait, *, quick: bool = False, n_jobs: int = 1
) -> dict[int, float]:
    """Survival rate (0-1) per seed of ``aggregate`` (its policies in ``out_dir/seed-N/policy.pt``),
    under the default or the ``quick`` robustness protocol around ``gait``."""
    rates: dict[int, float] = {}
    for seed in aggregate["seeds"]:
        controller = resolve(seed_dir(out_dir, int(seed)) / "policy.pt", gait=gait)
        try:
            results = compute_robustness([controller], quick, gait=gait, n_jobs=n_jobs)
        except ValueError:  # the policy does not walk from the baseline's fixed point
            rates[int(seed)] = 0.0
            continue
        rates[int(seed)] = survival_rate(results.to_dict(), controller.name)
    return rates


def with_survival(aggregate: Mapping[str, Any], rates: Mapping[int, float], protocol: str) -> dict[str, Any]:
    """``aggregate`` with ``survival`` (seed -> rate, JSON keys), the ``survival_protocol`` and its
    ``statistics`` recomputed with the survival rate's IQM and interval."""
    out = dict(aggregate)
    out["survival"] = {str(s): float(r) for s, r in sorted(rates.items())}
    out["survival_protocol"] = protocol
    stats = seed_statistics(aggregate["summaries"], dict(rates))
    out["statistics"] = {k: None if v is None else v.to_dict() for k, v in stats.items()}
    return out
