"""Figures of one simulated trajectory: a frame strip, states, ground forces, and a GIF animation.

Every function builds its own :class:`matplotlib.figure.Figure` on the Agg canvas (no pyplot, no
global backend switch, never ``show``) and returns it; the caller saves it with ``fig.savefig``.
Kinematics come from :class:`sebic.model.Leg` (``knee_position``/``foot_position``); trajectories
are :class:`sebic.model.Trajectory` (any time origin, world coordinates).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from sebic.model import Leg, Trajectory

THIGH_COLOR = "tab:blue"
SHANK_COLOR = "tab:orange"
CONTACT_COLOR = "tab:red"
SHADE = {"color": "0.85", "alpha": 0.6, "lw": 0}


def _figure(**kwargs: object) -> Figure:
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def contact_intervals(t: np.ndarray, contact: np.ndarray) -> list[tuple[float, float]]:
    """``(start, end)`` times (s) of each run of contact; a sample's flag holds until the next sample."""
    c = np.asarray(contact, dtype=bool)
    if c.size == 0:
        return []
    edges = np.diff(c.astype(int))
    starts = list(np.flatnonzero(edges == 1) + 1)
    ends = list(np.flatnonzero(edges == -1) + 1)
    if c[0]:
        starts.insert(0, 0)
    if c[-1]:
        ends.append(len(c) - 1)
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends, strict=True)]


def _shade_contact(ax, traj: Trajectory, label: bool = False) -> None:
    for i, (a, b) in enumerate(contact_intervals(traj.t, traj.contact)):
        ax.axvspan(a, b, label="contact" if (label and i == 0) else None, **SHADE)


def state_at(traj: Trajectory, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Full states (m, 8), linearly interpolated, and contact flags (m,) (held) at ``times`` (s)."""
    times = np.atleast_1d(np.asarray(times, dtype=float))
    x = np.column_stack([np.interp(times, traj.t, traj.x[:, j]) for j in range(traj.x.shape[1])])
    idx = np.clip(np.searchsorted(traj.t, times, side="right") - 1, 0, len(traj.t) - 1)
    return x, np.asarray(traj.contact)[idx]


def leg_points(leg: Leg, q: np.ndarray) -> np.ndarray:
    """``[hip, knee, foot]`` points (3, 2) in m of the configuration ``q`` (4,)."""
    q = np.asarray(q, dtype=float)[:4]
    return np.vstack([q[2:4], leg.knee_position(q), leg.foot_position(q)])


def _draw_leg(ax, pts: np.ndarray, contact: bool) -> None:
    (hip, knee, foot) = pts
    ax.plot([hip[0], knee[0]], [hip[1], knee[1]], color=THIGH_COLOR, lw=3, solid_capstyle="round", label="thigh")
    ax.plot([knee[0], foot[0]], [knee[1], foot[1]], color=SHANK_COLOR, lw=3, solid_capstyle="round", label="shank")
    ax.plot([hip[0]], [hip[1]], "o", color="k", ms=7, label="hip")
    ax.plot([foot[0]], [foot[1]], "o", ms=6, mec=CONTACT_COLOR, mfc=CONTACT_COLOR if contact else "white", label="foot")


def frame_strip(leg: Leg, traj: Trajectory, n_frames: int = 12) -> Figure:
    """Stick figures at ``n_frames`` evenly spaced times from ``traj.t[0]`` to ``traj.t[-1]``.

    One panel per frame, side by side, each in world coordinates (m, equal aspect, centred on the
    hip) with the ground line; the foot is filled red while in contact, hollow in flight. Artists
    are labelled ``thigh``, ``shank``, ``hip``, ``foot`` and ``ground``.
    """
    if n_frames < 1:
        raise ValueError(f"frame_strip: n_frames must be positive, got {n_frames}")
    times = np.linspace(traj.t[0], traj.t[-1], n_frames)
    states, contact = state_at(traj, times)
    pts = [leg_points(leg, s) for s in states]
    reach = leg.leg.l1 + leg.leg.l2
    top = max(0.0, max(p[:, 1].max() for p in pts)) + 0.1
    bottom = min(0.0, min(p[:, 1].min() for p in pts)) - 0.1
    half = 0.6 * reach
    panel = 1.25  # inches per frame
    height = panel * (top - bottom) / (2 * half) + 1.2  # equal aspect, plus titles and labels
    fig = _figure(figsize=(max(3.0, panel * n_frames), height), layout="constrained")
    axes = fig.subplots(1, n_frames, sharey=True, squeeze=False)[0]
    for ax, t, p, c in zip(axes, times, pts, contact, strict=True):
        ax.axhline(0.0, color="0.3", lw=1, label="ground")
        ax.axhspan(bottom, 0.0, color="0.9", lw=0)
        _draw_leg(ax, p, bool(c))
        centre = p[0, 0]
        ax.set_xlim(centre - half, centre + half)
        ax.set_ylim(bottom, top)
        ax.set_aspect("equal", adjustable="box")
        ax.xaxis.set_major_locator(MaxNLocator(2))
        ax.tick_params(labelsize=7)
        ax.set_title(f"t = {t:.3f} s", fontsize=8, color=CONTACT_COLOR if c else "k")
        ax.set_xlabel("x [m]", fontsize=7)
    axes[0].set_ylabel("y [m]")
    fig.suptitle("Leg frames (world coordinates; filled red foot / red title: foot in contact)", fontsize=9)
    return fig


def states_figure(traj: Trajectory) -> Figure:
    """Joint angles (rad), joint rates (rad/s), hip height (m) and forward speed (m/s) vs time, contact shaded."""
    fig = _figure(figsize=(8, 8), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    t, x = traj.t, traj.x
    rows = (
        ("angle [rad]", ((0, r"$\theta_{hip}$ (thigh, absolute)"), (1, r"$\theta_{knee}$ (relative)"))),
        ("rate [rad/s]", ((4, r"$\omega_{hip}$"), (5, r"$\omega_{knee}$"))),
        ("hip height y [m]", ((3, "y (hip)"),)),
        ("forward speed [m/s]", ((6, r"$v_x$ (hip)"),)),
    )
    for i, (ax, (ylabel, series)) in enumerate(zip(axes, rows, strict=True)):
        _shade_contact(ax, traj, label=i == 0)
        for j, label in series:
            ax.plot(t, x[:, j], label=label)
        ax.set_ylabel(ylabel)
        ax.legend(loc="best", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title("Leg states (grey: foot in contact)")
    return fig


def grf_figure(traj: Trajectory, body_weight: float) -> Figure:
    """Ground force ``F_pg`` and actuation ``F_ag`` (x and y), divided by ``body_weight`` (N), vs time."""
    if not body_weight > 0:
        raise ValueError(f"grf_figure: body_weight must be positive, got {body_weight!r}")
    fig = _figure(figsize=(8, 5.5), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    t = traj.t
    rows = (
        (axes[0], traj.ground, ("$F_x$ (ground)", "$F_y$ (ground)"), "ground force / BW"),
        (axes[1], traj.actuation, ("$F_{ag,x}$ (actuation)", "$F_{ag,y}$ (actuation)"), "actuation force / BW"),
    )
    for i, (ax, force, labels, ylabel) in enumerate(rows):
        _shade_contact(ax, traj, label=i == 0)
        for j, label in enumerate(labels):
            ax.plot(t, force[:, j] / body_weight, label=label)
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.set_ylabel(ylabel)
        ax.legend(loc="best", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"Forces at the foot, in body weights (BW = {body_weight:.1f} N; grey: contact)")
    return fig


def animation(leg: Leg, traj: Trajectory, path: str | Path, fps: int = 30) -> Figure:
    """Write a GIF of the leg (world coordinates, the view follows the hip) to ``path``; returns the figure.

    The trajectory is resampled to ``fps`` frames per second of simulated time first.
    """
    if fps <= 0:
        raise ValueError(f"animation: fps must be positive, got {fps!r}")
    frames = traj.resample(1.0 / fps)
    pts = np.array([leg_points(leg, s) for s in frames.x])  # (n, 3, 2)
    reach = leg.leg.l1 + leg.leg.l2
    half = 0.8 * reach
    top = max(0.0, pts[:, :, 1].max()) + 0.1
    bottom = min(0.0, pts[:, :, 1].min()) - 0.1
    fig = _figure(figsize=(5, 4))  # a fixed layout: constrained layout per frame is slow
    ax = fig.subplots()
    fig.subplots_adjust(left=0.14, right=0.97, bottom=0.13, top=0.92)
    lo, hi = pts[:, :, 0].min() - 2 * half, pts[:, :, 0].max() + 2 * half
    ax.axhspan(bottom, 0.0, color="0.9", lw=0)
    ax.axhline(0.0, color="0.3", lw=1, label="ground")
    marks = np.arange(np.floor(lo * 10) / 10, hi, 0.1)  # ground marks every 10 cm show the motion
    ax.vlines(marks, -0.05, 0.0, color="0.45", lw=1)
    (thigh,) = ax.plot([], [], color=THIGH_COLOR, lw=3, solid_capstyle="round", label="thigh")
    (shank,) = ax.plot([], [], color=SHANK_COLOR, lw=3, solid_capstyle="round", label="shank")
    (hip,) = ax.plot([], [], "o", color="k", ms=7, label="hip")
    (foot,) = ax.plot([], [], "o", ms=6, mec=CONTACT_COLOR, label="foot")
    ax.set_ylim(bottom, top)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    title = ax.set_title("")

    def update(i: int) -> tuple:
        (h, k, f) = pts[i]
        thigh.set_data([h[0], k[0]], [h[1], k[1]])
        shank.set_data([k[0], f[0]], [k[1], f[1]])
        hip.set_data([h[0]], [h[1]])
        foot.set_data([f[0]], [f[1]])
        foot.set_markerfacecolor(CONTACT_COLOR if frames.contact[i] else "white")
        ax.set_xlim(h[0] - half, h[0] + half)
        title.set_text(f"t = {frames.t[i]:.3f} s" + ("  (contact)" if frames.contact[i] else ""))
        return thigh, shank, hip, foot, title

    anim = FuncAnimation(fig, update, frames=len(frames.t), blit=False)
    anim.save(str(path), writer=PillowWriter(fps=fps), dpi=80)
    return fig
