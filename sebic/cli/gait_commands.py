"""Commands of the optimiser: ``optimise``, ``passive``, ``family``, ``frontier``."""

from __future__ import annotations

import contextlib
import math
from pathlib import Path
from typing import Annotated

import typer

from sebic.cli.app import app
from sebic.cli.contract import (
    InputError,
    check_jobs_option,
    command_contract,
    load_profile,
    non_negative_option,
    positive_option,
    readable_file,
    reading,
    writing,
)
from sebic.cli.options import (
    MIN_DAMPING_HELP,
    OVERWRITE_HELP,
    PROFILE_HELP,
    RECOVERY_HELP,
    Actuation,
    BoundSet,
    Contact,
    JobsOption,
    Method,
    SchedulerOption,
)
from sebic.outputs import MANIFEST, OutputFolder, atomic_path, atomic_write, check_file


@app.command()
@command_contract
def optimise(
    profile: Annotated[str, typer.Option("--profile", help=PROFILE_HELP)] = "paper",
    vref: Annotated[
        float | None, typer.Option("--vref", help="Mean forward speed (m/s; default: the profile's).")
    ] = None,
    out: Annotated[Path, typer.Option("--out", help="Gait JSON to write (only on success).")] = Path("baseline.json"),
    method: Annotated[Method, typer.Option("--method", help="Optimiser.")] = Method.simulator,
    contact: Annotated[
        Contact,
        typer.Option(
            "--contact",
            help="Collocation's stance: smoothed (one phase, smoothed friction) or scheduled (the simulator's "
            "own contact law segment by segment, from the simulator method's start; keeps stance, "
            "ground-friction and peak-force limits; polished onto the simulator's optimum by its SQP).",
        ),
    ] = Contact.smoothed,
    actuation: Annotated[
        Actuation | None, typer.Option("--actuation", help="How the pulses act (default: the profile's).")
    ] = None,
    bounds: Annotated[
        BoundSet | None,
        typer.Option(
            "--bounds", help="Action bounds (hardware: |A| <= 1.5 kN, pulses >= 10 ms; default: the profile's)."
        ),
    ] = None,
    codesign: Annotated[
        str,
        typer.Option(
            "--codesign", help="Passive parameters to co-design, e.g. k_hip,k_knee,b_hip,b_knee,rest_hip,rest_knee"
        ),
    ] = "",
    min_damping: Annotated[float, typer.Option("--min-damping", help=MIN_DAMPING_HELP)] = 0.0,
    recovery: Annotated[float | None, typer.Option("--recovery", help=RECOVERY_HELP)] = None,
    max_iter: Annotated[int, typer.Option("--max-iter", help="Outer iterations (simulator method).")] = 40,
    max_peak_bw: Annotated[
        float | None,
        typer.Option(
            "--max-peak-bw",
            help="Cap on the ground's own peak vertical force (BW, events included), on top of the profile's "
            "limits (simulator method; collocation --contact scheduled at its nodes).",
        ),
    ] = None,
    start: Annotated[
        str,
        typer.Option(
            "--start",
            help="Cold start: 'profile' (the profile's start) or 'survey' (the gait survey's fixed point for "
            "this actuation and bound set, sebic/data/gait_survey.json).",
        ),
    ] = "profile",
    figures: Annotated[bool, typer.Option("--figures/--no-figures", help="Write PNG figures beside OUT.")] = True,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress lines.")] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", help=OVERWRITE_HELP)] = False,
) -> None:
    """Find the baseline gait: an optimal periodic gait of the simulator, its multipliers and LQR gain.

    The profile gives the leg, the gait limits (the realisable profile's stance and friction limits
    make the simulator method a constrained SQP) and the cold start; --actuation or --bounds change
    the profile's leg (the gait then belongs to no profile, and starts from the survey's gait for
    that actuation and bound set). OUT and its figures folder OUT_figures/ are written together,
    only on success.

    Exit codes: 0 found, 1 no gait found (nothing written), 2 a bad option or --out (nothing written).
    """
    import dataclasses

    from sebic.model import ActionBounds
    from sebic.optim import BaselineOptions, optimise_gait
    from sebic.optim.collocation_options import CollocationOptions

    prof = load_profile(profile)
    vref = prof.gait.v_ref if vref is None else positive_option("--vref", vref)
    if max_iter < 1:
        raise InputError(f"--max-iter must be a positive integer, got {max_iter}")
    if start not in ("profile", "survey"):
        raise InputError(f"--start must be 'profile' or 'survey', got {start!r}")
    with reading():
        leg, guess, owner = prof.leg, prof.gait.start() if start == "profile" else None, prof.name
        if actuation is not None or bounds is not None:
            act = leg.actuation
            box = (
                act.bounds
                if bounds is None
                else ActionBounds.hardware()
                if bounds is BoundSet.hardware
                else ActionBounds()
            )
            model = act.model if actuation is None else actuation.value
            leg, guess, owner = leg.with_(actuation=dataclasses.replace(act, model=model, bounds=box)), None, None
        free = tuple(n.strip() for n in codesign.split(",") if n.strip())
        common = {"v_ref": vref, "method": method.value, "free_passive": free, "max_iter": max_iter}
        common.update(_stability_options(min_damping, recovery))
        if max_peak_bw is not None:
            common["max_peak_bw"] = positive_option("--max-peak-bw", max_peak_bw)
        if contact is Contact.scheduled and method is not Method.collocation:
            raise InputError("--contact scheduled applies to --method collocation only")
        if method is Method.collocation:
            common["collocation"] = CollocationOptions(contact=contact.value)
        scheduled = method is Method.collocation and contact is Contact.scheduled
        if prof.gait.limited and method is not Method.simulator and not scheduled:
            raise InputError(
                f"--method {method.value} cannot keep the {prof.name} profile's gait limits (stance, friction, "
                "peak force): the simulator method does, and so does --method collocation --contact scheduled"
            )
        if scheduled and recovery is not None:
            raise InputError("--method collocation cannot keep --recovery: the simulator method does")
        options = prof.gait.options(**common) if prof.gait.limited else BaselineOptions(**common)
    check_file(out, "--out")
    fig_dir = out.with_name(out.stem + "_figures")
    settings = {
        "profile": prof.name,
        "vref": vref,
        "method": method.value,
        "contact": contact.value,
        "actuation": leg.actuation.model,
        "out": out.name,
    }
    fig_folder = None
    if figures or (fig_dir.is_dir() and (fig_dir / MANIFEST).is_file()):
        # --no-figures clears the figures of an earlier run, which would not match the new gait
        fig_folder = OutputFolder(
            fig_dir, "optimise", overwrite=overwrite, options=settings, option=f"--out {out}: its figures folder"
        )
    gait = dataclasses.replace(optimise_gait(leg, options, guess=guess, progress=not quiet), profile=owner)
    if not gait.ok:
        typer.echo(f"FAILED: {gait.message}", err=True)
        raise typer.Exit(1)
    with writing(out), contextlib.ExitStack() as stack:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = stack.enter_context(atomic_path(out))  # renamed to OUT when the block ends without error
        gait.save(tmp)
        if fig_folder is not None:
            stack.enter_context(fig_folder)
            if figures:
                from sebic.report.gait_figures import gait_figures

                for name, fig in gait_figures(gait.leg, gait.impact_state, gait.theta).items():
                    fig.savefig(fig_folder.stage / f"{name}.png", dpi=110, bbox_inches="tight")
            fig_folder.commit()
            if not figures:  # nothing left of the old figures: no folder either
                (fig_dir / MANIFEST).unlink()
                with contextlib.suppress(OSError):
                    fig_dir.rmdir()
    m = gait.metrics
    typer.echo(
        f"gait at {m['mean_velocity']:.4f} m/s: stride {m['stride_time'] * 1e3:.1f} ms, stance "
        f"{100 * m['stance_fraction']:.1f} %, E_t {m['effort']:.3f} N s/m, peak GRF {m['peak_grf_bw']:.1f} BW, "
        f"friction demand {m['peak_friction']:.2f}, max |lambda| {gait.max_multiplier:.3f} -> {out}"
    )
    if figures:
        typer.echo(f"figures in {fig_dir}")


@app.command()
@command_contract
def passive(
    grid: Annotated[
        Path | None,
        typer.Option(
            "--grid",
            help="Design grid (.toml or .json, see examples/"
            "passive_grid.toml); default: K_knee x K_hip, linear and stiffening (30 designs).",
        ),
    ] = None,
    profile: Annotated[str, typer.Option("--profile", help=PROFILE_HELP)] = "paper",
    vref: Annotated[
        float | None, typer.Option("--vref", help="Gait speed v_ref (m/s; default: the profile's).")
    ] = None,
    jobs: JobsOption = 2,
    scheduler: SchedulerOption = None,
    out: Annotated[Path, typer.Option("--out", help="Output directory (created).")] = Path("runs/passive"),
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress lines.")] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", help=OVERWRITE_HELP)] = False,
) -> None:
    """Passive-element designs: the optimal gait's E_t, peak GRF, stance, friction demand and stability
    per design; writes designs.csv, designs.json and figures.

    Exit codes: 0 done, 1 no design feasible (files still written), 2 a bad grid file, option or
    --out, or an unreachable scheduler (nothing written).
    """
    from sebic.optim.baseline import default_start
    from sebic.optim.passive_designs import DEFAULT_GRID, SweepSetup, evaluate_designs, load_grid, summary_lines

    n_jobs, scheduler = check_jobs_option(jobs, scheduler)
    prof = load_profile(profile)
    vref = prof.gait.v_ref if vref is None else vref
    positive_option("--vref", vref)
    setup = SweepSetup(prof.leg, prof.gait.options(), prof.gait.start() or default_start(prof.leg))
    with reading(grid):
        design_grid = DEFAULT_GRID if grid is None else load_grid(readable_file(grid, "--grid"))
    options = {"grid": grid, "vref": vref, "profile": prof.name}
    folder = OutputFolder(out, "passive", overwrite=overwrite, options=options)
    with reading(kinds=(ValueError, OSError, TimeoutError)):  # an unreachable scheduler
        table = evaluate_designs(
            design_grid,
            v_ref=vref,
            n_jobs=n_jobs,
            scheduler=scheduler,
            progress=not quiet,
            setup=setup,
            profile=prof.name,
        )
    from sebic.report.passive_figures import write_sweep

    with folder, writing(out):
        paths = [folder.final(p) for p in write_sweep(table, folder.stage)]
        folder.commit()
    for line in summary_lines(table):
        typer.echo(line)
    typer.echo(f"wrote {len(paths)} files to {out}: {', '.join(p.name for p in paths)}")
    if not table.ok_rows():
        raise typer.Exit(1)


def _stability_options(min_damping: float, recovery: float | None) -> dict:
    """``BaselineOptions`` fields of ``--min-damping`` and ``--recovery`` (only those given)."""
    from sebic.optim.recovery import RecoveryBound

    out: dict = {}
    if min_damping != 0.0:
        with reading("--min-damping"):
            out["min_damping"] = non_negative_option("--min-damping", min_damping)
    if recovery is not None:
        with reading("--recovery"):
            out["recovery"] = RecoveryBound(radius=positive_option("--recovery", recovery))
    return out


def _grid(text: str, option: str, unit: str) -> list[float]:
    """``LOW:HIGH:STEP`` (inclusive) or a comma-separated list of positive values (``unit``)."""
    with reading(option):
        if ":" in text:
            low, high, step = (float(x) for x in text.split(":"))
            if not (0 < low <= high and step > 0) or (high - low) / step > 1000:
                raise ValueError(f"expected LOW:HIGH:STEP with 0 < LOW <= HIGH, STEP > 0, got {text!r}")
            n = int(round((high - low) / step))
            return [round(low + i * step, 10) for i in range(n + 1)]
        values = [float(x) for x in text.split(",") if x.strip()]
        if not values or any(not (math.isfinite(v) and v > 0) for v in values):
            raise ValueError(f"expected positive values ({unit}), got {text!r}")
        return values


@app.command()
@command_contract
def family(
    profile: Annotated[str, typer.Option("--profile", help=PROFILE_HELP)] = "paper",
    speeds: Annotated[str, typer.Option("--speeds", help="LOW:HIGH:STEP or a list, m/s.")] = "0.5:2.5:0.1",
    max_iter: Annotated[int, typer.Option("--max-iter", help="Outer iterations per speed.")] = 10,
    peak_caps: Annotated[
        str | None,
        typer.Option(
            "--peak-caps",
            help="Also continue, under each of these caps on the peak ground force (a list, body weights), "
            "the shipped frontier's gait at that cap (or the baseline or the survey's optimum walked down to "
            "it); each speed keeps the least-E_t branch.",
        ),
    ] = None,
    out: Annotated[Path, typer.Option("--out", help="JSON to write.")] = Path("speed_family.json"),
    jobs: Annotated[
        int, typer.Option("--jobs", help="Local processes for the walks (up and down in speed, per branch).")
    ] = 2,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress lines.")] = False,
) -> None:
    """The profile's optimal gait at each speed, continued from its baseline (a speed family).

    Exit codes: 0 written (failed speeds are rows with their reason), 1 no speed solved, 2 a bad
    option, profile or --out (nothing written).
    """
    import dataclasses
    import json

    from sebic.optim.speed_family import speed_family

    values = _grid(speeds, "--speeds", "m/s")
    caps = _grid(peak_caps, "--peak-caps", "BW") if peak_caps else []
    n_jobs, _ = check_jobs_option(jobs)
    if max_iter < 1:
        raise InputError(f"--max-iter must be a positive integer, got {max_iter}")
    prof = load_profile(profile)
    with reading("--profile"):
        gait = prof.baseline_gait()
    check_file(out, "--out")
    options = dataclasses.replace(gait.options, max_iter=max_iter)
    if caps and options.method != "simulator":
        raise InputError(f"--peak-caps needs the simulator method, the profile's baseline uses {options.method!r}")
    cap_starts, front = [gait], None
    if caps:  # the shipped frontier's rows at the caps, if it is at the baseline's speed
        from sebic.report.shipped import load_frontier

        with reading(f"the {prof.name} profile's shipped frontier"):
            front = load_frontier(prof.name)
        if front is not None and front.v_ref != gait.options.v_ref:
            front = None
        held = {r["max_peak_bw"] for r in front.ok_rows()} if front is not None else set()
    if caps and not set(caps) <= held:  # the capped branches may also walk down from the survey's optimum
        from sebic.optim.baseline import default_start, optimise_gait

        found = optimise_gait(prof.leg, options, guess=default_start(prof.leg))
        if found.ok:
            cap_starts.append(dataclasses.replace(found, profile=prof.name))
    fam = speed_family(
        gait,
        values,
        options=options,
        peak_caps=caps,
        cap_starts=cap_starts,
        frontier=front,
        progress=not quiet,
        n_jobs=n_jobs,
    )
    with writing(out):
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(out, json.dumps(fam.to_dict(), indent=1) + "\n")
    ok = len(fam.ok_rows())
    typer.echo(f"{ok}/{len(values)} speeds solved in {fam.wall_time:.0f} s -> {out}")
    if ok == 0:
        raise typer.Exit(1)


@app.command()
@command_contract
def frontier(
    profile: Annotated[str, typer.Option("--profile", help=PROFILE_HELP)] = "realisable",
    caps: Annotated[
        str, typer.Option("--caps", help="Caps on the peak ground force: LOW:HIGH:STEP or a list, body weights.")
    ] = "9:24:0.5",
    start: Annotated[
        list[Path] | None,
        typer.Option("--start", help="Gait JSON to walk down from (repeatable; default: the profile's baseline)."),
    ] = None,
    survey: Annotated[
        bool,
        typer.Option(
            "--survey/--no-survey",
            help="Also walk down from the optimum reached from the gait survey's start for this actuation "
            "and bound set (another local optimum).",
        ),
    ] = True,
    max_iter: Annotated[int, typer.Option("--max-iter", help="Outer iterations per cap.")] = 15,
    codesign: Annotated[
        str,
        typer.Option(
            "--codesign",
            help="Passive parameters to co-design at every cap, e.g. k_hip,k_knee,b_hip,b_knee,rest_hip,rest_knee "
            "(each row then records its design).",
        ),
    ] = "",
    min_damping: Annotated[float, typer.Option("--min-damping", help=MIN_DAMPING_HELP)] = 0.0,
    recovery: Annotated[float | None, typer.Option("--recovery", help=RECOVERY_HELP)] = None,
    out: Annotated[Path, typer.Option("--out", help="JSON to write.")] = Path("frontier.json"),
    jobs: Annotated[int, typer.Option("--jobs", help="Local processes: the branches run at once.")] = 1,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress lines.")] = False,
) -> None:
    """The impact-aware frontier: least E_t under each cap on the ground's peak vertical force.

    Each start gait is walked down the caps by continuation (one branch per start); the report
    merges the branches into the Pareto front. Exit codes: 0 written (failed caps are rows with
    their reason), 1 no cap solved, 2 a bad option, profile, start gait or --out (nothing written).
    """
    import json

    from sebic.optim import Gait
    from sebic.optim.frontier import gait_frontier

    values = _grid(caps, "--caps", "BW")
    n_jobs, _ = check_jobs_option(jobs)
    if max_iter < 1:
        raise InputError(f"--max-iter must be a positive integer, got {max_iter}")
    prof = load_profile(profile)
    gaits = []
    with reading("--profile"):
        if not start:
            gaits.append(prof.baseline_gait())
    for path in start or []:
        with reading(f"--start {path}"):
            gait = Gait.load(readable_file(path, "--start"))
            prof.check(gait.profile, f"gait {path}")
            if not gait.ok:
                raise ValueError(f"the gait is not ok ({gait.message})")
            gaits.append(gait)
    check_file(out, "--out")
    free = tuple(n.strip() for n in codesign.split(",") if n.strip())
    with reading("--codesign"):
        options = prof.gait.options(max_iter=max_iter, free_passive=free, **_stability_options(min_damping, recovery))
    if survey:
        import dataclasses

        from sebic.optim.baseline import default_start, optimise_gait

        # the branch starts from the fixed design's optimum; with --codesign every cap then moves the design
        found = optimise_gait(prof.leg, prof.gait.options(max_iter=max_iter), guess=default_start(prof.leg))
        if found.ok:
            gaits.append(dataclasses.replace(found, profile=prof.name))
        else:
            typer.echo(f"note: no gait from the survey's start ({found.message}); that branch is left out")
    with reading("--start"):
        result = gait_frontier(gaits, values, options=options, progress=not quiet, n_jobs=n_jobs)
    with writing(out):
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(out, json.dumps(result.to_dict(), indent=1) + "\n")
    low = result.lowest()
    ok = len(result.ok_rows())
    typer.echo(f"{ok}/{len(result.rows)} caps solved in {result.wall_time:.0f} s -> {out}")
    if low is not None:
        typer.echo(f"lowest peak ground force: {low['peak_ground_bw']:.2f} BW at E_t {low['effort']:.2f} N s/m")
    if ok == 0:
        raise typer.Exit(1)
