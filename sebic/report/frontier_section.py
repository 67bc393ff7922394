"""The gait frontier in the report: least E_t against the ground's own peak vertical force, per branch,
its Pareto front, the default and the lowest-peak gait, read from ``sebic/data/frontier_PROFILE.json``
(:class:`~sebic.optim.frontier.GaitFrontier`; ``sebic frontier`` writes it), and the frontier with the
springs and dampers co-designed at every cap (``frontier_PROFILE_codesign.json``, ``sebic frontier
--codesign``) beside it."""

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


def frontier_figure(
    frontier: GaitFrontier, default: Gait, profile: str, codesign: GaitFrontier | None = None
) -> Figure:
    """E_t (N s/m) against the peak ground force (BW): each branch's solved rows (line, by cap), the
    Pareto front (black), the default gait (star), the lowest-peak gait (circle) and, if given, the
    co-designed frontier's Pareto front (dashed)."""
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
    if codesign is not None and codesign.pareto():
        rows = codesign.pareto()
        ax.plot(
            [r["peak_ground_bw"] for r in rows],
            [r["effort"] for r in rows],
            "s--",
            ms=4,
            color="C4",
            label="springs and dampers co-designed",
        )
    peak, effort = default_point(default)
    ax.plot([peak], [effort], "*", ms=14, color="C3", label="default gait")
    low = frontier.lowest()
    if low is not None:
        ax.plot(
            [low["peak_ground_bw"]],
            [low["effort"]],
            "o",
            ms=11,
            mfc="none",
            mew=2,
            color="C2",
            label="lowest peak" + ("" if codesign is None else ", fixed design"),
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


#: Passive parameters of a co-designed row, with their units, in table order.
DESIGN_COLUMNS = (
    ("k_hip", "N m/rad"),
    ("k_knee", "N m/rad"),
    ("b_hip", "N m s/rad"),
    ("b_knee", "N m s/rad"),
    ("rest_hip", "rad"),
    ("rest_knee", "rad"),
)


def codesign_table(frontier: GaitFrontier, fixed: Gait) -> str:
    """Markdown: the co-designed frontier's Pareto front with each row's springs and dampers, after a row
    of the fixed design (``fixed``'s leg)."""
    names = [n for n, _ in DESIGN_COLUMNS if any(n in r.get("passive", {}) for r in frontier.ok_rows())]
    units = dict(DESIGN_COLUMNS)
    head = " | ".join(f"{n} ({units[n]})" for n in names)
    lines = [
        "| cap (BW) | peak ground force (BW) | E_t (N s/m) | stance % | ground friction | max abs multiplier | "
        + head
        + " |",
        "|---" * (6 + len(names)) + "|",
        "| fixed design | | | | | | " + " | ".join(f"{getattr(fixed.leg.passive, n):.3g}" for n in names) + " |",
    ]
    for r in frontier.pareto():
        design = r.get("passive", {})
        lines.append(
            f"| {_f(float(r['max_peak_bw']), '.1f')} | {r['peak_ground_bw']:.2f} | {r['effort']:.2f} | "
            f"{100 * r['stance_fraction']:.1f} | {r['ground_friction']:.3f} | {r['max_multiplier']:.3f} | "
            + " | ".join(_f(design.get(n), ".3g") for n in names)
            + " |"
        )
    return "\n".join(lines)


def _codesign_text(codesign: GaitFrontier, frontier: GaitFrontier) -> str:
    low, fixed_low = codesign.lowest(), frontier.lowest()
    text = (
        "\n\n**Co-designed springs and dampers** (`sebic frontier --codesign ...`, shipped as "
        "`sebic/data/frontier_PROFILE_codesign.json`): the same walk with the hip and knee springs' stiffnesses "
        "and rest angles and both dampers as unknowns at every cap, inside the co-design bounds; "
        f"{len(codesign.ok_rows())} of {len(codesign.rows)} caps solved ({codesign.wall_time:.0f} s)."
    )
    if low is not None:
        text += (
            f" Its lowest peak: **{low['peak_ground_bw']:.2f} BW** at E_t {low['effort']:.2f} N s/m (stance "
            f"{100 * low['stance_fraction']:.1f} %, touchdown foot v_y {low['touchdown_foot_vy']:.3f} m/s)"
        )
        if fixed_low is not None:
            text += (
                f", against {fixed_low['peak_ground_bw']:.2f} BW at E_t {fixed_low['effort']:.2f} with the fixed design"
            )
        text += "."
    for b in sorted({int(r["branch"]) for r in codesign.rows}):
        fail = codesign.first_failure(b)
        if fail is not None:
            text += f" Its branch {b} stops at the cap {fail['max_peak_bw']:.2f} BW: {fail['message']}."
    return text


def add_frontier_section(
    doc: Document, studies: Mapping[str, tuple[GaitFrontier | None, Gait, GaitFrontier | None]]
) -> dict[str, float]:
    """The frontier section: per profile (``studies``: its frontier, None if not shipped, its default
    gait and its co-designed frontier, None if not shipped) the figure, the front's table, the lowest
    peak and what stopped the walk down, then the co-designed frontier's front with its designs."""
    t = time.perf_counter()
    doc.add(
        "## The gait frontier: how gently can the leg land?\n\n"
        "The least-E_t gait at 1.5 m/s under caps on the ground's own peak vertical force (ground only, at step "
        "ends and located events; `sebic frontier`, shipped as `sebic/data/frontier_PROFILE.json`), walked down "
        "by continuation from each start gait (a *branch*: the default gait and other local optima), every other "
        "limit of the profile kept."
        + "".join(
            f" Not shipped for the {p} profile (`sebic/data/frontier_{p}.json`)."
            for p, (f, _, _) in studies.items()
            if f is None
        )
    )
    for profile, (frontier, gait, codesign) in studies.items():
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
            + ("" if codesign is None else _codesign_text(codesign, frontier) + "\n\n" + codesign_table(codesign, gait))
        )
        doc.figure(
            frontier_figure(frontier, gait, profile, codesign),
            f"frontier_{profile}",
            f"Gait frontier, {profile} profile: E_t against the peak ground force (ground only, BW).",
        )
    return {"frontier section": time.perf_counter() - t}


__all__ = ["add_frontier_section", "codesign_table", "front_table", "frontier_figure"]
