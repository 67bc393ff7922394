"""The shipped push-trained policy of the realisable profile (sebic/data/policy_realisable_push.pt):
its provenance, and what the push stage bought: recovery from the paper's forward pulses, which
the paper-faithful policy (and every model-based controller on this profile) does not survive."""

from __future__ import annotations

import dataclasses
import json
from importlib import resources

import pytest

from sebic import profiles
from sebic.analysis.profile_controllers import profile_controllers
from sebic.analysis.robustness.studies import run_paper_cases
from sebic.rl.config import PushStage, TrainingConfig

REAL = profiles.load("realisable")


@pytest.fixture(scope="module")
def policies():
    return profile_controllers(REAL, ["rl", "rl-push"])


def test_it_extends_the_shipped_realisable_run_by_the_default_push_stage(policies):
    rl, push = policies
    config = TrainingConfig.from_dict(push.meta["training"]["config"])
    assert config == dataclasses.replace(TrainingConfig.from_dict(rl.meta["training"]["config"]), push=PushStage())
    assert push.meta["phase"] == 4 and push.meta["training"]["phases"] == [1, 2, 3, 4]
    log = json.loads(resources.files("sebic").joinpath("data", "training_realisable_push.json").read_text())
    assert log["profile"] == "realisable" and log["phases"][-1]["phase"] == 4
    recovery = log["phases"][-1]["recovery"]  # R_r aimed at the phase-3 policy's own cycle
    assert recovery["source"] == "own cycle" and recovery["start"] == "phase 3's best policy"


def test_it_recovers_from_the_forward_pulses_where_the_paper_faithful_policy_falls(policies):
    cases = run_paper_cases(policies, gait=REAL.baseline_gait(), directions=[1])
    by = {(c.controller, c.push.key): c for c in cases if c.push.width is not None}
    paper = {"pulse_100bw_0.1s": 10, "pulse_60bw_0.4s": 7}  # the paper's recovery, in strides
    for key, strides in paper.items():
        assert not by[("RL", key)].survived
        pushed = by[("RL+push", key)]
        assert pushed.survived and pushed.recovery is not None and pushed.recovery <= strides, pushed
