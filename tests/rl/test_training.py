"""Tests of sebic.rl.training: exact re-weighting, network size, learning, determinism, the phase sequence."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import torch as th

from sebic.control.rewards import PHASES, TERMS, RewardWeights, recovery_term, total
from sebic.rl.config import PhaseConfig, TrainingConfig
from sebic.rl.env import EnvConfig, SebicEnv
from sebic.rl.replay import ReweightableReplayBuffer
from sebic.rl.training import (
    evaluate,
    make_model,
    mlp_parameter_count,
    parameter_count,
    train_phases,
)
from sebic.rl.vec_env import SebicVecEnv

NO_PLATEAU = -math.inf


def _filled_buffer(n_envs: int = 2, steps: int = 40) -> tuple[ReweightableReplayBuffer, list[list[dict]]]:
    env = SebicVecEnv(n_envs, EnvConfig(phase=1), seed=3)
    buf = ReweightableReplayBuffer(100, env.observation_space, env.action_space, device="cpu", n_envs=n_envs)
    rng = np.random.default_rng(0)
    obs = env.reset()
    all_infos = []
    for _ in range(steps):
        act = rng.uniform(-1, 1, (n_envs, 6)).astype(np.float32)
        nxt, rew, done, infos = env.step(act)
        buf.add(obs, nxt, act, rew, done, infos)
        all_infos.append(infos)
        obs = nxt
    return buf, all_infos


def test_reweight_is_exactly_total_of_stored_terms():
    buf, infos = _filled_buffer()
    rng = np.random.default_rng(1)
    weights = [*(RewardWeights.phase(k) for k in PHASES), RewardWeights(*rng.uniform(0, 3, 4))]
    for w in weights:
        buf.reweight(w)
        expected = np.array([[np.float32(total(info, w)) for info in step] for step in infos], dtype=np.float32)
        np.testing.assert_array_equal(buf.rewards[: len(infos)], expected)
        assert np.all(buf.rewards[len(infos) :] == 0)  # unused slots untouched
    # back to phase 1 reproduces what the env itself returned
    buf2, _ = _filled_buffer()
    stored = buf2.rewards.copy()
    buf2.reweight(1)
    np.testing.assert_array_equal(buf2.rewards, stored)


def test_retargeted_recovery_terms_are_those_of_the_stored_end_states():
    buf, infos = _filled_buffer()
    s_star = SebicEnv(EnvConfig()).gait.impact_state
    target = s_star + np.array([0.02, -0.01, 0.3, 0.0, 0.05, -0.02])
    buf.retarget_recovery(target)
    r_r = buf.terms[: len(infos), :, TERMS.index("R_r")]
    checked = 0
    for i, step in enumerate(infos):
        for j, info in enumerate(step):
            if "terminal_observation" in info:  # SB3 stores the terminal one; this test's buffer does not
                continue
            end = info["impact_state"].astype(np.float32).astype(float)
            expected = recovery_term(end, target) if info["ok"] else 0.0
            assert r_r[i, j] == pytest.approx(expected, rel=1e-12, abs=1e-300)
            checked += 1
    assert checked > 40 and np.any(r_r > 0.01)
    # towards s* again, the env's own terms come back (up to the float32 observation)
    buf.retarget_recovery(s_star)
    env_r_r = np.array([[info["R_r"] for info in step] for step in infos])
    live = np.array([["terminal_observation" not in info for info in step] for step in infos])
    np.testing.assert_allclose(buf.terms[: len(infos), :, 4][live], env_r_r[live], rtol=1e-4, atol=1e-12)
    # a buffer saved before R_r existed (four terms) gains the column
    buf.terms = buf.terms[..., :4].copy()
    buf.reweight(3)
    assert buf.terms.shape[-1] == len(TERMS) and np.all(buf.terms[..., 4] == 0)


def test_reweight_after_wraparound_and_missing_terms():
    env = SebicVecEnv(1, EnvConfig(), seed=0)
    buf = ReweightableReplayBuffer(5, env.observation_space, env.action_space, device="cpu")
    obs = env.reset()
    infos_seen = []
    for _ in range(8):
        nxt, rew, done, infos = env.step(np.zeros((1, 6), np.float32))
        buf.add(obs, nxt, np.zeros((1, 6)), rew, done, infos)
        infos_seen.append(infos[0])
        obs = nxt
    assert buf.full and buf.n_stored == 5
    buf.reweight(3)
    expected = [np.float32(total(infos_seen[i], 3)) for i in range(8)]
    for i in range(8):
        if i >= 3:  # slots 0..2 were overwritten by transitions 5..7
            assert buf.rewards[i % 5, 0] == expected[i]
    with pytest.raises(ValueError, match="reward terms"):
        buf.add(obs, obs, np.zeros((1, 6)), np.zeros(1), np.zeros(1), [{"R_s": 1.0}])


def test_parameter_count_matches_formula():
    env = SebicVecEnv(1, EnvConfig(), seed=0)
    model = make_model(TrainingConfig(buffer_size=1000, n_envs=1), env)
    actor = mlp_parameter_count(6, [256, 256], 6)
    critic = mlp_parameter_count(12, [256, 256], 1)
    assert actor == 6 * 256 + 256 + 256 * 256 + 256 + 256 * 6 + 6 == 69_126
    assert critic == 12 * 256 + 256 + 256 * 256 + 256 + 256 + 1 == 69_377
    assert parameter_count(model) == actor + 2 * critic == 207_880
    assert isinstance(model.replay_buffer, ReweightableReplayBuffer)
    assert len(model.policy.critic.q_networks) == 2


def test_config_validation():
    with pytest.raises(ValueError):
        PhaseConfig(max_strides=0)
    with pytest.raises(ValueError):
        PhaseConfig(tolerance=math.nan)
    with pytest.raises(ValueError):
        TrainingConfig(phases=(PhaseConfig(),))
    with pytest.raises(ValueError):
        TrainingConfig(learning_starts=-1)
    with pytest.raises(ValueError):
        TrainingConfig(net_arch=())
    with pytest.raises(ValueError):
        TrainingConfig(gamma=1.5)
    with pytest.raises(ValueError):
        train_phases(TrainingConfig(), phases=(4,))
    with pytest.raises(AttributeError):
        PhaseConfig().window = 3  # frozen


def _short(strides: int, learning_starts: int, seed: int = 0) -> TrainingConfig:
    return TrainingConfig(
        seed=seed,
        phases=(PhaseConfig(max_strides=strides, tolerance=NO_PLATEAU),) * 3,
        learning_starts=learning_starts,
        batch_size=128,
        buffer_size=10_000,
        warm_start=None,
        n_envs=1,
        env=EnvConfig(),
        action_noise=0.1,
        eval_every=10_000,
        learning_rate=1e-3,
    )


def test_short_phase_one_training_beats_random_policy():
    cfg = _short(2000, 200)
    result = train_phases(cfg, phases=(1,))
    assert result.phases[0].strides == 2000
    assert sum(ep["length"] for ep in result.phases[0].episodes) <= 2000
    seeds = range(100, 120)
    rng = np.random.default_rng(0)
    random_returns = evaluate(lambda o: rng.uniform(-1, 1, (1, 6)), cfg.env, seeds, 1)
    trained_returns = evaluate(lambda o: result.model.predict(o, deterministic=True)[0], cfg.env, seeds, 1)
    # observed: random ~12, trained ~74 (seed 0); a clear margin, but one a failed learner misses
    assert np.mean(trained_returns) > np.mean(random_returns) + 10.0


def test_same_seed_same_first_phase():
    a = train_phases(_short(500, 200, seed=7), phases=(1,))
    b = train_phases(_short(500, 200, seed=7), phases=(1,))
    assert a.phases[0].episodes == b.phases[0].episodes
    for pa, pb in zip(a.model.policy.parameters(), b.model.policy.parameters(), strict=True):
        assert th.equal(pa, pb)


def test_three_phases_reweight_and_log():
    cfg = TrainingConfig(
        seed=1,
        learning_starts=100,
        batch_size=64,
        buffer_size=10_000,
        warm_start=None,
        n_envs=1,
        env=EnvConfig(),
        eval_every=10_000,
        phases=(
            PhaseConfig(max_strides=300, tolerance=NO_PLATEAU),
            PhaseConfig(max_strides=150, window=2, patience=50, tolerance=1e9, min_strides=0),  # stops at once
            PhaseConfig(max_strides=100, tolerance=NO_PLATEAU),
        ),
    )
    result = train_phases(cfg)
    p1, p2, p3 = result.phases
    assert [p.phase for p in result.phases] == [1, 2, 3]
    assert p1.strides == 300 and p3.strides == 100 and not p1.plateau
    assert p2.plateau and p2.strides < 150 and len(p2.checkpoints) == 2
    assert result.model.num_timesteps == p1.strides + p2.strides + p3.strides
    for p in result.phases:
        for ep in p.episodes:
            assert ep["phase"] == p.phase
            assert ep["return"] == pytest.approx(total(ep, p.phase), abs=1e-4)  # float32 step rewards
    buf = result.model.replay_buffer
    n = buf.n_stored
    expected = [np.float32(total(dict(zip(TERMS, row, strict=True)), 3)) for row in buf.terms[:n, 0]]
    np.testing.assert_array_equal(buf.rewards[:n, 0], expected)
    assert result.model.get_env().envs[0].weights == RewardWeights.phase(3)
    assert isinstance(result.model.get_env().envs[0], SebicEnv)


def test_plateau_waits_for_min_strides():
    cfg = _short(200, 50)
    cfg = dataclasses.replace(
        cfg, phases=(PhaseConfig(max_strides=200, window=1, patience=20, tolerance=1e9, min_strides=120),) * 3
    )
    p1 = train_phases(cfg, phases=(1,)).phases[0]
    assert p1.plateau and 120 <= p1.strides < 140 and len(p1.checkpoints) >= 6


def test_training_config_round_trip_and_errors():
    cfg = _short(100, 10)
    assert TrainingConfig.from_dict(cfg.to_dict()) == cfg
    data = cfg.to_dict()
    data["phases"][1]["patience"] = "often"
    with pytest.raises(ValueError, match="patience"):
        TrainingConfig.from_dict(data)
    with pytest.raises(ValueError, match="unknown"):
        TrainingConfig.from_dict({**cfg.to_dict(), "lr": 1e-3})
    with pytest.raises(ValueError, match="warm_start"):
        TrainingConfig(warm_start=3)
    with pytest.raises(ValueError, match="min_strides"):
        PhaseConfig(min_strides=-1)


def test_updates_per_step_sets_the_gradient_steps_per_batched_step():
    """SB3 counts its gradient steps in ``_n_updates``: one per stride by default (n_envs per batched
    step), ``updates_per_step`` per batched step when set; a different count gives another policy."""
    base = dataclasses.replace(_short(200, 40), n_envs=4)
    default = train_phases(base, phases=(1,))
    fewer = train_phases(dataclasses.replace(base, updates_per_step=1), phases=(1,))
    steps_after_warmup = (200 - 40) // 4  # batched steps once learning starts
    assert default.model._n_updates == pytest.approx(4 * steps_after_warmup, abs=4)
    assert fewer.model._n_updates == pytest.approx(steps_after_warmup, abs=1)
    differ = any(
        not th.equal(pa, pb)
        for pa, pb in zip(default.model.policy.parameters(), fewer.model.policy.parameters(), strict=True)
    )
    assert differ
    with pytest.raises(ValueError, match="updates_per_step"):
        TrainingConfig(updates_per_step=0)


def test_the_partial_survival_example_is_the_default_config_but_for_that_rule():
    """examples/train_partial_survival.toml changes the failed-stride R_s rule and nothing else."""
    from pathlib import Path

    from sebic import profiles
    from sebic.model import serialisation

    path = Path(__file__).resolve().parents[2] / "examples" / "train_partial_survival.toml"
    example = serialisation.load(TrainingConfig, path)
    default = TrainingConfig()
    assert example.env.failed_survival == "partial" and default.env.failed_survival == "zero"
    assert dataclasses.replace(example, env=dataclasses.replace(example.env, failed_survival="zero")) == default
    paper = profiles.load("paper")
    assert example.for_profile(paper).env.failed_survival == "partial"


def test_the_fast_example_is_the_default_config_with_a_quarter_of_the_updates():
    """examples/train_fast.toml: 16 sub-envs, 4 gradient steps per batched step (0.25 per stride, the
    default takes 1), batch 512; every other field, the phases and the rewards included, is the default's."""
    from pathlib import Path

    from sebic.model import serialisation

    path = Path(__file__).resolve().parents[2] / "examples" / "train_fast.toml"
    example = serialisation.load(TrainingConfig, path)
    default = TrainingConfig()
    assert (example.n_envs, example.updates_per_step, example.batch_size) == (16, 4, 512)
    assert example.updates_per_step / example.n_envs == 0.25 and default.updates_per_step is None
    same = dataclasses.replace(example, n_envs=default.n_envs, updates_per_step=None, batch_size=default.batch_size)
    assert same == default


def test_a_clone_that_holds_phase_1s_maximum_skips_it_and_equals_a_run_of_phases_2_and_3(tmp_path):
    """skip_held_phase1: the clone scores R_s + R_f = 3 on every evaluation stride, so phase 1 is recorded
    with 0 strides and that one evaluation, the critics warm up on phase 2's reward, and the run then
    trains exactly as ``phases=(2, 3)`` does."""
    from sebic.rl.policy import PolicyController
    from sebic.rl.training import PHASE1_MAXIMUM
    from tests.rl.conftest import tiny_config

    base = tiny_config(caps=(40, 40, 40))  # equal caps: both runs take the same demonstrations
    cfg = dataclasses.replace(base, warm_start=dataclasses.replace(base.warm_start, skip_held_phase1=True))
    skipping = train_phases(cfg, out_dir=tmp_path / "skip")
    first = skipping.phases[0]
    assert first.phase == 1 and first.skipped and first.strides == 0 and first.episodes == []
    assert [e["end"] for e in first.evaluations] == [0]
    assert first.evaluations[0]["mean_return"] == pytest.approx(PHASE1_MAXIMUM, abs=1e-9)
    assert first.evaluations[0]["strides"] == cfg.eval_strides
    assert [p.strides for p in skipping.phases[1:]] == [40, 40]
    train_phases(base, phases=(2, 3), out_dir=tmp_path / "direct")
    for a, b in zip(
        PolicyController.load(tmp_path / "skip" / "policy.pt").policy.state_dict().values(),
        PolicyController.load(tmp_path / "direct" / "policy.pt").policy.state_dict().values(),
        strict=True,
    ):
        assert th.equal(a, b)
    stored = json.loads((tmp_path / "skip" / "training.json").read_text())
    assert stored["phases"][0]["skipped"] is True and "skipped" not in stored["phases"][1]
    assert stored["warm_start"]["phase1_held"]["held"] is True


def test_a_clone_that_misses_phase_1s_maximum_trains_phase_1_as_without_the_option(tmp_path, monkeypatch):
    import sebic.rl.training as training
    from tests.rl.conftest import tiny_config

    base = tiny_config(caps=(40, 20, 20))
    cfg = dataclasses.replace(base, warm_start=dataclasses.replace(base.warm_start, skip_held_phase1=True))
    monkeypatch.setattr(training, "PHASE1_MAXIMUM", 3.5)  # a maximum no clone can hold
    trained = train_phases(cfg, phases=(1, 2))
    plain = train_phases(base, phases=(1, 2))
    assert not trained.phases[0].skipped and trained.phases[0].strides == 40
    assert trained.warm_start["phase1_held"]["held"] is False and "phase1_held" not in plain.warm_start
    assert [e["end"] for e in trained.phases[0].evaluations] == [e["end"] for e in plain.phases[0].evaluations]
    for a, b in zip(trained.model.policy.state_dict().values(), plain.model.policy.state_dict().values(), strict=True):
        assert th.equal(a, b)
    with pytest.raises(ValueError, match="skip_held_phase1 must be true or false"):
        dataclasses.replace(base.warm_start, skip_held_phase1="yes")


def test_the_short_warm_start_example_changes_the_demonstrations_and_the_phase_1_rule_only():
    from pathlib import Path

    from sebic.model import serialisation

    path = Path(__file__).resolve().parents[2] / "examples" / "train_short_warm_start.toml"
    example = serialisation.load(TrainingConfig, path)
    default = TrainingConfig()
    assert example.warm_start.demo_strides == 1000 and example.warm_start.skip_held_phase1
    assert not default.warm_start.skip_held_phase1
    restored = dataclasses.replace(example.warm_start, demo_strides=20_000, skip_held_phase1=False)
    assert dataclasses.replace(example, warm_start=restored) == default


@pytest.mark.parametrize(
    ("name", "changes"),
    [
        ("train_skip_phase1.toml", {"skip_held_phase1": True}),
        ("train_few_demonstrations.toml", {"demo_strides": 1000}),
    ],
)
def test_the_examples_that_separate_the_short_warm_start_change_one_thing_each(name, changes):
    from pathlib import Path

    from sebic.model import serialisation

    example = serialisation.load(TrainingConfig, Path(__file__).resolve().parents[2] / "examples" / name)
    default = TrainingConfig()
    assert example != default
    assert example == dataclasses.replace(default, warm_start=dataclasses.replace(default.warm_start, **changes))


@pytest.mark.parametrize(
    ("name", "base"),
    [
        ("../sebic/data/train_realisable.toml", "train_fast_residual.toml"),
        ("train_speed_residual_fast.toml", "train_speed_residual.toml"),
    ],
)
def test_the_short_residual_configs_are_their_base_with_the_fast_learner_and_the_short_warm_start(name, base):
    """Each is ``base`` with the fast learner's three settings (16 sub-envs, 4 gradient steps per batched
    step, batches of 512) and the short warm start's two (1,000 demonstrations, a held phase 1 skipped);
    the first is the realisable profile's default training."""
    from pathlib import Path

    from sebic.model import serialisation

    folder = Path(__file__).resolve().parents[2] / "examples"
    example = serialisation.load(TrainingConfig, folder / name)
    fast, short = (
        serialisation.load(TrainingConfig, folder / f) for f in ("train_fast.toml", "train_short_warm_start.toml")
    )
    expected = dataclasses.replace(
        serialisation.load(TrainingConfig, folder / base),
        n_envs=fast.n_envs,
        updates_per_step=fast.updates_per_step,
        batch_size=fast.batch_size,
        warm_start=short.warm_start,
    )
    assert example == expected and example.env.residual == 0.25


def test_the_shipped_speed_config_is_the_fast_speed_residual_with_a_smaller_residual():
    """The shipped speed policy's training differs from ``train_speed_residual_fast.toml`` in the residual
    alone (0.1 instead of 0.25): the comparison in docs/speed.md is of that one change."""
    from pathlib import Path

    from sebic.model import serialisation

    folder = Path(__file__).resolve().parents[2] / "examples"
    small, fast = (
        serialisation.load(TrainingConfig, folder / f)
        for f in ("train_speed_residual_small.toml", "train_speed_residual_fast.toml")
    )
    assert small.env.residual == 0.1 and small.env.v_ref_range == (0.8, 2.0)
    assert small == dataclasses.replace(fast, env=dataclasses.replace(fast.env, residual=0.1))


def test_each_profile_trains_its_own_default_config_and_a_bad_training_file_is_named(tmp_path):
    """The paper profile's default is the library's; the realisable one's is its shipped file, with the
    profile's gait; the plain example is the library's defaults; a profile naming a file that is not
    shipped, or not TOML, is refused with the profile and the name."""
    from pathlib import Path

    from sebic import profiles
    from sebic.model import serialisation

    paper, real = profiles.load("paper"), profiles.load("realisable")
    assert paper.training_path() is None and TrainingConfig.default_for(paper) == TrainingConfig()
    path = real.training_path()
    assert path is not None and path.name == "train_realisable.toml"
    default = TrainingConfig.default_for(real)
    assert default == serialisation.load(TrainingConfig, path).for_profile(real) != TrainingConfig().for_profile(real)
    assert (default.env.residual, default.warm_start.demo_strides, default.n_envs) == (0.25, 1000, 16)
    assert default.env.v_ref == real.gait.v_ref
    plain = Path(__file__).resolve().parents[2] / "examples" / "train_plain.toml"
    assert serialisation.load(TrainingConfig, plain) == TrainingConfig()
    for name in ("train_missing.toml", "baseline.json"):
        with pytest.raises(ValueError, match=f"profile 'realisable': training '{name}' is not a .toml file shipped"):
            dataclasses.replace(real, training=name).training_path()
    with pytest.raises(ValueError, match="Profile.training must be a string"):
        dataclasses.replace(real, training=3)
