"""CasADi functions of the leg's kinematics and dynamics terms (from the generated equations)."""

from __future__ import annotations

from functools import lru_cache

import casadi as ca

from sebic.model.generated import leg_equations as eqs


@lru_cache(maxsize=1)
def kinematics() -> dict[str, ca.Function]:
    """Functions of ``q`` (4,), ``v`` (4,) and the leg parameters ``p`` (6,), keyed by name.

    ``mass_matrix`` (4, 4), ``coriolis`` (4,), ``coriolis_matrix`` (4, 4), ``gravity`` (4,),
    ``contact_jacobian`` (2, 4), ``foot_position``/``foot_velocity``/``knee_position``/``com_position`` (2,).
    """
    q, v, p = ca.SX.sym("q", 4), ca.SX.sym("v", 4), ca.SX.sym("p", 6)
    return {
        "mass_matrix": ca.Function("D", [q, p], [eqs.mass_matrix(q, p)]),
        "coriolis": ca.Function("C", [q, v, p], [eqs.coriolis(q, v, p)]),
        "coriolis_matrix": ca.Function("Cmat", [q, v, p], [eqs.coriolis_matrix(q, v, p)]),
        "gravity": ca.Function("G", [q, p], [eqs.gravity(q, p)]),
        "contact_jacobian": ca.Function("E", [q, p], [eqs.contact_jacobian(q, p)]),
        "foot_position": ca.Function("foot", [q, p], [eqs.foot_position(q, p)]),
        "foot_velocity": ca.Function("foot_vel", [q, v, p], [eqs.foot_velocity(q, v, p)]),
        "knee_position": ca.Function("knee", [q, p], [eqs.knee_position(q, p)]),
        "com_position": ca.Function("com", [q, p], [eqs.com_position(q, p)]),
    }


@lru_cache(maxsize=64)
def mapped(fn: ca.Function, n: int) -> ca.Function:
    """``fn`` evaluated column-wise over ``n`` columns (cached: building a map is not free)."""
    return fn if n == 1 else fn.map(n)
