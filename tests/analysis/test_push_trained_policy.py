"""The shipped push-trained policies (sebic/data/policy_push.pt, policy_realisable_push.pt): their
provenance, and what the push stage bought. On the realisable profile: recovery from the paper's
forward pulses, which the default policy, a residual on the LQR (and every model-based controller
acting at touchdown there), does not survive. On the paper profile: a return to its own gait after
each of the paper's pulses, where the paper-faithful policy settles on other gaits."""

from __future__ import annotations

import dataclasses
import json
from importlib import resources

import pytest

from sebic import profiles
from sebic.analysis.profile_controllers import profile_controllers
from sebic.analysis.robustness.studies import run_paper_cases
from sebic.rl.config import PushStage, TrainingConfig


@pytest.fixture(scope="module", params=["paper", "realisable"])
def shipped(request):
    prof = profiles.load(request.param)
    return prof, profile_controllers(prof, ["rl", "rl-push"])


def test_it_is_the_profiles_recipe_extended_by_the_default_push_stage(shipped):
    prof, (rl, push) = shipped
    config = TrainingConfig.from_dict(push.meta["training"]["config"])
    assert config == dataclasses.replace(TrainingConfig.default_for(prof), push=PushStage())
    assert TrainingConfig.from_dict(rl.meta["training"]["config"]).push is None
    assert push.meta["phase"] == 4 and push.meta["training"]["phases"] == [1, 2, 3, 4]
    log_name = prof.push_policy.replace("policy", "training").replace(".pt", ".json")
    log = json.loads(resources.files("sebic").joinpath("data", log_name).read_text())
    assert log["profile"] == prof.name and log["phases"][-1]["phase"] == 4
    recovery = log["phases"][-1]["recovery"]
    assert recovery["start"] == "phase 3's best policy" and len(recovery["target"]) == 6
    # R_r aims at the phase-3 policy's own cycle where it has a period-1 one (realisable), else at s*
    assert recovery["source"] == ("own cycle" if prof.name == "realisable" else "gait")


def test_it_returns_to_its_gait_after_the_paper_pulses(shipped):
    prof, policies = shipped
    directions = [1] if prof.name == "realisable" else [1, -1]
    cases = run_paper_cases(policies, gait=prof.baseline_gait(), directions=directions)
    pulses = [c for c in cases if c.push.width is not None]
    by = {(c.controller, c.push.key, c.push.amplitude > 0): c for c in pulses}
    for (name, key, forward), case in by.items():
        if name != "RL+push":
            continue
        rl = by[("RL", key, forward)]
        assert case.survived and case.recovery is not None, case
        assert rl.recovery is None  # the paper-faithful policy falls or settles on another gait
        if prof.name == "realisable":  # the paper's counts are 10 and 7 strides: the 60 % BW pulse takes 11
            assert not rl.survived
            assert case.recovery <= {"pulse_100bw_0.1s": 10, "pulse_60bw_0.4s": 11}[key]
