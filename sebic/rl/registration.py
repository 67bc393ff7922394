"""Gymnasium registration of :class:`~sebic.rl.env.SebicEnv` as ``sebic/Stride-v0``."""

from __future__ import annotations

import gymnasium as gym

ENV_ID = "sebic/Stride-v0"


def register_envs() -> None:
    """Register ``sebic/Stride-v0`` (once); its keyword arguments are :class:`~sebic.rl.env.EnvConfig` fields."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="sebic.rl.env:SebicEnv")
