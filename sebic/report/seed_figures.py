"""Figures of a multi-seed training (``sebic train --seeds``): IQM curves with 95 % bands (a Fig.-6-like
plot over seeds) and the final metrics' IQM with their intervals, one colour per configuration.

An *aggregate* is the dict ``OUT/seeds.json`` holds (:func:`sebic.rl.seeds.train_seeds`; the shipped
``sebic/data/seeds_<profile>.json``): ``profile``, ``seeds``, ``summaries`` (per-seed summaries) and
``statistics``. The numbers come from :mod:`sebic.rl.seed_statistics`. Not part of the report build.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from sebic.rl.seed_statistics import CURVE_METRICS, FINAL_METRICS, aligned_curves, iqm_curve, seed_statistics

#: Axis labels of the metrics.
LABELS: dict[str, str] = {
    "mean_return": "return per stride",
    "velocity_error": "speed error $(v - v_{ref}) / v_{ref}$",
    "effort": "$E_t$ [N s/m]",
    "ground_friction_demand": "ground friction demand $|F_x| / F_y$",
    "strides_to_95": "strides to 95 % of the baseline's return",
    "survival": "robustness survival rate",
}


def read_seeds(path: str | Path) -> dict[str, Any]:
    """The aggregate (``seeds.json``) at ``path``; ``ValueError`` if it has no ``summaries`` list."""
    data = json.loads(Path(path).read_text())
    if not isinstance(data, dict) or not isinstance(data.get("summaries"), list):
        raise ValueError(f"{path} is not a multi-seed training file (no 'summaries' list)")
    return data


def iqm_curves_figure(
    aggregates: Mapping[str, Mapping[str, Any]],
    metrics: Sequence[str] = CURVE_METRICS,
    *,
    reps: int = 2_000,
    seed: int = 0,
) -> Figure:
    """One panel per metric: each configuration's IQM over seeds against agent strides (line), its 95 %
    stratified-bootstrap band (shaded) and the seeds' own curves (thin), :func:`~sebic.rl.
    seed_statistics.iqm_curve` with ``reps`` resamples and bootstrap ``seed``."""
    if not aggregates:
        raise ValueError("iqm_curves_figure: no configurations")
    fig = Figure(figsize=(9, 2.4 * len(metrics) + 0.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(metrics), 1, sharex=True))
    for i, (name, agg) in enumerate(aggregates.items()):
        colour = f"C{i}"
        rows = agg["summaries"]
        for ax, metric in zip(axes, metrics, strict=True):
            grid, values = aligned_curves(rows, metric)
            for v in values:
                ax.step(grid, v, where="post", color=colour, lw=0.6, alpha=0.3)
            c = iqm_curve(rows, metric, reps=reps, seed=seed)
            ax.step(c.strides, c.iqm, where="post", color=colour, lw=1.6, label=f"{name} (IQM of {len(rows)} seeds)")
            ax.fill_between(c.strides, c.low, c.high, step="post", color=colour, alpha=0.2, lw=0)
    for ax, metric in zip(axes, metrics, strict=True):
        ax.set_ylabel(LABELS.get(metric, metric))
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="best")
    axes[-1].set_xlabel("agent strides")
    fig.suptitle("Periodic evaluations over seeds: IQM and 95 % stratified-bootstrap band (thin: each seed)")
    return fig


def final_metrics_figure(
    aggregates: Mapping[str, Mapping[str, Any]],
    survival: Mapping[str, Mapping[int, float]] | None = None,
    *,
    seed: int = 0,
) -> Figure:
    """One panel per final metric (and ``survival`` when given per configuration and seed): each
    configuration's IQM with its 95 % interval (bar) and its seeds (dots)."""
    if not aggregates:
        raise ValueError("final_metrics_figure: no configurations")
    survival = survival or {}
    stats = {name: seed_statistics(agg["summaries"], survival.get(name), seed=seed) for name, agg in aggregates.items()}
    metrics = [*FINAL_METRICS, *(["survival"] if survival else [])]
    fig = Figure(figsize=(2.6 * len(metrics), 3.2), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(metrics)))
    names = list(aggregates)
    for ax, metric in zip(axes, metrics, strict=True):
        for i, name in enumerate(names):
            e = stats[name][metric]
            if e is None or not e.n:
                continue
            ax.errorbar([i], [e.iqm], yerr=[[e.iqm - e.low], [e.high - e.iqm]], fmt="o", color=f"C{i}", capsize=4)
            ax.plot(np.full(len(e.values), i + 0.15), e.values, ".", color=f"C{i}", alpha=0.5)
        ax.set_xticks(range(len(names)), names)
        ax.set_xlim(-0.5, len(names) - 0.5)
        ax.set_title(LABELS.get(metric, metric), fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle("Final policies over seeds: IQM with 95 % stratified-bootstrap interval (dots: seeds)")
    return fig
