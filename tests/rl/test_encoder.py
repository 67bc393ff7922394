"""The state encoder (sebic.rl.encoder) and its training set of feasible impact states.

The module fixture generates a fresh set of 8000 feasible states (about 18 s) and trains the
encoder with its defaults on it (about 13 s). Measured for that seed: eval R^2 mean 0.974,
accuracy 95.8 % (the shipped 15 000-state set reaches R^2 0.971 and 97.6 %; on 8000-state sets
of other seeds R^2 mean was 0.962-0.974 and accuracy 95.8-97.3 %).
"""

from __future__ import annotations

import io
import time
from importlib import resources

import gymnasium as gym
import numpy as np
import pytest
import torch
from torch import nn

from sebic.optim import load_baseline
from sebic.rl.encoder import EncodedObservation, EncoderReport, StateEncoder, train_encoder
from sebic.rl.impact_states import feasible_impact_states, generate_impact_states

N_STATES = 8000
SEED = 21
#: Asserted thresholds, a little below the values measured for (N_STATES, SEED).
MIN_R2_MEAN = 0.95
MIN_R2_COMPONENT = 0.85
MIN_ACCURACY = 0.95


@pytest.fixture(scope="module")
def states_set():
    return generate_impact_states(N_STATES, SEED)


@pytest.fixture(scope="module")
def trained(states_set):
    t0 = time.perf_counter()
    enc, report = train_encoder(states_set.states, seed=SEED)
    return enc, report, time.perf_counter() - t0


def _split(states: np.ndarray, seed: int, split: float = 0.7) -> tuple[np.ndarray, np.ndarray]:
    order = np.random.default_rng(seed).permutation(states.shape[0])
    n_train = int(round(split * states.shape[0]))
    return states[order[:n_train]], states[order[n_train:]]


# -- feasible impact states --------------------------------------------------------------------


def test_feasible_states_are_reached_by_ok_strides(states_set):
    g = load_baseline()
    bounds = g.leg.actuation.bounds
    assert states_set.states.shape == (N_STATES, 6)
    assert np.all(np.isfinite(states_set.states))
    assert all(bounds.contains(a) for a in states_set.actions)
    assert set(np.unique(states_set.generation)) == {0, 1, 2, 3}
    rng = np.random.default_rng(0)
    for i in [0, *rng.choice(N_STATES, size=5, replace=False)]:
        r = g.leg.stride(states_set.parents[i], states_set.actions[i])
        assert r.ok, r.status.label
        np.testing.assert_allclose(r.impact_state, states_set.states[i], rtol=0, atol=1e-9)


def test_later_generations_start_from_feasible_states(states_set):
    """Except for restarts near the gait, a later generation's parents are earlier feasible states."""
    later = states_set.generation >= 1
    earlier = {tuple(s) for s in states_set.states}
    from_set = np.array([tuple(p) in earlier for p in states_set.parents[later]])
    # parents can also be ok states beyond an earlier generation's quota, and 20 % are restarts
    assert from_set.mean() > 0.5


def test_feasible_states_deterministic_for_a_seed():
    a = feasible_impact_states(40, seed=3)
    b = feasible_impact_states(40, seed=3)
    c = feasible_impact_states(40, seed=4)
    assert a.shape == (40, 6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_states_grown_around_another_profiles_gait_are_feasible_for_its_leg():
    """Around the realisable survey gait, every state replays on that gait's (joint-torque) leg and none
    is a touchdown of the paper leg's search (a different centre gives a different set)."""
    from sebic.optim import Gait

    gait = Gait.load(resources.files("sebic").joinpath("data", "gait_realisable_survey.json"))
    found = generate_impact_states(24, 2, gait=gait)
    assert found.states.shape == (24, 6)
    for i in (0, 7, 23):
        r = gait.leg.stride(found.parents[i], found.actions[i])
        assert r.ok, r.status.label
        np.testing.assert_allclose(r.impact_state, found.states[i], rtol=0, atol=1e-9)
    assert np.all(gait.leg.actuation.bounds.clip(found.actions) == found.actions)
    assert not np.array_equal(found.states, generate_impact_states(24, 2).states)
    with pytest.raises(ValueError, match="gait must be a Gait"):
        generate_impact_states(10, 0, gait="baseline.json")


def test_feasible_states_reject_bad_arguments():
    with pytest.raises(ValueError):
        feasible_impact_states(0, seed=0)
    with pytest.raises(ValueError):
        generate_impact_states(10, 0, uniform_share=1.5)


# -- the network ---------------------------------------------------------------------------------


def test_layer_structure_is_the_papers():
    enc = StateEncoder(hidden=32)
    layers = [*enc.encoder, *enc.decoder]
    assert [type(m) for m in layers] == [nn.Linear, nn.ReLU, nn.Linear, nn.Linear, nn.ReLU, nn.Linear, nn.Sigmoid]
    linear = [m for m in layers if isinstance(m, nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linear] == [(6, 32), (32, 3), (3, 32), (32, 6)]
    assert enc.n_parameters == (6 * 32 + 32) + (32 * 3 + 3) + (3 * 32 + 32) + (32 * 6 + 6)
    # only those modules carry parameters
    assert sum(1 for m in enc.modules() if any(True for _ in m.parameters(recurse=False))) == 4


def test_training_reaches_the_stated_metrics(trained):
    enc, report, elapsed = trained
    assert isinstance(report, EncoderReport)
    assert (report.n_train, report.n_eval) == (5600, 2400)
    assert report.eval_r2_mean >= MIN_R2_MEAN, report.summary()
    assert min(report.eval_r2) >= MIN_R2_COMPONENT, report.summary()
    assert report.accuracy >= MIN_ACCURACY, report.summary()
    assert report.tolerance == 0.05
    assert report.eval_mse < 5e-4
    assert enc.report == report
    assert elapsed < 120.0  # generous sanity bound; about 13 s here


def test_report_metrics_match_their_definition(states_set, trained):
    enc, report, _ = trained
    train, evaluation = _split(states_set.states, SEED)
    rec = enc.reconstruct(evaluation)
    err = rec - evaluation
    span = train.max(axis=0) - train.min(axis=0)
    accuracy = np.mean(np.all(np.abs(err) <= 0.05 * span, axis=1))
    r2 = 1 - np.sum(err**2, axis=0) / np.sum((evaluation - evaluation.mean(axis=0)) ** 2, axis=0)
    assert accuracy == pytest.approx(report.accuracy, abs=1e-12)
    np.testing.assert_allclose(r2, report.eval_r2, rtol=0, atol=1e-9)
    assert np.mean(r2) == pytest.approx(report.eval_r2_mean, abs=1e-9)


def test_encode_decode_shapes_and_reconstruction(states_set, trained):
    enc, report, _ = trained
    _, evaluation = _split(states_set.states, SEED)
    z = enc.encode(evaluation)
    assert isinstance(z, np.ndarray) and z.shape == (evaluation.shape[0], 3)
    rec = enc.decode(z)
    assert rec.shape == evaluation.shape
    np.testing.assert_allclose(rec, enc.reconstruct(evaluation), rtol=0, atol=1e-6)
    span = states_set.states.max(axis=0) - states_set.states.min(axis=0)
    rel = np.abs(rec - evaluation) / span
    assert np.median(rel) < 0.01
    assert np.mean(np.all(rel <= 0.05, axis=1)) >= MIN_ACCURACY - 0.01
    # single states and tensors
    assert enc.encode(evaluation[0]).shape == (3,)
    zt = enc.encode(torch.as_tensor(evaluation[:5], dtype=torch.float32))
    assert isinstance(zt, torch.Tensor) and zt.shape == (5, 3)
    # the Sigmoid output lives in the normalised space: decode stays inside the widened range
    out = enc.decode(np.random.default_rng(0).normal(scale=100.0, size=(100, 3)))
    assert np.all(out >= enc.low.numpy() - 1e-5) and np.all(out <= enc.high.numpy() + 1e-5)
    with pytest.raises(ValueError):
        enc.encode(np.zeros((4, 5)))


def test_training_is_deterministic_for_a_seed(states_set):
    x = states_set.states[:600]
    a, ra = train_encoder(x, seed=5, hidden=16, epochs=15)
    b, rb = train_encoder(x, seed=5, hidden=16, epochs=15)
    c, _ = train_encoder(x, seed=6, hidden=16, epochs=15)
    sa, sb, sc = a.state_dict(), b.state_dict(), c.state_dict()
    assert sa.keys() == sb.keys()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert not all(torch.equal(sa[k], sc[k]) for k in sa)
    assert ra.eval_r2 == rb.eval_r2 and ra.accuracy == rb.accuracy


def test_save_load_round_trip(tmp_path, states_set, trained):
    enc, report, _ = trained
    path = enc.save(tmp_path / "encoder.pt")
    loaded = StateEncoder.load(path)
    assert loaded.hidden == enc.hidden and loaded.report == report
    x = states_set.states[:500]
    np.testing.assert_array_equal(loaded.encode(x), enc.encode(x))
    np.testing.assert_array_equal(loaded.reconstruct(x), enc.reconstruct(x))
    for name in ("low", "high", "code_low", "code_high"):
        assert torch.equal(getattr(loaded, name), getattr(enc, name))
    assert loaded.profile is None  # recorded as not set: an encoder older than profiles counts as the paper's
    enc.profile = "realisable"
    assert StateEncoder.from_bytes(enc.to_bytes()).profile == "realisable"
    enc.profile = None
    again = StateEncoder.from_bytes(enc.to_bytes())
    np.testing.assert_array_equal(again.encode(x), enc.encode(x))
    with pytest.raises(ValueError):
        buf = io.BytesIO()
        torch.save({"format": "something else"}, buf)
        buf.seek(0)
        StateEncoder.load(buf)


# -- the observation wrapper ---------------------------------------------------------------------


class _ImpactEnv(gym.Env):
    """A stand-in env whose observation is a 6-D impact state drawn from a fixed set."""

    def __init__(self, states: np.ndarray) -> None:
        self.states = states
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(6,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(6,), dtype=np.float32)
        self.k = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.k = 0
        return self.states[0].astype(np.float32), {}

    def step(self, action):
        self.k += 1
        return self.states[self.k].astype(np.float32), 0.0, False, self.k >= len(self.states) - 1, {}


def test_encoded_observation_wrapper(states_set, trained):
    enc, _, _ = trained
    _, evaluation = _split(states_set.states, SEED)
    env = EncodedObservation(_ImpactEnv(evaluation[:20]), enc)
    space = env.observation_space
    assert isinstance(space, gym.spaces.Box) and space.shape == (3,) and space.dtype == np.float32
    assert np.all(space.low < space.high)
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (3,) and space.contains(obs)
    np.testing.assert_allclose(obs, enc.encode(evaluation[0].astype(np.float32)), rtol=0, atol=1e-6)
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
        assert space.contains(obs)
    # the training set's codes are inside the (widened) box
    codes = enc.encode(states_set.states)
    inside = np.all((codes >= space.low) & (codes <= space.high), axis=1)
    assert inside.mean() > 0.999
    bad = _ImpactEnv(evaluation[:3])
    bad.observation_space = gym.spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
    with pytest.raises(ValueError):
        EncodedObservation(bad, enc)


def test_encoded_observation_on_the_sebic_env(trained):
    pytest.importorskip("sebic.rl.env")
    from sebic.rl.env import SebicEnv

    enc, _, _ = trained
    env = EncodedObservation(SebicEnv(), enc)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3,) and env.observation_space.contains(obs)
    obs, *_ = env.step(env.unwrapped.baseline_action)
    assert obs.shape == (3,) and env.observation_space.contains(obs)
