"""TD3BC: the torch stride feedback, plain TD3 without a reference, and the pull towards it."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
import torch.nn.functional as F
from stable_baselines3 import TD3

from sebic.optim import load_baseline
from sebic.rl.env import EnvConfig
from sebic.rl.td3_bc import TD3BC, FeedbackReference
from sebic.rl.vec_env import SebicVecEnv


@pytest.fixture(scope="module")
def gait():
    return load_baseline()


def test_reference_equals_the_numpy_stride_feedback(gait):
    fb = gait.controller()
    rng = np.random.default_rng(0)
    states = gait.impact_state + rng.standard_normal((200, 6)) * np.array([0.3, 0.3, 3, 3, 1, 1])  # many clip
    ref = FeedbackReference(fb)(th.as_tensor(states, dtype=th.float32)).numpy()
    expected = np.clip(fb.bounds.to_unit(fb.action(states)), -1, 1)
    np.testing.assert_allclose(ref, expected, atol=2e-5)
    assert np.any(np.abs(expected) == 1.0)  # the clipping was exercised
    with pytest.raises(ValueError, match="StrideFeedback"):
        FeedbackReference(object())


def _pair(cls, gait, **kwargs):
    env = SebicVecEnv(1, EnvConfig(), seed=0, gait=gait)
    return cls("MlpPolicy", env, seed=4, learning_starts=50, batch_size=32, buffer_size=1000, device="cpu", **kwargs)


def test_without_a_reference_it_is_sb3_td3_bit_for_bit(gait):
    a = _pair(TD3, gait)  # construction seeds the global RNGs: build and train one after the other
    a.learn(120)
    b = _pair(TD3BC, gait)
    b.learn(120)
    for pa, pb in zip(a.policy.parameters(), b.policy.parameters(), strict=True):
        assert th.equal(pa, pb)


def test_a_strong_pull_drives_the_actor_to_the_reference(gait, tmp_path):
    ref = FeedbackReference(gait.controller())
    model = _pair(TD3BC, gait, bc_alpha=1e-6, bc_reference=ref)  # Q's share is negligible
    model.learn(60)  # fills the buffer (random actions), a few updates

    def gap() -> float:
        data = model.replay_buffer.sample(256)
        with th.no_grad():
            return float(F.mse_loss(model.actor(data.observations), ref(data.observations)))

    before = gap()
    model.train(gradient_steps=300, batch_size=64)
    after = gap()
    assert after < 0.1 * before
    model.save(tmp_path / "m.zip")
    back = TD3BC.load(tmp_path / "m.zip", device="cpu")
    assert back.bc_alpha == 1e-6 and isinstance(back.bc_reference, FeedbackReference)
    assert th.equal(back.bc_reference.K, ref.K)
    with pytest.raises(ValueError, match="bc_alpha"):
        _pair(TD3BC, gait, bc_alpha=0.0)
