"""Robustness to horizontal pushes at the hip: the paper's Table 3 protocol, sweeps beyond it.

The paper (section 3-3, Table 3) pushes the hip horizontally during steady locomotion with
vanishing square pulses (100 % BW for 0.1 s; 60 % BW for 0.4 s) and a non-vanishing constant push
(14 % BW), and reports the % change of the rewards R_t, R_v, R_e and the strides to recover. It
leaves the protocol's details open; sebic fixes them as follows (:class:`RobustnessProtocol`).

Protocol
--------

1. **Start** at the gait's fixed point ``s*`` (:attr:`sebic.optim.Gait.impact_state`) and run
   ``warmup`` strides (default 5) undisturbed with the controller under test, so a controller whose
   own gait is not exactly ``s*`` (a learned policy) settles into it. A warmup stride that fails
   is an error: that controller does not walk.
2. **Push.** The push (:class:`Push`) starts ``onset`` seconds (default 0: at the touchdown) after
   the touchdown that begins stride ``warmup``, the *onset stride*, and lasts ``width`` s (a pulse)
   or for the rest of the run (non-vanishing). Amplitudes are in N, positive forward (+x);
   :func:`paper_cases` gives the paper's three in fractions of the body weight. The paper does not
   say which way it pushed, so the study runs both directions. Onset 0 puts the start of the push in
   the stance (about 16 % of the baseline's 0.41 s stride); :class:`PulseGrid` sweeps the onset
   within the stride.
3. **Run** to ``n_strides`` strides in all (default 50: 45 after the onset touchdown), or until a
   stride ends not ``ok`` (fell, no lift-off, time-out, diverged).
4. **Reference**: the same controller from the same state at the onset touchdown, undisturbed,
   same clock (below), same number of strides. It must survive (below; else ``ValueError``).

Clock. :meth:`sebic.model.Leg.strides` times a disturbance by each row's ``t0``. Here a row's clock
reads ``PUSH_CLOCK - onset`` at the onset touchdown and every push starts at clock
:data:`PUSH_CLOCK` (10 s), so cases that differ only in their onset share one
:class:`~sebic.model.HipDisturbance` and run as rows of **one batched** ``Leg.strides`` call per
stride. The reference of an onset uses the same clock, which makes a disturbed run bit-identical to
its reference up to the stride the push starts in, and a zero-amplitude push (given to the
simulator as no disturbance at all) bit-identical throughout. Cases with different amplitudes or
widths are separate runs, in parallel through joblib (local processes) or a Dask cluster, as in
:func:`sebic.optim.passive_designs.evaluate_designs` (``n_jobs``, ``scheduler``).

Rewards. Every stride is scored with the paper's terms (:func:`sebic.rl.rewards.reward_terms`) at
``v_ref`` (1.5 m/s); ``R_t`` uses the phase-3 weights ``(w_s, w_f, w_v, w_e) = (1, 0, 4, 1)``; R_v
and R_e are the terms themselves. The study is of steady locomotion, far past the start, so every
stride takes the speed term's steady branch ``exp(-(v - v_ref)^2)`` (``distance_before`` =
:data:`STEADY_DISTANCE`): a leg pushed back past its start is not scored with the start-up penalty.
A failed stride is scored on its partial metrics and the strides it never took score 0 (the run is
over; falling costs everything that was to come).

Metrics (:class:`CaseResult`)
-----------------------------

- **% change** of the mean R_t, R_v, R_e: ``100 (mean_disturbed - mean_reference) / |mean_reference|``
  over a window of strides. Vanishing pushes: the ``window`` strides (default 10) from the onset
  stride on. The paper reports its changes "before the system recovered", which took it 7 to 10
  strides; a fixed 10-stride window spans that, and being the same for every controller and case it
  rewards a controller for recovering sooner instead of averaging it over a shorter, worse stretch.
  Non-vanishing pushes: the steady state, the last ``steady_window`` strides (default 10) of the run.
- **survived**: all ``n_strides - warmup`` strides after the onset touchdown ended ``ok`` **and** the
  run ends in forward locomotion: the mean speed over its last ``steady_window`` strides lies in
  ``(0, max_speed]`` (default 4.5 m/s, 3 v_ref). The second part is sebic's addition: on this model
  a pushed leg can be carried off, backwards or forwards, at tens of m/s with every stride ending
  ``ok``, and counting that as survival would let the baseline's open loop "survive" a constant push
  of 100 % BW either way (at 40 m/s and more after 45 strides). ``fail_status`` says why a run
  did not survive: the failing stride's status (``fell``, ``no_liftoff``, ``timeout``,
  ``diverged``), ``stalled`` (mean speed <= 0 at the end: pushed to a stand-still or backwards) or
  ``runaway`` (faster than ``max_speed``).
- **recovery** (vanishing pushes, survived): the strides from the onset touchdown until the first of
  ``recovery_run`` (default 3) consecutive touchdowns whose impact state is within ``recovery_tol``
  (default 0.5) of the undisturbed gait, counting only touchdowns after the push has ended. The
  distance is ``max_i |s_i - r_i| / STATE_SCALE_i`` (:data:`sebic.optim.stride_feedback.STATE_SCALE`:
  0.05 rad, 0.5 rad/s, 0.1 m/s; tolerance 0.5 is half of those) to the nearest impact state ``r`` of
  the reference run (for a fixed-point gait, ``s*``; for a cycle, its nearest point). ``None`` when
  not recovered within the run. A zero-amplitude push recovers in 0 strides.
- **settled** (vanishing pushes, survived): the strides from the onset touchdown until the first touchdown
  ``j`` after the push has ended from which the run is periodic again, on *any* cycle of period ``p``
  in {1, 2}, the undisturbed one or not: ``d_p(m) = max_i |s_{m,i} - s_{m-p,i}| / STATE_SCALE_i <=
  recovery_tol`` for the ``recovery_run`` touchdowns ``m = j, ..., j + recovery_run - 1`` (same
  counting, units and tolerance as recovery; ``s_m`` is the disturbed run's impact state at touchdown
  ``m``, ``s_0`` the onset touchdown's, and for ``m < p`` the warmup's touchdowns before it). With
  ``j_p`` the first such ``j`` for period ``p``, ``settled = min(j_1, j_2)`` and **cycle_period** is
  the least ``p`` whose ``j_p`` exists (a fixed point is periodic with period 2 too; an oscillating
  approach to one can pass the period-2 test first: then settled is ``j_2``, cycle_period 1). Periods
  are to within the tolerance: a 2-cycle whose two touchdowns lie within ``recovery_tol`` of each
  other counts as period 1. Both None when no such run of touchdowns occurs. A controller can settle
  on another gait than its undisturbed one (the shipped RL policy does): it then settles but never
  recovers. As for recovery, settled is the *first* such run of touchdowns; the run need not stay on
  that cycle (final_deviation says where it ends). For a fixed-point gait that recovers, settled <=
  recovery when the approach is gradual (successive touchdowns closer to each other than to the fixed
  point, as for the baseline's open loop and LQR); it is not a theorem: touchdowns within the tolerance
  of the fixed point may be up to twice the tolerance apart.
- **final_deviation**: the mean distance to the undisturbed run (as for recovery: to its nearest
  impact state) over the touchdowns ending the last ``steady_window`` strides; NaN if the run stopped
  early. Near 0 for a run that recovered; for one that settled elsewhere, how far from the undisturbed
  gait it ended.
- **peak_deviation**: the largest such distance over the run; **mean_velocity** (m/s) over the
  metric window, **final_velocity** (m/s) over the last ``steady_window`` strides.

Sweeps beyond the paper
-----------------------

- :func:`sweep_pulses`: a :class:`PulseGrid` of signed amplitudes (fractions of BW) x widths (s) x
  onsets (fractions of the controller's undisturbed stride time), per controller: survival and
  recovery of every case (:class:`PulseSweep`), and how many it survived but settled on another gait
  (:meth:`PulseSweep.settled_elsewhere`: settled, not recovered, final_deviation above ``recovery_tol``).
- :func:`constant_push_limits`: the largest constant push each controller survives, per direction,
  by bisection on the amplitude (:class:`PushLimit`): it survives ``survived_at`` and fails at
  ``failed_at``, at most ``tol`` (default 0.005 BW) apart. Survival need not be monotonic in the
  amplitude; bisection on ``[0, upper]`` finds one boundary, the lowest only when it is.

:func:`compute_robustness` runs it all for the report; :func:`run_robustness` also writes
``robustness.json``, CSV tables and figures (what ``sebic robustness`` runs).
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sebic.analysis.controllers import StrideController, resolve_controllers
from sebic.model import HipDisturbance, Leg, SquarePulse, StrideResult
from sebic.model import validation as check
from sebic.model.serialisation import from_dict, to_dict
from sebic.optim import Gait, load_baseline
from sebic.optim.stride_feedback import STATE_SCALE

#: What the studies accept as ``controllers``: stride controllers and/or baseline names
#: (:func:`~sebic.analysis.controllers.resolve_controllers`), a name -> controller mapping, or None
#: (the baseline's open loop and LQR).
Controllers = Mapping[str, StrideController] | Iterable[StrideController | str] | str | None

#: Clock (s, ``Leg.strides``' ``t0`` convention) at which every push starts; also the largest onset.
PUSH_CLOCK = 10.0
#: Width (s) standing for "forever" in a non-vanishing push (longer than any run).
NON_VANISHING_WIDTH = 1.0e6
#: ``distance_before`` (m) given to ``reward_terms``: far past the speed term's 1 m switch.
STEADY_DISTANCE = 1.0e3
#: ``R_t``'s weights ``(w_s, w_f, w_v, w_e)``: the paper's phase 3 (``sebic.rl.rewards.PHASES[3]``).
PHASE3_WEIGHTS: tuple[float, float, float, float] = (1.0, 0.0, 4.0, 1.0)
#: The rewards whose change is reported.
REWARDS: tuple[str, ...] = ("R_t", "R_v", "R_e")
#: Per-stride reward terms stored in a :class:`RunSeries`, in column order.
TERMS: tuple[str, ...] = ("R_s", "R_f", "R_v", "R_e")
#: The paper's Table 3 (% changes; recovery in strides, None for the non-vanishing push).
PAPER_TABLE3: dict[str, dict[str, Any]] = {
    "pulse_100bw_0.1s": {
        "label": "A = 100% BW, W = 0.1 s",
        "kind": "vanishing",
        "R_t": -50.0,
        "R_v": -70.0,
        "R_e": -70.0,
        "recovery": 10,
    },
    "pulse_60bw_0.4s": {
        "label": "A = 60% BW, W = 0.4 s",
        "kind": "vanishing",
        "R_t": -70.0,
        "R_v": -95.0,
        "R_e": -40.0,
        "recovery": 7,
    },
    "constant_14bw": {
        "label": "B = 14% BW",
        "kind": "non-vanishing",
        "R_t": -40.0,
        "R_v": -70.0,
        "R_e": -15.0,
        "recovery": None,
    },
}
#: The paper's three pushes: key -> (amplitude as a fraction of BW, width in s or None for constant).
PAPER_PUSHES: dict[str, tuple[float, float | None]] = {
    "pulse_100bw_0.1s": (1.0, 0.1),
    "pulse_60bw_0.4s": (0.6, 0.4),
    "constant_14bw": (0.14, None),
}
#: Directions of a push: +1 forward (+x), -1 backward.
DIRECTIONS = (1, -1)


def _direction(owner: str, value: object) -> int:
    if isinstance(value, bool) or value not in DIRECTIONS:
        raise ValueError(f"{owner}: direction must be +1 (forward) or -1 (backward), got {value!r}")
    return int(value)


def _nan_to_none(value: float | None) -> float | None:
    return None if value is None or (isinstance(value, float) and math.isnan(value)) else value


def _none_to_nan(value: float | None) -> float:
    return float("nan") if value is None else float(value)


# ---- the protocol's parts ---------------------------------------------------------------------


@dataclass(frozen=True)
class Push:
    """A horizontal push at the hip, timed from the onset stride's touchdown.

    ``amplitude`` (N, positive forward), ``width`` (s; ``None``: non-vanishing, for the rest of the
    run), ``onset`` (s after the touchdown of stride ``warmup``, in ``[0, PUSH_CLOCK)``), ``key`` an
    optional case name (the paper's cases use :data:`PAPER_PUSHES`' keys).
    """

    amplitude: float
    width: float | None = None
    onset: float = 0.0
    key: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", check.finite("Push", "amplitude", self.amplitude))
        if self.width is not None:
            object.__setattr__(self, "width", check.positive("Push", "width", self.width))
        onset = check.non_negative("Push", "onset", self.onset)
        if onset >= PUSH_CLOCK:
            raise ValueError(f"Push.onset must be below {PUSH_CLOCK} s, got {self.onset!r}")
        object.__setattr__(self, "onset", onset)
        if not isinstance(self.key, str):
            raise ValueError(f"Push.key must be a string, got {self.key!r}")

    @classmethod
    def of_bw(
        cls, fraction: float, body_weight: float, width: float | None = None, onset: float = 0.0, key: str = ""
    ) -> Push:
        """A push of ``fraction`` (signed) of ``body_weight`` (N)."""
        fraction = check.finite("Push.of_bw", "fraction", fraction)
        return cls(fraction * check.positive("Push.of_bw", "body_weight", body_weight), width, onset, key)

    @property
    def vanishing(self) -> bool:
        return self.width is not None

    @property
    def end(self) -> float:
        """When the push is over (s after the onset touchdown): 0 for a zero amplitude, inf if non-vanishing."""
        if self.amplitude == 0.0:
            return 0.0
        return self.onset + self.width if self.width is not None else math.inf

    def disturbance(self) -> HipDisturbance | None:
        """The simulator's disturbance: one square pulse from clock ``PUSH_CLOCK``; None for zero amplitude."""
        if self.amplitude == 0.0:
            return None
        width = self.width if self.width is not None else NON_VANISHING_WIDTH
        return HipDisturbance(pulses=(SquarePulse(self.amplitude, width, PUSH_CLOCK),))

    @property
    def shape_key(self) -> tuple[float, float | None]:
        """``(amplitude, width)``: pushes with equal keys share one disturbance (they differ only in onset)."""
        return (0.0, None) if self.amplitude == 0.0 else (self.amplitude, self.width)

    def describe(self, body_weight: float) -> str:
        """The paper's wording: ``"A = 100% BW, W = 0.1 s"`` or ``"B = 14% BW"`` (sign kept)."""
        pct = f"{100 * self.amplitude / body_weight:.4g}% BW"
        return f"A = {pct}, W = {self.width:g} s" if self.vanishing else f"B = {pct}"

    def to_dict(self) -> dict[str, Any]:
        return to_dict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Push:
        return from_dict(cls, data)


@dataclass(frozen=True)
class RobustnessProtocol:
    """The protocol's numbers (module docstring): strides ``warmup`` before the push and
    ``n_strides`` in all; the metric ``window`` (vanishing) and ``steady_window`` (non-vanishing)
    in strides; recovery within ``recovery_tol`` (in units of ``STATE_SCALE``) for ``recovery_run``
    touchdowns in a row; ``R_t``'s ``weights`` and ``v_ref`` (m/s); ``max_speed`` (m/s) the fastest
    mean speed over the last ``steady_window`` strides that still counts as locomotion."""

    warmup: int = 5
    n_strides: int = 50
    window: int = 10
    steady_window: int = 10
    recovery_tol: float = 0.5
    recovery_run: int = 3
    weights: tuple[float, float, float, float] = PHASE3_WEIGHTS
    v_ref: float = 1.5
    max_speed: float = 4.5

    def __post_init__(self) -> None:
        owner = "RobustnessProtocol"
        check.integer(owner, "warmup", self.warmup, 0)
        check.integer(owner, "n_strides", self.n_strides, self.warmup + 1)
        n_after = self.n_strides - self.warmup
        for name in ("window", "steady_window", "recovery_run"):
            value = check.integer(owner, name, getattr(self, name), 1)
            if value > n_after:
                raise ValueError(
                    f"{owner}.{name} = {value} exceeds the {n_after} strides after the push's "
                    f"onset (n_strides - warmup)"
                )
        check.positive(owner, "recovery_tol", self.recovery_tol)
        check.positive(owner, "v_ref", self.v_ref)
        check.positive(owner, "max_speed", self.max_speed)
        if isinstance(self.weights, str) or not isinstance(self.weights, Sequence) or len(self.weights) != 4:
            raise ValueError(f"{owner}.weights must be four numbers (w_s, w_f, w_v, w_e), got {self.weights!r}")
        object.__setattr__(self, "weights", tuple(check.non_negative(owner, "weights", w) for w in self.weights))

    @property
    def n_after(self) -> int:
        """Strides from the onset touchdown to the end of the run."""
        return self.n_strides - self.warmup

    def to_dict(self) -> dict[str, Any]:
        return to_dict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RobustnessProtocol:
        return from_dict(cls, data)


#: The quick protocol (report previews, tests): shorter runs, same definitions.
QUICK_PROTOCOL = RobustnessProtocol(warmup=3, n_strides=33, window=10, steady_window=5)


def paper_cases(body_weight: float, direction: int = 1, onset: float = 0.0) -> tuple[Push, Push, Push]:
    """The paper's three pushes (Table 3) for ``body_weight`` (N): 100 % BW x 0.1 s, 60 % BW x 0.4 s,
    constant 14 % BW, pushing ``direction`` (+1 forward, -1 backward), from ``onset`` (s)."""
    d = _direction("paper_cases", direction)
    return tuple(Push.of_bw(d * frac, body_weight, width, onset, key) for key, (frac, width) in PAPER_PUSHES.items())


# ---- runs ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunSeries:
    """One simulated run, stride by stride: ``m`` strides (fewer than asked when one failed: it is the last).

    ``status`` (m,) labels; ``impact_states`` (m + 1, 6) the touchdown states, the start first;
    ``thetas`` (m, 6) the actions (physical units); ``stride_time`` (s), ``stride_length`` (m),
    ``mean_velocity`` (m/s), ``R_t`` (m,); ``terms`` (m, 4) the reward terms :data:`TERMS`.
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
        values = self.R_t if name == "R_t" else self.terms[:, TERMS.index(name)]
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
    from sebic.rl.rewards import reward_terms, total

    terms = reward_terms(r, STEADY_DISTANCE, protocol.v_ref)
    return [terms[t] for t in TERMS], total(terms, protocol.weights)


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
    that is not ok. ``controller.actions`` is called once per stride on the rows still running."""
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
    for _ in range(n):
        if active.size == 0:
            break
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


# ---- metrics ------------------------------------------------------------------------------------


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


def state_distance(states: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Per row of ``states`` (m, 6): ``min_r max_i |s_i - r_i| / STATE_SCALE_i`` over the rows ``r`` of
    ``reference`` (p, 6); shape (m,), dimensionless."""
    a = np.asarray(states, dtype=float)[:, None, :]
    b = np.asarray(reference, dtype=float)[None, :, :]
    return np.min(np.max(np.abs(a - b) / STATE_SCALE, axis=2), axis=1)


def period_distance(states: np.ndarray, period: int) -> np.ndarray:
    """Per row ``m`` of ``states`` (m, 6): ``max_i |s_{m,i} - s_{m-period,i}| / STATE_SCALE_i``, the
    distance to the state ``period`` rows before; NaN for the first ``period`` rows. Shape (m,)."""
    s = np.asarray(states, dtype=float)
    p = check.integer("period_distance", "period", period, 1)
    out = np.full(len(s), np.nan)
    if len(s) > p:
        out[p:] = np.max(np.abs(s[p:] - s[:-p]) / STATE_SCALE, axis=1)
    return out


def _first_run(good: np.ndarray, starts: np.ndarray, end: float, k: int) -> int | None:
    """The first touchdown ``j`` at or after ``end`` (s; ``starts[j]`` its time) with ``good[j : j + k]`` all true."""
    for j in range(len(good) + 1 - k):
        if starts[j] >= end - 1e-9 and bool(np.all(good[j : j + k])):
            return j
    return None


def settling(
    run: RunSeries, push: Push, protocol: RobustnessProtocol, before: np.ndarray | None = None
) -> tuple[int | None, int | None]:
    """``(settled, cycle_period)`` of a disturbed ``run`` of ``protocol.n_after`` strides (module
    docstring): the first touchdown after the push ended from which it is periodic with period 1 or 2
    for ``recovery_run`` touchdowns in a row, and the least such period; ``(None, None)`` if none.
    ``before`` (h, 6): the touchdowns before the onset touchdown, oldest first (the warmup's), for the
    comparisons of the first touchdowns; without them those comparisons fail."""
    empty = before is None or len(before) == 0
    hist = np.zeros((0, 6)) if empty else check.batch("settling: before", before, 6)
    states = np.concatenate([hist, run.impact_states])
    starts = np.concatenate([[0.0], np.cumsum(run.stride_time)])  # s after the onset touchdown
    firsts = {}
    for p in (1, 2):
        j = _first_run(
            period_distance(states, p)[len(hist) :] <= protocol.recovery_tol, starts, push.end, protocol.recovery_run
        )
        if j is not None:
            firsts[p] = j
    if not firsts:
        return None, None
    return min(firsts.values()), min(firsts)


@dataclass(frozen=True)
class CaseResult:
    """One push on one controller (metrics in the module docstring).

    ``change``, ``disturbed`` and ``reference``: ``{"R_t", "R_v", "R_e"}`` -> % change, and the
    window means with and without the push; ``window`` the metric window ``(first, stop)`` in
    strides after the onset touchdown; ``failed_at`` the first stride not ``ok`` (same counting; None
    if none) and ``fail_status`` why the run did not survive (``"ok"`` when it did:
    :func:`locomotion_status`); ``recovery`` strides, or None; ``peak_deviation`` the largest state
    distance (STATE_SCALE units); ``mean_velocity`` (m/s) over the window's strides that were taken
    (NaN if none), ``final_velocity`` (m/s) over the last ``steady_window`` strides (NaN if the run
    stopped early); ``settled`` strides and ``cycle_period`` (1, 2; both None if not settled) and
    ``final_deviation`` (STATE_SCALE units, NaN if the run stopped early), in results of older versions
    None, None and NaN. ``series``/``reference_series``: the runs, when kept.
    """

    controller: str
    push: Push
    survived: bool
    failed_at: int | None
    fail_status: str
    change: dict[str, float]
    disturbed: dict[str, float]
    reference: dict[str, float]
    window: tuple[int, int]
    recovery: int | None
    peak_deviation: float
    mean_velocity: float
    final_velocity: float
    settled: int | None = None
    cycle_period: int | None = None
    final_deviation: float = float("nan")
    series: RunSeries | None = field(default=None, repr=False, compare=False)
    reference_series: RunSeries | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.push, Push):
            raise ValueError(f"CaseResult.push must be a Push, got {type(self.push).__name__}")
        for name in ("change", "disturbed", "reference"):
            d = getattr(self, name)
            if not isinstance(d, Mapping) or set(d) != set(REWARDS):
                raise ValueError(f"CaseResult.{name} must map exactly {list(REWARDS)}, got {d!r}")
            object.__setattr__(self, name, {k: float(d[k]) for k in REWARDS})
        object.__setattr__(self, "window", tuple(int(w) for w in self.window))

    def to_dict(self, *, series: bool = True) -> dict[str, Any]:
        out = {
            "controller": self.controller,
            "push": self.push.to_dict(),
            "survived": self.survived,
            "failed_at": self.failed_at,
            "fail_status": self.fail_status,
            **{
                name: {k: _nan_to_none(v) for k, v in getattr(self, name).items()}
                for name in ("change", "disturbed", "reference")
            },
            "window": list(self.window),
            "recovery": self.recovery,
            "peak_deviation": _nan_to_none(self.peak_deviation),
            "mean_velocity": _nan_to_none(self.mean_velocity),
            "final_velocity": _nan_to_none(self.final_velocity),
            "settled": self.settled,
            "cycle_period": self.cycle_period,
            "final_deviation": _nan_to_none(self.final_deviation),
        }
        if series:
            out["series"] = None if self.series is None else self.series.to_dict()
            out["reference_series"] = None if self.reference_series is None else self.reference_series.to_dict()
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> CaseResult:
        def runs(key: str) -> RunSeries | None:
            return RunSeries.from_dict(data[key]) if data.get(key) is not None else None

        return cls(
            controller=data["controller"],
            push=Push.from_dict(data["push"]),
            survived=bool(data["survived"]),
            failed_at=data["failed_at"],
            fail_status=data["fail_status"],
            **{
                name: {k: _none_to_nan(v) for k, v in data[name].items()}
                for name in ("change", "disturbed", "reference")
            },
            window=tuple(data["window"]),
            recovery=data["recovery"],
            peak_deviation=_none_to_nan(data["peak_deviation"]),
            mean_velocity=_none_to_nan(data["mean_velocity"]),
            final_velocity=_none_to_nan(data["final_velocity"]),
            settled=data.get("settled"),
            cycle_period=data.get("cycle_period"),
            final_deviation=_none_to_nan(data.get("final_deviation")),
            series=runs("series"),
            reference_series=runs("reference_series"),
        )


def case_metrics(
    controller: str,
    push: Push,
    run: RunSeries,
    reference: RunSeries,
    protocol: RobustnessProtocol,
    *,
    keep_series: bool = False,
    before: np.ndarray | None = None,
) -> CaseResult:
    """The :class:`CaseResult` of disturbed ``run`` against its undisturbed ``reference`` (module docstring);
    ``before``: the touchdowns before the onset touchdown, for ``settled`` (:func:`settling`)."""
    n = protocol.n_after
    failed_at = run.failed_at
    verdict = locomotion_status(run, protocol)
    survived = verdict == "ok"
    window = (0, protocol.window) if push.vanishing else (n - protocol.steady_window, n)
    sl = slice(*window)
    change, dist, ref = {}, {}, {}
    for name in REWARDS:
        d = float(np.mean(run.reward(name, n)[sl]))
        r = float(np.mean(reference.reward(name, n)[sl]))
        dist[name], ref[name] = d, r
        change[name] = 100.0 * (d - r) / abs(r) if r != 0.0 else float("nan")
    dev = state_distance(run.impact_states, reference.impact_states)
    recovery = settled = period = None
    if survived and push.vanishing:
        starts = np.concatenate([[0.0], np.cumsum(run.stride_time)])  # s after the onset touchdown, (n + 1,)
        recovery = _first_run(dev <= protocol.recovery_tol, starts, push.end, protocol.recovery_run)
        settled, period = settling(run, push, protocol, before)
    taken = run.mean_velocity[sl]
    last = run.mean_velocity[n - protocol.steady_window : n] if len(run) == n else np.zeros(0)
    return CaseResult(
        controller=controller,
        push=push,
        survived=survived,
        failed_at=failed_at,
        fail_status=verdict,
        change=change,
        disturbed=dist,
        reference=ref,
        window=window,
        recovery=recovery,
        peak_deviation=float(np.max(dev)),
        mean_velocity=float(np.mean(taken)) if taken.size else float("nan"),
        final_velocity=float(np.mean(last)) if last.size else float("nan"),
        settled=settled,
        cycle_period=period,
        final_deviation=float(np.mean(dev[n + 1 - protocol.steady_window : n + 1])) if len(run) == n else float("nan"),
        series=run if keep_series else None,
        reference_series=reference if keep_series else None,
    )


def run_cases(
    leg: Leg,
    controller: StrideController,
    start: Start,
    pushes: Sequence[Push],
    references: Mapping[float, RunSeries],
    protocol: RobustnessProtocol,
    *,
    keep_series: bool = False,
) -> list[CaseResult]:
    """Pushes that share one disturbance (equal :attr:`Push.shape_key`, any onsets) as the rows of one
    batched run; ``references`` by onset (from :func:`reference_runs`). One joblib task."""
    pushes = list(pushes)
    if not pushes:
        return []
    shape = pushes[0].shape_key
    if any(p.shape_key != shape for p in pushes):
        raise ValueError("run_cases: the pushes must share amplitude and width (they differ only in onset)")
    missing = sorted({p.onset for p in pushes} - set(references))
    if missing:
        raise ValueError(f"run_cases: no reference run for onset(s) {missing}")
    onsets = np.array([p.onset for p in pushes])
    runs = simulate_runs(
        leg,
        controller,
        np.repeat(start.state[None, :], len(pushes), axis=0),
        PUSH_CLOCK - onsets,
        protocol.n_after,
        protocol,
        pushes[0].disturbance(),
    )
    before = start.warmup.impact_states[:-1]
    return [
        case_metrics(controller.name, p, run, references[p.onset], protocol, keep_series=keep_series, before=before)
        for p, run in zip(pushes, runs, strict=True)
    ]


# ---- parallel execution (the joblib / Dask path of sebic.optim.passive_designs) -------------------


def _check_parallel(owner: str, n_jobs: object, scheduler: object) -> None:
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs == 0:
        raise ValueError(f"{owner}.n_jobs must be a non-zero integer, got {n_jobs!r}")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise ValueError(f"{owner}.scheduler must be an address string, got {scheduler!r}")


def _indexed(index: int, fn: Callable[..., Any], args: tuple) -> tuple[int, Any]:
    return index, fn(*args)


def parallel_map(
    fn: Callable[..., Any],
    tasks: Sequence[tuple],
    *,
    n_jobs: int = 2,
    scheduler: str | None = None,
    progress: bool = False,
    desc: str = "robustness",
) -> list[Any]:
    """``[fn(*args) for args in tasks]`` (in order) as joblib tasks on ``n_jobs`` local processes
    (``n_jobs=1``: in this process), or on a Dask cluster's workers through joblib's Dask backend
    when ``scheduler`` (an address such as ``"tcp://10.0.0.5:8786"``) is given (``n_jobs`` is then
    ignored; a cluster of a single worker thread means one job, which joblib runs in this process).
    ``progress`` shows a tqdm bar over the tasks (stderr)."""
    from joblib import Parallel, delayed, parallel_config
    from tqdm import tqdm

    _check_parallel("parallel_map", n_jobs, scheduler)
    out: list[Any] = [None] * len(tasks)
    if not tasks:
        return out
    calls = [delayed(_indexed)(i, fn, args) for i, args in enumerate(tasks)]

    def collect(parallel: Parallel) -> None:
        with tqdm(total=len(calls), desc=desc, unit="task", disable=not progress, leave=False) as bar:
            for i, value in parallel(calls):
                out[i] = value
                bar.update()

    if scheduler is None:
        with Parallel(n_jobs=n_jobs, return_as="generator_unordered") as parallel:
            collect(parallel)
        return out
    from dask.distributed import Client

    with (
        Client(scheduler) as client,
        parallel_config(backend="dask", client=client),
        Parallel(n_jobs=-1, return_as="generator_unordered") as parallel,
    ):
        collect(parallel)
    return out


# ---- the studies --------------------------------------------------------------------------------


def _setup(
    controllers: Controllers, gait: Gait | None, protocol: RobustnessProtocol | None
) -> tuple[tuple[StrideController, ...], Gait, RobustnessProtocol]:
    gait = load_baseline() if gait is None else gait
    if not isinstance(gait, Gait) or not gait.ok:
        raise ValueError(f"gait must be an ok Gait, got {getattr(gait, 'message', type(gait).__name__)!r}")
    protocol = RobustnessProtocol() if protocol is None else protocol
    if not isinstance(protocol, RobustnessProtocol):
        raise ValueError(f"protocol must be a RobustnessProtocol, got {type(protocol).__name__}")
    return resolve_controllers(controllers, gait), gait, protocol


def _directions(owner: str, directions: Iterable[int]) -> tuple[int, ...]:
    out = tuple(_direction(owner, d) for d in directions)
    if not out or len(set(out)) != len(out):
        raise ValueError(f"{owner}: directions must be a non-empty selection of +1/-1 without repeats, got {out}")
    return out


def run_pushes(
    controllers: Controllers = None,
    pushes: Sequence[Push] = (),
    *,
    gait: Gait | None = None,
    protocol: RobustnessProtocol | None = None,
    keep_series: bool = False,
    n_jobs: int = 1,
    scheduler: str | None = None,
    progress: bool = False,
) -> tuple[CaseResult, ...]:
    """Every push on every controller: results controller-major, pushes in the given order.

    ``controllers``: stride controllers or baseline names (:func:`~sebic.analysis.controllers.
    resolve_controllers`; None = open loop and LQR of ``gait``), ``gait`` the leg and start (None:
    the shipped baseline). Pushes with equal :attr:`Push.shape_key` run as one batched task per
    controller; the tasks run in parallel (``n_jobs``, ``scheduler``: :func:`parallel_map`).
    """
    ctrls, gait, protocol = _setup(controllers, gait, protocol)
    pushes = list(pushes)
    for p in pushes:
        if not isinstance(p, Push):
            raise ValueError(f"pushes must hold Push, got {type(p).__name__}")
    _check_parallel("run_pushes", n_jobs, scheduler)
    groups: dict[tuple, list[int]] = {}
    for i, p in enumerate(pushes):
        groups.setdefault(p.shape_key, []).append(i)
    tasks, where = [], []
    for ctrl in ctrls:
        start = warm_start(gait.leg, ctrl, gait.impact_state, protocol)
        refs = reference_runs(gait.leg, ctrl, start, [p.onset for p in pushes] or [0.0], protocol)
        for members in groups.values():
            tasks.append(
                (
                    gait.leg,
                    ctrl,
                    start,
                    [pushes[i] for i in members],
                    {pushes[i].onset: refs[pushes[i].onset] for i in members},
                    protocol,
                    keep_series,
                )
            )
            where.append((ctrl.name, members))
    results = parallel_map(_run_cases_task, tasks, n_jobs=n_jobs, scheduler=scheduler, progress=progress, desc="pushes")
    by_key: dict[tuple[str, int], CaseResult] = {}
    for (name, members), res in zip(where, results, strict=True):
        for i, r in zip(members, res, strict=True):
            by_key[(name, i)] = r
    return tuple(by_key[(c.name, i)] for c in ctrls for i in range(len(pushes)))


def _run_cases_task(
    leg: Leg,
    ctrl: StrideController,
    start: Start,
    pushes: list[Push],
    refs: dict[float, RunSeries],
    protocol: RobustnessProtocol,
    keep: bool,
) -> list[CaseResult]:
    return run_cases(leg, ctrl, start, pushes, refs, protocol, keep_series=keep)


def run_paper_cases(
    controllers: Controllers = None,
    *,
    gait: Gait | None = None,
    protocol: RobustnessProtocol | None = None,
    directions: Iterable[int] = DIRECTIONS,
    onset: float = 0.0,
    n_jobs: int = 1,
    scheduler: str | None = None,
    progress: bool = False,
) -> tuple[CaseResult, ...]:
    """The paper's three pushes (:func:`paper_cases`) in each direction on each controller, series kept."""
    gait = load_baseline() if gait is None else gait
    dirs = _directions("run_paper_cases", directions)
    pushes = [p for d in dirs for p in paper_cases(gait.leg.body_weight, d, onset)]
    return run_pushes(
        controllers,
        pushes,
        gait=gait,
        protocol=protocol,
        keep_series=True,
        n_jobs=n_jobs,
        scheduler=scheduler,
        progress=progress,
    )


@dataclass(frozen=True)
class Table3Row:
    """One row of the paper's Table 3 layout: the push (``disturbance`` in the paper's words, ``kind``
    vanishing or non-vanishing, ``direction`` "+x"/"-x"), the ``controller``, the % changes
    ``R_t``, ``R_v``, ``R_e``, ``recovery`` strides (None: not recovered, or not applicable),
    ``settled`` strides and ``cycle_period`` (None: not settled, or not applicable), ``final_deviation``
    (:class:`CaseResult`), ``survived`` and ``outcome`` (:attr:`CaseResult.fail_status`), and the paper's values
    (``paper_*``; the paper reports one direction, unstated)."""

    key: str
    disturbance: str
    kind: str
    direction: str
    controller: str
    R_t: float
    R_v: float
    R_e: float
    recovery: int | None
    settled: int | None
    cycle_period: int | None
    final_deviation: float
    survived: bool
    outcome: str
    paper_R_t: float
    paper_R_v: float
    paper_R_e: float
    paper_recovery: int | None

    def to_dict(self) -> dict[str, Any]:
        return {k: _nan_to_none(v) if isinstance(v, float) else v for k, v in self.__dict__.items()}


def table3_rows(cases: Iterable[CaseResult], body_weight: float) -> list[Table3Row]:
    """Table 3 rows of the paper's cases among ``cases`` (others are skipped), in the given order."""
    bw = check.positive("table3_rows", "body_weight", body_weight)
    rows = []
    for c in cases:
        paper = PAPER_TABLE3.get(c.push.key)
        if paper is None:
            continue
        label = (
            paper["label"]
            if abs(abs(c.push.amplitude) - bw * PAPER_PUSHES[c.push.key][0]) < 1e-9 * bw
            else Push(abs(c.push.amplitude), c.push.width).describe(bw)
        )
        rows.append(
            Table3Row(
                key=c.push.key,
                disturbance=label,
                kind=paper["kind"],
                direction="+x" if c.push.amplitude >= 0 else "-x",
                controller=c.controller,
                R_t=c.change["R_t"],
                R_v=c.change["R_v"],
                R_e=c.change["R_e"],
                recovery=c.recovery,
                settled=c.settled,
                cycle_period=c.cycle_period,
                final_deviation=c.final_deviation,
                survived=c.survived,
                outcome=c.fail_status,
                paper_R_t=paper["R_t"],
                paper_R_v=paper["R_v"],
                paper_R_e=paper["R_e"],
                paper_recovery=paper["recovery"],
            )
        )
    return rows


def table3(
    controllers: Controllers = None,
    *,
    gait: Gait | None = None,
    protocol: RobustnessProtocol | None = None,
    directions: Iterable[int] = DIRECTIONS,
    onset: float = 0.0,
    n_jobs: int = 1,
    scheduler: str | None = None,
    progress: bool = False,
) -> list[Table3Row]:
    """The paper's Table 3 for ``controllers`` (rows: push-major within a direction, then controller),
    beside the paper's values (:data:`PAPER_TABLE3`). Arguments as :func:`run_paper_cases`."""
    gait = load_baseline() if gait is None else gait
    cases = run_paper_cases(
        controllers,
        gait=gait,
        protocol=protocol,
        directions=directions,
        onset=onset,
        n_jobs=n_jobs,
        scheduler=scheduler,
        progress=progress,
    )
    order = {k: i for i, k in enumerate(PAPER_PUSHES)}
    cases = sorted(cases, key=lambda c: (c.push.amplitude < 0, order[c.push.key]))  # stable: controller order kept
    return table3_rows(cases, gait.leg.body_weight)


# ---- sweeps -------------------------------------------------------------------------------------


def _values(owner: str, name: str, values: object, check_one: Callable[[str, str, float], float]) -> tuple[float, ...]:
    if isinstance(values, str) or not isinstance(values, Sequence | np.ndarray) or len(values) == 0:
        raise ValueError(f"{owner}.{name} must be a non-empty list of numbers, got {values!r}")
    out = tuple(check_one(owner, name, v) for v in values)
    if len(set(out)) != len(out):
        raise ValueError(f"{owner}.{name} has repeated values: {list(out)}")
    return out


def _phase(owner: str, name: str, value: float) -> float:
    x = check.non_negative(owner, name, value)
    if x >= 1.0:
        raise ValueError(f"{owner}.{name}: onset phases are fractions of a stride in [0, 1), got {value!r}")
    return x


@dataclass(frozen=True)
class PulseGrid:
    """Square pulses to sweep: ``amplitudes`` (signed fractions of the body weight, + forward),
    ``widths`` (s, positive), ``phases``: onsets as fractions in [0, 1) of the controller's
    undisturbed stride time (:attr:`Start.stride_time`) after the onset touchdown."""

    amplitudes: tuple[float, ...]
    widths: tuple[float, ...]
    phases: tuple[float, ...] = (0.0,)

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitudes", _values("PulseGrid", "amplitudes", self.amplitudes, check.finite))
        object.__setattr__(self, "widths", _values("PulseGrid", "widths", self.widths, check.positive))
        object.__setattr__(self, "phases", _values("PulseGrid", "phases", self.phases, _phase))

    @property
    def shape(self) -> tuple[int, int, int]:
        return (len(self.amplitudes), len(self.widths), len(self.phases))

    def __len__(self) -> int:
        return math.prod(self.shape)

    def to_dict(self) -> dict[str, Any]:
        return to_dict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PulseGrid:
        return from_dict(cls, data)


#: The default sweep: 8 amplitudes (both ways) x 5 widths x 4 onsets in the stride (160 cases per controller).
DEFAULT_PULSE_GRID = PulseGrid(
    amplitudes=(-1.5, -1.0, -0.6, -0.3, 0.3, 0.6, 1.0, 1.5),
    widths=(0.05, 0.1, 0.2, 0.4, 0.8),
    phases=(0.0, 0.25, 0.5, 0.75),
)
#: The quick sweep: 4 amplitudes x 3 widths, onset at the touchdown.
QUICK_PULSE_GRID = PulseGrid(amplitudes=(-1.0, -0.5, 0.5, 1.0), widths=(0.1, 0.2, 0.4))


@dataclass(frozen=True)
class PulseSweep:
    """A :class:`PulseGrid` run on some controllers: ``cases`` controller-major, then amplitude, width,
    phase (the grid's order; no series kept); ``wall_time`` (s)."""

    grid: PulseGrid
    protocol: RobustnessProtocol
    body_weight: float
    controllers: tuple[str, ...]
    cases: tuple[CaseResult, ...]
    wall_time: float = float("nan")

    def __post_init__(self) -> None:
        if len(self.cases) != len(self.controllers) * len(self.grid):
            raise ValueError(
                f"PulseSweep: {len(self.cases)} cases for {len(self.controllers)} controllers x "
                f"{len(self.grid)} grid points"
            )

    def cube(self, controller: str) -> list[list[list[CaseResult]]]:
        """The controller's cases as ``[amplitude][width][phase]``."""
        if controller not in self.controllers:
            raise ValueError(f"unknown controller {controller!r}; this sweep has {list(self.controllers)}")
        na, nw, nph = self.grid.shape
        first = self.controllers.index(controller) * len(self.grid)
        flat = self.cases[first : first + len(self.grid)]
        return [[list(flat[(a * nw + w) * nph : (a * nw + w + 1) * nph]) for w in range(nw)] for a in range(na)]

    def survival_map(self, controller: str) -> np.ndarray:
        """(n_amplitudes, n_widths): the fraction of onsets survived."""
        return np.array([[np.mean([c.survived for c in cell]) for cell in row] for row in self.cube(controller)])

    def recovery_map(self, controller: str) -> np.ndarray:
        """(n_amplitudes, n_widths): the most strides to recover over the onsets; NaN where any onset
        fell or did not recover within the run."""

        def worst(cell: list[CaseResult]) -> float:
            rec = [c.recovery for c in cell]
            return float("nan") if any(r is None for r in rec) else float(max(rec))

        return np.array([[worst(cell) for cell in row] for row in self.cube(controller)])

    def settled_elsewhere(self, controller: str) -> int:
        """How many of the controller's pulses it survived and settled after (:attr:`CaseResult.settled`)
        without recovering, ending farther than ``recovery_tol`` from its undisturbed gait
        (:attr:`CaseResult.final_deviation`): on another gait, not just slow to come back."""
        tol = self.protocol.recovery_tol
        return sum(
            c.survived and c.settled is not None and c.recovery is None and c.final_deviation > tol
            for row in self.cube(controller)
            for cell in row
            for c in cell
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "grid": self.grid.to_dict(),
            "protocol": self.protocol.to_dict(),
            "body_weight": self.body_weight,
            "controllers": list(self.controllers),
            "wall_time": _nan_to_none(self.wall_time),
            "cases": [c.to_dict(series=False) for c in self.cases],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PulseSweep:
        return cls(
            PulseGrid.from_dict(data["grid"]),
            RobustnessProtocol.from_dict(data["protocol"]),
            float(data["body_weight"]),
            tuple(data["controllers"]),
            tuple(CaseResult.from_dict(c) for c in data["cases"]),
            _none_to_nan(data["wall_time"]),
        )


def sweep_pulses(
    controllers: Controllers = None,
    grid: PulseGrid = DEFAULT_PULSE_GRID,
    *,
    gait: Gait | None = None,
    protocol: RobustnessProtocol | None = None,
    n_jobs: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
) -> PulseSweep:
    """Every square pulse of ``grid`` on every controller (a task per controller, amplitude and width,
    its onsets as the rows of one batched run), in parallel (``n_jobs``, ``scheduler``: :func:`parallel_map`)."""
    if not isinstance(grid, PulseGrid):
        raise ValueError(f"grid must be a PulseGrid, got {type(grid).__name__}")
    ctrls, gait, protocol = _setup(controllers, gait, protocol)
    _check_parallel("sweep_pulses", n_jobs, scheduler)
    t0 = time.perf_counter()
    bw = gait.leg.body_weight
    tasks = []
    for ctrl in ctrls:
        start = warm_start(gait.leg, ctrl, gait.impact_state, protocol)
        onsets = [ph * start.stride_time for ph in grid.phases]
        refs = reference_runs(gait.leg, ctrl, start, onsets, protocol)
        for a in grid.amplitudes:
            for w in grid.widths:
                pushes = [
                    Push.of_bw(a, bw, w, o, key=f"pulse {a:g} BW x {w:g} s, phase {ph:g}")
                    for ph, o in zip(grid.phases, onsets, strict=True)
                ]
                tasks.append((gait.leg, ctrl, start, pushes, {o: refs[o] for o in onsets}, protocol, False))
    results = parallel_map(
        _run_cases_task, tasks, n_jobs=n_jobs, scheduler=scheduler, progress=progress, desc="pulse sweep"
    )
    cases = tuple(c for res in results for c in res)
    return PulseSweep(grid, protocol, bw, tuple(c.name for c in ctrls), cases, time.perf_counter() - t0)


@dataclass(frozen=True)
class PushLimit:
    """The largest constant push ``controller`` survives pushing ``direction`` (+1 forward, -1 backward):
    it survives ``survived_at`` and fails at ``failed_at`` (fractions of BW, magnitudes; ``failed_at``
    None: it survived the search's ``upper`` limit), found to ``tol`` in ``evaluations`` runs."""

    controller: str
    direction: int
    survived_at: float
    failed_at: float | None
    tol: float
    upper: float
    evaluations: int

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PushLimit:
        return cls(**data)


def bisect_constant_push(
    leg: Leg,
    controller: StrideController,
    start: Start,
    reference: RunSeries,
    protocol: RobustnessProtocol,
    direction: int,
    upper: float,
    tol: float,
) -> PushLimit:
    """Bisection for :func:`constant_push_limits` on one controller and direction (one joblib task).

    ``reference`` is the onset-0 reference run. First ``upper`` (fraction of BW) is tried; if it is
    survived, that is the answer. Otherwise ``[0, upper]`` is halved until ``failed_at - survived_at
    <= tol`` (zero push: survived by the reference).
    """
    bw = leg.body_weight
    refs = {0.0: reference}
    evaluations = 0

    def survives(frac: float) -> bool:
        nonlocal evaluations
        evaluations += 1
        push = Push.of_bw(direction * frac, bw, None, 0.0, key="constant")
        return run_cases(leg, controller, start, [push], refs, protocol)[0].survived

    if survives(upper):
        return PushLimit(controller.name, direction, upper, None, tol, upper, evaluations)
    lo, hi = 0.0, upper
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if survives(mid):
            lo = mid
        else:
            hi = mid
    return PushLimit(controller.name, direction, lo, hi, tol, upper, evaluations)


def constant_push_limits(
    controllers: Controllers = None,
    *,
    gait: Gait | None = None,
    protocol: RobustnessProtocol | None = None,
    directions: Iterable[int] = DIRECTIONS,
    upper: float = 1.0,
    tol: float = 0.005,
    n_jobs: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
) -> tuple[PushLimit, ...]:
    """The largest constant push (fraction of BW, from onset 0) each controller survives for the whole
    run, per direction, by bisection on ``[0, upper]`` to ``tol`` (default 0.005 BW, about 0.34 N);
    a task per controller and direction (``n_jobs``, ``scheduler``: :func:`parallel_map`).
    Results controller-major, directions in the given order."""
    ctrls, gait, protocol = _setup(controllers, gait, protocol)
    dirs = _directions("constant_push_limits", directions)
    upper = check.positive("constant_push_limits", "upper", upper)
    tol = check.positive("constant_push_limits", "tol", tol)
    _check_parallel("constant_push_limits", n_jobs, scheduler)
    tasks = []
    for ctrl in ctrls:
        start = warm_start(gait.leg, ctrl, gait.impact_state, protocol)
        ref = reference_runs(gait.leg, ctrl, start, [0.0], protocol)[0.0]
        tasks += [(gait.leg, ctrl, start, ref, protocol, d, upper, tol) for d in dirs]
    return tuple(
        parallel_map(
            bisect_constant_push,
            tasks,
            n_jobs=n_jobs,
            scheduler=scheduler,
            progress=progress,
            desc="constant-push limits",
        )
    )


# ---- everything, for the report and the command line --------------------------------------------


@dataclass(frozen=True)
class RobustnessResults:
    """The robustness study: the paper's ``cases`` (series kept; :meth:`table3_rows`), the pulse
    ``sweep`` (or None), the constant-push ``limits``, the ``protocol``, ``body_weight`` (N), whether
    it was the ``quick`` variant, and ``timings`` (s)."""

    protocol: RobustnessProtocol
    body_weight: float
    controllers: tuple[str, ...]
    cases: tuple[CaseResult, ...]
    sweep: PulseSweep | None
    limits: tuple[PushLimit, ...]
    quick: bool = False
    timings: dict[str, float] = field(default_factory=dict)

    def table3_rows(self) -> list[Table3Row]:
        order = {k: i for i, k in enumerate(PAPER_PUSHES)}
        cases = sorted(self.cases, key=lambda c: (c.push.amplitude < 0, order.get(c.push.key, len(order))))
        return table3_rows(cases, self.body_weight)

    def case(self, controller: str, key: str, direction: int = 1) -> CaseResult:
        """The paper case ``key`` (:data:`PAPER_PUSHES`) on ``controller`` pushing ``direction``."""
        for c in self.cases:
            if c.controller == controller and c.push.key == key and (c.push.amplitude >= 0) == (direction > 0):
                return c
        raise ValueError(f"no case {key!r} for controller {controller!r}, direction {direction:+d}")

    def to_dict(self) -> dict[str, Any]:
        return {
            "protocol": self.protocol.to_dict(),
            "body_weight": self.body_weight,
            "controllers": list(self.controllers),
            "quick": self.quick,
            "timings": dict(self.timings),
            "table3": [r.to_dict() for r in self.table3_rows()],
            "paper_table3": PAPER_TABLE3,
            "cases": [c.to_dict() for c in self.cases],
            "sweep": None if self.sweep is None else self.sweep.to_dict(),
            "limits": [lim.to_dict() for lim in self.limits],
        }

    def save(self, path: str | Path) -> Path:
        """Write the results as JSON (NaN as null)."""
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(), indent=1) + "\n")
        return path

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RobustnessResults:
        return cls(
            protocol=RobustnessProtocol.from_dict(data["protocol"]),
            body_weight=float(data["body_weight"]),
            controllers=tuple(data["controllers"]),
            cases=tuple(CaseResult.from_dict(c) for c in data["cases"]),
            sweep=None if data["sweep"] is None else PulseSweep.from_dict(data["sweep"]),
            limits=tuple(PushLimit.from_dict(lim) for lim in data["limits"]),
            quick=bool(data["quick"]),
            timings={k: float(v) for k, v in data["timings"].items()},
        )

    @classmethod
    def load(cls, path: str | Path) -> RobustnessResults:
        """Results written by :meth:`save`."""
        return cls.from_dict(json.loads(Path(path).read_text()))


def compute_robustness(
    controllers: Controllers = None,
    quick: bool = False,
    *,
    gait: Gait | None = None,
    n_jobs: int = 1,
    scheduler: str | None = None,
    progress: bool = False,
) -> RobustnessResults:
    """The whole study for ``controllers`` (None: open loop and LQR of the shipped baseline).

    Default: :class:`RobustnessProtocol` (50 strides), the paper's cases both ways,
    :data:`DEFAULT_PULSE_GRID` (160 pulses per controller) and the constant-push limits both ways
    (tol 0.005 BW). ``quick``: :data:`QUICK_PROTOCOL`, :data:`QUICK_PULSE_GRID` and limits to 0.02 BW.
    Measured on one core (``n_jobs=1``, a 2-core machine shared with a training run) for open loop +
    LQR: about 20 s by default (paper cases 2.3 s, pulse sweep 15 s, limits 2 s) and about 4 s quick,
    plus about 3 s of imports (``sebic.rl`` pulls in torch) and simulator start-up.
    """
    ctrls, gait, _ = _setup(controllers, gait, None)
    protocol = QUICK_PROTOCOL if quick else RobustnessProtocol()
    grid = QUICK_PULSE_GRID if quick else DEFAULT_PULSE_GRID
    common = {"gait": gait, "protocol": protocol, "n_jobs": n_jobs, "scheduler": scheduler, "progress": progress}
    timings: dict[str, float] = {}
    t = time.perf_counter()
    cases = run_paper_cases(ctrls, **common)
    timings["paper cases"] = time.perf_counter() - t
    t = time.perf_counter()
    sweep = sweep_pulses(ctrls, grid, **common)
    timings["pulse sweep"] = time.perf_counter() - t
    t = time.perf_counter()
    limits = constant_push_limits(ctrls, tol=0.02 if quick else 0.005, **common)
    timings["constant-push limits"] = time.perf_counter() - t
    timings["total"] = sum(timings.values())
    return RobustnessResults(
        protocol, gait.leg.body_weight, tuple(c.name for c in ctrls), cases, sweep, limits, bool(quick), timings
    )


# ---- files --------------------------------------------------------------------------------------


def _fmt(value: object) -> object:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.6g}"
    return value


def write_csv(results: RobustnessResults, out_dir: str | Path) -> list[Path]:
    """``table3.csv`` (the Table 3 rows beside the paper's), ``pulse_sweep.csv`` (one line per case) and
    ``push_limits.csv`` into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    rows = [r.to_dict() for r in results.table3_rows()]
    cols = list(Table3Row.__dataclass_fields__)
    paths.append(_write(out / "table3.csv", cols, [[r[c] for c in cols] for r in rows]))
    if results.sweep is not None:
        bw = results.body_weight
        cols = [
            "controller",
            "amplitude_bw",
            "width",
            "onset",
            "survived",
            "failed_at",
            "fail_status",
            "recovery",
            "settled",
            "cycle_period",
            "final_deviation",
            "dR_t",
            "dR_v",
            "dR_e",
            "peak_deviation",
            "mean_velocity",
        ]
        lines = [
            [
                c.controller,
                c.push.amplitude / bw,
                c.push.width,
                c.push.onset,
                c.survived,
                c.failed_at,
                c.fail_status,
                c.recovery,
                c.settled,
                c.cycle_period,
                c.final_deviation,
                c.change["R_t"],
                c.change["R_v"],
                c.change["R_e"],
                c.peak_deviation,
                c.mean_velocity,
            ]
            for c in results.sweep.cases
        ]
        paths.append(_write(out / "pulse_sweep.csv", cols, lines))
    cols = list(PushLimit.__dataclass_fields__)
    paths.append(_write(out / "push_limits.csv", cols, [[getattr(lim, c) for c in cols] for lim in results.limits]))
    return paths


def _write(path: Path, columns: list[str], lines: list[list[object]]) -> Path:
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        for line in lines:
            writer.writerow([_fmt(v) for v in line])
    return path


def summary_lines(results: RobustnessResults) -> list[str]:
    """A few lines for the terminal: Table 3 beside the paper, the sweep's survival, the push limits."""

    def rec(v: int | None) -> str:
        return "-" if v is None else str(v)

    def settled(r: Table3Row) -> str:
        if r.settled is None:
            return ""
        return f", settled {r.settled} (period {r.cycle_period}), final deviation {r.final_deviation:.2g}"

    lines = [
        f"robustness ({'quick' if results.quick else 'default'} protocol: {results.protocol.n_strides} strides, "
        f"push at the touchdown of stride {results.protocol.warmup}); total "
        f"{results.timings.get('total', float('nan')):.1f} s"
    ]
    for r in results.table3_rows():
        lines.append(
            f"  {r.direction} {r.disturbance:<24} {r.controller:<10} R_t {r.R_t:+7.1f} % (paper "
            f"{r.paper_R_t:+.0f}), R_v {r.R_v:+7.1f} % ({r.paper_R_v:+.0f}), R_e {r.R_e:+7.1f} % "
            f"({r.paper_R_e:+.0f}), recovery {rec(r.recovery)} ({rec(r.paper_recovery)}){settled(r)}, "
            f"{'survived' if r.survived else 'FAILED: ' + r.outcome}"
        )
    if results.sweep is not None:
        for name in results.sweep.controllers:
            surv = results.sweep.survival_map(name)
            elsewhere = results.sweep.settled_elsewhere(name)
            lines.append(
                f"  pulse sweep, {name}: {100 * float(np.mean(surv)):.0f} % of {len(results.sweep.grid)} "
                "pulses survived" + (f", {elsewhere} settled on another gait without recovering" if elsewhere else "")
            )
    for lim in results.limits:
        more = "+" if lim.failed_at is None else ""
        lines.append(
            f"  constant push {'+x' if lim.direction > 0 else '-x'}, {lim.controller}: survives "
            f"{100 * lim.survived_at:.1f}{more} % BW"
        )
    return lines


def run_robustness(
    out_dir: str | Path,
    quick: bool = False,
    n_jobs: int = 2,
    scheduler: str | None = None,
    *,
    controllers: Controllers = None,
    progress: bool = True,
) -> list[Path]:
    """Run :func:`compute_robustness` and write ``robustness.json``, the CSV tables (:func:`write_csv`)
    and the figures (PNG, :func:`sebic.report.robustness_figures.write_figures`) into ``out_dir``;
    returns the paths written. The command-line entry (``sebic robustness``); no typer here."""
    from sebic.report.robustness_figures import write_figures

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results = compute_robustness(controllers, quick, n_jobs=n_jobs, scheduler=scheduler, progress=progress)
    paths = [results.save(out / "robustness.json"), *write_csv(results, out)]
    paths += write_figures(results, out / "figures")
    if progress:
        for line in summary_lines(results):
            print(line, flush=True)
    return paths


__all__ = [
    "DEFAULT_PULSE_GRID",
    "DIRECTIONS",
    "NON_VANISHING_WIDTH",
    "PAPER_PUSHES",
    "PAPER_TABLE3",
    "PHASE3_WEIGHTS",
    "PUSH_CLOCK",
    "QUICK_PROTOCOL",
    "QUICK_PULSE_GRID",
    "REWARDS",
    "STEADY_DISTANCE",
    "CaseResult",
    "Push",
    "PushLimit",
    "PulseGrid",
    "PulseSweep",
    "RobustnessProtocol",
    "RobustnessResults",
    "RunSeries",
    "Start",
    "Table3Row",
    "bisect_constant_push",
    "case_metrics",
    "locomotion_status",
    "compute_robustness",
    "constant_push_limits",
    "paper_cases",
    "parallel_map",
    "period_distance",
    "reference_runs",
    "run_cases",
    "run_paper_cases",
    "run_pushes",
    "run_robustness",
    "settling",
    "simulate_runs",
    "state_distance",
    "summary_lines",
    "sweep_pulses",
    "table3",
    "table3_rows",
    "warm_start",
    "write_csv",
]
