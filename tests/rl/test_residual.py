"""Residual actions: the agent corrects the gain schedule (sebic.rl.residual)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch as th

from sebic.optim.gain_schedule import GainSchedule
from sebic.rl.config import TrainingConfig
from sebic.rl.env import EnvConfig, SebicEnv
from sebic.rl.policy import PolicyController
from sebic.rl.residual import ResidualAction, ZeroResidual
from sebic.rl.training import make_model, train_phases
from sebic.rl.vec_env import SebicVecEnv
from sebic.rl.warm_start import WarmStartConfig, collect_demonstrations
from tests.rl.conftest import SPEED_RANGE as RANGE
from tests.rl.conftest import tiny_speed_config

QUIET = EnvConfig(reset_noise=(0.0,) * 6, v_ref_range=RANGE, residual=0.25)


def _states(schedule: GainSchedule, v: float, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return schedule.fixed_point(v) + rng.standard_normal((n, 6)) * [0.1, 0.1, 1, 1, 0.3, 0.3]


def test_a_zero_residual_is_the_schedule_and_relative_inverts_compose(schedule):
    res = ResidualAction(schedule, 0.25)
    s = _states(schedule, 1.2, 200)
    bounds = res.bounds
    base = np.clip(bounds.to_unit(schedule.action(s, 1.2)), -1, 1)
    np.testing.assert_array_equal(res.compose(s, 1.2, np.zeros((200, 6))), base)
    a = np.random.default_rng(1).uniform(-1, 1, (200, 6))
    u = res.compose(s, 1.2, a)
    np.testing.assert_allclose(u, np.clip(base + 0.25 * a, -1, 1), rtol=0, atol=0)
    inside = np.abs(base + 0.25 * a) < 1  # where compose did not clip, relative gives the action back
    assert inside.mean() > 0.5
    np.testing.assert_allclose(res.relative(s, 1.2, u)[inside], a[inside], atol=1e-12)
    assert np.max(np.abs(u - base)) <= 0.25 + 1e-12  # never further than the scale from the schedule


def test_the_env_steps_the_schedules_action_plus_the_scaled_correction(gait, schedule):
    env = SebicEnv(dataclasses.replace(QUIET, phase=3), gait=gait, schedule=schedule)
    plain = SebicEnv(dataclasses.replace(QUIET, phase=3, residual=0.0), gait=gait, schedule=schedule)
    _, info = env.reset(seed=0, options={"v_ref": 1.2})
    plain.reset(seed=0, options={"v_ref": 1.2})
    a = np.array([0.4, 0.2, -0.4, 0.1, -0.3, 0.2], dtype=np.float32)  # inward from the box edges
    s = info["impact_state"]
    unit = np.clip(env.bounds.to_unit(schedule.action(s, 1.2)), -1, 1) + 0.25 * a.astype(float)
    assert np.all(np.abs(unit) < 1)
    np.testing.assert_allclose(env.policy_action(unit), a, atol=1e-6)  # the correction that makes it
    obs, r, _, _, got = env.step(a)
    obs_p, r_p, _, _, want = plain.step(np.clip(unit, -1, 1))
    np.testing.assert_array_equal(got["theta"], want["theta"])
    np.testing.assert_array_equal(obs, obs_p)
    assert r == r_p


def test_without_a_speed_range_the_base_is_the_gaits_stride_feedback(gait):
    env = SebicEnv(EnvConfig(reset_noise=(0.0,) * 6, residual=0.5), gait=gait)
    _, info = env.reset(seed=0)
    s = info["impact_state"] + np.array([0.02, 0.0, 0.3, 0.0, 0.05, 0.0])
    _, info = env.reset(seed=0, options={"impact_state": s})
    _, _, _, _, got = env.step(np.zeros(6, dtype=np.float32))
    np.testing.assert_allclose(got["theta"], gait.controller().action(s), rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("value", [-0.1, 2.5, float("nan"), "0.2"])
def test_bad_residual_scales_are_refused(value):
    with pytest.raises(ValueError, match="residual"):
        EnvConfig(residual=value)


def test_demonstrations_of_the_schedule_are_zero_corrections(gait, schedule):
    short = dataclasses.replace(QUIET, max_strides=4)
    env = SebicVecEnv(2, short, seed=0, gait=gait, schedule=schedule)
    model = make_model(TrainingConfig(n_envs=2, buffer_size=500, env=short), env)
    demos = collect_demonstrations(model, env, schedule, WarmStartConfig(demo_strides=20, demo_noise=(0.0,)))
    np.testing.assert_allclose(demos.targets, 0.0, atol=1e-6)


def test_the_anchor_of_a_warm_started_residual_run_is_zero(gait, schedule):
    env = SebicVecEnv(1, QUIET, seed=0, gait=gait, schedule=schedule)
    model = make_model(TrainingConfig(n_envs=1, buffer_size=100, env=QUIET), env)
    assert isinstance(model.bc_reference, ZeroResidual)
    out = model.bc_reference(th.ones(5, 7))
    assert out.shape == (5, 6) and th.count_nonzero(out) == 0


def test_a_saved_residual_policy_acts_the_same_after_loading(gait, schedule, tmp_path):
    env = SebicVecEnv(1, QUIET, seed=0, gait=gait, schedule=schedule)
    model = make_model(TrainingConfig(n_envs=1, buffer_size=100, env=QUIET), env)
    res = env.envs[0].residual
    ctrl = PolicyController(model.policy, gait.leg.actuation.bounds, meta={"v_ref_range": list(RANGE)}, residual=res)
    s = _states(schedule, 1.4, 50, seed=3)
    ctrl.set_v_ref(1.4)
    net = ctrl(np.column_stack([s, np.full(50, 1.4)]).astype(np.float32)).astype(float)
    np.testing.assert_array_equal(ctrl.actions(s), ctrl.bounds.from_unit(res.compose(s, 1.4, net)))
    path = ctrl.save(tmp_path / "p.pt")
    again = PolicyController.load(path)
    again.set_v_ref(1.4)
    assert again.residual is not None and again.residual.scale == 0.25
    np.testing.assert_array_equal(again.actions(s), ctrl.actions(s))
    meta = json.loads(path.with_suffix(".json").read_text())
    meta["residual"]["schedule"].pop("K")
    path.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="'residual'.*K"):
        PolicyController.load(path)


def test_a_residual_run_records_its_base_and_reproduces(gait, schedule, tmp_path):
    env = EnvConfig(reset_mode="visited", v_ref_range=RANGE, max_friction=1.0, friction="ground", residual=0.25)
    cfg = tiny_speed_config(env=env)
    a = train_phases(cfg, gait=gait, out_dir=tmp_path / "a")
    b = train_phases(cfg, gait=gait)
    for p, q in zip(a.model.policy.parameters(), b.model.policy.parameters(), strict=True):
        assert th.equal(p, q)
    loaded = PolicyController.load(tmp_path / "a" / "policy.pt")
    assert loaded.residual is not None and loaded.residual.schedule.speeds == schedule.speeds
    s = _states(schedule, 1.3, 20, seed=4)
    np.testing.assert_array_equal(loaded.residual.base(s, 1.3), ResidualAction(schedule, 0.25).base(s, 1.3))
