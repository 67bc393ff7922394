"""The profiles side by side: what they are, each profile's policy against its LQR, the speed families;
:func:`baseline_rows` (each baseline re-simulated) feeds the baseline section's table."""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np

from sebic import profiles
from sebic.control import PolicyEvaluation
from sebic.optim import Gait
from sebic.optim.speed_family import SpeedFamily
from sebic.report.document import Document
from sebic.report.speed_figures import speed_family_figure


def baseline_rows(gaits: Mapping[str, Gait]) -> list[dict]:
    """Each profile's baseline gait (``gaits``, by profile) re-simulated on its own leg."""
    rows = []
    for name, gait in gaits.items():
        p = profiles.load(name)
        r = gait.leg.stride(gait.impact_state, gait.theta)
        rows.append(
            {
                "profile": name,
                "actuation": gait.leg.actuation.model,
                "residual": float(np.max(np.abs(r.impact_state - gait.impact_state))) if r.ok else float("nan"),
                "speed": r.mean_velocity,
                "stride_time": r.stride_time,
                "stance": r.stance_fraction,
                "effort": r.effort,
                "friction": r.peak_friction,
                "ground_friction": r.ground_friction,
                "peak_bw": r.peak_grf / gait.leg.body_weight,
                "peak_ground_bw": r.peak_ground_force / gait.leg.body_weight,
                "bearing": r.bearing_fraction,
                "max_lambda": gait.max_multiplier,
                "violations": p.gait.constraints().violations(gait.leg, gait.impact_state, gait.theta),
            }
        )
    return rows


def policy_table(evaluations: Mapping[str, Mapping[str, PolicyEvaluation]]) -> list[str]:
    """Markdown rows: each profile's policy and LQR (``evaluations``: profile -> controller name ->
    evaluation, e.g. :attr:`~sebic.report.shipped.ProfileArtefacts.evaluations`)."""
    rows = [
        "| profile | controller | strides | mean v (m/s) | stance % (force-bearing %) | E_t (N s/m) "
        "| friction demand: contact / ground (max) | peak vertical force (BW): contact / ground (max) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, evs in evaluations.items():
        for ctrl in [c for c in evs if c not in ("open-loop", "LQR")] + ["LQR"]:
            if ctrl not in evs:
                continue
            ev = evs[ctrl]
            s = ev.summary()
            rows.append(
                f"| {name} | {ctrl} | {ev.strides}/{ev.requested} | {s['mean_velocity']:.3f} "
                f"| {100 * s['stance_fraction']:.1f} ({100 * s['bearing_fraction']:.1f}) | {s['effort']:.2f} "
                f"| {s['friction_demand']:.3f} / {s['ground_friction_demand']:.3f} "
                f"| {s['peak_grf_bw']:.1f} / {s['peak_ground_bw']:.1f} |"
            )
    return rows


def add_profile_section(
    doc: Document,
    evaluations: Mapping[str, Mapping[str, PolicyEvaluation]],
    families: Mapping[str, SpeedFamily | None],
) -> dict[str, float]:
    """The "Profiles" section: what each profile is, each profile's policy and LQR over 100 strides
    (``evaluations``) and the speed families (``families``: profile -> shipped family or None)."""
    t = time.perf_counter()
    doc.add(
        "## Profiles: the paper's leg and a realisable one\n\n"
        "Every result belongs to a profile (`sebic.profiles`). `paper` is the paper's literal model: the pulses "
        "are an external force at the contact point. `realisable` makes the same foot force with joint torques, "
        "under hardware bounds (|A| <= 1.5 kN, pulses at least 10 ms wide), and asks for the paper's kind of gait "
        "(stance 30-60 %, the ground's friction demand at most 0.8). *Contact* values are those of the force on "
        "the foot from below at step ends (ground plus pulses in the external model); *ground* values are the "
        "ground's own force, also at located events such as a slip and, for the friction demand, where the "
        "unloading force crosses the 10 % BW floor (the physical ones); force-bearing stance is "
        "the time the ground carries more than 10 % BW. Each profile's baseline gait is in the next section."
    )
    doc.add(
        "Each profile's shipped policy, 100 strides from its baseline's fixed point (`sebic evaluate --profile "
        "NAME --strides 100`), against the baseline's LQR. The realisable profile asks for the ground's friction "
        "demand to stay at 0.8; a policy that lets the foot slip under load reaches mu_stick = 0.9:\n\n"
        + "\n".join(policy_table(evaluations))
    )
    shipped = {name: fam for name, fam in families.items() if fam is not None}
    missing = [name for name, fam in families.items() if fam is None]
    if shipped:
        fig = speed_family_figure(shipped)
        doc.figure(
            fig,
            "speed_family",
            "Optimal gaits against speed, continued from each profile's baseline (shipped in "
            "`sebic/data/speed_family_PROFILE.json`, regenerated by `make baseline`): local optima along that "
            "continuation, not always the lowest (on the paper profile below 0.8 m/s the scheduled collocation "
            "finds cheaper gaits of the same simulator, `python -m bench collocated_branch`); cost of transport = "
            "actuator work / (BW x distance); contact force solid, ground-only force and force-bearing stance "
            "dashed (where the file has them)." + (f" Not shipped yet: {', '.join(missing)}." if missing else ""),
        )
    elif missing:
        doc.add(f"No speed family is shipped yet ({', '.join(missing)}).")
    return {"profiles": time.perf_counter() - t}
