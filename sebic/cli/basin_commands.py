"""The basin study: ``basins``."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated

import typer

from sebic.cli.app import app
from sebic.cli.contract import (
    InputError,
    check_jobs_option,
    command_contract,
    load_profile,
    reading,
    refuse_shipped_policies,
    study_gait,
    writing,
)
from sebic.cli.options import OVERWRITE_HELP, PROFILE_HELP, JobsOption, SchedulerOption
from sebic.outputs import OutputFolder

#: Default ``--controllers``: the shipped basins' (``sebic.analysis.basins.DEFAULT_CONTROLLERS``).
DEFAULT_CONTROLLERS = "open-loop,lqr,rl"


def _specs(text: str) -> list[str]:
    """``--controllers`` as a list of specs (``InputError`` for an empty one or a repeat)."""
    specs = [s.strip() for s in text.split(",")]
    if not specs or any(not s for s in specs):
        raise InputError(f"--controllers must be a comma-separated list of controllers, got {text!r}")
    keys = [s.lower() for s in specs]
    repeated = sorted({s for s in keys if keys.count(s) > 1})
    if repeated:
        raise InputError(f"--controllers names {', '.join(repeated)} more than once")
    return specs


@app.command()
@command_contract
def basins(
    out: Annotated[Path, typer.Option("--out", help="Output directory (created).")] = Path("runs/basins"),
    profile: Annotated[str, typer.Option("--profile", help=PROFILE_HELP)] = "paper",
    controllers: Annotated[
        str,
        typer.Option(
            "--controllers",
            help="Comma-separated controllers: registered names (open-loop, lqr, ...; rl: the profile's shipped "
            "policy, rl-push: its push-trained one) or policy files (.pt).",
        ),
    ] = DEFAULT_CONTROLLERS,
    samples: Annotated[
        int, typer.Option("--samples", help="Perturbed touchdowns, equal counts per radius (at least one each).")
    ] = 2000,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the sampling (non-negative).")] = 0,
    gait_file: Annotated[
        Path | None,
        typer.Option(
            "--gait",
            help="Gait JSON of the profile to perturb instead of its baseline, on the gait's own leg (e.g. "
            "sebic optimise --max-peak-bw's); the shipped policies, made for the baseline's leg, are refused.",
        ),
    ] = None,
    jobs: JobsOption = 2,
    scheduler: SchedulerOption = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bars.")] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", help=OVERWRITE_HELP)] = False,
) -> None:
    """Basins of attraction: the share of perturbed touchdowns around the gait's fixed point from which
    each controller returns within 30 strides, per radius, and the largest returning radius along each
    impact-state axis; writes basins.json and figures/.

    Exit codes: 0 done, 2 a bad option or --out, a controller that cannot be loaded or does not walk,
    or an unreachable scheduler (no results written).
    """
    from sebic.analysis.basins import DEFAULT_RADII, BasinSampling, compute_basins, profile_controllers, summary_lines
    from sebic.report.basin_figures import write_figures

    n_jobs, scheduler = check_jobs_option(jobs, scheduler)
    specs = _specs(controllers)
    if samples < len(DEFAULT_RADII):
        raise InputError(f"--samples must be at least {len(DEFAULT_RADII)} (one per radius), got {samples}")
    if seed < 0:
        raise InputError(f"--seed must be a non-negative integer, got {seed}")
    sampling = BasinSampling(samples=samples, seed=seed)
    prof = load_profile(profile)
    gait = study_gait(prof, gait_file)
    options = {"profile": prof.name, "controllers": ",".join(specs), "samples": samples, "seed": seed}
    options["gait"] = str(gait_file) if gait_file is not None else None
    folder = OutputFolder(out, "basins", overwrite=overwrite, options=options)
    with reading("--controllers"):
        refuse_shipped_policies(gait_file, specs)
        ctrls = profile_controllers(prof, specs, gait)
    if not quiet:
        typer.echo(
            f"basins ({prof.name}): {', '.join(c.name for c in ctrls)} from {samples} touchdowns on radii "
            f"{', '.join(f'{r:g}' for r in sampling.radii)} and 12 rays, "
            f"{'on ' + scheduler if scheduler else f'{n_jobs} job(s)'}",
            err=True,
        )
    with reading(kinds=(ValueError, OSError, TimeoutError)):  # a controller that falls, an unreachable scheduler
        results = compute_basins(
            prof, ctrls, sampling, gait=gait, n_jobs=n_jobs, scheduler=scheduler, progress=not quiet
        )
    if gait_file is not None:
        results = dataclasses.replace(results, gait=gait_file.name)
    with folder, writing(out):
        stage = folder.stage
        staged = [results.save(stage / "basins.json"), *write_figures(results, stage / "figures")]
        paths = [folder.final(p) for p in staged]
        folder.commit()
    for line in summary_lines(results):
        typer.echo(line)
    typer.echo(f"wrote {len(paths)} files to {out}: {', '.join(str(p.relative_to(out)) for p in paths)}")
