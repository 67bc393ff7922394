"""Commands of the model layer: ``derive``, ``simulate``, ``export``."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Annotated

import typer

from sebic.cli.app import app
from sebic.cli.contract import InputError, command_contract, load_profile, readable_file, reading, writing
from sebic.cli.options import OVERWRITE_HELP, PROFILE_HELP, DataFormat
from sebic.outputs import OutputFolder, atomic_path, check_file


@app.command()
@command_contract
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
@command_contract
def simulate(
    config: Annotated[Path, typer.Argument(help="Scenario file (.toml or .json): kind 'drop' or 'strides'.")],
    profile: Annotated[
        str, typer.Option("--profile", help=PROFILE_HELP + " It gives the model components the file does not set.")
    ] = "paper",
    out: Annotated[Path, typer.Option("--out", help="Output directory (created).")] = Path("runs/simulate"),
    fmt: Annotated[DataFormat, typer.Option("--format", help="Data format.")] = DataFormat.npz,
    animate: Annotated[bool, typer.Option("--animate/--no-animate", help="Also write animation.gif.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar.")] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", help=OVERWRITE_HELP)] = False,
) -> None:
    """Simulate a scenario; write its data, figures (frames, states, forces) and a summary.

    Exit codes: 0 done, 1 the simulation stopped early (a fall, no liftoff, ...; what was simulated
    is still written), 2 a bad config file, option or --out (nothing written).
    """
    from sebic.model.scenario import load_scenario, run_scenario, save_data

    prof = load_profile(profile)
    with reading(config):
        scenario = load_scenario(readable_file(config, "CONFIG"), base=prof.leg)
    options = {"config": config, "profile": prof.name, "format": fmt.value, "animate": animate}
    folder = OutputFolder(out, "simulate", overwrite=overwrite, options=options)

    from sebic.report import leg_figures

    result = run_scenario(scenario, progress=not quiet)
    leg = scenario.leg_model()
    traj = result.trajectory
    with folder, writing(out):
        stage = folder.stage
        staged = save_data(result, stage, fmt=fmt.value)
        figures = {
            "frames.png": leg_figures.frame_strip(leg, traj),
            "states.png": leg_figures.states_figure(traj),
            "grf.png": leg_figures.grf_figure(traj, leg.body_weight),
        }
        for name, fig in figures.items():
            fig.savefig(stage / name, dpi=110)
            staged.append(stage / name)
        if animate:
            leg_figures.animation(leg, traj, stage / "animation.gif")
            staged.append(stage / "animation.gif")
        paths = [folder.final(p) for p in staged]
        folder.commit()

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
@command_contract
def export(
    mjcf: Annotated[Path | None, typer.Option("--mjcf", help="Write the leg as MuJoCo MJCF (.xml) here.")] = None,
    urdf: Annotated[
        Path | None, typer.Option("--urdf", help="Write the leg as URDF here (no springs: URDF has none).")
    ] = None,
    timestep: Annotated[float, typer.Option("--timestep", help="MuJoCo's fixed RK4 step (s).")] = 1e-4,
    profile: Annotated[str, typer.Option("--profile", help=PROFILE_HELP)] = "paper",
) -> None:
    """Export the profile's leg (free flight: no ground, pulses, hip surface) as MJCF and/or URDF.

    Exit codes: 0 written, 2 no output given or a bad option or output path (nothing written).
    """
    from sebic.model.mjcf import leg_mjcf, leg_urdf

    outputs = [(p, kind) for p, kind in ((mjcf, "mjcf"), (urdf, "urdf")) if p is not None]
    if not outputs:
        raise InputError("give at least one of --mjcf PATH and --urdf PATH")
    if mjcf is not None and urdf is not None and mjcf.absolute() == urdf.absolute():
        raise InputError(f"--mjcf and --urdf name the same file {mjcf}")
    for path, kind in outputs:
        check_file(path, f"--{kind}", create_parents=False)
    leg = load_profile(profile).leg
    with reading("--timestep"):
        texts = [leg_mjcf(leg, timestep=timestep) if kind == "mjcf" else leg_urdf(leg) for _, kind in outputs]
    # both files are written under temporary names first, then renamed: both or neither
    names = " and ".join(str(path) for path, _ in outputs)
    with writing(Path(names), "export to"), contextlib.ExitStack() as stack:
        for (path, kind), text in zip(outputs, texts, strict=True):
            with writing(path, f"--{kind}"):
                stack.enter_context(atomic_path(path)).write_text(text)
    for path, _ in outputs:
        typer.echo(f"wrote {path}")
