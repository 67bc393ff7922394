"""Periodic gaits by collocation on the simulator's own contact law: the schedule iteration.

:class:`~sebic.optim.collocation.GaitNLP` with a ``schedule`` collocates the stance segment by segment
with the exact force law of each (:mod:`sebic.optim.contact_schedule`), so its stride is the
simulator's, to the mesh's accuracy, as long as the gait keeps that sequence of slides, sticks and
unloaded spells. An optimum usually has another sequence than the stride it started from (a slide
that shrinks away, a slip that appears). :func:`solve_scheduled` therefore alternates:

1. the periodic gait at ``v_ref`` on the start's schedule (the continuation of
   :func:`~sebic.optim.collocation_continuation.solve_from_stride`: collocate the start's stride, close its
   periodicity gap and move its speed, then minimise);
2. simulate the collocated gait and read its schedule; if it is the one collocated and the last
   solve was a full minimisation, stop: the optimum keeps its schedule;
3. otherwise collocate that simulated stride on its own schedule (the nearest periodic gait at
   ``v_ref``) and minimise again; where a full minimisation fails (the schedule it needs is not
   this one), take a proximal-point step instead (``E_t + weight |z - z_k|^2``, scaled units),
   which moves towards lower ``E_t`` while keeping near enough for the next schedule to be read
   (and only such steps on that schedule afterwards: a failed minimisation costs its whole budget),
   each longer than the last while they converge (:data:`WEIGHT_SHRINK`);
   a step that no longer moves (:data:`STATIONARY_STEP`) counts as a minimum, since a fixed point of
   the proximal map is a stationary point of the problem.

It ends after ``rounds`` rounds with the last schedule-consistent gait and says so. The result is
the collocated gait, not yet a fixed point of the simulator: :func:`sebic.optim.baseline.optimise_gait`
polishes it (``method="collocation"``).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from sebic.model import Leg
from sebic.model.results import StrideResult
from sebic.optim.action_scaling import to_unit
from sebic.optim.collocation import GaitNLP
from sebic.optim.collocation_continuation import solve_from_stride
from sebic.optim.collocation_options import CollocationOptions, CollocationResult
from sebic.optim.contact_schedule import Segment, contact_schedule, schedule_key

#: IPOPT iterations of the solves that move a gait onto a schedule (the start's continuation, the
#: nearest periodic gait on a new schedule): from a simulated stride they take 10-150.
ROUND_ITER = 150
#: IPOPT iterations of a full minimisation and of a proximal step: ones that converge take 10-40, and
#: one that fails costs its whole budget at 0.1-0.16 s an iteration (failing iterates are hard).
FULL_ITER = 50
STEP_ITER = 100
#: A proximal step shorter than this (scaled units) ends the iteration: its start is stationary.
STATIONARY_STEP = 1e-6
#: Proximal-point weight (per squared scaled unit) of a step where a full minimisation fails. From
#: the paper profile's default start 0.1 reaches the optimum in 4 schedule rounds, 1.0 in 7; with
#: 0.01 the first step does not converge.
PROXIMAL_WEIGHT = 0.1
#: From the second converged proximal step in a row on one schedule, each multiplies the weight by
#: WEIGHT_SHRINK (a longer next step; down to MIN_WEIGHT); a failed one divides it once before giving
#: up (from the paper's default start a third step at 0.03 fails; at 0.1 it converges). With a fixed
#: weight the realisable optimum carried to 1.4 m/s took 12 steps to go 0.1 N s/m down its valley.
WEIGHT_SHRINK = 0.3
MIN_WEIGHT = 1e-3


@dataclass(frozen=True)
class ScheduledResult:
    """The outcome: ``result`` (the last collocation, ``ok`` when it converged on a schedule the
    simulator confirms), ``schedule`` (its segments), ``rounds`` (schedules tried), ``message`` and
    ``history`` (per round: the schedule's kinds, ``E_t`` and whether it was a full minimisation) and
    ``nlp``."""

    ok: bool
    message: str
    result: CollocationResult
    schedule: tuple[Segment, ...]
    rounds: int
    solve_time: float
    history: list[dict] = field(default_factory=list)
    #: The NLP of the final schedule, which solved ``result`` (an ok result's; for warm re-solves).
    nlp: GaitNLP | None = field(default=None, repr=False, compare=False)


def _point(res: CollocationResult) -> np.ndarray:
    return np.concatenate([res.impact_state, to_unit(res.theta)])


def _kinds(schedule: tuple[Segment, ...]) -> str:
    return " > ".join(seg.kind + ("+" if seg.direction > 0 else "-" if seg.direction < 0 else "") for seg in schedule)


def solve_scheduled(
    leg: Leg,
    options: CollocationOptions,
    stride: StrideResult,
    theta: np.ndarray,
    *,
    rounds: int = 12,
    weight: float = PROXIMAL_WEIGHT,
    progress: bool = False,
) -> ScheduledResult:
    """The least-``E_t`` periodic gait at ``options.v_ref`` from ``stride`` (simulated from ``theta``
    (6,) with ``trajectory=True``; it need not be periodic), on schedules the simulator confirms
    (module docstring)."""
    if rounds < 1:
        raise ValueError(f"solve_scheduled.rounds must be >= 1, got {rounds!r}")
    if not weight > 0:
        raise ValueError(f"solve_scheduled.weight must be > 0, got {weight!r}")
    t0 = time.perf_counter()
    v_ref = options.v_ref
    options = dataclasses.replace(options, max_iter=ROUND_ITER)
    schedule = contact_schedule(stride)
    nlp = GaitNLP(leg, options, schedule=schedule)
    res = solve_from_stride(nlp, stride, theta, final_iter=FULL_ITER)

    def solve(nlp: GaitNLP, limit: int, **kwargs: object) -> CollocationResult:
        nlp.set_max_iter(limit)
        return nlp.solve(v_ref=v_ref, **kwargs)

    full = res.ok
    stiff: set[tuple] = set()  # schedules whose full minimisation failed: only proximal steps there
    if not res.ok:
        if nlp.last_feasible is None:
            return ScheduledResult(False, res.message, res, schedule, 1, time.perf_counter() - t0)
        res = nlp.last_feasible
        stiff.add(schedule_key(schedule))
    history: list[dict] = []
    w, streak = weight, 0  # the proximal weight and the converged steps on this schedule in a row
    for k in range(1, rounds + 1):
        history.append({"schedule": _kinds(schedule), "effort": res.objective, "full": full})
        if progress:
            state = "minimum" if full else "step"
            print(f"  [schedule {k}] {_kinds(schedule)}: E_t {res.objective:.7f} ({state})", flush=True)
        sim = leg.stride(res.impact_state, res.theta, trajectory=True, check_bounds=False)
        if not sim.ok:
            msg = f"the collocated gait's stride did not end ok ({sim.status.label})"
            return ScheduledResult(False, msg, res, schedule, k, time.perf_counter() - t0, history)
        try:
            read = contact_schedule(sim)
        except ValueError as exc:
            return ScheduledResult(False, str(exc), res, schedule, k, time.perf_counter() - t0, history)
        same = schedule_key(read) == schedule_key(schedule)
        if same and full:
            return ScheduledResult(True, "solved", res, schedule, k, time.perf_counter() - t0, history, nlp)
        if not same:  # the nearest periodic gait on the simulator's schedule
            schedule, w, streak = read, weight, 0
            nlp = GaitNLP(leg, options, schedule=schedule)
            nlp.guess_from_stride(sim, res.theta)
            moved = solve(nlp, ROUND_ITER, proximal=_point(res))
            if not moved.ok:
                msg = f"no periodic gait on the schedule {_kinds(schedule)}: {moved.message}"
                return ScheduledResult(False, msg, res, schedule, k, time.perf_counter() - t0, history)
            res = moved
        trial = None if schedule_key(schedule) in stiff else solve(nlp, FULL_ITER, warm=res.warm)
        full = trial is not None and trial.ok
        if not full:
            stiff.add(schedule_key(schedule))
            trial = solve(nlp, STEP_ITER, warm=res.warm, proximal=_point(res), proximal_weight=w)
            if not trial.ok:  # a shorter step, once
                w, streak = w / WEIGHT_SHRINK, 0
                trial = solve(nlp, STEP_ITER, warm=res.warm, proximal=_point(res), proximal_weight=w)
            if not trial.ok:
                msg = f"no step on the schedule {_kinds(schedule)}: {trial.message}"
                return ScheduledResult(False, msg, res, schedule, k, time.perf_counter() - t0, history)
            # A point the proximal step does not move is a stationary point of E_t on this schedule.
            full = float(np.max(np.abs(_point(trial) - _point(res)))) < STATIONARY_STEP
            streak += 1
            if streak >= 2:  # steps that keep converging: the next one longer
                w = max(w * WEIGHT_SHRINK, MIN_WEIGHT)
        res = trial
    msg = f"no schedule the simulator confirms within {rounds} rounds"
    return ScheduledResult(False, msg, res, schedule, rounds, time.perf_counter() - t0, history)


__all__ = [
    "MIN_WEIGHT",
    "PROXIMAL_WEIGHT",
    "FULL_ITER",
    "ROUND_ITER",
    "STEP_ITER",
    "STATIONARY_STEP",
    "WEIGHT_SHRINK",
    "ScheduledResult",
    "solve_scheduled",
]
