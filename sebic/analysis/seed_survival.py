"""The robustness of each seed's policy, for the statistics over seeds.

:func:`seed_survival` runs the robustness study (:func:`~sebic.analysis.robustness.compute_robustness`)
on each seed's ``policy.pt`` of a multi-seed training (``sebic train --seeds``) around the
profile's baseline, as the shipped robustness studies do, and condenses it per seed with
:func:`robustness_record`:

============== ==============================================================================
``survival``   share of all pushes survived (the paper's cases both ways and the pulse sweep)
``recovery``   share of the vanishing pushes (paper and sweep) after which the policy *recovers*:
               returns to its own undisturbed gait (:attr:`CaseResult.recovery`)
``sweep_*``    the same two shares over the pulse sweep alone (issue targets: >= 95 %, >= 90 %)
``speed_kept`` share of the vanishing pushes after which the run's last strides walk within
               :data:`SPEED_TOLERANCE` of the protocol's v_ref (a fall counts as not kept)
``table3``     the paper's cases: key, direction, survived, recovery and settled strides,
               final velocity (m/s)
============== ==============================================================================

A policy that does not walk undisturbed survives nothing: every share is 0 and ``table3`` is
empty. :func:`with_survival` adds the records and the IQM and interval of each share to the
aggregate (``seeds.json``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sebic.analysis.robustness import RobustnessResults, compute_robustness
from sebic.control import resolve
from sebic.optim import Gait
from sebic.rl.seed_statistics import seed_statistics
from sebic.rl.seeds import seed_dir

#: Relative speed band of ``speed_kept``: ``|v - v_ref| <= SPEED_TOLERANCE * v_ref``.
SPEED_TOLERANCE = 0.05
#: The shares of a record, in the order the report shows them.
ROBUSTNESS_SHARES = ("survival", "recovery", "sweep_survival", "sweep_recovery", "speed_kept")


def _share(flags: list[bool]) -> float:
    return float(sum(flags) / len(flags)) if flags else math.nan


def robustness_record(results: RobustnessResults, controller: str = "RL") -> dict[str, Any]:
    """``controller``'s record of ``results`` (the module's table; shares in [0, 1], None where the
    study has no such push, e.g. the sweep's shares of a study without a sweep). ``ValueError`` if
    the results hold no case of ``controller``."""
    paper = [c for c in results.cases if c.controller == controller]
    sweep = [] if results.sweep is None else [c for c in results.sweep.cases if c.controller == controller]
    if not paper and not sweep:
        raise ValueError(f"robustness results hold no case of controller {controller!r}")
    every = paper + sweep
    vanishing = [c for c in every if c.push.vanishing]
    v_ref = results.protocol.v_ref
    kept = [
        c.survived and math.isfinite(c.final_velocity) and abs(c.final_velocity - v_ref) <= SPEED_TOLERANCE * v_ref
        for c in vanishing
    ]
    rows = [r for r in results.table3_rows() if r.controller == controller]
    by_key = {(c.push.key, "+x" if c.push.amplitude >= 0 else "-x"): c for c in paper}
    return {
        "survival": _plain(_share([c.survived for c in every])),
        "recovery": _plain(_share([c.recovery is not None for c in vanishing])),
        "sweep_survival": _plain(_share([c.survived for c in sweep])),
        "sweep_recovery": _plain(_share([c.recovery is not None for c in sweep if c.push.vanishing])),
        "speed_kept": _plain(_share(kept)),
        "table3": [
            {
                "key": r.key,
                "direction": r.direction,
                "survived": r.survived,
                "recovery": r.recovery,
                "settled": r.settled,
                "final_velocity": _plain(by_key[(r.key, r.direction)].final_velocity),
            }
            for r in rows
        ],
    }


def _plain(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def fallen_record() -> dict[str, Any]:
    """The record of a policy that does not walk from the baseline's fixed point: every share 0."""
    return {**dict.fromkeys(ROBUSTNESS_SHARES, 0.0), "table3": []}


def seed_survival(
    aggregate: Mapping[str, Any], out_dir: str | Path, gait: Gait, *, quick: bool = False, n_jobs: int = 1
) -> dict[int, dict[str, Any]]:
    """The :func:`robustness_record` per seed of ``aggregate`` (its policies in
    ``out_dir/seed-N/policy.pt``), under the default or the ``quick`` robustness protocol around ``gait``."""
    records: dict[int, dict[str, Any]] = {}
    for seed in aggregate["seeds"]:
        controller = resolve(seed_dir(out_dir, int(seed)) / "policy.pt", gait=gait)
        try:
            results = compute_robustness([controller], quick, gait=gait, n_jobs=n_jobs)
        except ValueError:  # the policy does not walk from the baseline's fixed point
            records[int(seed)] = fallen_record()
            continue
        records[int(seed)] = robustness_record(results, controller.name)
    return records


def with_survival(
    aggregate: Mapping[str, Any], records: Mapping[int, Mapping[str, Any]], protocol: str
) -> dict[str, Any]:
    """``aggregate`` with ``survival`` (seed -> rate, JSON keys), every seed's ``robustness`` record,
    the ``survival_protocol`` and its ``statistics`` recomputed with the IQM and interval of each of
    :data:`ROBUSTNESS_SHARES`."""
    out = dict(aggregate)
    out["survival"] = {str(s): float(r["survival"]) for s, r in sorted(records.items())}
    out["robustness"] = {str(s): dict(r) for s, r in sorted(records.items())}
    out["survival_protocol"] = protocol
    stats = seed_statistics(aggregate["summaries"], extra=shares_by_seed(records))
    out["statistics"] = {k: None if v is None else v.to_dict() for k, v in stats.items()}
    return out


def shares_by_seed(records: Mapping[int, Mapping[str, Any]]) -> dict[str, dict[int, float]]:
    """``{share: {seed: value}}`` of :data:`ROBUSTNESS_SHARES` from per-seed records (a share that is
    None or missing, as in a study without a sweep or an older one, gives NaN)."""
    return {
        name: {int(s): math.nan if r.get(name) is None else float(r[name]) for s, r in records.items()}
        for name in ROBUSTNESS_SHARES
    }
