"""Statistics over training seeds: interquartile means (IQM) with stratified-bootstrap confidence intervals.

The estimators are those of ``rliable`` (Agarwal et al., "Deep RL at the edge of the statistical
precipice", NeurIPS 2021), written here on NumPy/SciPy because ``rliable`` pulls in ``arch``,
``statsmodels``, ``pandas`` and ``seaborn``:

- :func:`iqm`: ``rliable.metrics.aggregate_iqm``, i.e. ``scipy.stats.trim_mean(scores, 0.25)`` over
  all runs (and tasks) flattened. SciPy trims ``floor(0.25 n)`` whole values from each end (no
  fractional weights): 4 or 5 seeds drop the lowest and the highest one, 8 seeds two of each.
- :func:`bootstrap_interval`: ``rliable.library.get_interval_estimates(..., method="percentile")``:
  ``reps`` resamples of the runs with replacement, separately in each task (stratified; one
  configuration's metric is a single task), the statistic of each, and the ``(1 - size) / 2`` and
  ``(1 + size) / 2`` percentiles of those. The resampling draws from ``numpy.random.default_rng(seed)``,
  so an interval is reproducible from its ``seed`` (rliable draws from NumPy's global generator).

A *seed summary* is the dict :func:`sebic.rl.seeds.seed_summary` writes per seed
(``OUT/seed-N/seed_summary.json``, and the ``summaries`` of ``OUT/seeds.json``): ``seed``, ``final``
(the run's policy's evaluation: :data:`FINAL_METRICS` among its keys) and ``curve`` (every periodic
evaluation: ``end`` (strides) and :data:`CURVE_METRICS`). :func:`seed_statistics` gives the IQM and
interval of each final metric over the seeds of one trained configuration, plus the robustness
``survival`` rate when per-seed survival rates are given (:func:`survival_rate` reads them from
``sebic robustness`` results); :func:`iqm_curve` the IQM and band over the evaluation curve.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

#: The final metrics of a seed summary: return per stride (phase-3 weights for a three-phase run),
#: relative speed error ``(v - v_ref) / v_ref``, effort ``E_t`` (N s/m, mean per stride) and the ground
#: force's friction demand (max ``|F_x| / F_y`` of the ground force alone, over the strides).
#: The metrics of the evaluation curve (evaluated every ``eval_every`` strides).
CURVE_METRICS = ("mean_return", "velocity_error", "effort", "ground_friction_demand")
#: The final metrics: the curve's, of the run's policy, and ``strides_to_95``, the warm-start measure
#: (:func:`strides_to_return`: strides, demonstrations included, until an evaluation reaches 95 % of
#: the baseline's phase-3 return per stride).
FINAL_METRICS = (*CURVE_METRICS, "strides_to_95")
#: The warm-start measure's share of the baseline's phase-3 return per stride.
TARGET_SHARE = 0.95
#: rliable's default number of bootstrap resamples.
DEFAULT_REPS = 50_000
#: Confidence of the intervals.
DEFAULT_SIZE = 0.95
#: The bootstrap's default seed.
DEFAULT_SEED = 0


def iqm(scores: np.ndarray | Sequence[float]) -> float:
    """Interquartile mean of ``scores`` (any shape, flattened): ``scipy.stats.trim_mean(scores, 0.25)``."""
    x = np.asarray(scores, dtype=float).ravel()
    if x.size == 0:
        raise ValueError("iqm of no scores")
    return float(stats.trim_mean(x, 0.25))


def _iqm_rows(samples: np.ndarray) -> np.ndarray:
    """IQM of each row of ``samples`` (reps, k)."""
    return stats.trim_mean(samples, 0.25, axis=1)


def bootstrap_interval(
    scores: np.ndarray | Sequence[float],
    statistic: Callable[[np.ndarray], np.ndarray] = _iqm_rows,
    *,
    reps: int = DEFAULT_REPS,
    size: float = DEFAULT_SIZE,
    seed: int = DEFAULT_SEED,
) -> tuple[float, float]:
    """Percentile stratified-bootstrap interval ``(low, high)`` of ``statistic`` over ``scores``.

    ``scores``: (n_runs,) or (n_runs, n_tasks); each resample draws ``n_runs`` runs with replacement
    in every task column independently. ``statistic(samples (reps, n_runs * n_tasks)) -> (reps,)``
    (default: the IQM of each resample). ``size``: the interval's coverage, in (0, 1).
    """
    x = np.asarray(scores, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] == 0 or x.shape[1] == 0:
        raise ValueError(f"scores must be (n_runs,) or (n_runs, n_tasks) with runs, got shape {x.shape}")
    if isinstance(reps, bool) or not isinstance(reps, int) or reps < 1:
        raise ValueError(f"reps must be a positive integer, got {reps!r}")
    if not 0.0 < size < 1.0:
        raise ValueError(f"size must be in (0, 1), got {size!r}")
    n_runs, n_tasks = x.shape
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n_runs, size=(reps, n_runs, n_tasks))
    samples = x[idx, np.arange(n_tasks)].reshape(reps, n_runs * n_tasks)
    values = statistic(samples)
    low, high = np.percentile(values, [100 * (1 - size) / 2, 100 * (1 + size) / 2])
    return float(low), float(high)


@dataclass(frozen=True)
class Estimate:
    """One metric over the seeds: ``iqm`` and its interval ``low``, ``high`` (``size`` coverage) over the
    ``n`` finite ``values`` (seed order of ``seeds``). All None / NaN when no value is finite."""

    metric: str
    iqm: float
    low: float
    high: float
    n: int
    seeds: tuple[int, ...]
    values: tuple[float, ...]
    size: float = DEFAULT_SIZE

    def to_dict(self) -> dict[str, Any]:
        def plain(v: float) -> float | None:
            return None if math.isnan(v) else v

        return {
            "iqm": plain(self.iqm),
            "low": plain(self.low),
            "high": plain(self.high),
            "n": self.n,
            "size": self.size,
            "seeds": list(self.seeds),
            "values": [plain(v) for v in self.values],
        }


def estimate(
    metric: str,
    seeds: Sequence[int],
    values: Sequence[float],
    *,
    reps: int = DEFAULT_REPS,
    size: float = DEFAULT_SIZE,
    seed: int = DEFAULT_SEED,
) -> Estimate:
    """The :class:`Estimate` of ``values`` (one per seed); non-finite values (a metric of a policy that
    ran no stride) are left out of the IQM and the interval and counted out of ``n``."""
    v = np.asarray(values, dtype=float)
    if len(seeds) != len(v):
        raise ValueError(f"{metric}: {len(v)} values for {len(seeds)} seeds")
    finite = v[np.isfinite(v)]
    if finite.size == 0:
        return Estimate(metric, math.nan, math.nan, math.nan, 0, tuple(seeds), tuple(v.tolist()), size)
    low, high = bootstrap_interval(finite, reps=reps, size=size, seed=seed)
    return Estimate(metric, iqm(finite), low, high, int(finite.size), tuple(seeds), tuple(v.tolist()), size)


def survival_rate(results: Mapping[str, Any] | str | Path, controller: str = "RL") -> float:
    """The share of robustness cases ``controller`` survived in ``sebic robustness`` results
    (``robustness.json``, or its dict): the paper's cases (both directions) and the pulse sweep's
    cases together. ``ValueError`` if the results hold no case of ``controller``."""
    data = json.loads(Path(results).read_text()) if isinstance(results, str | Path) else results
    cases = list(data.get("cases", []))
    sweep = data.get("sweep")
    if sweep:
        cases += list(sweep.get("cases", []))
    mine = [bool(c["survived"]) for c in cases if c.get("controller") == controller]
    if not mine:
        raise ValueError(f"robustness results hold no case of controller {controller!r}")
    return float(np.mean(mine))


def _summaries(summaries: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    out = sorted(summaries, key=lambda s: int(s["seed"]))
    seeds = [int(s["seed"]) for s in out]
    if not out:
        raise ValueError("no seed summaries")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seed summaries repeat a seed: {seeds}")
    return out


def seed_statistics(
    summaries: Sequence[Mapping[str, Any]],
    survival: Mapping[int, float] | None = None,
    *,
    extra: Mapping[str, Mapping[int, float]] | None = None,
    reps: int = DEFAULT_REPS,
    size: float = DEFAULT_SIZE,
    seed: int = DEFAULT_SEED,
) -> dict[str, Estimate | None]:
    """IQM and interval over the seeds of one configuration, for each of :data:`FINAL_METRICS`,
    ``survival`` (the robustness survival rate per seed, e.g. from :func:`survival_rate`; None when
    not given) and each per-seed metric of ``extra`` (``{name: {seed: value}}``, e.g. the robustness
    study's recovery share; a ``survival`` there stands for the argument). Every interval uses the
    same bootstrap ``seed``."""
    rows = _summaries(summaries)
    seeds = [int(s["seed"]) for s in rows]
    out: dict[str, Estimate | None] = {
        m: estimate(m, seeds, [_number(s["final"].get(m)) for s in rows], reps=reps, size=size, seed=seed)
        for m in FINAL_METRICS
    }
    per_seed = {"survival": survival, **(extra or {})}
    for name, values in per_seed.items():
        if values is None:
            out[name] = None
            continue
        missing = [s for s in seeds if s not in values]
        if missing:
            raise ValueError(f"{name}: no value for seed(s) {missing}")
        out[name] = estimate(name, seeds, [values[s] for s in seeds], reps=reps, size=size, seed=seed)
    return out


def configuration_statistics(
    configurations: Mapping[str, Sequence[Mapping[str, Any]]],
    survival: Mapping[str, Mapping[int, float]] | None = None,
    **kwargs: Any,
) -> dict[str, dict[str, Estimate | None]]:
    """:func:`seed_statistics` of each named configuration (e.g. ``{"paper": summaries, ...}``)."""
    survival = survival or {}
    return {name: seed_statistics(rows, survival.get(name), **kwargs) for name, rows in configurations.items()}


def strides_to_return(summary: Mapping[str, Any], target: float) -> float:
    """Strides until ``summary``'s first periodic evaluation whose phase-3 return per stride
    (``phase3_return`` of its curve) reaches ``target``: the evaluation's agent strides (``end``)
    plus the warm start's demonstration strides (``demo_strides``); ``inf`` if none does (the IQM
    and interval then leave that seed out and count it out of ``n``)."""
    demo = float(summary.get("demo_strides", 0))
    for e in summary["curve"]:
        r = e.get("phase3_return")
        if r is not None and float(r) >= target:
            return demo + float(e["end"])
    return math.inf


def _number(value: object) -> float:
    return math.nan if value is None else float(value)  # type: ignore[arg-type]


# ---- curves ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Curve:
    """The IQM over seeds of ``metric`` at each of ``strides`` (k,), with its band ``low``, ``high`` (k,)."""

    metric: str
    strides: np.ndarray
    iqm: np.ndarray
    low: np.ndarray
    high: np.ndarray
    seeds: tuple[int, ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "metric": self.metric,
            "seeds": list(self.seeds),
            **{k: getattr(self, k).tolist() for k in ("strides", "iqm", "low", "high")},
        }


def aligned_curves(
    summaries: Sequence[Mapping[str, Any]], metric: str = "mean_return"
) -> tuple[np.ndarray, np.ndarray]:
    """``(strides (k,), values (n_seeds, k))``: every seed's evaluation curve of ``metric`` on the union
    of their evaluation strides (``end``). A seed's value at ``x`` is its latest evaluation at or
    before ``x`` (the policy it had then); after its last evaluation (a phase that stopped on its
    plateau ends the run early) it keeps its last value. Points before a seed's first evaluation
    are NaN. A phase's last and the next phase's first evaluation share an ``end``: the later one
    (the new phase's weights) is used."""
    if metric not in CURVE_METRICS:
        raise ValueError(f"metric must be one of {list(CURVE_METRICS)}, got {metric!r}")
    rows = _summaries(summaries)
    grid = np.array(sorted({int(e["end"]) for s in rows for e in s["curve"]}), dtype=float)
    values = np.full((len(rows), len(grid)), math.nan)
    for i, s in enumerate(rows):
        ends = np.array([int(e["end"]) for e in s["curve"]], dtype=float)
        vals = np.array([_number(e.get(metric)) for e in s["curve"]])
        if ends.size == 0:
            continue
        pos = np.searchsorted(ends, grid, side="right") - 1  # the latest evaluation at or before x
        ok = pos >= 0
        values[i, ok] = vals[pos[ok]]
    return grid, values


def iqm_curve(
    summaries: Sequence[Mapping[str, Any]],
    metric: str = "mean_return",
    *,
    reps: int = 2_000,
    size: float = DEFAULT_SIZE,
    seed: int = DEFAULT_SEED,
) -> Curve:
    """IQM and percentile-bootstrap band over the seeds of ``metric`` along :func:`aligned_curves`
    (``reps`` resamples at every point, each point with the same bootstrap ``seed``; rliable's
    curves use 2,000). A point where no seed has a finite value is NaN."""
    grid, values = aligned_curves(summaries, metric)
    mid, low, high = (np.full(len(grid), math.nan) for _ in range(3))
    for j in range(len(grid)):
        col = values[:, j][np.isfinite(values[:, j])]
        if col.size:
            mid[j] = iqm(col)
            low[j], high[j] = bootstrap_interval(col, reps=reps, size=size, seed=seed)
    return Curve(metric, grid, mid, low, high, tuple(int(s["seed"]) for s in _summaries(summaries)))
