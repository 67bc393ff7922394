"""Warm start from the baseline: demonstrations in the buffer, cloning fidelity, critics-only warm-up."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th

from sebic.control.evaluation import evaluate_controller
from sebic.control.rewards import TERMS, total
from sebic.optim import load_baseline
from sebic.rl.config import TrainingConfig
from sebic.rl.env import EnvConfig
from sebic.rl.policy import PolicyController
from sebic.rl.training import make_model, seed_everything
from sebic.rl.vec_env import SebicVecEnv
from sebic.rl.warm_start import (
    WarmStartConfig,
    actor_mse,
    clone_actor,
    collect_demonstrations,
    scaled_actions,
    warm_up_critics,
)


def _setup(n_envs: int = 2, noise: bool = True) -> tuple:
    seed_everything(0)
    gait = load_baseline()
    config = EnvConfig() if noise else EnvConfig(reset_noise=(0.0,) * 6)
    env = SebicVecEnv(n_envs, config, seed=0, gait=gait)
    model = make_model(TrainingConfig(n_envs=n_envs, buffer_size=2_000), env)
    return gait, env, model


def test_noise_free_demonstrations_store_the_controllers_scaled_actions():
    gait, env, model = _setup(noise=False)
    ws = WarmStartConfig(demo_strides=60, demo_noise=(0.0,))
    demos = collect_demonstrations(model, env, gait.controller(), ws)
    buf = model.replay_buffer
    assert demos.strides == 60 and buf.n_stored == 30  # two sub-envs per slot
    # the stored action is the controller's own (scaled) action at the stored observation
    np.testing.assert_array_equal(buf.actions[:30].reshape(-1, 6), demos.targets)
    np.testing.assert_array_equal(buf.observations[:30].reshape(-1, 6), demos.observations)
    bounds = gait.leg.actuation.bounds
    # the first state is the fixed point itself, where the feedback gives theta*
    np.testing.assert_allclose(bounds.from_unit(demos.targets[0].astype(float)), gait.theta, rtol=1e-6)
    # rewards equal the stored terms under the env's weights (phase 1 by default)
    expected = [
        np.float32(total(dict(zip(TERMS, row, strict=True)), 1)) for row in buf.terms[:30].reshape(-1, len(TERMS))
    ]
    np.testing.assert_array_equal(buf.rewards[:30].reshape(-1), expected)
    # the noise-free LQR on its own fixed point does not fall
    assert demos.terminations == 0


def test_noisy_demonstrations_differ_from_targets_within_the_box():
    gait, env, model = _setup()
    demos = collect_demonstrations(model, env, gait.controller(), WarmStartConfig(demo_strides=40, demo_noise=(0.05,)))
    stored = model.replay_buffer.actions[:20].reshape(-1, 6)
    assert np.all(np.abs(stored) <= 1.0)
    dev = stored - demos.targets
    assert 0.02 < float(np.std(dev[np.abs(stored) < 1])) < 0.08  # the noise really is ~0.05


def test_cloned_actor_reproduces_the_stride_feedback():
    gait, env, model = _setup(4)
    ws = WarmStartConfig(demo_strides=2000, clone_steps=4000)
    demos = collect_demonstrations(model, env, gait.controller(), ws)
    report = clone_actor(model, demos, ws)
    assert report.reached and report.val_mse <= 1e-3 and report.steps < 4000
    assert actor_mse(model, demos.observations, demos.targets) <= 1e-3
    for a, b in zip(model.actor.parameters(), model.actor_target.parameters(), strict=True):
        assert th.equal(a, b)
    # the clone walks like the LQR it copies: 30 strides, no fall, the same speed within 3 % (the
    # residual 1e-3 MSE is an RMS error of 0.03 in scaled units, 4.5 ms on the pulse times)
    policy = PolicyController(model.policy, gait.leg.actuation.bounds)
    lqr = gait.controller()

    class Lqr:
        name = "LQR"

        def actions(self, states: np.ndarray) -> np.ndarray:
            return np.stack([lqr.action(s) for s in states])

    ev_rl = evaluate_controller(policy, 30, gait=gait)
    ev_lqr = evaluate_controller(Lqr(), 30, gait=gait)
    assert ev_rl.survived and ev_lqr.survived
    assert ev_rl.mean_velocity == pytest.approx(ev_lqr.mean_velocity, rel=0.03)
    assert np.all(ev_rl.terms[:, 0] == 2.0)


def test_critic_warm_up_leaves_the_actor_alone():
    gait, env, model = _setup()
    collect_demonstrations(model, env, gait.controller(), WarmStartConfig(demo_strides=200))
    actor = [p.detach().clone() for p in model.actor.parameters()]
    critic = [p.detach().clone() for p in model.critic.parameters()]
    report = warm_up_critics(model, 30, batch_size=32)
    assert report.steps == 30 and np.isfinite(report.last_loss)
    assert all(th.equal(a, p) for a, p in zip(actor, model.actor.parameters(), strict=True))
    assert not all(th.equal(c, p) for c, p in zip(critic, model.critic.parameters(), strict=True))


def test_scaled_actions_follow_the_current_states():
    gait, env, _ = _setup()
    env.reset()
    u = scaled_actions(gait.controller(), env)
    assert u.shape == (2, 6) and np.all(np.abs(u) <= 1)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"demo_strides": 0}, "demo_strides"),
        ({"demo_noise": ()}, "demo_noise"),
        ({"demo_noise": (1.5,)}, "demo_noise"),
        ({"demo_noise": "0.1"}, "demo_noise"),
        ({"tolerance": 0}, "tolerance"),
        ({"critic_steps": -1}, "critic_steps"),
        ({"clone_lr": float("nan")}, "clone_lr"),
    ],
)
def test_warm_start_config_rejects_bad_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        WarmStartConfig(**kwargs)
