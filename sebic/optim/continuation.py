"""Continuation of optimal gaits along one option of the optimiser (speed, force cap, ...).

:func:`continue_gaits` starts from a solved gait at ``start_value`` of an option of
:class:`~sebic.optim.baseline.BaselineOptions` (``v_ref``, ``max_peak_bw``, ...) and walks to each
requested value, nearest first on each side, solving every value with
:func:`~sebic.optim.baseline.optimise_gait` warm-started from the last solved gait. A value that
fails is approached in smaller steps (halving towards it from the last solved value, down to
``min_step``); if it still fails, the walk stops on that side and the remaining values there are
reported failed, with the reason. When ``start_value`` is itself requested it is solved first and
both sides walk from that solution (a guess that is not quite optimal, such as a gait shipped by an
older optimiser, would otherwise start the side below from another point than the side above).
The speed family and the gait frontier are both such walks.
Under gait limits (the constrained SQP, ``BaselineOptions.constrained``) each value after the
first is started from the secant through the last two solved gaits, the start included
(:func:`predict`): the SQP's warm solve carries its start's active set, and the secant's start is
off the new value's gait by the square of the step, the last gait by the step. Without limits the
walk starts from the last gait: the projected gradient stops within its iteration budget, and a
secant through gaits it left unconverged sent the paper family's walk down in speed to a branch
1-4 % higher in ``E_t`` (0.5-1.0 m/s).
The two sides are independent walks: with ``n_jobs=2`` they run at once (:mod:`sebic.parallel`),
with the same result as one after the other.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from sebic.model import validation as check
from sebic.optim.baseline import BaselineOptions, Gait, optimise_gait
from sebic.parallel import check_jobs, parallel_map


def continue_gaits(
    start: Gait,
    field: str,
    values: Sequence[float],
    *,
    start_value: float,
    options: BaselineOptions | None = None,
    min_step: float,
    report: Callable[[float, Gait], None] | None = None,
    n_jobs: int = 1,
) -> dict[float, Gait]:
    """The optimal gait of ``start.leg`` at each of ``values`` of option ``field``, continued from
    ``start`` (solved at ``start_value``). Failed values map to a not-ok copy of ``start`` whose
    ``message`` says where the continuation stopped and why. ``report(value, gait)`` is called as
    each value is settled (progress; in the worker with ``n_jobs`` > 1). ``n_jobs``: local processes
    for the two sides (:func:`sebic.parallel.parallel_map`)."""
    if not isinstance(start, Gait) or not start.ok:
        raise ValueError("continuation needs an ok Gait to start from")
    options = options or start.options
    if field not in {f.name for f in dataclasses.fields(BaselineOptions)}:
        raise ValueError(f"continuation: {field!r} is not a BaselineOptions field")
    min_step = check.positive("continuation", "min_step", min_step)
    n_jobs, _ = check_jobs(n_jobs, owner="continuation.n_jobs")
    out: dict[float, Gait] = {}
    if start_value in values:  # re-solve the start first: both sides then walk from that optimum
        opts = dataclasses.replace(options, **{field: start_value})
        here = optimise_gait(start.leg, opts, guess=(start.impact_state, start.theta))
        if here.ok:
            out[start_value], start = here, here
            if report is not None:
                report(start_value, here)
    sides = [
        sorted(
            {v for v in values if (v >= start_value if side > 0 else v < start_value) and v not in out},
            key=lambda v: abs(v - start_value),
        )
        for side in (1, -1)
    ]
    tasks = [(start, field, ahead, start_value, options, min_step, report) for ahead in sides if ahead]
    for walked in parallel_map(_walk, tasks, n_jobs=min(n_jobs, max(len(tasks), 1))):
        out.update(walked)
    return out


def _walk(
    start: Gait,
    field: str,
    ahead: Sequence[float],
    start_value: float,
    options: BaselineOptions,
    min_step: float,
    report: Callable[[float, Gait], None] | None,
) -> dict[float, Gait]:
    """One side of :func:`continue_gaits`: ``ahead`` nearest first."""

    def solve(value: float) -> Gait:
        opts = dataclasses.replace(options, **{field: value})
        s, theta = predict(value, (v_last, last), previous if options.constrained else None)
        return optimise_gait(last.leg, opts, guess=(s, theta))  # co-design: the last gait's design

    out: dict[float, Gait] = {}
    last, v_last, stopped = start, start_value, ""
    previous: tuple[float, Gait] | None = None
    for v in ahead:
        target = v
        while not stopped:
            g = solve(target)
            if g.ok:
                previous, last, v_last = (v_last, last), g, target
                if target == v:
                    break
                target = v
            elif abs(target - v_last) / 2 < min_step:
                stopped = f"continuation stopped at {field} = {v_last:.3f}: {g.message}"
            else:
                target = v_last + (target - v_last) / 2
        out[v] = dataclasses.replace(start, ok=False, message=stopped) if stopped else last
        if report is not None:
            report(v, out[v])
    return out


def predict(
    value: float, last: tuple[float, Gait], previous: tuple[float, Gait] | None
) -> tuple[np.ndarray, np.ndarray]:
    """The guess ``(s, theta)`` at ``value``: the secant through the last two solved gaits of the walk
    (``(value, gait)`` pairs), extrapolated to ``value`` and ``theta`` clipped to its bounds; the last
    gait itself while there is only one."""
    v1, g1 = last
    if previous is None or previous[0] == v1:
        return g1.impact_state, g1.theta
    v0, g0 = previous
    k = (value - v1) / (v1 - v0)
    theta = g1.theta + k * (g1.theta - g0.theta)
    return g1.impact_state + k * (g1.impact_state - g0.impact_state), g1.leg.actuation.bounds.clip(theta)
