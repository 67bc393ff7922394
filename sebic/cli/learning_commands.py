"""Learning: ``train``, ``merge-seeds``, ``evaluate``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from sebic.cli.app import app
from sebic.cli.contract import (
    InputError,
    check_jobs_option,
    command_contract,
    load_profile,
    positive_option,
    read_gait,
    readable_file,
    reading,
    writing,
)
from sebic.cli.options import PROFILE_HELP
from sebic.outputs import atomic_write, check_file, check_folder


@app.command()
@command_contract
def train(
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            help="Run directory (created; an existing run with the same config resumes after its last finished stage).",
        ),
    ] = Path("runs/train"),
    profile: Annotated[str, typer.Option("--profile", help=PROFILE_HELP)] = "paper",
    phases: Annotated[
        str | None,
        typer.Option("--phases", help="Phases to train, e.g. 1,2,3 (default: 1,2,3, and 4 with --push)."),
    ] = None,
    warm_start: Annotated[
        str,
        typer.Option(
            "--warm-start",
            help="Gait JSON whose stride feedback warm-starts TD3 ('baseline' = the profile's shipped one; "
            "'none' = cold start, around the profile's baseline).",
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
    seeds: Annotated[
        str | None,
        typer.Option(
            "--seeds",
            help="Train on several seeds, e.g. 0-4, 0,2,5 or 3: each in OUT/seed-N (resumable), with "
            "OUT/seed-N/seed_summary.json and OUT/seeds.json (summaries, IQM and 95 % CI over the seeds).",
        ),
    ] = None,
    jobs: Annotated[
        int, typer.Option("--jobs", help="With --seeds: seeds trained at once, one per local process.")
    ] = 2,
    scheduler: Annotated[
        str | None,
        typer.Option("--scheduler", help="With --seeds: Dask scheduler address (e.g. tcp://host:8786) to train on."),
    ] = None,
    survival: Annotated[
        str,
        typer.Option(
            "--survival",
            help="With --seeds: the robustness study run on each seed's policy for its survival rate "
            "(quick, full: the shipped studies' protocol, or none).",
        ),
    ] = "quick",
    config: Annotated[
        Path | None,
        typer.Option(
            "--config",
            help="TrainingConfig file (.toml or .json); the options above override it. Default: the profile's "
            "training (realisable: sebic/data/train_realisable.toml; paper: the library's defaults).",
        ),
    ] = None,
    encoder: Annotated[
        str | None,
        typer.Option(
            "--encoder",
            help="A saved state encoder (.pt, from sebic encoder) or 'shipped' (the profile's): the networks see "
            "its 3-D code of the impact state (the paper's input) instead of the 6-D normalised state.",
        ),
    ] = None,
    push: Annotated[
        bool,
        typer.Option(
            "--push",
            help="Add the push stage (phase 4, sebic.rl.config.PushStage's defaults) after phase 3: random hip "
            "pushes and the recovery reward R_r.",
        ),
    ] = False,
    vref_range: Annotated[
        str | None,
        typer.Option(
            "--vref-range",
            help="LOW,HIGH (m/s), e.g. 0.8,2.0: one policy for many speeds, v_ref drawn per episode and "
            "observed; warm-started from the profile's speed family (its gain schedule).",
        ),
    ] = None,
    residual: Annotated[
        float | None,
        typer.Option(
            "--residual",
            help="R in (0, 2]: the action corrects the model-based controller's scaled action by at most R (the "
            "gain schedule with --vref-range, else the warm-start gait's LQR) instead of replacing it.",
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar.")] = False,
) -> None:
    """Train the three-phase TD3 policy; writes OUT/policy.pt (+ .json), logs and checkpoints.

    With --seeds, each seed trains as such a run in OUT/seed-N and OUT/seeds.json gathers them.

    Exit codes: 0 trained, 1 the final policy (with --seeds: any seed's) fails its targets (files
    still written), 2 a bad option or config, or an unreachable scheduler (nothing trained).
    """
    import dataclasses
    import pickle
    import zipfile

    from sebic.model import serialisation
    from sebic.rl.config import PushStage, TrainingConfig
    from sebic.rl.seeds import train_seeds
    from sebic.rl.training import train_phases

    check_folder(out, "--out")  # the run directory itself is the training layer's (resumable)
    seed_list = None
    if seeds is not None:
        if seed is not None:
            raise InputError("--seed and --seeds exclude each other: give the one seed as --seeds N")
        with reading():
            seed_list = parse_seeds(seeds)
        if survival not in ("quick", "full", "none"):
            raise InputError(f"--survival must be quick, full or none, got {survival!r}")
    n_jobs, scheduler = check_jobs_option(jobs, scheduler)
    prof = load_profile(profile)
    with reading("--profile" if config is None else config):
        cfg = (
            TrainingConfig.default_for(prof)
            if config is None
            else serialisation.load(TrainingConfig, readable_file(config, "--config"))
        )
    with reading():
        if seed is not None:
            cfg = dataclasses.replace(cfg, seed=seed)
        if push and cfg.push is None:
            cfg = dataclasses.replace(cfg, push=PushStage())
        if strides is not None:
            if strides < 1:
                raise ValueError(f"--strides must be a positive integer, got {strides}")
            cfg = dataclasses.replace(
                cfg, phases=tuple(dataclasses.replace(p, max_strides=strides) for p in cfg.phases)
            )
            if cfg.push is not None:
                stopping = dataclasses.replace(cfg.push.stopping, max_strides=strides)
                cfg = dataclasses.replace(cfg, push=dataclasses.replace(cfg.push, stopping=stopping))
        phase_list = None if phases is None else _parse_phases(phases)
        if vref_range is not None:
            cfg = dataclasses.replace(
                cfg, env=dataclasses.replace(cfg.env, v_ref_range=parse_speeds(vref_range, "--vref-range", 2))
            )
        if residual is not None:
            cfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, residual=residual))
    cfg = cfg.for_profile(prof)
    if encoder is not None:
        with reading("--encoder"):
            path = prof.encoder_path() if encoder == "shipped" else readable_file(Path(encoder), "--encoder")
            cfg = dataclasses.replace(cfg, encoder=str(path))
    if warm_start in ("none", "baseline"):
        with reading("--profile"):
            gait = prof.baseline_gait()
        if warm_start == "none":
            cfg = dataclasses.replace(cfg, warm_start=None)
    else:
        gait = read_gait(Path(warm_start), "--warm-start")
        with reading("--warm-start"):
            prof.check(gait.profile, f"gait {warm_start}")
    # a bad phase list or config the trainer refuses, a run directory it cannot resume from
    kinds = (ValueError, OSError, KeyError, EOFError, TimeoutError, pickle.UnpicklingError, zipfile.BadZipFile)
    if seed_list is not None:
        with reading(kinds=kinds):
            aggregate = train_seeds(
                cfg,
                seed_list,
                out,
                phases=phase_list,
                gait=gait,
                n_jobs=n_jobs,
                scheduler=scheduler,
                progress=not quiet,
            )
        if survival != "none":
            aggregate = _add_survival(aggregate, out, prof, survival, n_jobs)
        if not _print_seeds(aggregate, out):
            raise typer.Exit(1)
        return
    with reading(kinds=kinds):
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
    met = _evaluate_and_print(result.best_policy, 100, cfg.env.v_ref, gait, None, targets=True, spec=prof.gait)
    if cfg.env.v_ref_range is not None:  # a speed-conditioned policy: its tracking beside the gain schedule
        from sebic.cli.speed_schedule import report_schedule, track_and_print
        from sebic.control import resolve

        speeds = report_schedule(cfg.env.v_ref_range)
        met = (
            track_and_print(resolve(result.best_policy, gait=gait), result.best_policy, prof, speeds, 20, None) and met
        )
    if not met:
        raise typer.Exit(1)


def parse_speeds(text: str, option: str, count: int | None = None) -> tuple[float, ...]:
    """``option``'s comma-separated positive speeds (m/s), ``count`` of them if given; ``ValueError``
    naming the option otherwise."""
    try:
        values = tuple(float(part) for part in text.split(","))
    except ValueError:
        raise ValueError(f"{option} must be comma-separated speeds in m/s, e.g. 1.0,1.8,1.2, got {text!r}") from None
    if any(not (v > 0 and v < float("inf")) for v in values):
        raise ValueError(f"{option} speeds must be positive and finite, got {text!r}")
    if count is not None and len(values) != count:
        raise ValueError(f"{option} must be {count} speeds (LOW,HIGH), got {text!r}")
    return values


def parse_seeds(text: str) -> tuple[int, ...]:
    """``--seeds``: comma-separated seeds or ranges (``0-4``, ``0,2,5``, ``3``, ``0-2,7``) as a sorted
    tuple of distinct non-negative ints; ``ValueError`` naming ``--seeds`` for anything else or a repeat."""
    values: list[int] = []
    for part in text.split(","):
        low, dash, high = part.strip().partition("-")
        try:
            first, last = int(low), int(high if dash else low)
        except ValueError:
            raise ValueError(
                f"--seeds must be non-negative integers or ranges such as 0-4, separated by commas, got {text!r}"
            ) from None
        if not low.strip().isdigit() or (dash and not high.strip().isdigit()) or last < first:
            raise ValueError(f"--seeds: {part.strip()!r} is not a seed or an increasing range A-B (in {text!r})")
        values += range(first, last + 1)
    repeated = sorted({v for v in values if values.count(v) > 1})
    if repeated:
        raise ValueError(f"--seeds repeats seed {repeated[0]} (in {text!r})")
    return tuple(sorted(values))


def _add_survival(aggregate: dict, out: Path, prof, protocol: str, n_jobs: int) -> dict:  # prof: a Profile
    """``aggregate`` with each seed's robustness record (``--survival``: the survival and recovery shares,
    the paper's cases; :mod:`sebic.analysis.seed_survival`), rewritten to OUT/seeds.json."""
    import json

    from sebic.analysis.seed_survival import seed_survival, with_survival
    from sebic.rl.checkpoints import write_atomically

    typer.echo(f"robustness ({protocol} protocol) of each seed's policy ...", err=True)
    with reading("--profile"):
        gait = prof.baseline_gait()
    records = seed_survival(aggregate, out, gait, quick=protocol == "quick", n_jobs=max(n_jobs, 1))
    aggregate = with_survival(aggregate, records, protocol)
    write_atomically(out / "seeds.json", json.dumps(aggregate, indent=1) + "\n")
    return aggregate


def _print_seeds(aggregate: dict, out: Path) -> bool:
    """One line per seed and the IQM [95 % CI] of each metric; True if every seed's policy met its targets."""

    def num(value: float | None, spec: str, scale: float = 1.0) -> str:
        return "-" if value is None else format(scale * value, spec)

    for s in aggregate["summaries"]:
        f = s["final"]
        typer.echo(
            f"seed {s['seed']}: {f['strides']}/{f['requested']} strides, return/stride {num(f['mean_return'], '.3f')}, "
            f"v error {num(f['velocity_error'], '+.2f', 100)} %, E_t {num(f['effort'], '.3f')} N s/m, "
            f"ground friction {num(f['ground_friction_demand'], '.3f')}"
        )
    for name, e in aggregate["statistics"].items():
        if e is not None and e["iqm"] is not None:
            typer.echo(f"IQM {name} over {e['n']} seeds: {e['iqm']:.4g} [{e['low']:.4g}, {e['high']:.4g}]")
    typer.echo(f"wrote {out / 'seeds.json'}")
    return all(all((s["final"]["targets"] or {"evaluated": False}).values()) for s in aggregate["summaries"])


def _parse_phases(text: str) -> tuple[int, ...]:
    try:
        phases = tuple(int(p) for p in text.split(",") if p.strip())
    except ValueError:
        raise ValueError(f"--phases must be a comma-separated list of 1, 2, 3 (4 with --push), got {text!r}") from None
    if not phases:
        raise ValueError("--phases is empty")
    return phases


def _term_getter(term: str):
    return lambda e: f"{e.mean_terms()[term]:.4f}"


def _evaluate_and_print(
    policy, strides: int, vref: float, gait, out: Path | None, targets: bool = False, spec=None
) -> bool:
    """Print the evaluation of ``policy`` (a controller or a policy path) beside the baselines'; True
    if it survived (and, with ``targets``, met them: the profile's too, given its gait ``spec``, with
    E_t against the gait's). ``out``: also write the JSON there (atomically)."""
    from sebic.control import baseline_controllers, evaluate_controller, resolve

    policy = resolve(policy, gait=gait) if isinstance(policy, str | Path) else policy
    if getattr(policy, "speed_conditioned", False):
        policy.set_v_ref(vref)  # a speed-conditioned policy is asked for the evaluation's speed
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
        ("friction (contact)", lambda e: f"{e.summary()['friction_demand']:.3f}"),
        ("friction (ground)", lambda e: f"{e.summary()['ground_friction_demand']:.3f}"),
        ("bearing stance", lambda e: f"{100 * e.summary()['bearing_fraction']:.1f} %"),
        ("peak ground (BW)", lambda e: f"{e.summary()['peak_ground_bw']:.2f}"),
        *((f"mean {t}", _term_getter(t)) for t in ("R_s", "R_f", "R_v", "R_e")),
        ("return/stride (phase 3)", lambda e: f"{e.summary()['mean_return']:.4f}"),
    ]
    for label, get in rows:
        typer.echo(f"{label:<24}" + "".join(f"{get(e):>16}" for e in runs))
    effort = gait.metrics.get("effort") if spec is not None else None
    goals = runs[0].targets(spec, effort)
    for name, ok in goals.items():
        typer.echo(f"target: {name}: {'yes' if ok else 'NO'}")
    if out is not None:
        with writing(out):
            out.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(out, json.dumps({e.name: e.to_dict() for e in runs}, indent=1) + "\n")
        typer.echo(f"wrote {out}")
    return all(goals.values()) if targets else runs[0].survived


@app.command("merge-seeds")
@command_contract
def merge_seeds(
    first: Annotated[Path, typer.Argument(help="A seed study (seeds.json of sebic train --seeds).")],
    second: Annotated[Path, typer.Argument(help="Another seed study of the same configuration, other seeds.")],
    out: Annotated[Path, typer.Option("--out", help="The merged seeds.json to write.")] = Path("seeds.json"),
) -> None:
    """One seed study from two runs of the same configuration on different seeds (seeds reproduce
    bit for bit, so seeds 0-3 of one run and seed 4 of another are the study of seeds 0-4); the
    statistics are recomputed over all the seeds.

    Exit codes: 0 written, 2 a file that is not a seed study, studies of different configurations
    or with a seed in common, or a bad --out (nothing written).
    """
    from sebic.analysis.seed_merge import merge_studies

    check_file(out, "--out")
    studies = []
    for path, what in ((first, "FIRST"), (second, "SECOND")):
        with reading(f"{what} {path}"):
            studies.append(json.loads(readable_file(path, what).read_text()))
    with reading():
        merged = merge_studies(*studies)
    with writing(out):
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(out, json.dumps(merged, indent=1) + "\n")
    typer.echo(f"seeds {merged['seeds']} ({merged['profile']}) -> {out}")


@app.command()
@command_contract
def evaluate(
    policy: Annotated[
        Path | None, typer.Argument(help="Policy file (.pt with its .json); default: the profile's shipped policy.")
    ] = None,
    profile: Annotated[str, typer.Option("--profile", help=PROFILE_HELP)] = "paper",
    strides: Annotated[int, typer.Option("--strides", help="Strides to run from the baseline's fixed point.")] = 21,
    vref: Annotated[float, typer.Option("--vref", help="Reference speed of the speed term (m/s).")] = 1.5,
    out: Annotated[
        Path | None, typer.Option("--out", help="JSON with the summaries and per-stride data (limit-cycle plots).")
    ] = None,
    vref_schedule: Annotated[
        str | None,
        typer.Option(
            "--vref-schedule",
            help="Speeds to track in turn, e.g. 1.0,1.8,1.2 (m/s): a speed-conditioned policy (default: the "
            "profile's shipped one) against the gain-scheduled baseline of the speed family.",
        ),
    ] = None,
    segment_strides: Annotated[
        int, typer.Option("--segment-strides", help="With --vref-schedule: strides at each speed.")
    ] = 20,
) -> None:
    """Run a policy (and the open-loop and LQR baselines) for STRIDES strides and print its gait metrics.

    With --vref-schedule: track the speeds in turn, the policy beside the gain-scheduled baseline.

    Exit codes: 0 the policy ran every stride, 1 it fell or failed (reported), 2 a bad option or file.
    """
    from sebic.cli.speed_schedule import track_and_print
    from sebic.control import resolve

    if strides < 1:
        raise InputError(f"--strides must be positive, got {strides}")
    if segment_strides < 1:
        raise InputError(f"--segment-strides must be positive, got {segment_strides}")
    positive_option("--vref", vref)
    speeds = None
    if vref_schedule is not None:
        with reading():
            speeds = parse_speeds(vref_schedule, "--vref-schedule")
    if out is not None:
        check_file(out, "--out")
    prof = load_profile(profile)
    with reading("--profile"):
        gait = prof.baseline_gait()
    kind = "rl" if speeds is None else "rl-speed"
    # the one policy loader of evaluate and robustness: sebic.control.resolve (.pt: sebic.rl.policy.read_policy)
    with reading(f"the {prof.name} profile's shipped {kind} policy" if policy is None else policy):
        path = prof.policy_path(kind) if policy is None else readable_file(policy, "POLICY", missing_ok=True)
        controller = resolve(path, gait=gait)
        prof.check(getattr(controller, "meta", {}).get("profile"), f"policy {path}")
    if speeds is not None:
        if not track_and_print(controller, path, prof, speeds, segment_strides, out):
            raise typer.Exit(1)
        return
    survived = _evaluate_and_print(controller, strides, vref, gait, out, spec=prof.gait)
    if not survived:
        raise typer.Exit(1)
