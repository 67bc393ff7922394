"""What a disturbed run is measured by against its reference: survival, recovery to the undisturbed
gait, settling on any cycle, reward changes (:class:`CaseResult`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sebic.analysis.robustness.protocol import REWARDS, Push, RobustnessProtocol, nan_to_none, none_to_nan
from sebic.analysis.robustness.runs import RunSeries, locomotion_status
from sebic.model import STATE_SCALE, scaled_distance
from sebic.model import validation as check

# ---- metrics ------------------------------------------------------------------------------------


def period_distance(states: np.ndarray, period: int) -> np.ndarray:
    """Per row ``m`` of ``states`` (m, 6): ``max_i |s_{m,i} - s_{m-period,i}| / STATE_SCALE_i``, the
    distance to the state ``period`` rows before; NaN for the first ``period`` rows. Shape (m,)."""
    s = np.asarray(states, dtype=float)
    p = check.integer("period_distance", "period", period, 1)
    out = np.full(len(s), np.nan)
    if len(s) > p:
        out[p:] = np.max(np.abs(s[p:] - s[:-p]) / STATE_SCALE, axis=1)
    return out


def _first_run(good: np.ndarray, starts: np.ndarray, end: float, k: int) -> int | None:
    """The first touchdown ``j`` at or after ``end`` (s; ``starts[j]`` its time) with ``good[j : j + k]`` all true."""
    for j in range(len(good) + 1 - k):
        if starts[j] >= end - 1e-9 and bool(np.all(good[j : j + k])):
            return j
    return None


def settling(
    run: RunSeries, push: Push, protocol: RobustnessProtocol, before: np.ndarray | None = None
) -> tuple[int | None, int | None]:
    """``(settled, cycle_period)`` of a disturbed ``run`` of ``protocol.n_after`` strides (module
    docstring): the first touchdown after the push ended from which it is periodic with period 1 or 2
    for ``recovery_run`` touchdowns in a row, and the least such period; ``(None, None)`` if none.
    ``before`` (h, 6): the touchdowns before the onset touchdown, oldest first (the warmup's), for the
    comparisons of the first touchdowns; without them those comparisons fail."""
    empty = before is None or len(before) == 0
    hist = np.zeros((0, 6)) if empty else check.batch("settling: before", before, 6)
    states = np.concatenate([hist, run.impact_states])
    starts = np.concatenate([[0.0], np.cumsum(run.stride_time)])  # s after the onset touchdown
    firsts = {}
    for p in (1, 2):
        j = _first_run(
            period_distance(states, p)[len(hist) :] <= protocol.recovery_tol, starts, push.end, protocol.recovery_run
        )
        if j is not None:
            firsts[p] = j
    if not firsts:
        return None, None
    return min(firsts.values()), min(firsts)


@dataclass(frozen=True)
class CaseResult:
    """One push on one controller (metrics in the module docstring).

    ``change``, ``disturbed`` and ``reference``: ``{"R_t", "R_v", "R_e"}`` -> % change, and the
    window means with and without the push; ``window`` the metric window ``(first, stop)`` in
    strides after the onset touchdown; ``failed_at`` the first stride not ``ok`` (same counting; None
    if none) and ``fail_status`` why the run did not survive (``"ok"`` when it did:
    :func:`locomotion_status`); ``recovery`` strides, or None; ``peak_deviation`` the largest state
    distance (STATE_SCALE units); ``mean_velocity`` (m/s) over the window's strides that were taken
    (NaN if none), ``final_velocity`` (m/s) over the last ``steady_window`` strides (NaN if the run
    stopped early); ``settled`` strides and ``cycle_period`` (1, 2; both None if not settled) and
    ``final_deviation`` (STATE_SCALE units, NaN if the run stopped early), in results of older versions
    None, None and NaN. ``series``/``reference_series``: the runs, when kept.
    """

    controller: str
    push: Push
    survived: bool
    failed_at: int | None
    fail_status: str
    change: dict[str, float]
    disturbed: dict[str, float]
    reference: dict[str, float]
    window: tuple[int, int]
    recovery: int | None
    peak_deviation: float
    mean_velocity: float
    final_velocity: float
    settled: int | None = None
    cycle_period: int | None = None
    final_deviation: float = float("nan")
    series: RunSeries | None = field(default=None, repr=False, compare=False)
    reference_series: RunSeries | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.push, Push):
            raise ValueError(f"CaseResult.push must be a Push, got {type(self.push).__name__}")
        for name in ("change", "disturbed", "reference"):
            d = getattr(self, name)
            if not isinstance(d, Mapping) or set(d) != set(REWARDS):
                raise ValueError(f"CaseResult.{name} must map exactly {list(REWARDS)}, got {d!r}")
            object.__setattr__(self, name, {k: float(d[k]) for k in REWARDS})
        object.__setattr__(self, "window", tuple(int(w) for w in self.window))

    def to_dict(self, *, series: bool = True) -> dict[str, Any]:
        out = {
            "controller": self.controller,
            "push": self.push.to_dict(),
            "survived": self.survived,
            "failed_at": self.failed_at,
            "fail_status": self.fail_status,
            **{
                name: {k: nan_to_none(v) for k, v in getattr(self, name).items()}
                for name in ("change", "disturbed", "reference")
            },
            "window": list(self.window),
            "recovery": self.recovery,
            "peak_deviation": nan_to_none(self.peak_deviation),
            "mean_velocity": nan_to_none(self.mean_velocity),
            "final_velocity": nan_to_none(self.final_velocity),
            "settled": self.settled,
            "cycle_period": self.cycle_period,
            "final_deviation": nan_to_none(self.final_deviation),
        }
        if series:
            out["series"] = None if self.series is None else self.series.to_dict()
            out["reference_series"] = None if self.reference_series is None else self.reference_series.to_dict()
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> CaseResult:
        def runs(key: str) -> RunSeries | None:
            return RunSeries.from_dict(data[key]) if data.get(key) is not None else None

        return cls(
            controller=data["controller"],
            push=Push.from_dict(data["push"]),
            survived=bool(data["survived"]),
            failed_at=data["failed_at"],
            fail_status=data["fail_status"],
            **{
                name: {k: none_to_nan(v) for k, v in data[name].items()}
                for name in ("change", "disturbed", "reference")
            },
            window=tuple(data["window"]),
            recovery=data["recovery"],
            peak_deviation=none_to_nan(data["peak_deviation"]),
            mean_velocity=none_to_nan(data["mean_velocity"]),
            final_velocity=none_to_nan(data["final_velocity"]),
            settled=data.get("settled"),
            cycle_period=data.get("cycle_period"),
            final_deviation=none_to_nan(data.get("final_deviation")),
            series=runs("series"),
            reference_series=runs("reference_series"),
        )


def case_metrics(
    controller: str,
    push: Push,
    run: RunSeries,
    reference: RunSeries,
    protocol: RobustnessProtocol,
    *,
    keep_series: bool = False,
    before: np.ndarray | None = None,
) -> CaseResult:
    """The :class:`CaseResult` of disturbed ``run`` against its undisturbed ``reference`` (module docstring);
    ``before``: the touchdowns before the onset touchdown, for ``settled`` (:func:`settling`)."""
    n = protocol.n_after
    failed_at = run.failed_at
    verdict = locomotion_status(run, protocol)
    survived = verdict == "ok"
    window = (0, protocol.window) if push.vanishing else (n - protocol.steady_window, n)
    sl = slice(*window)
    change, dist, ref = {}, {}, {}
    for name in REWARDS:
        d = float(np.mean(run.reward(name, n)[sl]))
        r = float(np.mean(reference.reward(name, n)[sl]))
        dist[name], ref[name] = d, r
        change[name] = 100.0 * (d - r) / abs(r) if r != 0.0 else float("nan")
    dev = scaled_distance(run.impact_states, reference.impact_states)
    recovery = settled = period = None
    if survived and push.vanishing:
        starts = np.concatenate([[0.0], np.cumsum(run.stride_time)])  # s after the onset touchdown, (n + 1,)
        recovery = _first_run(dev <= protocol.recovery_tol, starts, push.end, protocol.recovery_run)
        settled, period = settling(run, push, protocol, before)
    taken = run.mean_velocity[sl]
    last = run.mean_velocity[n - protocol.steady_window : n] if len(run) == n else np.zeros(0)
    return CaseResult(
        controller=controller,
        push=push,
        survived=survived,
        failed_at=failed_at,
        fail_status=verdict,
        change=change,
        disturbed=dist,
        reference=ref,
        window=window,
        recovery=recovery,
        peak_deviation=float(np.max(dev)),
        mean_velocity=float(np.mean(taken)) if taken.size else float("nan"),
        final_velocity=float(np.mean(last)) if last.size else float("nan"),
        settled=settled,
        cycle_period=period,
        final_deviation=float(np.mean(dev[n + 1 - protocol.steady_window : n + 1])) if len(run) == n else float("nan"),
        series=run if keep_series else None,
        reference_series=reference if keep_series else None,
    )
