"""Horizontal pushes at the hip: square pulses and a constant force, summed.

Times are absolute simulation time (s) for :meth:`Leg.rollout`, and time since the first
touchdown of a stride sequence for strides. Forces are in N (positive pushes forward, +x).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sebic.model import validation as check

#: The compiled model has room for this many square pulses.
MAX_PULSES = 4


@dataclass(frozen=True)
class SquarePulse:
    """A force ``amplitude`` (N) from ``onset`` (s) for ``width`` (s)."""

    amplitude: float
    width: float
    onset: float = 0.0

    def __post_init__(self) -> None:
        check.finite("SquarePulse", "amplitude", self.amplitude)
        check.positive("SquarePulse", "width", self.width)
        check.finite("SquarePulse", "onset", self.onset)


@dataclass(frozen=True)
class HipDisturbance:
    """A constant push (N) plus up to ``MAX_PULSES`` square pulses; the forces add."""

    constant: float = 0.0
    pulses: tuple[SquarePulse, ...] = ()

    def __post_init__(self) -> None:
        check.finite("HipDisturbance", "constant", self.constant)
        if len(self.pulses) > MAX_PULSES:
            raise ValueError(f"HipDisturbance.pulses: at most {MAX_PULSES} pulses, got {len(self.pulses)}")
        for p in self.pulses:
            if not isinstance(p, SquarePulse):
                raise ValueError(f"HipDisturbance.pulses must hold SquarePulse, got {type(p).__name__}")

    def __add__(self, other: HipDisturbance) -> HipDisturbance:
        return HipDisturbance(self.constant + other.constant, self.pulses + other.pulses)

    def force(self, t: np.ndarray | float) -> np.ndarray:
        """The force (N) at times ``t`` (s), NumPy, for plots and checks."""
        t = np.asarray(t, dtype=float)
        f = np.full_like(t, self.constant)
        for p in self.pulses:
            f = f + p.amplitude * ((t >= p.onset) & (t < p.onset + p.width))
        return f

    def vector(self) -> np.ndarray:
        """``[constant, (amplitude, onset, end) * MAX_PULSES]``, unused pulses zero, shape (1 + 3 MAX_PULSES,)."""
        out = np.zeros(1 + 3 * MAX_PULSES)
        out[0] = self.constant
        for i, p in enumerate(self.pulses):
            out[1 + 3 * i : 4 + 3 * i] = (p.amplitude, p.onset, p.onset + p.width)
        return out


DISTURBANCE_VECTOR_SIZE = 1 + 3 * MAX_PULSES
