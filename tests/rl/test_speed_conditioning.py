"""The speed-conditioned env, its anchor and warm start, and the speed-conditioned policy."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch as th

from sebic.control.rewards import reward_terms
from sebic.rl.config import TrainingConfig
from sebic.rl.env import EnvConfig, SebicEnv
from sebic.rl.policy import PolicyController
from sebic.rl.seeds import seed_summary
from sebic.rl.td3_bc import ScheduledReference
from sebic.rl.training import check_inputs, make_model, train_phases
from sebic.rl.vec_env import SebicVecEnv
from sebic.rl.warm_start import WarmStartConfig, collect_demonstrations
from tests.rl.conftest import SPEED_RANGE as RANGE
from tests.rl.conftest import tiny_speed_config

QUIET = EnvConfig(reset_noise=(0.0,) * 6, v_ref_range=RANGE)


def test_each_episode_draws_its_speed_observes_it_and_starts_at_its_gait(gait, schedule):
    env = SebicEnv(QUIET, gait=gait, schedule=schedule)
    assert env.observation_space.shape == (7,)
    drawn = []
    for k in range(6):
        obs, info = env.reset(seed=k)
        v = info["v_ref"]
        assert RANGE[0] <= v <= RANGE[1] and obs[6] == np.float32(v) and env.v_ref == v
        np.testing.assert_array_equal(info["impact_state"], schedule.fixed_point(v))
        drawn.append(v)
    assert len(set(drawn)) == 6
    again = SebicEnv(QUIET, gait=gait, schedule=schedule)
    assert [again.reset(seed=k)[1]["v_ref"] for k in range(6)] == drawn  # same seed, same speed


def test_the_episode_speed_reaches_the_reward(gait, schedule):
    env = SebicEnv(dataclasses.replace(QUIET, phase=3), gait=gait, schedule=schedule)
    _, info = env.reset(seed=0, options={"v_ref": 1.2})
    s = info["impact_state"]
    action = np.clip(env.bounds.to_unit(schedule.action(s, 1.2)), -1, 1).astype(np.float32)
    obs, _, _, _, info = env.step(action)
    result = env.leg.stride(s, env.bounds.from_unit(action))
    assert info["v_ref"] == 1.2 and obs[6] == np.float32(1.2)
    expected = reward_terms(result, 0.0, 1.2)
    assert info["R_v"] == expected["R_v"]
    assert info["R_v"] != reward_terms(result, 0.0, 1.5)["R_v"]  # not the config's v_ref
    env.set_v_ref(1.55)  # within the episode, from the next stride on
    obs, _, _, _, info = env.step(action)
    assert info["v_ref"] == 1.55 and obs[6] == np.float32(1.55)
    with pytest.raises(ValueError, match="outside the env's v_ref_range"):
        env.set_v_ref(1.9)


def test_a_speed_free_env_is_unchanged(gait):
    env = SebicEnv(EnvConfig(reset_noise=(0.0,) * 6), gait=gait)
    obs, info = env.reset(seed=0)
    assert obs.shape == (6,) and info["v_ref"] == 1.5
    with pytest.raises(ValueError, match="needs an env with v_ref_range"):
        env.reset(options={"v_ref": 1.2})


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"v_ref_range": (1.6, 1.0)}, "low <= high"),
        ({"v_ref_range": (1.0, 1.2, 1.4)}, "two speeds"),
        ({"v_ref_range": (-1.0, 1.2)}, "v_ref_range"),
        ({"v_ref_range": "1,2"}, "two speeds"),
        ({"v_ref_range": None, "observation": "impact_speed"}, "needs a v_ref_range"),
    ],
)
def test_bad_speed_settings_are_refused(changes, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(QUIET, **changes)


def test_the_env_needs_a_schedule_covering_its_range(gait, schedule):
    with pytest.raises(ValueError, match="needs a GainSchedule"):
        SebicEnv(QUIET, gait=gait)
    with pytest.raises(ValueError, match="outside the schedule's speeds"):
        SebicEnv(dataclasses.replace(QUIET, v_ref_range=(0.9, 1.6)), gait=gait, schedule=schedule)


def test_the_torch_anchor_equals_the_numpy_schedule(schedule):
    rng = np.random.default_rng(0)
    v = rng.uniform(*RANGE, 300)
    s = np.stack([schedule.fixed_point(x) for x in v]) + rng.standard_normal((300, 6)) * [0.1, 0.1, 1, 1, 0.3, 0.3]
    obs = np.column_stack([s, v])
    ref = ScheduledReference(schedule)(th.as_tensor(obs, dtype=th.float32)).numpy()
    bounds = schedule.feedbacks[0].bounds
    expected = np.stack([np.clip(bounds.to_unit(schedule.action(s[i], v[i])), -1, 1) for i in range(300)])
    np.testing.assert_allclose(ref, expected, atol=5e-5)
    assert np.any(np.abs(expected) == 1.0)


def test_demonstrations_act_at_each_sub_env_speed(gait, schedule):
    short = dataclasses.replace(QUIET, max_strides=4)  # 4-stride episodes: a new speed every 4 strides
    env = SebicVecEnv(3, short, seed=0, gait=gait, schedule=schedule)
    model = make_model(TrainingConfig(n_envs=3, buffer_size=500, env=short), env)
    demos = collect_demonstrations(model, env, schedule, WarmStartConfig(demo_strides=30, demo_noise=(0.0,)))
    bounds = gait.leg.actuation.bounds
    assert demos.observations.shape == (30, 7)
    assert len(set(np.round(demos.observations[:, 6], 6))) >= 6  # several episodes' speeds
    for o, t in zip(demos.observations, demos.targets, strict=True):
        want = np.clip(bounds.to_unit(schedule.action(o[:6].astype(float), float(o[6]))), -1, 1)
        np.testing.assert_allclose(t, want, atol=2e-3)  # the observation is float32-rounded


def test_the_policy_controller_appends_its_reference_speed(gait, schedule):
    env = SebicVecEnv(1, QUIET, seed=0, gait=gait, schedule=schedule)
    model = make_model(TrainingConfig(n_envs=1, buffer_size=100, env=QUIET), env)
    ctrl = PolicyController(model.policy, gait.leg.actuation.bounds, meta={"v_ref_range": list(RANGE)})
    assert ctrl.speed_conditioned and ctrl.v_ref == pytest.approx(1.3)  # the range's middle
    s = np.array(schedule.fixed_point(1.2))[None, :]
    ctrl.set_v_ref(1.2)
    np.testing.assert_array_equal(
        ctrl.actions(s), ctrl.bounds.from_unit(ctrl(np.append(s, 1.2)[None, :]).astype(float))
    )
    assert not np.array_equal(ctrl.actions(s), (ctrl.set_v_ref(1.6), ctrl.actions(s))[1])


def test_a_speed_conditioned_run_is_reproducible_and_records_its_range(gait, tmp_path):
    a = train_phases(tiny_speed_config(), gait=gait, out_dir=tmp_path / "a")
    b = train_phases(tiny_speed_config(), gait=gait)
    for p, q in zip(a.model.policy.parameters(), b.model.policy.parameters(), strict=True):
        assert th.equal(p, q)
    meta = PolicyController.load(tmp_path / "a" / "policy.pt").meta
    assert meta["v_ref_range"] == list(RANGE) and meta["v_ref"] == 1.5
    last = a.phases[-1].evaluations[-1]
    assert sorted(float(v) for v in last["speeds"]) == pytest.approx([1.0, 1.3, 1.6])
    assert last["speeds"]["1.3"]["v_ref"] == pytest.approx(1.3)
    final = seed_summary(a, 0, "realisable")["final"]  # a seed study's row: the run at the middle speed
    saved = PolicyController.load(tmp_path / "a" / "policy.pt").meta["evaluation"]["speeds"]["1.3"]
    assert final["mean_velocity"] == saved["mean_velocity"] is not None and final["effort"] == saved["effort"]


def test_a_range_the_family_does_not_cover_is_refused_before_anything_is_written(gait, tmp_path):
    cfg = tiny_speed_config(env=EnvConfig(reset_mode="visited", v_ref_range=(0.8, 2.6)))
    with pytest.raises(ValueError, match="outside what the speed family covers"):
        train_phases(cfg, gait=gait, out_dir=tmp_path / "run")
    assert not (tmp_path / "run").exists()
    with pytest.raises(ValueError, match="cannot serve env.v_ref_range"):
        check_inputs(tiny_speed_config(encoder=str(tmp_path / "x.pt")), None, gait)
    with pytest.raises(ValueError, match="no speed family file"):
        check_inputs(tiny_speed_config(speed_family=str(tmp_path / "none.json")), None, gait)


def test_the_speed_scale_is_the_unit_of_the_speed_error_in_r_v(gait, schedule):
    cfg = dataclasses.replace(QUIET, phase=3, speed_scale=0.25)
    env = SebicEnv(cfg, gait=gait, schedule=schedule)
    _, info = env.reset(seed=0, options={"v_ref": 1.2})
    s = info["impact_state"]
    action = np.clip(env.bounds.to_unit(schedule.action(s, 1.6)), -1, 1).astype(np.float32)  # walks off 1.2
    for _ in range(5):  # past the first metre, where R_v is exp(-e^2)
        _, _, _, _, info = env.step(action)
    v = info["mean_velocity"]
    assert info["distance"] > 1.0 and abs(v - 1.2) > 0.05
    assert info["R_v"] == pytest.approx(np.exp(-(((v - 1.2) / 0.25) ** 2)), rel=1e-12)
    assert info["R_v"] < np.exp(-((v - 1.2) ** 2))  # sharper than the paper's 1 m/s unit
    with pytest.raises(ValueError, match="speed_scale"):
        EnvConfig(speed_scale=0.0)


def test_a_resumed_speed_conditioned_run_equals_the_uninterrupted_one(gait, tmp_path):
    env = EnvConfig(reset_mode="visited", v_ref_range=RANGE, max_strides=5)  # many episodes, many speeds
    cfg = tiny_speed_config(env=env)
    whole = train_phases(cfg, gait=gait, out_dir=tmp_path / "whole")
    assert all(len(p.episodes) >= 4 for p in whole.phases)
    train_phases(cfg, phases=(1,), gait=gait, out_dir=tmp_path / "resumed")  # "interrupted" after phase 1
    resumed = train_phases(cfg, gait=gait, out_dir=tmp_path / "resumed")
    assert [p.phase for p in resumed.phases] == [1, 2, 3]
    for a, b in zip(whole.phases, resumed.phases, strict=True):
        assert a.episodes == b.episodes  # the episodes' drawn speeds and their rewards alike
    for p, q in zip(whole.model.policy.parameters(), resumed.model.policy.parameters(), strict=True):
        assert th.equal(p, q)
