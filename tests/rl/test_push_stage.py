"""The optional push stage: the push distribution, the recovery term R_r, the paper's phases left
unchanged, and phase 4 of training (it trains, it resumes exactly)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import torch as th

from sebic.control.controllers import Feedback, OpenLoop
from sebic.control.rewards import PHASES, PUSH_WEIGHTS, RECOVERY_SCALE, TERMS, recovery_term, reward_terms
from sebic.model import STATE_SCALE, HipDisturbance, SquarePulse, Status
from sebic.optim import load_baseline
from sebic.rl.config import PhaseConfig, PushStage, TrainingConfig
from sebic.rl.env import EnvConfig, SebicEnv
from sebic.rl.policy import PolicyController
from sebic.rl.push_stage import CYCLE_TOLERANCE, own_cycle
from sebic.rl.pushes import CONSTANT_WIDTH, EVALUATION_PUSHES, PushDistribution, describe
from sebic.rl.replay import weighted_rewards
from sebic.rl.training import train_phases
from sebic.rl.vec_env import SebicVecEnv
from tests.rl.conftest import tiny_config

BW = 100.0


@pytest.fixture(scope="module")
def gait():
    return load_baseline()


# ---- the push distribution ----------------------------------------------------------------------


def test_sampled_pushes_follow_the_distribution():
    dist = PushDistribution()
    draws = [describe(dist.sample(np.random.default_rng(k), BW), BW) for k in range(4000)]
    pushed = [d for d in draws if d["kind"] != "none"]
    constant = [d for d in pushed if d["kind"] == "constant"]
    pulses = [d for d in pushed if d["kind"] == "pulse"]
    # binomial shares within 4 standard deviations
    assert abs(len(pushed) / 4000 - dist.probability) < 4 * math.sqrt(0.8 * 0.2 / 4000)
    assert abs(len(constant) / len(pushed) - dist.constant_share) < 4 * math.sqrt(0.3 * 0.7 / len(pushed))
    forward = sum(d["amplitude_bw"] > 0 for d in pushed) / len(pushed)
    assert abs(forward - 0.5) < 4 * math.sqrt(0.25 / len(pushed))
    for d in pulses:
        assert dist.pulse_amplitude[0] <= abs(d["amplitude_bw"]) <= dist.pulse_amplitude[1]
        assert dist.pulse_width[0] <= d["width"] <= dist.pulse_width[1]
    for d in constant:
        assert dist.constant_amplitude[0] <= abs(d["amplitude_bw"]) <= dist.constant_amplitude[1]
        assert d["width"] == math.inf
    assert all(dist.onset[0] <= d["onset"] <= dist.onset[1] for d in pushed)
    # the Table 3 cases lie inside the default ranges
    for fraction, width in EVALUATION_PUSHES:
        lo, hi = dist.constant_amplitude if width is None else dist.pulse_amplitude
        assert lo <= fraction <= hi
        assert width is None or dist.pulse_width[0] <= width <= dist.pulse_width[1]
    # seeded: the same generator state gives the same push
    a, b = (PushDistribution().sample(np.random.default_rng(5), BW) for _ in range(2))
    assert a == b


def test_a_sampled_push_is_a_hip_disturbance_in_newtons():
    dist = PushDistribution(probability=1.0, constant_share=1.0, constant_amplitude=(0.14, 0.14), onset=(2.0, 2.0))
    push = dist.sample(np.random.default_rng(0), BW)
    assert push is not None and len(push.pulses) == 1
    p = push.pulses[0]
    assert abs(p.amplitude) == pytest.approx(14.0) and p.width == CONSTANT_WIDTH and p.onset == 2.0
    assert PushDistribution(probability=0.0).sample(np.random.default_rng(0), BW) is None


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("probability", 1.5),
        ("probability", -0.1),
        ("constant_share", 2.0),
        ("pulse_amplitude", (-0.1, 1.0)),
        ("constant_amplitude", (0.2, 0.1)),
        ("pulse_width", (-0.1, 0.2)),
        ("pulse_width", (0.0, 0.2)),
        ("onset", (-1.0, 2.0)),
        ("onset", (1.0,)),
    ],
)
def test_a_bad_distribution_names_its_field(field, value):
    with pytest.raises(ValueError, match=f"PushDistribution.{field}"):
        PushDistribution(**{field: value})


# ---- the recovery term ----------------------------------------------------------------------------


def test_recovery_term_is_one_at_the_fixed_point_and_falls_with_distance():
    s_star = np.array([-1.2, 0.6, -3.0, 2.0, 1.5, -0.8])
    assert recovery_term(s_star, s_star) == 1.0
    values = [recovery_term(s_star + d * STATE_SCALE * np.eye(6)[4], s_star) for d in (0.5, 1.0, 2.0, 4.0)]
    assert all(a > b for a, b in zip(values, values[1:], strict=False))
    assert values[2] == pytest.approx(math.exp(-((2.0 / RECOVERY_SCALE) ** 2)), rel=1e-12)
    # the distance is the largest scaled deviation (max norm)
    mixed = s_star + STATE_SCALE * np.array([0.5, 0.0, -2.0, 0.0, 0.0, 1.0])
    assert recovery_term(mixed, s_star) == pytest.approx(values[2], rel=1e-12)
    assert recovery_term(np.full(6, np.nan), s_star) == 0.0


def test_the_env_scores_r_r_against_its_gait_and_zero_on_a_fall(gait):
    env = SebicEnv(EnvConfig(reset_noise=(0.0,) * 6), gait=gait)
    env.reset(seed=0)
    info = env.step(env.baseline_action)[4]
    assert info["R_r"] == pytest.approx(1.0, abs=1e-6)  # the fixed point maps to itself
    assert info["R_r"] == recovery_term(info["impact_state"], gait.impact_state)
    env.reset(seed=0)
    soft = env.step(-np.ones(6, dtype=np.float32))[4]  # ok, but the hip sinks into its surface
    assert soft["ok"] and 0.0 < soft["R_r"] < 1e-100
    broken = dataclasses.replace(env.leg.stride(gait.impact_state, gait.theta), status=Status.DIVERGED)
    assert reward_terms(broken, 0.0, 1.5, gait.impact_state)["R_r"] == 0.0  # a failed stride earns none


# ---- the paper's phases are unchanged -------------------------------------------------------------

#: Rewards (float.hex) of a seeded paper-profile env under fixed actions, computed by the code
#: before R_r existed (/tmp/push_ref.py on main): phases 1-3 must keep them bit for bit.
MAIN_REWARDS = {
    1: ["0x1.8000000000000p+1"] * 6,
    2: [
        "0x1.09f9c773e9a34p+1",
        "0x1.89984329b264cp+1",
        "0x1.82e854339fde9p+1",
        "0x1.77e2ef525c11fp+1",
        "0x1.6d99a9214529ap+1",
        "0x1.698411c516b71p+1",
    ],
    3: [
        "0x1.09c354dd9da3cp+1",
        "0x1.84a8331519d0ep+2",
        "0x1.7844ead8e8084p+2",
        "0x1.633e52b237be6p+2",
        "0x1.50f0ce8e83037p+2",
        "0x1.482b8231d73c8p+2",
    ],
}


@pytest.mark.parametrize("phase", [1, 2, 3])
def test_phase_rewards_are_those_before_the_recovery_term(phase):
    env = SebicEnv(EnvConfig(phase=phase, reset_mode="baseline"))
    env.reset(seed=7)
    rng = np.random.default_rng(11)
    rewards, terms = [], []
    for _ in range(6):
        a = np.clip(env.baseline_action + 0.05 * rng.standard_normal(6), -1, 1).astype(np.float32)
        _, r, _, _, info = env.step(a)
        rewards.append(float(r).hex())
        terms.append([info[t] for t in TERMS])
    assert rewards == MAIN_REWARDS[phase]
    terms = np.array(terms)
    assert np.all(terms[:, 4] > 0.0)  # R_r is scored, with weight 0
    # the replay buffer's re-weighting gives the same bits, for these weights and the push stage's
    np.testing.assert_array_equal(weighted_rewards(terms, phase), [float.fromhex(h) for h in rewards])
    push = weighted_rewards(terms, PUSH_WEIGHTS)
    np.testing.assert_array_equal(push, weighted_rewards(terms, 3) + 2.0 * terms[:, 4])


# ---- the env's pushes -----------------------------------------------------------------------------

EARLY = PushDistribution(probability=1.0, constant_share=0.5, onset=(0.0, 0.1))


def test_each_reset_draws_a_seeded_push_that_acts_on_the_episode(gait):
    env = SebicEnv(EnvConfig(pushes=EARLY, reset_noise=(0.0,) * 6), gait=gait)
    _, info = env.reset(seed=3)
    push = env.disturbance
    assert push is not None and info["push"]["kind"] in ("pulse", "constant")
    assert env.reset(seed=3)[1]["push"] == info["push"] and env.disturbance == push
    pushed = env.step(env.baseline_action)[4]
    plain = SebicEnv(EnvConfig(reset_noise=(0.0,) * 6), gait=gait)
    plain.reset(seed=3)
    assert plain.disturbance is None
    assert plain.step(plain.baseline_action)[4]["R_r"] > pushed["R_r"]
    # get_state / set_state carry the episode's push and the generator: the next draws repeat
    state = env.get_state()
    first = [env.reset()[1]["push"] for _ in range(3)]
    env.set_state(state)
    assert [env.reset()[1]["push"] for _ in range(3)] == first


def test_a_pushed_episode_keeps_the_friction_limit_unless_freed(gait):
    free_pushes = dataclasses.replace(EARLY, limit_friction=False)
    env = SebicEnv(EnvConfig(pushes=free_pushes, max_friction=0.8, friction="ground"), gait=gait)
    env.reset(seed=0)
    assert env.friction_limit == math.inf
    copy = SebicEnv(EnvConfig(max_friction=0.8, friction="ground"), gait=gait)
    copy.set_state(env.get_state())
    assert copy.friction_limit == math.inf
    env.set_pushes(EARLY)  # the default: pushed episodes are limited too
    env.reset(seed=0)
    assert env.friction_limit == 0.8
    env.set_pushes(dataclasses.replace(free_pushes, probability=0.0))
    env.reset(seed=0)
    assert env.friction_limit == 0.8  # an unpushed episode keeps the limit
    # a stride over the limit ends the episode unless it is a freed pushed one
    env.set_pushes(None)
    env.reset(seed=0, options={"impact_state": gait.impact_state})
    slip = env.step(np.ones(6, dtype=np.float32))[4]
    assert slip["ground_friction"] > 0.8 and slip["termination"] == "friction"
    env.set_pushes(free_pushes)
    env.reset(seed=0, options={"impact_state": gait.impact_state})
    free = env.step(np.ones(6, dtype=np.float32))[4]
    assert free["ground_friction"] > 0.8 and free["termination"] != "friction"
    with pytest.raises(ValueError, match="limit_friction"):
        PushDistribution(limit_friction=1)


def test_the_batched_env_gives_each_sub_env_its_own_push(gait):
    vec = SebicVecEnv(3, EnvConfig(pushes=EARLY), seed=10, gait=gait)
    singles = [SebicEnv(EnvConfig(pushes=EARLY), gait=gait) for _ in range(3)]
    vec.reset()
    for i, env in enumerate(singles):
        env.reset(seed=10 + i)
        assert env.disturbance == vec.envs[i].disturbance
    assert len({e.disturbance for e in vec.envs}) == 3
    actions = np.stack([env.baseline_action for env in singles])
    _, rewards, _, infos = vec.step(actions)
    for i, env in enumerate(singles):
        _, r, _, _, info = env.step(actions[i])
        assert np.float32(r) == rewards[i] and info["R_r"] == infos[i]["R_r"]


def test_batched_strides_take_one_disturbance_per_row(gait):
    leg = gait.leg
    s = np.repeat(gait.impact_state[None], 3, axis=0)
    th_ = np.repeat(gait.theta[None], 3, axis=0)
    pushes = [None, HipDisturbance(pulses=(SquarePulse(50.0, 0.1, 0.05),)), HipDisturbance(constant=-10.0)]
    batched = leg.strides(s, th_, disturbance=pushes)
    for row, push in zip(batched, pushes, strict=True):
        alone = leg.stride(gait.impact_state, gait.theta, disturbance=push)
        np.testing.assert_array_equal(row.impact_state, alone.impact_state)
    assert not np.array_equal(batched[0].impact_state, batched[1].impact_state)
    with pytest.raises(ValueError, match="disturbance has 2 entries"):
        leg.strides(s, th_, disturbance=pushes[:2])


# ---- phase 4 of training --------------------------------------------------------------------------


def _push_config() -> TrainingConfig:
    stage = PushStage(pushes=EARLY, stopping=PhaseConfig(max_strides=40, tolerance=-math.inf))
    return dataclasses.replace(tiny_config(caps=(60, 30, 30)), push=stage, eval_every=40, eval_strides=8)


def _params(model) -> list[th.Tensor]:
    return [p.detach().clone() for p in model.policy.parameters()]


def test_the_push_stage_trains_and_extends_a_finished_run_exactly(tmp_path):
    cfg = _push_config()
    assert cfg.stages == (1, 2, 3, 4)
    # a run without the push stage, then extended by it, equals one trained with it from the start
    first = train_phases(dataclasses.replace(cfg, push=None), out_dir=tmp_path / "resumed")
    after3 = _params(first.model)
    resumed = train_phases(cfg, out_dir=tmp_path / "resumed")
    whole = train_phases(cfg, out_dir=tmp_path / "whole")
    assert [p.phase for p in whole.phases] == [1, 2, 3, 4]
    push = whole.phases[-1]
    assert push.weights == cfg.push.weights and push.strides >= 40
    assert all("pushes" in e and len(e["pushes"]) == 6 for e in push.evaluations)
    # the stage starts from phase 3's best policy: its first evaluation is that policy's
    phase3 = whole.phases[2]
    best3 = max(phase3.evaluations, key=lambda e: e["mean_return"] * e["strides"])
    for key in ("mean_velocity", "effort", "strides", "termination"):
        assert push.evaluations[0][key] == best3[key]
    # ... and R_r aims at that policy's own cycle (or the gait's s* when it has none), recorded
    assert push.recovery is not None and push.recovery["start"] == "phase 3's best policy"
    assert push.recovery["source"] in ("own cycle", "gait") and len(push.recovery["target"]) == 6
    assert resumed.phases[-1].recovery == push.recovery
    # the stage's TD3+BC pull is towards that phase-3 policy, frozen
    best = PolicyController.load(tmp_path / "whole" / "phase3" / "best_policy.pt")
    obs = th.as_tensor(
        np.random.default_rng(0).normal(size=(16, 6)) * STATE_SCALE + whole.model.env.envs[0].gait.impact_state,
        dtype=th.float32,
    )
    with th.no_grad():
        assert th.equal(whole.model.bc_reference(obs), best.policy.actor(obs))
    assert not any(p.requires_grad for p in whole.model.bc_reference.parameters())
    # the stage changes the policy
    assert any(not th.equal(a, b) for a, b in zip(after3, _params(whole.model), strict=True))
    # a resumed run equals the uninterrupted one
    for a, b in zip(whole.phases, resumed.phases, strict=True):
        assert a.episodes == b.episodes
        assert [e["push_score"] if a.phase == 4 else e["mean_return"] for e in a.evaluations] == [
            e["push_score"] if b.phase == 4 else e["mean_return"] for e in b.evaluations
        ]
    for a, b in zip(_params(whole.model), _params(resumed.model), strict=True):
        assert th.equal(a, b)
    n = whole.model.replay_buffer.n_stored
    np.testing.assert_array_equal(whole.model.replay_buffer.terms[:n], resumed.model.replay_buffer.terms[:n])
    # the outputs record the stage
    assert (tmp_path / "whole" / "phase4" / "stage.json").is_file()
    summary = json.loads((tmp_path / "whole" / "training.json").read_text())
    assert TrainingConfig.from_dict(summary["config"]) == cfg and summary["phases"][-1]["phase"] == 4
    meta = json.loads((tmp_path / "whole" / "policy.json").read_text())
    assert meta["phase"] == 4 and meta["training"]["phases"] == [1, 2, 3, 4]


def test_the_recovery_target_is_the_controllers_own_cycle(gait):
    lqr = own_cycle(Feedback(gait.controller()), gait, 1.5)  # the baseline's feedback walks the baseline's cycle
    assert lqr["source"] == "own cycle" and lqr["closure"] <= CYCLE_TOLERANCE
    assert lqr["distance_to_gait"] < 1e-4
    weakest = OpenLoop(gait.leg.actuation.bounds.from_unit(-np.ones(6)))  # hops on no cycle
    wander = own_cycle(weakest, gait, 1.5)
    assert wander["source"] == "gait" and wander["closure"] > CYCLE_TOLERANCE and "no period-1" in wander["reason"]
    np.testing.assert_array_equal(wander["target"], gait.impact_state)


def test_the_env_scores_r_r_against_its_recovery_target(gait):
    env = SebicEnv(EnvConfig(reset_noise=(0.0,) * 6), gait=gait)
    shifted = gait.impact_state + STATE_SCALE * np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    env.set_recovery_target(shifted)
    env.reset(seed=0)
    info = env.step(env.baseline_action)[4]
    assert info["R_r"] == pytest.approx(math.exp(-((1.0 / RECOVERY_SCALE) ** 2)), rel=1e-6)
    restored = SebicEnv(EnvConfig(reset_noise=(0.0,) * 6), gait=gait)
    restored.set_state(env.get_state())
    np.testing.assert_array_equal(restored.recovery_target, shifted)
    env.set_recovery_target(None)
    np.testing.assert_array_equal(env.recovery_target, gait.impact_state)
    with pytest.raises(ValueError, match="recovery_target"):
        env.set_recovery_target(np.zeros(5))


def test_the_push_stage_is_off_by_default_and_phase_4_needs_it():
    assert TrainingConfig().push is None and TrainingConfig().stages == (1, 2, 3)
    assert TrainingConfig.from_dict(TrainingConfig(push=PushStage()).to_dict()) == TrainingConfig(push=PushStage())
    assert PushStage().weights.as_array().tolist() == [*PHASES[3], 2.0]
    with pytest.raises(ValueError, match="TrainingConfig.push"):
        train_phases(tiny_config(), phases=(1, 2, 3, 4))
    with pytest.raises(ValueError, match="TrainingConfig.push"):
        TrainingConfig(push=PushDistribution())
    with pytest.raises(ValueError, match="PushStage.anchor"):
        PushStage(anchor="critic")
