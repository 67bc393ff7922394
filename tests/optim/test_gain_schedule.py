"""GainSchedule: the speed family's LQR feedbacks, chosen by the nearest speed."""

from __future__ import annotations

import numpy as np
import pytest

from sebic import profiles
from sebic.optim.gain_schedule import GainSchedule, load_speed_family
from sebic.optim.speed_family import SpeedFamily


@pytest.fixture(scope="module")
def leg():
    return profiles.load("realisable").leg


@pytest.fixture(scope="module")
def family():
    return load_speed_family("realisable")


@pytest.fixture(scope="module")
def schedule(family, leg):
    return GainSchedule.from_family(family, leg, 1.0, 1.4)


def test_the_schedule_holds_the_family_gaits_in_the_range(schedule, family):
    rows = {round(r["v_ref"], 9): r for r in family.ok_rows()}
    assert schedule.speeds == pytest.approx((1.0, 1.1, 1.2, 1.3, 1.4), abs=1e-12)
    for v, fb, e in zip(schedule.speeds, schedule.feedbacks, schedule.efforts, strict=True):
        row = rows[round(v, 9)]
        np.testing.assert_array_equal(fb.s_star, row["impact_state"])
        np.testing.assert_array_equal(fb.theta_star, row["theta"])
        assert e == row["effort"]


def test_at_each_fixed_point_the_scheduled_stride_repeats_itself_at_its_speed(schedule, leg):
    for v in schedule.speeds:
        s = schedule.fixed_point(v)
        theta = schedule.action(s, v)
        np.testing.assert_array_equal(theta, schedule.feedback(v).theta_star)  # no deviation, no correction
        result = leg.stride(s, theta)
        assert result.ok
        assert result.mean_velocity == pytest.approx(v, abs=1e-6)
        np.testing.assert_allclose(result.impact_state, s, atol=1e-6)
        assert result.effort == pytest.approx(schedule.effort(v), rel=1e-6)


def test_the_nearest_speed_is_chosen_and_a_tie_goes_to_the_slower(schedule):
    assert schedule.speeds[schedule.index(1.04)] == pytest.approx(1.0)
    assert schedule.speeds[schedule.index(1.16)] == pytest.approx(1.2)
    assert schedule.index(0.3) == 0 and schedule.index(9.0) == len(schedule.speeds) - 1
    two = GainSchedule((1.0, 2.0), schedule.feedbacks[:2], (1.0, 2.0))
    assert two.index(1.5) == 0
    assert two.feedback(1.5) is schedule.feedbacks[0]


def test_a_range_outside_the_family_is_refused_naming_both(family, leg):
    with pytest.raises(ValueError, match=r"outside what the speed family covers, \[0.5, 2.2\]"):
        GainSchedule.from_family(family, leg, 0.8, 2.5)
    with pytest.raises(ValueError, match="empty"):
        GainSchedule.from_family(family, leg, 1.5, 1.0)
    failed = SpeedFamily("realisable", tuple(r for r in family.rows if not r["ok"]), 0.0)
    with pytest.raises(ValueError, match="no ok gait"):
        GainSchedule.from_family(failed, leg)
    with pytest.raises(ValueError, match="no ok gait within"):
        GainSchedule.from_family(family, leg, 1.01, 1.02)


def test_the_schedule_validates_its_parts(schedule):
    with pytest.raises(ValueError, match="increase"):
        GainSchedule((1.2, 1.0), schedule.feedbacks[:2], (1.0, 1.0))
    with pytest.raises(ValueError, match="one feedback and one effort"):
        GainSchedule((1.0,), schedule.feedbacks[:2], (1.0,))
