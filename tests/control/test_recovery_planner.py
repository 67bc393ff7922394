"""Recovery planner: the oracle bit for bit without a vanishing push, a plan's predictions rebuilt
from single pushed strides, the least squares never worse than its starts, the replay through the
robustness protocol, and config errors."""

from __future__ import annotations

import numpy as np
import pytest

from sebic import profiles
from sebic.analysis.robustness import Push, RobustnessProtocol, run_pushes
from sebic.control.lookahead import LookaheadConfig, PushAwareLookahead
from sebic.control.recovery_planner import FAIL, PlanConfig, RecoveryPlanner, plan_recovery
from sebic.control.registry import resolve
from sebic.model import STATE_SCALE, HipDisturbance, SquarePulse
from sebic.optim import Gait

SMALL = LookaheadConfig(samples=24, uniform=8)
QUICK = PlanConfig(target=2, hold=2, tail=1, max_evaluations=4, beam=2, starts=("beam", "open-loop"))


@pytest.fixture(scope="module")
def gait() -> Gait:
    return profiles.load("realisable").baseline_gait()


def _pulse(amplitude: float, width: float, onset: float) -> HipDisturbance:
    return HipDisturbance(pulses=(SquarePulse(amplitude, width, onset),))


def test_without_a_vanishing_push_it_is_the_oracle_bit_for_bit(gait: Gait) -> None:
    planner, oracle = RecoveryPlanner(gait, SMALL, plan_config=QUICK), PushAwareLookahead(gait, SMALL)
    S = gait.impact_state + np.array([[0, 0, 0, 0, -1.5, 0], [0, 0, 0, 0, 0.0, 0]])
    np.testing.assert_array_equal(planner.actions(S), oracle.actions(S))
    np.testing.assert_array_equal(planner.actions_under(S, np.zeros(2), None), oracle.actions(S))
    constant = HipDisturbance(constant=0.1 * gait.leg.body_weight)
    np.testing.assert_array_equal(
        planner.actions_under(S, np.full(2, 3.0), constant), oracle.actions_under(S, np.full(2, 3.0), constant)
    )
    over = _pulse(300.0, 0.1, 2.0)
    np.testing.assert_array_equal(planner.actions_under(S, np.full(2, 2.1), over), oracle.actions(S))
    assert planner.plans == [] and planner.knows_push
    assert resolve("planner", gait=gait).name == "planner"


def test_a_plan_is_its_pushed_strides_and_no_worse_than_its_starts(gait: Gait) -> None:
    """Under a 40 % BW, 0.3 s pulse from the touchdown: the plan's predicted touchdowns are the strides of
    its actions from the clock, then the LQR's (rebuilt one stride at a time); its cost is the objective
    of those touchdowns, and no more than the cost of walking open loop, one of its starts."""
    push = _pulse(0.4 * gait.leg.body_weight, 0.3, 5.0)
    s0 = np.asarray(gait.impact_state, dtype=float)
    plan = plan_recovery(gait, push, s0, 5.0, QUICK, oracle=PushAwareLookahead(gait, SMALL))
    n = QUICK.strides
    assert plan.thetas.shape == (n, 6) and plan.states.shape == (n + 1 + QUICK.tail, 6) and plan.ok
    bounds = gait.leg.actuation.bounds
    assert np.all(plan.thetas >= bounds.low) and np.all(plan.thetas <= bounds.high)
    lqr, x, t = gait.controller(), s0, 5.0
    for k in range(n + QUICK.tail):
        if k < n:
            assert plan.clocks[k] == pytest.approx(t, abs=1e-12)
        r = gait.leg.stride(x, plan.thetas[k] if k < n else lqr.action(x), disturbance=push, t0=t)
        assert r.ok
        x, t = r.impact_state, t + r.stride_time
        np.testing.assert_allclose(plan.states[k + 1], x, rtol=0, atol=1e-9)

    def cost(states: np.ndarray, thetas: np.ndarray) -> float:
        scales = plan_scales(gait)
        dev = np.nan_to_num((states[QUICK.target :] - gait.impact_state) / STATE_SCALE, nan=FAIL)
        act = (thetas - gait.theta) / scales
        return 0.5 * (np.sum(dev**2) + QUICK.weight * np.sum(act**2))

    assert plan.cost == pytest.approx(cost(plan.states, plan.thetas), rel=1e-9)
    open_loop = np.repeat(np.asarray(gait.theta)[None], n, axis=0)
    x, t, states = s0, 5.0, [s0]
    for k in range(n + QUICK.tail):
        r = gait.leg.stride(x, open_loop[k] if k < n else lqr.action(x), disturbance=push, t0=t)
        if not r.ok:
            break
        x, t = r.impact_state, t + r.stride_time
        states.append(x)
    states += [np.full(6, np.nan)] * (n + 1 + QUICK.tail - len(states))
    assert plan.cost <= cost(np.array(states), open_loop) + 1e-12


def plan_scales(gait: Gait) -> np.ndarray:
    from sebic.optim.stride_feedback import action_scales

    return action_scales(gait.leg.actuation.bounds, gait.theta)


def test_the_protocol_replays_one_plan_per_pushed_run(gait: Gait) -> None:
    """A run under a 40 % BW, 0.3 s forward pulse: one plan, made at the onset touchdown, whose actions
    the run applies stride for stride; afterwards the run is the lookahead's."""
    planner = RecoveryPlanner(gait, SMALL, plan_config=QUICK)
    push = Push.of_bw(0.4, gait.leg.body_weight, 0.3, key="p")
    (case,) = run_pushes([planner], [push], gait=gait, protocol=RobustnessProtocol(n_strides=15), keep_series=True)
    assert len(planner.plans) == 1
    disturbance, plan = planner.plans[0]
    assert disturbance == push.disturbance()
    run = case.series
    np.testing.assert_array_equal(run.thetas[: QUICK.strides], plan.thetas)
    np.testing.assert_allclose(run.impact_states[: len(plan.states)], plan.states, rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"target": 0}, "target"),
        ({"hold": 0}, "hold"),
        ({"tail": -1}, "tail"),
        ({"beam": 0}, "beam"),
        ({"weight": -1.0}, "weight"),
        ({"step": 0.0}, "step"),
        ({"max_evaluations": 0}, "max_evaluations"),
        ({"starts": ()}, "starts"),
        ({"starts": "beam"}, "starts"),
    ],
)
def test_bad_plan_configs_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        PlanConfig(**kwargs)


def test_the_shipped_paper_plan_recovers_when_its_actions_are_resimulated_stride_by_stride() -> None:
    """Paper profile, Table 3's 60 % BW, 0.4 s pulse forward (`robustness_paper_oracle.json`): the oracle
    runs away and the planner recovers within 7 strides. Its stored actions, re-simulated one stride at a
    time under the push from the onset clock (no planner code), give its stored touchdowns, and touchdowns
    from its recovery on lie within the protocol's 0.5 of the gait for three in a row."""
    from sebic.analysis.robustness.protocol import PUSH_CLOCK
    from sebic.model import scaled_distance
    from sebic.report.shipped import load_oracle_robustness

    results = load_oracle_robustness("paper")
    assert results is not None and "planner" in results.controllers
    assert not results.case("oracle", "pulse_60bw_0.4s", 1).survived
    case = results.case("planner", "pulse_60bw_0.4s", 1)
    assert case.survived and case.recovery is not None and case.recovery <= 7
    gait = profiles.load("paper").baseline_gait()
    run, push = case.series, case.push.disturbance()
    x, t = run.impact_states[0], PUSH_CLOCK
    for k in range(case.recovery + 3):
        r = gait.leg.stride(x, run.thetas[k], disturbance=push, t0=t)
        assert r.ok
        x, t = r.impact_state, t + r.stride_time
        np.testing.assert_allclose(x, run.impact_states[k + 1], rtol=0, atol=1e-9)
    near = scaled_distance(run.impact_states[case.recovery : case.recovery + 3], gait.impact_state[None])
    assert np.all(near <= 0.5)
