"""Figures of a passive-element design sweep (:class:`sebic.optim.passive_designs.DesignTable`).

- :func:`effort_heatmap`: the optimal ``E_t`` over two grid axes, one spring family, the other axes
  held at the best design's values (or the base design's); failed designs hatched and crossed.
- :func:`effort_vs_stability`: ``E_t`` against the largest Floquet multiplier ``|lambda|`` of every
  feasible design, a line at ``|lambda| = 1``, linear and stiffening springs marked apart.

Each function builds its own :class:`matplotlib.figure.Figure` on the Agg canvas and returns it;
:func:`write_sweep` writes a sweep's table and figures to a folder (what ``sebic passive`` does).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from sebic.optim.passive_designs import PAPER_DESIGN, DesignTable

#: Axis labels with units.
LABELS = {
    "k_hip": "K_hip [N m/rad]",
    "k_knee": "K_knee [N m/rad]",
    "b_hip": "b_hip [N m s/rad]",
    "b_knee": "b_knee [N m s/rad]",
    "rest_hip": "rest_hip [rad]",
    "rest_knee": "rest_knee [rad]",
    "cubic_hip": "cubic_hip [rad^-2]",
    "cubic_knee": "cubic_knee [rad^-2]",
}
MARKERS = {"linear": ("o", "tab:blue"), "stiffening": ("s", "tab:orange")}


def _figure(**kwargs: Any) -> Figure:
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def _fmt(v: float) -> str:
    return f"{v:.4g}"


def heatmap_slice(table: DesignTable, x: str, y: str, *, spring: str | None = None, at: str = "best") -> dict[str, Any]:
    """The data of :func:`effort_heatmap`: ``x`` values (nx,), ``y`` values (ny,), ``effort`` E_t
    (ny, nx) (NaN where failed), ``ok`` and ``stable`` flags (ny, nx), ``fixed`` (the spring family
    and the other axes' values), ``phrase`` (which values those are) and ``best_cell`` ((i, j) of
    the sweep's best design when it is in this slice, else None)."""
    grid = table.grid
    names = grid.names
    for name in (x, y):
        if name not in names:
            raise ValueError(f"effort_heatmap: {name!r} is not a grid axis; axes: {list(names)}")
    if x == y:
        raise ValueError(f"effort_heatmap: x and y must differ, both are {x!r}")
    if at not in ("best", "base"):
        raise ValueError(f"effort_heatmap: at must be 'best' or 'base', got {at!r}")
    if spring is not None and spring not in grid.springs:
        raise ValueError(f"effort_heatmap: spring {spring!r} is not in the grid's {list(grid.springs)}")
    rows = [r for r in table.rows if spring is None or r["spring"] == spring]
    others = [n for n in names if n not in (x, y)]
    ok = [r for r in rows if r["ok"]]
    if at == "best" and ok:
        best = min(ok, key=lambda r: (r["E_t"], r["index"]))
        fixed = {n: best[n] for n in others}
        spring = spring or best["spring"]
        phrase = "other axes at the best design's values" if others else "the grid has no other axes"
    else:
        base = grid.design(spring or grid.springs[0], {})
        fixed = {n: getattr(base, n) for n in others}
        spring = spring or grid.springs[0]
        phrase = "other axes at the base values" if others else "the grid has no other axes"
        if at == "best":
            phrase += " (no feasible design)"
        # The base value may not be on an axis: take the nearest grid value.
        values = dict(grid.axes)
        fixed = {n: min(values[n], key=lambda v, t=fixed[n]: abs(v - t)) for n in others}
    fixed = {"spring": spring, **fixed}
    xs = np.array(dict(grid.axes)[x], dtype=float)
    ys = np.array(dict(grid.axes)[y], dtype=float)
    effort = np.full((len(ys), len(xs)), np.nan)
    feasible = np.zeros((len(ys), len(xs)), dtype=bool)
    stable = np.zeros((len(ys), len(xs)), dtype=bool)
    best = table.best()
    best_cell = None
    for r in table.rows:
        if r["spring"] != spring or any(r[n] != v for n, v in fixed.items() if n != "spring"):
            continue
        i = int(np.flatnonzero(ys == r[y])[0])
        j = int(np.flatnonzero(xs == r[x])[0])
        feasible[i, j] = bool(r["ok"])
        stable[i, j] = bool(r["stable"])
        effort[i, j] = r["E_t"] if r["ok"] else np.nan
        if best is not None and r["index"] == best["index"]:
            best_cell = (i, j)
    return {
        "x": xs,
        "y": ys,
        "effort": effort,
        "ok": feasible,
        "stable": stable,
        "fixed": fixed,
        "phrase": phrase,
        "best_cell": best_cell,
    }


def effort_heatmap(table: DesignTable, x: str, y: str, *, spring: str | None = None, at: str = "best") -> Figure:
    """``E_t`` (N s/m) over grid axes ``x`` and ``y`` for one spring family (default: the best
    design's), the other axes at the best design's values (``at="best"``) or the base design's
    (``at="base"``, nearest grid value); the title says which. Failed designs are hatched with a
    cross; feasible cells show ``E_t`` and, below it, ``s`` (stable, ``max |lambda| < 1``) or ``u``;
    a red box marks the sweep's best design when it is in the slice."""
    data = heatmap_slice(table, x, y, spring=spring, at=at)
    xs, ys, effort, fixed = data["x"], data["y"], data["effort"], data["fixed"]
    fig = _figure(figsize=(1.2 * len(xs) + 3.2, 0.8 * len(ys) + 2.4), layout="constrained")
    ax = fig.add_subplot()
    masked = np.ma.masked_invalid(effort)
    finite = effort[np.isfinite(effort)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if vmin == vmax:
        vmin, vmax = vmin - 0.5, vmax + 0.5
    im = ax.imshow(masked, origin="lower", cmap="viridis_r", vmin=vmin, vmax=vmax, aspect="auto")
    for i in range(len(ys)):
        for j in range(len(xs)):
            if data["ok"][i, j]:
                mark = "s" if data["stable"][i, j] else "u"
                shade = (effort[i, j] - vmin) / (vmax - vmin)
                ax.text(
                    j,
                    i,
                    f"{effort[i, j]:.2f}\n{mark}",
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="white" if shade > 0.6 else "black",
                )
            else:
                ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor="0.9", edgecolor="0.4", hatch="xx", lw=0))
                ax.text(j, i, "failed", ha="center", va="center", fontsize=7, color="0.2")
    if data["best_cell"] is not None:
        i, j = data["best_cell"]
        ax.add_patch(Rectangle((j - 0.48, i - 0.48), 0.96, 0.96, fill=False, edgecolor="tab:red", lw=2))
    ax.set_xticks(range(len(xs)), [_fmt(v) for v in xs])
    ax.set_yticks(range(len(ys)), [_fmt(v) for v in ys])
    ax.set_xlabel(LABELS.get(x, x))
    ax.set_ylabel(LABELS.get(y, y))
    held = ", ".join(f"{n} = {_fmt(v)}" for n, v in fixed.items() if n != "spring")
    title = f"optimal E_t, {fixed['spring']} springs, v_ref = {table.v_ref:g} m/s\n{data['phrase']}"
    ax.set_title(title + (f": {held}" if held else ""), fontsize=9)
    fig.colorbar(im, ax=ax, label="E_t [N s/m]  (s: stable, u: unstable; red box: best)")
    return fig


def effort_vs_stability(table: DesignTable) -> Figure:
    """``E_t`` (N s/m) against ``max |lambda|`` of each feasible design, linear and stiffening
    springs marked apart, a dashed line at ``|lambda| = 1``; the best design and the paper's
    design (if on the grid) are labelled; the count of failed designs is in the title."""
    fig = _figure(figsize=(6.4, 4.6), layout="constrained")
    ax = fig.add_subplot()
    ok = table.ok_rows()
    for spring in table.grid.springs:
        rows = [r for r in ok if r["spring"] == spring]
        marker, color = MARKERS.get(spring, ("^", "tab:green"))
        ax.scatter(
            [r["max_multiplier"] for r in rows],
            [r["E_t"] for r in rows],
            marker=marker,
            color=color,
            edgecolor="black",
            lw=0.5,
            s=40,
            label=f"{spring} ({len(rows)} feasible)",
            zorder=3,
        )
    ax.axvline(1.0, color="tab:red", ls="--", lw=1, label="|lambda| = 1")
    best = table.best()
    if best is not None:
        ax.annotate(
            "best",
            (best["max_multiplier"], best["E_t"]),
            xytext=(8, -12),
            textcoords="offset points",
            fontsize=8,
            arrowprops={"arrowstyle": "-", "lw": 0.5},
        )
    paper = [
        r
        for r in ok
        if r["spring"] == "linear"
        and all(
            math.isclose(r[n], getattr(PAPER_DESIGN, n))
            for n in ("k_hip", "k_knee", "b_hip", "b_knee", "rest_hip", "rest_knee")
        )
    ]
    if paper:
        ax.annotate(
            "paper",
            (paper[0]["max_multiplier"], paper[0]["E_t"]),
            xytext=(8, 8),
            textcoords="offset points",
            fontsize=8,
            arrowprops={"arrowstyle": "-", "lw": 0.5},
        )
    failed = len(table.rows) - len(ok)
    ax.set_xlabel("max |lambda| (largest Floquet multiplier of the open-loop gait)")
    ax.set_ylabel("optimal E_t [N s/m]")
    ax.set_title(
        f"effort against stability, v_ref = {table.v_ref:g} m/s: {len(ok)} feasible, {failed} failed", fontsize=10
    )
    if ok:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no feasible design", transform=ax.transAxes, ha="center", va="center")
    ax.grid(alpha=0.3)
    return fig


def heatmap_axes(table: DesignTable) -> tuple[str, str] | None:
    """The two grid axes :func:`write_sweep` maps: those with the most values (later axes first on
    ties), the longer one on x; None for a grid of fewer than two axes."""
    axes = table.grid.axes
    if len(axes) < 2:
        return None
    order = sorted(range(len(axes)), key=lambda i: (-len(axes[i][1]), -i))
    return axes[order[0]][0], axes[order[1]][0]


def write_sweep(table: DesignTable, out: str | Path, *, dpi: int = 110) -> list[Path]:
    """Write ``designs.csv``, ``designs.json``, ``effort_vs_stability.png`` and, for grids of two or
    more axes, one ``heatmap_<spring>.png`` per spring family (:func:`heatmap_axes`) to ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [table.to_csv(out / "designs.csv"), table.to_json(out / "designs.json")]
    figures = {"effort_vs_stability.png": effort_vs_stability(table)}
    pair = heatmap_axes(table)
    if pair is not None:
        for spring in table.grid.springs:
            figures[f"heatmap_{spring}.png"] = effort_heatmap(table, *pair, spring=spring)
    for name, fig in figures.items():
        fig.savefig(out / name, dpi=dpi)
        paths.append(out / name)
    return paths
