"""The ``sebic`` command line.

Each command imports the layers it needs when it runs, so that ``sebic --help`` and the light
commands never load torch, CasADi or matplotlib: the function-level imports below are deliberate.
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer


class DataFormat(StrEnum):
    """``sebic simulate --format``: :data:`sebic.model.scenario.FORMATS`."""

    npz = "npz"
    csv = "csv"


class Method(StrEnum):
    """``sebic optimise --method``: :data:`sebic.optim.baseline.METHODS`."""

    simulator = "simulator"
    collocation = "collocation"


class Actuation(StrEnum):
    """``sebic optimise --actuation``: :data:`sebic.model.actuation.ACTUATION_MODELS`."""

    external = "external"
    joint_torque = "joint_torque"


class BoundSet(StrEnum):
    """``sebic optimise --bounds``: :class:`~sebic.model.ActionBounds` or :meth:`~sebic.model.ActionBounds.hardware`."""

    default = "default"
    hardware = "hardware"


def _jobs(jobs: int, scheduler: str | None = None) -> tuple[int, str | None]:
    """The one validation of ``--jobs`` / ``--scheduler`` (:func:`sebic.parallel.check_jobs`)."""
    from sebic.parallel import check_jobs

    return check_jobs(jobs, scheduler, owner="--jobs")


app = typer.Typer(help="sebic: event-based impulsive control of a planar hopping leg.", no_args_is_help=True)


@app.callback()
def main() -> None:
    """sebic: event-based impulsive control of a planar hopping leg."""


@app.command()
def derive(check: bool = typer.Option(False, "--check", help="Exit non-zero if generated files are stale.")) -> None:
    """Regenerate the CasADi functions and the equations document from the symbolic source."""
    from sebic.model import codegen

    if check:
        stale = codegen.check()
        if stale:
            typer.echo(f"stale generated files (run `sebic derive`): {', '.join(stale)}", err=True)
            raise typer.Exit(1)
        typer.echo("generated files are up to date")
        return
    for path in codegen.write():
        typer.echo(f"wrote {path}")


@app.command()
def simulate(
    config: Annotated[Path, typer.Argument(help="Scenario file (.toml or .json): kind 'drop' or 'strides'.")],
    out: Annotated[Path, typer.Option("--out", help="Output directory (created).")] = Path("runs/simulate"),
    fmt: Annotated[DataFormat, typer.Option("--format", help="Data format.")] = DataFormat.npz,
    animate: Annotated[bool, typer.Option("--animate/--no-animate", help="Also write animation.gif.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar.")] = False,
) -> None:
    """Simulate a scenario; write its data, figures (frames, states, forces) and a summary.

    Exit codes: 0 done, 1 the simulation stopped early (a fall, no liftoff, ...; what was simulated
    is still written), 2 a bad config file or option (nothing written).
    """
    from sebic.model.scenario import load_scenario, run_scenario, save_data

    try:
        scenario = load_scenario(config)
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None

    from sebic.report import leg_figures

    result = run_scenario(scenario, progress=not quiet)
    leg = scenario.leg_model()
    paths = save_data(result, out, fmt=fmt.value)
    traj = result.trajectory
    figures = {
        "frames.png": leg_figures.frame_strip(leg, traj),
        "states.png": leg_figures.states_figure(traj),
        "grf.png": leg_figures.grf_figure(traj, leg.body_weight),
    }
    for name, fig in figures.items():
        fig.savefig(out / name, dpi=110)
        paths.append(out / name)
    if animate:
        leg_figures.animation(leg, traj, out / "animation.gif")
        paths.append(out / "animation.gif")

    for line in _simulate_summary(result):
        typer.echo(line)
    typer.echo(f"wrote {len(paths)} files to {out}: {', '.join(p.name for p in paths)}")
    if not result.ok:
        raise typer.Exit(1)


def _simulate_summary(result) -> list[str]:
    scenario = result.scenario
    if scenario.kind == "drop":
        x = result.trajectory.x[-1]
        t = result.trajectory.t[-1]
        head = "finished" if result.ok else f"STOPPED EARLY: {result.status.label}"
        return [
            f"drop: status {result.status.label} at t = {t:.3f} s of {scenario.drop.duration:g} s ({head})",
            "final state: theta_hip {:.4f} rad, theta_knee {:.4f} rad, x {:.4f} m, y {:.4f} m, "
            "omega_hip {:.4f} rad/s, omega_knee {:.4f} rad/s, v_x {:.4f} m/s, v_y {:.4f} m/s".format(*x),
        ]
    done = len(result.ok_strides)
    lines = [
        f"strides: status {result.status.label}, {done}/{scenario.strides.count} strides completed"
        + ("" if result.ok else f"  <-- STOPPED: stride {len(result.strides)} ended with '{result.status.label}'"),
        f"mean speed {result.mean_speed:.3f} m/s (distance / time of the completed strides)",
        "stride  status      time [s]  length [m]  stance fraction",
    ]
    for i, s in enumerate(result.strides, start=1):
        lines.append(
            f"{i:6d}  {s.status.label:<10}  {s.stride_time:8.4f}  {s.stride_length:10.4f}  {s.stance_fraction:15.3f}"
        )
    return lines


@app.command()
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
    jobs: Annotated[int, typer.Option("--jobs", help="Worker processes of the robustness study.")] = 2,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress lines.")] = False,
) -> None:
    """Write the report: report/index.html (self-contained) and report/report.md with figures.

    By default it re-evaluates the shipped baseline and policy (a few minutes); --retrain trains first.
    """
    from sebic.report.build import build_report

    try:
        n_jobs, _ = _jobs(jobs)
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    paths = build_report(out, progress=not quiet, retrain=retrain, n_jobs=n_jobs)
    typer.echo(f"wrote {paths[1]} and {paths[0]} ({len(paths) - 2} figures)")


@app.command()
def optimise(
    vref: Annotated[float, typer.Option("--vref", help="Mean forward speed (m/s).")] = 1.5,
    out: Annotated[Path, typer.Option("--out", help="Gait JSON to write (only on success).")] = Path("baseline.json"),
    method: Annotated[Method, typer.Option("--method", help="Optimiser.")] = Method.simulator,
    actuation: Annotated[Actuation, typer.Option("--actuation", help="How the pulses act.")] = Actuation.external,
    bounds: Annotated[
        BoundSet, typer.Option("--bounds", help="Action bounds (hardware: |A| <= 1.5 kN, pulses >= 10 ms).")
    ] = BoundSet.default,
    codesign: Annotated[
        str,
        typer.Option(
            "--codesign", help="Passive parameters to co-design, e.g. k_hip,k_knee,b_hip,b_knee,rest_hip,rest_knee"
        ),
    ] = "",
    max_iter: Annotated[int, typer.Option("--max-iter", help="Outer iterations (simulator method).")] = 40,
    figures: Annotated[bool, typer.Option("--figures/--no-figures", help="Write PNG figures beside OUT.")] = True,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress lines.")] = False,
) -> None:
    """Find the baseline gait: an optimal periodic gait of the simulator, its multipliers and LQR gain."""
    from sebic.model import ActionBounds, ActuationParams, Leg
    from sebic.optim import BaselineOptions, optimise_gait

    try:
        box = ActionBounds.hardware() if bounds is BoundSet.hardware else ActionBounds()
        leg = Leg(actuation=ActuationParams(model=actuation.value, bounds=box))
        free = tuple(n.strip() for n in codesign.split(",") if n.strip())
        options = BaselineOptions(v_ref=vref, method=method.value, free_passive=free, max_iter=max_iter)
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    gait = optimise_gait(leg, options, progress=not quiet)
    if not gait.ok:
        typer.echo(f"FAILED: {gait.message}", err=True)
        raise typer.Exit(1)
    out.parent.mkdir(parents=True, exist_ok=True)
    gait.save(out)
    m = gait.metrics
    typer.echo(
        f"gait at {m['mean_velocity']:.4f} m/s: stride {m['stride_time'] * 1e3:.1f} ms, stance "
        f"{100 * m['stance_fraction']:.1f} %, E_t {m['effort']:.3f} N s/m, peak GRF {m['peak_grf_bw']:.1f} BW, "
        f"friction demand {m['peak_friction']:.2f}, max |lambda| {gait.max_multiplier:.3f} -> {out}"
    )
    if figures:
        from sebic.report.gait_figures import gait_figures

        fig_dir = out.with_name(out.stem + "_figures")
        fig_dir.mkdir(exist_ok=True)
        for name, fig in gait_figures(gait.leg, gait.impact_state, gait.theta).items():
            fig.savefig(fig_dir / f"{name}.png", dpi=110, bbox_inches="tight")
        typer.echo(f"figures in {fig_dir}")


@app.command()
def passive(
    grid: Annotated[
        Path | None,
        typer.Option(
            "--grid",
            help="Design grid (.toml or .json, see examples/"
            "passive_grid.toml); default: K_knee x K_hip, linear and stiffening (30 designs).",
        ),
    ] = None,
    vref: Annotated[float, typer.Option("--vref", help="Gait speed v_ref (m/s).")] = 1.5,
    jobs: Annotated[int, typer.Option("--jobs", help="Local parallel jobs (unused with --scheduler).")] = 2,
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler", help="Dask scheduler address (e.g. tcp://host:8786): run the sweep on that cluster."
        ),
    ] = None,
    out: Annotated[Path, typer.Option("--out", help="Output directory (created).")] = Path("runs/passive"),
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress lines.")] = False,
) -> None:
    """Passive-element designs: the optimal gait's E_t, peak GRF, stance, friction demand and stability
    per design; writes designs.csv, designs.json and figures.

    Exit codes: 0 done, 1 no design feasible (files still written), 2 a bad grid file or option
    (nothing written).
    """
    from sebic.optim.passive_designs import DEFAULT_GRID, evaluate_designs, load_grid, summary_lines

    try:
        n_jobs, scheduler = _jobs(jobs, scheduler)
        design_grid = DEFAULT_GRID if grid is None else load_grid(grid)
        table = evaluate_designs(design_grid, v_ref=vref, n_jobs=n_jobs, scheduler=scheduler, progress=not quiet)
    except (ValueError, OSError, TimeoutError) as exc:  # a bad file or option, an unreachable scheduler
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    from sebic.report.passive_figures import write_sweep

    paths = write_sweep(table, out)
    for line in summary_lines(table):
        typer.echo(line)
    typer.echo(f"wrote {len(paths)} files to {out}: {', '.join(p.name for p in paths)}")
    if not table.ok_rows():
        raise typer.Exit(1)


@app.command()
def robustness(
    out: Annotated[Path, typer.Option("--out", help="Output directory (created).")] = Path("runs/robustness"),
    quick: Annotated[
        bool,
        typer.Option(
            "--quick", help="The quick protocol (33 strides, 12 pulses, limits to 0.02 BW): seconds instead of minutes."
        ),
    ] = False,
    jobs: Annotated[int, typer.Option("--jobs", help="Local parallel jobs (unused with --scheduler).")] = 2,
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler", help="Dask scheduler address (e.g. tcp://host:8786): run the study on that cluster."
        ),
    ] = None,
    policy: Annotated[
        str | None,
        typer.Option(
            "--policy",
            help="RL policy file (.pt with its .json) to test "
            "beside the baselines; default: the shipped policy (skipped with a note if there is "
            "none); 'none': the baselines only.",
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bars.")] = False,
) -> None:
    """Robustness to horizontal pushes at the hip: the paper's Table 3 cases both ways, a pulse sweep and
    the constant-push limits, for the open loop, the LQR stride feedback and the RL policy; writes
    robustness.json, table3.csv, pulse_sweep.csv, push_limits.csv and figures/.

    Exit codes: 0 done, 2 a bad option, a policy file that cannot be loaded or does not walk, or an
    unreachable scheduler (no results written).
    """
    from sebic.analysis.robustness import compute_robustness, save_results, summary_lines
    from sebic.control import baseline_controllers
    from sebic.report.robustness_figures import write_figures

    try:
        n_jobs, scheduler = _jobs(jobs, scheduler)
        if out.exists() and not out.is_dir():
            raise ValueError(f"--out {out} exists and is not a directory")
        controllers = list(baseline_controllers().values())
        rl = _robustness_policy(policy)
        if rl is not None:
            controllers.append(rl)
        results = compute_robustness(controllers, quick, n_jobs=n_jobs, scheduler=scheduler, progress=not quiet)
    except (ValueError, OSError, TimeoutError) as exc:  # a bad option or file, a policy that falls, no scheduler
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    try:
        paths = save_results(results, out) + write_figures(results, out / "figures")
    except OSError as exc:
        typer.echo(f"error: cannot write the results to {out}: {exc}", err=True)
        raise typer.Exit(2) from None
    for line in summary_lines(results):
        typer.echo(line)
    typer.echo(f"wrote {len(paths)} files to {out}: {', '.join(str(p.relative_to(out)) for p in paths)}")


def _robustness_policy(policy: str | None):
    """The RL controller of ``sebic robustness --policy``: None for 'none' or a missing shipped policy."""
    from sebic.control import resolve

    if policy is not None and policy.strip().lower() == "none":
        return None
    if policy is None:
        try:
            return resolve("rl")
        except FileNotFoundError as exc:
            typer.echo(
                f"note: no shipped RL policy ({exc}); running the baselines only. `make policy` trains "
                "and installs it; --policy PATH tests another one.",
                err=True,
            )
            return None
    try:
        return resolve(Path(policy))
    except ValueError as exc:
        raise ValueError(f"--policy {policy}: {exc}") from None


def _parse_phases(text: str) -> tuple[int, ...]:
    try:
        phases = tuple(int(p) for p in text.split(",") if p.strip())
    except ValueError:
        raise ValueError(f"--phases must be a comma-separated list of 1, 2, 3, got {text!r}") from None
    if not phases:
        raise ValueError("--phases is empty")
    return phases


@app.command()
def train(
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            help="Run directory (created; an existing run with the same config resumes after its last finished stage).",
        ),
    ] = Path("runs/train"),
    phases: Annotated[str, typer.Option("--phases", help="Phases to train, e.g. 1,2,3.")] = "1,2,3",
    warm_start: Annotated[
        str,
        typer.Option(
            "--warm-start",
            help="Gait JSON whose stride feedback warm-starts TD3 ('baseline' = the shipped one; 'none' = cold start).",
        ),
    ] = "baseline",
    strides: Annotated[
        int | None,
        typer.Option(
            "--strides",
            help=(
                "Cap on each phase's agent strides (default: the config's, 40000); the warm start's "
                "demonstration strides are capped at the same number. training.json records both."
            ),
        ),
    ] = None,
    seed: Annotated[int | None, typer.Option("--seed", help="Random seed (default: the config's, 0).")] = None,
    config: Annotated[
        Path | None,
        typer.Option("--config", help="TrainingConfig file (.toml or .json); the options above override it."),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar.")] = False,
) -> None:
    """Train the three-phase TD3 policy; writes OUT/policy.pt (+ .json), logs and checkpoints.

    Exit codes: 0 trained, 1 the final policy fails its targets (files still written), 2 a bad
    option or config (nothing trained).
    """
    import dataclasses

    from sebic.model import serialisation
    from sebic.optim import Gait, load_baseline
    from sebic.rl.config import TrainingConfig
    from sebic.rl.training import train_phases

    try:
        cfg = TrainingConfig() if config is None else serialisation.load(TrainingConfig, config)
        if seed is not None:
            cfg = dataclasses.replace(cfg, seed=seed)
        if strides is not None:
            cfg = dataclasses.replace(
                cfg, phases=tuple(dataclasses.replace(p, max_strides=strides) for p in cfg.phases)
            )
        if warm_start == "none":
            cfg, gait = dataclasses.replace(cfg, warm_start=None), load_baseline()
        else:
            gait = load_baseline() if warm_start == "baseline" else Gait.load(warm_start)
            if not gait.ok:
                raise ValueError(f"--warm-start {warm_start}: the gait is not ok ({gait.message})")
        phase_list = _parse_phases(phases)
        result = train_phases(cfg, progress=not quiet, phases=phase_list, gait=gait, out_dir=out)
    except (ValueError, OSError, KeyError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    for p in result.phases:
        last = p.evaluations[-1] if p.evaluations else {}
        typer.echo(
            f"phase {p.phase}: {p.strides} strides, {len(p.episodes)} episodes, "
            f"{'plateau' if p.plateau else 'cap'}; last evaluation: return/stride "
            f"{last.get('mean_return', float('nan')):.3f}, v {last.get('mean_velocity', float('nan')):.3f} m/s"
        )
    share = result.sim_seconds / result.seconds if result.seconds else float("nan")
    typer.echo(f"{result.seconds:.0f} s ({100 * share:.1f} % simulating); policy: {result.best_policy}")
    if result.best_policy is None:
        raise typer.Exit(1)
    if not _evaluate_and_print(result.best_policy, 100, cfg.env.v_ref, gait, None, targets=True):
        raise typer.Exit(1)


def _term_getter(term: str):
    return lambda e: f"{e.mean_terms()[term]:.4f}"


def _evaluate_and_print(
    policy_path: Path | None, strides: int, vref: float, gait, out: Path | None, targets: bool = False
) -> bool:
    """Print the policy's evaluation beside the baselines'; True if it survived (and, with ``targets``, met them)."""
    import json

    from sebic.control import baseline_controllers, evaluate_controller, resolve

    policy = resolve("rl" if policy_path is None else policy_path, gait=gait)
    runs = [
        evaluate_controller(c, strides, gait=gait, v_ref=vref) for c in (policy, *baseline_controllers(gait).values())
    ]
    rows = [
        ("controller", lambda e: e.name),
        ("strides", lambda e: f"{e.strides}/{e.requested}"),
        ("ended by", lambda e: e.termination or "-"),
        ("mean v (m/s)", lambda e: f"{e.mean_velocity:.4f}"),
        ("v error", lambda e: f"{100 * (e.mean_velocity - e.v_ref) / e.v_ref:+.2f} %"),
        ("stance fraction", lambda e: f"{100 * e.summary()['stance_fraction']:.1f} %"),
        ("E_t (N s/m)", lambda e: f"{e.summary()['effort']:.3f}"),
        ("friction demand", lambda e: f"{e.summary()['friction_demand']:.3f}"),
        *((f"mean {t}", _term_getter(t)) for t in ("R_s", "R_f", "R_v", "R_e")),
        ("return/stride (phase 3)", lambda e: f"{e.summary()['mean_return']:.4f}"),
    ]
    for label, get in rows:
        typer.echo(f"{label:<24}" + "".join(f"{get(e):>16}" for e in runs))
    for name, ok in runs[0].targets().items():
        typer.echo(f"target: {name}: {'yes' if ok else 'NO'}")
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({e.name: e.to_dict() for e in runs}, indent=1) + "\n")
        typer.echo(f"wrote {out}")
    return all(runs[0].targets().values()) if targets else runs[0].survived


@app.command()
def evaluate(
    policy: Annotated[
        Path | None, typer.Argument(help="Policy file (.pt with its .json); default: the shipped policy.")
    ] = None,
    strides: Annotated[int, typer.Option("--strides", help="Strides to run from the baseline's fixed point.")] = 21,
    vref: Annotated[float, typer.Option("--vref", help="Reference speed of the speed term (m/s).")] = 1.5,
    out: Annotated[
        Path | None, typer.Option("--out", help="JSON with the summaries and per-stride data (limit-cycle plots).")
    ] = None,
) -> None:
    """Run a policy (and the open-loop and LQR baselines) for STRIDES strides and print its gait metrics.

    Exit codes: 0 the policy ran every stride, 1 it fell or failed (reported), 2 a bad option or file.
    """
    from sebic.optim import load_baseline

    try:
        if strides < 1:
            raise ValueError(f"--strides must be positive, got {strides}")
        survived = _evaluate_and_print(policy, strides, vref, load_baseline(), out)
    except (ValueError, OSError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    if not survived:
        raise typer.Exit(1)


@app.command()
def export(
    mjcf: Annotated[Path | None, typer.Option("--mjcf", help="Write the leg as MuJoCo MJCF (.xml) here.")] = None,
    urdf: Annotated[
        Path | None, typer.Option("--urdf", help="Write the leg as URDF here (no springs: URDF has none).")
    ] = None,
    timestep: Annotated[float, typer.Option("--timestep", help="MuJoCo's fixed RK4 step (s).")] = 1e-4,
) -> None:
    """Export the leg (paper defaults, free flight: no ground, pulses, hip surface) as MJCF and/or URDF.

    Exit codes: 0 written, 2 no output given or a bad option or output path (nothing written).
    """
    import os

    from sebic.model import Leg
    from sebic.model.mjcf import leg_mjcf, leg_urdf

    outputs = [(p, kind) for p, kind in ((mjcf, "mjcf"), (urdf, "urdf")) if p is not None]
    try:
        if not outputs:
            raise ValueError("give at least one of --mjcf PATH and --urdf PATH")
        if mjcf is not None and urdf is not None and mjcf.resolve() == urdf.resolve():
            raise ValueError(f"--mjcf and --urdf name the same file {mjcf}")
        for path, _ in outputs:
            if path.is_dir():
                raise ValueError(f"{path} is a directory, not a file")
            folder = path.parent if str(path.parent) else Path(".")
            if not folder.is_dir():
                raise ValueError(f"the folder of {path} does not exist")
            if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
                raise ValueError(f"{path} is not writable")
        leg = Leg()
        texts = [leg_mjcf(leg, timestep=timestep) if kind == "mjcf" else leg_urdf(leg) for _, kind in outputs]
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    written: list[Path] = []
    for (path, _), text in zip(outputs, texts, strict=True):
        try:
            path.write_text(text)
        except OSError as exc:
            for done in written:
                done.unlink(missing_ok=True)
            typer.echo(f"error: cannot write {path}: {exc.strerror or exc}", err=True)
            raise typer.Exit(2) from None
        written.append(path)
    for path in written:
        typer.echo(f"wrote {path}")


if __name__ == "__main__":
    app()
