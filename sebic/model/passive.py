"""Passive joint springs and dampers: ``tau_passive = [F_c + F_b]`` on the hip and knee.

The hip spring acts on the absolute thigh angle (the hip frame does not rotate), the knee spring
on the relative knee angle. Two spring families:

- ``"linear"``: ``tau = -K (theta - theta_rest)``;
- ``"stiffening"``: ``tau = -K (e + c e^3)`` with ``e = theta - theta_rest`` and ``c`` (rad^-2) the
  cubic coefficient, a hardening spring that equals the linear one for small deflections.

Dampers are linear: ``tau = -b omega``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from casadi import vertcat

from sebic.model import validation as check
from sebic.model.fields import FieldMap

SPRING_FAMILIES = ("linear", "stiffening")

#: Order of the packed passive vector (:meth:`PassiveParams.vector`): N m/rad, N m s/rad, rad, rad^-2.
PASSIVE_FIELDS: tuple[str, ...] = (
    "k_hip",
    "k_knee",
    "b_hip",
    "b_knee",
    "rest_hip",
    "rest_knee",
    "cubic_hip",
    "cubic_knee",
)
PASSIVE = FieldMap(PASSIVE_FIELDS)
PASSIVE_VECTOR_SIZE = len(PASSIVE_FIELDS)


@dataclass(frozen=True)
class PassiveParams:
    """Joint springs (N m/rad) and dampers (N m s/rad); paper values by default.

    Rest angles are not given by the paper. Defaults: the thigh's spring rests with the thigh
    pointing straight down (``-pi/2``), the knee's with the knee flexed by 0.35 rad (20 deg, the
    shank rotated backwards, as a human knee flexes), so that the leg is never singular at rest
    and a foot force along the leg has a knee moment to push against.
    """

    k_hip: float = 100.0
    k_knee: float = 50.0
    b_hip: float = 2.0
    b_knee: float = 5.0
    rest_hip: float = -math.pi / 2
    rest_knee: float = -0.35
    spring: str = "linear"
    cubic_hip: float = 0.0
    cubic_knee: float = 0.0

    def __post_init__(self) -> None:
        for name in ("k_hip", "k_knee", "b_hip", "b_knee", "cubic_hip", "cubic_knee"):
            check.non_negative("PassiveParams", name, getattr(self, name))
        for name in ("rest_hip", "rest_knee"):
            check.finite("PassiveParams", name, getattr(self, name))
        check.choice("PassiveParams", "spring", self.spring, SPRING_FAMILIES)
        if self.spring == "linear" and (self.cubic_hip or self.cubic_knee):
            raise ValueError("PassiveParams.cubic_hip/cubic_knee need spring='stiffening'")

    def vector(self) -> np.ndarray:
        """The packed constants in ``PASSIVE_FIELDS`` order, shape (``PASSIVE_VECTOR_SIZE``,).

        The cubic coefficients are packed as 0 for a ``"linear"`` spring."""
        values = {n: getattr(self, n) for n in PASSIVE_FIELDS}
        if self.spring != "stiffening":
            values["cubic_hip"] = values["cubic_knee"] = 0.0
        return np.array(PASSIVE.pack(values), dtype=float)


def passive_torque(q, v, pp):
    """Generalised passive force (4,) from the packed ``PassiveParams.vector()`` ``pp``."""
    p = PASSIVE.of(pp)
    e_h = q[0] - p["rest_hip"]
    e_k = q[1] - p["rest_knee"]
    k_h, k_k, b_h, b_k, c_h, c_k = p.get("k_hip", "k_knee", "b_hip", "b_knee", "cubic_hip", "cubic_knee")
    tau_h = -k_h * (e_h + c_h * e_h**3) - b_h * v[0]
    tau_k = -k_k * (e_k + c_k * e_k**3) - b_k * v[1]
    return vertcat(tau_h, tau_k, 0, 0)


def spring_energy(q, pp):
    """Potential energy stored in both springs (J)."""
    p = PASSIVE.of(pp)
    e_h = q[0] - p["rest_hip"]
    e_k = q[1] - p["rest_knee"]
    k_h, k_k, c_h, c_k = p.get("k_hip", "k_knee", "cubic_hip", "cubic_knee")
    return k_h * (e_h**2 / 2 + c_h * e_h**4 / 4) + k_k * (e_k**2 / 2 + c_k * e_k**4 / 4)
