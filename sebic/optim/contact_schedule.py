"""Contact schedules: the simulator's stance as a sequence of force laws, for a collocation that follows it.

The soft ground (:mod:`sebic.model.ground`) switches, at located events, between force laws that are
each smooth: **slide** (``F_x = -dir mu_slide F_y``), **stick** (the spring-damper on the foot's
distance from an anchor set where it stuck) and, while the foot is still in the ground but rises
faster than ``v_y_max``, **free** (no ground force at all). :func:`contact_schedule` reads the
sequence of these segments from a simulated stride; :func:`segment_dynamics` gives each segment's
exact (unsmoothed) dynamics, :func:`boundary_residual` the event that ends it and
:func:`path_residuals` the conditions that keep it in its mode. Collocating the stance segment by
segment (:class:`sebic.optim.collocation.GaitNLP` with ``schedule``) then integrates the
simulator's own law instead of a smoothed stand-in, so the collocated stride and the simulated one
agree to the discretisation's accuracy, as long as the optimum keeps the schedule
(:func:`sebic.optim.collocation.solve_scheduled` re-reads it until it does).

Rules:

- a simulator step is *free* when the vertical ground force at its end is zero, else *stick* or
  *slide* by its mode, the slide's direction the sign of ``-F_x`` there; runs of one key are
  segments, and steps of zero duration (from an event's left limit to the event) are dropped; the
  simulator's stick/slide flags of a free foot are irrelevant (no force either way) and ignored;
- an event between two sticking steps (a slip and a stick at one instant) starts a new stick, with
  its anchor where the foot is then;
- a contact's first segment, when it slides, is *armed*: it ends when the foot's speed along its
  direction falls to ``v_limit``; every later slide began at a slip (the simulator disarms it) and
  ends when that speed reaches zero;
- a stance with a bounce (contact off and on again before the flight) has no schedule here.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from sebic.model import Leg
from sebic.model.actuation import gaussian_force, generalised_force
from sebic.model.dynamics import solve_inertia
from sebic.model.generated import leg_equations as eqs
from sebic.model.ground import GROUND, stick_force_smooth
from sebic.model.passive import PASSIVE_VECTOR_SIZE, passive_torque
from sebic.model.results import StrideResult

KINDS = ("slide", "stick", "free")
#: Width (m) of the sticking law's ``sign(dx)`` smoothing, far below the anchor stretches (mm).
STICK_EPS = 1e-5


@dataclass(frozen=True)
class Segment:
    """One force law of a stance: ``kind`` (:data:`KINDS`), ``direction`` (a slide's, +1 forward, -1
    back; 0 otherwise), ``armed`` (a contact's first slide: it ends at ``|xdot| = v_limit``) and its
    ``duration`` (s) in the stride it was read from (the collocation's initial guess)."""

    kind: str
    direction: int = 0
    armed: bool = False
    duration: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"Segment.kind must be one of {KINDS}, got {self.kind!r}")
        if (self.kind == "slide") != (self.direction in (-1, 1)):
            raise ValueError(f"Segment.direction must be +-1 for a slide and 0 otherwise, got {self.direction!r}")
        if self.armed and self.kind != "slide":
            raise ValueError("Segment.armed applies to a slide only")
        if not self.duration >= 0:
            raise ValueError(f"Segment.duration must be >= 0 s, got {self.duration!r}")

    @property
    def key(self) -> tuple[str, int, bool]:
        """The segment without its duration: two schedules with equal keys are the same law sequence."""
        return (self.kind, self.direction, self.armed)


def schedule_key(schedule: tuple[Segment, ...]) -> tuple:
    """The schedule without its durations: equal keys, the same sequence of force laws."""
    return tuple(seg.key for seg in schedule)


def contact_schedule(stride: StrideResult) -> tuple[Segment, ...]:
    """The stance segments of ``stride`` (simulated with ``trajectory=True``), in time order."""
    tr = stride.trajectory
    if tr is None:
        raise ValueError("contact_schedule needs a stride simulated with trajectory=True")
    if not stride.ok:
        raise ValueError(f"contact_schedule needs an ok stride, got status {stride.status.label!r}")
    t_end = float(stride.stance_time)
    stance = tr.t <= t_end + 1e-12
    contact = tr.contact[stance]
    off = np.flatnonzero(~contact[1:] & contact[:-1])
    if len(off) and np.any(contact[off[0] + 1 :]):
        raise ValueError("contact_schedule: the stance has a bounce (contact off and on again)")
    t, stick, ground = tr.t[stance], tr.stick[stance], tr.ground[stance]
    keys = []
    for i in range(len(t)):
        if ground[i, 1] <= 0:
            keys.append(("free", 0))
        elif stick[i]:
            keys.append(("stick", 0))
        else:
            keys.append(("slide", -1 if ground[i, 0] > 0 else 1))
    # The step from sample i - 1 to sample i ends in sample i with the step's own mode (an event's
    # left limit is such an end); the zero-length step from a left limit to its event is dropped.
    # An event between two sticking steps re-anchors the stick (a slip and a stick at one instant).
    runs: list[list] = []
    event = False
    for i in range(1, len(t)):
        dt = float(t[i] - t[i - 1])
        if dt <= 0:
            event = True
            continue
        if runs and runs[-1][0] == keys[i] and not (event and keys[i][0] == "stick"):
            runs[-1][1] += dt
        else:
            runs.append([keys[i], dt])
        event = False
    if not runs:
        raise ValueError("contact_schedule: the stride has no stance")
    return tuple(
        Segment(kind, direction, armed=(j == 0 and kind == "slide"), duration=dur)
        for j, ((kind, direction), dur) in enumerate(runs)
    )


def _vertical(foot: ca.SX, foot_vel: ca.SX, gp: ca.DM) -> ca.SX:
    """The ground's vertical force of a loaded foot, without the clip at zero (N)."""
    k_y, v_y_max = GROUND.of(gp).get("k_y", "v_y_max")
    return k_y * (-foot[1]) * (1 - foot_vel[1] / v_y_max)


def segment_dynamics(leg: Leg, segment: Segment) -> ca.Function:
    """``f(x (8,), t, theta (6,), pp, anchor) -> (xdot (8,), ground (2,), actuation (2,))`` for ``segment``
    (SX): the leg's dynamics under the segment's ground law and the contact-gated pulses, ``t`` the
    time since touchdown (s), ``anchor`` the stick's anchor (m; unused otherwise)."""
    x, t, theta = ca.SX.sym("x", 8), ca.SX.sym("t"), ca.SX.sym("theta", 6)
    pp, anchor = ca.SX.sym("pp", PASSIVE_VECTOR_SIZE), ca.SX.sym("anchor")
    q, v = x[0:4], x[4:8]
    lp, gp = ca.DM(leg.leg.vector()), ca.DM(leg.ground.vector(leg.body_weight))
    E = eqs.contact_jacobian(q, lp)
    foot, foot_vel = eqs.foot_position(q, lp), eqs.foot_velocity(q, v, lp)
    if segment.kind == "free":
        ground = ca.SX.zeros(2)
    else:
        f_y = _vertical(foot, foot_vel, gp)
        if segment.kind == "slide":
            f_x = -segment.direction * leg.ground.mu_slide * f_y
        else:
            f_x = stick_force_smooth(foot[0] - anchor, foot_vel[0], gp, eps=STICK_EPS)
        ground = ca.vertcat(f_x, f_y)
    act = gaussian_force(t, theta)
    tau = passive_torque(q, v, pp) + E.T @ ground + generalised_force(leg.actuation, E, act)
    rhs = tau - eqs.coriolis(q, v, lp) - eqs.gravity(q, lp)
    xdot = ca.vertcat(v, solve_inertia(eqs.mass_matrix(q, lp), rhs))
    return ca.Function(f"f_{segment.kind}", [x, t, theta, pp, anchor], [ca.cse(xdot), ground, act])


def _foot(leg: Leg, x: ca.MX) -> tuple[ca.MX, ca.MX]:
    lp = ca.DM(leg.leg.vector())
    return eqs.foot_position(x[0:4], lp), eqs.foot_velocity(x[0:4], x[4:8], lp)


def boundary_residual(leg: Leg, segment: Segment, following: Segment, x: ca.MX, ground: ca.MX) -> ca.MX:
    """The event that ends ``segment`` and starts ``following`` at state ``x`` (8,) with the ending
    segment's ground force ``ground`` (2,): zero at the switch (a scalar, in its natural unit)."""
    _, vel = _foot(leg, x)
    v_y_max, v_limit, mu_stick = GROUND.of(leg.ground.vector(leg.body_weight)).get("v_y_max", "v_limit", "mu_stick")
    if segment.kind == "free" or following.kind == "free":
        return 1 - vel[1] / v_y_max  # the vertical force reaches (or leaves) zero
    if segment.kind == "slide":
        return segment.direction * vel[0] - (v_limit if segment.armed else 0.0)
    if following.kind == "stick":
        return mu_stick * ground[1] - ca.fabs(ground[0])  # the cone reached: the stick re-anchors at once
    if following.kind == "slide":
        return mu_stick * ground[1] + following.direction * ground[0]  # |F_x| reaches the sticking cone
    raise ValueError(f"no event ends a {segment.kind} and starts a {following.kind}")


def path_residuals(
    leg: Leg, segment: Segment, x: ca.MX, ground: ca.MX, following: Segment | None = None
) -> list[ca.MX]:
    """Expressions that are >= 0 while ``segment``'s law holds at state ``x`` (8,), ground force (2,).

    A stick that ends as the foot unloads (``following`` free) has no cone condition: as the vertical
    force falls to zero the simulator slips at once, with a horizontal force below the floor's."""
    _, vel = _foot(leg, x)
    v_y_max, v_limit, mu_stick = GROUND.of(leg.ground.vector(leg.body_weight)).get("v_y_max", "v_limit", "mu_stick")
    loaded = 1 - vel[1] / v_y_max
    if segment.kind == "free":
        return [-loaded]
    if segment.kind == "slide":
        return [loaded, segment.direction * vel[0] - (v_limit if segment.armed else 0.0)]
    if following is not None and following.kind == "free":
        return [loaded]
    return [loaded, mu_stick * ground[1] - ground[0], mu_stick * ground[1] + ground[0]]


__all__ = [
    "KINDS",
    "Segment",
    "boundary_residual",
    "contact_schedule",
    "path_residuals",
    "schedule_key",
    "segment_dynamics",
]
