"""The shipped policy (sebic/data/policy.pt): its targets from the baseline's state, and its provenance."""

from __future__ import annotations

import pytest

from sebic.control.evaluation import evaluate_controller
from sebic.optim import load_baseline
from sebic.rl.config import TrainingConfig
from sebic.rl.policy import load_policy


@pytest.fixture(scope="module")
def evaluation():
    return evaluate_controller(load_policy(), 100, gait=load_baseline())


def test_shipped_policy_meets_its_targets_over_100_strides(evaluation):
    targets = evaluation.targets()
    assert targets == {
        "no termination over 100 strides": True,
        "mean velocity within 5% of v_ref": True,
        "R_s = 2 on every stride": True,
    }, evaluation.summary()


def test_shipped_policy_was_trained_with_the_default_config():
    meta = load_policy().meta
    # `sebic train` (defaults) is the regeneration command: the stored config must be the default one
    # (read through from_dict: fields added since take their defaults)
    assert TrainingConfig.from_dict(meta["training"]["config"]) == TrainingConfig()
    assert meta["training"]["phases"] == [1, 2, 3] and meta["phase"] == 3
