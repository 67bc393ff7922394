"""The gait frontier in the report: least E_t against the ground's own peak vertical force, per branch,
its Pareto front, the default and the lowest-peak gait, read from ``sebic/data/frontier_PROFILE.json``
(:class:`~sebic.optim.frontier.GaitFrontier`; ``sebic frontier`` writes it)."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sebic.optim import Gait
from sebic.optim.frontier import GaitFrontier
from sebic.report.document import Document


def default_point(gait: Gait) -> tuple[float, float]:
    """``(peak ground force in BW, E_t in N s/m)`` of the gait's stride, re-simulated."""
    r = gait.leg.stride(gait.impact_state, gait.theta)
    return r.peak_ground_force / gait.leg.body_weight, r.effort


def frontier_figure(frontier: GaitFrontier, default: Gait, profile: str) -> Figure:
    """E_t (N s/m) against the peak ground force (BW): each branch's solved rows (line, by cap), the
    Pareto front (black), the default gait (star) and the lowest-peak gait (circle)."""
    fig = Figure(figsize=(6.8, 4.4), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for b in sorted({int(r["branch"]) for r in frontier.rows}):
        rows = sorted((r for r in frontier.ok_rows() if r["branch"] == b), key=lambda r: r["peak_ground_bw"])
        if rows:
            ax.plot(
                [r["peak_ground_bw"] for r in rows],
                [r["effort"] for r in rows],
                marker=".",
                color=f"C{b}",
                alpha=0.7,
                label=f"branch {b}",
            )
    front = frontier.pareto()
    if front:
        ax.plot(
            [r["peak_ground_bw"] for r in front],
            [r["effort"] for r in front],
            "k-",
            lw=2.2,
            alpha=0.5,
            label="Pareto front",
        )
    peak, effort = default_point(default)
    ax.plot([peak], [effort], "*", ms=14, color="C3", label="default gait")
    low = frontier.lowest()
    if low is not None:
        ax.plot(
            [low["peak_ground_bw"]], [low["effort"]], "o", ms=11, mfc="none", mew=2, color="C2", label="lowest peak"
        )
    ax.set_xlabel("peak vertical ground force (ground only) [BW]")
    ax.set_ylabel("E_t [N s/m]")
    ax.set_title(f"{profile} profile: least E_t under a cap on the peak ground force", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def _f(v: object, fmt: str) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:{fmt}}"


def front_table(frontier: GaitFrontier) -> str:
    """Markdown: the Pareto front's points, by peak ground force."""
    lines = [
        "| branch | cap (BW) | peak ground force (BW) | E_t (N s/m) | stance % (force-bearing %) | ground friction "
        "| max abs multiplier | touchdown foot v_y (m/s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in frontier.pareto():
        lines.append(
            f"| {r['branch']} | {_f(float(r['max_peak_bw']), '.1f')} | {r['peak_ground_bw']:.2f} | {r['effort']:.2f} | "
            f"{100 * r['stance_fraction']:.1f} ({100 * r['bearing_fraction']:.1f}) | {r['ground_friction']:.3f} | "
            f"{r['max_multiplier']:.3f} | {r['touchdown_foot_vy']:.3f} |"
        )
    return "\n".join(lines)


def add_frontier_section(doc: Document, studies: Mapping[str, tuple[GaitFrontier | None, Gait]]) -> dict[str, float]:
    """The frontier section: per profile (``studies``: its frontier, None if not shipped, and its default
    gait) the figure, the front's table, the lowest peak and what stopped the walk down."""
    t = time.perf_counter()
    doc.add(
        "## The gait frontier: how gently can the leg land?\n\n"
        "The least-E_t gait at 1.5 m/s under caps on the ground's own peak vertical force (ground only, at step "
        "ends and located events; `sebic frontier`, shipped as `sebic/data/frontier_PROFILE.json`), walked down "
        "by continuation from each start gait (a *branch*: the default gait and other local optima), every other "
        "limit of the profile kept."
        + "".join(
            f" Not shipped for the {p} profile (`sebic/data/frontier_{p}.json`)."
            for p, (f, _) in studies.items()
            if f is None
        )
    )
    for profile, (frontier, gait) in studies.items():
        if frontier is None:
            continue
        low = frontier.lowest()
        peak, effort = default_point(gait)
        text = (
            f"### {profile} profile\n\n{len(frontier.ok_rows())} of {len(frontier.rows)} capped gaits solved "
            f"({frontier.wall_time:.0f} s). The default gait (the shipped baseline): peak ground force {peak:.2f} BW, "
            f"E_t {effort:.2f} N s/m."
        )
        if low is not None:
            text += (
                f" The lowest peak reached: **{low['peak_ground_bw']:.2f} BW** (branch {low['branch']}, E_t "
                f"{low['effort']:.2f} N s/m, touchdown foot v_y {low['touchdown_foot_vy']:.3f} m/s)."
            )
        for b in sorted({int(r["branch"]) for r in frontier.rows}):
            fail = frontier.first_failure(b)
            if fail is not None:
                text += f" Branch {b} stops at the cap {fail['max_peak_bw']:.2f} BW: {fail['message']}."
            else:
                text += f" Branch {b} solved every cap asked."
        doc.add(
            text
            + "\n\nThe Pareto front (no other solved gait has both a lower peak and a lower E_t):\n\n"
            + front_table(frontier)
        )
        doc.figure(
            frontier_figure(frontier, gait, profile),
            f"frontier_{profile}",
            f"Gait frontier, {profile} profile: E_t against the peak ground force (ground only, BW).",
        )
    return {"frontier section": time.perf_counter() - t}


__all__ = ["add_frontier_section", "front_table", "frontier_figure"]
