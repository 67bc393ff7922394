"""The paper's three-phase TD3 training (section 2-4, Table 2): one agent, one replay buffer, three reward weightings.

- :class:`ReweightableReplayBuffer`: an SB3 :class:`ReplayBuffer` that also stores each transition's four
  reward terms (``R_s, R_f, R_v, R_e`` from the env's ``info``), so :meth:`~ReweightableReplayBuffer.reweight`
  can rewrite every stored reward for new weights, exactly as the env would have computed it.
- :class:`PhaseConfig` / :class:`TrainingConfig`: frozen settings (stride caps, plateau criterion, TD3).
- :func:`train_phases`: optionally warm-starts from the baseline (:mod:`sebic.rl.warm_start`), then
  trains phase 1, 2, 3 in sequence on a :class:`~sebic.rl.vec_env.SebicVecEnv`; between phases the
  env's weights change and the buffer is re-weighted. ``learning_starts`` (random warm-up) applies
  to a cold start's phase 1 only: the step counter carries over, so later phases never warm up
  again, and a warm start has none. With ``out_dir`` it logs, checkpoints and resumes
  (:class:`~sebic.rl.checkpoints.RunDirectory`).

One "stride" is one env step of one sub-env (SB3's ``num_timesteps``).
"""

from __future__ import annotations

import math
import numbers
import random
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import TD3
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.utils import set_random_seed
from tqdm.auto import tqdm

from sebic.model import serialisation
from sebic.model import validation as check
from sebic.optim import Gait, load_baseline
from sebic.rl.checkpoints import RunDirectory
from sebic.rl.env import EnvConfig
from sebic.rl.evaluation import evaluate_controller
from sebic.rl.policy import PolicyController, features_kwargs
from sebic.rl.rewards import PHASES, TERMS, RewardWeights
from sebic.rl.td3_bc import TD3BC, FeedbackReference
from sebic.rl.vec_env import SebicVecEnv
from sebic.rl.warm_start import WarmStartConfig, clone_actor, collect_demonstrations, warm_up_critics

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
        """Recompute every stored reward for ``weights`` (a phase, a :class:`RewardWeights` or four numbers)."""
        n = self.n_stored
        self.rewards[:n] = weighted_rewards(self.terms[:n], weights).astype(np.float32)


# ---- configuration --------------------------------------------------------------------------------


@dataclass(frozen=True)
class PhaseConfig:
    """Stopping rule of one phase.

    - ``max_strides``: the cap on the phase's strides.
    - Plateau: every ``patience`` strides (once ``window`` episodes of the phase have ended) the mean
      return of the last ``window`` episodes is compared with its value ``patience`` strides earlier;
      if it rose by less than ``tolerance`` and the phase has run ``min_strides``, the phase stops.
      ``tolerance=-math.inf`` disables it.
    """

    max_strides: int = 40_000
    window: int = 50
    patience: int = 5_000
    tolerance: float = 0.5
    min_strides: int = 20_000

    def __post_init__(self) -> None:
        object.__setattr__(self, "min_strides", check.integer("PhaseConfig", "min_strides", self.min_strides, 0))
        for name in ("max_strides", "window", "patience"):
            object.__setattr__(self, name, check.integer("PhaseConfig", name, getattr(self, name)))
        tol = self.tolerance
        if not isinstance(tol, numbers.Real) or isinstance(tol, bool) or math.isnan(tol) or tol == math.inf:
            raise ValueError(f"PhaseConfig.tolerance must be a real number (or -inf), got {tol!r}")
        object.__setattr__(self, "tolerance", float(tol))


@dataclass(frozen=True)
class TrainingConfig:
    """Settings of :func:`train_phases`.

    - ``phases``: one :class:`PhaseConfig` per phase 1, 2, 3 (the weights are Table 2's).
    - ``warm_start``: how to start from the baseline (:class:`~sebic.rl.warm_start.WarmStartConfig`);
      ``None`` is a cold start, with ``learning_starts`` random-action strides before phase 1.
    - ``net_arch``: hidden layers of the actor and of each of the twin critics (the paper's 256, 256).
    - ``n_envs``: sub-envs stepped in one batched simulator call; one gradient step per stride.
    - ``env``: the env's config (its ``phase`` / ``weights`` are overridden per phase). Training
      resets from visited impact states, as the paper does.
    - ``action_noise``: std of TD3's Gaussian exploration noise on the scaled action (0.05: the
      baseline's stride feedback survives it; 0.1 often falls, see the warm start).
    - ``eval_every`` / ``eval_strides``: every so many strides the deterministic policy runs
      ``eval_strides`` strides from the baseline's fixed point (:func:`~sebic.rl.evaluation.evaluate_controller`).
    - ``torch_threads``: threads for torch (1 is fastest for these small networks on 2 cores).
    - ``encoder``: a saved :class:`~sebic.rl.encoder.StateEncoder` (``.pt`` path): the networks then
      see the paper's 3-D code of the impact state (:class:`~sebic.rl.policy.EncodedImpactState`,
      saved inside the policy); ``None``: the 6-D impact state, normalised.
    - ``bc_alpha``: with a warm start, the actor is also pulled towards the baseline's stride
      feedback (:class:`~sebic.rl.td3_bc.TD3BC`, TD3+BC's ``alpha``; smaller pulls harder relative
      to Q). ``None``: plain TD3 after the warm start. Ignored for a cold start.
    """

    seed: int = 0
    phases: tuple[PhaseConfig, PhaseConfig, PhaseConfig] = (PhaseConfig(), PhaseConfig(), PhaseConfig())
    warm_start: WarmStartConfig | None = field(default_factory=WarmStartConfig)
    learning_starts: int = 1_000
    net_arch: tuple[int, ...] = (256, 256)
    n_envs: int = 4
    env: EnvConfig = field(default_factory=lambda: EnvConfig(reset_mode="visited"))
    buffer_size: int = 300_000
    batch_size: int = 256
    learning_rate: float = 3e-4
    gamma: float = 0.99
    tau: float = 0.005
    action_noise: float = 0.05
    eval_every: int = 5_000
    eval_strides: int = 100
    torch_threads: int = 1
    bc_alpha: float | None = 2.5
    encoder: str | None = None

    def __post_init__(self) -> None:
        if self.encoder is not None and not isinstance(self.encoder, str | Path):
            raise ValueError(f"TrainingConfig.encoder must be a path to a state encoder file, got {self.encoder!r}")
        if self.encoder is not None:
            object.__setattr__(self, "encoder", str(self.encoder))
        if self.bc_alpha is not None:
            alpha = self.bc_alpha
            if isinstance(alpha, bool) or not isinstance(alpha, numbers.Real) or not 0 < alpha < math.inf:
                raise ValueError(f"TrainingConfig.bc_alpha must be a positive number or None, got {alpha!r}")
            object.__setattr__(self, "bc_alpha", float(alpha))
        if isinstance(self.seed, bool) or not isinstance(self.seed, numbers.Integral):
            raise ValueError(f"TrainingConfig.seed must be an integer, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        phases = tuple(self.phases)
        if len(phases) != len(PHASES) or not all(isinstance(p, PhaseConfig) for p in phases):
            raise ValueError(f"TrainingConfig.phases must be {len(PHASES)} PhaseConfig, got {self.phases!r}")
        object.__setattr__(self, "phases", phases)
        if self.warm_start is not None and not isinstance(self.warm_start, WarmStartConfig):
            raise ValueError(f"TrainingConfig.warm_start must be a WarmStartConfig or None, got {self.warm_start!r}")
        object.__setattr__(
            self, "learning_starts", check.integer("TrainingConfig", "learning_starts", self.learning_starts, 0)
        )
        arch = tuple(self.net_arch)
        if not arch:
            raise ValueError("TrainingConfig.net_arch must have at least one hidden layer")
        object.__setattr__(self, "net_arch", tuple(check.integer("TrainingConfig", "net_arch", h) for h in arch))
        for name in ("n_envs", "buffer_size", "batch_size", "eval_every", "eval_strides", "torch_threads"):
            object.__setattr__(self, name, check.integer("TrainingConfig", name, getattr(self, name)))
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

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (JSON-ready; infinities stay floats)."""
        return serialisation.to_dict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainingConfig:
        """Inverse of :meth:`to_dict`; unknown or ill-typed entries raise ``ValueError`` naming them."""
        return serialisation.from_dict(cls, data)


# ---- results --------------------------------------------------------------------------------------


@dataclass
class PhaseResult:
    """One phase: ``strides`` used, whether it stopped on the ``plateau`` (else at the cap), its
    ``episodes`` (each a dict ``phase, end, return, length, R_s, R_f, R_v, R_e``: ``end`` is the
    agent's stride count when the episode ended, the rest sums over the episode's strides), the
    plateau ``checkpoints`` ``(strides, mean return)`` and the periodic ``evaluations`` (each the
    :meth:`~sebic.rl.evaluation.PolicyEvaluation.summary` of the deterministic policy plus ``end``)."""

    phase: int
    weights: RewardWeights
    strides: int
    plateau: bool
    episodes: list[dict[str, float]]
    checkpoints: list[tuple[int, float]]
    evaluations: list[dict[str, Any]] = field(default_factory=list)
    seconds: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "phase": self.phase,
            "weights": self.weights.as_array().tolist(),
            "strides": self.strides,
            "plateau": self.plateau,
            "episodes": self.episodes,
            "checkpoints": [list(c) for c in self.checkpoints],
            "evaluations": self.evaluations,
            "seconds": self.seconds,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PhaseResult:
        return cls(
            int(data["phase"]),
            RewardWeights.of(data["weights"]),
            int(data["strides"]),
            bool(data["plateau"]),
            list(data["episodes"]),
            [(int(a), float(b)) for a, b in data["checkpoints"]],
            list(data.get("evaluations", [])),
            float(data.get("seconds", 0.0)),
        )


@dataclass
class TrainingResult:
    """The trained ``model`` (its ``replay_buffer`` re-weighted to the last phase), one :class:`PhaseResult`
    per phase, the network size, the warm start's report (``None`` for a cold start) and timings:
    ``seconds`` (wall time of this call, resumed parts excluded), ``sim_seconds`` (time inside the
    env's step, i.e. simulating and scoring strides)."""

    model: TD3
    phases: list[PhaseResult]
    parameters: int
    warm_start: dict[str, Any] | None = None
    seconds: float = 0.0
    sim_seconds: float = 0.0
    best_policy: Path | None = None

    @property
    def episodes(self) -> list[dict[str, float]]:
        """Every phase's episode log, in order."""
        return [ep for p in self.phases for ep in p.episodes]

    def summary(self) -> dict[str, Any]:
        """JSON-ready: per-phase strides, plateau, episodes, final evaluation; warm start; timings."""
        return {
            "parameters": self.parameters,
            "paper_parameters": PAPER_PARAMETERS,
            "warm_start": self.warm_start,
            "seconds": self.seconds,
            "sim_seconds": self.sim_seconds,
            "sim_share": self.sim_seconds / self.seconds if self.seconds > 0 else math.nan,
            "phases": [p.to_dict() for p in self.phases],
        }


def parameter_count(model: TD3) -> int:
    """Trainable parameters of the actor and the twin critics (not their target copies).

    With ``net_arch=[256, 256]``, 6-D observations and actions: actor ``(6*256+256) + (256*256+256) +
    (256*6+6) = 69,126``, each critic ``(12*256+256) + (256*256+256) + (256+1) = 69,377``, in all
    207,880. The paper reports about 136,500, close to one actor plus one critic (138,503); it does
    not say what it counted. The input normalisation has no trainable parameters.
    """
    modules = [model.policy.actor, model.policy.critic]
    return sum(p.numel() for m in modules for p in m.parameters() if p.requires_grad)


def mlp_parameter_count(n_in: int, hidden: Sequence[int], n_out: int) -> int:
    """Weights and biases of a fully connected net ``n_in -> hidden... -> n_out``."""
    sizes = [n_in, *hidden, n_out]
    return sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:], strict=True))


# ---- training -------------------------------------------------------------------------------------


class _PhaseCallback(BaseCallback):
    """Logs episodes (per-term sums), evaluates periodically, stops the phase on its plateau or cap."""

    def __init__(
        self, phase: int, config: TrainingConfig, gait: Gait, bar: tqdm | None, best_path: Path | None
    ) -> None:
        super().__init__()
        self.phase = phase
        self.training = config
        self.config = config.phases[phase - 1]
        self.gait = gait
        self.bar = bar
        self.best_path = best_path
        self.best_return = -math.inf
        self.start = 0
        self.episodes: list[dict[str, float]] = []
        self.checkpoints: list[tuple[int, float]] = []
        self.evaluations: list[dict[str, Any]] = []
        self.plateau = False
        self._acc = [self._empty() for _ in range(config.n_envs)]
        self._next_check = self.config.patience
        self._next_eval = config.eval_every

    @staticmethod
    def _empty() -> dict[str, float]:
        return {"return": 0.0, "length": 0, **{name: 0.0 for name in TERMS}}

    @property
    def strides(self) -> int:
        return self.num_timesteps - self.start

    def _on_training_start(self) -> None:
        self.start = self.model.num_timesteps
        self.evaluate()  # the policy the phase starts from

    def _on_step(self) -> bool:
        rewards, dones, infos = self.locals["rewards"], self.locals["dones"], self.locals["infos"]
        if self.bar is not None:
            self.bar.update(len(infos))
        for i, info in enumerate(infos):
            acc = self._acc[i]
            acc["return"] += float(rewards[i])
            acc["length"] += 1
            for name in TERMS:
                acc[name] += float(info[name])
            if dones[i]:
                episode = {"phase": self.phase, "end": self.num_timesteps, **acc}
                self.episodes.append(episode)
                self._acc[i] = self._empty()
                for key in ("return", "length", *TERMS):
                    self.logger.record_mean(f"episode/{key}", episode[key])
        if self.strides >= self._next_eval:
            self._next_eval += self.training.eval_every
            self.evaluate()
        if self.strides >= self._next_check:
            self._next_check += self.config.patience
            if len(self.episodes) >= self.config.window:
                mean = float(np.mean([ep["return"] for ep in self.episodes[-self.config.window :]]))
                previous = self.checkpoints[-1][1] if self.checkpoints else None
                self.checkpoints.append((self.strides, mean))
                if self.bar is not None:
                    self.bar.set_postfix(phase=self.phase, mean_return=f"{mean:.2f}")
                if (
                    previous is not None
                    and mean - previous < self.config.tolerance
                    and self.strides >= self.config.min_strides
                ):
                    self.plateau = True
                    return False
        return self.strides < self.config.max_strides

    def evaluate(self) -> dict[str, Any]:
        """Run the deterministic policy from the fixed point; keep it if it is the phase's best so far."""
        controller = PolicyController(self.model.policy, self.gait.leg.actuation.bounds)
        ev = evaluate_controller(
            controller,
            self.training.eval_strides,
            gait=self.gait,
            v_ref=self.training.env.v_ref,
            weights=RewardWeights.phase(self.phase),
        )
        self.model.policy.set_training_mode(False)
        row = {"phase": self.phase, "end": self.num_timesteps, **ev.summary()}
        self.evaluations.append(row)
        for key in ("mean_return", "mean_velocity", "effort", "stance_fraction"):
            self.logger.record(f"eval/{key}", row[key])
        score = float(np.sum(ev.returns))  # a fall scores its few strides only
        if score > self.best_return:
            self.best_return = score
            if self.best_path is not None:
                controller.meta = {"phase": self.phase, "end": self.num_timesteps, "evaluation": ev.summary()}
                controller.save(self.best_path)
        return row


def make_model(config: TrainingConfig, env: SebicVecEnv) -> TD3BC:
    """The TD3 agent of ``config`` on ``env``, with a :class:`ReweightableReplayBuffer` and the input
    normalisation :class:`~sebic.rl.policy.ImpactStateFeatures` around the env gait's fixed point.

    With a warm start and ``bc_alpha`` its actor loss has the pull towards the env gait's stride
    feedback (:class:`~sebic.rl.td3_bc.TD3BC`); otherwise it is SB3's TD3.
    """
    n_actions = env.action_space.shape[0]
    gait = env.envs[0].gait
    reference = None
    if config.warm_start is not None and config.bc_alpha is not None:
        reference = FeedbackReference(gait.controller())
    noise = None
    if config.action_noise > 0:
        noise = NormalActionNoise(np.zeros(n_actions), config.action_noise * np.ones(n_actions))
    learning_starts = 0 if config.warm_start is not None else config.learning_starts
    return TD3BC(
        "MlpPolicy",
        env,
        bc_alpha=config.bc_alpha or 2.5,
        bc_reference=reference,
        learning_rate=config.learning_rate,
        buffer_size=config.buffer_size,
        learning_starts=learning_starts,
        batch_size=config.batch_size,
        tau=config.tau,
        gamma=config.gamma,
        train_freq=1,
        gradient_steps=-1,
        action_noise=noise,
        replay_buffer_class=ReweightableReplayBuffer,
        policy_kwargs={
            "net_arch": {"pi": list(config.net_arch), "qf": list(config.net_arch)},
            **features_kwargs(gait.impact_state, encoder=config.encoder),
        },
        seed=config.seed,
        device="cpu",
        verbose=0,
    )


def seed_everything(seed: int) -> None:
    """Seed Python, NumPy and torch (SB3's :func:`set_random_seed` plus ``torch.manual_seed``)."""
    random.seed(seed)
    set_random_seed(seed)
    th.manual_seed(seed)


def _warm_start(model: TD3, env: SebicVecEnv, gait: Gait, config: TrainingConfig, bar: tqdm | None) -> dict:
    ws = config.warm_start
    assert ws is not None
    demos = collect_demonstrations(model, env, gait.controller(), ws, seed=config.seed, progress=bar)
    clone = clone_actor(model, demos, ws, seed=config.seed)
    critic = warm_up_critics(model, ws.critic_steps)
    env.sim_seconds = 0.0  # the demonstrations are reported on their own
    return {
        "config": ws.to_dict(),
        "demonstrations": {
            "strides": demos.strides,
            "episodes": demos.episodes,
            "terminations": demos.terminations,
            "seconds": demos.seconds,
        },
        "clone": asdict(clone),
        "critic": asdict(critic),
    }


def train_phases(
    config: TrainingConfig | None = None,
    progress: bool = False,
    phases: Sequence[int] = (1, 2, 3),
    *,
    gait: Gait | None = None,
    out_dir: str | Path | None = None,
) -> TrainingResult:
    """Train one TD3 agent through ``phases`` (default 1, 2, 3) with Table 2's weights.

    ``gait`` (default: the shipped baseline) is the env's gait and, when ``config.warm_start`` is
    set, the source of the warm start (its LQR stride feedback). Before each phase after the
    first the env's weights change and the replay buffer is re-weighted to them; the env is reset
    so no episode straddles two weightings.

    ``out_dir`` (optional) receives ``config.json``, the checkpoint of every finished stage (warm
    start, phases: ``model.zip``, ``buffer.pkl``, RNG states, ``result.json``), ``episodes.csv``,
    ``evaluations.csv``, SB3 CSV and TensorBoard logs in ``logs/``, each phase's best evaluated
    policy (``phaseK/best_policy.pt``), ``policy.pt`` (the last phase's best) and
    ``training.json``. Calling again with the same ``out_dir`` and config resumes after the last
    finished stage (same numbers as an uninterrupted run); a different config is refused.
    """
    config = config if config is not None else TrainingConfig()
    if not isinstance(config, TrainingConfig):
        raise ValueError(f"config must be a TrainingConfig, got {type(config).__name__}")
    phases = tuple(phases)
    if not phases or any(isinstance(p, bool) or p not in PHASES for p in phases) or list(phases) != sorted(set(phases)):
        raise ValueError(f"phases must be increasing, distinct values of {sorted(PHASES)}, got {phases!r}")
    gait = gait if gait is not None else load_baseline()
    t_start = time.perf_counter()
    th.set_num_threads(config.torch_threads)
    seed_everything(config.seed)
    run = RunDirectory(out_dir, config, phases, gait) if out_dir is not None else None
    env = SebicVecEnv(config.n_envs, config.env, seed=config.seed, gait=gait)
    env.set_weights(phases[0])
    caps = sum(config.phases[p - 1].max_strides for p in phases)
    demo = config.warm_start.demo_strides if config.warm_start is not None else 0
    bar = tqdm(total=caps + demo, unit="stride", desc="sebic train", disable=not progress, dynamic_ncols=True)
    results: list[PhaseResult] = []
    warm: dict[str, Any] | None = None
    model: TD3 | None = None
    resumed = run.resume(env) if run is not None else None
    if resumed is not None:
        model, results, warm = resumed
        bar.update(demo + sum(r.strides for r in results))
        bar.total -= sum(config.phases[r.phase - 1].max_strides - r.strides for r in results)
    else:
        model = make_model(config, env)
        if config.warm_start is not None:
            bar.set_description("sebic train: warm start")
            warm = _warm_start(model, env, gait, config, bar)
            if run is not None:
                run.save_stage("warm", model, env, {"warm_start": warm})
    buffer = model.replay_buffer
    assert isinstance(buffer, ReweightableReplayBuffer)
    done = {r.phase for r in results}
    for phase in phases:
        if phase in done:
            continue
        t_phase = time.perf_counter()
        weights = RewardWeights.phase(phase)
        env.set_weights(weights)
        buffer.reweight(weights)
        model._last_obs = None  # reset the env at the next learn()
        first = model.num_timesteps == 0
        best = run.path / f"phase{phase}" / "best_policy.pt" if run is not None else None
        bar.set_description(f"sebic train: phase {phase}")
        if run is not None:
            model.set_logger(configure(str(run.path / "logs" / f"phase{phase}"), ["csv", "tensorboard"]))
        callback = _PhaseCallback(phase, config, gait, bar if progress else None, best)
        pc = config.phases[phase - 1]
        # The callback stops at the cap; the extra n_envs only keeps SB3's own limit out of the way.
        model.learn(
            total_timesteps=pc.max_strides + config.n_envs, callback=callback, reset_num_timesteps=first, log_interval=4
        )
        if not callback.evaluations or callback.evaluations[-1]["end"] != model.num_timesteps:
            callback.evaluate()  # the phase's final policy
        bar.total -= pc.max_strides - callback.strides
        bar.refresh()
        result = PhaseResult(
            phase,
            weights,
            callback.strides,
            callback.plateau,
            callback.episodes,
            callback.checkpoints,
            callback.evaluations,
            time.perf_counter() - t_phase,
        )
        results.append(result)
        if run is not None:
            run.save_stage(f"phase{phase}", model, env, {"result": result.to_dict()})
            run.write_logs(results)
    bar.close()
    out = TrainingResult(model, results, parameter_count(model), warm, time.perf_counter() - t_start, env.sim_seconds)
    if run is not None:
        out.best_policy = run.finish(out)
    return out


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
