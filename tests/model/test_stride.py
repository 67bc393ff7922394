"""Stride simulator behaviour: statuses, determinism, batching, metrics against the trajectory."""

import math

import numpy as np
import pytest

from sebic import profiles
from sebic.model import (
    ACTION_NAMES,
    ActuationParams,
    HipDisturbance,
    HipSurfaceParams,
    Leg,
    PassiveParams,
    SimulationSettings,
    SquarePulse,
    Status,
    sigma_for_width,
)

S0 = np.array([-np.pi / 2 + 0.25, -0.35, 0.0, 0.0, 1.0, -0.5])
THETA = np.array([100.0, 900.0, sigma_for_width(0.05), sigma_for_width(0.05), 0.05, 0.05])
NO_ACTION = np.array([0.0, 0.0, 100.0, 100.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def leg():
    return Leg()


@pytest.fixture(scope="module")
def hop(leg):
    return leg.stride(S0, THETA, trajectory=True)


def test_hop_reaches_the_next_touchdown_on_the_ground(leg, hop):
    assert hop.status == Status.OK
    foot = leg.foot_position(hop.state[0:4])
    assert abs(foot[1]) < 1e-9  # located touchdown: foot on y = 0
    assert foot[0] == pytest.approx(hop.stride_length, abs=1e-12)
    assert 0 < hop.stance_time < hop.stride_time
    assert hop.mean_velocity == pytest.approx((hop.state[2] - leg.full_state(S0)[2]) / hop.stride_time)


def test_metrics_agree_with_the_trajectory(leg):
    # Pulses that end before liftoff, so sampling the gated force at step ends loses nothing.
    theta = np.array([60.0, 1200.0, sigma_for_width(0.012), sigma_for_width(0.012), 0.012, 0.014])
    hop = leg.stride(S0, theta, trajectory=True)
    assert hop.ok
    tr = hop.trajectory
    np.testing.assert_allclose(tr.t[[0, -1]], [0.0, hop.stride_time], atol=1e-12)
    force = np.linalg.norm(tr.actuation, axis=1)
    assert np.trapezoid(force, tr.t) == pytest.approx(hop.int_actuation, rel=1e-4)
    assert hop.effort == pytest.approx(hop.int_actuation / abs(hop.stride_length))
    assert np.max(force) == pytest.approx(hop.peak_actuation, rel=1e-9)
    # Actuation only while in contact during the stance.
    assert np.all(force[~tr.contact] == 0.0)
    assert np.all(force[tr.t > hop.stance_time + 1e-12] == 0.0)
    # The stance ends when contact last ends; no contact after it until the touchdown sample.
    after = (tr.t > hop.stance_time + 1e-12) & (tr.t < hop.stride_time - 1e-12)
    assert not np.any(tr.contact[after])
    assert np.max(tr.foot[after, 1]) > leg.settings.clearance
    grf = tr.ground + tr.actuation
    loaded = grf[:, 1] > 0.1 * leg.body_weight
    assert np.max(np.abs(grf[loaded, 0]) / grf[loaded, 1]) == pytest.approx(hop.peak_friction, rel=1e-9)
    assert np.max(grf[:, 1]) == pytest.approx(hop.peak_grf, rel=1e-9)


def _time_above(t: np.ndarray, g: np.ndarray) -> float:
    """Time with ``g > 0`` of samples ``g`` (n,) at ``t`` (n,), crossings interpolated linearly."""
    dt, g0, g1 = np.diff(t), g[:-1], g[1:]
    both, one = (g0 > 0) & (g1 > 0), (g0 > 0) != (g1 > 0)
    part = np.where(one, dt * (np.maximum(g0, 0) + np.maximum(g1, 0)) / np.where(one, np.abs(g0 - g1), 1.0), 0.0)
    return float(np.sum(np.where(both, dt, part)))


def test_ground_only_metrics_agree_with_the_trajectory(leg, hop):
    """The ground-only peaks are the maxima over the samples, event left limits included."""
    tr = hop.trajectory
    floor = leg.settings.grf_floor * leg.body_weight
    ground = tr.ground
    loaded = ground[:, 1] > floor
    assert np.max(np.abs(ground[loaded, 0]) / ground[loaded, 1]) == pytest.approx(hop.ground_friction, rel=1e-12)
    assert np.max(ground[:, 1]) == pytest.approx(hop.peak_ground_force, rel=1e-12)
    # The pulse pushes down on the planted foot (A_y > 0): the contact carries more than the ground.
    assert hop.peak_contact_force == hop.peak_grf > hop.peak_ground_force
    assert hop.contact_friction == hop.peak_friction
    # Bearing: the floor crossings interpolated between samples, within the stance.
    assert hop.bearing_time == pytest.approx(_time_above(tr.t, ground[:, 1] - floor), abs=1e-9)
    assert 0 < hop.bearing_time < hop.stance_time
    assert hop.bearing_fraction == pytest.approx(hop.bearing_time / hop.stride_time)
    assert hop.bearing_fraction < hop.stance_fraction


def test_ground_friction_reaches_mu_stick_at_the_slip():
    """A loaded stick -> slide event: the ground friction at the event's instant is mu_stick.

    With joint torques the contact carries no pulse, so ``peak_friction`` is the ground's own
    friction too, but sampled only at step ends after the transition (the foot already sliding at
    ``mu_slide``): it stays below ``mu_stick``.
    """
    leg = Leg(actuation=ActuationParams(model="joint_torque"))
    theta = np.array([50.0, 300.0, sigma_for_width(0.05), sigma_for_width(0.05), 0.03, 0.03])
    r = leg.stride(S0, theta, trajectory=True)
    assert r.ok
    mu_stick = leg.ground.mu_stick
    assert r.ground_friction == pytest.approx(mu_stick, abs=1e-6)
    assert r.peak_friction < mu_stick - 0.01  # 0.8845 at the default settings
    # The slip is loaded (above the floor) and its left limit is the trajectory's sample at mu_stick.
    tr = r.trajectory
    slip = np.flatnonzero(tr.stick[:-1] & ~tr.stick[1:] & tr.contact[1:])
    assert len(slip) == 1
    f_x, f_y = tr.ground[slip[0]]
    assert f_y > leg.settings.grf_floor * leg.body_weight
    assert abs(f_x) / f_y == pytest.approx(mu_stick, abs=1e-6)
    # Otherwise the two families coincide in this model (the vertical peak is not at an event).
    assert r.peak_ground_force == pytest.approx(r.peak_grf, rel=1e-12)
    assert r.slip_load == pytest.approx(f_y, rel=1e-12)


@pytest.mark.parametrize("t1_scale", [0.98, 1.0, 1.02])
def test_slip_load_is_the_load_where_the_foot_slips_and_decides_the_demand(t1_scale):
    """The realisable baseline's foot slips out of sticking as it unloads: at 6 % BW, below the
    10 % floor (demand 0.8, its sliding start); a later first pulse moves the slip to 16 % BW, above
    the floor, and the demand is then mu_stick. ``slip_load`` is the trajectory's load at the slip."""
    prof = profiles.load("realisable")
    leg, gait = prof.leg, prof.baseline_gait()
    theta = gait.theta.copy()
    theta[4] *= t1_scale
    r = leg.stride(gait.impact_state, theta, trajectory=True)
    tr = r.trajectory
    slips = np.flatnonzero(tr.stick[:-1] & ~tr.stick[1:] & tr.contact[1:])
    assert len(slips) >= 1
    assert r.slip_load == pytest.approx(np.max(tr.ground[slips, 1]), rel=1e-12)
    floor = leg.settings.grf_floor * leg.body_weight
    if r.slip_load > floor:
        assert r.ground_friction == pytest.approx(leg.ground.mu_stick, abs=1e-6)
    else:
        assert r.ground_friction <= leg.ground.mu_slide + 1e-9
    assert (r.slip_load > floor) == (t1_scale > 1)


def test_same_input_same_result_and_batch_equals_single(leg):
    rng = np.random.default_rng(0)
    s = S0 + rng.normal(scale=0.01, size=(5, 6))
    th = THETA * (1 + rng.normal(scale=0.02, size=(5, 6)))
    batch = leg.strides(s, th)
    again = leg.strides(s, th)
    for i in range(5):
        one = leg.stride(s[i], th[i])
        assert batch[i].status == one.status == Status.OK
        np.testing.assert_array_equal(batch[i].impact_state, again[i].impact_state)
        np.testing.assert_allclose(batch[i].impact_state, one.impact_state, rtol=0, atol=1e-12)
        assert batch[i].stride_time == pytest.approx(one.stride_time, abs=1e-12)


def test_a_design_per_stride_equals_the_leg_of_that_design(leg):
    designs = [PassiveParams(k_knee=30.0, b_knee=0.0), PassiveParams(), PassiveParams(rest_hip=-1.4, k_hip=150.0)]
    batch = leg.strides(np.repeat(S0[None], 3, axis=0), THETA, passive=designs)
    for design, r in zip(designs, batch, strict=True):
        own = leg.with_(passive=design).stride(S0, THETA)
        assert r.status == own.status == Status.OK
        np.testing.assert_allclose(r.impact_state, own.impact_state, rtol=0, atol=1e-12)
        assert r.effort == pytest.approx(own.effort, abs=1e-12)
    assert abs(batch[0].stride_time - batch[1].stride_time) > 1e-3  # the design reaches the dynamics
    with pytest.raises(ValueError, match="passive must be 3 PassiveParams"):
        leg.strides(np.repeat(S0[None], 3, axis=0), THETA, passive=designs[:2])


def test_no_actuation_means_no_liftoff():
    leg = Leg(settings=SimulationSettings(t_stance_max=0.4))
    r = leg.stride(S0, NO_ACTION)
    assert r.status == Status.NO_LIFTOFF
    assert r.int_actuation == 0.0


def test_a_leg_without_springs_or_hip_surface_falls():
    leg = Leg(passive=PassiveParams(k_hip=0, k_knee=0, b_hip=0, b_knee=0), surface=HipSurfaceParams(stiffness=0))
    assert leg.stride(S0, NO_ACTION).status == Status.FELL


def test_long_flight_times_out():
    leg = Leg(settings=SimulationSettings(t_max=0.05))
    assert leg.stride(S0, np.array([0.0, 4000.0, 1e4, 1e4, 0.01, 0.01])).status == Status.TIMEOUT


@pytest.mark.parametrize("model", ["external", "joint_torque"])
def test_absurd_forces_give_a_diverged_status_not_an_exception(model):
    leg = Leg(actuation=ActuationParams(model=model))
    absurd = np.array([1e12, 1e12, 100.0, 100.0, 0.01, 0.01])
    with pytest.raises(ValueError, match="outside the action bounds"):
        leg.stride(S0, absurd)
    r = leg.stride(S0, absurd, check_bounds=False)  # outside the box on purpose
    assert r.status == Status.DIVERGED
    assert np.all(np.isfinite(r.state))


def test_hip_surface_integral_counts_only_below_its_height():
    high = Leg(surface=HipSurfaceParams(height=2.0, stiffness=100.0))
    r = high.stride(S0, THETA, trajectory=True)
    tr = r.trajectory
    assert np.all(tr.f_v >= 0)
    np.testing.assert_allclose(tr.f_v, np.maximum(100.0 * (2.0 - tr.x[:, 3]), 0), rtol=1e-9, atol=1e-9)
    assert r.int_hip_surface == pytest.approx(np.trapezoid(tr.f_v, tr.t), rel=1e-4)
    assert Leg().stride(S0, THETA).int_hip_surface == 0.0


def test_disturbance_edges_are_hit_exactly(leg):
    dist = HipDisturbance(pulses=(SquarePulse(amplitude=30.0, width=0.0333, onset=0.0123),))
    r = leg.stride(S0, THETA, disturbance=dist, trajectory=True)
    tr = r.trajectory
    for edge in (0.0123, 0.0123 + 0.0333):
        assert np.min(np.abs(tr.t - edge)) < 1e-12
    np.testing.assert_array_equal(tr.disturbance, dist.force(tr.t))
    # A forward push makes the stride end further forward than without it.
    assert r.state[2] > leg.stride(S0, THETA).state[2]


def test_window_gate_applies_pulses_for_the_window_only():
    leg = Leg(actuation=ActuationParams(gate="window", window=0.02))
    r = leg.stride(S0, THETA, trajectory=True)
    tr = r.trajectory
    on = np.linalg.norm(tr.actuation, axis=1) > 0
    assert np.any(on)
    assert np.max(tr.t[on]) <= 0.02 + 1e-12
    assert np.min(np.abs(tr.t - 0.02)) < 1e-12


def test_joint_torque_actuation_does_work_on_a_planted_foot():
    """The same pulses do far more work as joint torques than as an external force at the contact."""
    theta = np.array([0.0, 300.0, sigma_for_width(0.05), sigma_for_width(0.05), 0.03, 0.03])
    external = Leg().stride(S0, theta)
    torque = Leg(actuation=ActuationParams(model="joint_torque")).stride(S0, theta)
    assert torque.actuation_work > 5 * abs(external.actuation_work)


# ---- non-physical and degenerate requests ---------------------------------------------------------


@pytest.mark.parametrize("check_bounds", [True, False])
@pytest.mark.parametrize("sigma", [-100.0, 0.0, -0.0])
def test_non_positive_sigma_is_always_refused(check_bounds, sigma):
    leg = Leg()
    bad = THETA.copy()
    bad[3] = sigma
    with pytest.raises(ValueError, match=r"row 0: sigma_y .* must be positive"):
        leg.stride(S0, bad, check_bounds=check_bounds)
    batch = np.stack([THETA, THETA, bad])
    with pytest.raises(ValueError, match=r"row 2: sigma_y"):
        leg.strides(np.stack([S0] * 3), batch, check_bounds=check_bounds)


def test_actions_outside_the_bounds_are_refused_unless_asked():
    leg = Leg()
    b = leg.actuation.bounds
    for j, value in ((0, b.high[0] * 1.5), (1, -1.0), (2, 1.0), (4, -0.01), (5, 0.31)):
        bad = THETA.copy()
        bad[j] = value
        with pytest.raises(ValueError, match=rf"row 1: {ACTION_NAMES[j]} .* outside the action bounds"):
            leg.strides(np.stack([S0, S0]), np.stack([THETA, bad]))
    # check_bounds=False: exploration outside the box (a negative mu: the pulse peaks before touchdown)
    early = THETA.copy()
    early[4] = -0.01
    assert leg.stride(S0, early, check_bounds=False).status in set(Status)
    # the bounds themselves and round-off beyond them pass; a switched-off pulse (A = 0) is not checked
    leg.check_actions(np.stack([b.low, b.high, b.high * (1 + 1e-12)]))
    assert leg.stride(S0, np.zeros(6)).status == Status.NO_LIFTOFF  # simulated, not refused


def test_empty_batches_give_an_empty_list():
    leg = Leg()
    assert leg.strides(np.zeros((0, 6)), np.zeros((0, 6))) == []
    assert leg.strides(np.zeros((0, 6)), np.zeros((0, 6)), t0=np.zeros(0)) == []
    with pytest.raises(ValueError, match="rows"):
        leg.strides(np.zeros((0, 6)), np.zeros((2, 6)))


@pytest.mark.parametrize("rel_step", [0.0, -1e-4, math.nan, 0.5])
def test_degenerate_difference_steps_are_refused(rel_step):
    with pytest.raises(ValueError, match="rel_step"):
        Leg().stride_jacobian(S0, THETA, method="fd", rel_step=rel_step)
