"""Gaussian force pulses at the foot, the two ways of producing them, and the action bounds.

The action ``theta = [A_x, A_y, sigma_x, sigma_y, mu_x, mu_y]`` (paper order) defines
``F_x(t) = A_x exp(-sigma_x (t - mu_x)^2)`` and ``F_y(t) = A_y exp(-sigma_y (t - mu_y)^2)``, with
``t`` (s) from touchdown, ``A`` in N, ``sigma`` in 1/s^2 and ``mu`` in s. A pulse's full width at
half maximum is ``2 sqrt(ln 2 / sigma)``.

Actuation models (``ActuationParams.model``):

- ``"external"`` (the paper's): ``F_ag`` is an external force at the contact point, entering the
  dynamics as ``E^T F_ag``. Its power is ``F_ag . v_foot``: on a planted foot it does little work
  and mostly unloads the ground.
- ``"joint_torque"``: the same foot force made by joint torques ``tau = -J_q^T F_ag`` (``J_q`` the
  foot Jacobian's joint columns), a leg that pushes against the ground and does work while the
  foot is planted. The ground reaction then carries the force to the body.

Gating (``ActuationParams.gate``): ``"contact"`` (default) applies the pulses only while the foot
is in contact with the ground during the stride's stance (a discrete flag switched at located
contact events, so a bounce of the foot switches it off); ``"window"`` applies them from
touchdown for ``window`` seconds regardless of contact (in flight too).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sebic.model import validation as check

ACTION_NAMES = ("A_x", "A_y", "sigma_x", "sigma_y", "mu_x", "mu_y")
ACTUATION_MODELS = ("external", "joint_torque")
GATES = ("contact", "window")


def pulse_width(sigma: float | np.ndarray) -> float | np.ndarray:
    """Full width at half maximum (s) of ``exp(-sigma t^2)``."""
    return 2.0 * np.sqrt(math.log(2.0) / np.asarray(sigma, dtype=float))


def sigma_for_width(width: float) -> float:
    """The ``sigma`` (1/s^2) whose pulse has full width at half maximum ``width`` (s)."""
    return 4.0 * math.log(2.0) / width**2


@dataclass(frozen=True)
class ActionBounds:
    """Box bounds of the six action parameters, in ``ACTION_NAMES`` order and SI units.

    The single definition shared by the simulator, the optimiser and the RL environment (which
    maps ``[-1, 1]^6`` affinely onto it). The paper gives none. The default set is wide on
    purpose: amplitudes up to 4 kN and pulses down to 1.7 ms wide admit the short "kick-bounce"
    gaits that reach 1.5 m/s with the paper's literal actuation (DESIGN.md). ``hardware()`` is a
    set a designer would accept: |A| <= 1.5 kN, pulses at least 10 ms wide.
    """

    lower: tuple[float, ...] = (-2000.0, 0.0, 20.0, 20.0, 0.0, 0.0)
    upper: tuple[float, ...] = (2000.0, 4000.0, 1.0e6, 1.0e6, 0.3, 0.3)

    def __post_init__(self) -> None:
        lo = check.vector("ActionBounds.lower", self.lower, 6)
        hi = check.vector("ActionBounds.upper", self.upper, 6)
        for i, name in enumerate(ACTION_NAMES):
            if not lo[i] <= hi[i]:
                raise ValueError(f"ActionBounds: lower {name} {lo[i]} exceeds upper {hi[i]}")
        if lo[2] <= 0 or lo[3] <= 0:
            raise ValueError("ActionBounds: sigma_x and sigma_y lower bounds must be positive")

    @classmethod
    def hardware(cls, max_force: float = 1500.0, min_width: float = 0.010) -> ActionBounds:
        """Moderate peak force (N) and pulses at least ``min_width`` (s) wide."""
        s_max = sigma_for_width(min_width)
        return cls(lower=(-max_force, 0.0, 20.0, 20.0, 0.0, 0.0), upper=(max_force, max_force, s_max, s_max, 0.3, 0.3))

    @property
    def low(self) -> np.ndarray:
        return np.asarray(self.lower, dtype=float)

    @property
    def high(self) -> np.ndarray:
        return np.asarray(self.upper, dtype=float)

    def contains(self, theta: np.ndarray, tol: float = 1e-9) -> bool:
        theta = np.asarray(theta, dtype=float)
        return bool(np.all(theta >= self.low - tol) and np.all(theta <= self.high + tol))

    def clip(self, theta: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(theta, dtype=float), self.low, self.high)

    def to_unit(self, theta: np.ndarray) -> np.ndarray:
        """Physical action(s) ``(..., 6)`` to the scaled box ``[-1, 1]^6``."""
        span = np.where(self.high > self.low, self.high - self.low, 1.0)
        return 2.0 * (np.asarray(theta, dtype=float) - self.low) / span - 1.0

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Scaled action(s) in ``[-1, 1]^6`` (clipped to it first) to physical units."""
        u = np.clip(np.asarray(u, dtype=float), -1.0, 1.0)
        return self.low + (u + 1.0) * 0.5 * (self.high - self.low)


@dataclass(frozen=True)
class ActuationParams:
    """How the Gaussian pulses act: ``model``, ``gate`` and the gate ``window`` (s), plus the bounds."""

    model: str = "external"
    gate: str = "contact"
    window: float = 0.3
    bounds: ActionBounds = ActionBounds()

    def __post_init__(self) -> None:
        check.choice("ActuationParams", "model", self.model, ACTUATION_MODELS)
        check.choice("ActuationParams", "gate", self.gate, GATES)
        check.positive("ActuationParams", "window", self.window)
        if not isinstance(self.bounds, ActionBounds):
            raise ValueError("ActuationParams.bounds must be an ActionBounds")

    def vector(self) -> np.ndarray:
        """``[joint_torque (0/1), window_gate (0/1), window]``, shape (3,)."""
        return np.array([float(self.model == "joint_torque"), float(self.gate == "window"), self.window], dtype=float)


ACTUATION_VECTOR_SIZE = 3


def gaussian_force(t, theta):
    """``[F_x, F_y]`` (N) of the pulses at time ``t`` (s) since touchdown, before gating."""
    from casadi import exp, vertcat

    a_x, a_y, s_x, s_y, m_x, m_y = (theta[i] for i in range(6))
    return vertcat(a_x * exp(-s_x * (t - m_x) ** 2), a_y * exp(-s_y * (t - m_y) ** 2))
