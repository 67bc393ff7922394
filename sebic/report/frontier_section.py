"""The gait frontier in the report: least E_t against the ground's own peak vertical force, per branch,
its Pareto front, the default and the lowest-peak gait, read from ``sebic/data/frontier_PROFILE.json``
(:class:`~sebic.optim.frontier.GaitFrontier`; ``sebic frontier`` writes it), and the frontiers with the
springs and dampers co-designed at every cap beside it: free (``frontier_PROFILE_codesign.json``,
``sebic frontier --codesign``) and under a damper floor and the stability bound
(``frontier_PROFILE_robust.json``, ``--min-damping``, ``--recovery``). Each co-designed row is checked
against the stability bound here, on its own leg (:class:`~sebic.optim.recovery.RecoveryBound`)."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sebic.model import Leg
from sebic.optim import Gait
from sebic.optim.frontier import GaitFrontier
from sebic.optim.recovery import RecoveryBound
from sebic.report.document import Document


def default_point(gait: Gait) -> tuple[float, float]:
    """``(peak ground force in BW, E_t in N s/m)`` of the gait's stride, re-simulated."""
    r = gait.leg.stride(gait.impact_state, gait.theta)
    return r.peak_ground_force / gait.leg.body_weight, r.effort


def setup_label(frontier: GaitFrontier) -> str:
    """What a co-designed frontier searched under, in words (from its ``setup``)."""
    setup = frontier.setup
    text = "springs and dampers co-designed"
    if setup.get("min_damping"):
        text += f", dampers >= {setup['min_damping']:g} N m s/rad"
    if setup.get("recovery"):
        text += f", returning from {setup['recovery']['radius']:g} STATE_SCALE pushes"
    return text


def frontier_figure(
    frontier: GaitFrontier, default: Gait, profile: str, codesigns: tuple[GaitFrontier, ...] = ()
) -> Figure:
    """E_t (N s/m) against the peak ground force (BW): each branch's solved rows (line, by cap), the
    Pareto front (black), the default gait (star), the lowest-peak gait (circle) and each co-designed
    frontier's Pareto front (dashed)."""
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
    for i, codesign in enumerate(c for c in codesigns if c.pareto()):
        rows = codesign.pareto()
        ax.plot(
            [r["peak_ground_bw"] for r in rows],
            [r["effort"] for r in rows],
            "sD"[i % 2] + "--",
            ms=4,
            color=f"C{4 + i}",
            label=setup_label(codesign),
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
            label="lowest peak" + (", fixed design" if codesigns else ""),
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


#: The stability bound every co-designed row of the report is checked against.
REPORT_BOUND = RecoveryBound()


def recovers(row: dict, fixed: Leg, bound: RecoveryBound = REPORT_BOUND) -> str:
    """Whether the row's gait, on the fixed leg with the row's design, meets ``bound`` ("yes", or
    "no: k of 12 fall"; "-" for a row without a gait)."""
    if row.get("impact_state") is None or row.get("theta") is None:
        return "-"
    leg = fixed.with_(passive=dataclasses.replace(fixed.passive, **row.get("passive", {})))
    d = bound.distances(leg, np.asarray(row["impact_state"]), np.asarray(row["theta"]))
    bad = d > bound.contraction * bound.radius
    return "yes" if not bad.any() else f"no: {int(np.isinf(d).sum())} of 12 fall"


def codesign_table(frontier: GaitFrontier, fixed: Gait, fixed_verdict: str | None = None) -> str:
    """Markdown: the co-designed frontier's Pareto front with each row's springs and dampers and whether
    it meets :data:`REPORT_BOUND` (:func:`recovers`), after a row of the fixed design (``fixed``'s leg;
    ``fixed_verdict``: its :func:`recovers`, computed here if not given)."""
    if fixed_verdict is None:
        fixed_verdict = recovers({"impact_state": fixed.impact_state, "theta": fixed.theta}, fixed.leg)
    names = [n for n, _ in DESIGN_COLUMNS if any(n in r.get("passive", {}) for r in frontier.ok_rows())]
    units = dict(DESIGN_COLUMNS)
    head = " | ".join(f"{n} ({units[n]})" for n in names)
    lines = [
        "| cap (BW) | peak ground force (BW) | E_t (N s/m) | stance % | ground friction | max abs multiplier | "
        + head
        + f" | returns from {REPORT_BOUND.radius:g} STATE_SCALE pushes |",
        "|---" * (7 + len(names)) + "|",
        "| fixed design | | | | | | "
        + " | ".join(f"{getattr(fixed.leg.passive, n):.3g}" for n in names)
        + f" | {fixed_verdict} |",
    ]
    for r in frontier.pareto():
        design = r.get("passive", {})
        lines.append(
            f"| {_f(float(r['max_peak_bw']), '.1f')} | {r['peak_ground_bw']:.2f} | {r['effort']:.2f} | "
            f"{100 * r['stance_fraction']:.1f} | {r['ground_friction']:.3f} | {r['max_multiplier']:.3f} | "
            + " | ".join(_f(design.get(n), ".3g") for n in names)
            + f" | {recovers(r, fixed.leg)} |"
        )
    return "\n".join(lines)


def _codesign_text(codesign: GaitFrontier, frontier: GaitFrontier) -> str:
    low, fixed_low = codesign.lowest(), frontier.lowest()
    setup = codesign.setup
    bounded = bool(setup.get("recovery"))
    how = (
        f"`sebic frontier --codesign ... --min-damping {setup.get('min_damping', 0):g} --recovery "
        f"{setup['recovery']['radius']:g}`, shipped as `sebic/data/frontier_PROFILE_robust.json`"
        if bounded
        else "`sebic frontier --codesign ...`, shipped as `sebic/data/frontier_PROFILE_codesign.json`"
    )
    text = (
        f"\n\n**{setup_label(codesign)[0].upper() + setup_label(codesign)[1:]}** ({how}): the same walk with "
        "the hip and knee springs' stiffnesses and rest angles and both dampers as unknowns at every cap, inside "
        "the co-design bounds"
        + (
            "; every accepted gait's own LQR loop returns from pushes along each impact-state direction"
            if bounded
            else ""
        )
        + f"; {len(codesign.ok_rows())} of {len(codesign.rows)} caps solved ({codesign.wall_time:.0f} s)."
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


def _fragility_text(codesigns: tuple[GaitFrontier, ...]) -> str:
    return (
        "\n\nThe last column tests each gait on the nonlinear stride map: pushed by "
        f"{REPORT_BOUND.radius:g} STATE_SCALE along each of the six impact-state directions, both signs, its own "
        f"LQR loop must come back to within {REPORT_BOUND.contraction * REPORT_BOUND.radius:g} in "
        f"{REPORT_BOUND.horizon} strides. A linearised loop can be stable (spectral radius below 1) and still "
        "fail: the stride map is piecewise smooth, and a gait that sits on a stick-slip switch or an extra contact "
        "event has another Jacobian on the other side. Lowering E_t alone walks into such gaits; the bounded "
        "co-design keeps only gaits that pass."
    )


def add_frontier_section(
    doc: Document, studies: Mapping[str, tuple[GaitFrontier | None, Gait, tuple[GaitFrontier, ...]]]
) -> dict[str, float]:
    """The frontier section: per profile (``studies``: its frontier, None if not shipped, its default
    gait and its shipped co-designed frontiers) the figure, the front's table, the lowest peak and what
    stopped the walk down, then each co-designed frontier's front with its designs."""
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
    for profile, (frontier, gait, codesigns) in studies.items():
        if frontier is None:
            continue
        verdict = recovers({"impact_state": gait.impact_state, "theta": gait.theta}, gait.leg) if codesigns else None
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
            + "".join(_codesign_text(c, frontier) + "\n\n" + codesign_table(c, gait, verdict) for c in codesigns)
            + (_fragility_text(codesigns) if codesigns else "")
        )
        doc.figure(
            frontier_figure(frontier, gait, profile, codesigns),
            f"frontier_{profile}",
            f"Gait frontier, {profile} profile: E_t against the peak ground force (ground only, BW).",
        )
    return {"frontier section": time.perf_counter() - t}


__all__ = ["add_frontier_section", "codesign_table", "front_table", "frontier_figure"]
