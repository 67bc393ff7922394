"""Random screening of one-stride starts and constrained continuation in speed."""

import numpy as np
import pytest

from sebic.model import ActionBounds, ActuationParams, Leg
from sebic.optim.baseline import load_baseline
from sebic.optim.gait_search import GaitConstraints, StartRanges, continue_in_speed, screen_starts

# A joint-torque gait inside the hardware bounds at 1.05 m/s (stance 46 %, friction demand 0.8, foot
# sticking for most of the stance): screen_starts(seed 41, 10000 starts) then
# polish_fixed_point(..., v_ref=None).
S_JT = np.array(
    [
        -1.1344157488534148,
        0.03129254980540363,
        -3.6913912441297905,
        -1.0880811172267022,
        2.4293093705454445,
        -0.09148470162283938,
    ]
)
THETA_JT = np.array(
    [
        -551.2320467616488,
        521.8901536599811,
        6983.2257596475865,
        4912.003057448773,
        0.08757501566697032,
        0.15072758692367255,
    ]
)


@pytest.fixture(scope="module")
def jt_leg():
    return Leg(actuation=ActuationParams(model="joint_torque", bounds=ActionBounds.hardware()))


def test_continuation_reaches_a_faster_constrained_fixed_point(jt_leg):
    c = GaitConstraints.paper_like(min_stick_fraction=0.3)
    assert c.violations(jt_leg, S_JT, THETA_JT) == ()
    res = continue_in_speed(jt_leg, S_JT, THETA_JT, v_goal=1.2, constraints=c, time_limit=120.0)
    assert res.ok, res.message
    assert res.speed == 1.2
    r = jt_leg.stride(res.impact_state, res.theta)
    assert r.ok
    assert np.max(np.abs(r.impact_state - res.impact_state)) <= 1e-6
    assert r.mean_velocity == pytest.approx(1.2, rel=1e-4)
    assert 0.3 <= r.stance_fraction <= 0.6
    assert r.peak_friction <= 0.8 + 1e-6
    assert ActionBounds.hardware().contains(res.theta)
    assert c.violations(jt_leg, res.impact_state, res.theta) == ()
    assert res.steps[-1].accepted and res.steps[-1].target == 1.2


def test_constraints_flag_the_baseline_short_stance():
    g = load_baseline()
    bad = GaitConstraints.paper_like().violations(g.leg, g.impact_state, g.theta)
    assert len(bad) == 1 and bad[0].startswith("stance fraction")
    assert GaitConstraints().violations(g.leg, g.impact_state, g.theta) == ()


def test_continuation_reports_an_infeasible_start(jt_leg):
    # stance 46 % cannot be pushed below 5 % by a nearby step: the start itself is rejected
    c = GaitConstraints(stance_fraction=(0.0, 0.05))
    res = continue_in_speed(jt_leg, S_JT, THETA_JT, v_goal=1.2, constraints=c, max_iter=5)
    assert not res.ok and res.impact_state is None and np.isnan(res.speed)
    assert len(res.steps) == 1 and not res.steps[0].accepted


def test_screening_is_reproducible_and_ranks_by_mismatch(jt_leg):
    a = screen_starts(jt_leg, 60, seed=3, iterates=2, keep=10)
    b = screen_starts(jt_leg, 60, seed=3, iterates=2, keep=10)
    assert sum(a.status_counts.values()) == 60
    assert len(a.candidates) == 10
    mism = [c.mismatch for c in a.candidates]
    assert mism == sorted(mism) and mism[0] < 0.5
    for ca, cb in zip(a.candidates, b.candidates, strict=True):
        np.testing.assert_array_equal(ca.theta, cb.theta)
        np.testing.assert_array_equal(ca.impact_state, cb.impact_state)
        assert ActionBounds.hardware().contains(ca.theta)
    # the reported mismatch is the stride's (with the leg's own settings it is the same stride)
    c = a.candidates[0]
    r = jt_leg.stride(c.impact_state, c.theta)
    assert np.max(np.abs(r.impact_state - c.impact_state)) == pytest.approx(c.mismatch, rel=1e-9, abs=1e-12)


def test_invalid_arguments_raise(jt_leg):
    with pytest.raises(ValueError):
        GaitConstraints(stance_fraction=(0.6, 0.3))
    with pytest.raises(ValueError):
        screen_starts(jt_leg, 0, seed=1)
    with pytest.raises(ValueError):
        StartRanges(impact_low=(0, 0, 0, 0, 0, 0), impact_high=(-1, 0, 0, 0, 0, 0))
    with pytest.raises(ValueError):
        continue_in_speed(jt_leg, S_JT, THETA_JT, dv=0.0)
