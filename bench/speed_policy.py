"""The speed-conditioned policy's extra costs, each as a ratio to its speed-free counterpart measured
in the same run: TD3+BC updates per second with the gain-schedule anchor (13 gaits, 7-D observations)
against the single stride-feedback anchor (6-D), the speed tracking's strides per second against
a bare loop of the same strides, and the time a residual policy adds to each env step (the schedule's
action and the composition) against one stride of the simulator."""

from __future__ import annotations

import time

import numpy as np
import torch as th

from sebic import profiles
from sebic.control.speed_tracking import ScheduledFeedback, track_speeds
from sebic.optim.gain_schedule import GainSchedule, load_speed_family
from sebic.rl.config import TrainingConfig
from sebic.rl.env import EnvConfig
from sebic.rl.residual import ResidualAction
from sebic.rl.training import make_model
from sebic.rl.vec_env import SebicVecEnv


def anchor_updates(prof, schedule, steps: int = 300) -> dict[str, float]:
    """TD3+BC updates/s (batch 256) with each anchor, on a buffer of 1,000 strides of its own env."""
    th.set_num_threads(1)
    gait = prof.baseline_gait()
    out = {}
    for name, env_cfg, sched in (
        ("feedback", EnvConfig(), None),
        ("schedule", EnvConfig(v_ref_range=(0.8, 2.0)), schedule),
    ):
        cfg = TrainingConfig(n_envs=4, buffer_size=5_000, learning_starts=0, env=env_cfg)
        env = SebicVecEnv(4, env_cfg, seed=0, gait=gait, schedule=sched)
        model = make_model(cfg, env)
        model.learn(1_000)
        t = time.perf_counter()
        model.train(gradient_steps=steps, batch_size=256)
        out[name] = steps / (time.perf_counter() - t)
    return out


def tracking_rate(prof, schedule, rounds: int = 3) -> dict[str, float]:
    """Strides/s of ``track_speeds`` (the gain schedule, 1.0 -> 1.8 -> 1.2 m/s) against a bare loop of
    ``leg.stride`` over the same states and actions."""
    leg = prof.leg
    best_track, best_bare = 0.0, 0.0
    for _ in range(rounds):
        t = time.perf_counter()
        run = track_speeds(ScheduledFeedback(schedule), schedule=schedule, leg=leg)
        best_track = max(best_track, len(run.velocity) / (time.perf_counter() - t))
        states = [schedule.fixed_point(1.0)]
        thetas = []
        for v in run.v_ref:
            thetas.append(schedule.action(states[-1], v))
            states.append(leg.stride(states[-1], thetas[-1]).impact_state)
        t = time.perf_counter()
        for s, a in zip(states[:-1], thetas, strict=True):
            leg.stride(np.asarray(s), a)
        best_bare = max(best_bare, len(thetas) / (time.perf_counter() - t))
    return {"track": best_track, "bare": best_bare}


def residual_cost(prof, schedule, n: int = 200) -> dict[str, float]:
    """Seconds per call of what the residual adds to an env step (the schedule's action at one impact
    state and the composition, :meth:`ResidualAction.compose`) against one stride of the simulator
    from the same state, best of three rounds."""
    res = ResidualAction(schedule, 0.25)
    s, v = schedule.fixed_point(1.4), 1.4
    theta = schedule.action(s, v)
    a = np.zeros(6)
    best = {"compose": np.inf, "stride": np.inf}
    for _ in range(3):
        t = time.perf_counter()
        for _ in range(n):
            res.compose(s, v, a)
        best["compose"] = min(best["compose"], (time.perf_counter() - t) / n)
        t = time.perf_counter()
        for _ in range(n // 10):
            prof.leg.stride(s, theta)
        best["stride"] = min(best["stride"], (time.perf_counter() - t) / (n // 10))
    return best


def main() -> None:
    prof = profiles.load("realisable")
    t = time.perf_counter()
    schedule = GainSchedule.from_family(load_speed_family("realisable"), prof.leg, 0.8, 2.0)
    build = time.perf_counter() - t
    print("== speed-conditioned policy (realisable profile, 0.8-2.0 m/s) ==")
    print(f"gain schedule of {len(schedule.speeds)} gaits built in {build:.2f} s (one LQR per gait)")
    a = anchor_updates(prof, schedule)
    print(
        f"TD3+BC updates/s: schedule anchor {a['schedule']:.0f} vs feedback anchor {a['feedback']:.0f} "
        f"({a['schedule'] / a['feedback']:.2f}x)"
    )
    r = tracking_rate(prof, schedule)
    print(
        f"speed tracking {r['track']:.0f} strides/s vs bare strides {r['bare']:.0f}/s ({r['track'] / r['bare']:.2f}x)"
    )
    c = residual_cost(prof, schedule)
    print(
        f"residual composition {1e6 * c['compose']:.0f} us per step vs one stride {1e3 * c['stride']:.2f} ms "
        f"({c['compose'] / c['stride']:.3f}x)"
    )
