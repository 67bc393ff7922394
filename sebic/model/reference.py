"""The reference stride simulator: the hybrid semantics integrated by ``scipy.integrate.solve_ivp``.

This module is the executable statement of the simulator's semantics (:mod:`sebic.model.hybrid_step`)
and an independent check of the fast fixed-step RK4 path. It integrates the SAME generated model
(:func:`sebic.model.dynamics.continuous_rhs`, 11 states ``[x (8), int |F_ag|, int f_v, actuator
work]``) with an adaptive implicit method (Radau by default, with the CasADi Jacobian), locates
every event as a root of its guard with the solver's event machinery, and implements the discrete
logic in plain Python.

Hybrid state. The discrete state is kept in a packed ``z`` vector of :mod:`sebic.model.layout`,
so that the CasADi functions see exactly what the fast path sees: the continuous part is
integrated, everything else is held fixed over a segment.

Segments. Between two consecutive *time events* (disturbance pulse edges, the actuation window's
end, the rollout's end) the time-switched inputs are constant. A segment integrates from the
current time to the next time event (or a stride limit), with ``t_mid`` (the time at which
pulses and the window gate are evaluated) any time strictly inside that piece: the midpoint.

Events (crossings to ``<= 0``, i.e. decreasing through zero; only active guards are watched):

====  ===============  ====================================  ==========================================
 k    event            guard, active when                    transition
====  ===============  ====================================  ==========================================
 0    touchdown        ``y_foot``, air phase                 ground phase, contact starts; ends a stride
 1    contact off      ``-y_foot``, ground phase, contact    contact ends, ``t_contact_end = t``
 2    contact on       ``y_foot``, ground phase, no contact  contact starts again (a bounce)
 3    slide -> stick   ``s xdot - v_limit a``, sliding       stick, anchor at the foot
 4    stick -> slide   ``mu_stick F_y - |F_x|``, sticking    slide in the anchor spring's direction
====  ===============  ====================================  ==========================================

A contact that starts slides in the direction of the foot's velocity (``s``, armed ``a = 1``), or
sticks at once (anchor at the foot, ``a = 0``) when ``|xdot_foot| < v_limit``. A stick -> slide
transition slides in the direction the anchor spring was stretched, unarmed. After a located
event the simulation restarts "just past" the root (the triggering guard is ``<= 0``), and a guard
already violated (``< 0``) at a segment's start is applied at once, lowest ``k`` first.

Liftoff: the stance of a stride ends (phase -> air, ``lifted``) when the foot, out of contact in
the ground phase, rises through ``clearance`` (located by an extra event on
``y_foot - clearance``). The fast path confirms this at step ends; the dynamics do not depend on
the phase flag above the ground (the ``window`` gate is purely time-based).

Limits, as in the fast path: stride mode: a touchdown after liftoff is ``ok``; a stance longer
than ``t_stance_max`` is ``no_liftoff``; a stride longer than ``t_max`` is ``timeout``. Rollout
mode: every touchdown restarts the actuation clock, and reaching ``duration`` is ``finished``.
Always: hip below ``fall_height`` or knee below the ground is ``fell`` (located events), a
non-finite or unbounded state, or a solver failure, is ``diverged``.

Metrics. Peaks (``peak_friction``, ``peak_grf``, ``peak_actuation``, and the ground-only
``peak_ground_force``, ``ground_friction``) are maxima over the solver's step points, which are
dense in contact and include each located event's left limit (the root, before its transition).
``bearing_time`` integrates the time with the vertical ground force above the floor, each crossing
located on the dense output; ``ground_friction`` also counts ``|F_x| / F_y`` at those crossings.
The fast path samples only step ends and left limits, so its peaks
may lie slightly below these; the ground-only ones and the bearing time are part of the agreement
tests (tests/model/test_reference.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from sebic.model.actuation import ACTUATION, contact_pulse
from sebic.model.body import body_weight
from sebic.model.disturbance import HipDisturbance, pulse_slots
from sebic.model.dynamics import continuous_rhs, forces
from sebic.model.generated import leg_equations as eqs
from sebic.model.ground import GROUND
from sebic.model.layout import N_CONTINUOUS, NP, NX, NZ, P, S, Status, Z
from sebic.model.leg import IMPACT_INDEX, Leg
from sebic.model.results import Rollout, StrideResult, Trajectory

#: Rows of the ``signals`` function's output.
_SIG = {
    n: i
    for i, n in enumerate(
        ("foot_x", "foot_y", "foot_xd", "foot_yd", "f_x", "f_y", "act_x", "act_y", "f_v", "dist", "hip_y", "knee_y")
    )
}

#: Event names, indexed like the fast path's events; 5 and up are the reference's extra events.
TOUCHDOWN, CONTACT_OFF, CONTACT_ON, SLIDE_TO_STICK, STICK_TO_SLIDE, LIFTOFF, FELL_HIP, FELL_KNEE = range(8)
N_GUARDS = 5
_MAX_EVENTS = 100_000
_MAX_ZERO_LENGTH = 50


@lru_cache(maxsize=1)
def _functions() -> dict[str, ca.Function]:
    """CasADi functions of ``(xc (11,), t, ctx)``, ``ctx = [z (NZ), theta (6), P (NP), t_mid]``."""
    xc, t = ca.SX.sym("xc", N_CONTINUOUS), ca.SX.sym("t")
    ctx = ca.SX.sym("ctx", NZ + 6 + NP + 1)
    d, theta, params, t_mid = ctx[0:NZ], ctx[NZ : NZ + 6], ctx[NZ + 6 : NZ + 6 + NP], ctx[NZ + 6 + NP]
    rhs = continuous_rhs(xc, d, theta, params, t, t_mid)
    f = forces(xc[0:NX], d, theta, params, t, t_mid)
    knee = eqs.knee_position(xc[0:4], params[P["leg"]])
    signals = ca.vertcat(
        f["foot"], f["foot_vel"], f["ground"], f["actuation"], f["f_v"], f["disturbance"], xc[3], knee[1]
    )
    return {
        "rhs": ca.Function("ref_rhs", [xc, t, ctx], [rhs]),
        "jac": ca.Function("ref_jac", [xc, t, ctx], [ca.jacobian(rhs, xc)]),
        "signals": ca.Function("ref_signals", [xc, t, ctx], [signals]),
        "foot": ca.Function("ref_foot", [xc, params], [ca.vertcat(f["foot"], f["foot_vel"])]),
    }


def _context(z: np.ndarray, theta: np.ndarray, params: np.ndarray, t_mid: float) -> ca.DM:
    return ca.DM(np.concatenate([z, theta, params, [t_mid]]))


@dataclass
class _Model:
    """Numerical evaluation of the generated model with the discrete state of one segment held fixed."""

    ctx: ca.DM

    def __post_init__(self) -> None:
        self._fn = _functions()
        self._last: tuple[float, bytes] | None = None
        self._last_sig: np.ndarray | None = None

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        return np.asarray(self._fn["rhs"](y, t, self.ctx)).ravel()

    def jac(self, t: float, y: np.ndarray) -> np.ndarray:
        return np.asarray(self._fn["jac"](y, t, self.ctx))

    def signals(self, t: float, y: np.ndarray) -> np.ndarray:
        """Foot, forces and heights at ``(t, y)`` (memoised: every event function asks at the same point)."""
        key = (float(t), np.asarray(y).tobytes())
        if key != self._last:
            self._last = key
            self._last_sig = np.asarray(self._fn["signals"](y, t, self.ctx)).ravel()
        return self._last_sig

    def signals_many(self, t: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Signals at many points: ``t`` (n,), ``ys`` (11, n) -> (12, n)."""
        n = len(t)
        fn = self._fn["signals"].map(n)
        return np.asarray(fn(ys, t[None, :], ca.repmat(self.ctx, 1, n))).reshape(len(_SIG), n)


# ---- the discrete logic ------------------------------------------------------------------------


def _flag(z: np.ndarray, name: str) -> bool:
    return bool(z[Z[name]] > 0.5)


def _ground_constants(params: np.ndarray) -> dict[str, float]:
    gp = GROUND.of(params[P["ground"]])
    return {"mu_stick": float(gp["mu_stick"]), "v_limit": float(gp["v_limit"])}


def _guard_values(z: np.ndarray, sig: np.ndarray, params: np.ndarray) -> dict[int, float]:
    """The active events' functions (crossed when they decrease through zero), by event index.

    Guards 0..4 follow the fast path's table; 5 (liftoff, watched as ``clearance - y_foot``) and
    6, 7 (falls) are the reference's way of locating what the fast path checks at step ends.
    """
    g = _ground_constants(params)
    ground_on = params[S["ground_on"]] > 0.5
    ground_phase = not _flag(z, "phase")
    y_f = sig[_SIG["foot_y"]]
    out: dict[int, float] = {}
    if ground_on and not ground_phase:
        out[TOUCHDOWN] = y_f
    if ground_on and ground_phase and _flag(z, "contact"):
        out[CONTACT_OFF] = -y_f
        if _flag(z, "stick"):
            out[STICK_TO_SLIDE] = g["mu_stick"] * sig[_SIG["f_y"]] - abs(sig[_SIG["f_x"]])
        else:
            out[SLIDE_TO_STICK] = z[Z["direction"]] * sig[_SIG["foot_xd"]] - g["v_limit"] * z[Z["armed"]]
    if ground_on and ground_phase and not _flag(z, "contact"):
        out[CONTACT_ON] = y_f
    if ground_phase and not _flag(z, "contact"):
        out[LIFTOFF] = params[S["clearance"]] - y_f
    out[FELL_HIP] = sig[_SIG["hip_y"]] - params[S["fall_height"]]
    out[FELL_KNEE] = sig[_SIG["knee_y"]]
    return out


def _start_contact(z: np.ndarray, sig: np.ndarray, params: np.ndarray) -> None:
    """A contact starts: slide in the foot's direction (armed), or stick at once if the foot is slow."""
    xd = sig[_SIG["foot_xd"]]
    slow = abs(xd) < _ground_constants(params)["v_limit"]
    z[Z["contact"]] = 1.0
    z[Z["stick"]] = float(slow)
    z[Z["anchor"]] = sig[_SIG["foot_x"]]
    z[Z["direction"]] = 1.0 if xd >= 0 else -1.0
    z[Z["armed"]] = float(not slow)


def _transition(z: np.ndarray, k: int, sig: np.ndarray, params: np.ndarray) -> None:
    """Apply event ``k`` to the discrete part of ``z`` (in place), at the state whose signals are ``sig``."""
    stride_mode = params[S["stride_mode"]] > 0.5
    t = z[Z["t"]]
    if k == TOUCHDOWN:
        lifted = _flag(z, "lifted")
        z[Z["phase"]] = 0.0
        _start_contact(z, sig, params)
        if stride_mode and lifted:
            z[Z["status"]] = float(Status.OK)
        if not stride_mode:  # a rollout restarts the actuation clock at every touchdown
            z[Z["t_touchdown"]] = t
            z[Z["lifted"]] = 0.0
    elif k == CONTACT_OFF:
        z[Z["contact"]] = 0.0
        z[Z["stick"]] = 0.0
        z[Z["t_contact_end"]] = t
    elif k == CONTACT_ON:
        _start_contact(z, sig, params)
    elif k == SLIDE_TO_STICK:
        z[Z["stick"]] = 1.0
        z[Z["anchor"]] = sig[_SIG["foot_x"]]
    elif k == STICK_TO_SLIDE:
        dx = sig[_SIG["foot_x"]] - z[Z["anchor"]]
        if dx == 0.0:
            # A zero-length stick (the guard was already at zero when it began, e.g. ``F_y = 0`` on a
            # foot that rises faster than v_y_max): the anchor spring has no stretch yet, so slide the
            # way the foot moves (a velocity that is exactly zero is reversing). This is the fast
            # path's limit as h -> 0, where the stick lasts one step and dx ~ xdot h; the fast path's
            # own tie (dx >= 0 -> +1) would make the continuous-time semantics chatter (Zeno).
            xd = sig[_SIG["foot_xd"]]
            dx = xd if xd != 0.0 else -z[Z["direction"]]
        z[Z["stick"]] = 0.0
        z[Z["direction"]] = 1.0 if dx >= 0 else -1.0
        z[Z["armed"]] = 0.0
    else:
        raise ValueError(f"not a guard event: {k}")
    z[Z["events"]] += 1


def _initial_z(x0: np.ndarray, t0: float, params: np.ndarray, *, in_stride: bool, ground: bool) -> np.ndarray:
    """The packed hybrid state at the start: a stride starts at a touchdown (a contact that starts);
    a rollout starts in contact if the foot is at or below the ground, in the ground phase if it
    is below ``clearance``, else in flight."""
    z = np.zeros(NZ)
    z[0:NX] = x0
    z[Z["t"]] = z[Z["t_touchdown"]] = t0
    foot = np.asarray(_functions()["foot"](z[0:N_CONTINUOUS], params)).ravel()
    sig = np.zeros(len(_SIG))
    sig[_SIG["foot_x"]], sig[_SIG["foot_xd"]] = foot[0], foot[2]
    touching = ground and (in_stride or foot[1] <= 0.0)
    near = ground and foot[1] <= params[S["clearance"]]
    z[Z["phase"]] = 0.0 if (touching or near) else 1.0
    if touching:
        _start_contact(z, sig, params)
    return z


def _liftoff(z: np.ndarray) -> None:
    z[Z["phase"]] = 1.0
    z[Z["lifted"]] = 1.0


def _time_edges(z: np.ndarray, params: np.ndarray) -> list[float]:
    """Times at which the time-switched inputs change (disturbance edges, window end, rollout end)."""
    edges = [float(e) for _, onset, end in pulse_slots(params[P["disturbance"]]) for e in (onset, end)]
    ap = ACTUATION.of(params[P["actuation"]])
    if ap["window_gate"] > 0.5:
        edges.append(float(z[Z["t_touchdown"]] + ap["window"]))
    if params[S["stride_mode"]] < 0.5:
        edges.append(float(params[S["t_stop"]]))
    return edges


def _limits(z: np.ndarray, params: np.ndarray) -> list[tuple[float, Status]]:
    """Times at which the simulation stops with a status (checked in the fast path's priority order)."""
    t_td = z[Z["t_touchdown"]]
    if params[S["stride_mode"]] > 0.5:
        out = [(t_td + params[S["t_max"]], Status.TIMEOUT)]
        if not _flag(z, "lifted"):
            out.append((t_td + params[S["t_stance_max"]], Status.NO_LIFTOFF))
        return out
    return [(float(params[S["t_stop"]]), Status.FINISHED)]


def _make_event(model: _Model, z: np.ndarray, params: np.ndarray, k: int) -> Callable[[float, np.ndarray], float]:
    def event(t: float, y: np.ndarray) -> float:
        return _guard_values(z, model.signals(t, y), params)[k]

    event.terminal = True
    event.direction = -1.0
    return event


def _friction(force: np.ndarray, floor: float) -> np.ndarray:
    """``|F_x| / F_y`` of forces ``force`` (2, n) N where ``F_y > floor`` (N), else 0."""
    return np.where(force[1] > floor, np.abs(force[0]) / np.maximum(force[1], 1e-12), 0.0)


@dataclass
class _Peaks:
    """Peaks and the bearing time (the fast path's metrics, :mod:`sebic.model.hybrid_step`)."""

    friction: float = 0.0
    grf: float = 0.0
    actuation: float = 0.0
    ground_force: float = 0.0
    ground_friction: float = 0.0
    bearing_time: float = 0.0
    slip_load: float = 0.0
    stick_friction: float = 0.0

    def slip(self, k: int, sig: np.ndarray) -> None:
        """Record the vertical ground force at a stick -> slide event ``k`` (applied at ``sig``)."""
        if k == STICK_TO_SLIDE:
            self.slip_load = max(self.slip_load, float(sig[_SIG["f_y"]]))

    def update(self, sig: np.ndarray, params: np.ndarray, sticking: bool) -> None:
        """``sig`` (12, n): the same measures as the fast path. The contact force includes a pulse on
        the contact; the ground-only ones are the ground's own, the points include located events."""
        floor = params[S["grf_floor"]] * body_weight(params[P["leg"]])
        act = sig[[_SIG["act_x"], _SIG["act_y"]]]
        ground = sig[[_SIG["f_x"], _SIG["f_y"]]]
        grf = ground + contact_pulse(ACTUATION.of(params[P["actuation"]])["model"], act)
        self.friction = max(self.friction, float(np.max(_friction(grf, floor), initial=0.0)))
        self.grf = max(self.grf, float(np.max(grf[1], initial=0.0)))
        self.actuation = max(self.actuation, float(np.max(np.hypot(act[0], act[1]), initial=0.0)))
        demand = float(np.max(_friction(ground, floor), initial=0.0))
        self.ground_friction = max(self.ground_friction, demand)
        if sticking:
            self.stick_friction = max(self.stick_friction, demand)
        self.ground_force = max(self.ground_force, float(np.max(ground[1], initial=0.0)))

    def bear(self, sol: object, model: _Model, sig: np.ndarray, params: np.ndarray, sticking: bool) -> None:
        """Add the time of the solved segment ``sol`` (``sig`` its signals at ``sol.t``) with the
        vertical ground force above the floor, and the friction demand at each floor crossing.

        Between solver points the force is followed on the dense output; a crossing of the floor is
        located by Brent's method (the points are dense in contact, ``max_step``).
        """
        floor = params[S["grf_floor"]] * body_weight(params[P["leg"]])

        def g(t: float) -> float:
            return float(model.signals(t, sol.sol(t))[_SIG["f_y"]] - floor)

        ts = sol.t
        if len(ts) < 2:
            return
        gs = sig[_SIG["f_y"]] - floor
        for i in range(len(ts) - 1):
            a, b, ga, gb = ts[i], ts[i + 1], gs[i], gs[i + 1]
            if ga > 0 and gb > 0:
                self.bearing_time += b - a
            elif ga > 0 or gb > 0:
                root = brentq(g, a, b, xtol=1e-14, rtol=4 * np.finfo(float).eps)
                self.bearing_time += (root - a) if ga > 0 else (b - root)
                f_x = float(model.signals(root, sol.sol(root))[_SIG["f_x"]])
                self.ground_friction = max(self.ground_friction, abs(f_x) / floor)
                if sticking:
                    self.stick_friction = max(self.stick_friction, abs(f_x) / floor)


@dataclass
class _Samples:
    """Trajectory samples: time, z (NZ) and signals (12) at solver steps and events."""

    t: list[np.ndarray]
    z: list[np.ndarray]
    sig: list[np.ndarray]

    def add(self, t: np.ndarray, ys: np.ndarray, z: np.ndarray, sig: np.ndarray) -> None:
        zs = np.repeat(z[:, None], len(t), axis=1)
        zs[0:N_CONTINUOUS] = ys
        zs[Z["t"]] = t
        self.t.append(t)
        self.z.append(zs)
        self.sig.append(sig)

    def trajectory(self) -> Trajectory:
        t = np.concatenate(self.t)
        zs = np.hstack(self.z)
        sig = np.hstack(self.sig)
        return Trajectory(
            t=t,
            x=zs[0:NX].T.copy(),
            ground=sig[[_SIG["f_x"], _SIG["f_y"]]].T.copy(),
            actuation=sig[[_SIG["act_x"], _SIG["act_y"]]].T.copy(),
            f_v=sig[_SIG["f_v"]].copy(),
            disturbance=sig[_SIG["dist"]].copy(),
            contact=zs[Z["contact"]] > 0.5,
            stick=zs[Z["stick"]] > 0.5,
            foot=sig[[_SIG["foot_x"], _SIG["foot_y"]]].T.copy(),
        )


@dataclass
class ReferenceLog:
    """Diagnostics of a reference run: the located events ``(t, k)`` in order and the solver's work."""

    events: list[tuple[float, int]]
    nfev: int = 0
    njev: int = 0
    segments: int = 0

    @property
    def stick_slip(self) -> list[tuple[float, int]]:
        """The stick/slip transitions (events 3 and 4)."""
        return [(t, k) for t, k in self.events if k in (SLIDE_TO_STICK, STICK_TO_SLIDE)]


def _simulate(
    z: np.ndarray,
    theta: np.ndarray,
    params: np.ndarray,
    *,
    rtol: float,
    atol: float,
    method: str,
    max_step: float,
    samples: _Samples | None,
) -> tuple[np.ndarray, _Peaks, ReferenceLog]:
    """Run the hybrid simulation from packed ``z`` until its status is non-zero."""
    z = z.copy()
    peaks = _Peaks()
    log = ReferenceLog(events=[])
    zero_length, t_previous = 0, -math.inf  # transitions in a row without progress in time
    while z[Z["status"]] == Status.RUNNING:
        if z[Z["t"]] - t_previous > 1e-12:
            zero_length = 0
        t_previous = float(z[Z["t"]])
        if zero_length > _MAX_ZERO_LENGTH or len(log.events) > _MAX_EVENTS:  # chatter (Zeno)
            z[Z["status"]] = float(Status.DIVERGED)
            break
        t = float(z[Z["t"]])
        xc = z[0:N_CONTINUOUS].copy()
        edges = [e for e in _time_edges(z, params) if e - t > 1e-12]
        next_edge = min(edges, default=math.inf)
        t_mid = t + 0.5 * (next_edge - t) if math.isfinite(next_edge) else t + 1.0
        model = _Model(_context(z, theta, params, t_mid))

        # Zero-length steps: a guard violated at the segment's start applies at once (lowest k first);
        # so does a liftoff already confirmed, and a fall.
        sig = model.signals(t, xc)
        g = _guard_values(z, sig, params)
        violated = [k for k in range(N_GUARDS) if k in g and g[k] < 0]
        if violated or g.get(LIFTOFF, 1.0) < 0 or g[FELL_HIP] < 0 or g[FELL_KNEE] < 0:
            if violated:
                peaks.slip(violated[0], sig)
                _transition(z, violated[0], sig, params)
                log.events.append((t, violated[0]))
            elif g.get(LIFTOFF, 1.0) < 0:
                _liftoff(z)
            else:
                z[Z["status"]] = float(Status.FELL)
            zero_length += 1
            continue

        limits = _limits(z, params)
        t_limit = min(tl for tl, _ in limits)
        t_end = min(next_edge, t_limit)
        active = sorted(g)
        events = [_make_event(model, z, params, k) for k in active]
        implicit = {"jac": model.jac} if method in ("Radau", "BDF", "LSODA") else {}
        sol = solve_ivp(
            model.rhs,
            (t, t_end),
            xc,
            method=method,
            events=events,
            rtol=rtol,
            atol=atol,
            dense_output=True,
            max_step=max_step,
            **implicit,
        )
        log.nfev += sol.nfev
        log.njev += sol.njev
        log.segments += 1
        if sol.status < 0 or not np.all(np.isfinite(sol.y)):
            z[Z["status"]] = float(Status.DIVERGED)
            break
        sig_many = model.signals_many(sol.t, sol.y)
        sticking = _flag(z, "stick")
        peaks.update(sig_many, params, sticking)
        peaks.bear(sol, model, sig_many, params, sticking)
        if samples is not None:
            samples.add(sol.t, sol.y, z, sig_many)

        if sol.status == 1:  # a located event
            k = next(active[i] for i, te in enumerate(sol.t_events) if len(te))
            t_e = float(sol.t[-1])
            t_e, y_e = _just_past(sol, events[active.index(k)], t_e, sol.y[:, -1])
            z[0:N_CONTINUOUS] = y_e
            z[Z["t"]] = t_e
            sig_e = model.signals(t_e, y_e)
            zero_length += 1
            if k < N_GUARDS:
                peaks.slip(k, sig_e)
                _transition(z, k, sig_e, params)
                log.events.append((t_e, k))
            elif k == LIFTOFF:
                _liftoff(z)
            else:
                z[Z["status"]] = float(Status.FELL)
        else:  # reached a time edge or a limit
            z[0:N_CONTINUOUS] = sol.y[:, -1]
            z[Z["t"]] = t_end
            for tl, code in limits:
                if t_end >= tl - 1e-12 and z[Z["status"]] == Status.RUNNING:
                    z[Z["status"]] = float(code)
        if np.max(np.abs(z[0:N_CONTINUOUS])) >= 1e6 or z[0:N_CONTINUOUS] @ z[0:N_CONTINUOUS] >= 1e12:
            z[Z["status"]] = float(Status.DIVERGED)
        if len(log.events) > _MAX_EVENTS:
            z[Z["status"]] = float(Status.DIVERGED)
    return z, peaks, log


def _just_past(
    sol: object, event: Callable[[float, np.ndarray], float], t_e: float, y_e: np.ndarray
) -> tuple[float, np.ndarray]:
    """Move a located root forward by the smallest amount that puts its event function at ``<= 0``.

    The root finder may return a point a rounding error before the crossing; restarting there
    would see the new mode's guards on the wrong side. The dense output of the last step is valid
    a little beyond the root.
    """
    if event(t_e, y_e) <= 0:
        return t_e, y_e
    dt = 4 * np.finfo(float).eps * max(1.0, abs(t_e))
    for _ in range(60):
        t_try = t_e + dt
        y_try = sol.sol(t_try)
        if event(t_try, y_try) <= 0:
            return t_try, y_try
        dt *= 2
    return t_e, y_e


# ---- public API ---------------------------------------------------------------------------------


def reference_stride(
    leg: Leg,
    impact_state: np.ndarray,
    theta: np.ndarray,
    *,
    disturbance: HipDisturbance | None = None,
    t0: float = 0.0,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    method: str = "Radau",
    max_step: float = 1e-3,
    trajectory: bool = False,
    log: list[ReferenceLog] | None = None,
) -> StrideResult:
    """One stride from ``impact_state`` (6,) with action ``theta`` (6,), by the reference integrator.

    Same contract as :meth:`Leg.stride` (the stride starts at a touchdown with the foot at the
    origin, at time ``t0`` (s) for ``disturbance``, and ends at the next touchdown). ``rtol``,
    ``atol``, ``method`` and ``max_step`` (s) go to :func:`scipy.integrate.solve_ivp`. If ``log``
    is a list, the run's :class:`ReferenceLog` is appended to it.
    """
    s = np.asarray(impact_state, dtype=float).reshape(6)
    th = np.asarray(theta, dtype=float).reshape(6)
    params = leg.param_vector(stride_mode=True, disturbance=disturbance)
    z0 = _initial_z(leg.full_state(s), float(t0), params, in_stride=True, ground=True)
    samples = _Samples([], [], []) if trajectory else None
    z, peaks, run_log = _simulate(
        z0, th, params, rtol=rtol, atol=atol, method=method, max_step=max_step, samples=samples
    )
    if log is not None:
        log.append(run_log)
    x = z[0:NX].copy()
    stride_time = float(z[Z["t"]] - z0[Z["t"]])
    lifted = z[Z["lifted"]] > 0.5
    return StrideResult(
        status=Status(int(z[Z["status"]])),
        impact_state=x[IMPACT_INDEX],
        state=x,
        stride_time=stride_time,
        stance_time=float(z[Z["t_contact_end"]] - z0[Z["t"]]) if lifted else stride_time,
        stride_length=float(leg.foot_position(x[0:4])[0]),
        mean_velocity=float((x[2] - z0[2]) / stride_time) if stride_time > 0 else float("nan"),
        int_actuation=float(z[Z["int_actuation"]]),
        int_hip_surface=float(z[Z["int_hip_surface"]]),
        actuation_work=float(z[Z["actuation_work"]]),
        peak_friction=peaks.friction,
        peak_grf=peaks.grf,
        peak_actuation=peaks.actuation,
        events=int(z[Z["events"]]),
        peak_ground_force=peaks.ground_force,
        ground_friction=peaks.ground_friction,
        bearing_time=peaks.bearing_time,
        slip_load=peaks.slip_load,
        stick_friction=peaks.stick_friction,
        trajectory=samples.trajectory() if samples is not None else None,
    )


def reference_rollout(
    leg: Leg,
    x0: np.ndarray,
    duration: float,
    theta: np.ndarray | None = None,
    ground: bool = True,
    passive: bool = True,
    disturbance: HipDisturbance | None = None,
    *,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    method: str = "Radau",
    max_step: float = 1e-3,
) -> Rollout:
    """Simulate from full state ``x0`` (8,) for ``duration`` (s); same contract as :meth:`Leg.rollout`.

    The trajectory holds the solver's step points and the events (not the fast path's steps).
    """
    x0 = np.asarray(x0, dtype=float).reshape(8)
    th = np.zeros(6) if theta is None else np.asarray(theta, dtype=float).reshape(6)
    params = leg.param_vector(
        stride_mode=False, disturbance=disturbance, t_stop=float(duration), ground=ground, passive=passive
    )
    z0 = _initial_z(x0, 0.0, params, in_stride=False, ground=ground)
    samples = _Samples([], [], [])
    z, _, _ = _simulate(z0, th, params, rtol=rtol, atol=atol, method=method, max_step=max_step, samples=samples)
    return Rollout(
        Status(int(z[Z["status"]])),
        samples.trajectory(),
        float(z[Z["int_actuation"]]),
        float(z[Z["int_hip_surface"]]),
        float(z[Z["actuation_work"]]),
    )
