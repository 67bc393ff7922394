"""``sebic report``: assemble the report from its sections and write it."""

from __future__ import annotations

import platform
import time
from datetime import UTC, datetime
from importlib.metadata import version
from pathlib import Path
from typing import Any

from sebic.analysis.robustness import compute_robustness
from sebic.control import baseline_controllers
from sebic.model import Leg
from sebic.optim import load_baseline
from sebic.report.baseline_section import add_baseline_section
from sebic.report.document import Document
from sebic.report.model_section import add_model_section
from sebic.report.passive_section import add_passive_section
from sebic.report.profile_section import add_profile_section
from sebic.report.rl_figures import load_training_logs, read_training_log
from sebic.report.rl_section import add_rl_section, resolve_policy
from sebic.report.robustness_section import add_robustness_section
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


def _policy_step(
    doc: Document,
    out_dir: Path,
    policy: PolicyController | str | Path | None,
    retrain: bool,
    progress: bool,
    state: dict[str, Any],
) -> dict[str, float]:
    """Load the policy into ``state`` (``controller``, ``where``, ``logs``); with ``retrain``, train it first."""
    if retrain:
        run_dir = Path(out_dir) / "training"
        result = train_phases(TrainingConfig(), progress=progress, out_dir=run_dir)
        policy = result.best_policy
        if policy is None:
            policy = PolicyController(result.model.policy, load_baseline().leg.actuation.bounds)
        # The retrained (warm-start) run replaces the shipped warm log; the shipped cold log stays for comparison.
        state["logs"] = {**load_training_logs(), "warm": read_training_log(run_dir / "training.json")}
    state["controller"], state["where"] = resolve_policy(policy)
    if retrain:
        state["where"] = f"retrained for this report into `{Path(out_dir) / 'training'}`"
    return {}


def _robustness_step(
    doc: Document, controller: PolicyController | None, n_jobs: int, progress: bool
) -> dict[str, float]:
    """The robustness section for open loop, LQR and (if it walks) the policy; returns the study's timings."""
    ctrls: list[Any] = list(baseline_controllers().values())
    note = ""
    results = None
    if controller is not None:
        try:
            results = compute_robustness([*ctrls, controller], False, n_jobs=n_jobs, progress=progress)
        except ValueError as exc:
            note = f"**The learned policy is left out of this study:** {exc}."
    else:
        note = "**The learned policy is left out of this study:** no trained policy could be loaded."
    if results is None:
        results = compute_robustness(ctrls, False, n_jobs=n_jobs, progress=progress)
    before = len(doc.blocks)
    timings = add_robustness_section(doc, results)
    if note:
        doc.blocks.insert(before + 1, note)  # right after the section's heading and protocol
    return {**{f"study: {k}": v for k, v in results.timings.items()}, **timings}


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

    ``policy``: the learned policy (a controller or a ``.pt`` path; default the shipped
    ``sebic/data/policy.pt``); ``retrain``: train a new one first (the full warm-start
    :class:`~sebic.rl.training.TrainingConfig`, into ``out_dir/training``, tens of minutes) and use
    it instead; ``n_jobs``: worker processes of the robustness study.
    """
    leg = leg or Leg()
    doc = Document(out_dir=Path(out_dir), title="sebic report")
    doc.add(
        "Event-based impulsive control of a planar hopping leg: the symbolic model, its simulator, "
        "the trajectory-optimisation baseline, the TD3 policy, and their robustness to pushes."
    )
    t = time.perf_counter()
    state: dict[str, Any] = {"logs": None}
    steps = [
        ("model", lambda: add_model_section(doc, leg)),
        ("baseline", lambda: add_baseline_section(doc)),
        ("profiles", lambda: add_profile_section(doc)),
        ("survey", lambda: add_survey_section(doc)),
        ("passive", lambda: add_passive_section(doc)),
        ("policy", lambda: _policy_step(doc, Path(out_dir), policy, retrain, progress, state)),
        ("rl", lambda: add_rl_section(doc, state["controller"], state["logs"])),
        ("robustness", lambda: _robustness_step(doc, state["controller"], n_jobs, progress)),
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
