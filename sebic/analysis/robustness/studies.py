"""The robustness studies: the paper's pushes, pulse sweeps, constant-push limits, all of it
(:func:`compute_robustness`), run in parallel through :mod:`sebic.parallel`."""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from sebic.analysis.robustness.metrics import CaseResult, case_metrics
from sebic.analysis.robustness.protocol import (
    DEFAULT_PULSE_GRID,
    DIRECTIONS,
    PAPER_PUSHES,
    PUSH_CLOCK,
    QUICK_PROTOCOL,
    QUICK_PULSE_GRID,
    PulseGrid,
    Push,
    RobustnessProtocol,
    check_direction,
    paper_cases,
)
from sebic.analysis.robustness.results import PulseSweep, PushLimit, RobustnessResults, Table3Row, table3_rows
from sebic.analysis.robustness.runs import RunSeries, Start, reference_runs, simulate_runs, warm_start
from sebic.control import resolve_controllers
from sebic.control.controllers import StrideController
from sebic.model import Leg
from sebic.model import validation as check
from sebic.optim import Gait, load_baseline, validate_gait
from sebic.parallel import check_jobs, parallel_map

#: What the studies accept as ``controllers``: stride controllers and/or registry specs
#: (:func:`sebic.control.resolve_controllers`), a name -> controller mapping, or None (the open loop and LQR).
Controllers = Mapping[str, StrideController] | Iterable[StrideController | str] | str | None


def run_cases(
    leg: Leg,
    controller: StrideController,
    start: Start,
    pushes: Sequence[Push],
    references: Mapping[float, RunSeries],
    protocol: RobustnessProtocol,
    *,
    keep_series: bool = False,
) -> list[CaseResult]:
    """Pushes that share one disturbance (equal :attr:`Push.shape_key`, any onsets) as the rows of one
    batched run; ``references`` by onset (from :func:`reference_runs`). One joblib task."""
    pushes = list(pushes)
    if not pushes:
        return []
    shape = pushes[0].shape_key
    if any(p.shape_key != shape for p in pushes):
        raise ValueError("run_cases: the pushes must share amplitude and width (they differ only in onset)")
    missing = sorted({p.onset for p in pushes} - set(references))
    if missing:
        raise ValueError(f"run_cases: no reference run for onset(s) {missing}")
    onsets = np.array([p.onset for p in pushes])
    runs = simulate_runs(
        leg,
        controller,
        np.repeat(start.state[None, :], len(pushes), axis=0),
        PUSH_CLOCK - onsets,
        protocol.n_after,
        protocol,
        pushes[0].disturbance(),
    )
    before = start.warmup.impact_states[:-1]
    return [
        case_metrics(controller.name, p, run, references[p.onset], protocol, keep_series=keep_series, before=before)
        for p, run in zip(pushes, runs, strict=True)
    ]


# ---- the studies --------------------------------------------------------------------------------


def _setup(
    controllers: Controllers, gait: Gait | None, protocol: RobustnessProtocol | None
) -> tuple[tuple[StrideController, ...], Gait, RobustnessProtocol]:
    gait = load_baseline() if gait is None else gait
    validate_gait(gait)  # an ok Gait whose fixed point re-simulates to itself, before any push runs
    protocol = RobustnessProtocol() if protocol is None else protocol
    if not isinstance(protocol, RobustnessProtocol):
        raise ValueError(f"protocol must be a RobustnessProtocol, got {type(protocol).__name__}")
    return resolve_controllers(controllers, gait=gait), gait, protocol


def _directions(owner: str, directions: Iterable[int]) -> tuple[int, ...]:
    out = tuple(check_direction(owner, d) for d in directions)
    if not out or len(set(out)) != len(out):
        raise ValueError(f"{owner}: directions must be a non-empty selection of +1/-1 without repeats, got {out}")
    return out


def run_pushes(
    controllers: Controllers = None,
    pushes: Sequence[Push] = (),
    *,
    gait: Gait | None = None,
    protocol: RobustnessProtocol | None = None,
    keep_series: bool = False,
    n_jobs: int = 1,
    scheduler: str | None = None,
    progress: bool = False,
) -> tuple[CaseResult, ...]:
    """Every push on every controller: results controller-major, pushes in the given order.

    ``controllers``: stride controllers or baseline names (:func:`~sebic.control.controllers.
    resolve_controllers`; None = open loop and LQR of ``gait``), ``gait`` the leg and start (None:
    the shipped baseline). Pushes with equal :attr:`Push.shape_key` run as one batched task per
    controller; the tasks run in parallel (``n_jobs``, ``scheduler``: :func:`parallel_map`).
    """
    ctrls, gait, protocol = _setup(controllers, gait, protocol)
    pushes = list(pushes)
    for p in pushes:
        if not isinstance(p, Push):
            raise ValueError(f"pushes must hold Push, got {type(p).__name__}")
    n_jobs, scheduler = check_jobs(n_jobs, scheduler, owner="run_pushes.n_jobs")
    groups: dict[tuple, list[int]] = {}
    for i, p in enumerate(pushes):
        groups.setdefault(p.shape_key, []).append(i)
    tasks, where = [], []
    for ctrl in ctrls:
        start = warm_start(gait.leg, ctrl, gait.impact_state, protocol)
        refs = reference_runs(gait.leg, ctrl, start, [p.onset for p in pushes] or [0.0], protocol)
        for members in groups.values():
            tasks.append(
                (
                    gait.leg,
                    ctrl,
                    start,
                    [pushes[i] for i in members],
                    {pushes[i].onset: refs[pushes[i].onset] for i in members},
                    protocol,
                    keep_series,
                )
            )
            where.append((ctrl.name, members))
    results = parallel_map(_run_cases_task, tasks, n_jobs=n_jobs, scheduler=scheduler, progress=progress, desc="pushes")
    by_key: dict[tuple[str, int], CaseResult] = {}
    for (name, members), res in zip(where, results, strict=True):
        for i, r in zip(members, res, strict=True):
            by_key[(name, i)] = r
    return tuple(by_key[(c.name, i)] for c in ctrls for i in range(len(pushes)))


def _run_cases_task(
    leg: Leg,
    ctrl: StrideController,
    start: Start,
    pushes: list[Push],
    refs: dict[float, RunSeries],
    protocol: RobustnessProtocol,
    keep: bool,
) -> list[CaseResult]:
    return run_cases(leg, ctrl, start, pushes, refs, protocol, keep_series=keep)


def run_paper_cases(
    controllers: Controllers = None,
    *,
    gait: Gait | None = None,
    protocol: RobustnessProtocol | None = None,
    directions: Iterable[int] = DIRECTIONS,
    onset: float = 0.0,
    n_jobs: int = 1,
    scheduler: str | None = None,
    progress: bool = False,
) -> tuple[CaseResult, ...]:
    """The paper's three pushes (:func:`paper_cases`) in each direction on each controller, series kept."""
    gait = load_baseline() if gait is None else gait
    dirs = _directions("run_paper_cases", directions)
    pushes = [p for d in dirs for p in paper_cases(gait.leg.body_weight, d, onset)]
    return run_pushes(
        controllers,
        pushes,
        gait=gait,
        protocol=protocol,
        keep_series=True,
        n_jobs=n_jobs,
        scheduler=scheduler,
        progress=progress,
    )


def table3(
    controllers: Controllers = None,
    *,
    gait: Gait | None = None,
    protocol: RobustnessProtocol | None = None,
    directions: Iterable[int] = DIRECTIONS,
    onset: float = 0.0,
    n_jobs: int = 1,
    scheduler: str | None = None,
    progress: bool = False,
) -> list[Table3Row]:
    """The paper's Table 3 for ``controllers`` (rows: push-major within a direction, then controller),
    beside the paper's values (:data:`PAPER_TABLE3`). Arguments as :func:`run_paper_cases`."""
    gait = load_baseline() if gait is None else gait
    cases = run_paper_cases(
        controllers,
        gait=gait,
        protocol=protocol,
        directions=directions,
        onset=onset,
        n_jobs=n_jobs,
        scheduler=scheduler,
        progress=progress,
    )
    order = {k: i for i, k in enumerate(PAPER_PUSHES)}
    cases = sorted(cases, key=lambda c: (c.push.amplitude < 0, order[c.push.key]))  # stable: controller order kept
    return table3_rows(cases, gait.leg.body_weight)


def sweep_pulses(
    controllers: Controllers = None,
    grid: PulseGrid = DEFAULT_PULSE_GRID,
    *,
    gait: Gait | None = None,
    protocol: RobustnessProtocol | None = None,
    n_jobs: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
) -> PulseSweep:
    """Every square pulse of ``grid`` on every controller (a task per controller, amplitude and width,
    its onsets as the rows of one batched run), in parallel (``n_jobs``, ``scheduler``: :func:`parallel_map`)."""
    if not isinstance(grid, PulseGrid):
        raise ValueError(f"grid must be a PulseGrid, got {type(grid).__name__}")
    ctrls, gait, protocol = _setup(controllers, gait, protocol)
    n_jobs, scheduler = check_jobs(n_jobs, scheduler, owner="sweep_pulses.n_jobs")
    t0 = time.perf_counter()
    bw = gait.leg.body_weight
    tasks = []
    for ctrl in ctrls:
        start = warm_start(gait.leg, ctrl, gait.impact_state, protocol)
        onsets = [ph * start.stride_time for ph in grid.phases]
        refs = reference_runs(gait.leg, ctrl, start, onsets, protocol)
        for a in grid.amplitudes:
            for w in grid.widths:
                pushes = [
                    Push.of_bw(a, bw, w, o, key=f"pulse {a:g} BW x {w:g} s, phase {ph:g}")
                    for ph, o in zip(grid.phases, onsets, strict=True)
                ]
                tasks.append((gait.leg, ctrl, start, pushes, {o: refs[o] for o in onsets}, protocol, False))
    results = parallel_map(
        _run_cases_task, tasks, n_jobs=n_jobs, scheduler=scheduler, progress=progress, desc="pulse sweep"
    )
    cases = tuple(c for res in results for c in res)
    return PulseSweep(grid, protocol, bw, tuple(c.name for c in ctrls), cases, time.perf_counter() - t0)


def bisect_constant_push(
    leg: Leg,
    controller: StrideController,
    start: Start,
    reference: RunSeries,
    protocol: RobustnessProtocol,
    direction: int,
    upper: float,
    tol: float,
) -> PushLimit:
    """Bisection for :func:`constant_push_limits` on one controller and direction (one joblib task).

    ``reference`` is the onset-0 reference run. First ``upper`` (fraction of BW) is tried; if it is
    survived, that is the answer. Otherwise ``[0, upper]`` is halved until ``failed_at - survived_at
    <= tol`` (zero push: survived by the reference).
    """
    bw = leg.body_weight
    refs = {0.0: reference}
    evaluations = 0

    def survives(frac: float) -> bool:
        nonlocal evaluations
        evaluations += 1
        push = Push.of_bw(direction * frac, bw, None, 0.0, key="constant")
        return run_cases(leg, controller, start, [push], refs, protocol)[0].survived

    if survives(upper):
        return PushLimit(controller.name, direction, upper, None, tol, upper, evaluations)
    lo, hi = 0.0, upper
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if survives(mid):
            lo = mid
        else:
            hi = mid
    return PushLimit(controller.name, direction, lo, hi, tol, upper, evaluations)


def constant_push_limits(
    controllers: Controllers = None,
    *,
    gait: Gait | None = None,
    protocol: RobustnessProtocol | None = None,
    directions: Iterable[int] = DIRECTIONS,
    upper: float = 1.0,
    tol: float = 0.005,
    n_jobs: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
) -> tuple[PushLimit, ...]:
    """The largest constant push (fraction of BW, from onset 0) each controller survives for the whole
    run, per direction, by bisection on ``[0, upper]`` to ``tol`` (default 0.005 BW, about 0.34 N);
    a task per controller and direction (``n_jobs``, ``scheduler``: :func:`parallel_map`).
    Results controller-major, directions in the given order."""
    ctrls, gait, protocol = _setup(controllers, gait, protocol)
    dirs = _directions("constant_push_limits", directions)
    upper = check.positive("constant_push_limits", "upper", upper)
    tol = check.positive("constant_push_limits", "tol", tol)
    n_jobs, scheduler = check_jobs(n_jobs, scheduler, owner="constant_push_limits.n_jobs")
    tasks = []
    for ctrl in ctrls:
        start = warm_start(gait.leg, ctrl, gait.impact_state, protocol)
        ref = reference_runs(gait.leg, ctrl, start, [0.0], protocol)[0.0]
        tasks += [(gait.leg, ctrl, start, ref, protocol, d, upper, tol) for d in dirs]
    return tuple(
        parallel_map(
            bisect_constant_push,
            tasks,
            n_jobs=n_jobs,
            scheduler=scheduler,
            progress=progress,
            desc="constant-push limits",
        )
    )


def compute_robustness(
    controllers: Controllers = None,
    quick: bool = False,
    *,
    gait: Gait | None = None,
    cases_only: bool = False,
    n_jobs: int = 1,
    scheduler: str | None = None,
    progress: bool = False,
) -> RobustnessResults:
    """The whole study for ``controllers`` (None: open loop and LQR of the shipped baseline).

    Default: :class:`RobustnessProtocol` (50 strides), the paper's cases both ways,
    :data:`DEFAULT_PULSE_GRID` (160 pulses per controller) and the constant-push limits both ways
    (tol 0.005 BW). ``quick``: :data:`QUICK_PROTOCOL`, :data:`QUICK_PULSE_GRID` and limits to 0.02 BW.
    ``cases_only``: the paper's cases alone (no sweep, no limits), for controllers whose every
    decision under a push is a search (the push-aware lookahead).
    Measured on one core (``n_jobs=1``, a 2-core machine shared with a training run) for open loop +
    LQR: about 20 s by default (paper cases 2.3 s, pulse sweep 15 s, limits 2 s) and about 4 s quick,
    plus about 3 s of imports (``sebic.rl`` pulls in torch) and simulator start-up.
    """
    ctrls, gait, _ = _setup(controllers, gait, None)
    protocol = QUICK_PROTOCOL if quick else RobustnessProtocol()
    grid = QUICK_PULSE_GRID if quick else DEFAULT_PULSE_GRID
    common = {"gait": gait, "protocol": protocol, "n_jobs": n_jobs, "scheduler": scheduler, "progress": progress}
    timings: dict[str, float] = {}
    t = time.perf_counter()
    cases = run_paper_cases(ctrls, **common)
    timings["paper cases"] = time.perf_counter() - t
    sweep, limits = None, ()
    if not cases_only:
        t = time.perf_counter()
        sweep = sweep_pulses(ctrls, grid, **common)
        timings["pulse sweep"] = time.perf_counter() - t
        t = time.perf_counter()
        limits = constant_push_limits(ctrls, tol=0.02 if quick else 0.005, **common)
        timings["constant-push limits"] = time.perf_counter() - t
    timings["total"] = sum(timings.values())
    return RobustnessResults(
        protocol,
        gait.leg.body_weight,
        tuple(c.name for c in ctrls),
        cases,
        sweep,
        limits,
        bool(quick),
        timings,
        gait.profile or "paper",
    )
