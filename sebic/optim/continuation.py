"""Continuation of optimal gaits along one option of the optimiser (speed, force cap, ...).

:func:`continue_gaits` starts from a solved gait at ``start_value`` of an option of
:class:`~sebic.optim.baseline.BaselineOptions` (``v_ref``, ``max_peak_bw``, ...) and walks to each
requested value, nearest first on each side, solving every value with
:func:`~sebic.optim.baseline.optimise_gait` warm-started from the last solved gait. A value that
fails is approached in smaller steps (halving towards it from the last solved value, down to
``min_step``); if it still fails, the walk stops on that side and the remaining values there are
reported failed, with the reason. The speed family and the gait frontier are both such walks.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

from sebic.model import validation as check
from sebic.optim.baseline import BaselineOptions, Gait, optimise_gait


def continue_gaits(
    start: Gait,
    field: str,
    values: Sequence[float],
    *,
    start_value: float,
    options: BaselineOptions | None = None,
    min_step: float,
    report: Callable[[float, Gait], None] | None = None,
) -> dict[float, Gait]:
    """The optimal gait of ``start.leg`` at each of ``values`` of option ``field``, continued from
    ``start`` (solved at ``start_value``). Failed values map to a not-ok copy of ``start`` whose
    ``message`` says where the continuation stopped and why. ``report(value, gait)`` is called as
    each value is settled (progress)."""
    if not isinstance(start, Gait) or not start.ok:
        raise ValueError("continuation needs an ok Gait to start from")
    options = options or start.options
    if field not in {f.name for f in dataclasses.fields(BaselineOptions)}:
        raise ValueError(f"continuation: {field!r} is not a BaselineOptions field")
    min_step = check.positive("continuation", "min_step", min_step)
    leg = start.leg

    def solve(value: float, guess: Gait) -> Gait:
        opts = dataclasses.replace(options, **{field: value})
        return optimise_gait(leg, opts, guess=(guess.impact_state, guess.theta))

    out: dict[float, Gait] = {}
    for side in (1, -1):
        ahead = sorted(
            {v for v in values if (v >= start_value if side > 0 else v < start_value)},
            key=lambda v: abs(v - start_value),
        )
        last, v_last, stopped = start, start_value, ""
        for v in ahead:
            target = v
            while not stopped:
                g = solve(target, last)
                if g.ok:
                    last, v_last = g, target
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
