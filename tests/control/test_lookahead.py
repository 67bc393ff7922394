"""Sampled lookahead: the LQR bit for bit near the gait, the Riccati cost-to-go against the Riccati
equation, a search that never does worse than the LQR's action by its own measure, the fallback when
nothing survives, determinism, batch invariance, pickling, the realisable forward push that fells
the LQR and that it recovers from, and config errors; the same search told the push (the oracle):
the lookahead without one, its pushed predictions rebuilt stride by stride, and the forward pulse
it returns from where the lookahead falls."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from sebic import profiles
from sebic.analysis.robustness import Push, RobustnessProtocol, run_pushes
from sebic.control.lookahead import LookaheadConfig, PushAwareLookahead, StrideLookahead
from sebic.control.registry import resolve
from sebic.model import HipDisturbance, SquarePulse
from sebic.optim import Gait
from sebic.optim.stride_feedback import action_scales, default_weights

SMALL = LookaheadConfig(samples=24, uniform=8)


@pytest.fixture(scope="module")
def gait() -> Gait:
    return profiles.load("realisable").baseline_gait()


@pytest.fixture(scope="module")
def lookahead(gait: Gait) -> StrideLookahead:
    return StrideLookahead(gait, SMALL)


def test_near_the_gait_it_is_the_shipped_lqr_bit_for_bit(gait: Gait, lookahead: StrideLookahead) -> None:
    lqr = gait.controller()  # StrideFeedback.from_lqr: the same weights through lqr_solution
    np.testing.assert_array_equal(lookahead.lqr.K, lqr.K)
    near = gait.impact_state + 0.1 * np.array([0.05, 0.05, 0.5, 0.5, 0.1, 0.1])  # well inside trigger 0.5
    before = lookahead.searched
    np.testing.assert_array_equal(lookahead.actions(near[None])[0], lqr.action(near))
    assert lookahead.searched == before


def test_cost_to_go_weight_solves_the_riccati_equation(gait: Gait, lookahead: StrideLookahead) -> None:
    jac = gait.leg.stride_jacobian(gait.impact_state, gait.theta)
    A, B, P = jac.A, jac.B, lookahead.P
    Q, R = default_weights(gait.leg.actuation.bounds, gait.theta)
    D = np.diag(action_scales(gait.leg.actuation.bounds, gait.theta))
    Bu, Ru = B @ D, D @ R @ D
    rhs = A.T @ P @ A - A.T @ P @ Bu @ np.linalg.solve(Ru + Bu.T @ P @ Bu, Bu.T @ P @ A) + Q
    assert np.max(np.abs(rhs - P)) <= 1e-8 * np.max(np.abs(P))


@pytest.mark.parametrize("offset", [(0, 0, 0, 0, -1.5, 0), (0, 0, 0, 0, 0, -3.0), (0, 0, 0, 0, 3.0, 0)])
def test_far_from_the_gait_the_choice_costs_at_most_the_lqr_action(
    gait: Gait, lookahead: StrideLookahead, offset: tuple[float, ...]
) -> None:
    s = gait.impact_state + np.array(offset)
    theta = lookahead.actions(s[None])[0]
    lqr = lookahead.lqr.action(s)
    chosen, by_lqr = lookahead.cost_to_go(s, np.vstack([theta, lqr]))
    assert np.isfinite(chosen) and chosen <= by_lqr  # inf where the LQR's own action falls (v_x + 3 m/s)
    assert np.all(theta >= gait.leg.actuation.bounds.low) and np.all(theta <= gait.leg.actuation.bounds.high)
    # its predicted strides really are ok: the candidate's, then depth = 1 stride of the LQR
    r1 = gait.leg.stride(s, theta)
    assert r1.ok and gait.leg.stride(r1.impact_state, lookahead.lqr.action(r1.impact_state)).ok


def test_with_no_surviving_candidate_it_falls_back_to_the_lqr_and_counts_it(gait: Gait) -> None:
    bare = StrideLookahead(gait, LookaheadConfig(samples=0, uniform=0))  # candidates: the LQR's action and theta*
    s = gait.impact_state + np.array([0, 0, 0, 0, 3.0, 0])  # both fail from here
    np.testing.assert_array_equal(bare.actions(s[None])[0], bare.lqr.action(s))
    assert (bare.decisions, bare.searched, bare.fallbacks) == (1, 1, 1)
    assert bare.candidates == 2


def test_deterministic_batch_invariant_and_picklable(gait: Gait, lookahead: StrideLookahead) -> None:
    S = gait.impact_state + np.array([[0, 0, 0, 0, -1.5, 0], [0, 0, 0, 0, 0.0, 0], [0, 0, 0, 0, 0, -3.0]])
    batch = lookahead.actions(S)
    for i in range(len(S)):
        np.testing.assert_array_equal(batch[i], lookahead.actions(S[i : i + 1])[0])
    np.testing.assert_array_equal(StrideLookahead(gait, SMALL).actions(S), batch)
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(lookahead)).actions(S), batch)
    other = StrideLookahead(gait, LookaheadConfig(samples=24, uniform=8, seed=1)).actions(S)
    assert not np.array_equal(other[0], batch[0])  # another seed, other candidates
    np.testing.assert_array_equal(other[1], batch[1])  # at the gait both are the LQR


def test_it_survives_and_recovers_from_the_forward_push_that_fells_the_lqr(gait: Gait) -> None:
    """Realisable profile, Table 3's first case forward (1 BW for 0.1 s at the onset touchdown): the LQR's
    clipped action fails the stride after the push; the lookahead (registry defaults) walks on and
    returns to its gait within the paper's 10 strides."""
    push = Push.of_bw(1.0, gait.leg.body_weight, 0.1, key="pulse_100bw_0.1s")
    protocol = RobustnessProtocol(n_strides=25)
    lqr, la = run_pushes(["lqr", resolve("lookahead", gait=gait)], [push], gait=gait, protocol=protocol)
    assert not lqr.survived and lqr.fail_status == "no_liftoff"
    assert la.survived and la.recovery is not None and la.recovery <= 10
    assert abs(la.final_velocity - 1.5) < 0.01


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("samples", -1, "LookaheadConfig.samples must be an integer >= 0"),
        ("spread", 0.0, "LookaheadConfig.spread must be positive"),
        ("trigger", -0.1, "LookaheadConfig.trigger must be non-negative"),
        ("depth", 1.5, "LookaheadConfig.depth must be an integer >= 0"),
        ("speed_weight", -1.0, "LookaheadConfig.speed_weight must be non-negative"),
        ("speed_margin", -0.1, "LookaheadConfig.speed_margin must be non-negative"),
        ("overspeed_weight", -1.0, "LookaheadConfig.overspeed_weight must be non-negative"),
    ],
)
def test_bad_config_names_the_field(field: str, value: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        LookaheadConfig(**{field: value})


def test_the_speed_guard_adds_each_predicted_strides_speed_excess(gait: Gait) -> None:
    """The guard's share of the cost, rebuilt here stride by stride over the candidate's stride and the
    LQR's stride after it: ``weight * sum_k (max(|v_k - v_ref| - margin, 0) / 0.1 m/s)^2``; with
    ``overspeed_weight`` set, a search that predicts no push weighs ``max(v_k - v_ref - margin, 0)``
    alone, by that weight, and one under a push keeps the two-sided term. With weight 0 the cost is
    the plain lookahead's, bit for bit."""
    plain = StrideLookahead(gait, SMALL)
    two_sided = StrideLookahead(gait, dataclasses.replace(SMALL, speed_weight=2.0, speed_margin=0.1))
    over = StrideLookahead(gait, dataclasses.replace(two_sided.config, overspeed_weight=3.0))
    s = gait.impact_state + np.array([0, 0, 0, 0, 0.6, 0])
    cands = plain.candidate_actions(s)
    base = plain.cost_to_go(s, cands)
    np.testing.assert_array_equal(
        StrideLookahead(gait, dataclasses.replace(SMALL, speed_margin=0.1)).cost_to_go(s, cands), base
    )
    v_ref = gait.options.v_ref
    both, above = np.full(len(cands), np.nan), np.full(len(cands), np.nan)
    for i, theta in enumerate(cands):
        x, total, high = s, 0.0, 0.0
        for k in range(2):
            r = gait.leg.stride(x, theta if k == 0 else plain.lqr.action(x), check_bounds=False)
            if not r.ok:
                break
            total += (max(abs(r.mean_velocity - v_ref) - 0.1, 0.0) / 0.1) ** 2
            high += (max(r.mean_velocity - v_ref - 0.1, 0.0) / 0.1) ** 2
            x = r.impact_state
        else:
            both[i], above[i] = 2.0 * total, 3.0 * high
    finite = np.isfinite(base)
    for guarded, expected in ((two_sided, both), (over, above)):
        cost = guarded.cost_to_go(s, cands)
        np.testing.assert_array_equal(finite, np.isfinite(expected))
        np.testing.assert_array_equal(finite, np.isfinite(cost))
        np.testing.assert_allclose(cost[finite] - base[finite], expected[finite], rtol=1e-6)
    assert finite.sum() >= len(cands) // 2 and np.all(both[finite] > 0)
    assert np.any(above[finite] > 0) and np.any(above[finite] != 1.5 * both[finite])
    push = HipDisturbance(constant=0.05 * gait.leg.body_weight)  # under a push: the two-sided term
    np.testing.assert_array_equal(
        over.cost_to_go(s, cands, disturbance=push), two_sided.cost_to_go(s, cands, disturbance=push)
    )
    assert not np.array_equal(
        two_sided.cost_to_go(s, cands, disturbance=push), plain.cost_to_go(s, cands, disturbance=push)
    )


def test_bad_arguments_are_refused(gait: Gait) -> None:
    with pytest.raises(ValueError, match="config must be a LookaheadConfig"):
        StrideLookahead(gait, {"samples": 3})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="StrideLookahead.actions: states"):
        StrideLookahead(gait, SMALL).actions(np.zeros((2, 5)))


# ---- the push-aware lookahead (oracle) ----------------------------------------------------------


def _pulse(amplitude: float, width: float, onset: float) -> HipDisturbance:
    return HipDisturbance(pulses=(SquarePulse(amplitude, width, onset),))


def test_the_oracle_without_a_push_or_after_it_is_the_lookahead_bit_for_bit(
    gait: Gait, lookahead: StrideLookahead
) -> None:
    oracle = PushAwareLookahead(gait, SMALL)
    S = gait.impact_state + np.array([[0, 0, 0, 0, -1.5, 0], [0, 0, 0, 0, 0.0, 0], [0, 0, 0, 0, 0, -3.0]])
    expected = lookahead.actions(S)
    np.testing.assert_array_equal(oracle.actions(S), expected)
    np.testing.assert_array_equal(oracle.actions_under(S, np.zeros(3), None), expected)
    over = _pulse(300.0, 0.1, 2.0)  # ended at 2.1 s, before these touchdowns
    np.testing.assert_array_equal(oracle.actions_under(S, np.full(3, 2.1), over), expected)
    assert oracle.knows_push and not getattr(lookahead, "knows_push", False)


def test_under_the_push_its_cost_is_the_pushed_strides_from_the_clock(gait: Gait) -> None:
    """The cost of two candidates under a 20 % BW pulse acting from before the touchdown, against the
    cost rebuilt from single pushed strides (the candidate's from clock 1.9 s, then the LQR's from where it ended)."""
    oracle = PushAwareLookahead(gait, SMALL)
    push = _pulse(0.2 * gait.leg.body_weight, 0.4, 1.8)
    s = np.asarray(gait.impact_state, dtype=float)
    cands = np.vstack([oracle.lqr.action(s), oracle.lqr.theta_star])
    told = oracle.cost_to_go(s, cands, disturbance=push, t0=1.9)
    blind = oracle.cost_to_go(s, cands)
    for theta, cost in zip(cands, told, strict=True):
        r1 = gait.leg.stride(s, theta, disturbance=push, t0=1.9)
        r2 = gait.leg.stride(
            r1.impact_state, oracle.lqr.action(r1.impact_state), disturbance=push, t0=1.9 + r1.stride_time
        )
        assert r1.ok and r2.ok
        dx, dth = r2.impact_state - oracle.lqr.s_star, theta - oracle.lqr.theta_star
        assert cost == pytest.approx(dx @ oracle.P @ dx + dth @ oracle.R @ dth, rel=1e-9)
    assert np.all(np.abs(told / blind - 1.0) > 1e-3)  # the push changes the prediction


def test_told_the_push_it_returns_from_the_forward_pulse_that_fells_the_lookahead(gait: Gait) -> None:
    """Realisable profile, Table 3's 60 % BW, 0.4 s pulse forward: the lookahead falls (the shipped study
    too); the same search told the push (registry defaults) returns to its gait within the paper's 7 strides."""
    push = Push.of_bw(0.6, gait.leg.body_weight, 0.4, key="pulse_60bw_0.4s")
    protocol = RobustnessProtocol(n_strides=25)
    la, oracle = run_pushes(["lookahead", "oracle"], [push], gait=gait, protocol=protocol)
    assert not la.survived
    assert oracle.survived and oracle.recovery is not None and oracle.recovery <= 7
    assert abs(oracle.final_velocity - 1.5) < 0.01
