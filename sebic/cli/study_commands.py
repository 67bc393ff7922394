"""Studies and the report: ``robustness``, ``report``."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated

import typer

from sebic.cli.app import app
from sebic.cli.contract import (
    INPUT_ERRORS,
    InputError,
    check_jobs_option,
    command_contract,
    describe_error,
    load_profile,
    readable_file,
    reading,
    refuse_shipped_policies,
    study_gait,
    writing,
)
from sebic.cli.options import OVERWRITE_HELP, PROFILE_HELP, JobsOption, SchedulerOption
from sebic.outputs import OutputFolder


@app.command()
@command_contract
def robustness(
    out: Annotated[Path, typer.Option("--out", help="Output directory (created).")] = Path("runs/robustness"),
    profile: Annotated[str, typer.Option("--profile", help=PROFILE_HELP)] = "paper",
    quick: Annotated[
        bool,
        typer.Option(
            "--quick", help="The quick protocol (33 strides, 12 pulses, limits to 0.02 BW): seconds instead of minutes."
        ),
    ] = False,
    jobs: JobsOption = 2,
    scheduler: SchedulerOption = None,
    policy: Annotated[
        str | None,
        typer.Option(
            "--policy",
            help="RL policy file (.pt with its .json) to test "
            "beside the baselines; default: the shipped policy (skipped with a note if there is "
            "none); 'none': the baselines only.",
        ),
    ] = None,
    cases_only: Annotated[
        bool,
        typer.Option(
            "--cases-only",
            help="The paper's cases both ways alone: no pulse sweep, no constant-push limits (for controllers "
            "that search at every decision under a push, e.g. oracle).",
        ),
    ] = False,
    controllers: Annotated[
        str,
        typer.Option(
            "--controllers",
            help="Controllers to test, comma-separated: registry names (open-loop, lqr, mpc, lookahead; oracle: the "
            "lookahead told the push; planner: the oracle planning each vanishing push's whole recovery; observer: the "
            "lookahead estimating the push from its own last stride; guarded: the observer with a speed guard) and the "
            "profile's shipped policies (rl, rl-push: trained on with the push stage); the RL policy of --policy "
            "comes after them (by default the shipped one, unless rl is named here).",
        ),
    ] = "open-loop,lqr",
    gait_file: Annotated[
        Path | None,
        typer.Option(
            "--gait",
            help="Gait JSON of the profile to push instead of its baseline, on the gait's own leg (e.g. "
            "a co-designed one from sebic optimise --codesign); the shipped policies, made for the baseline's "
            "leg, are then left out unless --policy names one.",
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bars.")] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", help=OVERWRITE_HELP)] = False,
) -> None:
    """Robustness to horizontal pushes at the hip: the paper's Table 3 cases both ways, a pulse sweep and
    the constant-push limits, for the open loop, the LQR stride feedback (or the --controllers chosen)
    and the RL policy; writes
    robustness.json, table3.csv, pulse_sweep.csv, push_limits.csv and figures/.

    Exit codes: 0 done, 2 a bad option or --out, a policy file that cannot be loaded or does not walk,
    or an unreachable scheduler (no results written).
    """
    from sebic.analysis.profile_controllers import profile_controllers
    from sebic.analysis.robustness import compute_robustness, save_results, summary_lines
    from sebic.report.robustness_figures import write_figures

    n_jobs, scheduler = check_jobs_option(jobs, scheduler)
    prof = load_profile(profile)
    gait = study_gait(prof, gait_file)
    if gait_file is not None:
        policy = "none" if policy is None else policy
    names = [n.strip() for n in controllers.split(",") if n.strip()]
    with reading("--controllers"):
        refuse_shipped_policies(gait_file, names)
        chosen = list(profile_controllers(prof, names, gait))
    options = {"profile": prof.name, "quick": quick, "policy": policy, "controllers": ",".join(names)}
    options["cases_only"] = cases_only
    options["gait"] = str(gait_file) if gait_file is not None else None
    folder = OutputFolder(out, "robustness", overwrite=overwrite, options=options)
    named_rl = "rl" in (n.lower() for n in names)
    rl = None if named_rl and policy is None else _robustness_policy(policy, prof, gait)
    if rl is not None:
        chosen.append(rl)
    with reading(kinds=(ValueError, OSError, TimeoutError)):  # a policy that falls, an unreachable scheduler
        results = compute_robustness(
            chosen, quick, gait=gait, cases_only=cases_only, n_jobs=n_jobs, scheduler=scheduler, progress=not quiet
        )
    if gait_file is not None:
        results = dataclasses.replace(results, gait=gait_file.name)
    with folder, writing(out):
        stage = folder.stage
        staged = save_results(results, stage) + write_figures(results, stage / "figures")
        paths = [folder.final(p) for p in staged]
        folder.commit()
    for line in summary_lines(results):
        typer.echo(line)
    typer.echo(f"wrote {len(paths)} files to {out}: {', '.join(str(p.relative_to(out)) for p in paths)}")


def _robustness_policy(policy: str | None, prof, gait):  # sebic.profiles.Profile, sebic.optim.Gait
    """The RL controller of ``sebic robustness --policy``: None for 'none' or a missing shipped policy."""
    from sebic.control import resolve

    if policy is not None and policy.strip().lower() == "none":
        return None
    if policy is None:
        try:
            controller = resolve(prof.policy_path(), gait=gait)
            prof.check(getattr(controller, "meta", {}).get("profile"), f"the {prof.name} profile's policy")
            return controller
        except FileNotFoundError as exc:  # the shipped policy is optional here
            typer.echo(
                f"note: no shipped RL policy ({exc}); running the baselines only. `make policy` trains "
                "and installs it; --policy PATH tests another one.",
                err=True,
            )
            return None
        except INPUT_ERRORS as exc:
            raise InputError(f"the shipped RL policy: {describe_error(exc)}") from None
    with reading(f"--policy {policy}"):
        controller = resolve(readable_file(Path(policy), "--policy", missing_ok=True), gait=gait)
        prof.check(getattr(controller, "meta", {}).get("profile"), f"policy {policy}")
        return controller


@app.command()
@command_contract
def report(
    out: Annotated[Path, typer.Option("--out", help="Output folder.")] = Path("report"),
    retrain: Annotated[
        bool,
        typer.Option(
            "--retrain",
            help="Train the policy anew (warm start from the baseline, "
            "tens of minutes) instead of re-evaluating the shipped one.",
        ),
    ] = False,
    jobs: Annotated[
        int, typer.Option("--jobs", help="Unused: the report reads the shipped studies (kept for scripts).")
    ] = 2,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress lines.")] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", help=OVERWRITE_HELP)] = False,
) -> None:
    """Write the report: report/index.html (self-contained) and report/report.md with figures.

    Both profiles side by side, from the shipped artefacts in sebic/data only (baselines, policies,
    speed families, frontier, robustness and basin studies), re-simulated and re-evaluated (about a
    minute); --retrain trains the paper profile's policy first (into OUT/training, a resumable run
    directory).

    Exit codes: 0 written, 2 a bad option or --out (checked first; nothing written).
    """
    from sebic.report.build import build_report

    n_jobs, _ = check_jobs_option(jobs)
    options = {"retrain": retrain, "jobs": n_jobs}
    folder = OutputFolder(out, "report", overwrite=overwrite, options=options, owned=("training",))
    with folder, writing(out):
        staged = build_report(out, progress=not quiet, retrain=retrain, n_jobs=n_jobs, stage=folder.stage)
        paths = [folder.final(p) for p in staged]
        folder.commit()
    typer.echo(f"wrote {paths[1]} and {paths[0]} ({len(paths) - 2} figures)")
