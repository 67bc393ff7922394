"""Figures of one gait: joint trajectories, the foot's path relative to the hip, forces, pulses."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from sebic.model import Leg
from sebic.model.results import StrideResult
from sebic.report.leg_figures import grf_figure


def _stance_spans(ax, t: np.ndarray, contact: np.ndarray) -> None:
    edges = np.flatnonzero(np.diff(contact.astype(int))) + 1
    bounds = np.concatenate([[0], edges, [len(t)]])
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        if contact[a]:
            ax.axvspan(t[a], t[min(b, len(t) - 1)], color="0.9", zorder=0)


def joint_figure(stride: StrideResult) -> Figure:
    """Hip and knee angles and rates over the stride; stance shaded."""
    tr = stride.trajectory
    fig = Figure(figsize=(8, 4.5))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, idx, label, unit in ((axes[0], (0, 1), "angle", "rad"), (axes[1], (4, 5), "rate", "rad/s")):
        _stance_spans(ax, tr.t, tr.contact)
        ax.plot(tr.t, tr.x[:, idx[0]], label=f"hip {label}")
        ax.plot(tr.t, tr.x[:, idx[1]], label=f"knee {label}")
        ax.set_ylabel(unit)
        ax.legend(loc="best", fontsize=8)
        ax.grid(alpha=0.3)
    axes[1].set_xlabel("t since touchdown [s]")
    axes[0].set_title("Joint trajectories over one stride (grey: stance)")
    return fig


def foot_path_figure(leg: Leg, stride: StrideResult) -> Figure:
    """The foot relative to the hip over the stride, touchdown and toe-off marked."""
    tr = stride.trajectory
    rel = tr.foot - tr.x[:, 2:4]
    fig = Figure(figsize=(5, 5))
    ax = fig.subplots()
    ax.plot(rel[:, 0], rel[:, 1], color="C0")
    ax.plot(*rel[0], "v", color="C3", ms=9, label="touchdown")
    lift = int(np.argmin(np.abs(tr.t - stride.stance_time)))
    ax.plot(*rel[lift], "^", color="C2", ms=9, label="toe-off")
    ax.plot(0, 0, "ko", label="hip")
    ax.set_aspect("equal")
    ax.set_xlabel("foot x - hip x [m]")
    ax.set_ylabel("foot y - hip y [m]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title("Foot path relative to the hip")
    return fig


def actuation_figure(stride: StrideResult, body_weight: float) -> Figure:
    """The two Gaussian pulses as applied (gated) during the stance, in body weights."""
    tr = stride.trajectory
    stance = tr.t <= stride.stance_time + 1e-12
    fig = Figure(figsize=(8, 3.5))
    ax = fig.subplots()
    ax.plot(tr.t[stance] * 1e3, tr.actuation[stance, 0] / body_weight, label="$F_{ag,x}$")
    ax.plot(tr.t[stance] * 1e3, tr.actuation[stance, 1] / body_weight, label="$F_{ag,y}$")
    ax.set_xlabel("t since touchdown [ms]")
    ax.set_ylabel("force / BW")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Actuation pulses during the stance")
    return fig


def gait_figures(leg: Leg, impact_state: np.ndarray, theta: np.ndarray) -> dict[str, Figure]:
    """All figures of the gait ``(impact_state, theta)`` of ``leg``, by name."""
    stride = leg.stride(impact_state, theta, trajectory=True)
    return {
        "joints": joint_figure(stride),
        "foot_path": foot_path_figure(leg, stride),
        "grf": grf_figure(stride.trajectory, leg.body_weight),
        "actuation": actuation_figure(stride, leg.body_weight),
    }
