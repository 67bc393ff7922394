"""Figures of the robustness study (:class:`sebic.analysis.robustness.RobustnessResults`).

- :func:`case_traces`: one paper push, every controller: R_t per stride (disturbed against the
  undisturbed reference, the metric window shaded) above the impact state's distance to the
  undisturbed gait (log scale, the recovery tolerance dashed, the recovery and the settling marked).
- :func:`sweep_heatmaps`: the pulse sweep, one panel per controller over signed amplitude x width:
  the most strides to recover over the swept onsets (colour), cells where an onset failed hatched
  with the count, cells survived but not recovered within the run grey.
- :func:`push_limits_figure`: the largest constant push each controller survives, both ways.

Each builds its own :class:`matplotlib.figure.Figure` on the Agg canvas and returns it;
:func:`write_figures` writes them all as PNG files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from sebic.analysis.robustness import PAPER_PUSHES, PAPER_TABLE3, PulseSweep, RobustnessResults
from sebic.model import scaled_distance

#: Line colours per controller, in order of appearance.
COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive")


def _figure(**kwargs: Any) -> Figure:
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def case_traces(results: RobustnessResults, key: str, direction: int = 1) -> Figure:
    """R_t per stride and the distance to the undisturbed gait for paper case ``key``
    (:data:`~sebic.analysis.robustness.PAPER_PUSHES`) pushing ``direction``, every controller.

    x: strides after the onset touchdown (stride ``k`` ends at touchdown ``k + 1``). Top: R_t of
    each stride (solid) and of the reference run (dashed), the metric window shaded, a cross where
    a run stopped. Bottom: ``max_i |s_i - r_i| / STATE_SCALE_i`` at each touchdown (log scale), the
    recovery tolerance dashed, a circle at the recovery, a square where the run settled on a cycle
    (:attr:`~sebic.analysis.robustness.CaseResult.settled`)."""
    if key not in PAPER_PUSHES:
        raise ValueError(f"case_traces: unknown case {key!r}; cases: {list(PAPER_PUSHES)}")
    protocol = results.protocol
    fig = _figure(figsize=(7.6, 5.4), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    window = None
    for i, name in enumerate(results.controllers):
        c = results.case(name, key, direction)
        color = COLORS[i % len(COLORS)]
        run, ref = c.series, c.reference_series
        if run is None or ref is None:
            raise ValueError(f"case_traces: case {key!r} of {name!r} has no stored series")
        k = np.arange(len(run))
        top.plot(np.arange(len(ref)), ref.R_t, color=color, ls="--", lw=1, alpha=0.7)
        top.plot(k, run.R_t, color=color, lw=1.5, marker=".", ms=3, label=f"{name}: {_outcome(c)}")
        if not c.survived and c.failed_at is not None:
            top.plot([k[-1]], [run.R_t[-1]], "x", color=color, ms=9, mew=2)
        dev = scaled_distance(run.impact_states, ref.impact_states)
        bottom.semilogy(np.arange(len(dev)), np.maximum(dev, 1e-12), color=color, lw=1.5, marker=".", ms=3)
        if c.recovery is not None:
            bottom.semilogy([c.recovery], [max(dev[c.recovery], 1e-12)], "o", color=color, ms=7, mfc="none", mew=2)
        if c.settled is not None:
            bottom.semilogy([c.settled], [max(dev[c.settled], 1e-12)], "s", color=color, ms=5, mfc="none", mew=1.5)
        window = c.window
    if window is not None:
        for ax in (top, bottom):
            ax.axvspan(window[0] - 0.5, window[1] - 0.5, color="0.9", zorder=0)
    bottom.axhline(protocol.recovery_tol, color="0.3", ls="--", lw=1)
    top.set_ylabel("R_t per stride (dashed: undisturbed)")
    bottom.set_ylabel("distance to the gait\n[STATE_SCALE units]")
    bottom.set_xlabel("strides after the onset touchdown (shaded: metric window; circle: recovered; square: settled)")
    top.legend(fontsize=8, loc="lower right")
    top.grid(alpha=0.3)
    bottom.grid(alpha=0.3, which="both")
    way = "forward (+x)" if direction > 0 else "backward (-x)"
    top.set_title(f"{PAPER_TABLE3[key]['label']}, {way}", fontsize=10)
    return fig


def _outcome(c: Any) -> str:
    if not c.survived:
        return f"failed ({c.fail_status})"
    if not c.push.vanishing:
        return f"survived, final speed {c.final_velocity:.2f} m/s"
    if c.recovery is not None:
        return f"recovered in {c.recovery} strides"
    if c.settled is not None:
        return (
            f"not recovered; settled in {c.settled} (period {c.cycle_period}), final deviation {c.final_deviation:.2g}"
        )
    return "recovered in - (not within the run)"


def sweep_heatmaps(sweep: PulseSweep) -> Figure:
    """One panel per controller: signed pulse amplitude (fraction of BW, rows) x width (s, columns).
    Colour and number: the most strides to recover over the swept onsets; hatched with "k/n fell":
    k of the n onsets did not survive; grey "n.r.": all survived, some did not recover in the run."""
    grid = sweep.grid
    n = len(sweep.controllers)
    fig = _figure(figsize=(3.0 + 2.9 * n, 0.45 * len(grid.amplitudes) + 2.2), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, n, sharey=True))
    rec_all = np.array([sweep.recovery_map(c) for c in sweep.controllers])
    finite = rec_all[np.isfinite(rec_all)]
    vmax = float(finite.max()) if finite.size else 1.0
    im = None
    for ax, name in zip(axes, sweep.controllers, strict=True):
        surv = sweep.survival_map(name)
        rec = sweep.recovery_map(name)
        im = ax.imshow(np.ma.masked_invalid(rec), origin="lower", cmap="viridis", vmin=0, vmax=vmax, aspect="auto")
        n_on = len(grid.phases)
        for i in range(len(grid.amplitudes)):
            for j in range(len(grid.widths)):
                if surv[i, j] < 1.0:
                    fell = int(round((1.0 - surv[i, j]) * n_on))
                    ax.add_patch(
                        Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor="0.85", edgecolor="0.4", hatch="xx", lw=0)
                    )
                    ax.text(j, i, f"{fell}/{n_on}\nfell", ha="center", va="center", fontsize=7, color="0.1")
                elif np.isnan(rec[i, j]):
                    ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor="0.7", lw=0))
                    ax.text(j, i, "n.r.", ha="center", va="center", fontsize=7)
                else:
                    ax.text(
                        j,
                        i,
                        f"{rec[i, j]:.0f}",
                        ha="center",
                        va="center",
                        fontsize=8,
                        color="white" if rec[i, j] < 0.6 * vmax else "black",
                    )
        ax.set_xticks(range(len(grid.widths)), [f"{w:g}" for w in grid.widths])
        ax.set_yticks(range(len(grid.amplitudes)), [f"{a:+g}" for a in grid.amplitudes])
        ax.set_xlabel("pulse width [s]")
        ax.set_title(f"{name}: {100 * float(np.mean(surv)):.0f} % survived", fontsize=10)
    axes[0].set_ylabel("pulse amplitude [BW], + forward")
    phases = ", ".join(f"{p:g}" for p in grid.phases)
    fig.suptitle(f"strides to recover, worst over onsets at {phases} of a stride", fontsize=10)
    if im is not None:
        fig.colorbar(im, ax=list(axes), label="strides to recover (worst onset)")
    return fig


def push_limits_figure(results: RobustnessResults) -> Figure:
    """Bars: the largest constant push (fraction of BW) each controller survives, forward and backward;
    an arrow where it survived the search's upper limit; the paper's 14 % BW dashed."""
    fig = _figure(figsize=(6.4, 1.0 + 0.9 * max(len(results.controllers), 1)), layout="constrained")
    ax = fig.add_subplot()
    names = list(results.controllers)
    seen: set[int] = set()
    for lim in results.limits:
        y = names.index(lim.controller) + (-0.2 if lim.direction > 0 else 0.2)
        color = "tab:blue" if lim.direction > 0 else "tab:orange"
        label = None if lim.direction in seen else ("forward (+x)" if lim.direction > 0 else "backward (-x)")
        seen.add(lim.direction)
        ax.barh(y, 100 * lim.survived_at, height=0.36, color=color, label=label)
        text = f"{100 * lim.survived_at:.1f}" + ("+" if lim.failed_at is None else "")
        ax.text(100 * lim.survived_at, y, " " + text, va="center", fontsize=8)
    ax.axvline(14, color="0.3", ls="--", lw=1, label="paper: 14 % survived")
    top = max([100 * lim.survived_at for lim in results.limits] + [14.0])
    ax.set_xlim(0, 1.15 * top)
    ax.set_yticks(range(len(names)), names)
    ax.invert_yaxis()
    ax.set_xlabel("largest constant push survived [% BW]")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3, axis="x")
    return fig


def write_figures(results: RobustnessResults, out: str | Path, *, dpi: int = 110) -> list[Path]:
    """Write ``case_<key>_<fwd|bwd>.png`` for every paper case run, ``pulse_sweep.png`` (when there is a
    sweep) and ``push_limits.png`` (when there are limits) to ``out``; returns the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figures: dict[str, Figure] = {}
    for key in PAPER_PUSHES:
        for direction in (1, -1):
            if any(c.push.key == key and (c.push.amplitude >= 0) == (direction > 0) for c in results.cases):
                figures[f"case_{key}_{'fwd' if direction > 0 else 'bwd'}.png"] = case_traces(results, key, direction)
    if results.sweep is not None:
        figures["pulse_sweep.png"] = sweep_heatmaps(results.sweep)
    if results.limits:
        figures["push_limits.png"] = push_limits_figure(results)
    paths = []
    for name, fig in figures.items():
        fig.savefig(out / name, dpi=dpi)
        paths.append(out / name)
    return paths
