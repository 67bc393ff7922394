"""The robustness targets, scored for every controller of a study, and which controller wins each.

A controller that returns to its gait is held to these targets (measured by ``sebic robustness``
on each profile, both push directions; :func:`target_scores`):

================================  ===========================================  =====================
target                            measured as                                  met when
================================  ===========================================  =====================
100 % BW, 0.1 s pulse             strides to return to its own undisturbed     <= 10 both ways
                                  gait (:attr:`CaseResult.recovery`), +x / -x
60 % BW, 0.4 s pulse              the same                                     <= 7 both ways
constant 14 % BW push             the last strides' speed (m/s), +x / -x       survived both ways,
                                                                               walking forward
speed kept                        share of the vanishing pushes after which    100 %
                                  the run ends within 5 % of v_ref
sweep survived                    share of the pulse sweep survived            >= 95 %
sweep recovered                   share of the pulse sweep recovered           >= 90 %
================================  ===========================================  =====================

Values read ``+x / -x``: strides, ``elsewhere`` (survived without returning to its gait),
``falls``, ``stalled`` or ``runaway`` (:func:`~sebic.analysis.robustness.runs.locomotion_status`).
A row's *best* controller is the one with the best measure (fewest strides in the worse
direction; the larger of the two speeds' minimum among those surviving both ways; the largest
share); ties go to the controller listed first. The scores read a study's stored results; nothing
is simulated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sebic.analysis.robustness import PAPER_TABLE3, CaseResult, RobustnessResults
from sebic.analysis.seed_survival import robustness_record

#: (target, Table 3 key, most strides) of the recovery targets.
RECOVERY_TARGETS: tuple[tuple[str, str, int], ...] = (
    ("100 % BW, 0.1 s pulse: recovered in <= 10 strides both ways", "pulse_100bw_0.1s", 10),
    ("60 % BW, 0.4 s pulse: recovered in <= 7 strides both ways", "pulse_60bw_0.4s", 7),
)
CONSTANT_TARGET = "constant 14 % BW push: survived both ways, walking forward"
CONSTANT_KEY = "constant_14bw"
#: (target, record share, least share) of the share targets.
SHARE_TARGETS: tuple[tuple[str, str, float], ...] = (
    ("back within 5 % of v_ref after every vanishing push", "speed_kept", 1.0),
    ("pulse sweep: >= 95 % survived", "sweep_survival", 0.95),
    ("pulse sweep: >= 90 % recovered", "sweep_recovery", 0.90),
)


@dataclass(frozen=True)
class TargetScore:
    """One target on every controller: ``values`` (controller -> the measure as text), ``met``
    (controller -> whether it meets the target), ``best`` (the winning controller, None if no
    controller has a measure) and ``paper`` (the paper's policy's value, as its Table 3 reports it:
    one direction, unstated; "not reported" where it has none)."""

    target: str
    values: dict[str, str]
    met: dict[str, bool]
    best: str | None
    paper: str = "not reported"


def _case(results: RobustnessResults, controller: str, key: str, direction: int) -> CaseResult | None:
    try:
        return results.case(controller, key, direction)
    except ValueError:  # a study without the paper's cases
        return None


def _failure(c: CaseResult) -> str:
    return c.fail_status if c.fail_status in ("stalled", "runaway") else "falls"


def _strides(c: CaseResult | None) -> str:
    if c is None:
        return "n/a"
    if not c.survived:
        return _failure(c)
    return "elsewhere" if c.recovery is None else str(c.recovery)


def _speed(c: CaseResult | None) -> str:
    if c is None:
        return "n/a"
    return f"{c.final_velocity:.2f} m/s" if c.survived else _failure(c)


def _best(measures: dict[str, float], higher: bool) -> str | None:
    finite = [(v if higher else -v, -i, n) for i, (n, v) in enumerate(measures.items()) if math.isfinite(v)]
    return max(finite)[2] if finite else None


def target_scores(results: RobustnessResults) -> list[TargetScore]:
    """Every target of the module's table for each controller of ``results``, in the table's order."""
    names = list(results.controllers)
    out: list[TargetScore] = []
    for target, key, most in RECOVERY_TARGETS:
        values, met, measure = {}, {}, {}
        for n in names:
            both = [_case(results, n, key, d) for d in (1, -1)]
            values[n] = " / ".join(_strides(c) for c in both)
            worst = max((c.recovery if c is not None and c.recovery is not None else math.inf) for c in both)
            met[n] = worst <= most
            measure[n] = worst
        paper = f"{PAPER_TABLE3[key]['recovery']} (one direction)"
        out.append(TargetScore(target, values, met, _best(measure, higher=False), paper))
    values, met, measure = {}, {}, {}
    for n in names:
        both = [_case(results, n, CONSTANT_KEY, d) for d in (1, -1)]
        values[n] = " / ".join(_speed(c) for c in both)
        speeds = [c.final_velocity if c is not None and c.survived else -math.inf for c in both]
        met[n] = min(speeds) > 0.0
        measure[n] = min(speeds)
    out.append(TargetScore(CONSTANT_TARGET, values, met, _best(measure, higher=True), "survived (one direction)"))
    records = {n: robustness_record(results, n) for n in names}
    for target, share, least in SHARE_TARGETS:
        shares = {n: records[n][share] for n in names}
        values = {n: "n/a" if v is None else f"{100 * v:.0f} %" for n, v in shares.items()}
        met = {n: v is not None and v >= least for n, v in shares.items()}
        measure = {n: -math.inf if v is None else v for n, v in shares.items()}
        out.append(TargetScore(target, values, met, _best(measure, higher=True)))
    return out


__all__ = ["CONSTANT_TARGET", "RECOVERY_TARGETS", "SHARE_TARGETS", "TargetScore", "target_scores"]
