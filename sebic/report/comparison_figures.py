"""The gaits of several stride controllers side by side (the paper's Fig. 7): limit cycles, the foot's
path, joint angles and ground forces over a normalised gait cycle, and a table of gait metrics.

Every figure takes ``runs``: controller name -> its strides with trajectories
(:meth:`sebic.control.evaluation.PolicyEvaluation.trajectories`; the paper uses 21). Each stride runs
from a touchdown to the next; its gait cycle is ``100 (t - t_touchdown) / stride_time`` %, stance
first. One column per controller, shared axis limits.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from sebic.control.evaluation import PolicyEvaluation
from sebic.model import StrideResult

#: Points of the normalised gait cycle (0 to 100 % in steps of 0.1 %: fine enough for the ground force's
#: few-millisecond peaks in strides of about 0.4 s).
CYCLE_POINTS = 1001


def cycle_mean_std(
    times: Sequence[np.ndarray], values: Sequence[np.ndarray], n_points: int = CYCLE_POINTS
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and standard deviation of signals over a normalised cycle.

    ``times[i]`` (n_i,) non-decreasing sample times of cycle ``i`` (its first and last samples are
    the cycle's start and end; repeated times, as at events, are fine); ``values[i]`` (n_i,) or
    (n_i, k). Each cycle is mapped to ``phase = 100 (t - t[0]) / (t[-1] - t[0])`` % and interpolated
    linearly onto ``n_points`` equally spaced phases. Returns ``(phase (n_points,) %, mean, std)``,
    mean and std of shape (n_points,) or (n_points, k) (population std over the cycles).
    """
    if len(times) != len(values) or not len(times):
        raise ValueError(f"need the same positive number of time and value arrays, got {len(times)} and {len(values)}")
    if isinstance(n_points, bool) or not isinstance(n_points, int) or n_points < 2:
        raise ValueError(f"n_points must be an integer >= 2, got {n_points!r}")
    grid = np.linspace(0.0, 100.0, n_points)
    samples = []
    for t, y in zip(times, values, strict=True):
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
        if t.ndim != 1 or len(t) < 2 or y.shape[0] != len(t):
            raise ValueError(f"each cycle needs >= 2 samples and values of matching length, got {t.shape}, {y.shape}")
        span = t[-1] - t[0]
        if not span > 0 or np.any(np.diff(t) < 0):
            raise ValueError("each cycle's times must be non-decreasing with a positive span")
        phase = 100.0 * (t - t[0]) / span
        y2 = y.reshape(len(t), -1)
        samples.append(np.column_stack([np.interp(grid, phase, y2[:, j]) for j in range(y2.shape[1])]))
    stack = np.stack(samples)  # (cycles, n_points, k)
    mean, std = stack.mean(axis=0), stack.std(axis=0)
    if np.asarray(values[0]).ndim == 1:
        return grid, mean[:, 0], std[:, 0]
    return grid, mean, std


def _check_runs(runs: Mapping[str, Sequence[StrideResult]]) -> None:
    if not runs:
        raise ValueError("no runs to compare")
    for name, strides in runs.items():
        if not strides or any(s.trajectory is None for s in strides):
            raise ValueError(f"run {name!r} needs at least one stride, each with a trajectory")


def _toe_off(stride: StrideResult) -> int:
    """Index of the trajectory sample at lift-off (``stance_time`` after touchdown)."""
    tr = stride.trajectory
    assert tr is not None
    return int(np.argmin(np.abs(tr.t - tr.t[0] - stride.stance_time)))


def _columns(n: int, rows: int, height: float, *, share: bool = True, width: float = 4.2) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=(width * n + 0.8, height), layout="constrained")
    kw = {"sharex": "row", "sharey": "row"} if share else {}
    axes = np.asarray(fig.subplots(rows, n, squeeze=False, **kw))
    return fig, axes


def limit_cycle_figure(runs: Mapping[str, Sequence[StrideResult]]) -> Figure:
    """Hip (top) and knee (bottom) angle (rad) against angular velocity (rad/s), every stride; touchdowns marked."""
    _check_runs(runs)
    fig, axes = _columns(len(runs), 2, 7.0)
    for c, (name, strides) in enumerate(runs.items()):
        for r, (idx, joint) in enumerate(((0, "hip"), (1, "knee"))):
            ax = axes[r, c]
            for k, s in enumerate(strides):
                x = s.trajectory.x
                ax.plot(x[:, idx], x[:, idx + 4], color=f"C{r}", lw=0.8, alpha=0.6)
                ax.plot(x[0, idx], x[0, idx + 4], "v", color="C3", ms=5, label="touchdown" if k == 0 else None)
            ax.set_xlabel(rf"$\theta_{{{joint}}}$ [rad]")
            ax.set_ylabel(rf"$\omega_{{{joint}}}$ [rad/s]")
            ax.set_title(f"{name}: {joint} limit cycle", fontsize=10)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"Limit cycles over {max(len(s) for s in runs.values())} strides")
    return fig


def foot_path_figure(runs: Mapping[str, Sequence[StrideResult]]) -> Figure:
    """The foot relative to the hip (m), every stride, touchdown and toe-off marked."""
    _check_runs(runs)
    fig, axes = _columns(len(runs), 1, 4.6, share=False, width=3.4)  # equal aspect: same limits set below instead
    every = np.concatenate([s.trajectory.foot - s.trajectory.x[:, 2:4] for r in runs.values() for s in r])
    lo, hi = every.min(axis=0), every.max(axis=0)
    pad = 0.05 * float(np.max(hi - lo)) + 1e-3
    lo, hi = np.minimum(lo, 0.0) - pad, np.maximum(hi, 0.0) + pad
    for c, (name, strides) in enumerate(runs.items()):
        ax = axes[0, c]
        for k, s in enumerate(strides):
            tr = s.trajectory
            rel = tr.foot - tr.x[:, 2:4]
            ax.plot(rel[:, 0], rel[:, 1], color="C0", lw=0.8, alpha=0.6)
            first = k == 0
            ax.plot(*rel[0], "v", color="C3", ms=7, label="touchdown" if first else None)
            ax.plot(*rel[_toe_off(s)], "^", color="C2", ms=7, label="toe-off" if first else None)
        ax.plot(0, 0, "ko", label="hip")
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("foot x - hip x [m]")
        ax.set_ylabel("foot y - hip y [m]")
        ax.set_title(f"{name}: foot path relative to the hip", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    return fig


def _stance_line(ax, strides: Sequence[StrideResult]) -> None:
    frac = 100.0 * float(np.mean([s.stance_fraction for s in strides]))
    ax.axvspan(0.0, frac, color="0.92", zorder=0)
    ax.axvline(frac, color="0.4", ls="--", lw=0.9, label=f"toe-off ({frac:.0f} %)")


def joint_cycle_figure(runs: Mapping[str, Sequence[StrideResult]]) -> Figure:
    """Hip (top) and knee (bottom) angle (rad), mean ± std over the strides, against the gait cycle (%);
    the stance (mean stance fraction) shaded."""
    _check_runs(runs)
    fig, axes = _columns(len(runs), 2, 6.5)
    for c, (name, strides) in enumerate(runs.items()):
        grid, mean, std = cycle_mean_std([s.trajectory.t for s in strides], [s.trajectory.x[:, :2] for s in strides])
        for r, joint in enumerate(("hip", "knee")):
            ax = axes[r, c]
            _stance_line(ax, strides)
            ax.fill_between(grid, mean[:, r] - std[:, r], mean[:, r] + std[:, r], color=f"C{r}", alpha=0.3)
            ax.plot(grid, mean[:, r], color=f"C{r}", label=f"mean ± std ({len(strides)} strides)")
            ax.set_xlabel("gait cycle [%]")
            ax.set_ylabel(rf"$\theta_{{{joint}}}$ [rad]")
            ax.set_title(f"{name}: {joint} angle over the gait cycle", fontsize=10)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="best")
    return fig


def foot_force(stride: StrideResult, pulse_on_contact: bool = True) -> np.ndarray:
    """Force on the foot from below (n, 2) N: the ground's ``F_pg`` plus, under an actuation whose
    pulses act at the contact (``ActuationParams.pulse_on_contact``, the paper's external one), the
    pulses ``F_ag``, a force from the ground.

    This is the force the simulator's ``peak_grf`` and friction demand are computed from; with the
    joint-torque actuation it is the ground force alone.
    """
    tr = stride.trajectory
    assert tr is not None
    return tr.ground + tr.actuation if pulse_on_contact else tr.ground


def grf_cycle_figure(
    runs: Mapping[str, Sequence[StrideResult]], body_weight: float, *, pulse_on_contact: bool = True
) -> Figure:
    """Ground reaction force ``F_x``, ``F_y`` / ``body_weight`` (N) (:func:`foot_force`), mean ± std over
    the strides, against the gait cycle (%); the stance shaded."""
    _check_runs(runs)
    if not body_weight > 0:
        raise ValueError(f"body_weight must be positive, got {body_weight!r}")
    fig, axes = _columns(len(runs), 1, 4.2)
    for c, (name, strides) in enumerate(runs.items()):
        ax = axes[0, c]
        _stance_line(ax, strides)
        grid, mean, std = cycle_mean_std(
            [s.trajectory.t for s in strides], [foot_force(s, pulse_on_contact) / body_weight for s in strides]
        )
        for j, label in enumerate(("$F_x$", "$F_y$")):
            ax.fill_between(grid, mean[:, j] - std[:, j], mean[:, j] + std[:, j], color=f"C{j}", alpha=0.3)
            ax.plot(grid, mean[:, j], color=f"C{j}", label=f"{label} mean ± std")
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.set_xlabel("gait cycle [%]")
        ax.set_ylabel("GRF / BW")
        ax.set_title(f"{name}: ground reaction force" + (" (ground + pulses)" if pulse_on_contact else ""), fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    return fig


def comparison_figures(
    runs: Mapping[str, Sequence[StrideResult]], body_weight: float, *, pulse_on_contact: bool = True
) -> dict[str, Figure]:
    """All four comparison figures by name: ``limit_cycles``, ``foot_path``, ``joint_cycle``, ``grf_cycle``
    (``pulse_on_contact``: the GRF includes the pulses, see :func:`foot_force`)."""
    return {
        "limit_cycles": limit_cycle_figure(runs),
        "foot_path": foot_path_figure(runs),
        "joint_cycle": joint_cycle_figure(runs),
        "grf_cycle": grf_cycle_figure(runs, body_weight, pulse_on_contact=pulse_on_contact),
    }


def _cell(v: float, fmt: str) -> str:
    return "n/a" if not np.isfinite(v) else f"{v:{fmt}}"


def comparison_table(evaluations: Mapping[str, PolicyEvaluation]) -> str:
    """Markdown: gait metrics and mean reward terms of each evaluation (one column per controller)."""
    if not evaluations:
        raise ValueError("no evaluations to compare")
    sums = {name: ev.summary() for name, ev in evaluations.items()}
    rows = (
        ("strides run", "strides", "d"),
        ("mean velocity [m/s]", "mean_velocity", ".4f"),
        ("stance fraction [%]", "stance_fraction", ".1f"),
        ("E_t [N s/m]", "effort", ".3f"),
        ("friction demand (max abs F_x / F_y)", "friction_demand", ".3f"),
        ("peak GRF [BW]", "peak_grf_bw", ".1f"),
        ("mean R_s", "mean_R_s", ".3f"),
        ("mean R_f", "mean_R_f", ".3f"),
        ("mean R_v", "mean_R_v", ".4f"),
        ("mean R_e", "mean_R_e", ".4f"),
        ("mean R_t (phase 3)", "mean_return", ".3f"),
    )
    lines = ["| | " + " | ".join(sums) + " |", "|---|" + "---|" * len(sums)]
    for label, key, fmt in rows:
        cells = []
        for s in sums.values():
            v = s[key]
            v = 100.0 * v if key == "stance_fraction" else v
            cells.append(str(v) if fmt == "d" else _cell(float(v), fmt))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
