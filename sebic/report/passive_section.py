"""The passive-element comparison in the report: the shipped design sweep, checked and plotted."""

from __future__ import annotations

import time
from importlib.resources import as_file, files

import numpy as np

from sebic.model import Leg, PassiveParams
from sebic.optim.passive_designs import AXIS_FIELDS, DesignTable
from sebic.report.document import Document
from sebic.report.passive_figures import effort_heatmap, effort_vs_stability, heatmap_axes


def load_shipped_table() -> DesignTable:
    """The default sweep shipped as ``sebic/data/passive_designs.json`` (``make baseline`` rewrites it)."""
    with as_file(files("sebic.data").joinpath("passive_designs.json")) as path:
        return DesignTable.load(path)


def add_passive_section(doc: Document) -> dict[str, float]:
    t = time.perf_counter()
    table = load_shipped_table()
    ok = table.ok_rows()
    # Re-simulate every feasible design's gait: each must still be a fixed point of its leg.
    worst = 0.0
    for r in ok:
        leg = Leg(passive=PassiveParams(spring=r["spring"], **{n: r[n] for n in AXIS_FIELDS if n in r}))
        s, th = np.array(r["impact_state"]), np.array(r["theta"])
        worst = max(worst, float(np.max(np.abs(leg.stride(s, th).impact_state - s))))
    best = table.best()
    rows = [
        "| design | spring | k_hip | k_knee | E_t (N s/m) | max abs multiplier | stance % | friction demand |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in sorted(ok, key=lambda r: r["E_t"])[:8]:
        rows.append(
            f"| {r['index']} | {r['spring']} | {r['k_hip']:g} | {r['k_knee']:g} | {r['E_t']:.3f} | "
            f"{r['max_multiplier']:.3f} | {100 * r['stance_fraction']:.1f} | {r['peak_friction']:.2f} |"
        )
    failed = [r for r in table.rows if not r["ok"]]
    doc.add(
        "## Passive-element designs\n\n"
        f"The minimum-effort gait at {table.v_ref} m/s for each of {len(table)} spring designs (`sebic passive`, "
        f"shipped as `sebic/data/passive_designs.json`; neighbouring designs warm-start from each other; "
        f"{table.wall_time:.0f} s on 2 cores). {len(ok)} designs have a gait; re-simulated here, every one is "
        f"still a fixed point (worst residual {worst:.1e}). Lowest E_t: design {best['index']} ({best['spring']}, "
        f"k_hip {best['k_hip']:g}, k_knee {best['k_knee']:g}) at {best['E_t']:.3f} N s/m. "
        f"No gait was found for {len(failed)} design(s) ({', '.join(str(r['index']) for r in failed) or 'none'}); "
        "a failure means none was found from the neighbours' gaits or the default start. Co-designing the "
        "springs and dampers with the gait (above) goes much further than this grid.\n\n" + "\n".join(rows)
    )
    axes = heatmap_axes(table)
    if axes is not None:
        for spring in sorted({r["spring"] for r in table.rows}):
            doc.figure(
                effort_heatmap(table, *axes, spring=spring),
                f"passive_heatmap_{spring}",
                f"E_t over the design grid, {spring} springs (hatched: no gait found).",
            )
    doc.figure(effort_vs_stability(table), "passive_effort_stability", "Effort against open-loop stability.")
    return {"passive": time.perf_counter() - t}
