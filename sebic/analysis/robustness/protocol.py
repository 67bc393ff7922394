"""The robustness protocol's parts: pushes at the hip, the protocol's numbers, the paper's cases and
the pulse-sweep grid (the protocol is specified in docs/robustness.md)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sebic.control.rewards import PHASES
from sebic.model import HipDisturbance, SquarePulse
from sebic.model import validation as check
from sebic.model.serialisation import from_dict, to_dict

#: Clock (s, ``Leg.strides``' ``t0`` convention) at which every push starts; also the largest onset.
PUSH_CLOCK = 10.0
#: Width (s) standing for "forever" in a non-vanishing push (longer than any run).
NON_VANISHING_WIDTH = 1.0e6
#: ``distance_before`` (m) given to ``reward_terms``: far past the speed term's 1 m switch.
STEADY_DISTANCE = 1.0e3
#: ``R_t``'s weights ``(w_s, w_f, w_v, w_e)``: the paper's phase 3.
PHASE3_WEIGHTS: tuple[float, float, float, float] = tuple(float(w) for w in PHASES[3])
#: The rewards whose change is reported.
REWARDS: tuple[str, ...] = ("R_t", "R_v", "R_e")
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


def check_direction(owner: str, value: object) -> int:
    if isinstance(value, bool) or value not in DIRECTIONS:
        raise ValueError(f"{owner}: direction must be +1 (forward) or -1 (backward), got {value!r}")
    return int(value)


def nan_to_none(value: float | None) -> float | None:
    return None if value is None or (isinstance(value, float) and math.isnan(value)) else value


def none_to_nan(value: float | None) -> float:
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
    d = check_direction("paper_cases", direction)
    return tuple(Push.of_bw(d * frac, body_weight, width, onset, key) for key, (frac, width) in PAPER_PUSHES.items())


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
