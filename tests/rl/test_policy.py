"""sebic.rl.policy: the input normalisation, saving and loading a policy, using it as a stride controller."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from sebic.control.controllers import StrideController
from sebic.optim import load_baseline
from sebic.rl.config import TrainingConfig
from sebic.rl.env import OBSERVATION_HIGH
from sebic.rl.policy import INPUT_SCALE, ImpactStateFeatures, PolicyController
from sebic.rl.training import make_model
from sebic.rl.vec_env import SebicVecEnv

BOX = spaces.Box(-OBSERVATION_HIGH, OBSERVATION_HIGH, dtype=np.float32)


def test_features_centre_and_scale_the_impact_state():
    center = np.arange(6.0)
    feats = ImpactStateFeatures(BOX, list(center), list(INPUT_SCALE))
    x = th.as_tensor(np.stack([center, center + np.array(INPUT_SCALE)]), dtype=th.float32)
    out = feats(x).numpy()
    np.testing.assert_array_equal(out[0], np.zeros(6))
    np.testing.assert_allclose(out[1], np.ones(6), rtol=1e-6)
    assert feats.features_dim == 6 and not list(feats.parameters())  # nothing to train
    with pytest.raises(ValueError, match="scale"):
        ImpactStateFeatures(BOX, list(center), [1, 1, 0, 1, 1, 1])


def test_policy_round_trip_is_exact_and_a_stride_controller(tmp_path):
    gait = load_baseline()
    env = SebicVecEnv(1, seed=0, gait=gait)
    model = make_model(TrainingConfig(n_envs=1, buffer_size=100), env)
    ctrl = PolicyController(model.policy, gait.leg.actuation.bounds, meta={"note": "x"})
    assert isinstance(ctrl, StrideController)
    states = gait.impact_state + 0.01 * np.random.default_rng(0).standard_normal((5, 6))
    path = ctrl.save(tmp_path / "p.pt")
    back = PolicyController.load(path)
    np.testing.assert_array_equal(back.actions(states), ctrl.actions(states))
    assert back.meta == {"note": "x"}
    theta = back.actions(states)
    assert theta.shape == (5, 6) and gait.leg.actuation.bounds.contains(theta.T[:, 0])
    # the normalisation travels with the policy
    np.testing.assert_array_equal(
        back.policy.actor.features_extractor.center.numpy(), gait.impact_state.astype(np.float32)
    )


def test_loading_errors_name_the_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="no policy file"):
        PolicyController.load(tmp_path / "missing.pt")
    (tmp_path / "lone.pt").write_bytes(b"")
    with pytest.raises(FileNotFoundError, match="metadata"):
        PolicyController.load(tmp_path / "lone.pt")
    with pytest.raises(ValueError, match="TD3Policy"):
        PolicyController(object(), load_baseline().leg.actuation.bounds)


def test_encoded_input_trains_and_travels_with_the_policy(tmp_path):
    import dataclasses

    from sebic.rl.encoder import StateEncoder, train_encoder
    from sebic.rl.impact_states import feasible_impact_states
    from sebic.rl.policy import EncodedImpactState
    from sebic.rl.training import train_phases
    from tests.rl.conftest import tiny_config

    encoder, _ = train_encoder(feasible_impact_states(200, 0), epochs=20, hidden=16)
    encoder.save(tmp_path / "encoder.pt")
    cfg = dataclasses.replace(tiny_config(caps=(40, 40, 40)), encoder=str(tmp_path / "encoder.pt"))
    result = train_phases(cfg, phases=(1,), out_dir=tmp_path / "run")
    actor = result.model.policy.actor
    assert isinstance(actor.features_extractor, EncodedImpactState)
    assert actor.mu[0].in_features == 3  # the networks see the 3-D code
    saved = StateEncoder.load(tmp_path / "encoder.pt").state_dict()
    for name, value in actor.features_extractor.encoder.state_dict().items():
        assert th.equal(value, saved[name]), name  # frozen through training
    final = PolicyController(result.model.policy, load_baseline().leg.actuation.bounds)
    back = PolicyController.load(final.save(tmp_path / "final.pt"))
    assert isinstance(back.policy.actor.features_extractor, EncodedImpactState)
    states = load_baseline().impact_state + 0.01 * np.random.default_rng(1).standard_normal((4, 6))
    np.testing.assert_array_equal(back.actions(states), final.actions(states))
    with pytest.raises(FileNotFoundError, match="encoder"):
        train_phases(dataclasses.replace(cfg, encoder=str(tmp_path / "none.pt")), phases=(1,))
