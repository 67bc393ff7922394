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

from sebic.model import validation as check

SPRING_FAMILIES = ("linear", "stiffening")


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
        """``[k_hip, k_knee, b_hip, b_knee, rest_hip, rest_knee, cubic_hip, cubic_knee]``, shape (8,)."""
        cubic = (self.cubic_hip, self.cubic_knee) if self.spring == "stiffening" else (0.0, 0.0)
        return np.array(
            [self.k_hip, self.k_knee, self.b_hip, self.b_knee, self.rest_hip, self.rest_knee, *cubic], dtype=float
        )


PASSIVE_VECTOR_SIZE = 8


def passive_torque(q, v, pp):
    """Generalised passive force (4,) from the packed ``PassiveParams.vector()`` ``pp``."""
    from casadi import vertcat

    k_h, k_k, b_h, b_k, r_h, r_k, c_h, c_k = (pp[i] for i in range(PASSIVE_VECTOR_SIZE))
    e_h = q[0] - r_h
    e_k = q[1] - r_k
    tau_h = -k_h * (e_h + c_h * e_h**3) - b_h * v[0]
    tau_k = -k_k * (e_k + c_k * e_k**3) - b_k * v[1]
    return vertcat(tau_h, tau_k, 0, 0)


def spring_energy(q, pp):
    """Potential energy stored in both springs (J)."""
    k_h, k_k, _, _, r_h, r_k, c_h, c_k = (pp[i] for i in range(PASSIVE_VECTOR_SIZE))
    e_h = q[0] - r_h
    e_k = q[1] - r_k
    return k_h * (e_h**2 / 2 + c_h * e_h**4 / 4) + k_k * (e_k**2 / 2 + c_k * e_k**4 / 4)
