"""sebic.control.evaluation: a controller's gait measured from the fixed point, failures reported not raised."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from sebic.control.controllers import Feedback, OpenLoop
from sebic.control.episode import ScoringRules
from sebic.control.evaluation import evaluate_controller
from sebic.control.rewards import TERMS, total
from sebic.optim import load_baseline


@pytest.fixture(scope="module")
def gait():
    return load_baseline()


def test_open_loop_at_its_fixed_point_repeats_the_baseline_stride(gait):
    ev = evaluate_controller(OpenLoop(gait.theta), 8, gait=gait)
    assert ev.survived and ev.strides == 8 and ev.termination == ""
    np.testing.assert_allclose(ev.impact_states, np.repeat(gait.impact_state[None], 9, axis=0), atol=1e-6)
    assert ev.mean_velocity == pytest.approx(1.5, abs=1e-4)
    assert ev.summary()["effort"] == pytest.approx(gait.metrics["effort"], rel=1e-4)
    assert ev.summary()["stance_fraction"] == pytest.approx(gait.metrics["stance_fraction"], rel=1e-4)
    assert all(ev.targets().values())
    # Both force families, per stride and in the summary: the contact force (ground + pulses) and
    # the ground's own; the bearing fraction within the stance fraction.
    summary = ev.summary()
    assert summary["friction_demand"] == pytest.approx(gait.metrics["peak_friction"], rel=1e-6)
    assert summary["peak_grf_bw"] == pytest.approx(gait.metrics["peak_grf_bw"], rel=1e-6)
    stride = gait.leg.stride(gait.impact_state, gait.theta)
    np.testing.assert_allclose(ev.ground_friction, stride.ground_friction, rtol=1e-6)
    np.testing.assert_allclose(ev.peak_ground_bw, stride.peak_ground_force / gait.leg.body_weight, rtol=1e-4)
    np.testing.assert_allclose(ev.bearing_fraction, stride.bearing_fraction, rtol=1e-4)
    assert summary["ground_friction_demand"] == pytest.approx(np.max(ev.ground_friction))
    assert summary["peak_ground_bw"] == pytest.approx(np.max(ev.peak_ground_bw))
    assert summary["bearing_fraction"] == pytest.approx(np.mean(ev.bearing_fraction))
    assert summary["peak_ground_bw"] < summary["peak_grf_bw"]
    assert 0 < summary["bearing_fraction"] < summary["stance_fraction"]
    # the per-stride return is the phase-3 total of the stored terms
    for row, r in zip(ev.terms, ev.returns, strict=True):
        assert r == pytest.approx(total(dict(zip(TERMS, row, strict=True)), 3))
    json.dumps(ev.to_dict())  # JSON-ready, per-stride data included


def test_a_failing_controller_is_reported_not_raised(gait):
    weak = gait.theta.copy()
    weak[0:2] = 0.0  # no pulses: the passive leg cannot keep hopping
    ev = evaluate_controller(OpenLoop(weak), 30, gait=gait)
    assert not ev.survived and ev.termination != "" and ev.strides < 30
    targets = ev.targets()
    assert not targets["no termination over 30 strides"]
    assert len(ev.thetas) == ev.strides and len(ev.impact_states) == ev.strides + 1


def test_a_friction_limit_ends_the_run_and_r_r_measures_to_the_given_point(gait):
    mu = float(gait.leg.stride(gait.impact_state, gait.theta).ground_friction)
    limited = evaluate_controller(
        OpenLoop(gait.theta), 5, gait=gait, rules=ScoringRules(max_friction=0.9 * mu, friction="ground")
    )
    assert limited.termination == "friction" and limited.strides == 1
    free = evaluate_controller(
        OpenLoop(gait.theta), 5, gait=gait, rules=ScoringRules(max_friction=1.1 * mu, friction="ground")
    )
    assert free.termination == "" and free.strides == 5
    shifted = gait.impact_state + np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0])  # one STATE_SCALE unit in omega_hip
    r_r = evaluate_controller(OpenLoop(gait.theta), 2, gait=gait, fixed_point=shifted).terms[:, TERMS.index("R_r")]
    np.testing.assert_allclose(r_r, np.exp(-((1.0 / 2.0) ** 2)), rtol=1e-5)


def test_trajectories_re_simulate_the_recorded_strides(gait):
    ev = evaluate_controller(OpenLoop(gait.theta), 4, gait=gait)
    strides = ev.trajectories(gait, last=2)
    assert len(strides) == 2
    for k, s in enumerate(strides):
        np.testing.assert_array_equal(s.impact_state, ev.impact_states[2 + k + 1])
        assert s.trajectory is not None and len(s.trajectory.t) > 10


def test_bad_arguments(gait):
    with pytest.raises(ValueError, match="strides"):
        evaluate_controller(OpenLoop(gait.theta), 0, gait=gait)
    with pytest.raises(ValueError, match="stride controller needs a non-empty name"):
        evaluate_controller(object(), 3, gait=gait)
    with pytest.raises(ValueError, match="no callable actions"):
        evaluate_controller(type("NoActions", (), {"name": "x"})(), 3, gait=gait)

    class Broken:
        name = "broken"

        def actions(self, states: np.ndarray) -> np.ndarray:
            return np.full((len(states), 6), np.nan)

    with pytest.raises(ValueError, match="broken"):
        evaluate_controller(Broken(), 3, gait=gait)


def test_profile_targets_read_the_profiles_limits():
    """The realisable profile's targets: ground friction <= 0.8, bearing stance 30-60 %, E_t within 5 %
    of the baseline's; its baseline's own LQR meets them all, and a wrong baseline E_t fails the last."""
    from sebic import profiles

    prof = profiles.load("realisable")
    gait = prof.baseline_gait()
    ev = evaluate_controller(Feedback(gait.controller()), 3, gait=gait)
    goals = ev.targets(prof.gait, gait.metrics["effort"])
    assert len(goals) == 6 and all(goals.values()), goals
    assert "ground friction demand <= 0.8 on every stride" in goals
    assert not all(ev.targets(prof.gait, 1.1 * gait.metrics["effort"]).values())
    tight = dataclasses.replace(prof.gait, max_friction=0.79)
    assert not ev.targets(tight)["ground friction demand <= 0.79 on every stride"]
    narrow = dataclasses.replace(prof.gait, stance_fraction=(0.3, 0.35))
    assert not ev.targets(narrow)["force-bearing stance 30%-35% on every stride"]
    # the paper profile sets no limit: only the three walking targets
    assert len(ev.targets(profiles.load("paper").gait)) == 3


def test_failed_survival_reaches_the_evaluation_of_a_failing_controller(gait):
    """No pulse (A_x = A_y = 0): the stance never ends; its R_s follows the rule it is scored under."""
    theta = gait.theta.copy()
    theta[:2] = 0.0
    zero = evaluate_controller(OpenLoop(theta), 5, gait=gait)
    partial = evaluate_controller(OpenLoop(theta), 5, gait=gait, rules=ScoringRules(failed_survival="partial"))
    assert zero.termination == partial.termination == "no_liftoff" and zero.strides == partial.strides == 1
    r_s = TERMS.index("R_s")
    assert zero.terms[0, r_s] == 0.0 and 0.0 < partial.terms[0, r_s] <= 2.0
    assert partial.returns[0] - zero.returns[0] == pytest.approx(partial.terms[0, r_s])
