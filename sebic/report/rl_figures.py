"""Training curves of the three-phase TD3 (the paper's Fig. 6), cold start against warm start.

A *training log* is the dict a run directory's ``training.json`` holds
(:meth:`sebic.rl.checkpoints.RunDirectory.finish`): ``phases`` (each a
:meth:`~sebic.rl.training.PhaseResult.to_dict`: ``phase``, ``weights``, ``strides``, ``plateau``,
``episodes``, ``checkpoints``, ``evaluations``, ``seconds``), ``warm_start`` (its report, or ``None``
for a cold start), ``parameters``, ``seconds``, ``sim_seconds``, ``sim_share`` and ``config``.

Strides. An episode's ``end`` is the agent's stride count when it ended (SB3's ``num_timesteps``,
one env step of one sub-env; a cold start's random warm-up strides are among them). A warm start's
demonstration strides (the baseline's LQR with noise) come before stride 0 and are not counted in
``end``; :func:`strides_to_reach` reports them separately, and its ``total`` adds them.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

#: Names of the shipped training logs (``sebic/data/training_{name}.json``) and how figures label them.
LOG_NAMES: dict[str, str] = {"warm": "warm start", "cold": "cold start"}
#: Colours of the runs in every figure.
COLOURS: dict[str, str] = {"warm": "C0", "cold": "C3"}
#: Per-stride maximum of the phase-1 reward ``w_s R_s + w_f R_f = 2 + 1``.
PHASE1_MAX_PER_STRIDE = 3.0
#: Episodes in the moving averages of the figures and of :func:`strides_to_reach`.
DEFAULT_WINDOW = 50


# ---- loading ----------------------------------------------------------------------------------------


def read_training_log(path: str | Path) -> dict[str, Any]:
    """The training log (``training.json``) at ``path``; ``ValueError`` if it lacks ``phases``."""
    data = json.loads(Path(path).read_text())
    if not isinstance(data, dict) or not isinstance(data.get("phases"), list):
        raise ValueError(f"{path} is not a training log (no 'phases' list)")
    return data


def load_training_logs(names: Sequence[str] = tuple(LOG_NAMES)) -> dict[str, dict[str, Any]]:
    """The shipped training logs ``sebic/data/training_{name}.json`` that exist, by name (``warm``, ``cold``).

    A missing file is left out (the report says so); an unreadable one raises ``ValueError``.
    """
    out: dict[str, dict[str, Any]] = {}
    data = resources.files("sebic") / "data"
    for name in names:
        entry = data / f"training_{name}.json"
        if not entry.is_file():
            continue
        with resources.as_file(entry) as path:
            out[name] = read_training_log(path)
    return out


# ---- log arithmetic ---------------------------------------------------------------------------------


def episode_length(log: Mapping[str, Any]) -> int:
    """The env's episode cap (strides) from the log's config (``config.env.max_strides``)."""
    return int(log["config"]["env"]["max_strides"])


def demonstration_strides(log: Mapping[str, Any]) -> int:
    """Strides of the warm start's demonstrations (0 for a cold start)."""
    warm = log.get("warm_start")
    if not warm:
        return 0
    return int(warm.get("demonstrations", {}).get("strides", 0))


def phase_log(log: Mapping[str, Any], phase: int) -> dict[str, Any] | None:
    """The log of ``phase`` (1, 2, 3), or None if the run did not train it."""
    for p in log["phases"]:
        if int(p["phase"]) == phase:
            return p
    return None


def phase_bounds(log: Mapping[str, Any]) -> list[tuple[int, int, int]]:
    """``(phase, first stride, last stride)`` of each trained phase, in agent strides."""
    out, start = [], 0
    for p in log["phases"]:
        out.append((int(p["phase"]), start, start + int(p["strides"])))
        start += int(p["strides"])
    return out


def moving_average(values: Sequence[float] | np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over the last ``window`` values (fewer at the start): shape of ``values`` (n,)."""
    if isinstance(window, bool) or not isinstance(window, int) or window < 1:
        raise ValueError(f"window must be a positive integer, got {window!r}")
    x = np.asarray(values, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"values must be 1-D, got shape {x.shape}")
    c = np.concatenate([[0.0], np.cumsum(x)])
    idx = np.arange(1, len(x) + 1)
    lo = np.maximum(idx - window, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def _finite_range(x: np.ndarray) -> list[float]:
    f = x[np.isfinite(x)]
    return [float(f.min()), float(f.max())] if len(f) else []


def episode_series(log: Mapping[str, Any], key: str, *, per_stride: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(end strides (n,), values (n,))`` of every episode of every phase, in order.

    ``key`` is ``return`` or a term (``R_s``, ``R_f``, ``R_v``, ``R_e``: sums over the episode);
    ``per_stride`` divides by the episode's length (mean per stride).
    """
    eps = [ep for p in log["phases"] for ep in p["episodes"]]
    ends = np.array([float(ep["end"]) for ep in eps])
    vals = np.array([float(ep[key]) for ep in eps])
    if per_stride and len(eps):
        vals = vals / np.maximum(np.array([float(ep["length"]) for ep in eps]), 1.0)
    return ends, vals


@dataclass(frozen=True)
class StridesToReach:
    """When the moving mean of phase-1 episode returns first reached ``threshold``.

    ``agent_strides``: the agent's stride count at the end of the episode that completed the first
    full ``window`` of episodes whose mean return is at least ``threshold`` (None: never in phase 1);
    ``demo_strides``: the warm start's demonstration strides before it (0 for a cold start);
    ``max_return``: the largest possible phase-1 episode return (3 x episode length);
    ``reached``: the moving mean there (nan if never).
    """

    threshold: float
    window: int
    agent_strides: int | None
    demo_strides: int
    max_return: float
    reached: float = math.nan

    @property
    def total(self) -> int | None:
        """Agent plus demonstration strides, or None if never reached."""
        return None if self.agent_strides is None else self.agent_strides + self.demo_strides


def strides_to_reach(
    log: Mapping[str, Any], threshold: float | None = None, window: int = DEFAULT_WINDOW, *, fraction: float = 0.9
) -> StridesToReach:
    """Strides until the mean return of ``window`` consecutive phase-1 episodes first reaches ``threshold``.

    ``threshold`` defaults to ``fraction`` (0.9) of the maximum phase-1 episode return (3 x episode
    length: ``R_s = 2`` and ``R_f = 1`` on every stride). Only full windows count. See
    :class:`StridesToReach` for what is returned.
    """
    if isinstance(window, bool) or not isinstance(window, int) or window < 1:
        raise ValueError(f"window must be a positive integer, got {window!r}")
    max_return = PHASE1_MAX_PER_STRIDE * episode_length(log)
    thr = fraction * max_return if threshold is None else float(threshold)
    demos = demonstration_strides(log)
    p1 = phase_log(log, 1)
    episodes = p1["episodes"] if p1 is not None else []
    returns = np.array([float(ep["return"]) for ep in episodes])
    if len(returns) >= window:
        means = np.convolve(returns, np.ones(window) / window, mode="valid")  # means[j]: episodes j .. j+window-1
        hits = np.flatnonzero(means >= thr - 1e-12 * max(1.0, abs(thr)))
        if len(hits):
            j = int(hits[0])
            return StridesToReach(thr, window, int(episodes[j + window - 1]["end"]), demos, max_return, float(means[j]))
    return StridesToReach(thr, window, None, demos, max_return)


# ---- figures ----------------------------------------------------------------------------------------


def _label(name: str) -> str:
    return LOG_NAMES.get(name, name)


def _colour(name: str, i: int) -> str:
    return COLOURS.get(name, f"C{i + 1}")


def _mark_phases(ax: Axes, logs: Mapping[str, Mapping[str, Any]], *, text: bool) -> None:
    """Dashed vertical lines at each run's phase changes (its colour); phase numbers on top if ``text``."""
    for i, (name, log) in enumerate(logs.items()):
        bounds = phase_bounds(log)
        for phase, start, stop in bounds:
            if start > 0:
                ax.axvline(start, color=_colour(name, i), ls="--", lw=0.9, alpha=0.8)
            if text and i == 0:
                ax.text(
                    0.5 * (start + stop),
                    1.0,
                    f"phase {phase}",
                    transform=ax.get_xaxis_transform(),
                    ha="center",
                    va="bottom",
                    fontsize=8,
                )


def training_curves_figure(logs: Mapping[str, Mapping[str, Any]], window: int = DEFAULT_WINDOW) -> Figure:
    """Fig. 6 analogue: episode return, R_v and R_e per stride (moving means over ``window`` episodes of
    the same phase) against agent strides, every run of ``logs`` (name -> log) on the same axes, phase
    changes dashed."""
    if not logs:
        raise ValueError("training_curves_figure: no training logs")
    fig = Figure(figsize=(9, 8), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    rows = (("return", False, "episode return"), ("R_v", True, "$R_v$ per stride"), ("R_e", True, "$R_e$ per stride"))
    limits: list[list[float]] = [[], [], []]
    for i, (name, log) in enumerate(logs.items()):
        for r, (ax, (key, per_stride, _)) in enumerate(zip(axes, rows, strict=True)):
            labelled = False  # the run's first phase with episodes carries its label (a skipped phase 1 has none)
            for p in log["phases"]:
                ends, vals = episode_series({"phases": [p]}, key, per_stride=per_stride)
                if not len(ends):
                    continue
                mean = moving_average(vals, window)  # restarted at every phase change
                ax.plot(ends, vals, ".", ms=1.5, color=_colour(name, i), alpha=0.25)
                ax.plot(ends, mean, color=_colour(name, i), lw=1.4, label=None if labelled else _label(name))
                labelled = True
                limits[r] += [float(np.percentile(vals, 1)), float(np.percentile(vals, 99)), *_finite_range(mean)]
    for k, (ax, (_, _, ylabel)) in enumerate(zip(axes, rows, strict=True)):
        if limits[k]:  # outlying episodes (a fall, a far-off start) would squash the curves: clip to 1-99 %
            lo, hi = min(limits[k]), max(limits[k])
            pad = 0.05 * (hi - lo) if hi > lo else 0.5
            ax.set_ylim(lo - pad, hi + pad)
        _mark_phases(ax, logs, text=k == 0)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="lower right")
    axes[-1].set_xlabel("agent strides")
    fig.suptitle(f"Training: episode return and reward terms (dots: episodes; lines: mean of {window} episodes)")
    return fig


def evaluations_figure(logs: Mapping[str, Mapping[str, Any]], v_ref: float = 1.5) -> Figure:
    """The periodic evaluations of the deterministic policy: mean return per stride (under the phase's
    weights) and mean velocity (m/s) against agent strides, every run of ``logs`` on the same axes."""
    if not logs:
        raise ValueError("evaluations_figure: no training logs")
    fig = Figure(figsize=(9, 5.5), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for i, (name, log) in enumerate(logs.items()):
        evs = [ev for p in log["phases"] for ev in p.get("evaluations", [])]
        if not evs:
            continue
        end = np.array([float(ev["end"]) for ev in evs])
        ret = np.array([np.nan if ev.get("mean_return") is None else float(ev["mean_return"]) for ev in evs])
        vel = np.array([np.nan if ev.get("mean_velocity") is None else float(ev["mean_velocity"]) for ev in evs])
        for ax, y in ((axes[0], ret), (axes[1], vel)):
            ax.plot(end, y, "o-", ms=3.5, color=_colour(name, i), label=_label(name))
    axes[1].axhline(v_ref, color="0.3", lw=0.9, ls=":", label="$v_{ref}$")
    for k, ax in enumerate(axes):
        _mark_phases(ax, logs, text=k == 0)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="best")
    axes[0].set_ylabel("mean return per stride")
    axes[1].set_ylabel("mean velocity [m/s]")
    axes[1].set_xlabel("agent strides")
    fig.suptitle("Periodic evaluations of the deterministic policy (from the fixed point, no noise)")
    return fig
