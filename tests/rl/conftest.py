"""Small training configurations shared by the RL tests (seconds, not minutes), and the realisable
profile, its baseline gait and the gain schedule over :data:`SPEED_RANGE` for the speed-conditioned
ones (module-scoped; a module's own ``gait`` fixture replaces this one)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from sebic import profiles
from sebic.optim.gain_schedule import GainSchedule, load_speed_family
from sebic.rl.config import PhaseConfig, TrainingConfig
from sebic.rl.env import EnvConfig
from sebic.rl.warm_start import WarmStartConfig

#: The speed range (m/s) of the speed-conditioned tests' gain schedule.
SPEED_RANGE = (1.0, 1.6)


def tiny_config(seed: int = 0, warm: bool = True, caps: tuple[int, int, int] = (120, 60, 60)) -> TrainingConfig:
    """Two sub-envs, a 400-stride warm start, phases of a few dozen strides, no plateau."""
    warm_start = WarmStartConfig(demo_strides=400, critic_steps=50) if warm else None
    return TrainingConfig(
        seed=seed,
        phases=tuple(PhaseConfig(max_strides=c, tolerance=-math.inf) for c in caps),
        warm_start=warm_start,
        learning_starts=50,
        n_envs=2,
        env=EnvConfig(reset_mode="visited"),
        buffer_size=4_000,
        batch_size=64,
        eval_every=60,
        eval_strides=20,
    )


def tiny_speed_config(**changes: object) -> TrainingConfig:
    """A speed-conditioned run over :data:`SPEED_RANGE` of 24-stride phases (``changes``: fields to replace)."""
    cfg = TrainingConfig(
        phases=(PhaseConfig(max_strides=24, min_strides=0),) * 3,
        warm_start=WarmStartConfig(demo_strides=24, clone_steps=250, critic_steps=10),
        n_envs=2,
        buffer_size=500,
        eval_strides=3,
        eval_every=1000,
        batch_size=16,
        env=EnvConfig(reset_mode="visited", v_ref_range=SPEED_RANGE, max_friction=0.8, friction="ground"),
    )
    return dataclasses.replace(cfg, **changes)


@pytest.fixture
def tiny() -> TrainingConfig:
    return tiny_config()


@pytest.fixture(scope="module")
def prof():
    return profiles.load("realisable")


@pytest.fixture(scope="module")
def gait(prof):
    return prof.baseline_gait()


@pytest.fixture(scope="module")
def schedule(prof):
    return GainSchedule.from_family(load_speed_family("realisable"), prof.leg, *SPEED_RANGE)
