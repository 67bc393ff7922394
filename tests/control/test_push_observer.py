"""Push observer: the estimate of a constant hip push from one stride (none without one, the push
itself under one, a short pulse left unexplained), the lookahead bit for bit while it sees no push,
runs that hand it its own last stride (never the push) and the oracle's search under the estimate,
and config errors."""

from __future__ import annotations

import json
import pickle
from importlib import resources

import numpy as np
import pytest

from sebic import profiles
from sebic.analysis.robustness import Push, RobustnessProtocol, RobustnessResults, run_pushes
from sebic.analysis.robustness.runs import simulate_runs
from sebic.control.lookahead import LookaheadConfig, PushAwareLookahead, StrideLookahead
from sebic.control.push_observer import GUARD, NO_ESTIMATE, PushObserver, estimate_push
from sebic.control.registry import resolve
from sebic.model import HipDisturbance, SquarePulse
from sebic.optim import Gait
from sebic.report.shipped import load_robustness

SMALL = LookaheadConfig(samples=24, uniform=8)
#: Profiles whose observer study is shipped (``robustness_PROFILE_observer.json``).
SHIPPED = ("paper", "realisable")
#: A start off the gait, so that the lookahead searches on its first stride.
OFF = np.array([0.0, 0.0, 0.0, 0.0, -1.0, 0.0])


@pytest.fixture(scope="module")
def gait() -> Gait:
    return profiles.load("realisable").baseline_gait()


def _stride(gait: Gait, push: HipDisturbance | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    s, theta = np.asarray(gait.impact_state, dtype=float), np.asarray(gait.theta, dtype=float)
    r = gait.leg.stride(s, theta, disturbance=push)
    assert r.ok
    return s, theta, r.impact_state, r.stride_time


def test_an_undisturbed_stride_gives_no_push_exactly(gait: Gait) -> None:
    s, theta, reached, _ = _stride(gait, None)
    assert estimate_push(gait.leg, s, theta, reached) == NO_ESTIMATE


@pytest.mark.parametrize("share", [0.14, -0.14, 0.05])
def test_under_a_constant_push_the_estimate_is_the_push_and_explains_the_stride(gait: Gait, share: float) -> None:
    force = share * gait.leg.body_weight
    s, theta, reached, _ = _stride(gait, HipDisturbance(constant=force))
    est = estimate_push(gait.leg, s, theta, reached)
    assert est.force == pytest.approx(force, rel=1e-4)
    assert est.unexplained < 1e-3 and est.deviation > 1.0
    observer = PushObserver(gait, SMALL)
    assert observer.sees(est)


def test_a_short_pulse_is_not_explained_by_a_lasting_push(gait: Gait) -> None:
    """1 BW for 0.1 s from touchdown: most of the stride's deviation stays unexplained, so the observer
    does not see a lasting push and acts as the lookahead."""
    bw = gait.leg.body_weight
    s, theta, reached, _ = _stride(gait, HipDisturbance(pulses=(SquarePulse(bw, 0.1, 0.0),)))
    est = estimate_push(gait.leg, s, theta, reached)
    assert est.unexplained > 0.5 and est.deviation > 10.0
    observer, lookahead = PushObserver(gait, SMALL), StrideLookahead(gait, SMALL)
    assert not observer.sees(est)
    np.testing.assert_array_equal(
        observer.actions_observed(reached[None], s[None], theta[None]), lookahead.actions(reached[None])
    )


def test_a_push_that_ended_within_the_stride_is_hedged_safe_with_partial(gait: Gait) -> None:
    """The same stride with ``partial="safe"``: the estimate, beyond the threshold but unexplained, is
    weighed as the safe hedge computed here (the least push-free cost among candidates that survive
    the estimate as a lasting push), one hedged decision; a constant push, explained, is not."""
    bw = gait.leg.body_weight
    s, theta, reached, _ = _stride(gait, HipDisturbance(pulses=(SquarePulse(bw, 0.1, 0.0),)))
    observer = PushObserver(gait, SMALL, partial="safe")
    est = estimate_push(gait.leg, s, theta, reached)
    assert observer.unexplained(est) and not observer.sees(est) and not observer.near(reached)
    cands = observer.candidate_actions(reached)
    pushed = observer.cost_to_go(reached, cands, disturbance=HipDisturbance(constant=est.force))
    free = observer.cost_to_go(reached, cands)
    assert np.any(np.isfinite(pushed)) and not np.array_equal(np.isfinite(pushed), np.isfinite(free))
    expected = cands[int(np.argmin(np.where(np.isfinite(pushed), free, np.inf)))]
    np.testing.assert_array_equal(observer.actions_observed(reached[None], s[None], theta[None])[0], expected)
    assert observer.hedged == 1
    s, theta, reached, _ = _stride(gait, HipDisturbance(constant=0.1 * bw))
    again = PushObserver(gait, SMALL)
    np.testing.assert_array_equal(
        observer.actions_observed(reached[None], s[None], theta[None]),
        again.actions_observed(reached[None], s[None], theta[None]),
    )
    assert observer.hedged == 1


def test_seeing_no_push_it_is_the_lookahead_bit_for_bit(gait: Gait) -> None:
    """Undisturbed runs from the gait and from a start off it: the same actions as the lookahead's, no
    estimate; with no last stride (``actions``) it is the lookahead too."""
    observer, lookahead = PushObserver(gait, SMALL), StrideLookahead(gait, SMALL)
    S = gait.impact_state + np.vstack([np.zeros(6), OFF])
    protocol = RobustnessProtocol()
    runs = [simulate_runs(gait.leg, c, S, np.zeros(2), 6, protocol) for c in (observer, lookahead)]
    for seen, blind in zip(*runs, strict=True):
        np.testing.assert_array_equal(seen.thetas, blind.thetas)
    assert observer.estimates == [NO_ESTIMATE] * 12 and lookahead.searched > 0
    np.testing.assert_array_equal(observer.actions(S), lookahead.actions(S))


def test_runs_hand_it_its_last_stride_and_it_finds_a_constant_push(gait: Gait) -> None:
    """Under a constant 10 % BW push, the first estimate (no stride yet) is none and every later one is
    the push; each action is the oracle's search under the estimated push, and the observer gives the
    run's actions again from the recorded strides alone."""
    force = 0.1 * gait.leg.body_weight
    push = HipDisturbance(constant=force)
    observer = PushObserver(gait, SMALL)
    run = simulate_runs(gait.leg, observer, gait.impact_state[None], np.zeros(1), 4, RobustnessProtocol(), push)[0]
    assert run.failed_at is None
    assert observer.estimates[0] == NO_ESTIMATE
    np.testing.assert_allclose([e.force for e in observer.estimates[1:]], force, rtol=1e-4)
    again, oracle = PushObserver(gait, SMALL), PushAwareLookahead(gait, SMALL)
    for k in range(1, 4):
        s, last = run.impact_states[k][None], (run.impact_states[k - 1][None], run.thetas[k - 1][None])
        np.testing.assert_array_equal(again.actions_observed(s, *last)[0], run.thetas[k])
        told = oracle.actions_under(s, np.zeros(1), HipDisturbance(constant=again.estimates[-1].force))
        np.testing.assert_array_equal(told[0], run.thetas[k])


def _hedged_choice(observer: PushObserver, s: np.ndarray, force: float) -> np.ndarray:
    """The candidate of least hedged cost at ``s`` (6,) under a constant push ``force`` (N), computed here."""
    cands = observer.candidate_actions(s)
    pushed = observer.cost_to_go(s, cands, disturbance=HipDisturbance(constant=force))
    free = observer.cost_to_go(s, cands)
    cost = {"safe": np.where(np.isfinite(pushed), free, np.inf), "max": np.maximum(pushed, free)}
    return cands[int(np.argmin(cost.get(observer.hedge, 0.5 * (pushed + free))))]


@pytest.mark.parametrize("hedge", ["safe", "max", "mean"])
def test_a_first_detection_is_hedged_and_a_later_one_assumes_the_push(gait: Gait, hedge: str) -> None:
    """Under a constant 10 % BW backward push, from the gait: the first touchdown that sees the push (its
    last action the LQR's, as the lookahead chose it) decides on the candidates' costs with and
    without the push, as ``hedge`` says. The next detection is hedged again only if that choice was
    the lookahead's own (with ``"safe"``, whose choice is the lookahead's while that survives the
    push); otherwise it is the oracle's search under the estimate, as with no hedge."""
    push = HipDisturbance(constant=-0.1 * gait.leg.body_weight)
    observer, plain = PushObserver(gait, SMALL, hedge=hedge), PushObserver(gait, SMALL)
    run = simulate_runs(gait.leg, observer, gait.impact_state[None], np.zeros(1), 3, RobustnessProtocol(), push)[0]
    assert run.failed_at is None
    S, A, forces = run.impact_states, run.thetas, [e.force for e in observer.estimates]
    np.testing.assert_array_equal(A[0], observer.unassuming(S[0]))
    np.testing.assert_array_equal(A[1], _hedged_choice(observer, S[1], forces[1]))
    again = np.array_equal(A[1], observer.unassuming(S[1]))
    expected = _hedged_choice(observer, S[2], forces[2]) if again else plain.actions_observed(S[2], S[1], A[1])[0]
    np.testing.assert_array_equal(A[2], expected)
    assert observer.hedged == 1 + again
    assert again == (hedge == "safe")  # the larger or the mean cost moves off the push-blind choice


def test_registry_pickling_and_bad_input(gait: Gait) -> None:
    observer = resolve("observer", gait=gait)
    assert isinstance(observer, PushObserver) and observer.observes_strides and observer.name == "observer"
    assert pickle.loads(pickle.dumps(observer)).threshold == observer.threshold
    with pytest.raises(ValueError, match="PushObserver.threshold must be non-negative"):
        PushObserver(gait, SMALL, threshold=-0.1)
    with pytest.raises(ValueError, match="PushObserver.fit must be non-negative"):
        PushObserver(gait, SMALL, fit=-1.0)
    with pytest.raises(ValueError, match="PushObserver.hedge"):
        PushObserver(gait, SMALL, hedge="always")
    with pytest.raises(ValueError, match="PushObserver.partial"):
        PushObserver(gait, SMALL, partial="none")
    with pytest.raises(ValueError, match="2 states but 1 last states"):
        observer.actions_observed(np.zeros((2, 6)), np.zeros((1, 6)), np.zeros((2, 6)))
    guarded = resolve("guarded", gait=gait)  # the same observer with the speed guard
    assert isinstance(guarded, PushObserver) and guarded.name == "guarded" and guarded.observes_strides
    assert guarded.partial == "safe" and observer.partial == "ignore"
    assert guarded.config == LookaheadConfig(**GUARD) and GUARD == {
        "speed_weight": 1.0,
        "speed_margin": 0.5,
        "overspeed_weight": 10.0,
    }


# ---- the shipped studies --------------------------------------------------------------------------


@pytest.mark.parametrize("profile", SHIPPED)
def test_the_shipped_study_joins_the_profiles_and_its_forward_pulse_reruns(profile: str) -> None:
    """``robustness_PROFILE_observer.json``: the report's study of the profile is the shipped one with the
    observer's cases, sweep and limits joined; its forward 60 % BW, 0.4 s case, re-run through the
    protocol by the registry's observer, gives the stored touchdowns and outcome."""

    alone = RobustnessResults.load(resources.files("sebic").joinpath("data", f"robustness_{profile}_observer.json"))
    joined = load_robustness(profile)
    assert alone.controllers == ("observer",) and "observer" in joined.controllers
    mine = [c.to_dict() for c in joined.cases if c.controller == "observer"]
    assert json.dumps(mine) == json.dumps([c.to_dict() for c in alone.cases])
    assert len(joined.sweep.controllers) == len(joined.controllers) and len(alone.limits) == 2
    gait = profiles.load(profile).baseline_gait()
    stored = alone.case("observer", "pulse_60bw_0.4s", 1)
    push = Push.of_bw(0.6, gait.leg.body_weight, 0.4, key="pulse_60bw_0.4s")
    (again,) = run_pushes(["observer"], [push], gait=gait, protocol=RobustnessProtocol(), keep_series=True)
    assert (again.survived, again.recovery, again.fail_status) == (stored.survived, stored.recovery, stored.fail_status)
    np.testing.assert_allclose(again.series.impact_states, stored.series.impact_states, rtol=0, atol=1e-9)


def test_the_guarded_study_joins_the_paper_profiles_and_a_fall_of_the_observer_reruns_recovered() -> None:
    """``robustness_paper_guarded.json``: joined to the paper profile's study after the observer's; it
    returns from every sweep pulse, among them 1 BW for 0.2 s at the touchdown, where the observer runs
    away, and 1.5 BW for 0.8 s, where the observer fails to lift off: that one, re-run through the
    protocol by the registry's guarded observer, is the stored outcome: recovered, at v_ref."""

    alone = RobustnessResults.load(resources.files("sebic").joinpath("data", "robustness_paper_guarded.json"))
    joined = load_robustness("paper")
    assert alone.controllers == ("guarded",) and joined.controllers[-2:] == ("observer", "guarded")
    mine = [c.to_dict() for c in joined.cases if c.controller == "guarded"]
    assert json.dumps(mine) == json.dumps([c.to_dict() for c in alone.cases])
    assert all(c.survived and c.recovery is not None for c in alone.sweep.cases) and len(alone.sweep.cases) == 160
    gait = profiles.load("paper").baseline_gait()
    bw = gait.leg.body_weight

    def stored(study: RobustnessResults, name: str, push: Push):
        (case,) = [
            c
            for c in study.sweep.cases
            if c.controller == name
            and c.push.onset == 0.0
            and c.push.width == push.width
            and c.push.amplitude == push.amplitude
        ]
        return case

    runaway, fall = Push.of_bw(1.0, bw, 0.2), Push.of_bw(1.5, bw, 0.8)
    assert stored(joined, "observer", runaway).fail_status == "runaway"
    assert stored(joined, "observer", fall).fail_status == "no_liftoff"
    guarded = stored(alone, "guarded", fall)
    (again,) = run_pushes(["guarded"], [fall], gait=gait, protocol=RobustnessProtocol(), keep_series=True)
    assert (again.survived, again.recovery, again.fail_status) == (True, guarded.recovery, "ok")
    assert abs(again.final_velocity - 1.5) < 0.05 * 1.5


def test_the_realisable_guarded_study_joins_and_its_backward_pulse_reruns_faster_than_the_observer() -> None:
    """``robustness_realisable_guarded.json``: joined to the realisable profile's study after the
    observer's; after the backward 60 % BW, 0.4 s pulse the guarded observer, re-run through the
    protocol, is its stored outcome, back on its gait in fewer strides than the observer (whose
    estimate assumed the pulse went on into the stride where it ended)."""

    alone = RobustnessResults.load(resources.files("sebic").joinpath("data", "robustness_realisable_guarded.json"))
    joined = load_robustness("realisable")
    assert alone.profile == "realisable" and joined.controllers[-2:] == ("observer", "guarded")
    observer = joined.case("observer", "pulse_60bw_0.4s", -1)
    guarded = alone.case("guarded", "pulse_60bw_0.4s", -1)
    assert guarded.recovery is not None and observer.recovery is not None and guarded.recovery < observer.recovery
    gait = profiles.load("realisable").baseline_gait()
    push = Push.of_bw(-0.6, gait.leg.body_weight, 0.4, key="pulse_60bw_0.4s")
    (again,) = run_pushes(["guarded"], [push], gait=gait, protocol=RobustnessProtocol())
    assert (again.survived, again.recovery, again.fail_status) == (True, guarded.recovery, "ok")
