"""R_s of failed strides: a stride that is not ok earns no stability reward (sebic.control.rewards)."""

from __future__ import annotations

import math

import pytest

from sebic.control.episode import EpisodeProgress, ScoringRules, score_stride
from sebic.control.rewards import reward_terms
from sebic.model import Status, StrideResult
from tests.synthetic import synthetic_stride


def _stride(**changes: object) -> StrideResult:
    """A synthetic stride with 0.2 N s of hip-surface push (:func:`tests.synthetic.synthetic_stride`)."""
    return synthetic_stride(**{"int_hip_surface": 0.2, **changes})


@pytest.mark.parametrize("status", [Status.FELL, Status.DIVERGED, Status.NO_LIFTOFF, Status.TIMEOUT])
@pytest.mark.parametrize("int_f_v", [0.0, 0.2, math.nan])
def test_failed_stride_earns_no_stability_reward(status: Status, int_f_v: float) -> None:
    terms = reward_terms(_stride(status=status, int_hip_surface=int_f_v), 0.0, 1.5)
    assert terms["R_s"] == 0.0
    # the other terms are still those of the partial metrics
    assert terms["R_f"] == 1.0 and terms["R_v"] == pytest.approx(-0.09) and terms["R_e"] == pytest.approx(2 / 21)
    scored = score_stride(_stride(status=status), EpisodeProgress(), v_ref=1.5, weights=1)
    assert scored.termination == "status" and scored.terms["R_s"] == 0.0 and scored.reward == 1.0


def test_ok_stride_unchanged() -> None:
    assert reward_terms(_stride(), 0.0, 1.5)["R_s"] == pytest.approx(2 / 1.2)
    assert reward_terms(_stride(int_hip_surface=0.0), 0.0, 1.5)["R_s"] == 2.0
    # a diverged stride no longer outscores an ok one with contact
    assert reward_terms(_stride(status=Status.DIVERGED, int_hip_surface=0.0), 0.0, 1.5)["R_s"] < 2 / 1.2


@pytest.mark.parametrize(
    ("friction", "ground", "contact", "ends"),
    [
        ("ground", 0.9, 0.5, True),  # a loaded slip of the ground's force
        ("ground", 0.8, 0.95, False),  # exactly at the limit passes; the contact value is not limited
        ("contact", 0.95, 0.81, True),
        ("contact", 0.95, 0.8, False),
        ("ground", math.nan, 0.5, False),  # no ground force above its floor: no demand
    ],
)
def test_friction_limit_ends_the_episode_as_a_slip(friction: str, ground: float, contact: float, ends: bool) -> None:
    stride = _stride(int_hip_surface=0.0, ground_friction=ground, peak_friction=contact)
    rules = ScoringRules(max_friction=0.8, friction=friction)
    scored = score_stride(stride, EpisodeProgress(), v_ref=1.5, weights=3, rules=rules)
    assert scored.termination == ("friction" if ends else "")
    # the reward itself is the paper's, whatever the limit
    assert scored.reward == score_stride(stride, EpisodeProgress(), v_ref=1.5, weights=3).reward
    assert score_stride(stride, EpisodeProgress(), v_ref=1.5, weights=3).termination == ""
    with pytest.raises(ValueError, match="ScoringRules.friction must be one of"):
        ScoringRules(max_friction=0.8, friction="static")
    with pytest.raises(ValueError, match="ScoringRules.max_friction"):
        ScoringRules(max_friction=-0.1)
    with pytest.raises(ValueError, match="rules must be a ScoringRules"):
        score_stride(stride, EpisodeProgress(), v_ref=1.5, weights=3, rules={"max_friction": 0.8})


@pytest.mark.parametrize("status", [Status.FELL, Status.DIVERGED, Status.NO_LIFTOFF, Status.TIMEOUT])
def test_partial_rule_scores_a_failed_stride_on_its_partial_integral(status: Status) -> None:
    failed = _stride(status=status, int_hip_surface=0.25)
    assert reward_terms(failed, 0.0, 1.5, failed_survival="partial")["R_s"] == pytest.approx(2 / 1.25)
    assert (
        reward_terms(_stride(status=status, int_hip_surface=math.nan), 0.0, 1.5, failed_survival="partial")["R_s"]
        == 0.0
    )
    scored = score_stride(
        failed, EpisodeProgress(), v_ref=1.5, weights=1, rules=ScoringRules(failed_survival="partial")
    )
    # phase 1 weights R_s + R_f: 1.6 + 1; the stride still ends the episode
    assert scored.termination == "status" and scored.reward == pytest.approx(2 / 1.25 + 1.0)
    # an ok stride is scored alike under both rules
    ok = _stride()
    assert reward_terms(ok, 0.0, 1.5, failed_survival="partial") == reward_terms(ok, 0.0, 1.5)


def test_unknown_failed_survival_rule_is_named() -> None:
    with pytest.raises(ValueError, match="failed_survival must be one of \\['zero', 'partial'\\]"):
        reward_terms(_stride(), 0.0, 1.5, failed_survival="half")
    with pytest.raises(ValueError, match="ScoringRules.failed_survival must be one of"):
        ScoringRules(failed_survival="half")
