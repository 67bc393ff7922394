"""``SebicVecEnv``: ``n`` :class:`~sebic.rl.env.SebicEnv` stepped together with one batched simulator call.

Stable-Baselines3's :class:`DummyVecEnv` would call ``Leg.stride`` ``n`` times per step; here
:meth:`SebicVecEnv.step_wait` gathers the ``n`` actions, runs a single ``Leg.strides(S, Theta,
t0=t0s)`` (shapes (n, 6), (n, 6), (n,)) and hands each result back to its env. The batched
strides are column-wise evaluations of the same compiled functions, so every number equals what
``n`` separate envs with the same seeds and actions produce (the tests check it exactly).

SB3 conventions: a finished sub-env is reset at once, its last observation is in
``info["terminal_observation"]`` and ``info["TimeLimit.truncated"]`` marks a truncation; rewards
are float32 (as in ``DummyVecEnv``). Each sub-env keeps its own visited-state buffer, RNG and
episode push (the batched call gives each stride its own).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common import env_util
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

from sebic.control.rewards import RewardWeights
from sebic.model import Leg
from sebic.optim import Gait, load_baseline
from sebic.optim.gain_schedule import GainSchedule
from sebic.rl.env import EnvConfig, SebicEnv
from sebic.rl.pushes import PushDistribution


class SebicVecEnv(VecEnv):
    """``n`` hoppers of the same ``config`` (and ``leg``, ``gait``), sub-env ``i`` seeded ``seed + i``.

    The seeds apply at the next :meth:`reset` (SB3 semantics; ``seed=None`` draws fresh entropy).
    Observations (n, 6) float32 ((n, 7) with ``config.v_ref_range``, whose starts ``schedule``
    gives), actions (n, 6) in ``[-1, 1]``, rewards (n,) float32, dones (n,)
    bool. ``envs`` holds the sub-envs (plain :class:`SebicEnv`, so ``get_attr``, ``set_attr`` and
    ``env_method`` reach them directly).
    """

    def __init__(
        self,
        n: int,
        config: EnvConfig | None = None,
        *,
        seed: int | None = None,
        leg: Leg | None = None,
        gait: Gait | None = None,
        schedule: GainSchedule | None = None,
    ) -> None:
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n must be a positive integer, got {n!r}")
        gait = gait if gait is not None else load_baseline()
        self.envs = [SebicEnv(config, leg=leg, gait=gait, schedule=schedule) for _ in range(int(n))]
        self.leg = self.envs[0].leg
        self.config = self.envs[0].config
        super().__init__(int(n), self.envs[0].observation_space, self.envs[0].action_space)
        self._actions: np.ndarray | None = None
        #: Wall time (s) spent in :meth:`step_wait` (simulating and scoring strides), summed.
        self.sim_seconds = 0.0
        if seed is not None:
            self.seed(seed)

    # ---- stepping -----------------------------------------------------------------------------

    def reset(self) -> VecEnvObs:
        obs = np.zeros((self.num_envs, *self.observation_space.shape), dtype=np.float32)
        for i, env in enumerate(self.envs):
            maybe_options = {"options": self._options[i]} if self._options[i] else {}
            obs[i], self.reset_infos[i] = env.reset(seed=self._seeds[i], **maybe_options)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions)
        if a.shape != (self.num_envs, 6):
            raise ValueError(f"actions must have shape ({self.num_envs}, 6), got {a.shape}")
        self._actions = a

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        actions, self._actions = self._actions, None
        t = time.perf_counter()
        requests = [env.begin_step(actions[i]) for i, env in enumerate(self.envs)]
        states = np.stack([r.impact_state for r in requests])
        thetas = np.stack([r.theta for r in requests])
        t0s = np.array([r.t0 for r in requests])
        results = self.leg.strides(states, thetas, t0=t0s, disturbance=[r.disturbance for r in requests])
        obs = np.zeros((self.num_envs, *self.observation_space.shape), dtype=np.float32)
        rewards = np.zeros(self.num_envs, dtype=np.float32)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos: list[dict[str, Any]] = []
        for i, env in enumerate(self.envs):
            o, r, terminated, truncated, info = env.end_step(requests[i], results[i])
            info["TimeLimit.truncated"] = truncated and not terminated
            dones[i] = terminated or truncated
            rewards[i] = r
            if dones[i]:
                info["terminal_observation"] = o
                o, self.reset_infos[i] = env.reset()
            obs[i] = o
            infos.append(info)
        self.sim_seconds += time.perf_counter() - t
        return obs, rewards, dones, infos

    def close(self) -> None:
        for env in self.envs:
            env.close()

    # ---- convenience --------------------------------------------------------------------------

    def set_weights(self, weights: RewardWeights | int | Sequence[float]) -> None:
        """Set every sub-env's reward weights (a phase, a :class:`RewardWeights` or four or five numbers)."""
        for env in self.envs:
            env.set_weights(weights)

    def set_pushes(self, pushes: PushDistribution | None) -> None:
        """Set every sub-env's push distribution (from each one's next reset; ``None``: no pushes)."""
        for env in self.envs:
            env.set_pushes(pushes)

    def set_recovery_target(self, state: np.ndarray | None) -> None:
        """Set every sub-env's recovery target (:meth:`SebicEnv.set_recovery_target`)."""
        for env in self.envs:
            env.set_recovery_target(state)

    # ---- SB3 plumbing ---------------------------------------------------------------------------

    def _targets(self, indices: VecEnvIndices) -> list[SebicEnv]:
        return [self.envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(env, attr_name) for env in self._targets(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for env in self._targets(indices):
            setattr(env, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        return [getattr(env, method_name)(*method_args, **method_kwargs) for env in self._targets(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [env_util.is_wrapped(env, wrapper_class) for env in self._targets(indices)]
