"""The fast fixed-step RK4 stride simulator against the scipy reference (:mod:`sebic.model.reference`).

The reference integrates the same generated model with an adaptive implicit method and located
events, and implements the discrete logic in plain Python. At the DEFAULT ``SimulationSettings()``
the fast path must agree with it within 1e-4 per component of the next impact state and 1e-5 s in
stride, stance and bearing time, with the same status, the same number of events and of stick/slip
transitions; the ground friction demand within 1e-6 (5e-4 where a floor crossing sets it: the
fast path interpolates within its step; 2e-3 for the demand while sticking), the peak vertical
ground force within 0.1 % (0.5 % below at a landing spike) and the load at a slip out of sticking
within 0.1 % or 2 % BW.

Run with ``-s`` to see the agreement table (worst difference per case, and run times).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from sebic import profiles
from sebic.model import (
    ActuationParams,
    HipDisturbance,
    Leg,
    SimulationSettings,
    SquarePulse,
    Status,
    sigma_for_width,
)
from sebic.model.reference import SLIDE_TO_STICK, STICK_TO_SLIDE, ReferenceLog, reference_rollout, reference_stride
from sebic.model.results import StrideResult, Trajectory

W = sigma_for_width
_REALISABLE = profiles.load("realisable")
_BASE = _REALISABLE.baseline_gait()
S0 = np.array([-math.pi / 2 + 0.25, -0.35, 0.0, 0.0, 1.0, -0.5])
TH0 = np.array([100.0, 900.0, W(0.05), W(0.05), 0.05, 0.05])
BW = Leg().body_weight

STATE_TOL = 1e-4  # per component of the impact state (rad, rad/s, m/s)
TIME_TOL = 1e-5  # stride time, stance and bearing times (s)
FRICTION_TOL = 1e-6  # ground friction demand (1)
FLOOR_CROSSING_FRICTION_TOL = 5e-4  # the same where a floor crossing sets it (interpolated in the step)
# The demand while sticking (below mu_slide, it is not hidden by a slide): the fast path's step ends
# and interpolated crossings against the reference's dense points.
STICK_FRICTION_TOL = 2e-3
GROUND_FORCE_RTOL = 1e-3  # peak vertical ground force, relative
SPIKE_FORCE_RTOL = 5e-3  # the same below the reference at a landing spike (step-end samples)
SLIP_LOAD_ATOL = 0.02 * BW  # vertical ground force at a slip out of sticking (N)

#: id -> (leg, impact state, action, disturbance, t0)
CASES = {
    "nominal": (Leg(), S0, TH0, None, 0.0),
    "other_state": (
        Leg(),
        np.array([-math.pi / 2 + 0.3, -0.45, -1.0, 0.5, 1.3, -0.7]),
        np.array([-50.0, 700.0, W(0.04), W(0.06), 0.04, 0.06]),
        None,
        0.0,
    ),
    "passive_bounce": (Leg(), np.array([-math.pi / 2 + 0.5, -0.9, 0.0, 0.0, 1.0, -1.0]), np.zeros(6), None, 0.0),
    "joint_torque": (
        Leg(actuation=ActuationParams(model="joint_torque")),
        S0,
        np.array([50.0, 300.0, W(0.05), W(0.05), 0.03, 0.03]),
        None,
        0.0,
    ),
    # The window (25 ms) ends inside the stance (about 35 ms): a time event in both simulators.
    "window_in_stance": (Leg(actuation=ActuationParams(gate="window", window=0.025)), S0, TH0, None, 0.0),
    # A 3 kN, 3 ms vertical kick: slide, stick, slip again, lift off.
    "kick": (Leg(), S0, np.array([0.0, 3000.0, W(0.05), W(0.003), 0.05, 0.01]), None, 0.0),
    # One body weight forward at the hip from 10 ms into the stride for 100 ms (both edges are time
    # events, one in the stance, one in flight); the stride starts at t0 = 0.5 s. The foot unloads
    # while still below the surface and sticks for zero time (the reference's dx = 0 tie-break).
    "hip_pulse": (Leg(), S0, TH0, HipDisturbance(pulses=(SquarePulse(BW, 0.1, 0.51),)), 0.5),
    # The realisable baseline with its first pulse 0.7 % later: the foot still sticks as it unloads
    # through the floor, where |F_x| / F_y climbs to about 0.86 (the step-end samples show 0.8).
    "unloading_stick": (_REALISABLE.leg, _BASE.impact_state, _BASE.theta * [1, 1, 1, 1, 1.007, 1], None, 0.0),
}

_REPORT: list[str] = []


def _fast_stick_slip(traj: Trajectory) -> int:
    """Stick/slip transitions of a fast-path trajectory: stick flag changes within a contact."""
    within = traj.contact[1:] & traj.contact[:-1]
    return int(np.sum((traj.stick[1:] != traj.stick[:-1]) & within))


def _run(case: str) -> tuple[StrideResult, StrideResult, StrideResult, ReferenceLog, float, float]:
    leg, s, th, dist, t0 = CASES[case]
    fast_traj = leg.stride(s, th, disturbance=dist, t0=t0, trajectory=True)
    start = time.perf_counter()
    fast = leg.stride(s, th, disturbance=dist, t0=t0)
    t_fast = time.perf_counter() - start
    logs: list[ReferenceLog] = []
    start = time.perf_counter()
    ref = reference_stride(leg, s, th, disturbance=dist, t0=t0, log=logs)
    t_ref = time.perf_counter() - start
    return fast, fast_traj, ref, logs[0], t_fast, t_ref


@pytest.fixture(scope="module", autouse=True)
def _report():
    yield
    if _REPORT:
        s = SimulationSettings()
        print(f"\nfast path vs reference at h_ground={s.h_ground}, h_air={s.h_air}:")
        print("\n".join(_REPORT))


@pytest.mark.parametrize("case", list(CASES))
def test_fast_path_agrees_with_reference(case: str, record_property) -> None:
    fast, fast_traj, ref, log, t_fast, t_ref = _run(case)
    leg = CASES[case][0]
    diff = np.abs(fast.impact_state - ref.impact_state)
    dt = abs(fast.stride_time - ref.stride_time)
    record_property("max_state_diff", float(diff.max()))
    record_property("stride_time_diff", dt)
    _REPORT.append(
        f"  {case:17s} status {fast.status.label}/{ref.status.label}  max|d state| {diff.max():.2e} "
        f"(per component {np.array2string(diff, precision=1)})  |d T| {dt:.1e}  events {fast.events}/{ref.events}"
        f"  |d bearing| {abs(fast.bearing_time - ref.bearing_time):.1e}"
        f"  fast {1e3 * t_fast:.1f} ms, reference {t_ref:.2f} s"
    )
    assert ref.status == Status.OK, "every case is a complete stride"
    assert fast.status == ref.status
    # The trajectory run and the plain run are the same simulation.
    np.testing.assert_array_equal(fast_traj.impact_state, fast.impact_state)
    assert np.all(diff <= STATE_TOL), f"impact states differ by {diff} (tolerance {STATE_TOL})"
    assert dt <= TIME_TOL
    assert abs(fast.stance_time - ref.stance_time) <= TIME_TOL
    assert abs(fast.int_actuation - ref.int_actuation) <= 1e-3 * max(1.0, ref.int_actuation)
    assert fast.events == ref.events
    assert _fast_stick_slip(fast_traj.trajectory) == len(log.stick_slip)
    # Ground-only metrics: the bearing time, the friction demand (both simulators sample located
    # events' instants) and the vertical peak (the fast path samples step ends and events only).
    assert abs(fast.bearing_time - ref.bearing_time) <= TIME_TOL
    assert 0 < ref.bearing_time <= ref.stance_time
    tol = FLOOR_CROSSING_FRICTION_TOL if case == "unloading_stick" else FRICTION_TOL
    assert abs(fast.ground_friction - ref.ground_friction) <= tol
    assert abs(fast.stick_friction - ref.stick_friction) <= STICK_FRICTION_TOL
    # While the foot slides its demand is mu_slide exactly: the demand is the larger of the two.
    assert ref.ground_friction == pytest.approx(max(ref.stick_friction, leg.ground.mu_slide), abs=1e-9)
    # The realisable leg lands hard (a 24 BW spike within 2 ms): there the step-end samples miss
    # 0.27 % of the peak.
    rtol = SPIKE_FORCE_RTOL if case == "unloading_stick" else GROUND_FORCE_RTOL
    peak = ref.peak_ground_force
    assert peak * (1 - rtol) <= fast.peak_ground_force <= peak * (1 + GROUND_FORCE_RTOL)
    # The load at the largest slip out of sticking, each simulator's at its located event. A foot
    # that unloads as it slips (kick: F_y falls 0.7 N, 1 % BW, in the 3 us between the two event
    # instants) differs by that much.
    assert fast.slip_load == pytest.approx(ref.slip_load, rel=GROUND_FORCE_RTOL, abs=SLIP_LOAD_ATOL)
    assert (ref.slip_load > 0) == any(k == STICK_TO_SLIDE for _, k in log.stick_slip)


def test_cases_exercise_stick_and_slip() -> None:
    """The case set really contains stick/slip transitions and a zero-length stick."""
    _, _, _, log, _, _ = _run("kick")
    kinds = [k for _, k in log.stick_slip]
    assert SLIDE_TO_STICK in kinds and STICK_TO_SLIDE in kinds
    _, _, _, log, _, _ = _run("hip_pulse")
    times = [t for t, _ in log.stick_slip]
    assert len(times) == 4 and times[3] - times[2] < 1e-9  # stick and slip at the same instant
    # A demand set where the unloading force crosses the floor, above every loaded sample.
    fast, traj, ref, _, _, _ = _run("unloading_stick")
    tr = traj.trajectory
    floor = _REALISABLE.leg.settings.grf_floor * _REALISABLE.leg.body_weight
    loaded = tr.ground[:, 1] > floor
    sampled = np.max(np.abs(tr.ground[loaded, 0]) / tr.ground[loaded, 1])
    assert sampled <= _REALISABLE.leg.ground.mu_slide + 1e-9 < ref.ground_friction - 0.05


def test_status_agrees_when_the_leg_does_not_lift_off() -> None:
    leg = Leg()
    fast = leg.stride(S0, np.zeros(6))
    ref = reference_stride(leg, S0, np.zeros(6), method="DOP853")
    assert fast.status == ref.status == Status.NO_LIFTOFF
    assert ref.stride_time == pytest.approx(leg.settings.t_stance_max)


def test_window_gate_longer_than_the_stance() -> None:
    """The default 0.3 s window outlasts the stance; the gate is time-based only (no liftoff edge)."""
    leg = Leg(actuation=ActuationParams(gate="window"))
    fast, ref = leg.stride(S0, TH0), reference_stride(leg, S0, TH0)
    assert np.all(np.abs(fast.impact_state - ref.impact_state) <= STATE_TOL)


def test_reference_is_converged() -> None:
    """Two independent integrators (implicit Radau, explicit DOP853) give the same stride."""
    leg = Leg()
    a = reference_stride(leg, S0, TH0)
    b = reference_stride(leg, S0, TH0, method="DOP853", rtol=1e-12, atol=1e-14)
    assert np.abs(a.impact_state - b.impact_state).max() < 1e-8
    assert abs(a.stride_time - b.stride_time) < 1e-10
    assert a.events == b.events


def test_reference_stride_ends_on_the_ground() -> None:
    leg = Leg()
    r = reference_stride(leg, S0, TH0)
    foot = leg.foot_position(r.state[0:4])
    assert abs(foot[1]) < 1e-9
    assert r.stride_length == pytest.approx(foot[0])
    assert 0 < r.stance_time < r.stride_time
    assert r.mean_velocity == pytest.approx((r.state[2] - leg.full_state(S0)[2]) / r.stride_time)


def test_reference_conserves_energy_in_free_flight() -> None:
    """Without ground and passive elements the generated dynamics conserve the generated energy."""
    leg = Leg()
    x0 = leg.full_state(S0)
    x0[3] += 0.3
    x0[4:8] = [2.0, -3.0, 1.0, 2.0]
    roll = reference_rollout(leg, x0, 0.3, ground=False, passive=False)
    assert roll.status == Status.FINISHED
    e = np.array([sum(leg.energy(x, passive=False)) for x in roll.x])
    assert np.abs(e - e[0]).max() < 1e-8
    fast = leg.rollout(x0, 0.3, ground=False, passive=False)
    np.testing.assert_allclose(fast.x[-1], roll.x[-1], atol=1e-8)


def test_rollout_agrees_with_reference() -> None:
    """A drop from 5 cm, a stance with pulses, a flight and a second landing (0.3 s)."""
    leg = Leg()
    x0 = leg.full_state(S0)
    x0[3] += 0.05
    fast = leg.rollout(x0, 0.3, TH0)
    ref = reference_rollout(leg, x0, 0.3, TH0)
    assert fast.status == ref.status == Status.FINISHED
    assert fast.t[-1] == pytest.approx(0.3) and ref.t[-1] == pytest.approx(0.3)
    assert np.abs(fast.x[-1] - ref.x[-1]).max() <= STATE_TOL
    assert fast.int_actuation == pytest.approx(ref.int_actuation, rel=1e-4)
    n_fast = np.count_nonzero(np.diff(fast.trajectory.contact.astype(int)))
    n_ref = np.count_nonzero(np.diff(ref.trajectory.contact.astype(int)))
    assert n_fast == n_ref >= 4
