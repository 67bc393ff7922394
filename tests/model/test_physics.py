"""Physics checks of the leg model against independent computations.

Each check compares the generated equations or the simulator with something computed here from
first principles (finite differences, hand-written kinematics, conservation laws), so that a wrong
sign or factor anywhere in the derivation, the generated code or the integrator makes it fail.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sebic.model import (
    GroundParams,
    HipSurfaceParams,
    Leg,
    LegParams,
    PassiveParams,
    Rollout,
    SimulationSettings,
    Status,
)

# ---- strategies and helpers ---------------------------------------------------------------------

ANGLE_HIP = st.floats(-2 * math.pi, 2 * math.pi, allow_nan=False)
ANGLE_KNEE = st.floats(-math.pi, math.pi, allow_nan=False)
POSITION = st.floats(-10.0, 10.0, allow_nan=False)
RATE = st.floats(-20.0, 20.0, allow_nan=False)
SPEED = st.floats(-5.0, 5.0, allow_nan=False)

CONFIGS = st.tuples(ANGLE_HIP, ANGLE_KNEE, POSITION, POSITION).map(np.array)
VELOCITIES = st.tuples(RATE, RATE, SPEED, SPEED).map(np.array)
LEG_PARAMS = st.builds(
    LegParams,
    m1=st.floats(0.2, 20.0),
    m2=st.floats(0.2, 20.0),
    l1=st.floats(0.1, 1.5),
    l2=st.floats(0.1, 1.5),
    d=st.floats(0.005, 0.2),
    g=st.floats(1.0, 25.0),
)

ALGEBRA = settings(max_examples=60, deadline=None)


def _unit(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle)])


def _perp(angle: float) -> np.ndarray:
    """d/d(angle) of ``_unit(angle)``."""
    return np.array([-math.sin(angle), math.cos(angle)])


def independent_kinetic(p: LegParams, q: np.ndarray, v: np.ndarray) -> float:
    """Kinetic energy (J) of the two uniform bars from the kinematics of docs/design.md, written out by hand."""
    th, tk = q[0], q[1]
    w1, w2 = v[0], v[0] + v[1]
    hip_v = v[2:4]
    vc1 = hip_v + p.l1 / 2 * w1 * _perp(th)
    vc2 = hip_v + p.l1 * w1 * _perp(th) + p.l2 / 2 * w2 * _perp(th + tk)
    i1 = p.m1 * (p.l1**2 + p.d**2) / 12
    i2 = p.m2 * (p.l2**2 + p.d**2) / 12
    return 0.5 * (p.m1 * vc1 @ vc1 + p.m2 * vc2 @ vc2 + i1 * w1**2 + i2 * w2**2)


def independent_com(p: LegParams, q: np.ndarray) -> np.ndarray:
    hip = q[2:4]
    c1 = hip + p.l1 / 2 * _unit(q[0])
    c2 = hip + p.l1 * _unit(q[0]) + p.l2 / 2 * _unit(q[0] + q[1])
    return (p.m1 * c1 + p.m2 * c2) / (p.m1 + p.m2)


def independent_com_velocity(p: LegParams, xs: np.ndarray) -> np.ndarray:
    """Centre-of-mass velocities (n, 2) of full states ``xs`` (n, 8), by hand and vectorised."""
    th, tk, w1, w2 = xs[:, 0], xs[:, 1], xs[:, 4], xs[:, 4] + xs[:, 5]

    def perp(a: np.ndarray) -> np.ndarray:
        return np.column_stack([-np.sin(a), np.cos(a)])

    vc1 = xs[:, 6:8] + p.l1 / 2 * w1[:, None] * perp(th)
    vc2 = xs[:, 6:8] + p.l1 * w1[:, None] * perp(th) + p.l2 / 2 * w2[:, None] * perp(th + tk)
    return (p.m1 * vc1 + p.m2 * vc2) / (p.m1 + p.m2)


def kinetic(leg: Leg, q: np.ndarray, v: np.ndarray) -> float:
    return leg.energy(np.concatenate([q, v]), passive=False)[0]


def potential(leg: Leg, q: np.ndarray, *, passive: bool = False) -> float:
    return leg.energy(np.concatenate([q, np.zeros(4)]), passive=passive)[1]


def momentum(leg: Leg, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``dT/dv`` by central differences with unit steps: exact, because T is quadratic in v."""
    eye = np.eye(4)
    return np.array([(kinetic(leg, q, v + eye[i]) - kinetic(leg, q, v - eye[i])) / 2 for i in range(4)])


def gradient(fun, q: np.ndarray, h: float = 1e-5) -> np.ndarray:
    eye = np.eye(len(q))
    return np.array([(fun(q + h * eye[i]) - fun(q - h * eye[i])) / (2 * h) for i in range(len(q))])


def total_energy(leg: Leg, xs: np.ndarray, *, passive: bool) -> np.ndarray:
    return np.array([sum(leg.energy(x, passive=passive)) for x in xs])


def com_velocity(leg: Leg, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Centre-of-mass velocity ``J_com(q) v`` as a central difference of ``com_position`` along v."""
    q, v = x[0:4], x[4:8]
    return (leg.com_position(q + h * v) - leg.com_position(q - h * v)) / (2 * h)


#: A free-flight start: hip 2 m up and rising, thigh and shank spinning fast in opposite senses.
SPINNING = np.array([-1.2, -0.8, 0.0, 2.0, 6.0, -9.0, 1.0, 9.81])

#: Fine steps in flight, so that RK4's own energy drift is far below the tolerances.
FINE = SimulationSettings(h_ground=1e-4, h_air=5e-4)


def flight_leg(passive: PassiveParams | None = None, sim: SimulationSettings = FINE) -> Leg:
    """A leg whose virtual hip surface is far below any hip height reached in flight."""
    return Leg(passive=passive or PassiveParams(), surface=HipSurfaceParams(height=0.01), settings=sim)


# ---- the inertia matrix, the Coriolis terms and the Lagrangian ------------------------------------


@ALGEBRA
@given(LEG_PARAMS, CONFIGS, POSITION, POSITION)
def test_mass_matrix_is_symmetric_positive_definite_and_independent_of_hip_position(
    p: LegParams, q: np.ndarray, x_other: float, y_other: float
) -> None:
    leg = Leg(leg=p)
    D = leg.mass_matrix(q)
    assert D.shape == (4, 4)
    np.testing.assert_allclose(D, D.T, rtol=0, atol=1e-12 * np.abs(D).max())
    # Positive definite: Cholesky succeeds and the smallest eigenvalue is bounded away from zero
    # (the bars' own inertia keeps it so even with the knee straight).
    np.linalg.cholesky(D)
    assert np.linalg.eigvalsh(D).min() > 1e-9 * np.abs(D).max()
    # The hip block is the total mass: the hip point is where the leg is pushed around.
    np.testing.assert_allclose(D[2:4, 2:4], (p.m1 + p.m2) * np.eye(2), rtol=1e-12)
    moved = q.copy()
    moved[2:4] = (x_other, y_other)
    np.testing.assert_allclose(leg.mass_matrix(moved), D, rtol=1e-13, atol=1e-13)


@ALGEBRA
@given(LEG_PARAMS, CONFIGS, VELOCITIES)
def test_kinetic_energy_matches_hand_written_bars_and_the_mass_matrix(
    p: LegParams, q: np.ndarray, v: np.ndarray
) -> None:
    leg = Leg(leg=p)
    t_expected = independent_kinetic(p, q, v)
    tol = 1e-10 * (1.0 + t_expected)
    assert kinetic(leg, q, v) == pytest.approx(t_expected, abs=tol)
    assert 0.5 * v @ leg.mass_matrix(q) @ v == pytest.approx(t_expected, abs=tol)


@ALGEBRA
@given(LEG_PARAMS, CONFIGS)
def test_kinematics_match_the_conventions(p: LegParams, q: np.ndarray) -> None:
    leg = Leg(leg=p)
    th, tk = q[0], q[1]
    knee = q[2:4] + p.l1 * _unit(th)
    foot = knee + p.l2 * _unit(th + tk)
    np.testing.assert_allclose(leg.knee_position(q), knee, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(leg.foot_position(q), foot, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(leg.com_position(q), independent_com(p, q), rtol=1e-12, atol=1e-12)
    # The contact Jacobian is the foot position's derivative.
    E = leg.contact_jacobian(q)
    fd = np.column_stack(
        [(leg.foot_position(q + 1e-6 * e) - leg.foot_position(q - 1e-6 * e)) / 2e-6 for e in np.eye(4)]
    )
    np.testing.assert_allclose(E, fd, rtol=0, atol=1e-8)


@ALGEBRA
@given(LEG_PARAMS, CONFIGS, VELOCITIES)
def test_christoffel_form_makes_ddot_minus_two_cmat_skew(p: LegParams, q: np.ndarray, v: np.ndarray) -> None:
    leg = Leg(leg=p)
    h = 1e-6
    # Ddot = d/dt D(q + t v) at t = 0, independently of the generated Cmat.
    d_dot = (leg.mass_matrix(q + h * v) - leg.mass_matrix(q - h * v)) / (2 * h)
    cmat = leg.coriolis_matrix(q, v)
    n = d_dot - 2 * cmat
    scale = 1.0 + np.abs(d_dot).max() + np.abs(cmat).max()
    np.testing.assert_allclose(n + n.T, np.zeros((4, 4)), rtol=0, atol=1e-7 * scale)
    np.testing.assert_allclose(leg.coriolis(q, v), cmat @ v, rtol=0, atol=1e-10 * scale * (1 + np.abs(v).max()))


@ALGEBRA
@given(LEG_PARAMS, CONFIGS, VELOCITIES)
def test_equations_agree_with_a_numerical_euler_lagrange_evaluation(p: LegParams, q: np.ndarray, v: np.ndarray) -> None:
    """``d/dt dT/dv - dT/dq + dV/dq`` from finite differences of ``energy`` equals ``D a + C + G``.

    With ``p = dT/dv`` (exact by unit-step central differences, T being quadratic in v), along a
    motion through ``(q, v)`` with acceleration ``a``: ``d/dt p = (dp/dq) v + D a``. So
    ``C = (dp/dq) v - dT/dq`` and ``G = dV/dq``, each by central differences in q.
    """
    leg = Leg(leg=p)
    p0 = momentum(leg, q, v)
    D = leg.mass_matrix(q)
    np.testing.assert_allclose(p0, D @ v, rtol=0, atol=1e-9 * (1 + np.abs(p0).max()))

    h = 1e-5 / (1.0 + np.abs(v).max())
    dp_dt = (momentum(leg, q + h * v, v) - momentum(leg, q - h * v, v)) / (2 * h)
    dT_dq = gradient(lambda qq: kinetic(leg, qq, v), q)
    c_el = dp_dt - dT_dq
    c = leg.coriolis(q, v)
    np.testing.assert_allclose(c, c_el, rtol=0, atol=1e-6 * (1.0 + np.abs(c_el).max()))

    g_el = gradient(lambda qq: potential(leg, qq), q)
    g = leg.gravity(q)
    np.testing.assert_allclose(g, g_el, rtol=0, atol=1e-7 * (1.0 + np.abs(g_el).max()))
    # Gravity pulls the whole weight down at the hip and nothing sideways.
    np.testing.assert_allclose(g[2:4], [0.0, p.body_weight], rtol=1e-12, atol=1e-12)


@ALGEBRA
@given(CONFIGS)
def test_potential_energy_is_gravity_plus_springs(q: np.ndarray) -> None:
    for pp in (PassiveParams(), PassiveParams(spring="stiffening", cubic_hip=2.0, cubic_knee=3.0, rest_knee=-0.6)):
        leg = Leg(passive=pp)
        gravity = leg.leg.body_weight * independent_com(leg.leg, q)[1]
        assert potential(leg, q) == pytest.approx(gravity, abs=1e-9)
        e_h, e_k = q[0] - pp.rest_hip, q[1] - pp.rest_knee
        c_h, c_k = (pp.cubic_hip, pp.cubic_knee)
        springs = pp.k_hip * (e_h**2 / 2 + c_h * e_h**4 / 4) + pp.k_knee * (e_k**2 / 2 + c_k * e_k**4 / 4)
        assert potential(leg, q, passive=True) - potential(leg, q) == pytest.approx(springs, rel=1e-10, abs=1e-9)


# ---- conservation in free flight ------------------------------------------------------------------


def _free_flight(leg: Leg, passive: bool, duration: float = 2.0, x0: np.ndarray = SPINNING):
    r = leg.rollout(x0, duration, ground=False, passive=passive)
    assert r.status == Status.FINISHED
    assert r.t[-1] == pytest.approx(duration)
    return r


def test_free_flight_without_passive_elements_conserves_energy() -> None:
    leg = flight_leg()
    r = _free_flight(leg, passive=False)
    e = total_energy(leg, r.x, passive=False)
    kin0 = leg.energy(SPINNING, passive=False)[0]
    assert kin0 > 300.0  # a fast start: the check is not trivial
    assert np.ptp(r.x[:, 0]) > 1.0 and np.ptp(r.x[:, 1]) > 1.0  # both links really turned
    assert np.max(np.abs(e - e[0])) <= 1e-6 * abs(e[0])
    # Stricter: relative to the kinetic energy alone (independent of the potential's zero).
    assert np.max(np.abs(e - e[0])) <= 1e-6 * kin0


@pytest.mark.parametrize(
    "springs",
    [
        PassiveParams(b_hip=0.0, b_knee=0.0),
        PassiveParams(b_hip=0.0, b_knee=0.0, spring="stiffening", cubic_hip=1.5, cubic_knee=2.0),
    ],
    ids=["linear", "stiffening"],
)
def test_free_flight_with_undamped_springs_conserves_energy_including_springs(springs: PassiveParams) -> None:
    leg = flight_leg(springs)
    r = _free_flight(leg, passive=True)
    e = total_energy(leg, r.x, passive=True)
    spring_energy = np.array([leg.energy(x, passive=True)[1] - leg.energy(x, passive=False)[1] for x in r.x])
    assert np.ptp(spring_energy) > 10.0  # the springs exchange a lot of energy with the links
    assert np.max(np.abs(e - e[0])) <= 1e-6 * abs(e[0])
    # Without the spring energy the balance is far off, so the springs really act.
    e_no_springs = total_energy(leg, r.x, passive=False)
    assert np.max(np.abs(e_no_springs - e_no_springs[0])) > 1e3 * np.max(np.abs(e - e[0]))


def test_free_flight_dampers_dissipate_exactly_their_power() -> None:
    """``E(t) - E(0) = -integral (b_hip omega_hip^2 + b_knee omega_knee^2) dt`` (springs and dampers on)."""
    pp = PassiveParams()
    leg = flight_leg(pp, SimulationSettings(h_ground=1e-4, h_air=2e-4))
    r = _free_flight(leg, passive=True, duration=1.0)
    e = total_energy(leg, r.x, passive=True)
    power = pp.b_hip * r.x[:, 4] ** 2 + pp.b_knee * r.x[:, 5] ** 2
    dissipated = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(r.t))])
    assert dissipated[-1] > 10.0
    assert np.all(np.diff(e) <= 1e-9)
    np.testing.assert_allclose(e[0] - e, dissipated, rtol=0, atol=1e-4 * dissipated[-1])


def test_centre_of_mass_follows_the_ballistic_parabola_with_springs_and_dampers() -> None:
    leg = flight_leg(PassiveParams(), SimulationSettings(h_ground=1e-4, h_air=1e-4))
    r = _free_flight(leg, passive=True)
    g = leg.leg.g
    xs, t = r.x[::10], r.t[::10]  # every 1 ms is plenty, and keeps the test fast
    com = np.array([leg.com_position(x[0:4]) for x in xs])
    c0, v0 = com[0], com_velocity(leg, SPINNING)
    np.testing.assert_allclose(v0, independent_com_velocity(leg.leg, SPINNING[None])[0], rtol=1e-9)
    expected = np.column_stack([c0[0] + v0[0] * t, c0[1] + v0[1] * t - g * t**2 / 2])
    np.testing.assert_allclose(com, expected, rtol=0, atol=1e-8)
    vel = np.array([com_velocity(leg, x) for x in xs])
    np.testing.assert_allclose(vel, np.column_stack([np.full_like(t, v0[0]), v0[1] - g * t]), rtol=0, atol=1e-7)
    # The hip itself is far from ballistic: the internal forces really act.
    hip_expected = SPINNING[2:4] + np.outer(t, SPINNING[6:8]) - np.outer(t**2 / 2, [0.0, g])
    assert np.max(np.abs(xs[:, 2:4] - hip_expected)) > 0.05


# ---- the ground --------------------------------------------------------------------------------


def _stick_stretch(tr) -> np.ndarray:
    """``dx = x_foot - x0`` while sticking (0 otherwise).

    The anchor ``x0`` is the foot's x at the first sample of each stick phase (events land on samples).
    """
    dx = np.zeros(len(tr.t))
    anchor = math.nan
    for i in range(len(tr.t)):
        if tr.stick[i]:
            if i == 0 or not tr.stick[i - 1]:
                anchor = tr.foot[i, 0]
            dx[i] = tr.foot[i, 0] - anchor
    return dx


def _ground_energy(leg: Leg, r) -> np.ndarray:
    """Energy stored by the ground's springs: ``k_y delta^2 / 2`` plus ``k_x dx^2 / 2`` while sticking."""
    k_y, k_x = leg.ground.stiffness(leg.body_weight)
    tr = r.trajectory
    delta = np.maximum(-tr.foot[:, 1], 0.0)
    return 0.5 * k_y * delta**2 + 0.5 * k_x * _stick_stretch(tr) ** 2


def _standing_start(leg: Leg, theta_hip: float, theta_knee: float, height: float, v: tuple) -> np.ndarray:
    q = np.array([theta_hip, theta_knee, 0.0, 0.0])
    foot = leg.foot_position(q)
    return np.array([theta_hip, theta_knee, -foot[0], height - foot[1], *v])


#: Drops onto the ground (hip angle, knee angle, foot height above ground (m), initial v).
DROPS = {
    "vertical": (-math.pi / 2, -0.35, 0.05, (0.0, 0.0, 0.0, 0.0)),
    "forward": (-1.3, -0.5, 0.20, (0.5, -1.0, 0.5, 0.0)),
    "backward": (-1.8, -0.2, 0.10, (-0.5, 1.0, -0.3, -0.5)),
}
#: Dampers on, virtual hip surface out of the way, no actuation.
DROP_LEG = Leg(surface=HipSurfaceParams(height=0.05))


@cache
def _drop(name: str) -> tuple[np.ndarray, Rollout]:
    theta_hip, theta_knee, height, v = DROPS[name]
    x0 = _standing_start(DROP_LEG, theta_hip, theta_knee, height, v)
    r = DROP_LEG.rollout(x0, 1.5)
    assert r.status == Status.FINISHED
    tr = r.trajectory
    assert tr.contact.any() and not tr.contact[0]
    assert np.all(tr.f_v == 0.0)
    assert np.all(tr.actuation == 0.0) and np.all(tr.disturbance == 0.0)
    return x0, r


@pytest.mark.parametrize("name", list(DROPS))
def test_drop_and_bounce_never_gains_energy(name: str) -> None:
    """Dampers and the ground, no actuation: leg energy plus the ground's stored spring energy never rises.

    ``d/dt (E_leg + k_y delta^2 / 2) = -k_y delta ydot^2 / v_y_max <= 0`` for the Geyer-Herr vertical
    law; sliding friction and the stick spring's damping term dissipate likewise.
    """
    leg, (x0, r) = DROP_LEG, _drop(name)
    height = DROPS[name][2]
    e = total_energy(leg, r.x, passive=True) + _ground_energy(leg, r)
    scale = abs(e[0]) + leg.energy(x0)[0] + leg.body_weight * height
    rise = e - np.minimum.accumulate(e)
    assert rise.max() <= 1e-9 * scale
    assert e[0] - e[-1] > 0.5 * leg.body_weight * height  # and most of the drop's energy is gone


@pytest.mark.parametrize("name", list(DROPS))
def test_drop_obeys_impulse_momentum_with_the_reported_ground_force(name: str) -> None:
    """``M (v_com(t) - v_com(0)) = integral (F_pg - M g e_y) dt``: the force that moves the leg is the one reported."""
    leg, (_, r) = DROP_LEG, _drop(name)
    tr = r.trajectory
    vc = independent_com_velocity(leg.leg, r.x)
    net = tr.ground - np.array([0.0, leg.body_weight])
    impulse = np.concatenate([np.zeros((1, 2)), np.cumsum(0.5 * (net[1:] + net[:-1]) * np.diff(tr.t)[:, None], 0)])
    ground_impulse = np.sum(0.5 * (tr.ground[1:, 1] + tr.ground[:-1, 1]) * np.diff(tr.t))
    assert ground_impulse > 0.5 * leg.body_weight * r.t[-1]
    np.testing.assert_allclose(leg.leg.mass * (vc - vc[0]), impulse, rtol=0, atol=1e-3 * ground_impulse)


@pytest.mark.parametrize("name", list(DROPS))
def test_ground_force_follows_the_geyer_herr_law_on_every_sample(name: str) -> None:
    """The reported ground force against the law evaluated here, with the foot velocity ``E(q) v``."""
    leg, (_, r) = DROP_LEG, _drop(name)
    tr, gp = r.trajectory, leg.ground
    k_y, k_x = gp.stiffness(leg.body_weight)
    foot_vel = np.array([leg.contact_jacobian(x[0:4]) @ x[4:8] for x in r.x])
    np.testing.assert_allclose(tr.foot, [leg.foot_position(x[0:4]) for x in r.x], rtol=0, atol=1e-12)
    tol = 1e-7 * leg.body_weight  # samples at located events lie within ~1e-10 m of the surface

    delta = np.maximum(-tr.foot[:, 1], 0.0)
    f_y = k_y * delta * np.maximum(1.0 - foot_vel[:, 1] / gp.v_y_max, 0.0)
    np.testing.assert_allclose(tr.ground[:, 1], f_y, rtol=0, atol=tol)
    assert tr.ground[:, 1].max() > 2 * leg.body_weight  # a real impact
    assert np.all(tr.ground[~tr.contact] == 0.0)

    slide = tr.contact & ~tr.stick
    np.testing.assert_allclose(np.abs(tr.ground[slide, 0]), gp.mu_slide * tr.ground[slide, 1], rtol=0, atol=tol)
    stick = tr.stick
    assert stick.sum() > 100
    dx = _stick_stretch(tr)
    f_x = -k_x * dx * (1.0 + np.sign(dx) * foot_vel[:, 0] / gp.v_x_max)
    np.testing.assert_allclose(tr.ground[stick, 0], f_x[stick], rtol=0, atol=tol)
    # Sticking holds only inside the friction cone.
    assert np.all(np.abs(tr.ground[stick, 0]) <= gp.mu_stick * tr.ground[stick, 1] + 1e-6 * leg.body_weight)


def test_dropped_leg_comes_to_rest_at_the_static_penetration() -> None:
    leg = Leg()
    x0 = _standing_start(leg, -math.pi / 2, -0.35, 0.05, (0.0, 0.0, 0.0, 0.0))
    r = leg.rollout(x0, 12.0)  # the slowest mode decays by about 1/e per 1.7 s
    assert r.status == Status.FINISHED
    tr = r.trajectory
    assert np.all(tr.f_v == 0.0), "the hip must stay above the virtual surface"
    k_y, _ = leg.ground.stiffness(leg.body_weight)
    static = leg.body_weight / k_y
    assert static == pytest.approx(GroundParams().static_penetration)
    late = tr.t > tr.t[-1] - 0.5
    assert tr.contact[late].all()
    assert np.abs(tr.x[late, 4:8]).max() < 1e-3
    # Within 1 % is the specification; the model meets it with ample margin, so check 0.2 %.
    assert -tr.foot[-1, 1] == pytest.approx(static, rel=2e-3)
    assert tr.ground[-1, 1] == pytest.approx(leg.body_weight, rel=2e-3)
    assert abs(tr.ground[-1, 0]) < 0.01 * leg.body_weight
