"""The leg's continuous dynamics as CasADi expressions, assembled from the generated equations.

``D(q) v' + C(q, v) + G(q) = E^T F_pg + tau_ag + tau_passive + [0, 0, F_dist, f_v]``, with
``tau_ag`` the actuation model's generalised force of the gated pulse ``F_ag``
(:func:`sebic.model.actuation.generalised_force`: ``E^T F_ag`` for the paper's external actuation,
``[-J_q^T F_ag, 0, 0]`` for ``joint_torque``). All functions take the packed state and parameters of
:mod:`sebic.model.layout` and return SX expressions.
"""

from __future__ import annotations

import casadi as ca

from sebic.model.actuation import ACTUATION, gaussian_force, generalised_force
from sebic.model.disturbance import push_force
from sebic.model.generated import leg_equations as eqs
from sebic.model.ground import horizontal_force, vertical_force
from sebic.model.hip_surface import hip_surface_force
from sebic.model.layout import NX, P, S, Z
from sebic.model.passive import passive_torque, spring_energy


def disturbance_force(t_mid, P_):
    """Horizontal hip push (N) at time ``t_mid``; pulses switch only at step boundaries."""
    return push_force(t_mid, P_[P["disturbance"]])


def forces(x, d, theta, P_, t, t_mid):
    """Forces on the leg for state ``x`` (8,) and discrete state ``d`` (the full ``z``).

    Returns a dict of SX: ``ground`` (2,) F_pg, ``actuation`` (2,) gated F_ag, ``f_v``,
    ``disturbance`` (N), ``tau`` (4,) the total generalised force, ``foot`` and ``foot_vel`` (2,).
    """
    q, v = x[0:4], x[4:8]
    leg = P_[P["leg"]]
    gp = P_[P["ground"]]
    ap = ACTUATION.of(P_[P["actuation"]])
    foot = eqs.foot_position(q, leg)
    foot_vel = eqs.foot_velocity(q, v, leg)
    E = eqs.contact_jacobian(q, leg)

    on_ground = ca.logic_and(d[Z["phase"]] < 0.5, P_[S["ground_on"]] > 0.5)
    f_y = ca.if_else(on_ground, vertical_force(foot[1], foot_vel[1], gp), 0)
    f_x = horizontal_force(foot[0], foot_vel[0], f_y, d[Z["stick"]], d[Z["anchor"]], d[Z["direction"]], gp)
    f_x = ca.if_else(on_ground, f_x, 0)
    ground = ca.vertcat(f_x, f_y)

    tau_clock = t - d[Z["t_touchdown"]]
    window_gate = ap["window_gate"] > 0.5
    in_window = t_mid - d[Z["t_touchdown"]] < ap["window"]
    contact_on = ca.logic_and(d[Z["contact"]] > 0.5, d[Z["lifted"]] < 0.5)
    gate = ca.if_else(window_gate, in_window, contact_on)
    actuation = ca.if_else(gate, gaussian_force(tau_clock, theta), ca.DM.zeros(2))

    tau_act = generalised_force(ap["model"], E, actuation)
    f_v = hip_surface_force(q[3], v[3], P_[P["surface"]])
    f_dist = disturbance_force(t_mid, P_)
    tau = E.T @ ground + tau_act + passive_torque(q, v, P_[P["passive"]]) + ca.vertcat(0, 0, f_dist, f_v)
    return {
        "ground": ground,
        "actuation": actuation,
        "f_v": f_v,
        "disturbance": f_dist,
        "tau": tau,
        "tau_actuation": tau_act,
        "foot": foot,
        "foot_vel": foot_vel,
    }


def _inv2(M):
    det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    return ca.vertcat(ca.horzcat(M[1, 1], -M[0, 1]), ca.horzcat(-M[1, 0], M[0, 0])) / det


def solve_inertia(D, b):
    """``D^-1 b`` for the 4x4 inertia by 2x2 blocks (joints, hip), via the Schur complement.

    Exact for any invertible D with an invertible hip block (here ``(m1 + m2) I``); a quarter of
    the operations of a general symbolic 4x4 solve.
    """
    A, B, Cb, Dd = D[0:2, 0:2], D[0:2, 2:4], D[2:4, 0:2], D[2:4, 2:4]
    Dd_inv = _inv2(Dd)
    schur = A - B @ Dd_inv @ Cb
    b1, b2 = b[0:2, :], b[2:4, :]
    a1 = _inv2(schur) @ (b1 - B @ (Dd_inv @ b2))
    a2 = Dd_inv @ (b2 - Cb @ a1)
    return ca.vertcat(a1, a2)


def magnitude(force):
    """``|force|``, with derivative 0 (not 0/0) where the force vanishes (a gated-off actuator)."""
    sq = ca.sumsqr(force)
    return ca.if_else(sq > 0, ca.sqrt(sq), 0)


def continuous_rhs(xc, d, theta, P_, t, t_mid):
    """Time derivative (11,) of ``[x, int |F_ag|, int f_v, actuator work]`` with ``d`` held fixed."""
    x = xc[0:NX]
    q, v = x[0:4], x[4:8]
    leg = P_[P["leg"]]
    f = forces(x, d, theta, P_, t, t_mid)
    D = eqs.mass_matrix(q, leg)
    rhs = f["tau"] - eqs.coriolis(q, v, leg) - eqs.gravity(q, leg)
    accel = solve_inertia(D, rhs)
    power = ca.dot(f["tau_actuation"], v)
    return ca.vertcat(v, accel, magnitude(f["actuation"]), f["f_v"], power)


def energy(x, P_):
    """``(kinetic, potential)`` (J): potential is gravity plus both springs."""
    q, v = x[0:4], x[4:8]
    leg = P_[P["leg"]]
    kinetic = eqs.kinetic_energy(q, v, leg)
    potential = eqs.gravity_energy(q, leg) + spring_energy(q, P_[P["passive"]])
    return kinetic, potential
