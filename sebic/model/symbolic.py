"""Lagrangian derivation of the planar two-link leg (SymPy).

This module is the single symbolic source of the leg's equations of motion. Everything numerical
in sebic is generated from :func:`derive`; nothing is typed by hand.

Coordinates (docs/design.md, "Conventions"): ``q = [theta_hip, theta_knee, x, y]`` with ``(x, y)`` the massless hip
point, ``theta_hip`` the thigh's absolute angle from +x (counter-clockwise positive) and
``theta_knee`` the shank's angle relative to the thigh; ``v = dq/dt``. Links are uniform bars of
width ``d`` with their centres of mass at mid-length and inertia ``m (l^2 + d^2) / 12``.

The equations are ``D(q) v' + C(q, v) + G(q) = tau``, where ``C`` is the Coriolis/centrifugal
vector ``C = Cmat(q, v) v`` built from Christoffel symbols, so that ``Ddot - 2 Cmat`` is skew.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

#: Names of the physical parameters appearing in the equations, in the order used everywhere.
PARAM_NAMES: tuple[str, ...] = ("m1", "m2", "l1", "l2", "d", "g")


@dataclass(frozen=True)
class LegEquations:
    """The leg's symbolic equations of motion and kinematics.

    Attributes are SymPy matrices (column vectors for vectors) in the symbols ``q``, ``v`` and
    ``params``. Shapes: ``D`` (4, 4), ``C`` (4, 1), ``Cmat`` (4, 4), ``G`` (4, 1), ``E`` (2, 4),
    ``foot_position``/``foot_velocity``/``knee_position`` (2, 1), ``com_position`` (2, 1).
    """

    q: sp.Matrix
    v: sp.Matrix
    params: dict[str, sp.Symbol]
    D: sp.Matrix
    C: sp.Matrix
    Cmat: sp.Matrix
    G: sp.Matrix
    E: sp.Matrix
    foot_position: sp.Matrix
    foot_velocity: sp.Matrix
    knee_position: sp.Matrix
    com_position: sp.Matrix
    kinetic_energy: sp.Expr
    potential_energy: sp.Expr
    lagrangian: sp.Expr


def symbols() -> tuple[sp.Matrix, sp.Matrix, dict[str, sp.Symbol]]:
    """The coordinate, velocity and parameter symbols: ``(q, v, params)``."""
    q = sp.Matrix(sp.symbols("theta_hip theta_knee x y", real=True))
    v = sp.Matrix(sp.symbols("omega_hip omega_knee v_x v_y", real=True))
    params = {name: sp.Symbol(name, positive=True) for name in PARAM_NAMES}
    return q, v, params


@lru_cache(maxsize=1)
def derive() -> LegEquations:
    """Derive the equations of motion from the Lagrangian ``L = T - V`` (cached)."""
    q, v, p = symbols()
    th, tk, x, y = q
    m1, m2, l1, l2, d, g = (p[n] for n in PARAM_NAMES)

    def rot(angle: sp.Expr) -> sp.Matrix:
        return sp.Matrix([sp.cos(angle), sp.sin(angle)])

    hip = sp.Matrix([x, y])
    knee = hip + l1 * rot(th)
    foot = knee + l2 * rot(th + tk)
    c1 = hip + l1 / 2 * rot(th)
    c2 = knee + l2 / 2 * rot(th + tk)
    inertia1 = m1 * (l1**2 + d**2) / 12
    inertia2 = m2 * (l2**2 + d**2) / 12

    def velocity(point: sp.Matrix) -> sp.Matrix:
        return point.jacobian(q) * v

    vc1, vc2 = velocity(c1), velocity(c2)
    omega1, omega2 = v[0], v[0] + v[1]
    kinetic = sp.Rational(1, 2) * (
        m1 * (vc1.T * vc1)[0] + m2 * (vc2.T * vc2)[0] + inertia1 * omega1**2 + inertia2 * omega2**2
    )
    potential = g * (m1 * c1[1] + m2 * c2[1])
    kinetic = sp.expand(sp.trigsimp(sp.expand(kinetic)))

    D = sp.hessian(kinetic, list(v)).applyfunc(lambda e: sp.simplify(sp.trigsimp(e)))
    n = len(q)
    # Christoffel symbols of the first kind: Cmat[i, j] = sum_k c_ijk v_k.
    Cmat = sp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            Cmat[i, j] = sp.simplify(
                sum(
                    sp.Rational(1, 2) * (D[i, j].diff(q[k]) + D[i, k].diff(q[j]) - D[j, k].diff(q[i])) * v[k]
                    for k in range(n)
                )
            )
    C = (Cmat * v).applyfunc(lambda e: sp.simplify(sp.factor_terms(sp.expand(e))))
    G = sp.Matrix([potential]).jacobian(q).T.applyfunc(sp.simplify)
    E = foot.jacobian(q).applyfunc(sp.simplify)
    com = ((m1 * c1 + m2 * c2) / (m1 + m2)).applyfunc(sp.simplify)
    return LegEquations(
        q=q,
        v=v,
        params=p,
        D=D,
        C=C,
        Cmat=Cmat,
        G=G,
        E=E,
        foot_position=foot,
        foot_velocity=(E * v).applyfunc(sp.simplify),
        knee_position=knee,
        com_position=com,
        kinetic_energy=kinetic,
        potential_energy=sp.expand(potential),
        lagrangian=kinetic - potential,
    )
