"""Simulated runs of a stride controller, stride by stride, scored with the paper's rewards; the
warmup to the onset touchdown and the undisturbed reference runs."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sebic.analysis.robustness.protocol import PUSH_CLOCK, STEADY_DISTANCE, RobustnessProtocol
from sebic.control.controllers import StrideController
from sebic.control.rewards import PAPER_TERMS, reward_terms, total
from sebic.model import HipDisturbance, Leg, StrideResult
from sebic.model import validation as check

# ---- runs ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunSeries:
    """One simulated run, stride by stride: ``m`` strides (fewer than asked when one failed: it is the last).

    ``status`` (m,) labels; ``impact_states`` (m + 1, 6) the touchdown states, the start first;
    ``thetas`` (m, 6) the actions (physical units); ``stride_time`` (s), ``stride_length`` (m),
    ``mean_velocity`` (m/s), ``R_t`` (m,); ``terms`` (m, 4) the paper's reward
    terms :data:`~sebic.control.rewards.PAPER_TERMS`.
    """

    status: tuple[str, ...]
    impact_states: np.ndarray
    thetas: np.ndarray
    stride_time: np.ndarray
    stride_length: np.ndarray
    mean_velocity: np.ndarray
    terms: np.ndarray
    R_t: np.ndarray

    def __post_init__(self) -> None:
        m = len(self.status)
        shapes = {
            "impact_states": (m + 1, 6),
            "thetas": (m, 6),
            "stride_time": (m,),
            "stride_length": (m,),
            "mean_velocity": (m,),
            "terms": (m, 4),
            "R_t": (m,),
        }
        object.__setattr__(self, "status", tuple(str(s) for s in self.status))
        for name, shape in shapes.items():
            arr = np.array(getattr(self, name), dtype=float).reshape(shape)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return len(self.status)

    @property
    def failed_at(self) -> int | None:
        """Index of the first stride that did not end ok, or None."""
        bad = [i for i, s in enumerate(self.status) if s != "ok"]
        return bad[0] if bad else None

    def reward(self, name: str, n: int) -> np.ndarray:
        """Reward ``name`` (``R_t`` or a term) per stride, (n,): zero for the strides never taken."""
        values = self.R_t if name == "R_t" else self.terms[:, PAPER_TERMS.index(name)]
        out = np.zeros(n)
        out[: min(n, len(values))] = values[:n]
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "status": list(self.status),
            "impact_states": self.impact_states.tolist(),
            "thetas": self.thetas.tolist(),
            "stride_time": self.stride_time.tolist(),
            "stride_length": self.stride_length.tolist(),
            "mean_velocity": self.mean_velocity.tolist(),
            "terms": self.terms.tolist(),
            "R_t": self.R_t.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunSeries:
        m = len(data["status"])
        return cls(
            status=tuple(data["status"]),
            **{
                k: np.array(data[k], dtype=float).reshape(-1)
                if k not in ("impact_states", "thetas", "terms")
                else np.array(data[k], dtype=float).reshape(m + (k == "impact_states"), -1)
                for k in ("impact_states", "thetas", "stride_time", "stride_length", "mean_velocity", "terms", "R_t")
            },
        )


def _score(r: StrideResult, protocol: RobustnessProtocol) -> tuple[list[float], float]:
    """``([R_s, R_f, R_v, R_e], R_t)`` of one stride (module docstring, "Rewards")."""
    terms = reward_terms(r, STEADY_DISTANCE, protocol.v_ref)
    return [terms[t] for t in PAPER_TERMS], total(terms, protocol.weights)


def simulate_runs(
    leg: Leg,
    controller: StrideController,
    states: np.ndarray,
    clocks: np.ndarray,
    n: int,
    protocol: RobustnessProtocol,
    disturbance: HipDisturbance | None = None,
) -> list[RunSeries]:
    """``n`` strides from each row of ``states`` (k, 6), all rows in one batched ``Leg.strides`` call
    per stride, each row's clock (``t0``, s) starting at ``clocks`` (k,); a row stops after a stride
    that is not ok. ``controller.actions`` is called once per stride on the rows still running (a
    controller with ``knows_push``, an oracle, gets ``actions_under(states, clocks, disturbance)``; one
    with ``observes_strides`` gets ``actions_observed(states, last_states, last_actions)``, each row's
    last stride in this run, NaN before its first)."""
    s = check.batch("simulate_runs: states", states, 6).copy()
    k = s.shape[0]
    clock = np.array(np.broadcast_to(np.asarray(clocks, dtype=float), (k,)))
    if not np.all(np.isfinite(clock)):
        raise ValueError("simulate_runs: clocks must be finite")
    n = check.integer("simulate_runs", "n", n, 0)
    rec: list[dict[str, list]] = [
        {
            "status": [],
            "impact_states": [s[i].copy()],
            "thetas": [],
            "stride_time": [],
            "stride_length": [],
            "mean_velocity": [],
            "terms": [],
            "R_t": [],
        }
        for i in range(k)
    ]
    active = np.arange(k)
    last_s, last_th = np.full((k, 6), np.nan), np.full((k, 6), np.nan)  # each row's last stride, for observers
    for _ in range(n):
        if active.size == 0:
            break
        if getattr(controller, "knows_push", False):  # an oracle (PushAwareLookahead): told the push and the clock
            th = np.asarray(controller.actions_under(s[active].copy(), clock[active].copy(), disturbance), dtype=float)
        elif getattr(controller, "observes_strides", False):  # a PushObserver: its own last stride, not the push
            th = np.asarray(
                controller.actions_observed(s[active].copy(), last_s[active].copy(), last_th[active].copy()),
                dtype=float,
            )
        else:
            th = np.asarray(controller.actions(s[active].copy()), dtype=float)
        if th.shape != (active.size, 6) or not np.all(np.isfinite(th)):
            raise ValueError(
                f"controller {controller.name!r}: actions must return finite values of shape "
                f"({active.size}, 6), got shape {th.shape}"
            )
        results = leg.strides(s[active], th, disturbance=disturbance, t0=clock[active])
        keep = []
        for row, theta, r in zip(active, th, results, strict=True):
            terms, r_t = _score(r, protocol)
            out = rec[row]
            out["status"].append(r.status.label)
            out["impact_states"].append(r.impact_state.copy())
            out["thetas"].append(theta.copy())
            out["stride_time"].append(r.stride_time)
            out["stride_length"].append(r.stride_length)
            out["mean_velocity"].append(r.mean_velocity)
            out["terms"].append(terms)
            out["R_t"].append(r_t)
            if r.ok:
                last_s[row], last_th[row] = s[row], theta
                s[row] = r.impact_state
                clock[row] = clock[row] + r.stride_time
                keep.append(row)
        active = np.array(keep, dtype=int)
    return [
        RunSeries(
            status=tuple(r["status"]),
            impact_states=np.array(r["impact_states"]),
            thetas=np.array(r["thetas"]).reshape(-1, 6),
            stride_time=np.array(r["stride_time"]),
            stride_length=np.array(r["stride_length"]),
            mean_velocity=np.array(r["mean_velocity"]),
            terms=np.array(r["terms"]).reshape(-1, 4),
            R_t=np.array(r["R_t"]),
        )
        for r in rec
    ]


@dataclass(frozen=True)
class Start:
    """A controller's state at the onset touchdown after the warmup: ``state`` (6,), the warmup's
    duration ``warmup_time`` (s), ``stride_time`` (s) the last warmup stride's (the time unit of
    onset phases), ``warmup`` the warmup's :class:`RunSeries`."""

    state: np.ndarray
    warmup_time: float
    stride_time: float
    warmup: RunSeries

    def __post_init__(self) -> None:
        object.__setattr__(self, "state", check.vector("Start.state", self.state, 6).copy())
        check.non_negative("Start", "warmup_time", self.warmup_time)
        check.positive("Start", "stride_time", self.stride_time)
        if not isinstance(self.warmup, RunSeries):
            raise ValueError(f"Start.warmup must be a RunSeries, got {type(self.warmup).__name__}")


def warm_start(leg: Leg, controller: StrideController, s_star: np.ndarray, protocol: RobustnessProtocol) -> Start:
    """Run the protocol's warmup from ``s_star`` (6,); ``ValueError`` if a warmup stride fails."""
    s0 = check.vector("s_star", s_star, 6)
    run = simulate_runs(leg, controller, s0[None, :], np.zeros(1), max(protocol.warmup, 1), protocol)[0]
    if run.failed_at is not None:
        raise ValueError(
            f"controller {controller.name!r} does not walk undisturbed from the gait's fixed point: "
            f"warmup stride {run.failed_at} ended {run.status[run.failed_at]!r}"
        )
    w = protocol.warmup
    if w == 0:  # the stride was only to measure the stride time
        return Start(
            s0.copy(),
            0.0,
            float(run.stride_time[0]),
            RunSeries((), s0[None, :], np.zeros((0, 6)), *(np.zeros(0),) * 3, np.zeros((0, 4)), np.zeros(0)),
        )
    return Start(run.impact_states[w].copy(), float(np.sum(run.stride_time)), float(run.stride_time[-1]), run)


def reference_runs(
    leg: Leg, controller: StrideController, start: Start, onsets: Sequence[float], protocol: RobustnessProtocol
) -> dict[float, RunSeries]:
    """The undisturbed reference of each onset (s), one batched run; ``ValueError`` if one fails."""
    keys = sorted({float(o) for o in onsets})
    runs = simulate_runs(
        leg,
        controller,
        np.repeat(start.state[None, :], len(keys), axis=0),
        PUSH_CLOCK - np.array(keys),
        protocol.n_after,
        protocol,
    )
    for o, run in zip(keys, runs, strict=True):
        verdict = locomotion_status(run, protocol)
        if verdict != "ok":
            raise ValueError(
                f"controller {controller.name!r}: the undisturbed reference run (onset {o:g} s) "
                f"does not sustain locomotion: {verdict}"
            )
    return dict(zip(keys, runs, strict=True))


def locomotion_status(run: RunSeries, protocol: RobustnessProtocol) -> str:
    """``"ok"`` when ``run`` (of ``protocol.n_after`` strides) survived (module docstring), else why not:
    the first failed stride's status, ``"stalled"`` or ``"runaway"``."""
    failed = run.failed_at
    if failed is not None:
        return run.status[failed]
    if len(run) < protocol.n_after:
        raise ValueError(f"locomotion_status: the run has {len(run)} strides, the protocol {protocol.n_after}")
    v = float(np.mean(run.mean_velocity[protocol.n_after - protocol.steady_window : protocol.n_after]))
    if not v > 0.0:
        return "stalled"
    return "runaway" if v > protocol.max_speed else "ok"
