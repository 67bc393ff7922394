"""The robustness of another gait beside the profile's baseline, in the report's robustness section.

Reads a shipped study of another gait of the profile (``sebic robustness --gait``): a co-designed leg
(``sebic/data/robustness_PROFILE_codesign.json``) or the same leg's gait under a lower cap on the peak
ground force (``robustness_PROFILE_capped.json``), and the profile's study, and compares the
controllers both ran, per push: the paper's pulses both ways, the largest constant push each way and
the pulse sweep's survival.
"""

from __future__ import annotations

import numpy as np

from sebic.analysis.robustness import RobustnessResults
from sebic.optim import Gait
from sebic.report.document import Document

#: The vanishing paper pushes compared, with their labels.
PULSES = (("pulse_100bw_0.1s", "100 % BW, 0.1 s"), ("pulse_60bw_0.4s", "60 % BW, 0.4 s"))


def _case(results: RobustnessResults, controller: str, key: str, direction: int) -> str:
    try:
        c = results.case(controller, key, direction)
    except ValueError:
        return "-"
    if not c.survived:
        return "falls"
    return f"recovers in {c.recovery}" if c.recovery is not None else "survives, not back"


def _limit(results: RobustnessResults, controller: str, direction: int) -> str:
    lim = [x for x in results.limits if x.controller == controller and x.direction == direction]
    return f"{100 * lim[0].survived_at:.1f}" if lim else "-"


def _sweep(results: RobustnessResults, controller: str) -> str:
    sw = results.sweep
    if sw is None or controller not in sw.controllers:
        return "-"
    return f"{100 * float(np.mean(sw.survival_map(controller))):.0f} %"


def comparison_table(rows: list[tuple[str, Gait, RobustnessResults]], controllers: tuple[str, ...]) -> str:
    """Markdown: per leg (label, gait, its study) and controller, the gait's E_t, peak ground force and
    largest multiplier, each paper pulse's outcome both ways, the constant-push limits and the sweep."""
    heads = [f"{d} {label}" for d in ("+x", "-x") for _, label in PULSES]
    lines = [
        "| leg | controller | E_t (N s/m) | peak ground force (BW) | max abs multiplier | "
        + " | ".join(heads)
        + " | constant push +x / -x (% BW) | pulse sweep survived |",
        "|---" * (7 + len(heads)) + "|",
    ]
    for label, gait, results in rows:
        r = gait.leg.stride(gait.impact_state, gait.theta)
        for name in controllers:
            cells = [_case(results, name, key, d) for d in (1, -1) for key, _ in PULSES]
            lines.append(
                f"| {label} | {name} | {r.effort:.2f} | {r.peak_ground_force / gait.leg.body_weight:.1f} | "
                f"{gait.max_multiplier:.2f} | "
                + " | ".join(cells)
                + f" | {_limit(results, name, 1)} / {_limit(results, name, -1)} | {_sweep(results, name)} |"
            )
    return "\n".join(lines)


def add_codesign_robustness(
    doc: Document, profile: str, own: tuple[RobustnessResults, Gait], codesign: tuple[RobustnessResults, Gait]
) -> None:
    """A subsection comparing the co-designed gait's study with the profile's, on the controllers both ran."""
    (res, gait), (cd_res, cd_gait) = own, codesign
    names = tuple(n for n in cd_res.controllers if n in res.controllers)
    design = ", ".join(f"{n} {getattr(cd_gait.leg.passive, n):.3g}" for n in cd_gait.options.free_passive)
    bound = cd_gait.options.recovery
    doc.add(
        f"#### A co-designed leg ({profile} profile)\n\n"
        f"The same protocol on `sebic/data/{cd_res.gait}` (`sebic robustness --gait`): a gait of the {profile} "
        f"profile on a leg whose springs and dampers were co-designed with it ({design}; dampers at least "
        f"{cd_gait.options.min_damping:g} N m s/rad"
        + (f", its own LQR loop returning from {bound.radius:g} STATE_SCALE pushes" if bound is not None else "")
        + "), beside the profile's baseline on the fixed design. Where the co-designed leg's open loop or LQR "
        "wins a push the fixed design's loses, the passive elements, not the controller, made the difference.\n\n"
        + comparison_table([("fixed design (baseline)", gait, res), ("co-designed", cd_gait, cd_res)], names)
    )


def add_capped_robustness(
    doc: Document, profile: str, own: tuple[RobustnessResults, Gait], capped: tuple[RobustnessResults, Gait]
) -> None:
    """A subsection comparing a capped gait's study (the same leg) with the profile's, on the controllers both ran."""
    (res, gait), (cp_res, cp_gait) = own, capped
    names = tuple(n for n in cp_res.controllers if n in res.controllers)
    cap = cp_gait.options.max_peak_bw
    e0, e1 = gait.metrics["effort"], cp_gait.metrics["effort"]
    doc.add(
        f"#### A gait under a lower peak-force cap ({profile} profile)\n\n"
        f"The same protocol on `sebic/data/{cp_res.gait}` (`sebic optimise --max-peak-bw {cap:g}`, then "
        f"`sebic robustness --gait`): the {profile} profile's own leg and limits, its least-effort gait with the "
        f"ground's peak force held to {cap:g} BW (E_t {e1:.3f} N s/m, {100 * (e1 / e0 - 1):+.2f} % against the "
        f"baseline's {e0:.3f}). The baseline's action fails the stride under some pushes from the fixed point "
        "itself, where no stride controller has yet seen the push; a gait whose action survives them gives the "
        "feedback a stride to act.\n\n"
        + comparison_table([("baseline", gait, res), (f"peak <= {cap:g} BW", cp_gait, cp_res)], names)
    )


__all__ = ["add_capped_robustness", "add_codesign_robustness", "comparison_table"]
