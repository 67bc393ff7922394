"""The replay buffer of three-phase training: it keeps every transition's reward terms, so a new
phase's weights can rewrite every stored reward exactly (:meth:`ReweightableReplayBuffer.reweight`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer

from sebic.control.rewards import RECOVERY_SCALE, TERMS, RewardWeights, weighted_sum
from sebic.model import scaled_distance


def weighted_rewards(terms: np.ndarray, weights: RewardWeights | int | Sequence[float]) -> np.ndarray:
    """``w . terms`` over the last axis of ``terms`` (..., 5) (:data:`~sebic.control.rewards.TERMS`),
    float64, bit for bit as :func:`sebic.control.rewards.total`.

    Each row goes through :func:`~sebic.control.rewards.weighted_sum`, the ``np.dot`` of the paper's
    four terms (plus ``w_r R_r`` when ``w_r != 0``) that :func:`~sebic.control.rewards.total` uses:
    vectorised sums (``terms @ w``, an explicit left-to-right sum) differ from it in the last bit for
    general weights, since ``np.dot`` sums in its own order. About 1 us per row (1 s per million
    transitions), paid once per phase change.
    """
    w = RewardWeights.of(weights).as_array()
    t = np.asarray(terms, dtype=float)
    if t.shape[-1:] != (len(TERMS),):
        raise ValueError(f"terms must have shape (..., {len(TERMS)}), got {t.shape}")
    flat = t.reshape(-1, len(TERMS))
    out = np.fromiter((weighted_sum(w, row) for row in flat), dtype=float, count=len(flat))
    return out.reshape(t.shape[:-1])


class ReweightableReplayBuffer(ReplayBuffer):
    """A :class:`ReplayBuffer` that keeps each transition's reward terms, ``terms`` (buffer_size, n_envs, 5) float64
    (:data:`~sebic.control.rewards.TERMS`, the recovery term R_r included).

    :meth:`add` reads the terms from ``infos`` (each info must hold :data:`TERMS`); :meth:`reweight`
    sets ``rewards = float32(w . terms)`` for every stored transition, which is what the env (its
    reward is :func:`~sebic.control.rewards.total`, cast to float32 by the VecEnv) would have given.
    """

    terms: np.ndarray

    def __init__(
        self, buffer_size: int, observation_space: spaces.Space, action_space: spaces.Space, *args: Any, **kwargs: Any
    ) -> None:
        super().__init__(buffer_size, observation_space, action_space, *args, **kwargs)
        self.terms = np.zeros((self.buffer_size, self.n_envs, len(TERMS)), dtype=np.float64)

    def add(
        self,
        obs: np.ndarray,
        next_obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        if len(infos) != self.n_envs:
            raise ValueError(f"expected {self.n_envs} infos, got {len(infos)}")
        missing = [name for info in infos for name in TERMS if name not in info]
        if missing:
            raise ValueError(f"infos lack the reward terms {sorted(set(missing))}")
        self.terms[self.pos] = [[float(info[name]) for name in TERMS] for info in infos]
        super().add(obs, next_obs, action, reward, done, infos)

    @property
    def n_stored(self) -> int:
        """Number of stored time indices (each holds ``n_envs`` transitions)."""
        return self.buffer_size if self.full else self.pos

    def reweight(self, weights: RewardWeights | int | Sequence[float]) -> None:
        """Recompute every stored reward for ``weights`` (a phase, a :class:`RewardWeights` or four or five numbers)."""
        self._add_recovery_column()
        n = self.n_stored
        self.rewards[:n] = weighted_rewards(self.terms[:n], weights).astype(np.float32)

    def retarget_recovery(self, target: np.ndarray) -> None:
        """Recompute every stored R_r towards ``target`` (6,), from each transition's next observation
        (the stride's end impact state, float32): ``exp(-(d / RECOVERY_SCALE)^2)`` on an ok stride
        (stored ``R_s > 0``), 0 on a failed one, as :func:`~sebic.control.rewards.recovery_term`.
        Call :meth:`reweight` after it."""
        self._add_recovery_column()
        n = self.n_stored
        end = self.next_observations[:n].reshape(-1, 6).astype(float)
        d = scaled_distance(end, np.asarray(target, dtype=float).reshape(1, 6))
        r_r = np.exp(-((d / RECOVERY_SCALE) ** 2)).reshape(n, self.n_envs)
        ok = self.terms[:n, :, TERMS.index("R_s")] > 0.0
        self.terms[:n, :, TERMS.index("R_r")] = np.where(ok & np.isfinite(r_r), r_r, 0.0)

    def _add_recovery_column(self) -> None:
        """A buffer saved before R_r existed holds four terms: add R_r as zeros (its weight was 0)."""
        if self.terms.shape[-1] == len(TERMS) - 1:
            self.terms = np.concatenate([self.terms, np.zeros((*self.terms.shape[:-1], 1))], axis=-1)
