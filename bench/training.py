"""RL throughput: env strides per second (single, batched VecEnv, against SB3's DummyVecEnv of the same
envs), TD3 learner updates per second (against a bare torch update of the same networks), the
share of a short training run spent simulating (target: under 10 %), and the wall-time split of a
warm-started training segment (simulation / learner / overhead) for today's settings and cheaper
candidates (more sub-envs, fewer gradient steps per stride, larger batches, torch threads), each
as a ratio to today's default measured in the same run."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3.common.vec_env import DummyVecEnv

from sebic.optim import load_baseline
from sebic.rl.config import PhaseConfig, TrainingConfig
from sebic.rl.env import EnvConfig, SebicEnv
from sebic.rl.training import make_model, train_phases
from sebic.rl.vec_env import SebicVecEnv
from sebic.rl.warm_start import WarmStartConfig, clone_actor, collect_demonstrations, warm_up_critics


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


@dataclass(frozen=True)
class Candidate:
    """Learner settings of a training segment: ``n_envs`` sub-envs, ``gradient_steps`` per vector step
    (SB3's ``gradient_steps`` with ``train_freq = 1``; -1: one per stride, today's setting), ``batch_size``
    and torch ``threads``."""

    name: str
    n_envs: int = 4
    gradient_steps: int = -1
    batch_size: int = 256
    threads: int = 1

    @property
    def updates_per_stride(self) -> float:
        return 1.0 if self.gradient_steps < 0 else self.gradient_steps / self.n_envs


#: Today's default first; every other candidate is reported as a ratio to it.
CANDIDATES = (
    Candidate("default (4 envs, 1 upd/stride, batch 256)"),
    Candidate("default, 2 torch threads", threads=2),
    Candidate("8 envs, 0.5 upd/stride, batch 256", n_envs=8, gradient_steps=4),
    Candidate("8 envs, 0.5 upd/stride, batch 512", n_envs=8, gradient_steps=4, batch_size=512),
    Candidate("16 envs, 0.25 upd/stride, batch 512", n_envs=16, gradient_steps=4, batch_size=512),
    Candidate("16 envs, 0.25 upd/stride, batch 1024", n_envs=16, gradient_steps=4, batch_size=1024),
    Candidate("16 envs, 0.5 upd/stride, batch 512", n_envs=16, gradient_steps=8, batch_size=512),
)


def training_split(gait, candidate: Candidate, strides: int = 2_000) -> dict[str, float]:
    """Wall time of a ``strides``-stride phase-1 segment after a short warm start (1,000 demonstration
    strides, 100 critic steps; not timed), split into simulation (the env's batched ``Leg.stride``
    calls and scoring, ``SebicVecEnv.sim_seconds``), learner (SB3's ``train``: the gradient steps)
    and overhead (the rest: action inference, noise, replay-buffer writes, SB3's loop); also the
    process CPU time of the segment and of the learner (less disturbed than wall time on a shared
    machine; with 2 torch threads it counts both)."""
    th.set_num_threads(candidate.threads)
    cfg = TrainingConfig(
        n_envs=candidate.n_envs,
        batch_size=candidate.batch_size,
        warm_start=WarmStartConfig(demo_strides=1_000, critic_steps=100),
        buffer_size=50_000,
    )
    env = SebicVecEnv(cfg.n_envs, cfg.env, seed=0, gait=gait)
    env.set_weights(1)
    model = make_model(cfg, env)
    assert cfg.warm_start is not None
    demos = collect_demonstrations(model, env, gait.controller(), cfg.warm_start, seed=0)
    clone_actor(model, demos, cfg.warm_start, seed=0)
    warm_up_critics(model, cfg.warm_start.critic_steps)
    model.gradient_steps = candidate.gradient_steps
    learner = [0.0]
    train = model.train

    learner_cpu = [0.0]

    def timed_train(gradient_steps: int, batch_size: int = 100) -> None:
        t0, c0 = time.perf_counter(), time.process_time()
        train(gradient_steps=gradient_steps, batch_size=batch_size)
        learner[0] += time.perf_counter() - t0
        learner_cpu[0] += time.process_time() - c0

    model.train = timed_train  # type: ignore[method-assign]
    env.sim_seconds = 0.0
    updates = model._n_updates
    t, c = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=strides)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    th.set_num_threads(1)
    n_updates = model._n_updates - updates  # critic updates (the actor every policy_delay-th)
    return {
        "wall": wall,
        "sim": env.sim_seconds,
        "learner": learner[0],
        "overhead": wall - env.sim_seconds - learner[0],
        "cpu": cpu,
        "learner_cpu": learner_cpu[0],
        "strides_per_s": strides / wall,
        "strides_per_cpu_s": strides / cpu,
        "updates": n_updates,
        "updates_per_s": n_updates / learner[0] if learner[0] > 0 else math.nan,
    }


def compare_candidates(gait, candidates=CANDIDATES, rounds: int = 2, strides: int = 2_000) -> list[dict[str, float]]:
    """:func:`training_split` of every candidate, ``rounds`` times interleaved (default first in each
    round); per candidate the round with the least wall time (the machine is shared: the least
    disturbed run is the best estimate of the cost)."""
    best: list[dict[str, float] | None] = [None] * len(candidates)
    for _ in range(rounds):
        for i, c in enumerate(candidates):
            r = training_split(gait, c, strides)
            if best[i] is None or r["wall"] < best[i]["wall"]:  # type: ignore[index]
                best[i] = r
    return [b for b in best if b is not None]


def main() -> None:
    gait = load_baseline()
    print("== training segment: wall-time split and candidates (2000 strides, phase 1, paper profile) ==")
    rows = list(zip(CANDIDATES, compare_candidates(gait), strict=True))
    ref = rows[0][1]
    for c, r in rows:
        print(
            f"{c.name:<40} {r['wall']:5.1f} s: sim {100 * r['sim'] / r['wall']:4.1f} %, learner "
            f"{100 * r['learner'] / r['wall']:4.1f} %, overhead {100 * r['overhead'] / r['wall']:4.1f} %; "
            f"{r['strides_per_s']:5.0f} strides/s ({r['strides_per_s'] / ref['strides_per_s']:.2f}x), "
            f"{r['updates_per_s']:4.0f} updates/s ({r['updates_per_s'] / ref['updates_per_s']:.2f}x), "
            f"CPU {r['strides_per_cpu_s']:5.0f} strides/s ({r['strides_per_cpu_s'] / ref['strides_per_cpu_s']:.2f}x); "
            f"{r['updates']:.0f} updates x batch {c.batch_size} "
            f"= {r['updates'] * c.batch_size / (ref['updates'] * 256):.2f}x samples"
        )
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
