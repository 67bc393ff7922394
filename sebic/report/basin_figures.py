"""Figures of the basin study (:class:`sebic.analysis.basins.BasinResults`).

- :func:`share_figure`: the share of perturbed touchdowns each controller returned from, per radius
  (the overall share in the legend);
- :func:`ray_figure`: the largest returning radius along each of the twelve impact-state rays, one
  bar group per ray (a bar that reached the search's upper bound is hatched: a lower bound).

Each builds its own :class:`matplotlib.figure.Figure` on the Agg canvas and returns it;
:func:`write_figures` writes both as PNG files. The report draws them per profile (:mod:`sebic.report.basin_section`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sebic.analysis.basins import BasinResults
from sebic.report.robustness_figures import COLORS


def _figure(**kwargs: object) -> Figure:
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def share_figure(results: BasinResults) -> Figure:
    """Share returned (%) against the radius (STATE_SCALE units) per controller."""
    fig = _figure(figsize=(6.4, 4.0), layout="constrained")
    ax = fig.subplots()
    radii = np.array(results.sampling.radii)
    for i, c in enumerate(results.controllers):
        ax.plot(
            radii,
            100 * results.shares_by_radius(c.name),
            marker="o",
            color=COLORS[i % len(COLORS)],
            label=f"{c.name}: {100 * results.share(c.name):.1f} % overall",
        )
    ax.set_ylim(-3, 103)
    ax.set_xlabel("radius of the perturbation [STATE_SCALE units, Euclidean]")
    ax.set_ylabel(f"returned within {results.criterion.horizon} strides [%]")
    counts = results.sampling.counts
    ax.set_title(
        f"{results.profile} profile: {results.sampling.samples} touchdowns ({counts[0]} per radius), "
        f"seed {results.sampling.seed}",
        fontsize=9,
    )
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(alpha=0.3)
    return fig


def ray_figure(results: BasinResults) -> Figure:
    """The returning radius (STATE_SCALE units) along each ray, bars grouped by ray, per controller."""
    fig = _figure(figsize=(8.0, 4.0), layout="constrained")
    ax = fig.subplots()
    labels = [r.label for r in results.controllers[0].rays]
    m = len(results.controllers)
    width = 0.8 / m
    x = np.arange(len(labels))
    for i, c in enumerate(results.controllers):
        radii = np.array([r.returned for r in c.rays])
        capped = [r.failed is None for r in c.rays]
        bars = ax.bar(x + (i - (m - 1) / 2) * width, radii, width, color=COLORS[i % len(COLORS)], label=c.name)
        for bar, cap in zip(bars, capped, strict=True):
            if cap:
                bar.set_hatch("//")
    ax.axhline(results.search.upper, color="0.4", ls=":", lw=1)
    ax.set_xticks(x, labels, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel("largest returning radius [STATE_SCALE units]")
    ax.set_title(
        f"{results.profile} profile: along each impact-state axis (hatched: returned at the upper bound "
        f"{results.search.upper:g}; bisection to {results.search.tol:g})",
        fontsize=9,
    )
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    return fig


def write_figures(results: BasinResults, out: str | Path, *, dpi: int = 110) -> list[Path]:
    """Write ``basin_shares.png`` and ``basin_rays.png`` to ``out``; returns the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in (("basin_shares.png", share_figure(results)), ("basin_rays.png", ray_figure(results))):
        fig.savefig(out / name, dpi=dpi)
        paths.append(out / name)
    return paths
