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


def test_the_realisable_policy_meets_every_target_of_its_profile():
    """sebic/data/policy_realisable.pt (``make policy``): the realisable profile's default training
    (``sebic/data/train_realisable.toml``: a residual on the baseline's LQR, 1,000 demonstrations),
    warm-started from the profile's baseline. From that baseline (E_t 17.95) it walks 100 strides: no
    termination, speed within 5 %, R_s = 2, ground friction demand <= 0.8 and force-bearing stance
    30-60 % on every stride, E_t within 5 % of the baseline's; it acts as the baseline's LQR plus its
    correction."""
    import numpy as np

    from sebic import profiles
    from sebic.control import resolve

    prof = profiles.load("realisable")
    gait = prof.baseline_gait()
    policy = resolve(prof.policy_path(), gait=gait)
    assert policy.meta["profile"] == "realisable"
    config = TrainingConfig.from_dict(policy.meta["training"]["config"])
    assert config == TrainingConfig.default_for(prof) and config.env.residual == 0.25
    fb = policy.residual.schedule.feedbacks
    assert len(fb) == 1 and np.array_equal(fb[0].K, gait.lqr_gain) and np.array_equal(fb[0].theta_star, gait.theta)
    ev = evaluate_controller(policy, 100, gait=gait)
    goals = ev.targets(prof.gait, gait.metrics["effort"])
    assert len(goals) == 6 and all(goals.values()), (goals, ev.summary())
    assert np.max(ev.ground_friction) <= 0.8 + 1e-9


def test_the_shipped_speed_policy_reproduces_its_shipped_tracking_and_was_trained_on_its_example():
    import json
    from importlib.resources import files

    import numpy as np

    from sebic import profiles
    from sebic.analysis.profile_controllers import profile_controllers
    from sebic.control.speed_tracking import track_speeds
    from sebic.model import serialisation
    from sebic.optim.gain_schedule import GainSchedule, load_speed_family

    prof = profiles.load("realisable")
    policy = profile_controllers(prof, ["rl-speed"], prof.baseline_gait())[0]
    assert policy.speed_conditioned and policy.meta["profile"] == "realisable" and policy.v_ref == 1.5
    assert policy.residual is not None and policy.residual.scale == 0.1  # a residual on the gain schedule
    schedule = GainSchedule.from_family(load_speed_family("realisable"), prof.leg, *policy.meta["v_ref_range"])
    run = track_speeds(policy, (1.0, 1.8, 1.2), schedule=schedule, leg=prof.leg)
    shipped = json.loads(files("sebic.data").joinpath("speed_tracking_realisable_seed0.json").read_text())["runs"][0]
    # same policy, same strides; the shipped run was made on another CPU, whose float32 network kernels and
    # compiled stride code differ in the last bits (4e-7 m/s after 60 strides on this one)
    np.testing.assert_allclose(run.velocity, shipped["velocity"], rtol=0, atol=1e-5)
    assert [s["settle"] for s in run.segments()] == [s["settle"] for s in shipped["segments"]]
    example = serialisation.load(TrainingConfig, "examples/train_speed_residual_small.toml").for_profile(prof)
    stored = TrainingConfig.from_dict(policy.meta["training"]["config"])
    assert stored == example  # `make speed-policy` regenerates it from the example (seed 0)
