"""``sebic report``: assemble the report from its sections and write it."""

from __future__ import annotations

import platform
import time
from collections.abc import Mapping
from datetime import UTC, datetime
from importlib.metadata import version
from pathlib import Path
from typing import Any

from sebic import profiles
from sebic.model import Leg
from sebic.optim import load_baseline
from sebic.report.baseline_section import add_baseline_section
from sebic.report.basin_section import add_basin_section
from sebic.report.claims import ProfileEvidence, claims_markdown
from sebic.report.document import Document
from sebic.report.frontier_section import add_frontier_section
from sebic.report.model_section import add_model_section
from sebic.report.passive_section import add_passive_section
from sebic.report.profile_section import add_profile_section
from sebic.report.rl_figures import LOG_NAMES, load_training_logs, read_training_log
from sebic.report.rl_section import add_rl_section, resolve_policy
from sebic.report.robustness_section import add_shipped_robustness
from sebic.report.seed_section import add_seed_section
from sebic.report.shipped import ProfileArtefacts, evidence, gather
from sebic.report.speed_tracking_section import add_speed_tracking_section
from sebic.report.survey_section import add_survey_section
from sebic.rl.config import TrainingConfig
from sebic.rl.policy import PolicyController
from sebic.rl.training import train_phases


def metadata_section(timings: dict[str, float]) -> str:
    """Versions, machine and timings of this build, as Markdown."""
    v = {
        name: version(name)
        for name in ("sebic", "casadi", "sympy", "numpy", "scipy", "torch", "stable-baselines3", "gymnasium")
    }
    rows = [
        "| item | value |",
        "|---|---|",
        f"| built | {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')} |",
        f"| sebic | {v['sebic']} |",
        f"| python | {platform.python_version()} ({platform.machine()}) |",
        f"| casadi / sympy / numpy / scipy | {v['casadi']} / {v['sympy']} / {v['numpy']} / {v['scipy']} |",
        f"| torch / stable-baselines3 / gymnasium | {v['torch']} / {v['stable-baselines3']} / {v['gymnasium']} |",
    ]
    rows += [f"| time: {name} | {seconds:.2f} s |" for name, seconds in timings.items()]
    return "## Run metadata\n\n" + "\n".join(rows)


def _gather_step(
    out_dir: Path,
    policy: PolicyController | str | Path | None,
    retrain: bool,
    progress: bool,
    state: dict[str, Any],
) -> dict[str, float]:
    """Load every profile's shipped artefacts into ``state["artefacts"]`` (profile -> ProfileArtefacts)
    and the claims' evidence into ``state["evidence"]``; with ``retrain``, train the paper profile's
    policy first and use it (``policy``: one to use instead of the paper profile's shipped one)."""
    timings = {}
    if retrain:
        run_dir = Path(out_dir) / "training"
        result = train_phases(TrainingConfig(), progress=progress, out_dir=run_dir)
        policy = result.best_policy
        if policy is None:
            policy = PolicyController(result.model.policy, load_baseline().leg.actuation.bounds)
        # The retrained (warm-start) run replaces the shipped warm log; the shipped cold log stays for comparison.
        state["logs"] = {**load_training_logs(), "warm": read_training_log(run_dir / "training.json")}
    arts = {}
    for name in profiles.available():
        t = time.perf_counter()
        given = None
        if name == profiles.DEFAULT_PROFILE and policy is not None:
            given, where = resolve_policy(policy)
            if given is None:
                raise ValueError(f"the report's policy: {where}")
        arts[name] = gather(name, policy=given)
        if retrain and name == profiles.DEFAULT_PROFILE:
            arts[name].policy_note = f"retrained for this report into `{Path(out_dir) / 'training'}`"
        timings[f"{name}: load and evaluate"] = time.perf_counter() - t
        t = time.perf_counter()
        state.setdefault("evidence", {})[name] = evidence(arts[name])
        timings[f"{name}: claims evidence"] = time.perf_counter() - t
    state["artefacts"] = arts
    return timings


def add_claims_section(doc: Document, evidence: Mapping[str, ProfileEvidence]) -> dict[str, float]:
    """The paper's claims, each measured on each profile's shipped artefacts."""
    t = time.perf_counter()
    doc.add(
        "## The paper's claims, per profile\n\n"
        "Each claim of the paper measured on each profile's shipped artefacts (baseline gait, policy, robustness "
        "study; `sebic.report.claims`), with the definition used below the table. `paper`: the paper's literal "
        "external foot force; `realisable`: joint torques under hardware bounds, stance 30-60 %, ground friction "
        "demand <= 0.8. Forces say whether they are the ground's own (ground only) or the contact's (ground plus "
        "pulses).\n\n" + claims_markdown(list(evidence.values()))
    )
    return {"claims": time.perf_counter() - t}


def _rl_steps(doc: Document, state: dict[str, Any]) -> dict[str, float]:
    """The learned-policy section of each profile, from the shared evaluations."""
    timings: dict[str, float] = {}
    for name, art in state["artefacts"].items():
        default = name == profiles.DEFAULT_PROFILE
        logs = state["logs"] if default else None
        expected = tuple(LOG_NAMES) if default else (name,)
        if logs is None:
            logs = load_training_logs(expected)
        # without a loaded policy, the section says why from the file it looked for
        policy = (
            art.policy if art.policy is not None else Path("sebic/data") / (art.profile.policy or f"policy_{name}.pt")
        )
        got = add_rl_section(
            doc,
            policy,
            logs,
            art.gait,
            profile=name,
            evaluations=art.evaluations,
            expected_logs=expected,
            where=art.policy_note,
        )
        timings.update({f"{name}: {k}": v for k, v in got.items()})
    return timings


def build_report(
    out_dir: Path,
    leg: Leg | None = None,
    *,
    progress: bool = True,
    retrain: bool = False,
    policy: PolicyController | str | Path | None = None,
    n_jobs: int = 2,
    stage: Path | None = None,
) -> list[Path]:
    """Write ``report.md``, ``index.html`` and ``figures/`` into ``out_dir``; returns the paths written.

    ``stage``: write them there instead (``sebic report`` stages them and moves them into
    ``out_dir`` only when all are written); ``out_dir`` still holds the ``training`` run.

    ``policy``: the paper profile's learned policy (a controller or a ``.pt`` path; default the shipped
    ``sebic/data/policy.pt``); ``retrain``: train a new one first (the full warm-start
    :class:`~sebic.rl.training.TrainingConfig`, into ``out_dir/training``, tens of minutes) and use
    it instead; ``n_jobs``: unused (the robustness studies are read from ``sebic/data``), kept for
    the command line.
    """
    leg = leg or Leg()
    doc = Document(out_dir=Path(out_dir), title="sebic report")
    doc.add(
        "Event-based impulsive control of a planar hopping leg: the symbolic model, its simulator, "
        "the trajectory-optimisation baseline, the TD3 policy, and their robustness to pushes, for two profiles "
        "side by side: `paper` (the paper's literal external foot force) and `realisable` (joint torques, "
        "hardware bounds, stance 30-60 %, ground friction demand <= 0.8). Everything is read from the shipped "
        "artefacts in `sebic/data` and re-simulated; nothing is trained, optimised or studied at build time "
        "(`make baseline`, `make policy`, `make robustness`, `make basins` regenerate the artefacts)."
    )
    t = time.perf_counter()
    state: dict[str, Any] = {"logs": None}

    def arts() -> dict[str, ProfileArtefacts]:
        return state["artefacts"]

    steps = [
        ("artefacts", lambda: _gather_step(Path(out_dir), policy, retrain, progress, state)),
        ("claims", lambda: add_claims_section(doc, state["evidence"])),
        ("model", lambda: add_model_section(doc, leg)),
        (
            "profiles",
            lambda: add_profile_section(
                doc, {n: a.evaluations for n, a in arts().items()}, {n: a.family for n, a in arts().items()}
            ),
        ),
        ("baseline", lambda: add_baseline_section(doc, {n: a.gait for n, a in arts().items()})),
        ("survey", lambda: add_survey_section(doc)),
        ("passive", lambda: add_passive_section(doc)),
        (
            "frontier",
            lambda: add_frontier_section(
                doc, {n: (a.frontier, a.gait, a.codesigned_frontiers) for n, a in arts().items()}
            ),
        ),
        ("rl", lambda: _rl_steps(doc, state)),
        (
            "seeds",
            lambda: add_seed_section(
                doc, {n: a.seeds for n, a in arts().items()}, {n: a.seed_variants for n, a in arts().items()}
            ),
        ),
        ("speed tracking", lambda: add_speed_tracking_section(doc, {n: a.profile for n, a in arts().items()})),
        (
            "robustness",
            lambda: add_shipped_robustness(
                doc,
                {n: (a.robustness, a.profile.leg) for n, a in arts().items()},
                {n: (a.gait, a.robustness_codesign) for n, a in arts().items()},
                {n: a.robustness_oracle for n, a in arts().items()},
                {n: a.robustness_capped for n, a in arts().items()},
            ),
        ),
        (
            "basins",
            lambda: add_basin_section(
                doc, {n: a.basins for n, a in arts().items()}, {n: a.more_basins for n, a in arts().items()}
            ),
        ),
    ]
    timings: dict[str, float] = {}
    for name, step in steps:
        if progress:
            print(f"[report] {name} ...", flush=True)
        t_step = time.perf_counter()
        timings.update({f"{name}: {k}": v for k, v in (step() or {}).items()})
        timings[name] = time.perf_counter() - t_step
    timings["total"] = time.perf_counter() - t
    doc.add(metadata_section(timings))
    if stage is not None:
        doc.out_dir = Path(stage)
    return doc.write()
