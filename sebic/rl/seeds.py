"""Training one configuration on several seeds: one resumable run directory per seed, dispatched in parallel.

Layout of ``out_dir`` (written by :func:`train_seeds`)::

    seed-N/                a :class:`~sebic.rl.checkpoints.RunDirectory` of seed N (checkpoints,
                           logs, policy.pt, training.json: exactly a single run's)
    seed-N/seed_summary.json   that seed's summary (:func:`seed_summary`)
    seeds.json             every seed's summary and the statistics over the seeds
                           (:func:`sebic.rl.seed_statistics.seed_statistics`)

The seeds run as tasks of :class:`sebic.parallel.Executor` (local joblib processes, or a Dask
cluster, whose workers must see ``out_dir`` on a shared file system: each writes its seed's run
directory there), one seed per worker with one torch thread. Each seed's config is the given one with its
``seed`` and ``torch_threads = 1``, so a seed's run is the same whichever worker or how many
workers train it, and equals ``train_phases`` of that config. Calling again with the same
``out_dir`` and config resumes: a finished seed is read back from its checkpoints, an interrupted
one resumes after its last finished stage, a new one starts; the result equals an uninterrupted run.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sebic.control.controllers import Feedback
from sebic.control.evaluation import evaluate_controller
from sebic.control.rewards import PAPER_TERMS, PHASES
from sebic.optim import Gait
from sebic.parallel import Executor, check_jobs
from sebic.rl.checkpoints import write_atomically
from sebic.rl.config import TrainingConfig, TrainingResult
from sebic.rl.seed_statistics import CURVE_METRICS, FINAL_METRICS, TARGET_SHARE, seed_statistics, strides_to_return
from sebic.rl.training import check_inputs, train_phases

#: A seed's run directory inside ``out_dir``.
SEED_DIR = "seed-{seed}"
#: A seed's summary inside its run directory.
SUMMARY = "seed_summary.json"
#: The aggregate of all seeds inside ``out_dir``.
AGGREGATE = "seeds.json"
#: Keys of the final evaluation kept in a summary (besides :data:`FINAL_METRICS`).
FINAL_EXTRA = ("phase", "end", "strides", "requested", "termination", "mean_velocity", "friction_demand", "targets")


def check_seeds(seeds: object) -> tuple[int, ...]:
    """``seeds`` as a sorted tuple of distinct non-negative ints; ``ValueError`` naming ``seeds`` otherwise."""
    if isinstance(seeds, str | bytes) or not isinstance(seeds, Sequence) or not seeds:
        raise ValueError(f"seeds must be a non-empty sequence of non-negative integers, got {seeds!r}")
    bad = [s for s in seeds if isinstance(s, bool) or not isinstance(s, int) or s < 0]
    if bad:
        raise ValueError(f"seeds must be non-negative integers, got {bad[0]!r}")
    repeated = sorted({s for s in seeds if list(seeds).count(s) > 1})
    if repeated:
        raise ValueError(f"seeds repeat {repeated}")
    return tuple(sorted(int(s) for s in seeds))


def seed_config(config: TrainingConfig, seed: int) -> TrainingConfig:
    """The config one seed trains with: ``config`` with ``seed`` and one torch thread."""
    return dataclasses.replace(config, seed=seed, torch_threads=1)


def seed_dir(out_dir: str | Path, seed: int) -> Path:
    return Path(out_dir) / SEED_DIR.format(seed=seed)


def seed_summary(result: TrainingResult, seed: int, profile: str, target: float | None = None) -> dict[str, Any]:
    """A seed's summary (JSON-ready): ``seed``, ``profile``; ``final``: the evaluation of the run's
    policy (``policy.pt``, the last phase's best evaluated policy; :data:`FINAL_METRICS` and
    :data:`FINAL_EXTRA`), or of the last policy when there is none; ``curve``: every periodic
    evaluation, in order (``phase``, ``end`` (strides), ``strides`` run, ``survived``, :data:`CURVE_METRICS`);
    per phase its ``strides`` and ``plateau``; ``seconds``: the phases' wall time plus the warm start's
    (demonstrations, actor cloning, critic warm-up; kept across resumes); ``demo_strides``: the
    demonstrations'. Each curve point
    holds its ``phase3_return`` (its terms under phase 3's weights), and with a ``target`` return
    per stride ``final`` holds ``strides_to_95`` (:func:`~sebic.rl.seed_statistics.strides_to_return`)."""
    curve = [
        {
            "phase": e["phase"],
            "end": e["end"],
            "strides": e["strides"],
            "survived": e["termination"] is None and e["strides"] == e["requested"],
            **{m: e[m] for m in CURVE_METRICS},
            "phase3_return": float(np.dot(PHASES[3], [e[f"mean_{t}"] for t in PAPER_TERMS])),
        }
        for p in result.phases
        for e in p.evaluations
    ]
    if result.best_policy is not None:
        meta = json.loads(Path(result.best_policy).with_suffix(".json").read_text())
        evaluation = meta["evaluation"]
        if "speeds" in evaluation:  # speed-conditioned: the run at the middle speed, as its evaluation rows hold
            runs = list(evaluation["speeds"].values())
            evaluation = runs[len(runs) // 2]
        final = {**evaluation, "phase": meta["phase"], "end": meta["end"], "source": "policy.pt"}
    else:
        last = result.phases[-1].evaluations[-1]
        final = {**last, "source": "last evaluation"}
    out = {
        "seed": seed,
        "profile": profile,
        "final": {k: final.get(k) for k in (*FINAL_METRICS, *FINAL_EXTRA, "source")},
        "curve": curve,
        "phases": [{"phase": p.phase, "strides": p.strides, "plateau": p.plateau} for p in result.phases],
        "parameters": result.parameters,
        "demo_strides": result.demo_strides,
        "seconds": sum(p.seconds for p in result.phases) + result.warm_start_seconds,
    }
    if target is not None:  # None (JSON null) when no evaluation reached it
        n = strides_to_return(out, target)
        out["final"]["strides_to_95"] = n if math.isfinite(n) else None
    return out


def baseline_return(gait: Gait, v_ref: float) -> float:
    """The phase-3 return per stride of ``gait``'s LQR stride feedback over 100 strides from its fixed
    point: the reference of the warm-start measure (:func:`~sebic.rl.seed_statistics.strides_to_return`)."""
    ev = evaluate_controller(Feedback(gait.controller()), 100, gait=gait, v_ref=v_ref, weights=3)
    return float(np.mean(ev.returns))


def train_seed(
    config: TrainingConfig, seed: int, phases: tuple[int, ...], gait: Gait, out_dir: str, target: float | None = None
) -> dict[str, Any]:
    """Train (or resume) ``seed`` in ``out_dir/seed-N``; write and return its summary (one worker's task;
    ``target``: the warm-start measure's return per stride, see :func:`seed_summary`)."""
    folder = seed_dir(out_dir, seed)
    result = train_phases(seed_config(config, seed), phases=phases, gait=gait, out_dir=folder)
    summary = seed_summary(result, seed, gait.profile or "paper", target)
    write_atomically(folder / SUMMARY, json.dumps(summary, indent=1) + "\n")
    return summary


def train_seeds(
    config: TrainingConfig | None,
    seeds: Sequence[int],
    out_dir: str | Path,
    *,
    phases: Sequence[int] = (1, 2, 3),
    gait: Gait | None = None,
    n_jobs: int = 1,
    scheduler: str | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Train ``config`` on each of ``seeds`` (see the module docstring); returns what ``seeds.json`` holds:
    ``profile``, ``seeds``, ``phases``, ``config`` (without its seed), ``summaries`` (one per seed, in
    seed order) and ``statistics`` (:func:`~sebic.rl.seed_statistics.seed_statistics`, as dicts).

    Every input (config, phases, gait, seeds, ``n_jobs`` / ``scheduler``) is checked before anything
    is written. The seeds train in ``n_jobs`` local processes or on the Dask ``scheduler``'s workers.
    """
    config, phases, gait = check_inputs(config, phases, gait)
    seeds = check_seeds(seeds)
    n_jobs, scheduler = check_jobs(n_jobs, scheduler, owner="train_seeds.n_jobs")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out_dir {out} exists and is not a directory")
    baseline = baseline_return(gait, config.env.v_ref)
    tasks = [(config, s, phases, gait, str(out), TARGET_SHARE * baseline) for s in seeds]
    with Executor(min(n_jobs, len(seeds)) if n_jobs > 0 else n_jobs, scheduler, progress=progress) as ex:
        summaries = ex.map(train_seed, tasks, desc="seeds")
    base = seed_config(config, seeds[0]).to_dict()
    del base["seed"]

    aggregate = {
        "profile": gait.profile or "paper",
        "seeds": list(seeds),
        "phases": list(phases),
        "config": base,
        "baseline_return": baseline,
        "summaries": summaries,
        "statistics": {k: None if v is None else v.to_dict() for k, v in seed_statistics(summaries).items()},
    }
    write_atomically(out / AGGREGATE, json.dumps(aggregate, indent=1) + "\n")
    return aggregate
