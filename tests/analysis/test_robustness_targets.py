"""The robustness targets read from a study: each measure against the study's raw JSON, the
thresholds, and which controller wins a row (ties to the first listed)."""

from __future__ import annotations

import dataclasses
import json
from importlib.resources import files

import pytest

from sebic.analysis.robustness import RobustnessResults
from sebic.analysis.robustness_targets import RECOVERY_TARGETS, SHARE_TARGETS, target_scores


def _shipped(profile: str) -> tuple[RobustnessResults, dict]:
    path = files("sebic.data").joinpath(f"robustness_{profile}.json")
    return RobustnessResults.load(path), json.loads(path.read_text())


@pytest.mark.parametrize("profile", ["paper", "realisable"])
def test_each_measure_is_the_studys_own(profile: str) -> None:
    results, raw = _shipped(profile)
    scores = target_scores(results)
    assert [s.target for s in scores][:2] == [t for t, _, _ in RECOVERY_TARGETS]
    assert len(scores) == len(RECOVERY_TARGETS) + 1 + len(SHARE_TARGETS)
    for (_, key, most), score in zip(RECOVERY_TARGETS, scores, strict=False):
        for name in results.controllers:
            both = []
            for sign in (1, -1):
                (case,) = [
                    c
                    for c in raw["cases"]
                    if c["controller"] == name
                    and c["push"]["key"] == key
                    and (c["push"]["amplitude"] > 0) == (sign > 0)
                ]
                both.append(case)
            expect = all(c["survived"] and c["recovery"] is not None and c["recovery"] <= most for c in both)
            assert score.met[name] == expect, (key, name)
            if all(c["survived"] and c["recovery"] is not None for c in both):
                assert score.values[name] == f"{both[0]['recovery']} / {both[1]['recovery']}"
    survived = scores[-2]
    for name in results.controllers:
        sweep = [c for c in raw["sweep"]["cases"] if c["controller"] == name]
        share = sum(c["survived"] for c in sweep) / len(sweep)
        assert survived.values[name] == f"{100 * share:.0f} %"
        assert survived.met[name] == (share >= 0.95)


def test_the_lookahead_wins_the_forward_pulse_on_both_profiles() -> None:
    """It recovers soonest from the 100 % BW pulse; on the realisable profile the push-trained
    residual meets that target too (8 / 5 strides against 7 / 5)."""
    for profile, meeting in (("paper", ["lookahead"]), ("realisable", ["lookahead", "RL+push"])):
        first = target_scores(_shipped(profile)[0])[0]
        assert first.best == "lookahead" and first.met["lookahead"]
        assert [n for n, ok in first.met.items() if ok] == meeting


def test_a_tie_goes_to_the_first_controller_and_failures_are_named() -> None:
    results, _ = _shipped("paper")
    key = RECOVERY_TARGETS[0][1]
    cases = tuple(
        dataclasses.replace(c, recovery=3, survived=True, fail_status="ok") if c.push.key == key else c
        for c in results.cases
    )
    first = target_scores(dataclasses.replace(results, cases=cases))[0]
    assert all(first.met.values()) and first.best == results.controllers[0]
    assert set(first.values.values()) == {"3 / 3"}
    constant = target_scores(results)[2]
    assert constant.values["lookahead"] == "runaway / stalled" and not constant.met["lookahead"]
    assert constant.met["MPC"] and constant.values["MPC"].endswith("m/s")
