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


def test_the_realisable_policy_walks_its_profile_and_says_where_it_falls_short():
    """sebic/data/policy_realisable.pt (``make policy``): trained on the realisable profile with the
    default config; from that profile's baseline it walks 100 strides at 1.5 m/s within 5 %, R_s = 2,
    force-bearing stance 30-60 %. It does *not* keep the ground's friction demand at 0.8: it lets
    the foot slip under load (0.9 = mu_stick), which is where its lower E_t comes from."""
    import numpy as np

    from sebic import profiles
    from sebic.control import resolve

    prof = profiles.load("realisable")
    gait = prof.baseline_gait()
    policy = resolve(prof.policy_path(), gait=gait)
    assert policy.meta["profile"] == "realisable"
    assert TrainingConfig.from_dict(policy.meta["training"]["config"]) == TrainingConfig()
    ev = evaluate_controller(policy, 100, gait=gait)
    assert all(ev.targets().values()), ev.summary()
    assert np.all((ev.bearing_fraction >= 0.3) & (ev.bearing_fraction <= 0.6))
    assert np.max(ev.ground_friction) > 0.8 + 1e-3  # the missed target, pinned until a policy meets it
    assert ev.summary()["effort"] < gait.metrics["effort"]
