"""SebicEnv and SebicVecEnv: API checks, determinism, rewards by hand, episode ends, batching."""

import dataclasses
import math
import time
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from sebic.model import HipDisturbance, SquarePulse, Status, StrideResult
from sebic.optim import load_baseline
from sebic.rl import PHASES, EnvConfig, RewardWeights, SebicEnv, SebicVecEnv, reward_terms, total
from tests.synthetic import synthetic_stride

QUIET = EnvConfig(reset_noise=(0.0,) * 6)  # starts exactly at the baseline fixed point
NO_PUSH = np.array([0.0, -1.0, 0.0, 0.0, 0.0, 0.0], dtype=np.float32)  # A_x = A_y = 0: the stance never ends
SOFT = -np.ones(6, dtype=np.float32)  # an ok stride whose hip sinks into the virtual surface (about 5.7 N s)
PUSH = HipDisturbance(pulses=(SquarePulse(amplitude=30.0, width=0.3, onset=0.5),))  # in the 2nd baseline stride


@pytest.fixture(scope="module")
def gait():
    return load_baseline()


def make(gait, config: EnvConfig = QUIET) -> SebicEnv:
    return SebicEnv(config, gait=gait)


def stride(**changes: object) -> StrideResult:
    """A synthetic ok stride (:func:`tests.synthetic.synthetic_stride`)."""
    return synthetic_stride(**changes)


def near_baseline(env: SebicEnv, rng: np.random.Generator, scale: float = 0.3) -> np.ndarray:
    return (env.baseline_action + scale * rng.standard_normal(6)).astype(np.float32)


# ---- API checkers -------------------------------------------------------------------------------


def test_gymnasium_check_env_passes_without_warnings(gait):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gym_check_env(SebicEnv(gait=gait))
    # The only expected warning: no registered spec, so alternative render modes are not tried.
    messages = [str(w.message) for w in caught if "not having a spec" not in str(w.message)]
    assert messages == []


def test_sb3_check_env_passes_without_warnings(gait):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_check_env(SebicEnv(gait=gait), warn=True)
    assert [str(w.message) for w in caught] == []


def test_spaces(gait):
    env = make(gait)
    assert env.observation_space.shape == (6,) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (6,) and env.action_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.low, -1.0)
    np.testing.assert_array_equal(env.action_space.high, 1.0)
    obs, info = env.reset(seed=0)
    assert obs in env.observation_space and info["reset_source"] == "baseline"
    np.testing.assert_array_equal(info["impact_state"], gait.impact_state)


# ---- determinism ----------------------------------------------------------------------------------


def run_episodes(env: SebicEnv, seed: int, n_steps: int) -> tuple[list[np.ndarray], list[float]]:
    rng = np.random.default_rng(99)
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for _ in range(n_steps):
        obs, reward, terminated, truncated, _ = env.step(near_baseline(env, rng))
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            obs, _ = env.reset()  # unseeded: continues the seeded RNG
            observations.append(obs)
    return observations, rewards


def test_same_seed_gives_the_same_episodes(gait):
    config = EnvConfig(max_strides=5)
    a = run_episodes(make(gait, config), seed=7, n_steps=14)
    b = run_episodes(make(gait, config), seed=7, n_steps=14)
    assert len(a[0]) == len(b[0]) > 15  # at least one reset in between
    for oa, ob in zip(a[0], b[0], strict=True):
        np.testing.assert_array_equal(oa, ob)
    assert a[1] == b[1]


def test_different_seeds_differ(gait):
    env = make(gait, EnvConfig(phase=2))  # phase 1 pays exactly 3 for any good stride
    first, _ = env.reset(seed=0)
    next_0, r0, *_ = env.step(env.baseline_action)
    second, _ = env.reset(seed=1)
    next_1, r1, *_ = env.step(env.baseline_action)
    assert not np.array_equal(first, second)
    assert not np.array_equal(next_0, next_1)
    assert r0 != r1


# ---- rewards ------------------------------------------------------------------------------------


def test_reward_terms_by_hand_on_the_baseline_stride(gait):
    """From the fixed point with the baseline action: R_s = 2, R_f = +1, R_v switches after 1 m."""
    v_ref = 1.0
    env = make(gait, EnvConfig(v_ref=v_ref, weights=RewardWeights(1, 1, 1, 1), reset_noise=(0.0,) * 6))
    env.reset(seed=0)
    x_foot = 0.0
    for k in range(3):
        state = env.impact_state
        _, reward, terminated, truncated, info = env.step(env.baseline_action)
        assert not (terminated or truncated)
        r = gait.leg.stride(state, info["theta"], t0=info["t"] - info["stride_time"])
        assert r.ok and r.int_hip_surface == 0.0 and r.stride_length > 0
        x_foot += r.stride_length
        v = r.mean_velocity
        assert v == pytest.approx(1.5, abs=1e-6)
        e_t = r.int_actuation / abs(r.stride_length)
        assert info["effort"] == e_t == pytest.approx(23.63, abs=0.05)
        assert info["R_s"] == 2.0
        assert info["R_f"] == 1.0
        assert info["R_e"] == pytest.approx(2.0 / (e_t + 1.0), rel=1e-15)
        # The foot is at 0.61 m after the first stride, 1.22 m after the second.
        expected_v = -((v - v_ref) ** 2) if k == 0 else math.exp(-((v - v_ref) ** 2))
        assert info["R_v"] == pytest.approx(expected_v, rel=1e-15)
        assert info["distance"] == pytest.approx(x_foot, rel=1e-15)
        assert reward == pytest.approx(info["R_s"] + info["R_f"] + info["R_v"] + info["R_e"], rel=1e-15)
    # At the reference speed, R_v is (minus) zero before 1 m and one after it.
    env = make(gait, EnvConfig(v_ref=1.5, reset_noise=(0.0,) * 6))
    env.reset(seed=0)
    first = env.step(env.baseline_action)[4]
    second = env.step(env.baseline_action)[4]
    assert -1e-12 <= first["R_v"] <= 0.0
    assert second["R_v"] == pytest.approx(1.0, abs=1e-12)


def test_reward_terms_edge_cases():
    expected = {"R_s": 2.0, "R_f": 1.0, "R_v": -0.09, "R_e": 2 / 21, "R_r": 0.0}  # no fixed point: R_r = 0
    assert reward_terms(stride(), 0.0, 1.5) == pytest.approx(expected)
    # The switch uses the foot's x at the stride's end: exactly 1 m is still the penalty branch.
    assert reward_terms(stride(), 0.5, 1.5)["R_v"] == pytest.approx(-0.09)
    assert reward_terms(stride(), 0.5 + 1e-9, 1.5)["R_v"] == pytest.approx(math.exp(-0.09))
    assert reward_terms(stride(stride_length=-0.5), 1.4, 1.5)["R_v"] == pytest.approx(-0.09)  # back to 0.9 m
    assert reward_terms(stride(stride_length=-0.2), 0.0, 1.5)["R_f"] == -1.0
    assert reward_terms(stride(int_hip_surface=3.0), 0.0, 1.5)["R_s"] == 0.5
    still = reward_terms(stride(stride_length=0.0), 0.0, 1.5)
    assert still["R_f"] == 0.0 and still["R_e"] == 0.0  # E_t is infinite without motion
    broken = reward_terms(
        stride(status=Status.DIVERGED, int_hip_surface=math.nan, stride_length=math.nan, mean_velocity=math.nan),
        0.0,
        1.5,
    )
    assert broken == {"R_s": 0.0, "R_f": 0.0, "R_v": -2.25, "R_e": 0.0, "R_r": 0.0}


def test_phase_weights_reproduce_the_totals(gait):
    assert {p: RewardWeights.phase(p) for p in (1, 2, 3)} == {
        1: RewardWeights(1, 1, 0, 0),
        2: RewardWeights(1, 0, 1, 1),
        3: RewardWeights(1, 0, 4, 1),
    }
    assert PHASES == {1: (1, 1, 0, 0), 2: (1, 0, 1, 1), 3: (1, 0, 4, 1)}
    formulas = {
        1: lambda t: t["R_s"] + t["R_f"],
        2: lambda t: t["R_s"] + t["R_v"] + t["R_e"],
        3: lambda t: t["R_s"] + 4 * t["R_v"] + t["R_e"],
    }
    rewards = {}
    for phase in (1, 2, 3):
        env = make(gait, EnvConfig(phase=phase))
        env.reset(seed=3)
        _, reward, *_, info = env.step(env.baseline_action)
        assert reward == total(info, phase)  # exact: a dot product of the stored terms
        assert reward == pytest.approx(formulas[phase](info), rel=1e-14)
        rewards[phase] = (reward, info)
    terms = rewards[1][1]
    for phase in (2, 3):  # re-weighting the phase-1 terms gives the other phases' rewards exactly
        assert total(terms, phase) == rewards[phase][0]
    # set_weights switches the phase in place.
    env = make(gait, EnvConfig(phase=1))
    env.set_weights(3)
    env.reset(seed=3)
    assert env.step(env.baseline_action)[1] == rewards[3][0]
    env.set_weights((0, 0, 0, 1))
    env.reset(seed=3)
    assert env.step(env.baseline_action)[1] == terms["R_e"]


# ---- actions --------------------------------------------------------------------------------------


def test_nan_action_raises_naming_it(gait):
    env = make(gait)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(env.baseline_action)
    env.reset(seed=0)
    bad = env.baseline_action.copy()
    bad[1] = np.nan
    with pytest.raises(ValueError, match=r"action.*A_y"):
        env.step(bad)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(5))
    assert env.step(env.baseline_action)[4]["ok"]  # a rejected action leaves the episode intact


@pytest.mark.parametrize(
    "bad",
    [["0.1"] * 6, np.array(["0.1"] * 6), np.zeros(6, dtype=bool), [0.0] * 5 + [True], np.zeros(6, dtype=complex)],
    ids=["str-list", "str-array", "bool-array", "bool-entry", "complex"],
)
def test_actions_that_are_not_real_numbers_are_refused(gait, bad):
    env = make(gait)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must hold real numbers"):
        env.step(bad)
    assert env.step(env.baseline_action)[4]["ok"]


def test_out_of_range_actions_are_clipped(gait):
    wild = np.array([3.0, 5.0, -2.0, 0.5, -np.inf, 0.1], dtype=np.float32)
    a, b = make(gait, EnvConfig()), make(gait, EnvConfig())
    a.reset(seed=5)
    b.reset(seed=5)
    obs_a, rew_a, term_a, trunc_a, info_a = a.step(wild)
    obs_b, rew_b, term_b, trunc_b, info_b = b.step(np.clip(wild, -1, 1))
    np.testing.assert_array_equal(obs_a, obs_b)
    assert (rew_a, term_a, trunc_a) == (rew_b, term_b, trunc_b)
    np.testing.assert_array_equal(info_a["theta"], info_b["theta"])
    assert info_a["action_clipped"] and not info_b["action_clipped"]
    bounds = gait.leg.actuation.bounds
    theta = info_a["theta"]
    assert (theta[0], theta[1], theta[2], theta[4]) == (bounds.high[0], bounds.high[1], bounds.low[2], bounds.low[4])


# ---- episode ends -----------------------------------------------------------------------------------


def test_terminates_on_a_stride_that_does_not_lift_off(gait):
    env = make(gait)
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(NO_PUSH)
    assert terminated and not truncated
    assert info["status"] == "no_liftoff" and info["termination"] == "status" and not info["ok"]
    assert obs in env.observation_space and np.isfinite(reward)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(env.baseline_action)


def test_failed_survival_reaches_the_reward_of_a_failed_stride(gait):
    """The same failing stride: R_s = 0 by default, its partial 2 / (int f_v dt + 1) under "partial"."""
    infos = {}
    for rule in ("zero", "partial"):
        env = make(gait, EnvConfig(failed_survival=rule, reset_noise=(0.0,) * 6))
        env.reset(seed=0)
        _, reward, terminated, _, infos[rule] = env.step(NO_PUSH)
        assert terminated and reward == pytest.approx(infos[rule]["R_s"] + infos[rule]["R_f"], rel=1e-15)
    zero, partial = infos["zero"], infos["partial"]
    assert zero["int_hip_surface"] == partial["int_hip_surface"] and math.isfinite(partial["int_hip_surface"])
    assert zero["R_s"] == 0.0 and partial["R_s"] == pytest.approx(2 / (partial["int_hip_surface"] + 1))
    assert partial["R_s"] > 0.0
    with pytest.raises(ValueError, match="EnvConfig.failed_survival must be one of"):
        EnvConfig(failed_survival="none")


def test_terminates_when_the_hip_surface_carries_the_leg(gait):
    env = make(gait, EnvConfig(f_v_limit=1.0, reset_noise=(0.0,) * 6))
    env.reset(seed=0)
    _, _, terminated, truncated, info = env.step(SOFT)
    assert info["ok"] and info["int_hip_surface"] > 1.0
    assert terminated and not truncated and info["termination"] == "f_v_limit"
    env = make(gait, EnvConfig(f_v_limit=math.inf, reset_noise=(0.0,) * 6))
    env.reset(seed=0)
    assert not env.step(SOFT)[2]


def test_episode_time_drives_the_disturbance(gait):
    """Strides start at the accumulated episode time, so a push at 0.5 s hits the second stride."""
    env = make(gait, EnvConfig(reset_noise=(0.0,) * 6, disturbance=PUSH))
    env.reset(seed=0)
    first = env.step(env.baseline_action)[4]
    state = env.impact_state
    second = env.step(env.baseline_action)[4]
    assert first["t"] == pytest.approx(0.408, abs=1e-3)
    np.testing.assert_array_equal(first["impact_state"], state)
    pushed = gait.leg.stride(state, second["theta"], t0=first["t"], disturbance=PUSH)
    unpushed = gait.leg.stride(state, second["theta"], t0=0.0, disturbance=PUSH)
    np.testing.assert_array_equal(second["impact_state"], pushed.impact_state)
    assert second["t"] == first["t"] + pushed.stride_time
    assert np.max(np.abs(pushed.impact_state - unpushed.impact_state)) > 1e-3


def test_truncates_after_max_strides(gait):
    env = make(gait, EnvConfig(max_strides=3, reset_noise=(0.0,) * 6))
    env.reset(seed=0)
    ends = [env.step(env.baseline_action)[2:4] for _ in range(3)]
    assert ends == [(False, False), (False, False), (False, True)]
    env.reset()
    assert env.step(env.baseline_action)[4]["stride"] == 1


# ---- resets ---------------------------------------------------------------------------------------------


def test_visited_reset_draws_from_visited_states(gait):
    env = make(gait, EnvConfig(reset_mode="visited", visited_capacity=4, max_strides=6))
    _, info = env.reset(seed=0)
    assert info["reset_source"] == "baseline"  # nothing visited yet
    reached = []
    for _ in range(6):
        info = env.step(env.baseline_action)[4]
        reached.append(info["impact_state"])
    stored = env.visited_states
    np.testing.assert_array_equal(stored, np.array(reached[-4:]))  # bounded: the last four, oldest first
    drawn = set()
    for _ in range(20):
        obs, info = env.reset()
        assert info["reset_source"] == "visited"
        k = [i for i, s in enumerate(stored) if np.array_equal(s, info["impact_state"])]
        assert len(k) == 1
        np.testing.assert_array_equal(obs, stored[k[0]].astype(np.float32))
        drawn.add(k[0])
    assert len(drawn) > 1
    env.step(NO_PUSH)  # a failed stride is not stored
    np.testing.assert_array_equal(env.visited_states, stored)
    env.clear_visited()
    assert env.reset()[1]["reset_source"] == "baseline"


def test_reset_from_a_given_state(gait):
    env = make(gait)
    s = gait.impact_state + 0.01
    obs, info = env.reset(seed=0, options={"impact_state": s})
    assert info["reset_source"] == "options"
    np.testing.assert_array_equal(env.impact_state, s)
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"state": s})


def test_config_validation():
    for bad in (
        dict(v_ref=0.0),
        dict(phase=4),
        dict(max_strides=0),
        dict(reset_mode="random"),
        dict(reset_noise=(0.1,) * 5),
        dict(reset_noise=(-0.1,) + (0.0,) * 5),
        dict(f_v_limit=0.0),
        dict(observation="pixels"),
        dict(weights=(1, 0, -1, 0)),
        dict(visited_capacity=0),
    ):
        with pytest.raises(ValueError):
            EnvConfig(**bad)
    assert EnvConfig(weights=(1, 2, 3, 4)).reward_weights == RewardWeights(1, 2, 3, 4)
    assert EnvConfig(phase=2).reward_weights == RewardWeights.phase(2)


# ---- the vectorised env -----------------------------------------------------------------------------


def test_vec_env_equals_single_envs_step_by_step(gait):
    n, seed = 4, 11
    config = EnvConfig(max_strides=4, reset_mode="visited", disturbance=PUSH)
    vec = SebicVecEnv(n, config, seed=seed, gait=gait)
    singles = [make(gait, config) for _ in range(n)]
    obs = vec.reset()
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(obs[i], env.reset(seed=seed + i)[0])
    rng = np.random.default_rng(0)
    n_done = n_terminated = 0
    for _ in range(14):
        actions = np.stack([near_baseline(env, rng, 0.4) for env in singles])
        obs, rewards, dones, infos = vec.step(actions)
        for i, env in enumerate(singles):
            o, r, terminated, truncated, info = env.step(actions[i])
            assert dones[i] == (terminated or truncated)
            assert rewards[i] == np.float32(r)
            assert infos[i]["TimeLimit.truncated"] == (truncated and not terminated)
            for key in ("R_s", "R_f", "R_v", "R_e", "status", "t", "distance", "stride"):
                assert infos[i][key] == info[key]
            np.testing.assert_array_equal(infos[i]["impact_state"], info["impact_state"])
            if dones[i]:
                np.testing.assert_array_equal(infos[i]["terminal_observation"], o)
                o = env.reset()[0]
                n_done += 1
                n_terminated += terminated
            np.testing.assert_array_equal(obs[i], o)
    assert n_done > n_terminated > 0  # both auto-reset paths ran
    vec.set_weights(2)
    assert vec.get_attr("weights") == [RewardWeights.phase(2)] * n
    assert vec.env_method("set_weights", 3, indices=[0]) == [None]
    assert vec.get_attr("weights", indices=0) == [RewardWeights.phase(3)]


def test_vec_env_speed(gait):
    n, steps = 8, 12
    env = make(gait, EnvConfig())
    env.reset(seed=0)
    action = env.baseline_action
    start = time.perf_counter()
    for _ in range(n * steps):
        if any(env.step(action)[2:4]):
            env.reset()
    single = n * steps / (time.perf_counter() - start)
    vec = SebicVecEnv(n, EnvConfig(), seed=0, gait=gait)
    vec.reset()
    actions = np.repeat(action[None], n, axis=0)
    vec.step(actions)  # builds the n-column map once
    start = time.perf_counter()
    for _ in range(steps):
        vec.step(actions)
    batched = n * steps / (time.perf_counter() - start)
    print(f"\nenv steps/s with the baseline action: single {single:.0f}, SebicVecEnv(n={n}) {batched:.0f}")


def test_td3_runs_on_the_vec_env(gait):
    """SB3's off-policy collection (auto-reset, terminal observations) works with SebicVecEnv."""
    from stable_baselines3 import TD3

    vec = SebicVecEnv(2, EnvConfig(max_strides=3), seed=0, gait=gait)
    model = TD3(
        "MlpPolicy",
        vec,
        learning_starts=8,
        batch_size=8,
        train_freq=1,
        gradient_steps=1,
        policy_kwargs=dict(net_arch=[16, 16]),
        seed=0,
        device="cpu",
    )
    model.learn(total_timesteps=24)
    assert model.replay_buffer.size() == 12
    assert np.all(np.isfinite(model.replay_buffer.rewards[:12]))


def test_registered_env_passes_both_checkers_with_options_as_keywords() -> None:
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    import sebic.rl  # registers sebic/Stride-v0

    env = gym.make(sebic.rl.ENV_ID, phase=3, max_strides=4, v_ref=1.2)
    assert env.unwrapped.config.phase == 3 and env.unwrapped.config.max_strides == 4
    assert env.unwrapped.config.v_ref == 1.2 and env.unwrapped.weights.as_array().tolist() == [1, 0, 4, 1, 0]
    gym_check(env.unwrapped, skip_render_check=True)
    sb3_check(env.unwrapped, warn=True)
    _, info = env.reset(seed=3)
    steps = 0
    truncated = terminated = False
    while not (truncated or terminated):
        _, _, terminated, truncated, _ = env.step(env.unwrapped.baseline_action)
        steps += 1
    assert truncated and steps == 4
    with pytest.raises(ValueError, match="unknown options"):
        gym.make(sebic.rl.ENV_ID, speed=2.0)


def test_state_round_trip_continues_identically() -> None:
    """get_state/set_state carry the RNG and the visited states: both envs then reset and step alike."""
    a, b = SebicEnv(EnvConfig(reset_mode="visited")), SebicEnv(EnvConfig(reset_mode="visited"))
    a.reset(seed=5)
    for _ in range(3):
        a.step(a.baseline_action)
    b.set_state(a.get_state())
    out = []
    for env in (a, b):
        obs, info = env.reset()
        nxt = env.step(env.baseline_action)[0]
        out.append((obs, info["reset_source"], nxt))
    assert out[0][1] == out[1][1] == "visited"
    np.testing.assert_array_equal(out[0][0], out[1][0])
    np.testing.assert_array_equal(out[0][2], out[1][2])
    with pytest.raises(ValueError, match="visited buffer"):
        SebicEnv(EnvConfig(visited_capacity=3)).set_state(a.get_state())


def test_a_profile_friction_limit_terminates_a_slipping_stride():
    """The realisable profile's training config ends an episode on a stride whose ground friction
    demand exceeds 0.8 (its baseline, held at 0.8, runs on); the paper's config has no limit."""
    from sebic import profiles
    from sebic.rl.config import TrainingConfig

    prof = profiles.load("realisable")
    cfg = TrainingConfig().for_profile(prof)
    assert (cfg.env.max_friction, cfg.env.friction, cfg.env.v_ref) == (0.8, "ground", 1.5)
    assert TrainingConfig().for_profile(profiles.load("paper")) == TrainingConfig()
    gait = prof.baseline_gait()
    env = SebicEnv(dataclasses.replace(cfg.env, reset_noise=(0.0,) * 6, reset_mode="baseline"), gait=gait)
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(env.baseline_action)
    assert not terminated and info["ground_friction"] == pytest.approx(0.8)
    # the horizontal pulse 10 ms later makes the foot slip under load
    theta = gait.theta.copy()
    theta[4] += 0.01
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(env.bounds.to_unit(theta).astype(np.float32))
    assert info["ground_friction"] > 0.8 + 1e-3
    assert terminated and info["termination"] == "friction"
    with pytest.raises(ValueError, match="friction"):
        EnvConfig(friction="static")
