"""The robustness of a co-designed leg beside the profile's own, in the report's robustness section.

Reads the shipped study of a co-designed gait (``sebic/data/robustness_PROFILE_codesign.json``,
``sebic robustness --gait``) and the profile's study, and compares the controllers both ran, per push:
the paper's pulses both ways, the largest constant push each way and the pulse sweep's survival.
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


__all__ = ["add_codesign_robustness", "comparison_table"]
