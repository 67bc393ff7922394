"""The ``sebic`` command line.

Each command imports the layers it needs when it runs, so that ``sebic --help`` and the light
commands never load torch, CasADi or matplotlib: the function-level imports below are deliberate.

Exit codes, the same for every command: 0 success; 1 a reported domain failure (a fall, no gait,
no feasible design, a policy that misses its targets); 2 bad input or environment (a missing,
unreadable, corrupt or wrong-kind file, an unusable output path, a bad option), with exactly one
``error:`` line on stderr naming the file or option; 130 interrupted (Ctrl-C), outputs left as
they were. Outputs go through :mod:`sebic.outputs`: complete or absent.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import sys
from collections.abc import Callable, Iterator
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer
from typer.core import TyperGroup

from sebic.outputs import MANIFEST, OutputError, OutputFolder, atomic_path, atomic_write, check_file, check_folder

OVERWRITE_HELP = (
    "Write into an --out folder that holds another command's outputs or files sebic did not write "
    "(the old outputs its manifest lists are replaced; other files are left)."
)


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


# ---- the error contract -------------------------------------------------------------------------


class InputError(Exception):
    """Bad input or environment: the command exits 2 with ``error: <message>`` (one line)."""


#: What input handling raises on a bad file or value (JSONDecodeError and UnicodeDecodeError are ValueErrors).
INPUT_ERRORS: tuple[type[BaseException], ...] = (ValueError, OSError, KeyError, TypeError, EOFError)


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def _reason(exc: BaseException) -> str:
    """What is wrong, in words, for the common exceptions of reading a file."""
    if isinstance(exc, UnicodeDecodeError):
        return f"not a text file (a byte that is not UTF-8 at position {exc.start})"
    if isinstance(exc, json.JSONDecodeError):
        return f"not valid JSON ({exc.msg} at line {exc.lineno} column {exc.colno})"
    if isinstance(exc, KeyError):
        return f"missing field {exc.args[0]!r}" if exc.args else "missing field"
    if isinstance(exc, EOFError):
        return f"truncated or empty file ({_one_line(exc) or 'unexpected end of file'})"
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror + (f" ({exc.filename})" if exc.filename else "")
    return _one_line(exc) or type(exc).__name__


@contextlib.contextmanager
def _input(name: object = None, kinds: tuple[type[BaseException], ...] = INPUT_ERRORS) -> Iterator[None]:
    """Input handling: an exception of ``kinds`` becomes an :class:`InputError` ``name: reason``
    (``name``, the file or option, is left out when the reason already names it)."""
    try:
        yield
    except InputError:
        raise
    except kinds as exc:
        reason = _reason(exc)
        if name is not None and str(name) not in reason:
            reason = f"{name}: {reason}"
        raise InputError(reason) from None


@contextlib.contextmanager
def _writing(out: Path, option: str = "--out") -> Iterator[None]:
    """Writing the outputs: an ``OSError`` (disk full, permissions) becomes an exit-2 error naming ``out``."""
    try:
        yield
    except OSError as exc:
        raise InputError(f"{option} {out}: cannot write: {_reason(exc)}") from None


def _readable_file(path: Path, what: str, *, missing_ok: bool = False) -> Path:
    """``path`` if it is a readable file; :class:`InputError` naming ``what`` and ``path`` otherwise."""
    if not path.exists():
        if missing_ok:
            return path
        raise InputError(f"{what} {path}: no such file")
    if path.is_dir():
        raise InputError(f"{what} {path}: is a directory, not a file")
    if not os.access(path, os.R_OK):
        raise InputError(f"{what} {path}: is not readable")
    return path


def _positive(option: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{option} must be a positive number, got {value}")
    return value


def _contract(command: Callable[..., Any]) -> Callable[..., Any]:
    """Run a command under the exit-code contract: :class:`InputError` and
    :class:`~sebic.outputs.OutputError` -> one ``error:`` line and exit 2; Ctrl-C -> exit 130."""

    @functools.wraps(command)
    def run(*args: Any, **kwargs: Any) -> Any:
        try:
            return command(*args, **kwargs)
        except (InputError, OutputError) as exc:
            typer.echo(f"error: {_one_line(exc)}", err=True)
            raise typer.Exit(2) from None
        except KeyboardInterrupt:
            typer.echo("error: interrupted; the outputs are left as they were before this run", err=True)
            raise typer.Exit(130) from None

    return run


class _Group(TyperGroup):
    """The command group: click's own usage errors (an unknown option, a value of the wrong type)
    follow the contract too: one ``error:`` line, exit 2."""

    def main(
        self,
        args: Any = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        try:
            code = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except typer.TyperException as exc:  # click's usage errors (typer vendors click)
            if type(exc).__name__ == "NoArgsIsHelpError":  # bare `sebic`: typer has printed the help
                sys.exit(exc.exit_code)
            typer.echo(f"error: {_one_line(exc.format_message())}", err=True)
            sys.exit(getattr(exc, "exit_code", 2))
        except typer.Abort:
            typer.echo("error: aborted (end of input)", err=True)
            sys.exit(2)
        sys.exit(code if isinstance(code, int) else 0)


def _jobs(jobs: int, scheduler: str | None = None) -> tuple[int, str | None]:
    """The one validation of ``--jobs`` / ``--scheduler`` (:func:`sebic.parallel.check_jobs`)."""
    from sebic.parallel import check_jobs

    with _input():
        return check_jobs(jobs, scheduler, owner="--jobs")


app = typer.Typer(
    cls=_Group, help="sebic: event-based impulsive control of a planar hopping leg.", no_args_is_help=True
)


@app.callback()
def main() -> None:
    """sebic: event-based impulsive control of a planar hopping leg."""


@app.command()
@_contract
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
@_contract
def simulate(
    config: Annotated[Path, typer.Argument(help="Scenario file (.toml or .json): kind 'drop' or 'strides'.")],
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

    with _input(config):
        scenario = load_scenario(_readable_file(config, "CONFIG"))
    options = {"config": config, "format": fmt.value, "animate": animate}
    folder = OutputFolder(out, "simulate", overwrite=overwrite, options=options)

    from sebic.report import leg_figures

    result = run_scenario(scenario, progress=not quiet)
    leg = scenario.leg_model()
    traj = result.trajectory
    with folder, _writing(out):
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
@_contract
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
    overwrite: Annotated[bool, typer.Option("--overwrite", help=OVERWRITE_HELP)] = False,
) -> None:
    """Write the report: report/index.html (self-contained) and report/report.md with figures.

    By default it re-evaluates the shipped baseline and policy (a few minutes); --retrain trains first
    (into OUT/training, a resumable run directory).

    Exit codes: 0 written, 2 a bad option or --out (checked first; nothing written).
    """
    from sebic.report.build import build_report

    n_jobs, _ = _jobs(jobs)
    options = {"retrain": retrain, "jobs": n_jobs}
    folder = OutputFolder(out, "report", overwrite=overwrite, options=options, owned=("training",))
    with folder, _writing(out):
        staged = build_report(out, progress=not quiet, retrain=retrain, n_jobs=n_jobs, stage=folder.stage)
        paths = [folder.final(p) for p in staged]
        folder.commit()
    typer.echo(f"wrote {paths[1]} and {paths[0]} ({len(paths) - 2} figures)")


@app.command()
@_contract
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
    overwrite: Annotated[bool, typer.Option("--overwrite", help=OVERWRITE_HELP)] = False,
) -> None:
    """Find the baseline gait: an optimal periodic gait of the simulator, its multipliers and LQR gain.

    OUT and its figures folder OUT_figures/ are written together, only on success.

    Exit codes: 0 found, 1 no gait found (nothing written), 2 a bad option or --out (nothing written).
    """
    from sebic.model import ActionBounds, ActuationParams, Leg
    from sebic.optim import BaselineOptions, optimise_gait

    _positive("--vref", vref)
    if max_iter < 1:
        raise InputError(f"--max-iter must be a positive integer, got {max_iter}")
    with _input():
        box = ActionBounds.hardware() if bounds is BoundSet.hardware else ActionBounds()
        leg = Leg(actuation=ActuationParams(model=actuation.value, bounds=box))
        free = tuple(n.strip() for n in codesign.split(",") if n.strip())
        options = BaselineOptions(v_ref=vref, method=method.value, free_passive=free, max_iter=max_iter)
    check_file(out, "--out")
    fig_dir = out.with_name(out.stem + "_figures")
    settings = {"vref": vref, "method": method.value, "actuation": actuation.value, "out": out.name}
    fig_folder = None
    if figures or (fig_dir.is_dir() and (fig_dir / MANIFEST).is_file()):
        # --no-figures clears the figures of an earlier run, which would not match the new gait
        fig_folder = OutputFolder(
            fig_dir, "optimise", overwrite=overwrite, options=settings, option=f"--out {out}: its figures folder"
        )
    gait = optimise_gait(leg, options, progress=not quiet)
    if not gait.ok:
        typer.echo(f"FAILED: {gait.message}", err=True)
        raise typer.Exit(1)
    with _writing(out), contextlib.ExitStack() as stack:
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
@_contract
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
    overwrite: Annotated[bool, typer.Option("--overwrite", help=OVERWRITE_HELP)] = False,
) -> None:
    """Passive-element designs: the optimal gait's E_t, peak GRF, stance, friction demand and stability
    per design; writes designs.csv, designs.json and figures.

    Exit codes: 0 done, 1 no design feasible (files still written), 2 a bad grid file, option or
    --out, or an unreachable scheduler (nothing written).
    """
    from sebic.optim.passive_designs import DEFAULT_GRID, evaluate_designs, load_grid, summary_lines

    n_jobs, scheduler = _jobs(jobs, scheduler)
    _positive("--vref", vref)
    with _input(grid):
        design_grid = DEFAULT_GRID if grid is None else load_grid(_readable_file(grid, "--grid"))
    folder = OutputFolder(out, "passive", overwrite=overwrite, options={"grid": grid, "vref": vref})
    with _input(kinds=(ValueError, OSError, TimeoutError)):  # an unreachable scheduler
        table = evaluate_designs(design_grid, v_ref=vref, n_jobs=n_jobs, scheduler=scheduler, progress=not quiet)
    from sebic.report.passive_figures import write_sweep

    with folder, _writing(out):
        paths = [folder.final(p) for p in write_sweep(table, folder.stage)]
        folder.commit()
    for line in summary_lines(table):
        typer.echo(line)
    typer.echo(f"wrote {len(paths)} files to {out}: {', '.join(p.name for p in paths)}")
    if not table.ok_rows():
        raise typer.Exit(1)


@app.command()
@_contract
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
    overwrite: Annotated[bool, typer.Option("--overwrite", help=OVERWRITE_HELP)] = False,
) -> None:
    """Robustness to horizontal pushes at the hip: the paper's Table 3 cases both ways, a pulse sweep and
    the constant-push limits, for the open loop, the LQR stride feedback and the RL policy; writes
    robustness.json, table3.csv, pulse_sweep.csv, push_limits.csv and figures/.

    Exit codes: 0 done, 2 a bad option or --out, a policy file that cannot be loaded or does not walk,
    or an unreachable scheduler (no results written).
    """
    from sebic.analysis.robustness import compute_robustness, save_results, summary_lines
    from sebic.control import baseline_controllers
    from sebic.report.robustness_figures import write_figures

    n_jobs, scheduler = _jobs(jobs, scheduler)
    options = {"quick": quick, "policy": policy}
    folder = OutputFolder(out, "robustness", overwrite=overwrite, options=options)
    controllers = list(baseline_controllers().values())
    rl = _robustness_policy(policy)
    if rl is not None:
        controllers.append(rl)
    with _input(kinds=(ValueError, OSError, TimeoutError)):  # a policy that falls, an unreachable scheduler
        results = compute_robustness(controllers, quick, n_jobs=n_jobs, scheduler=scheduler, progress=not quiet)
    with folder, _writing(out):
        stage = folder.stage
        staged = save_results(results, stage) + write_figures(results, stage / "figures")
        paths = [folder.final(p) for p in staged]
        folder.commit()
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
        except FileNotFoundError as exc:  # the shipped policy is optional here
            typer.echo(
                f"note: no shipped RL policy ({exc}); running the baselines only. `make policy` trains "
                "and installs it; --policy PATH tests another one.",
                err=True,
            )
            return None
        except INPUT_ERRORS as exc:
            raise InputError(f"the shipped RL policy: {_reason(exc)}") from None
    with _input(f"--policy {policy}"):
        return resolve(_readable_file(Path(policy), "--policy", missing_ok=True))


def _parse_phases(text: str) -> tuple[int, ...]:
    try:
        phases = tuple(int(p) for p in text.split(",") if p.strip())
    except ValueError:
        raise ValueError(f"--phases must be a comma-separated list of 1, 2, 3, got {text!r}") from None
    if not phases:
        raise ValueError("--phases is empty")
    return phases


@app.command()
@_contract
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
    import pickle
    import zipfile

    from sebic.model import serialisation
    from sebic.optim import load_baseline
    from sebic.rl.config import TrainingConfig
    from sebic.rl.training import train_phases

    check_folder(out, "--out")  # the run directory itself is the training layer's (resumable)
    with _input(config):
        cfg = (
            TrainingConfig()
            if config is None
            else serialisation.load(TrainingConfig, _readable_file(config, "--config"))
        )
    with _input():
        if seed is not None:
            cfg = dataclasses.replace(cfg, seed=seed)
        if strides is not None:
            if strides < 1:
                raise ValueError(f"--strides must be a positive integer, got {strides}")
            cfg = dataclasses.replace(
                cfg, phases=tuple(dataclasses.replace(p, max_strides=strides) for p in cfg.phases)
            )
        phase_list = _parse_phases(phases)
    if warm_start == "none":
        cfg, gait = dataclasses.replace(cfg, warm_start=None), load_baseline()
    elif warm_start == "baseline":
        gait = load_baseline()
    else:
        gait = _read_gait(Path(warm_start), "--warm-start")
    # a bad phase list or config the trainer refuses, a run directory it cannot resume from
    kinds = (ValueError, OSError, KeyError, EOFError, pickle.UnpicklingError, zipfile.BadZipFile)
    with _input(kinds=kinds):
        result = train_phases(cfg, progress=not quiet, phases=phase_list, gait=gait, out_dir=out)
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


def _read_gait(path: Path, option: str):
    """An ok :class:`sebic.optim.Gait` with a fixed point and an LQR gain from ``path``; exit 2 otherwise."""
    from sebic.optim import Gait

    what = f"{option} {path}"
    _readable_file(path, option)
    with _input(what):
        data = json.loads(path.read_text())
        if not isinstance(data, dict):
            raise ValueError(f"not a gait file: the top level is a JSON {type(data).__name__}, not an object")
        gait = Gait.load(path)
        if not gait.ok:
            raise ValueError(f"the gait is not ok ({gait.message})")
        for name, shape in (("impact_state", (6,)), ("theta", (6,)), ("lqr_gain", (6, 6))):
            value = getattr(gait, name)
            if value is None or value.shape != shape:
                raise ValueError(f"{name!r} must be an array of shape {shape}, got {value!r}")
    return gait


def _term_getter(term: str):
    return lambda e: f"{e.mean_terms()[term]:.4f}"


def _evaluate_and_print(policy, strides: int, vref: float, gait, out: Path | None, targets: bool = False) -> bool:
    """Print the evaluation of ``policy`` (a controller or a policy path) beside the baselines'; True
    if it survived (and, with ``targets``, met them). ``out``: also write the JSON there (atomically)."""
    from sebic.control import baseline_controllers, evaluate_controller, resolve

    policy = resolve(policy, gait=gait) if isinstance(policy, str | Path) else policy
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
        with _writing(out):
            out.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(out, json.dumps({e.name: e.to_dict() for e in runs}, indent=1) + "\n")
        typer.echo(f"wrote {out}")
    return all(runs[0].targets().values()) if targets else runs[0].survived


@app.command()
@_contract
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
    from sebic.control import resolve
    from sebic.optim import load_baseline

    if strides < 1:
        raise InputError(f"--strides must be positive, got {strides}")
    _positive("--vref", vref)
    if out is not None:
        check_file(out, "--out")
    gait = load_baseline()
    # the one policy loader of evaluate and robustness: sebic.control.resolve (.pt: sebic.rl.policy.read_policy)
    with _input("the shipped RL policy" if policy is None else policy):
        controller = resolve("rl" if policy is None else _readable_file(policy, "POLICY", missing_ok=True), gait=gait)
    survived = _evaluate_and_print(controller, strides, vref, gait, out)
    if not survived:
        raise typer.Exit(1)


@app.command()
@_contract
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
    from sebic.model import Leg
    from sebic.model.mjcf import leg_mjcf, leg_urdf

    outputs = [(p, kind) for p, kind in ((mjcf, "mjcf"), (urdf, "urdf")) if p is not None]
    if not outputs:
        raise InputError("give at least one of --mjcf PATH and --urdf PATH")
    if mjcf is not None and urdf is not None and mjcf.absolute() == urdf.absolute():
        raise InputError(f"--mjcf and --urdf name the same file {mjcf}")
    for path, kind in outputs:
        check_file(path, f"--{kind}", create_parents=False)
    with _input("--timestep"):
        leg = Leg()
        texts = [leg_mjcf(leg, timestep=timestep) if kind == "mjcf" else leg_urdf(leg) for _, kind in outputs]
    # both files are written under temporary names first, then renamed: both or neither
    names = " and ".join(str(path) for path, _ in outputs)
    with _writing(Path(names), "export to"), contextlib.ExitStack() as stack:
        for (path, kind), text in zip(outputs, texts, strict=True):
            with _writing(path, f"--{kind}"):
                stack.enter_context(atomic_path(path)).write_text(text)
    for path, _ in outputs:
        typer.echo(f"wrote {path}")


if __name__ == "__main__":
    app()
