"""The robustness part of the report: the paper's Table 3 re-run on sebic's controllers beside the
paper's values, the pulse sweep's heatmaps and the constant-push limits.

:func:`add_robustness_section` takes precomputed :class:`~sebic.analysis.robustness.RobustnessResults`
(from :func:`~sebic.analysis.robustness.compute_robustness`, or loaded from ``robustness.json``),
so the report decides what to compute and for which controllers.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from sebic.analysis.robustness import PAPER_PUSHES, PAPER_TABLE3, RobustnessResults, Table3Row, compute_robustness
from sebic.analysis.robustness_targets import TargetScore, target_scores
from sebic.model import Leg
from sebic.optim import Gait
from sebic.report.codesign_robustness import add_capped_robustness, add_codesign_robustness
from sebic.report.document import Document
from sebic.report.oracle_section import add_oracle_robustness
from sebic.report.robustness_figures import case_traces, push_limits_figure, sweep_heatmaps

__all__ = [
    "add_robustness_section",
    "add_shipped_robustness",
    "compute_robustness",
    "controller_scores",
    "every_target_sentence",
    "robustness_verdict",
    "table3_markdown",
    "targets_markdown",
]


def _pct(v: float) -> str:
    return "n/a" if not np.isfinite(v) else f"{v:+.0f} %"


def _rec(v: int | None) -> str:
    return "-" if v is None else str(v)


def _settled(r: Table3Row) -> str:
    return "-" if r.settled is None else f"{r.settled} ({r.cycle_period})"


def _dev(v: float | None) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{v:.2g}"


def table3_markdown(rows: list[Table3Row]) -> str:
    """Markdown: the Table 3 layout, sebic's values beside the paper's (in brackets), with when each run
    settled on a cycle of period 1 or 2 (the period in brackets) and its final deviation."""
    lines = [
        "| disturbance | push | controller | ΔR_t (paper) | ΔR_v (paper) | ΔR_e (paper) | recovered in "
        "(paper) | settled in (period) | final deviation | outcome |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        outcome = "survived" if r.survived else f"**failed** ({r.outcome})"
        lines.append(
            f"| {r.kind}: {r.disturbance} | {r.direction} | {r.controller} | {_pct(r.R_t)} "
            f"({r.paper_R_t:+.0f} %) | {_pct(r.R_v)} ({r.paper_R_v:+.0f} %) | {_pct(r.R_e)} "
            f"({r.paper_R_e:+.0f} %) | {_rec(r.recovery)} ({_rec(r.paper_recovery)}) | {_settled(r)} | "
            f"{_dev(r.final_deviation)} | {outcome} |"
        )
    return "\n".join(lines)


def _limits_markdown(results: RobustnessResults) -> str:
    lines = ["| controller | forward (+x) | backward (-x) |", "|---|---|---|"]
    for name in results.controllers:
        cells = []
        for d in (1, -1):
            lim = [x for x in results.limits if x.controller == name and x.direction == d]
            if not lim:
                cells.append("-")
                continue
            x = lim[0]
            cells.append(
                f"{100 * x.survived_at:.1f} % BW or more (search limit)"
                if x.failed_at is None
                else f"{100 * x.survived_at:.1f} % BW (fails at {100 * x.failed_at:.1f} %)"
            )
        lines.append(f"| {name} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines)


def protocol_text(results: RobustnessResults) -> str:
    """The protocol of the study, in words (Markdown)."""
    p = results.protocol
    return (
        "From the gait's fixed point, "
        f"{p.warmup} undisturbed strides, then a horizontal push at the hip from the touchdown of stride {p.warmup}, "
        f"{p.n_strides} strides in all; every metric is against the same controller's undisturbed run from the same "
        f"state. ΔR is the % change of the mean reward over the {p.window} strides from the push on (vanishing "
        f"pushes; the paper's recoveries took 7 to 10 strides) or over the last {p.steady_window} strides "
        "(the constant push's steady state); R_t uses the phase-3 weights (1, 0, 4, 1). Recovered: the first of "
        f"{p.recovery_run} touchdowns in a row, after the push ended, within {p.recovery_tol:g} of the undisturbed "
        "gait in units of the LQR's acceptable deviations (0.05 rad, 0.5 rad/s, 0.1 m/s), counted in strides from "
        f"the push's onset. Settled in: counted the same way, to the first of {p.recovery_run} touchdowns in a row "
        f"after the push ended that each lie within {p.recovery_tol:g} of the touchdown 1 or 2 strides before (the "
        "period, in brackets: the least that fits), i.e. periodic again on whatever gait. A controller can settle "
        "on a different cycle than its undisturbed one: it then survives and settles but never recovers, and the "
        f"final deviation, the mean distance to the undisturbed gait over the last {p.steady_window} strides in the "
        "same units (near 0 once recovered), says how far from that gait it ends. A run survives when no stride "
        "fails and it ends walking forward no faster than "
        f"{p.max_speed:g} m/s: on this model a pushed leg can otherwise be carried off at tens of m/s with every "
        "stride ending ok. The paper does not say which way it pushed; both ways are shown. Paper values in "
        "brackets."
    )


def add_robustness_section(
    doc: Document, results: RobustnessResults, *, profile: str | None = None, source: str = ""
) -> dict[str, float]:
    """Append the robustness section for ``results``; returns timings (s) of building it.

    ``profile``: write it as that profile's subsection (``###``, figure names suffixed with the
    profile; the protocol is then the enclosing section's, :func:`add_shipped_robustness`);
    ``source``: where the results come from, for the text."""
    if not isinstance(results, RobustnessResults):
        raise ValueError(f"results must be a RobustnessResults, got {type(results).__name__}")
    t = time.perf_counter()
    p = results.protocol
    names = ", ".join(results.controllers)
    run = f"{'quick' if results.quick else 'default'} protocol{', ' + source if source else ''}"
    if profile is None:
        doc.add(
            "## Robustness to pushes at the hip\n\n"
            f"The paper's Table 3 re-run on {names} ({run}, `sebic.analysis.robustness`). "
            + protocol_text(results)
            + "\n\n"
            + table3_markdown(results.table3_rows())
        )
    else:
        doc.add(
            f"### {profile} profile\n\nThe paper's Table 3 on the {profile} profile's {names} ({run}); paper values "
            "in brackets.\n\n" + table3_markdown(results.table3_rows())
        )
    sub = "###" if profile is None else "####"
    tag = "" if profile is None else f"_{profile}"
    prof = "" if profile is None else f"{profile} profile, "
    for key in PAPER_PUSHES:
        for direction in (1, -1):
            if any(c.push.key == key and (c.push.amplitude >= 0) == (direction > 0) for c in results.cases):
                way = "forward" if direction > 0 else "backward"
                doc.figure(
                    case_traces(results, key, direction),
                    f"robustness_{key}_{way}{tag}",
                    f"Robustness, {prof}{PAPER_TABLE3[key]['label']} pushing {way}: R_t per stride (dashed: "
                    "undisturbed) and the distance to the undisturbed gait.",
                )
    if results.sweep is not None:
        sw = results.sweep
        lines = []
        for name in sw.controllers:
            surv = sw.survival_map(name)
            rec = sw.recovery_map(name)
            elsewhere = sw.settled_elsewhere(name)
            lines.append(
                f"{name}: {100 * float(np.mean(surv)):.0f} % of the {len(sw.grid)} pulses survived"
                + (
                    f", recovery {np.nanmin(rec):.0f} to {np.nanmax(rec):.0f} strides where all onsets recovered"
                    if np.isfinite(rec).any()
                    else ""
                )
                + (
                    f", {elsewhere} of them settled on another gait without recovering (final deviation "
                    f"above {sw.protocol.recovery_tol:g})"
                    if elsewhere
                    else ""
                )
            )
        doc.add(
            f"{sub} Pulse sweep{' (' + profile + ' profile)' if profile else ''}\n\n"
            f"Square pulses of {', '.join(f'{a:+g}' for a in sw.grid.amplitudes)} BW for "
            f"{', '.join(f'{w:g}' for w in sw.grid.widths)} s, each started at "
            f"{', '.join(f'{ph:g}' for ph in sw.grid.phases)} of a stride after the touchdown "
            f"({len(sw.grid)} pulses per controller, {sw.wall_time:.1f} s). " + "; ".join(lines) + "."
        )
        doc.figure(
            sweep_heatmaps(sw),
            f"robustness_pulse_sweep{tag}",
            f"Pulse sweep, {prof}strides to recover (worst onset); hatched: some onsets failed.",
        )
    if results.limits:
        tol = results.limits[0].tol
        doc.add(
            f"{sub} Largest constant push{' (' + profile + ' profile)' if profile else ''}\n\n"
            f"Bisection on the amplitude of a constant push from the touchdown of stride {p.warmup} (tolerance "
            f"{100 * tol:.1f} % BW): survived at the first value, failed at the second. Survival is not always "
            "monotonic in the amplitude, so this is one boundary of survival, the lowest only where it is "
            "monotonic.\n\n" + _limits_markdown(results)
        )
        doc.figure(
            push_limits_figure(results),
            f"robustness_push_limits{tag}",
            "Largest constant push survived" + (f" ({profile} profile)." if profile else "."),
        )
    timing = ", ".join(f"{k} {v:.1f} s" for k, v in results.timings.items())
    if timing:
        doc.add(f"{'Computed' if profile is None else 'The shipped study was computed'} in: {timing}.")
    return {"robustness section": time.perf_counter() - t}


# ---- the shipped studies, per profile ------------------------------------------------------------


@dataclass(frozen=True)
class ControllerScore:
    """One controller over a study's pushes (the paper's cases both ways and the sweep's): how many it
    ``survived`` of ``pushes`` and ``recovered`` from of the ``vanishing`` ones."""

    controller: str
    survived: int
    pushes: int
    recovered: int
    vanishing: int


def controller_scores(results: RobustnessResults) -> list[ControllerScore]:
    """Per controller (in the study's order): survivals and recoveries over every push it was given."""
    cases = list(results.cases) + ([] if results.sweep is None else list(results.sweep.cases))
    out = []
    for name in results.controllers:
        mine = [c for c in cases if c.controller == name]
        van = [c for c in mine if c.push.vanishing]
        out.append(
            ControllerScore(
                name,
                sum(c.survived for c in mine),
                len(mine),
                sum(c.recovery is not None for c in van),
                len(van),
            )
        )
    return out


def nominal_metrics(results: RobustnessResults, leg: Leg) -> dict[str, dict[str, float]]:
    """Per controller, ``effort`` (E_t, N s/m, mean per stride) and ``ground_friction`` (the largest
    ground-only friction demand) of its undisturbed run, the reference of its first case,
    re-simulated from the stored touchdowns and actions; NaN where no series is stored."""
    out: dict[str, dict[str, float]] = {}
    for name in results.controllers:
        ref = next((c.reference_series for c in results.cases if c.controller == name), None)
        if ref is None or not len(ref.thetas):
            out[name] = {"effort": float("nan"), "ground_friction": float("nan")}
            continue
        strides = leg.strides(ref.impact_states[:-1], ref.thetas, check_bounds=False)
        out[name] = {
            "effort": float(np.mean([r.effort for r in strides])),
            "ground_friction": float(np.max([r.ground_friction for r in strides])),
        }
    return out


def robustness_verdict(
    profile: str,
    results: RobustnessResults,
    efforts: Mapping[str, float],
    friction: Mapping[str, float] | None = None,
) -> str:
    """One paragraph: which controller recovers from the most pushes (ties: survives the most), its
    nominal E_t (``efforts``, N s/m) and, when given, its nominal ground friction demand
    (``friction``), and every controller's counts."""
    scores = controller_scores(results)
    best = max(scores, key=lambda s: (s.recovered, s.survived))
    most = max(scores, key=lambda s: (s.survived, s.recovered))
    friction = friction or {}

    def mu(name: str) -> str:
        return f", ground friction demand {friction[name]:.2f}" if name in friction else ""

    def counts(s: ControllerScore) -> str:
        e = efforts.get(s.controller, float("nan"))
        return (
            f"{s.controller} recovers from {s.recovered} of {s.vanishing} vanishing pushes and survives "
            f"{s.survived} of {s.pushes} (nominal E_t {e:.2f} N s/m{mu(s.controller)})"
        )

    text = (
        f"**Verdict, {profile} profile** ({'quick' if results.quick else 'default'} protocol; the paper's three "
        f"pushes both ways and the {0 if results.sweep is None else len(results.sweep.grid)}-pulse sweep): "
        f"{best.controller} recovers from the most pushes, {best.recovered} of {best.vanishing}, and survives "
        f"{best.survived} of {best.pushes}, at a nominal E_t of {efforts.get(best.controller, float('nan')):.2f} "
        f"N s/m{mu(best.controller)} (its undisturbed run from the baseline's fixed point)."
    )
    if most.controller != best.controller and most.survived > best.survived:
        text += f" {most.controller} survives more: {most.survived} of {most.pushes}."
    others = [counts(s) for s in scores if s.controller != best.controller]
    return text + (" Beside it: " + "; ".join(others) + "." if others else "")


def targets_markdown(profile: str, scores: list[TargetScore], controllers: tuple[str, ...], gait: str = "") -> str:
    """The targets table of one study (:mod:`sebic.analysis.robustness_targets`): a row per target,
    each controller's measure (``+x / -x`` where the target has two directions; a check mark where it
    is met) and the row's best controller. ``gait``: which gait, when not the profile's baseline."""
    lines = [
        f"**Targets, {profile} profile{', ' + gait if gait else ''}** (each controller's measure, `+x / -x` "
        "where a push has two directions, ✓ where the target is met; *best*: the controller with the best measure, "
        "none where no controller has one; the paper's policy as its Table 3 reports it):",
        "",
        "| target | " + " | ".join(controllers) + " | best | paper's policy |",
        "|---|" + "---|" * (len(controllers) + 2),
    ]
    for t in scores:
        cells = [f"{t.values[n]}{' ✓' if t.met[n] else ''}" for n in controllers]
        lines.append(f"| {t.target} | " + " | ".join(cells) + f" | {t.best or 'none'} | {t.paper} |")
    return "\n".join(lines)


def every_target_sentence(scores: list[TargetScore], controllers: tuple[str, ...], gait: str) -> str:
    """One sentence: which of ``controllers`` meet every target of ``scores`` on ``gait``, or that none does."""
    winners = [n for n in controllers if all(t.met[n] for t in scores)]
    if not winners:
        return f"On {gait}, no controller meets every target."
    verb = "meets" if len(winners) == 1 else "meet"
    return f"On {gait}, {' and '.join(winners)} {verb} every one of the {len(scores)} targets."


def add_shipped_robustness(
    doc: Document,
    studies: Mapping[str, tuple[RobustnessResults | None, Leg]],
    codesigned: Mapping[str, tuple[Gait, tuple[RobustnessResults, Gait] | None]] | None = None,
    oracle: Mapping[str, RobustnessResults | None] | None = None,
    capped: Mapping[str, tuple[RobustnessResults, Gait] | None] | None = None,
) -> dict[str, float]:
    """The robustness section from the shipped studies: ``studies`` maps each profile to its results
    (None: not shipped) and its leg. The protocol once, then per profile Table 3, the verdict, the
    figures, the sweep and the limits; then, where ``codesigned`` holds the profile's baseline and a
    shipped co-designed gait's study, the two legs compared (:mod:`sebic.report.codesign_robustness`),
    where ``oracle`` holds a profile's push-aware study, what limits its lookahead
    (:mod:`sebic.report.oracle_section`), and where ``capped`` holds the study of a gait under a lower
    peak-force cap, that gait beside the baseline with its targets."""
    t = time.perf_counter()
    shipped = {p: r for p, (r, _) in studies.items() if r is not None}
    intro = (
        "## Robustness to pushes at the hip\n\n"
        "The paper's Table 3, a pulse sweep and the largest constant push, for each profile's controllers, read "
        "from the shipped studies (`sebic/data/robustness_PROFILE.json`, `make robustness` regenerates them: "
        "`sebic robustness --profile PROFILE --controllers open-loop,lqr,mpc,lookahead,rl[,rl-push]`; the lookahead "
        "is the LQR near the gait and a sampled search of the stride map far from it (docs/api/control.md); "
        "the observer, where its study is shipped (`robustness_PROFILE_observer.json`, `sebic robustness "
        "--controllers observer`, run apart and joined here), is the lookahead estimating a lasting push from its own "
        "last stride, push-blind as a robot is; *guarded*, where shipped (`robustness_PROFILE_guarded.json`), is "
        "the observer with a speed guard in its search's cost (each predicted stride's speed error beyond 0.5 m/s, "
        "squared in units of 0.1 m/s; where no push is seen, ten times the speed above v_ref + 0.5 m/s alone) that "
        "also hedges a push seen ending within a stride; RL is the profile's "
        "shipped paper-faithful policy, RL+push the one trained on with the push stage, where shipped; nothing "
        "is run for the report). Pushes are horizontal forces at the hip, not contact forces."
    )
    if shipped:
        intro += " " + protocol_text(next(iter(shipped.values())))
    doc.add(intro)
    for profile, (results, leg) in studies.items():
        if results is None:
            doc.add(
                f"### {profile} profile\n\n**Not shipped:** `sebic/data/robustness_{profile}.json`; `make robustness` "
                "writes it."
            )
            continue
        before = len(doc.blocks)
        add_robustness_section(doc, results, profile=profile, source=f"`sebic/data/robustness_{profile}.json`")
        nominal = nominal_metrics(results, leg)
        efforts = {n: m["effort"] for n, m in nominal.items()}
        friction = {n: m["ground_friction"] for n, m in nominal.items()}
        doc.blocks.insert(before + 1, robustness_verdict(profile, results, efforts, friction))
        scores = target_scores(results)
        doc.blocks.insert(before + 2, targets_markdown(profile, scores, results.controllers))
        doc.blocks.insert(before + 3, every_target_sentence(scores, results.controllers, "the baseline"))
        baseline, other = (codesigned or {}).get(profile, (None, None))
        if other is not None:
            add_codesign_robustness(doc, profile, (results, baseline), other)
        told = (oracle or {}).get(profile)
        if told is not None:
            add_oracle_robustness(doc, profile, told)
        lower = (capped or {}).get(profile)
        if lower is not None and baseline is not None:
            add_capped_robustness(doc, profile, (results, baseline), lower)
            cap = lower[1].options.max_peak_bw
            scores = target_scores(lower[0])
            doc.add(targets_markdown(profile, scores, lower[0].controllers, f"the gait capped at {cap:g} BW"))
            doc.add(every_target_sentence(scores, lower[0].controllers, f"the gait capped at {cap:g} BW"))
    return {"robustness section": time.perf_counter() - t}
