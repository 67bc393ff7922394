"""The paper's three-phase TD3 training (section 2-4, Table 2): one agent, one replay buffer, three reward weightings.

- :class:`ReweightableReplayBuffer`: an SB3 :class:`ReplayBuffer` that also stores each transition's four
  reward terms (``R_s, R_f, R_v, R_e`` from the env's ``info``), so :meth:`~ReweightableReplayBuffer.reweight`
  can rewrite every stored reward for new weights, exactly as the env would have computed it.
- :class:`PhaseConfig` / :class:`TrainingConfig`: frozen settings (stride caps, plateau criterion, TD3).
- :func:`train_phases`: trains phase 1, 2, 3 in sequence on a :class:`~sebic.rl.vec_env.SebicVecEnv`;
  between phases the env's weights change and the buffer is re-weighted. ``learning_starts`` (random
  warm-up) applies to phase 1 only: the step counter carries over, so later phases never warm up again.

One "stride" is one env step of one sub-env (SB3's ``num_timesteps``).
"""

from __future__ import annotations

import math
import numbers
import random
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import TD3
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.utils import set_random_seed

from sebic.rl.env import EnvConfig
from sebic.rl.rewards import PHASES, TERMS, RewardWeights
from sebic.rl.vec_env import SebicVecEnv

#: The paper's network size (actor and critics), for comparison with :func:`parameter_count`.
PAPER_PARAMETERS = 136_500


# ---- replay buffer ------------------------------------------------------------------------------


def weighted_rewards(terms: np.ndarray, weights: RewardWeights | int | Sequence[float]) -> np.ndarray:
    """``w . terms`` over the last axis of ``terms`` (..., 4), float64, bit for bit as :func:`sebic.rl.rewards.total`.

    Each row goes through the same ``np.dot`` of two length-4 float64 vectors that
    :func:`~sebic.rl.rewards.total` uses: vectorised sums (``terms @ w``, an explicit left-to-right
    sum) differ from it in the last bit for general weights, since ``np.dot`` sums in its own order.
    About 1 us per row (1 s per million transitions), paid once per phase change.
    """
    w = RewardWeights.of(weights).as_array()
    t = np.asarray(terms, dtype=float)
    if t.shape[-1:] != (len(TERMS),):
        raise ValueError(f"terms must have shape (..., {len(TERMS)}), got {t.shape}")
    flat = t.reshape(-1, len(TERMS))
    out = np.fromiter((np.dot(w, row) for row in flat), dtype=float, count=len(flat))
    return out.reshape(t.shape[:-1])


class ReweightableReplayBuffer(ReplayBuffer):
    """A :class:`ReplayBuffer` that keeps each transition's reward terms, ``terms`` (buffer_size, n_envs, 4) float64.

    :meth:`add` reads the terms from ``infos`` (each info must hold :data:`TERMS`); :meth:`reweight`
    sets ``rewards = float32(w . terms)`` for every stored transition, which is what the env (its
    reward is :func:`~sebic.rl.rewards.total`, cast to float32 by the VecEnv) would have given.
    """

    terms: np.ndarray

    def __init__(self, buffer_size: int, observation_space: spaces.Space, action_space: spaces.Space,
                 *args: Any, **kwargs: Any) -> None:  # fmt: skip
        super().__init__(buffer_size, observation_space, action_space, *args, **kwargs)
        self.terms = np.zeros((self.buffer_size, self.n_envs, len(TERMS)), dtype=np.float64)

    def add(self, obs: np.ndarray, next_obs: np.ndarray, action: np.ndarray, reward: np.ndarray,
            done: np.ndarray, infos: list[dict[str, Any]]) -> None:  # fmt: skip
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
        """Recompute every stored reward for ``weights`` (a phase, a :class:`RewardWeights` or four numbers)."""
        n = self.n_stored
        self.rewards[:n] = weighted_rewards(self.terms[:n], weights).astype(np.float32)


# ---- configuration --------------------------------------------------------------------------------


def _positive_int(owner: str, name: str, value: Any, *, allow_zero: bool = False) -> int:
    low = 0 if allow_zero else 1
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        kind = "a non-negative" if allow_zero else "a positive"
        raise ValueError(f"{owner}.{name} must be {kind} integer, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class PhaseConfig:
    """Stopping rule of one phase.

    - ``max_strides``: the cap on the phase's strides.
    - Plateau: every ``patience`` strides (once ``window`` episodes of the phase have ended) the mean
      return of the last ``window`` episodes is compared with its value ``patience`` strides earlier;
      if it rose by less than ``tolerance`` the phase stops. ``tolerance=-math.inf`` disables it.
    """

    max_strides: int = 100_000
    window: int = 50
    patience: int = 5_000
    tolerance: float = 0.01

    def __post_init__(self) -> None:
        for name in ("max_strides", "window", "patience"):
            object.__setattr__(self, name, _positive_int("PhaseConfig", name, getattr(self, name)))
        tol = self.tolerance
        if not isinstance(tol, numbers.Real) or isinstance(tol, bool) or math.isnan(tol) or tol == math.inf:
            raise ValueError(f"PhaseConfig.tolerance must be a real number (or -inf), got {tol!r}")
        object.__setattr__(self, "tolerance", float(tol))


@dataclass(frozen=True)
class TrainingConfig:
    """Settings of :func:`train_phases`.

    ``phases`` holds one :class:`PhaseConfig` per phase 1, 2, 3 (the weights are Table 2's);
    ``learning_starts`` random-action strides precede phase 1's learning (only phase 1's).
    ``net_arch`` is the hidden layers of the actor and of each of the twin critics.
    ``env`` is the env's config (its ``phase`` / ``weights`` are overridden per phase).
    """

    seed: int = 0
    phases: tuple[PhaseConfig, PhaseConfig, PhaseConfig] = (PhaseConfig(), PhaseConfig(), PhaseConfig())
    learning_starts: int = 1_000
    net_arch: tuple[int, ...] = (256, 256)
    n_envs: int = 1
    env: EnvConfig = field(default_factory=EnvConfig)
    buffer_size: int = 1_000_000
    batch_size: int = 256
    learning_rate: float = 1e-3
    gamma: float = 0.99
    tau: float = 0.005
    action_noise: float = 0.1

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, numbers.Integral):
            raise ValueError(f"TrainingConfig.seed must be an integer, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        phases = tuple(self.phases)
        if len(phases) != len(PHASES) or not all(isinstance(p, PhaseConfig) for p in phases):
            raise ValueError(f"TrainingConfig.phases must be {len(PHASES)} PhaseConfig, got {self.phases!r}")
        object.__setattr__(self, "phases", phases)
        object.__setattr__(self, "learning_starts",
                           _positive_int("TrainingConfig", "learning_starts", self.learning_starts, allow_zero=True))
        arch = tuple(self.net_arch)
        if not arch:
            raise ValueError("TrainingConfig.net_arch must have at least one hidden layer")
        object.__setattr__(self, "net_arch", tuple(_positive_int("TrainingConfig", "net_arch", h) for h in arch))
        for name in ("n_envs", "buffer_size", "batch_size"):
            object.__setattr__(self, name, _positive_int("TrainingConfig", name, getattr(self, name)))
        if not isinstance(self.env, EnvConfig):
            raise ValueError(f"TrainingConfig.env must be an EnvConfig, got {type(self.env).__name__}")
        for name, low, high in (("learning_rate", 0.0, math.inf), ("gamma", 0.0, 1.0), ("tau", 0.0, 1.0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (low < value <= high):
                raise ValueError(f"TrainingConfig.{name} must be in ({low}, {high}], got {value!r}")
            object.__setattr__(self, name, float(value))
        noise = self.action_noise
        if isinstance(noise, bool) or not isinstance(noise, numbers.Real) or not (0.0 <= noise < math.inf):
            raise ValueError(f"TrainingConfig.action_noise must be a finite number >= 0, got {noise!r}")
        object.__setattr__(self, "action_noise", float(noise))


# ---- results --------------------------------------------------------------------------------------


@dataclass
class PhaseResult:
    """One phase: ``strides`` used, whether it stopped on the ``plateau`` (else at the cap), its
    ``episodes`` (each a dict ``phase, return, length, R_s, R_f, R_v, R_e``: the sums over the
    episode's strides) and the plateau ``checkpoints`` ``(strides, mean return)``."""

    phase: int
    weights: RewardWeights
    strides: int
    plateau: bool
    episodes: list[dict[str, float]]
    checkpoints: list[tuple[int, float]]


@dataclass
class TrainingResult:
    """The trained ``model`` (its ``replay_buffer`` re-weighted to phase 3), one :class:`PhaseResult` per phase."""

    model: TD3
    phases: list[PhaseResult]
    parameters: int

    @property
    def episodes(self) -> list[dict[str, float]]:
        """Every phase's episode log, in order."""
        return [ep for p in self.phases for ep in p.episodes]


def parameter_count(model: TD3) -> int:
    """Trainable parameters of the actor and the twin critics (not their target copies).

    With ``net_arch=[256, 256]``, 6-D observations and actions: actor ``(6*256+256) + (256*256+256) +
    (256*6+6) = 69,126``, each critic ``(12*256+256) + (256*256+256) + (256+1) = 69,377``, in all
    207,880. The paper reports about 136,500, close to one actor plus one critic (138,503); it does
    not say what it counted.
    """
    modules = [model.policy.actor, model.policy.critic]
    return sum(p.numel() for m in modules for p in m.parameters() if p.requires_grad)


def mlp_parameter_count(n_in: int, hidden: Sequence[int], n_out: int) -> int:
    """Weights and biases of a fully connected net ``n_in -> hidden... -> n_out``."""
    sizes = [n_in, *hidden, n_out]
    return sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:], strict=True))


# ---- training -------------------------------------------------------------------------------------


class _PhaseCallback(BaseCallback):
    """Logs episodes (per-term sums) and stops the phase on its plateau or cap."""

    def __init__(self, phase: int, config: PhaseConfig, n_envs: int) -> None:
        super().__init__()
        self.phase = phase
        self.config = config
        self.start = 0
        self.episodes: list[dict[str, float]] = []
        self.checkpoints: list[tuple[int, float]] = []
        self.plateau = False
        self._acc = [self._empty() for _ in range(n_envs)]
        self._next_check = config.patience

    @staticmethod
    def _empty() -> dict[str, float]:
        return {"return": 0.0, "length": 0, **{name: 0.0 for name in TERMS}}

    @property
    def strides(self) -> int:
        return self.num_timesteps - self.start

    def _on_training_start(self) -> None:
        self.start = self.model.num_timesteps

    def _on_step(self) -> bool:
        rewards, dones, infos = self.locals["rewards"], self.locals["dones"], self.locals["infos"]
        for i, info in enumerate(infos):
            acc = self._acc[i]
            acc["return"] += float(rewards[i])
            acc["length"] += 1
            for name in TERMS:
                acc[name] += float(info[name])
            if dones[i]:
                self.episodes.append({"phase": self.phase, **acc})
                self._acc[i] = self._empty()
        if self.strides >= self._next_check:
            self._next_check += self.config.patience
            if len(self.episodes) >= self.config.window:
                mean = float(np.mean([ep["return"] for ep in self.episodes[-self.config.window:]]))
                previous = self.checkpoints[-1][1] if self.checkpoints else None
                self.checkpoints.append((self.strides, mean))
                if previous is not None and mean - previous < self.config.tolerance:
                    self.plateau = True
                    return False
        return self.strides < self.config.max_strides


def make_model(config: TrainingConfig, env: SebicVecEnv) -> TD3:
    """The TD3 agent of ``config`` on ``env``, with a :class:`ReweightableReplayBuffer`."""
    n_actions = env.action_space.shape[0]
    noise = None
    if config.action_noise > 0:
        noise = NormalActionNoise(np.zeros(n_actions), config.action_noise * np.ones(n_actions))
    return TD3(
        "MlpPolicy", env, learning_rate=config.learning_rate, buffer_size=config.buffer_size,
        learning_starts=config.learning_starts, batch_size=config.batch_size, tau=config.tau, gamma=config.gamma,
        action_noise=noise, replay_buffer_class=ReweightableReplayBuffer,
        policy_kwargs={"net_arch": {"pi": list(config.net_arch), "qf": list(config.net_arch)}},
        seed=config.seed, device="cpu", verbose=0,
    )  # fmt: skip


def seed_everything(seed: int) -> None:
    """Seed Python, NumPy and torch (SB3's :func:`set_random_seed` plus ``torch.manual_seed``)."""
    random.seed(seed)
    set_random_seed(seed)
    th.manual_seed(seed)


def train_phases(config: TrainingConfig | None = None, progress: bool = False,
                 phases: Sequence[int] = (1, 2, 3)) -> TrainingResult:  # fmt: skip
    """Train one TD3 agent through ``phases`` (default 1, 2, 3) with Table 2's weights.

    Before each phase after the first the env's weights change (``set_weights``) and the replay
    buffer is re-weighted to them; the env is reset so no episode straddles two weightings.
    """
    config = config if config is not None else TrainingConfig()
    phases = tuple(phases)
    if not phases or any(p not in PHASES for p in phases):
        raise ValueError(f"phases must be a non-empty sequence of {sorted(PHASES)}, got {phases!r}")
    seed_everything(config.seed)
    env = SebicVecEnv(config.n_envs, config.env, seed=config.seed)
    env.set_weights(phases[0])
    model = make_model(config, env)
    buffer = model.replay_buffer
    assert isinstance(buffer, ReweightableReplayBuffer)
    results: list[PhaseResult] = []
    for k, phase in enumerate(phases):
        weights = RewardWeights.phase(phase)
        if k > 0:
            env.set_weights(weights)
            buffer.reweight(weights)
            model._last_obs = None  # reset the env at the next learn()
        pc = config.phases[phase - 1]
        callback = _PhaseCallback(phase, pc, config.n_envs)
        # The callback stops at the cap; the extra n_envs only keeps SB3's own limit out of the way.
        model.learn(total_timesteps=pc.max_strides + config.n_envs, callback=callback,
                    reset_num_timesteps=k == 0, progress_bar=progress)  # fmt: skip
        results.append(PhaseResult(phase, weights, callback.strides, callback.plateau, callback.episodes,
                                   callback.checkpoints))  # fmt: skip
    return TrainingResult(model, results, parameter_count(model))


def evaluate(policy: Any, config: EnvConfig, seeds: Sequence[int], weights: RewardWeights | int) -> list[float]:
    """Undiscounted returns of one episode per seed; ``policy(obs (1, 6)) -> actions (1, 6)``."""
    returns = []
    for seed in seeds:
        env = SebicVecEnv(1, config, seed=int(seed))
        env.set_weights(weights)
        obs = env.reset()
        ret, done = 0.0, False
        while not done:
            obs, reward, dones, _ = env.step(np.asarray(policy(obs), dtype=np.float32).reshape(1, -1))
            ret += float(reward[0])
            done = bool(dones[0])
        returns.append(ret)
    return returns
