"""``sebic evaluate --vref-schedule``: a speed-conditioned policy and the gain-scheduled baseline
tracking a sequence of speeds (:mod:`sebic.control.speed_tracking`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from sebic.cli.contract import InputError, reading, writing
from sebic.outputs import atomic_write


def report_schedule(v_ref_range: tuple[float, float]) -> tuple[float, ...]:
    """The schedule ``sebic train`` tracks after training a speed-conditioned policy: 1.0 -> 1.8 ->
    1.2 m/s when the range holds it, else its low end, high end and middle."""
    from sebic.control.speed_tracking import DEFAULT_SCHEDULE

    low, high = v_ref_range
    if all(low <= v <= high for v in DEFAULT_SCHEDULE):
        return DEFAULT_SCHEDULE
    return (low, high, 0.5 * (low + high))


def check_policy_speeds(controller: Any, path: object, speeds: tuple[float, ...]) -> tuple[float, float]:
    """The speed range a speed-conditioned ``controller`` was trained on; ``InputError`` when it is not
    speed-conditioned or a speed of the schedule lies outside that range."""
    if not getattr(controller, "speed_conditioned", False):
        raise InputError(
            f"policy {path} does not observe v_ref (a 6-D policy serves one speed); "
            "--vref-schedule needs one trained with sebic train --vref-range"
        )
    low, high = (float(v) for v in controller.meta["v_ref_range"])
    outside = [v for v in speeds if not low - 1e-9 <= v <= high + 1e-9]
    if outside:
        raise InputError(f"--vref-schedule: {outside} m/s outside the policy's training range [{low}, {high}] m/s")
    return low, high


def track_and_print(
    controller: Any, path: object, prof: Any, speeds: tuple[float, ...], segment: int, out: Path | None
) -> bool:
    """Run ``controller`` and the gain-scheduled baseline over ``speeds`` (``segment`` strides each),
    print the per-segment table and write ``out`` (JSON); True if the policy ran every stride."""
    from sebic.control.speed_tracking import ScheduledFeedback, segment_cells, track_speeds
    from sebic.optim.gain_schedule import GainSchedule, load_speed_family

    low, high = check_policy_speeds(controller, path, speeds)
    with reading("--profile"):
        schedule = GainSchedule.from_family(load_speed_family(prof.name), prof.leg, low, high)
    with reading("--vref-schedule"):
        runs = [
            track_speeds(c, speeds, schedule=schedule, leg=prof.leg, strides_per_speed=segment)
            for c in (controller, ScheduledFeedback(schedule))
        ]
    typer.echo(
        f"speed schedule {' -> '.join(f'{v:g}' for v in speeds)} m/s, {segment} strides each (profile {prof.name})"
    )
    typer.echo(
        f"{'controller':<16}{'v_ref':>7}{'settle':>8}{'final v':>9}{'E_t':>9}{'optimum':>9}{'ratio':>8}{'friction':>10}"
    )
    widths = (7, 8, 9, 9, 9, 8, 10)
    for run in runs:
        for seg in run.segments():
            typer.echo(
                f"{run.controller:<16}" + "".join(f"{c:>{w}}" for c, w in zip(segment_cells(seg), widths, strict=True))
            )
        typer.echo(f"{run.controller:<16}{'ran all strides' if run.completed else 'ended by ' + run.termination}")
    typer.echo("settle: strides until within 5 % of v_ref for good; E_t: mean over the settled strides")
    if out is not None:
        with writing(out):
            out.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(out, json.dumps({"profile": prof.name, "runs": [r.to_dict() for r in runs]}, indent=1) + "\n")
        typer.echo(f"wrote {out}")
    return runs[0].completed
