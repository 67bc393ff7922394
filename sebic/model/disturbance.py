"""Horizontal pushes at the hip: square pulses and a constant force, summed.

Times are absolute simulation time (s) for :meth:`Leg.rollout`, and time since the first
touchdown of a stride sequence for strides. Forces are in N (positive pushes forward, +x).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from casadi import if_else, logic_and

from sebic.model import validation as check
from sebic.model.fields import FieldMap

#: The compiled model has room for this many square pulses.
MAX_PULSES = 4

#: One pulse's packed entries: amplitude (N), onset and end times (s).
PULSE_FIELDS: tuple[str, ...] = ("amplitude", "onset", "end")
#: Order of the packed disturbance vector (:meth:`HipDisturbance.vector`): the constant push (N),
#: then ``amplitude_i, onset_i, end_i`` for pulse slots ``i = 0 .. MAX_PULSES - 1``.
DISTURBANCE_FIELDS: tuple[str, ...] = (
    "constant",
    *(f"{name}_{i}" for i in range(MAX_PULSES) for name in PULSE_FIELDS),
)
DISTURBANCE = FieldMap(DISTURBANCE_FIELDS)
DISTURBANCE_VECTOR_SIZE = len(DISTURBANCE_FIELDS)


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
        """The packed push in ``DISTURBANCE_FIELDS`` order, unused pulse slots zero, shape
        (``DISTURBANCE_VECTOR_SIZE``,) = (1 + 3 MAX_PULSES,)."""
        values = dict.fromkeys(DISTURBANCE_FIELDS, 0.0)
        values["constant"] = self.constant
        for i, p in enumerate(self.pulses):
            values.update(zip(_slot(i), (p.amplitude, p.onset, p.onset + p.width), strict=True))
        return np.array(DISTURBANCE.pack(values), dtype=float)


def _slot(i: int) -> tuple[str, ...]:
    """Field names of pulse slot ``i``: ``("amplitude_i", "onset_i", "end_i")``."""
    return tuple(f"{name}_{i}" for name in PULSE_FIELDS)


def constant_push(dv):
    """The constant push (N) of a packed disturbance vector ``dv`` (NumPy or CasADi)."""
    return DISTURBANCE.of(dv)["constant"]


def pulse_slots(dv) -> list[tuple]:
    """``[(amplitude (N), onset (s), end (s))] * MAX_PULSES`` of a packed vector ``dv``; unused slots are 0."""
    d = DISTURBANCE.of(dv)
    return [d.get(*_slot(i)) for i in range(MAX_PULSES)]


def push_force(t, dv):
    """The horizontal hip push (N) at time ``t`` (s), CasADi: the constant plus the pulses on at ``t``
    (``onset <= t < end``)."""
    force = constant_push(dv)
    for amp, onset, end in pulse_slots(dv):
        force = force + if_else(logic_and(t >= onset, t < end), amp, 0)
    return force
