"""The baseline part of the report: each profile's shipped optimal gait, re-simulated side by side,
its stability, its stride feedback against the open loop, and the paper profile's co-designed gait."""

from __future__ import annotations

import time
from collections.abc import Mapping
from importlib.resources import files

import numpy as np

from sebic import profiles
from sebic.optim import Gait, simulate_strides
from sebic.report.document import Document
from sebic.report.gait_figures import gait_figures
from sebic.report.profile_section import baseline_rows

#: Impact-state perturbations for the feedback comparison (rad, rad, rad/s, rad/s, m/s, m/s).
PERTURBATIONS = (
    np.array([0.02, 0, 0, 0, 0, 0]),
    np.array([0, -0.02, 0, 0, 0, 0]),
    np.array([0, 0, 0.2, 0, 0, 0]),
    np.array([0, 0, 0, -0.2, 0, 0]),
    np.array([0, 0, 0, 0, 0.05, 0]),
    np.array([0, 0, 0, 0, 0, -0.05]),
    np.array([0.02, -0.02, 0.2, -0.2, 0.05, 0.05]),
)
N_STRIDES = 12


def feedback_table(gait: Gait) -> str:
    """Markdown: distance to the gait after ``N_STRIDES`` strides, open loop against LQR feedback."""
    ctrl = gait.controller()
    rows = ["| perturbation | open loop | LQR feedback |", "|---|---|---|"]
    for d in PERTURBATIONS:
        cells = []
        for policy in (gait.theta, ctrl):
            out = simulate_strides(gait.leg, gait.impact_state + d, policy, N_STRIDES)
            if len(out) < N_STRIDES or not out[-1].ok:
                cells.append(f"stopped ({out[-1].status.label}) after {len(out)}")
            else:
                cells.append(f"{np.max(np.abs(out[-1].impact_state - gait.impact_state)):.1e}")
        rows.append(f"| `{np.round(d, 3).tolist()}` | {cells[0]} | {cells[1]} |")
    return "\n".join(rows)


def baseline_table(gaits: Mapping[str, Gait]) -> str:
    """Markdown: one row per quantity, one column per profile's baseline (re-simulated)."""
    rows = baseline_rows(gaits)
    names = list(gaits)

    def line(label: str, cells: list[str]) -> str:
        return f"| {label} | " + " | ".join(cells) + " |"

    out = ["| quantity | " + " | ".join(f"{n} profile" for n in names) + " |", "|---|" + "---|" * len(names)]
    spec = (
        ("actuation", lambda r: r["actuation"]),
        ("periodic residual", lambda r: f"{r['residual']:.1e}"),
        ("speed (m/s)", lambda r: f"{r['speed']:.4f}"),
        ("stride time (ms)", lambda r: f"{1e3 * r['stride_time']:.1f}"),
        ("stance: contact % / force-bearing %", lambda r: f"{100 * r['stance']:.1f} / {100 * r['bearing']:.1f}"),
        ("E_t (N s/m)", lambda r: f"{r['effort']:.3f}"),
        ("peak vertical force (BW): contact / ground", lambda r: f"{r['peak_bw']:.1f} / {r['peak_ground_bw']:.1f}"),
        ("friction demand: contact / ground", lambda r: f"{r['friction']:.3f} / {r['ground_friction']:.3f}"),
        (
            "max abs Floquet multiplier",
            lambda r: f"{r['max_lambda']:.3f} ({'stable' if r['max_lambda'] < 1 else 'unstable'} open loop)",
        ),
        ("profile limits met", lambda r: "yes" if not r["violations"] else "no: " + "; ".join(r["violations"])),
    )
    for label, cell in spec:
        out.append(line(label, [cell(r) for r in rows]))
    gs = list(gaits.values())
    out.append(
        line("multipliers abs", [", ".join(f"{v:.3g}" for v in np.sort(np.abs(g.multipliers))[::-1]) for g in gs])
    )
    out.append(line("impact state", [f"`{np.round(g.impact_state, 5).tolist()}`" for g in gs]))
    out.append(line("action", [f"`{np.round(g.theta, 5).tolist()}`" for g in gs]))
    out.append(
        line("E_t along the search", [" → ".join(f"{e:.2f}" for e in g.polish.get("effort_history", [])) for g in gs])
    )
    return "\n".join(out)


def add_baseline_section(doc: Document, gaits: Mapping[str, Gait] | None = None) -> dict[str, float]:
    """Append the baseline section for each profile's baseline (``gaits``, by profile; default every
    shipped profile's); returns timings (s)."""
    t = time.perf_counter()
    gaits = gaits or {name: profiles.load(name).baseline_gait() for name in profiles.available()}
    files_ = ", ".join(f"`sebic/data/{profiles.load(n).baseline}` ({n})" for n in gaits)
    doc.add(
        "## The baseline gait\n\n"
        "Each profile's minimum-effort periodic gait at v_ref = 1.5 m/s (`sebic optimise --profile NAME`, shipped "
        f"as {files_}), re-simulated here. Contact force: ground plus pulses on the contact (the paper profile's "
        "external force); ground: the ground's own force.\n\n" + baseline_table(gaits)
    )
    captions = {
        "joints": "hip and knee over one stride (grey: stance).",
        "foot_path": "the foot relative to the hip, touchdown and toe-off marked.",
        "grf": "ground force (ground only) and actuation force / BW.",
        "actuation": "the two pulses during the stance.",
    }
    for profile, gait in gaits.items():
        for name, fig in gait_figures(gait.leg, gait.impact_state, gait.theta).items():
            doc.figure(fig, f"baseline_{name}_{profile}", f"Baseline, {profile} profile: {captions[name]}")
    parts = [
        "### Stride feedback\n\n"
        "`theta_k = theta* + K (s_k - s*)`, clipped to the bounds, with K from discrete LQR on the linearised "
        f"stride map. Max abs deviation of the impact state from each profile's gait after {N_STRIDES} strides:"
    ]
    for profile, gait in gaits.items():
        parts.append(f"{profile} profile:\n\n" + feedback_table(gait))
    doc.add("\n\n".join(parts))
    if "paper" in gaits:
        add_codesign(doc, gaits["paper"])
    return {"baseline": time.perf_counter() - t}


def add_codesign(doc: Document, baseline: Gait) -> None:
    """The shipped co-designed gait (``sebic/data/codesign.json``) beside the baseline."""
    path = files("sebic.data").joinpath("codesign.json")
    if not path.is_file():
        return
    co = Gait.load(path)
    r = co.leg.stride(co.impact_state, co.theta)
    rows = ["| | paper's passive elements | co-designed |", "|---|---|---|"]
    for name in ("k_hip", "k_knee", "b_hip", "b_knee", "rest_hip", "rest_knee"):
        rows.append(f"| `{name}` | {getattr(baseline.leg.passive, name):.4g} | {getattr(co.leg.passive, name):.4g} |")
    for label, key, fmt in (
        ("E_t (N s/m)", "effort", ".3f"),
        ("stance fraction", "stance_fraction", ".3f"),
        ("peak vertical force (BW, contact)", "peak_grf_bw", ".1f"),
        ("friction demand (contact)", "peak_friction", ".2f"),
    ):
        rows.append(f"| {label} | {baseline.metrics[key]:{fmt}} | {co.metrics[key]:{fmt}} |")
    rows.append(f"| max abs multiplier | {baseline.max_multiplier:.3f} | {co.max_multiplier:.3f} |")
    doc.add(
        "### Co-designed springs and dampers (paper profile)\n\n"
        f"The same search with {', '.join(f'`{n}`' for n in co.options.free_passive)} as unknowns too "
        f"(`sebic optimise --codesign ...`, shipped as `sebic/data/codesign.json`; re-simulated residual "
        f"{np.max(np.abs(r.impact_state - co.impact_state)):.1e}). It starts from the same guess as the "
        "baseline, at the same speed; friction demand is not constrained by this search.\n\n" + "\n".join(rows)
    )
