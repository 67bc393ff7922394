"""One step of the hybrid simulator, with located events, as a CasADi function.

A step advances the packed state ``z`` (:mod:`sebic.model.layout`) by at most ``h`` with one
classical RK4 step of the continuous dynamics, the discrete state held fixed. The step size follows
the phase: ``h_ground`` while the foot is on or near the ground (stiff), ``h_air`` in flight.

Events. Time events (disturbance pulse edges, the actuation window's end, the rollout's end) end a
step exactly on the edge. State events are zero crossings of guard functions, each active only in
some discrete states:

====  ===============  ===================  =============================================
 k    event            guard (crossed <= 0)  transition
====  ===============  ===================  =============================================
 0    touchdown        y_foot               ground phase, contact starts; ends a stride
 1    contact off      -y_foot              contact ends (actuation gate closes)
 2    contact on       y_foot               contact starts again (a bounce)
 3    slide -> stick   s xdot - v_lim a     stick, anchor at the foot (s direction, a armed)
 4    stick -> slide   mu_st F_y - |F_x|    slide in the direction the anchor spring was held
====  ===============  ===================  =============================================

When a guard changes sign over the trial step, the crossing is located by five Illinois
(regula falsi) iterations of partial RK4 steps and the step ends just past it, where the
transition is applied. A guard already violated at a step's start is applied at once (zero-length
step). Contact starts sliding, or sticking at once when ``|xdot| < v_limit``.

Liftoff rule (robust to chatter): the stance of a stride ends, and the stride's flight begins,
only when the foot is out of contact and has risen above ``clearance``. Bounces below that height
stay part of the stance. The stride ends at the first touchdown after that (event 0).

Metrics, updated when a step finishes (the floor is ``grf_floor`` BW):

- ``peak_grf``, ``peak_friction``: the contact force, ground plus the pulse where the actuation
  model puts it on the contact (``contact_pulse``), sampled at step ends after the transition.
- ``peak_ground_force``, ``ground_friction``: the ground force alone, sampled at step ends and at
  each step's left limit (its end with the step's own discrete state), so a located event's
  instant counts: at a stick -> slide event the friction reaches ``mu_stick``. The friction demand
  also counts the instants where the vertical force crosses the floor (both parts interpolated
  linearly within the step): as a sticking foot unloads, ``|F_x| / F_y`` climbs steeply towards
  the crossing, and the step-end samples alone can miss up to ``mu_stick - mu_slide`` of it.
- ``bearing_time``: time with the ground's vertical force above the floor, its crossings
  interpolated linearly between the step's start and its left limit.
- ``slip_load``: the largest vertical ground force at a stick -> slide event (the slip's left
  limit), 0 if the foot never slips out of sticking.
- ``stick_friction``: ``ground_friction`` over the samples where the foot sticks. While it slides
  the ratio is ``mu_slide`` exactly, so ``ground_friction`` is the larger of the two.
"""

from __future__ import annotations

import casadi as ca

from sebic.model.actuation import ACTUATION, contact_pulse
from sebic.model.body import body_weight
from sebic.model.disturbance import pulse_slots
from sebic.model.dynamics import continuous_rhs, forces, magnitude, solve_inertia
from sebic.model.generated import leg_equations as eqs
from sebic.model.ground import GROUND
from sebic.model.layout import N_CONTINUOUS, NP, NX, NZ, P, S, Status, Z

N_EVENTS = 5
_ILLINOIS_ITERATIONS = 5
_BIG = 1e9


def _rk4(xc, d, theta, P_, t, h, t_mid):
    def f(xx, tt):
        return continuous_rhs(xx, d, theta, P_, tt, t_mid)

    k1 = f(xc, t)
    k2 = f(xc + h / 2 * k1, t + h / 2)
    k3 = f(xc + h / 2 * k2, t + h / 2)
    k4 = f(xc + h * k3, t + h)
    return xc + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _guards(xc, d, theta, P_, t, t_mid):
    """Guard values (N_EVENTS,); inactive guards are +1."""
    x = xc[0:NX]
    f = forces(x, d, theta, P_, t, t_mid)
    y_f, xd_f = f["foot"][1], f["foot_vel"][0]
    mu_stick, v_limit = GROUND.of(P_[P["ground"]]).get("mu_stick", "v_limit")
    ground_on = P_[S["ground_on"]] > 0.5
    air = ca.logic_and(d[Z["phase"]] > 0.5, ground_on)
    ground_phase = ca.logic_and(d[Z["phase"]] < 0.5, ground_on)
    in_contact = ca.logic_and(ground_phase, d[Z["contact"]] > 0.5)
    no_contact = ca.logic_and(ground_phase, d[Z["contact"]] < 0.5)
    sliding = ca.logic_and(in_contact, d[Z["stick"]] < 0.5)
    sticking = ca.logic_and(in_contact, d[Z["stick"]] > 0.5)
    g_slide = d[Z["direction"]] * xd_f - v_limit * d[Z["armed"]]
    g_stick = mu_stick * f["ground"][1] - ca.fabs(f["ground"][0])
    return ca.vertcat(
        ca.if_else(air, y_f, 1),
        ca.if_else(in_contact, -y_f, 1),
        ca.if_else(no_contact, y_f, 1),
        ca.if_else(sliding, g_slide, 1),
        ca.if_else(sticking, g_stick, 1),
    )


def _start_contact(z, xc, P_):
    """Discrete state for a contact that starts now: slide, or stick if the foot is (nearly) still."""
    leg = P_[P["leg"]]
    foot = eqs.foot_position(xc[0:4], leg)
    xd = eqs.foot_velocity(xc[0:4], xc[4:8], leg)[0]
    v_limit = GROUND.of(P_[P["ground"]])["v_limit"]
    slow = ca.fabs(xd) < v_limit
    z = _set(z, "contact", 1)
    z = _set(z, "stick", ca.if_else(slow, 1, 0))
    z = _set(z, "anchor", foot[0])
    z = _set(z, "direction", ca.if_else(xd >= 0, 1, -1))
    return _set(z, "armed", ca.if_else(slow, 0, 1))


def _set(z, name, value):
    i = Z[name]
    return ca.vertcat(z[0:i], value, z[i + 1 :])


def _transition(z, xc, k, theta, P_, t_mid):
    """Apply the transition of event ``k`` (symbolic index) to the discrete part of ``z``."""
    leg = P_[P["leg"]]
    foot = eqs.foot_position(xc[0:4], leg)
    t = z[Z["t"]]
    stride_mode = P_[S["stride_mode"]] > 0.5

    # 0: touchdown
    z0 = _start_contact(_set(z, "phase", 0), xc, P_)
    done = ca.logic_and(stride_mode, z[Z["lifted"]] > 0.5)
    z0 = _set(z0, "status", ca.if_else(done, float(Status.OK), z[Z["status"]]))
    z0 = _set(z0, "t_touchdown", ca.if_else(stride_mode, z[Z["t_touchdown"]], t))
    z0 = _set(z0, "lifted", ca.if_else(stride_mode, z[Z["lifted"]], 0))
    # 1: contact off
    z1 = _set(_set(_set(z, "contact", 0), "stick", 0), "t_contact_end", t)
    # 2: contact on (a bounce)
    z2 = _start_contact(z, xc, P_)
    # 3: slide -> stick
    z3 = _set(_set(z, "stick", 1), "anchor", foot[0])
    # 4: stick -> slide, in the direction the anchor spring was stretched; with no stretch (a stick
    # that ended at once, e.g. an unloaded foot) the way the foot moves, so the modes cannot chatter.
    dx = foot[0] - z[Z["anchor"]]
    xd = eqs.foot_velocity(xc[0:4], xc[4:8], leg)[0]
    way = ca.if_else(dx != 0, dx, ca.if_else(xd != 0, xd, -z[Z["direction"]]))
    z4 = _set(_set(_set(z, "stick", 0), "direction", ca.if_else(way >= 0, 1, -1)), "armed", 0)

    out = ca.if_else(k < 0.5, z0, ca.if_else(k < 1.5, z1, ca.if_else(k < 2.5, z2, ca.if_else(k < 3.5, z3, z4))))
    return _set(out, "events", z[Z["events"]] + 1)


def _friction(force, floor):
    """``|F_x| / F_y`` (1) of a contact force ``force`` (2,) N where ``F_y > floor`` (N), else 0."""
    return ca.if_else(force[1] > floor, ca.fabs(force[0]) / ca.fmax(force[1], 1e-12), 0)


def _floor_crossing_friction(g0, g1, floor):
    """``|F_x| / F_y`` (1) where the force, linear from ``g0`` to ``g1`` (2,) N over a step, crosses
    ``F_y = floor`` (N); 0 if it does not cross."""
    a, b = g0[1] > floor, g1[1] > floor
    crosses = ca.logic_or(ca.logic_and(a, ca.logic_not(b)), ca.logic_and(ca.logic_not(a), b))
    lam = (g0[1] - floor) / ca.if_else(crosses, g0[1] - g1[1], 1)
    return ca.if_else(crosses, ca.fabs(g0[0] + lam * (g1[0] - g0[0])) / floor, 0)


def _time_above(g0, g1, dt):
    """Time (s) of a step of length ``dt`` (s) with ``g > 0``, ``g`` linear from ``g0`` to ``g1``.

    The vertical ground force is continuous in time (events switch only the horizontal force and the
    gate), so a crossing of the floor inside a step is interpolated between the step's two ends.
    """
    above0, above1 = g0 > 0, g1 > 0
    partial = dt * (ca.fmax(g0, 0) + ca.fmax(g1, 0)) / ca.fmax(ca.fabs(g0 - g1), 1e-300)
    return ca.if_else(ca.logic_and(above0, above1), dt, ca.if_else(ca.logic_or(above0, above1), partial, 0))


def _first(values):
    """``(min, argmin)`` of a column vector, as SX."""
    best, arg = values[0], ca.SX(0)
    for i in range(1, values.shape[0]):
        better = values[i] < best
        arg = ca.if_else(better, i, arg)
        best = ca.if_else(better, values[i], best)
    return best, arg


def _symbols():
    return ca.SX.sym("z", NZ), ca.SX.sym("theta", 6), ca.SX.sym("P", NP)


def _stiffness_rate(z, P_):
    """Largest decay rate (1/s) of the ground's dampers at the foot: ``c_y M_yy + c_x M_xx``.

    ``c_y = k_y delta / v_y_max`` and ``c_x = k_x |dx| / v_x_max`` (sticking) are the ground's damping
    coefficients, ``M = E D^-1 E^T`` the foot's inverse operational-space inertia.
    """
    q = z[0:4]
    leg, gp = P_[P["leg"]], GROUND.of(P_[P["ground"]])
    foot = eqs.foot_position(q, leg)
    E = eqs.contact_jacobian(q, leg)
    M = E @ solve_inertia(eqs.mass_matrix(q, leg), E.T)
    c_y = gp["k_y"] * ca.fmax(-foot[1], 0) / gp["v_y_max"]
    c_x = ca.if_else(z[Z["stick"]] > 0.5, gp["k_x"] * ca.fabs(foot[0] - z[Z["anchor"]]) / gp["v_x_max"], 0)
    return c_y * M[1, 1] + c_x * M[0, 0]


def _step_size(z, P_):
    """``(h, t_mid)``: the phase's step size, capped for RK4 stability on the stiff ground
    (``h <= stiff_factor / rate``), cut at the next time event; and the step's midpoint."""
    t = z[Z["t"]]
    rate = _stiffness_rate(z, P_)
    h_ground = ca.fmin(P_[S["h_ground"]], P_[S["stiff_factor"]] / ca.fmax(rate, 1e-9))
    h = ca.if_else(z[Z["phase"]] < 0.5, h_ground, P_[S["h_air"]])
    edges = [e for _, onset, end in pulse_slots(P_[P["disturbance"]]) for e in (onset, end)]
    ap = ACTUATION.of(P_[P["actuation"]])
    edges.append(ca.if_else(ap["window_gate"] > 0.5, z[Z["t_touchdown"]] + ap["window"], _BIG))
    edges.append(ca.if_else(P_[S["stride_mode"]] > 0.5, _BIG, P_[S["t_stop"]]))
    for e in edges:
        ahead = e - t
        h = ca.if_else(ca.logic_and(ahead > 1e-12, ahead < h), ahead, h)
    return h, t + h / 2


def _fn(name, inputs, outputs, *names):
    """An SX function with common subexpressions eliminated (the equations share many terms)."""
    return ca.Function(name, inputs, ca.cse(list(outputs)), *names)


def build_step_parts() -> dict[str, ca.Function]:
    """The SX building blocks of a step: ``trial``, ``immediate``, ``event``, ``finish``."""
    z, theta, P_ = _symbols()
    xc = z[0:N_CONTINUOUS]
    h, t_mid = _step_size(z, P_)
    t = z[Z["t"]]
    x1 = _rk4(xc, z, theta, P_, t, h, t_mid)
    g0 = _guards(xc, z, theta, P_, t, t_mid)
    g1 = _guards(x1, z, theta, P_, t + h, t_mid)
    crossed = [ca.logic_and(g0[i] > 0, g1[i] <= 0) for i in range(N_EVENTS)]
    alpha = ca.vertcat(*[ca.if_else(crossed[i], g0[i] / (g0[i] - g1[i]), 2) for i in range(N_EVENTS)])
    a_min, k = _first(alpha)
    violated = ca.vertcat(*[ca.if_else(g0[i] < 0, i, N_EVENTS) for i in range(N_EVENTS)])
    _, k_now = _first(violated)
    any_violated = ca.mmin(violated) < N_EVENTS
    trial = _fn(
        "trial",
        [z, theta, P_],
        [ca.vertcat(x1, t + h), a_min < 1.5, k, any_violated, ca.mmin(violated)],
        ["z", "theta", "P"],
        ["x1", "event", "k", "violated", "k_now"],
    )

    # Immediate transition (zero-length step).
    kk = ca.SX.sym("k")
    immediate = _fn("immediate", [z, theta, P_, kk], [_transition(z, xc, kk, theta, P_, t_mid)])

    # Located event: Illinois iterations on the guard of event kk.
    onehot = ca.vertcat(*[ca.if_else(kk == i, 1, 0) for i in range(N_EVENTS)])
    ga, gb = ca.dot(onehot, g0), ca.dot(onehot, g1)
    a, b = ca.SX(0), ca.SX(1)
    side = ca.SX(0)
    for _ in range(_ILLINOIS_ITERATIONS):
        c = (a * gb - b * ga) / (gb - ga)
        xc_c = _rk4(xc, z, theta, P_, t, c * h, t_mid)
        gc = ca.dot(onehot, _guards(xc_c, z, theta, P_, t + c * h, t_mid))
        right = gc <= 0  # crossed: the root is in [a, c]
        ga_new = ca.if_else(right, ca.if_else(side < 0, ga / 2, ga), gc)
        gb_new = ca.if_else(right, gc, ca.if_else(side > 0, gb / 2, gb))
        side = ca.if_else(right, -1, 1)
        a, b = ca.if_else(right, a, c), ca.if_else(right, c, b)
        ga, gb = ga_new, gb_new
    # End just past the last (most accurate) root estimate when that is already across the guard, so
    # that the event time is a smooth function of the inputs; else at the bracket's crossed end.
    c_end = ca.fmin(c + 1e-9, 1)
    x_c = _rk4(xc, z, theta, P_, t, c_end * h, t_mid)
    crossed_c = ca.dot(onehot, _guards(x_c, z, theta, P_, t + c_end * h, t_mid)) <= 0
    b = ca.if_else(crossed_c, c_end, b)
    x_b = _rk4(xc, z, theta, P_, t, b * h, t_mid)
    z_b = ca.vertcat(x_b, z[N_CONTINUOUS:])
    z_b = _set(z_b, "t", t + b * h)
    event = _fn("event", [z, theta, P_, kk], [_transition(z_b, x_b, kk, theta, P_, t_mid)])

    # Finish a step: liftoff confirmation, peaks, status checks.
    zn = ca.SX.sym("zn", NZ)
    x = zn[0:NX]
    f = forces(x, zn, theta, P_, zn[Z["t"]], zn[Z["t"]])
    leg = P_[P["leg"]]
    bw = body_weight(leg)
    floor = P_[S["grf_floor"]] * bw
    # Ground + contact pulse (the pulse counts in the external model), sampled at step ends.
    grf = f["ground"] + contact_pulse(ACTUATION.of(P_[P["actuation"]])["model"], f["actuation"])
    friction = _friction(grf, floor)
    # Ground only, at the step's end and at its left limit: the end's continuous state with the
    # step's own (pre-transition) discrete state, where a located event such as a slip happens.
    t_n = zn[Z["t"]]
    g_end = f["ground"]
    g_left = forces(x, z, theta, P_, t_n, t_n)["ground"]
    g_start = forces(z[0:NX], z, theta, P_, z[Z["t"]], z[Z["t"]])["ground"]
    lift = ca.logic_and(ca.logic_and(zn[Z["phase"]] < 0.5, zn[Z["contact"]] < 0.5), f["foot"][1] > P_[S["clearance"]])
    zf = _set(zn, "phase", ca.if_else(lift, 1, zn[Z["phase"]]))
    zf = _set(zf, "lifted", ca.if_else(lift, 1, zn[Z["lifted"]]))
    zf = _set(zf, "peak_friction", ca.fmax(zn[Z["peak_friction"]], friction))
    zf = _set(zf, "peak_grf", ca.fmax(zn[Z["peak_grf"]], grf[1]))
    zf = _set(zf, "peak_actuation", ca.fmax(zn[Z["peak_actuation"]], magnitude(f["actuation"])))
    peak_ground = ca.fmax(g_left[1], g_end[1])
    left = ca.fmax(_friction(g_left, floor), _floor_crossing_friction(g_start, g_left, floor))
    end = _friction(g_end, floor)
    ground_friction = ca.fmax(left, end)
    stuck, stuck_end = z[Z["stick"]] > 0.5, ca.logic_and(zn[Z["stick"]] > 0.5, zn[Z["contact"]] > 0.5)
    stick_friction = ca.fmax(ca.if_else(stuck, left, 0), ca.if_else(stuck_end, end, 0))
    zf = _set(zf, "peak_ground_force", ca.fmax(zn[Z["peak_ground_force"]], peak_ground))
    zf = _set(zf, "ground_friction", ca.fmax(zn[Z["ground_friction"]], ground_friction))
    bearing = _time_above(g_start[1] - floor, g_left[1] - floor, t_n - z[Z["t"]])
    zf = _set(zf, "bearing_time", zn[Z["bearing_time"]] + bearing)
    slipped = ca.logic_and(ca.logic_and(stuck, zn[Z["stick"]] < 0.5), zn[Z["contact"]] > 0.5)
    zf = _set(zf, "stick_friction", ca.fmax(zn[Z["stick_friction"]], stick_friction))
    zf = _set(zf, "slip_load", ca.if_else(slipped, ca.fmax(zn[Z["slip_load"]], g_left[1]), zn[Z["slip_load"]]))

    knee = eqs.knee_position(x[0:4], leg)
    finite = ca.logic_and(ca.mmax(ca.fabs(zn[0:N_CONTINUOUS])) < 1e6, zn[Z["t"]] == zn[Z["t"]])
    finite = ca.logic_and(finite, ca.dot(zn[0:N_CONTINUOUS], zn[0:N_CONTINUOUS]) < 1e12)
    fell = ca.logic_or(x[3] < P_[S["fall_height"]], knee[1] < 0)
    stride_mode = P_[S["stride_mode"]] > 0.5
    t_now = zn[Z["t"]]
    no_liftoff = ca.logic_and(
        ca.logic_and(stride_mode, zf[Z["lifted"]] < 0.5), t_now - zn[Z["t_touchdown"]] > P_[S["t_stance_max"]]
    )
    timeout = ca.logic_and(stride_mode, t_now - zn[Z["t_touchdown"]] > P_[S["t_max"]])
    finished = ca.logic_and(ca.logic_not(stride_mode), t_now >= P_[S["t_stop"]] - 1e-12)
    status = zf[Z["status"]]
    for cond, code in (
        (finished, Status.FINISHED),
        (timeout, Status.TIMEOUT),
        (no_liftoff, Status.NO_LIFTOFF),
        (fell, Status.FELL),
    ):
        status = ca.if_else(ca.logic_and(status < 0.5, cond), float(code), status)
    zf = _set(zf, "status", status)
    diverged = _set(z, "status", float(Status.DIVERGED))
    finish = _fn("finish", [zn, theta, P_, z], [ca.if_else(finite, zf, diverged)])
    return {"trial": trial, "immediate": immediate, "event": event, "finish": finish}


def build_step() -> ca.Function:
    """``step(z, theta, P) -> z``: one hybrid step (MX; branches evaluated only when taken)."""
    parts = build_step_parts()
    z, theta, P_ = ca.MX.sym("z", NZ), ca.MX.sym("theta", 6), ca.MX.sym("P", NP)
    x1t, event, k, violated, k_now = parts["trial"](z, theta, P_)
    z_trial = ca.vertcat(x1t[0:N_CONTINUOUS], z[N_CONTINUOUS:])
    z_trial = ca.vertcat(z_trial[0 : Z["t"]], x1t[N_CONTINUOUS], z_trial[Z["t"] + 1 :])
    z_event = ca.if_else(event, parts["event"](z, theta, P_, k), z_trial, True)
    z_new = ca.if_else(violated, parts["immediate"](z, theta, P_, k_now), z_event, True)
    z_done = parts["finish"](z_new, theta, P_, z)
    running = z[Z["status"]] < 0.5
    return ca.Function("step", [z, theta, P_], [ca.if_else(running, z_done, z, True)], ["z", "theta", "P"], ["z_next"])
