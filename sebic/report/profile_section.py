"""The profiles side by side: each profile's shipped baseline, re-simulated, and its speed family."""

from __future__ import annotations

import json
import time
from importlib.resources import files

import numpy as np

from sebic import profiles
from sebic.control import evaluate_controller, resolve
from sebic.optim.speed_family import SpeedFamily
from sebic.report.document import Document
from sebic.report.speed_figures import speed_family_figure

#: Shipped speed families (``sebic/data``), by profile.
FAMILY_RESOURCES = {"paper": "speed_family_paper.json"}


def baseline_rows() -> list[dict]:
    """Each shipped profile's baseline gait re-simulated on its own leg."""
    rows = []
    for name in profiles.available():
        p = profiles.load(name)
        gait = p.baseline_gait()
        r = p.leg.stride(gait.impact_state, gait.theta)
        rows.append(
            {
                "profile": name,
                "actuation": p.leg.actuation.model,
                "residual": float(np.max(np.abs(r.impact_state - gait.impact_state))) if r.ok else float("nan"),
                "speed": r.mean_velocity,
                "stance": r.stance_fraction,
                "effort": r.effort,
                "friction": r.peak_friction,
                "ground_friction": r.ground_friction,
                "peak_bw": r.peak_grf / p.leg.body_weight,
                "peak_ground_bw": r.peak_ground_force / p.leg.body_weight,
                "bearing": r.bearing_fraction,
                "max_lambda": gait.max_multiplier,
                "violations": p.gait.constraints().violations(p.leg, gait.impact_state, gait.theta),
            }
        )
    return rows


def policy_table() -> list[str]:
    """Markdown rows: each profile's shipped policy and LQR evaluated from its baseline (100 strides)."""
    rows = [
        "| profile | controller | strides | mean v (m/s) | stance % (force-bearing %) | E_t (N s/m) "
        "| friction demand: contact / ground (max) | peak ground force (BW) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in profiles.available():
        p = profiles.load(name)
        gait = p.baseline_gait()
        try:
            policy = resolve(p.policy_path(), gait=gait)
        except FileNotFoundError:
            policy = None
        for ctrl in (policy, resolve("lqr", gait=gait)):
            if ctrl is None:
                continue
            ev = evaluate_controller(ctrl, 100, gait=gait)
            s = ev.summary()
            rows.append(
                f"| {name} | {ctrl.name} | {ev.strides}/{ev.requested} | {s['mean_velocity']:.3f} "
                f"| {100 * s['stance_fraction']:.1f} ({100 * s['bearing_fraction']:.1f}) | {s['effort']:.2f} "
                f"| {s['friction_demand']:.3f} / {s['ground_friction_demand']:.3f} | {s['peak_ground_bw']:.1f} |"
            )
    return rows


def shipped_families() -> dict[str, SpeedFamily]:
    """The shipped speed families by profile (those that exist)."""
    out = {}
    for name, resource in FAMILY_RESOURCES.items():
        path = files("sebic.data").joinpath(resource)
        if path.is_file():
            out[name] = SpeedFamily.from_dict(json.loads(path.read_text()))
    return out


def add_profile_section(doc: Document) -> dict[str, float]:
    """The "Profiles" section: baselines side by side and the speed-family figure."""
    t = time.perf_counter()
    rows = baseline_rows()
    table = [
        "| profile | actuation | periodic residual | speed (m/s) | stance % (force-bearing %) | E_t (N s/m) "
        "| friction demand: contact / ground | peak vertical force (BW): contact / ground | max abs multiplier "
        "| profile limits met |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        met = "yes" if not r["violations"] else "no: " + "; ".join(r["violations"])
        table.append(
            f"| {r['profile']} | {r['actuation']} | {r['residual']:.1e} | {r['speed']:.3f} | {100 * r['stance']:.1f} "
            f"({100 * r['bearing']:.1f}) | {r['effort']:.2f} | {r['friction']:.3f} / {r['ground_friction']:.3f} "
            f"| {r['peak_bw']:.1f} / {r['peak_ground_bw']:.1f} | {r['max_lambda']:.3f} | {met} |"
        )
    doc.add(
        "## Profiles: the paper's leg and a realisable one\n\n"
        "Every result belongs to a profile (`sebic.profiles`). `paper` is the paper's literal model: the pulses "
        "are an external force at the contact point. `realisable` makes the same foot force with joint torques, "
        "under hardware bounds (|A| <= 1.5 kN, pulses at least 10 ms wide), and asks for the paper's kind of gait "
        "(stance 30-60 %, the ground's friction demand at most 0.8). Each profile's shipped baseline, re-simulated "
        "here. *Contact* values are those of the force on the foot from below at step ends (ground plus pulses in "
        "the external model); *ground* values are the ground's own force, also at located events such as a slip "
        "(the physical ones); force-bearing stance is the time the ground carries more than 10 % BW:\n\n"
        + "\n".join(table)
    )
    doc.add(
        "Each profile's shipped policy, 100 strides from its baseline's fixed point (`sebic evaluate --profile "
        "NAME --strides 100`), against the baseline's LQR. The realisable profile asks for the ground's friction "
        "demand to stay at 0.8; a policy that lets the foot slip under load reaches mu_stick = 0.9:\n\n"
        + "\n".join(policy_table())
    )
    families = shipped_families()
    if families:
        fig = speed_family_figure(families)
        doc.figure(
            fig,
            "speed_family",
            "Optimal gaits against speed, continued from each profile's baseline (shipped in "
            "`sebic/data/speed_family_*.json`, regenerated by `make baseline`); cost of transport = actuator work / "
            "(BW x distance). Profiles without a shipped family are not drawn.",
        )
    return {"profiles": time.perf_counter() - t}
