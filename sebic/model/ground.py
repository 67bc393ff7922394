"""Geyer & Herr (2010) soft ground: a nonlinear spring-damper with stick/slip friction.

Penetration ``delta = -y_foot`` (m) when positive. Vertical force
``F_y = k_y delta (1 - ydot / v_y_max)`` while ``ydot < v_y_max``, else 0: the ground never pulls,
and the force is continuous at touchdown and liftoff. Horizontal force:

- sliding: ``F_x = -s mu_slide F_y`` with ``s`` the sliding direction (+1 forward, -1 back);
- sticking to an anchor ``x0``: ``F_x = -k_x dx (1 + sign(dx) xdot / v_x_max)``, ``dx = x_foot - x0``.

The stick/slide mode, the anchor and the sliding direction are discrete state, changed only at
events between integration steps (:mod:`sebic.model.hybrid_step`): slide to stick when
``|xdot|`` falls below ``v_limit`` (the anchor is set there); stick to slide when
``|F_x| > mu_stick F_y``; each contact starts sliding (or sticks at once if ``|xdot| < v_limit``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from casadi import fmax, if_else, sign, sqrt

from sebic.model import validation as check
from sebic.model.fields import FieldMap

#: Order of the packed ground vector (:meth:`GroundParams.vector`): N/m, N/m, m/s, m/s, -, -, m/s.
GROUND_FIELDS: tuple[str, ...] = ("k_y", "k_x", "v_y_max", "v_x_max", "mu_slide", "mu_stick", "v_limit")
GROUND = FieldMap(GROUND_FIELDS)
GROUND_VECTOR_SIZE = len(GROUND_FIELDS)


@dataclass(frozen=True)
class GroundParams:
    """Soft-ground constants. Velocities in m/s, stiffnesses in N/m.

    Published constants (Geyer & Herr 2010) by default. The stiffnesses are scaled to the body:
    ``k_y = BW / static_penetration`` (body weight compresses the ground ``static_penetration``,
    1 cm) and ``k_x = BW / horizontal_deflection`` (0.1 m); set ``k_y``/``k_x`` to override.
    """

    v_y_max: float = 0.03
    v_x_max: float = 0.03
    mu_slide: float = 0.8
    mu_stick: float = 0.9
    v_limit: float = 0.01
    static_penetration: float = 0.01
    horizontal_deflection: float = 0.1
    k_y: float | None = None
    k_x: float | None = None

    def __post_init__(self) -> None:
        for name in ("v_y_max", "v_x_max", "v_limit", "static_penetration", "horizontal_deflection"):
            check.positive("GroundParams", name, getattr(self, name))
        for name in ("mu_slide", "mu_stick"):
            check.non_negative("GroundParams", name, getattr(self, name))
        for name in ("k_y", "k_x"):
            if getattr(self, name) is not None:
                check.positive("GroundParams", name, getattr(self, name))
        if self.mu_stick < self.mu_slide:
            raise ValueError("GroundParams.mu_stick must be >= mu_slide")

    def stiffness(self, body_weight: float) -> tuple[float, float]:
        """``(k_y, k_x)`` in N/m for a leg of the given body weight (N)."""
        k_y = self.k_y if self.k_y is not None else body_weight / self.static_penetration
        k_x = self.k_x if self.k_x is not None else body_weight / self.horizontal_deflection
        return k_y, k_x

    def vector(self, body_weight: float) -> np.ndarray:
        """The packed constants in ``GROUND_FIELDS`` order, shape (``GROUND_VECTOR_SIZE``,)."""
        k_y, k_x = self.stiffness(body_weight)
        values = {n: getattr(self, n) for n in GROUND_FIELDS if n not in ("k_y", "k_x")}
        return np.array(GROUND.pack({**values, "k_y": k_y, "k_x": k_x}), dtype=float)


def vertical_force(y_foot, vy_foot, gp):
    """``F_y >= 0`` (N)."""
    k_y, v_y_max = GROUND.of(gp).get("k_y", "v_y_max")
    return k_y * fmax(-y_foot, 0) * fmax(1 - vy_foot / v_y_max, 0)


def horizontal_force(x_foot, vx_foot, f_y, stick, anchor, direction, gp):
    """``F_x`` (N) for the discrete mode ``stick`` (1 stick, 0 slide), ``anchor`` (m), ``direction`` (+-1)."""
    k_x, v_x_max, mu_slide = GROUND.of(gp).get("k_x", "v_x_max", "mu_slide")
    dx = x_foot - anchor
    f_stick = -k_x * dx * (1 + sign(dx) * vx_foot / v_x_max)
    f_slide = -direction * mu_slide * f_y
    return if_else(stick > 0.5, f_stick, f_slide)


def smooth_max0(a, eps):
    """A smooth ``max(a, 0)``: ``(a + sqrt(a^2 + eps^2)) / 2`` (within ``eps / 2`` of it)."""
    return (a + sqrt(a**2 + eps**2)) / 2


def vertical_force_smooth(y_foot, vy_foot, gp, eps=1e-3):
    """Smoothed :func:`vertical_force` for gradient-based optimisation (the clip of
    ``1 - ydot / v_y_max`` at zero becomes :func:`smooth_max0` with width ``eps``); exact otherwise.
    Valid while the foot is in the ground (``y_foot <= 0``), as in a collocated stance."""
    k_y, v_y_max = GROUND.of(gp).get("k_y", "v_y_max")
    return k_y * (-y_foot) * smooth_max0(1 - vy_foot / v_y_max, eps)


def stick_force_smooth(dx, vx_foot, gp, eps=1e-4):
    """Smoothed sticking force: ``sign(dx)`` becomes ``dx / sqrt(dx^2 + eps^2)`` (``eps`` in m)."""
    k_x, v_x_max = GROUND.of(gp).get("k_x", "v_x_max")
    return -k_x * dx * (1 + dx / sqrt(dx**2 + eps**2) * vx_foot / v_x_max)
