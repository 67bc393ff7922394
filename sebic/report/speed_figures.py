"""The speed-family figure: each profile's optimal gait against speed."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

from sebic.optim.speed_family import SpeedFamily

#: Panels: (column, axis label).
PANELS: tuple[tuple[str, str], ...] = (
    ("effort", "E_t [N s/m]"),
    ("cost_of_transport", "cost of transport [-]"),
    ("stance_fraction", "stance fraction [-]"),
    ("peak_friction", "friction demand [-]"),
    ("peak_grf_bw", "peak vertical force [BW]"),
    ("max_multiplier", "max |Floquet multiplier|"),
)


def speed_family_figure(families: Mapping[str, SpeedFamily]) -> Figure:
    """Six panels (:data:`PANELS`) against speed (m/s), one line per family (label: its key); failed
    speeds are left out of the lines and marked with a cross on the speed axis of the first panel."""
    fig = Figure(figsize=(11, 6.5))
    axes = fig.subplots(2, 3, sharex=True).ravel()
    for label, fam in families.items():
        ok = np.array([bool(r["ok"]) for r in fam.rows])
        v = fam.column("v_ref").astype(float)
        for ax, (col, _) in zip(axes, PANELS, strict=True):
            y = np.array([r[col] if r["ok"] else np.nan for r in fam.rows], dtype=float)
            ax.plot(v[ok], y[ok], marker="o", ms=3, label=label)
        if np.any(~ok):
            axes[0].plot(v[~ok], np.zeros(int(np.sum(~ok))), "x", color="C3", label=f"{label}: no gait")
    for ax, (col, name) in zip(axes, PANELS, strict=True):
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
        if col == "max_multiplier":
            ax.axhline(1.0, color="0.5", lw=0.8, ls="--")
    for ax in axes[3:]:
        ax.set_xlabel("speed v_ref [m/s]")
    axes[0].legend(fontsize=8)
    fig.suptitle("Optimal gaits against speed (continuation from the baseline)")
    fig.tight_layout()
    return fig
