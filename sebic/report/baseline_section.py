"""The baseline part of the report: the shipped optimal gait, re-simulated, its stability, and
its stride feedback against the open loop."""

from __future__ import annotations

import time
from importlib.resources import files

import numpy as np

from sebic.optim import Gait, load_baseline, simulate_strides
from sebic.report.document import Document
from sebic.report.gait_figures import gait_figures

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


def add_baseline_section(doc: Document, gait: Gait | None = None) -> dict[str, float]:
    """Append the baseline section; returns timings (s)."""
    t = time.perf_counter()
    gait = gait or load_baseline()
    r = gait.leg.stride(gait.impact_state, gait.theta)
    lam = np.abs(gait.multipliers)
    residual = np.max(np.abs(r.impact_state - gait.impact_state))
    doc.add(
        "## The baseline gait\n\n"
        f"The minimum-effort periodic gait of the default leg at v_ref = {gait.options.v_ref} m/s "
        f"(`sebic optimise`, method `{gait.options.method}`, shipped as `sebic/data/baseline.json`), "
        f"re-simulated here: the stride returns its impact state to {residual:.1e}.\n\n"
        "| quantity | value |\n|---|---|\n"
        f"| speed | {r.mean_velocity:.4f} m/s |\n| stride time | {r.stride_time * 1e3:.1f} ms |\n"
        f"| stance fraction | {100 * r.stance_fraction:.1f} % |\n| E_t | {r.effort:.3f} N s/m |\n"
        f"| peak GRF | {r.peak_grf / gait.leg.body_weight:.1f} BW |\n| friction demand | {r.peak_friction:.3f} |\n"
        f"| max abs Floquet multiplier | {lam.max():.3f} ({'stable' if lam.max() < 1 else 'unstable'} open loop) |\n"
        f"| multipliers abs | {', '.join(f'{v:.3g}' for v in np.sort(lam)[::-1])} |\n"
        f"| impact state | `{np.round(gait.impact_state, 5).tolist()}` |\n"
        f"| action | `{np.round(gait.theta, 5).tolist()}` |\n"
        f"| E_t along the search | {' → '.join(f'{e:.2f}' for e in gait.polish.get('effort_history', []))} |"
    )
    figs = gait_figures(gait.leg, gait.impact_state, gait.theta)
    captions = {
        "joints": "Baseline: hip and knee over one stride (grey: stance).",
        "foot_path": "Baseline: the foot relative to the hip, touchdown and toe-off marked.",
        "grf": "Baseline: ground and actuation forces / BW.",
        "actuation": "Baseline: the two pulses during the stance.",
    }
    for name, fig in figs.items():
        doc.figure(fig, f"baseline_{name}", captions[name])
    doc.add(
        "### Stride feedback\n\n"
        "`theta_k = theta* + K (s_k - s*)`, clipped to the bounds, with K from discrete LQR on the linearised "
        f"stride map. Max abs deviation of the impact state from the gait after {N_STRIDES} strides:\n\n"
        + feedback_table(gait)
    )
    add_codesign(doc, gait)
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
        ("peak GRF / BW", "peak_grf_bw", ".1f"),
        ("friction demand", "peak_friction", ".2f"),
    ):
        rows.append(f"| {label} | {baseline.metrics[key]:{fmt}} | {co.metrics[key]:{fmt}} |")
    rows.append(f"| max abs multiplier | {baseline.max_multiplier:.3f} | {co.max_multiplier:.3f} |")
    doc.add(
        "### Co-designed springs and dampers\n\n"
        f"The same search with {', '.join(f'`{n}`' for n in co.options.free_passive)} as unknowns too "
        f"(`sebic optimise --codesign ...`, shipped as `sebic/data/codesign.json`; re-simulated residual "
        f"{np.max(np.abs(r.impact_state - co.impact_state)):.1e}). It starts from the same guess as the "
        "baseline, at the same speed; friction demand is not constrained by this search.\n\n" + "\n".join(rows)
    )
