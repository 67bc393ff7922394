"""Which gaits exist: the shipped survey over actuation models and bound sets, re-simulated."""

from __future__ import annotations

import json
import time
from importlib.resources import files

import numpy as np

from sebic.model import ActionBounds, ActuationParams, Leg
from sebic.optim.floquet import multipliers_of
from sebic.optim.gait_search import stick_time_fraction
from sebic.report.document import Document


def survey_rows() -> list[dict]:
    """Each shipped survey gait re-simulated: speed, stance, friction, E_t, periodicity, stability."""
    data = json.loads(files("sebic.data").joinpath("gait_survey.json").read_text())
    rows = []
    for g in data["gaits"]:
        bounds = ActionBounds.hardware() if g["bounds"] == "hardware" else ActionBounds()
        leg = Leg(actuation=ActuationParams(model=g["model"], bounds=bounds))
        s, th = np.array(g["s"]), np.array(g["theta"])
        r = leg.stride(s, th, trajectory=True)
        lam = np.abs(multipliers_of(leg.stride_jacobian(s, th).A)).max() if r.ok else float("nan")
        rows.append(
            {
                **g,
                "ok": r.ok,
                "residual": float(np.max(np.abs(r.impact_state - s))),
                "speed": r.mean_velocity,
                "stance": r.stance_fraction,
                "friction": r.peak_friction,
                "effort": r.effort,
                "max_lambda": lam,
                "stick": stick_time_fraction(r),
                "in_bounds": bounds.contains(th),
            }
        )
    return rows


def add_survey_section(doc: Document) -> dict[str, float]:
    t = time.perf_counter()
    rows = survey_rows()
    table = [
        "| gait | periodic residual | speed (m/s) | stance % | friction demand | E_t (N s/m) | max abs multiplier "
        "| foot sticking (% of contact) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        table.append(
            f"| {r['name']} | {r['residual']:.1e} | {r['speed']:.3f} | {100 * r['stance']:.1f} | "
            f"{r['friction']:.3f} | {r['effort']:.1f} | {r['max_lambda']:.3f} | {100 * r['stick']:.0f} |"
        )
    doc.add(
        "## Which gaits exist\n\n"
        "Does a periodic 1.5 m/s gait exist for each actuation model, (a) under the default action bounds and "
        "(b) under bounds a hardware designer would accept (|A| <= 1.5 kN, pulses >= 10 ms wide, stance 30-60 %, "
        "friction demand <= 0.8)? The gaits below were found by `sebic.optim.gait_search` and `sebic optimise` "
        "(shipped as `sebic/data/gait_survey.json`) and are re-simulated here.\n\n"
        + "\n".join(table)
        + "\n\n- **External force at the contact (the paper's model)**: (a) yes, the baseline (a short kick-bounce "
        "stance); (b) only *skating* gaits, whose foot slides through the whole stance: the horizontal pulse then "
        "acts as a thruster, the speed multiplier is exactly 1 (neutral) and any speed is a fixed point (even "
        "20 m/s). With the foot required to stick for part of the stance, the fastest gait found under (b) "
        "reaches 0.53 m/s.\n"
        "- **Joint torques (`tau = -J_q^T F_ag`)**: (a) and (b) yes, at 1.5 m/s with a 42-45 % stance, close to "
        "the paper's 40 %, and open-loop stable under (b); both land with a nearly straight knee and a fast "
        "touchdown (v_x 3-3.8 m/s against a 1.5 m/s mean)."
    )
    return {"survey": time.perf_counter() - t}
