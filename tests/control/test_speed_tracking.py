"""Speed tracking: the settle count by hand, and the gain-scheduled baseline over a schedule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sebic import profiles
from sebic.control import OpenLoop
from sebic.control.speed_tracking import ScheduledFeedback, settle_strides, track_speeds
from sebic.optim.gain_schedule import GainSchedule, load_speed_family


@pytest.fixture(scope="module")
def leg():
    return profiles.load("realisable").leg


@pytest.fixture(scope="module")
def schedule(leg):
    return GainSchedule.from_family(load_speed_family("realisable"), leg, 0.8, 2.0)


@pytest.mark.parametrize(
    ("velocities", "expected"),
    [
        ([0.5, 0.9, 1.0, 0.97, 1.02], 2),
        ([1.0, 0.9, 1.0], 2),  # left the band once: counted from the last exit
        ([1.0, 1.04, 0.96], 0),
        ([1.0, 1.0, 0.94], None),  # the last stride is outside: never settled
        ([], None),
    ],
)
def test_settle_strides_by_hand(velocities, expected):
    assert settle_strides(np.array(velocities), 1.0, 0.05) == expected


def test_the_band_is_relative_to_the_reference():
    assert settle_strides(np.array([1.91, 2.09]), 2.0, 0.05) == 0  # 5 % of 2 m/s is 0.1 m/s
    assert settle_strides(np.array([0.94, 0.96]), 1.0, 0.05) == 1


def test_the_gain_schedule_holds_one_speed_at_its_optimum(schedule, leg):
    run = track_speeds(ScheduledFeedback(schedule), (1.2,), schedule=schedule, leg=leg, strides_per_speed=5)
    assert run.completed and run.settle == (0,)
    np.testing.assert_allclose(run.velocity, 1.2, atol=1e-6)
    assert run.effort_settled[0] == pytest.approx(schedule.effort(1.2), rel=1e-6)
    assert run.segments()[0]["effort_ratio"] == pytest.approx(1.0, rel=1e-6)


def test_the_gain_schedule_follows_the_issue_schedule(schedule, leg):
    run = track_speeds(ScheduledFeedback(schedule), (1.0, 1.8, 1.2), schedule=schedule, leg=leg)
    assert run.completed and len(run.velocity) == 60
    np.testing.assert_array_equal(run.v_ref, np.repeat([1.0, 1.8, 1.2], 20))
    assert run.settle[0] == 0  # it starts at the 1.0 m/s gait
    for k, seg in zip(run.settle[1:], run.segments()[1:], strict=True):
        assert k is not None and 0 < k < 15  # a change takes strides, then holds
        assert abs(seg["final_velocity"] - seg["v_ref"]) <= 0.05 * seg["v_ref"]
        assert seg["effort_ratio"] == pytest.approx(1.0, abs=0.05)  # back at the family's gait


def test_a_controller_that_ignores_the_speed_is_refused_and_speeds_are_checked(schedule, leg):
    with pytest.raises(ValueError, match="not speed-aware"):
        track_speeds(OpenLoop(schedule.feedbacks[0].theta_star), (1.0,), schedule=schedule, leg=leg)
    with pytest.raises(ValueError, match=r"\[2.4\] m/s outside what the speed family covers"):
        track_speeds(ScheduledFeedback(schedule), (1.0, 2.4), schedule=schedule, leg=leg)
    with pytest.raises(ValueError, match="strides_per_speed"):
        track_speeds(ScheduledFeedback(schedule), (1.0,), schedule=schedule, leg=leg, strides_per_speed=0)


def test_scheduled_feedback_acts_with_the_nearest_gait(schedule):
    ctrl = ScheduledFeedback(schedule, v_ref=1.0)
    s = schedule.fixed_point(1.0) + 0.01
    np.testing.assert_array_equal(ctrl.actions(s[None, :])[0], schedule.feedback(1.0).action(s))
    ctrl.set_v_ref(1.76)
    np.testing.assert_array_equal(ctrl.actions(s[None, :])[0], schedule.feedback(1.8).action(s))
    with pytest.raises(ValueError, match="v_ref"):
        ctrl.set_v_ref(-1.0)
    assert math.isclose(ctrl.v_ref, 1.76)
