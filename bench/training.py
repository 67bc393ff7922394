"""RL throughput: env strides per second (single, batched VecEnv, against SB3's DummyVecEnv of the same
envs), TD3 learner updates per second (against a bare torch update of the same networks), and the
share of a short training run spent simulating (target: under 10 %)."""

from __future__ import annotations

import math
import time

import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3.common.vec_env import DummyVecEnv

from sebic.optim import load_baseline
from sebic.rl.config import PhaseConfig, TrainingConfig
from sebic.rl.env import EnvConfig, SebicEnv
from sebic.rl.training import make_model, train_phases
from sebic.rl.vec_env import SebicVecEnv
from sebic.rl.warm_start import WarmStartConfig


def _strides_per_second(env, actions: np.ndarray, steps: int) -> float:
    env.reset()
    t = time.perf_counter()
    for _ in range(steps):
        env.step(actions)
    return steps * len(actions) / (time.perf_counter() - t)


def env_throughput(gait) -> dict[str, float]:
    """Strides/s with the baseline action: one SebicEnv, SebicVecEnv(n) and DummyVecEnv(n) of SebicEnvs."""
    u = SebicEnv(gait=gait).baseline_action
    single = SebicEnv(EnvConfig(max_strides=10_000), gait=gait)
    single.reset(seed=0)
    t = time.perf_counter()
    for _ in range(300):
        single.step(u)
    out = {"single": 300 / (time.perf_counter() - t)}
    for n in (4, 8):
        acts = np.repeat(u[None], n, axis=0)
        out[f"vec{n}"] = _strides_per_second(SebicVecEnv(n, EnvConfig(max_strides=10_000), seed=0, gait=gait), acts, 60)
        dummy = DummyVecEnv([lambda: SebicEnv(EnvConfig(max_strides=10_000), gait=gait)] * n)
        out[f"dummy{n}"] = _strides_per_second(dummy, acts, 60)
    return out


def learner_throughput(gait, steps: int = 500) -> dict[str, float]:
    """SB3 TD3 updates/s (batch 256, [256, 256]) against a bare torch update of the same nets."""
    th.set_num_threads(1)
    env = SebicVecEnv(1, seed=0, gait=gait)
    model = make_model(TrainingConfig(n_envs=1, buffer_size=5_000, warm_start=None, learning_starts=0), env)
    model.learn(600)
    t = time.perf_counter()
    model.train(gradient_steps=steps, batch_size=256)
    sb3 = steps / (time.perf_counter() - t)
    # bare: the same critic + (every other step) actor update on fixed random tensors
    obs, act, rew = th.randn(256, 6), th.rand(256, 6) * 2 - 1, th.randn(256, 1)
    actor, critic = model.actor, model.critic
    t = time.perf_counter()
    for k in range(steps):
        with th.no_grad():
            target = rew + 0.99 * th.min(*model.critic_target(obs, model.actor_target(obs)))
        loss = sum(F.mse_loss(q, target) for q in critic(obs, act))
        critic.optimizer.zero_grad()
        loss.backward()
        critic.optimizer.step()
        if k % 2 == 0:
            a_loss = -critic.q1_forward(obs, actor(obs)).mean()
            actor.optimizer.zero_grad()
            a_loss.backward()
            actor.optimizer.step()
    bare = steps / (time.perf_counter() - t)
    return {"sb3": sb3, "bare": bare}


def simulation_share(gait, strides: int = 2_000) -> dict[str, float]:
    """A short warm-started phase-1 run with the shipped config's env and learner settings."""
    cfg = TrainingConfig(
        phases=(PhaseConfig(max_strides=strides, tolerance=-math.inf),) * 3,
        warm_start=WarmStartConfig(demo_strides=1_000, critic_steps=100),
        eval_every=10**9,
    )
    result = train_phases(cfg, phases=(1,), gait=gait)
    learn = result.phases[0].seconds
    return {
        "strides": strides,
        "seconds": learn,
        "sim_seconds": result.sim_seconds,
        "share": result.sim_seconds / learn,
        "strides_per_s": strides / learn,
    }


def main() -> None:
    gait = load_baseline()
    env = env_throughput(gait)
    print("== RL env throughput (strides/s, baseline action) ==")
    print(
        f"single SebicEnv {env['single']:.0f}; SebicVecEnv(4) {env['vec4']:.0f} vs DummyVecEnv(4) {env['dummy4']:.0f}"
        f" ({env['vec4'] / env['dummy4']:.2f}x); SebicVecEnv(8) {env['vec8']:.0f} vs DummyVecEnv(8) "
        f"{env['dummy8']:.0f} ({env['vec8'] / env['dummy8']:.2f}x)"
    )
    learn = learner_throughput(gait)
    print("== TD3 learner ==")
    print(
        f"SB3 TD3.train {learn['sb3']:.0f} updates/s vs bare torch update {learn['bare']:.0f}/s "
        f"(SB3 at {learn['sb3'] / learn['bare']:.2f}x of bare)"
    )
    share = simulation_share(gait)
    print("== training: simulation share ==")
    print(
        f"{share['strides']} strides (4 sub-envs, one update per stride) in {share['seconds']:.1f} s "
        f"({share['strides_per_s']:.0f} strides/s); simulating {share['sim_seconds']:.1f} s = "
        f"{100 * share['share']:.1f} % (target < 10 %)"
    )
