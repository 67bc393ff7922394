"""Rigid-body parameters of the two-link leg."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sebic.model import validation as check
from sebic.model.fields import FieldMap
from sebic.model.symbolic import PARAM_NAMES

#: Order of the packed leg vector (:meth:`LegParams.vector`, the generated equations' order):
#: kg, kg, m, m, m, m/s^2.
LEG = FieldMap(PARAM_NAMES)


def body_weight(lp):
    """``BW = (m1 + m2) g`` (N) of a packed leg vector ``lp`` (NumPy or CasADi)."""
    m1, m2, g = LEG.of(lp).get("m1", "m2", "g")
    return (m1 + m2) * g


@dataclass(frozen=True)
class LegParams:
    """Masses (kg), lengths (m) and gravity (m/s^2) of the leg; paper values by default.

    ``d`` is the bar width used in the link inertia ``m (l^2 + d^2) / 12``. The paper uses it but
    never gives it; 0.05 m (a 5 cm tube) is sebic's choice. Its effect is small: it adds
    ``m d^2 / 12`` (about 1 % of the thigh's inertia about its centre).
    """

    m1: float = 5.0
    m2: float = 2.0
    l1: float = 0.52
    l2: float = 0.40
    d: float = 0.05
    g: float = 9.81

    def __post_init__(self) -> None:
        for name in PARAM_NAMES:
            check.positive("LegParams", name, getattr(self, name))

    @property
    def mass(self) -> float:
        """Total mass ``m1 + m2`` (kg)."""
        return self.m1 + self.m2

    @property
    def body_weight(self) -> float:
        """``BW = (m1 + m2) g`` (N)."""
        return self.mass * self.g

    def vector(self) -> np.ndarray:
        """``[m1, m2, l1, l2, d, g]``, the order of the generated equations, shape (6,)."""
        return np.array([getattr(self, n) for n in PARAM_NAMES], dtype=float)
