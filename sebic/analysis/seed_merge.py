"""One seed study from two: seeds of the same configuration trained in separate runs.

``sebic train --seeds`` writes one aggregate (``seeds.json``) per run. Seeds train independently
and reproduce bit for bit (a seed's run is the same whichever worker, or run, trains it), so seeds
0-3 trained in one run and seed 4 in another are the study of seeds 0-4. :func:`merge_studies`
checks that the two aggregates are of one configuration (profile, phases, config, the baseline's
return, the survival protocol), that no seed repeats, and recomputes the statistics over all the
seeds (:func:`~sebic.rl.seed_statistics.seed_statistics`, with the robustness shares when both
studies carry every seed's record, else the survival rate alone). A study whose final policies
were re-measured after training (``remeasured``) keeps its note, and ``remeasured_seeds`` names
its seeds.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from sebic.analysis.seed_survival import shares_by_seed
from sebic.rl.config import TrainingConfig
from sebic.rl.seed_statistics import seed_statistics

#: Fields the two studies must share exactly (``config`` as the configuration it reads as today:
#: a field added since a study was trained holds its default there).
SAME = ("profile", "phases", "config", "survival_protocol")


def _config(study: Mapping[str, Any]) -> dict[str, Any]:
    try:
        return TrainingConfig.from_dict({**study["config"], "seed": 0}).to_dict()
    except (TypeError, ValueError) as exc:
        raise ValueError(f"a study's config does not read as a TrainingConfig: {exc}") from None


def merge_studies(first: Mapping[str, Any], second: Mapping[str, Any]) -> dict[str, Any]:
    """The aggregate of ``first``'s and ``second``'s seeds (both ``seeds.json`` dicts); ``ValueError``
    naming the field where they are not of one configuration, or the seeds both hold."""
    for name, study in (("first", first), ("second", second)):
        missing = [k for k in ("seeds", "summaries", "baseline_return", *SAME) if k not in study]
        if missing:
            raise ValueError(f"the {name} study is not a seed study with survival: missing {missing}")
    for key in SAME:
        a, b = (_config(first), _config(second)) if key == "config" else (first[key], second[key])
        if a != b:
            diff = [k for k in a if a[k] != b.get(k)] if key == "config" else []
            raise ValueError(f"the studies differ in {key}: " + (f"fields {diff}" if diff else f"{a!r} against {b!r}"))
    b1, b2 = float(first["baseline_return"]), float(second["baseline_return"])
    if not math.isclose(b1, b2, rel_tol=1e-12, abs_tol=1e-12):
        raise ValueError(f"the studies differ in baseline_return: {b1!r} against {b2!r}")
    both = sorted(set(first["seeds"]) & set(second["seeds"]))
    if both:
        raise ValueError(f"both studies hold seed(s) {both}")
    summaries = sorted([*first["summaries"], *second["summaries"]], key=lambda s: int(s["seed"]))
    seeds = [int(s["seed"]) for s in summaries]
    if seeds != sorted(int(s) for s in [*first["seeds"], *second["seeds"]]):
        raise ValueError("a study's summaries do not match its seeds")
    survival = {**first.get("survival", {}), **second.get("survival", {})}
    out = {k: v for k, v in first.items() if k not in ("robustness", "remeasured", "remeasured_seeds")}
    out["config"] = {k: v for k, v in _config(first).items() if k != "seed"}
    out |= {"seeds": seeds, "summaries": summaries, "survival": {str(s): survival[str(s)] for s in seeds}}
    records = {**first.get("robustness", {}), **second.get("robustness", {})}
    if set(records) == {str(s) for s in seeds}:
        out["robustness"] = {str(s): records[str(s)] for s in seeds}
        extra = shares_by_seed({int(s): r for s, r in records.items()})
    else:
        extra = {"survival": {int(s): float(v) for s, v in survival.items()}}
    stats = seed_statistics(summaries, extra=extra)
    out["statistics"] = {k: None if v is None else v.to_dict() for k, v in stats.items()}
    remeasured = [(study, _remeasured_seeds(study)) for study in (first, second)]
    remeasured = [(study, seeds) for study, seeds in remeasured if seeds]
    if remeasured:
        out["remeasured"] = "; ".join(f"seeds {seeds}: {study['remeasured']}" for study, seeds in remeasured)
        out["remeasured_seeds"] = sorted(s for _, seeds in remeasured for s in seeds)
    out["merged"] = [list(first["seeds"]), list(second["seeds"])]
    return out


def _remeasured_seeds(study: Mapping[str, Any]) -> list[int]:
    """The seeds of ``study`` whose final policies were re-measured (all of them unless it names them)."""
    if not study.get("remeasured"):
        return []
    own = [int(s) for s in study["seeds"]]
    return [s for s in own if s in {int(t) for t in study.get("remeasured_seeds", own)}]
