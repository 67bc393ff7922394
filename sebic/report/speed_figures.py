"""The speed-family figure: each profile's optimal gait against speed."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

from sebic.optim.speed_family import SpeedFamily

#: Panels: (column, ground-only or force-bearing column drawn dashed beside it or None, axis label).
PANELS: tuple[tuple[str, str | None, str], ...] = (
    ("effort", None, "E_t [N s/m]"),
    ("cost_of_transport", None, "cost of transport [-]"),
    ("stance_fraction", "bearing_fraction", "stance fraction [-]\n(dashed: force-bearing)"),
    ("peak_friction", "ground_friction", "friction demand [-]\ncontact (dashed: ground)"),
    ("peak_grf_bw", "peak_ground_bw", "peak vertical force [BW]\ncontact (dashed: ground)"),
    ("max_multiplier", None, "max |Floquet multiplier|"),
)


def _values(rows: tuple[dict, ...], col: str) -> np.ndarray:
    """The column over the rows, NaN where failed or where the column is absent (older files)."""
    return np.array([r.get(col, np.nan) if r["ok"] else np.nan for r in rows], dtype=float)


def speed_family_figure(families: Mapping[str, SpeedFamily]) -> Figure:
    """Six panels (:data:`PANELS`) against speed (m/s), one line per family (label: its key; the ground-only
    and force-bearing columns dashed in the same colour, where the family has them); failed speeds are
    left out of the lines and marked with a cross on the speed axis of the first panel."""
    fig = Figure(figsize=(11, 6.5))
    axes = fig.subplots(2, 3, sharex=True).ravel()
    for i, (label, fam) in enumerate(families.items()):
        ok = np.array([bool(r["ok"]) for r in fam.rows])
        v = fam.column("v_ref").astype(float)
        for ax, (col, second, _) in zip(axes, PANELS, strict=True):
            ax.plot(v[ok], _values(fam.rows, col)[ok], marker="o", ms=3, color=f"C{i}", label=label)
            if second is not None and np.isfinite(_values(fam.rows, second)[ok]).any():
                ax.plot(v[ok], _values(fam.rows, second)[ok], ls="--", lw=1, color=f"C{i}")
        if np.any(~ok):
            axes[0].plot(v[~ok], np.zeros(int(np.sum(~ok))), "x", color="C3", label=f"{label}: no gait")
    for ax, (col, _, name) in zip(axes, PANELS, strict=True):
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
