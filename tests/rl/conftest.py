"""Small training configurations shared by the RL tests (seconds, not minutes)."""

from __future__ import annotations

import math

import pytest

from sebic.rl.config import PhaseConfig, TrainingConfig
from sebic.rl.env import EnvConfig
from sebic.rl.warm_start import WarmStartConfig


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


@pytest.fixture
def tiny() -> TrainingConfig:
    return tiny_config()
