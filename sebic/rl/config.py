"""Configuration and result types of three-phase training (:func:`sebic.rl.training.train_phases`),
with its optional fourth stage, the push stage (:class:`PushStage`)."""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from stable_baselines3 import TD3

from sebic.control.episode import ScoringRules
from sebic.control.rewards import PHASES, PUSH_WEIGHTS, TERMS, RewardWeights
from sebic.model import serialisation
from sebic.model import validation as check
from sebic.profiles import Profile
from sebic.rl.env import EnvConfig
from sebic.rl.pushes import PushDistribution
from sebic.rl.warm_start import WarmStartConfig

#: The paper's network size (actor and critics), for comparison with the trained model's parameter count.
PAPER_PARAMETERS = 136_500
#: Upper bounds of :class:`TrainingConfig`'s sizes (sane values are far below).
MAX_N_ENVS = 1024
MAX_EVAL_STRIDES = 100_000
#: Bytes of one stored transition: SB3's ReplayBuffer (float32 observation and next observation (6 each),
#: action (6), reward, done, timeout) plus the float64 reward terms (5, R_r included) of
#: :class:`~sebic.rl.replay.ReweightableReplayBuffer`: ``4 * (6 + 6 + 6 + 3) + 8 * 5 = 124``.
TRANSITION_BYTES = 4 * (6 + 6 + 6 + 3) + 8 * len(TERMS)
#: Bytes of one visited impact state kept by a sub-env for ``reset_mode="visited"`` (6 float64).
VISITED_BYTES = 6 * 8
#: The environment variable that overrides :func:`memory_cap` (bytes).
MEMORY_CAP_ENV = "SEBIC_MAX_BUFFER_BYTES"
#: The fixed part of the default cap: 8 GiB.
DEFAULT_MEMORY_CAP = 8 * 2**30


def memory_cap() -> int:
    """The largest replay buffer plus visited-state memory (bytes) a :class:`TrainingConfig` may ask for.

    ``$SEBIC_MAX_BUFFER_BYTES`` when set (an integer), else the smaller of 8 GiB and half the
    machine's physical RAM (``os.sysconf``; 8 GiB where that is unavailable).
    """
    override = os.environ.get(MEMORY_CAP_ENV)
    if override is not None:
        try:
            return check.integer("environment", MEMORY_CAP_ENV, int(override))
        except ValueError:
            raise ValueError(f"${MEMORY_CAP_ENV} must be a positive integer (bytes), got {override!r}") from None
    try:
        ram = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return DEFAULT_MEMORY_CAP
    return min(DEFAULT_MEMORY_CAP, ram // 2) if ram > 0 else DEFAULT_MEMORY_CAP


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
        tol = check.real("PhaseConfig", "tolerance", self.tolerance, low=-math.inf, low_open=False)
        object.__setattr__(self, "tolerance", tol)


#: The push stage's phase number (it runs after the paper's phases 1, 2, 3).
PUSH_PHASE = 4
#: The push stage's TD3+BC references (:class:`PushStage` ``anchor``).
ANCHORS: tuple[str, ...] = ("policy", "baseline")


@dataclass(frozen=True)
class PushStage:
    """The optional fourth training stage: phase 3's task under random hip pushes, rewarding the
    return to the nominal gait.

    - ``weights``: ``(w_s, w_f, w_v, w_e, w_r)``, default :data:`~sebic.control.rewards.PUSH_WEIGHTS`
      ``(1, 0, 4, 1, 2)``: phase 3's plus the recovery term R_r
      (:func:`~sebic.control.rewards.recovery_term`) with ``w_r = 2``.
    - ``pushes``: each episode's push (:class:`~sebic.rl.pushes.PushDistribution`; by default 80 %
      of the episodes are pushed, covering the paper's Table 3 cases).
    - ``stopping``: the stage's stopping rule (:class:`PhaseConfig`; default at most 20000 strides,
      the plateau test from 10000 on).
    - ``anchor``: the TD3+BC reference of a warm-started run during the stage: ``"policy"`` (default)
      a frozen copy of phase 3's best policy, ``"baseline"`` the warm start's stride feedback as in
      phases 1-3 (:mod:`sebic.rl.push_stage`).
    - ``bc_alpha``: TD3+BC's ``alpha`` during the stage (``None``: the config's ``bc_alpha``); smaller
      holds the policy closer to its reference.
    - ``eval_every``: strides between the stage's evaluations (default 1000; ``None``: the config's
      ``eval_every``). TD3's policy wanders from one evaluation to the next (in phase 3 of the
      shipped realisable run over E_t 18.1-20.8 and ground friction 0.80-0.90), so the best
      evaluated policy is only as good as the evaluations are frequent.

    The stage's periodic evaluations also run the policy under the paper's Table 3 pushes in both
    directions (:func:`~sebic.rl.pushes.evaluate_under_pushes`); its best policy is the one with the
    largest summed return over the undisturbed and the pushed runs.
    """

    weights: RewardWeights = field(default_factory=lambda: RewardWeights(*PUSH_WEIGHTS))
    pushes: PushDistribution = field(default_factory=PushDistribution)
    stopping: PhaseConfig = field(default_factory=lambda: PhaseConfig(max_strides=20_000, min_strides=10_000))
    anchor: str = "policy"
    bc_alpha: float | None = None
    eval_every: int | None = 1000

    def __post_init__(self) -> None:
        if self.eval_every is not None:
            object.__setattr__(self, "eval_every", check.integer("PushStage", "eval_every", self.eval_every, 1))
        object.__setattr__(self, "weights", RewardWeights.of(self.weights))
        check.choice("PushStage", "anchor", self.anchor, ANCHORS)
        if self.bc_alpha is not None:
            object.__setattr__(self, "bc_alpha", check.positive("PushStage", "bc_alpha", self.bc_alpha))
        if not isinstance(self.pushes, PushDistribution):
            raise ValueError(f"PushStage.pushes must be a PushDistribution, got {type(self.pushes).__name__}")
        if not isinstance(self.stopping, PhaseConfig):
            raise ValueError(f"PushStage.stopping must be a PhaseConfig, got {type(self.stopping).__name__}")


@dataclass(frozen=True)
class TrainingConfig:
    """Settings of :func:`train_phases`.

    - ``phases``: one :class:`PhaseConfig` per phase 1, 2, 3 (the weights are Table 2's).
    - ``warm_start``: how to start from the baseline (:class:`~sebic.rl.warm_start.WarmStartConfig`);
      ``None`` is a cold start, with ``learning_starts`` random-action strides before phase 1.
    - ``net_arch``: hidden layers of the actor and of each of the twin critics (the paper's 256, 256).
    - ``n_envs``: sub-envs stepped in one batched simulator call; one gradient step per stride.
    - ``updates_per_step``: gradient steps after each batched step of the ``n_envs`` sub-envs
      (SB3's ``gradient_steps``); ``None``, the default, is one per stride (``n_envs``). Fewer
      updates per stride with more sub-envs trade learner time for simulation (``bench training``).
    - ``env``: the env's config (its ``phase`` / ``weights`` are overridden per phase). Training
      resets from visited impact states, as the paper does.
    - ``action_noise``: std of TD3's Gaussian exploration noise on the scaled action (0.05: the
      baseline's stride feedback survives it; 0.1 often falls, see the warm start).
    - ``eval_every`` / ``eval_strides``: every so many strides the deterministic policy runs
      ``eval_strides`` strides from the baseline's fixed point (:func:`~sebic.control.evaluation.evaluate_controller`).
    - ``torch_threads``: threads for torch (1 is fastest for these small networks on 2 cores).
    - ``encoder``: a saved :class:`~sebic.rl.encoder.StateEncoder` (``.pt`` path): the networks then
      see the paper's 3-D code of the impact state (:class:`~sebic.rl.policy.EncodedImpactState`,
      saved inside the policy); ``None``: the 6-D impact state, normalised.
    - ``bc_alpha``: with a warm start, the actor is also pulled towards the baseline's stride
      feedback (:class:`~sebic.rl.td3_bc.TD3BC`, TD3+BC's ``alpha``; smaller pulls harder relative
      to Q). ``None``: plain TD3 after the warm start. Ignored for a cold start.
    - ``push``: the optional push stage, trained after phase 3 as phase 4 (:class:`PushStage`);
      ``None`` (the default, the paper's training) has none.
    - ``speed_family``: with ``env.v_ref_range`` (a speed-conditioned policy), the speed family
      (a ``sebic family`` JSON path) whose gain schedule warm-starts, anchors and starts the
      episodes (:mod:`sebic.rl.speed_schedule`); ``None``: the one shipped for the gait's profile.

    Bounds: ``n_envs <= 1024`` (:data:`MAX_N_ENVS`), ``eval_strides <= 100000``
    (:data:`MAX_EVAL_STRIDES`), and the memory the run allocates up front, :meth:`memory_bytes`
    (the replay buffer's ``buffer_size`` transitions of :data:`TRANSITION_BYTES` each, plus every
    sub-env's ``env.visited_capacity`` visited states), must not exceed :func:`memory_cap` (8 GiB or
    half the RAM, ``$SEBIC_MAX_BUFFER_BYTES`` overrides): a ``ValueError`` naming the fields and the
    estimate is raised on construction, before anything is allocated or written.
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
    updates_per_step: int | None = None
    bc_alpha: float | None = 2.5
    encoder: str | None = None
    push: PushStage | None = None
    speed_family: str | None = None

    def __post_init__(self) -> None:
        if self.speed_family is not None:
            if not isinstance(self.speed_family, str | Path):
                raise ValueError(
                    f"TrainingConfig.speed_family must be a path to a speed family file, got {self.speed_family!r}"
                )
            object.__setattr__(self, "speed_family", str(self.speed_family))
        if self.push is not None and not isinstance(self.push, PushStage):
            raise ValueError(f"TrainingConfig.push must be a PushStage or None, got {type(self.push).__name__}")
        if self.encoder is not None and not isinstance(self.encoder, str | Path):
            raise ValueError(f"TrainingConfig.encoder must be a path to a state encoder file, got {self.encoder!r}")
        if self.encoder is not None:
            object.__setattr__(self, "encoder", str(self.encoder))
        if self.bc_alpha is not None:
            object.__setattr__(self, "bc_alpha", check.real("TrainingConfig", "bc_alpha", self.bc_alpha, low=0.0))
        object.__setattr__(self, "seed", check.integer("TrainingConfig", "seed", self.seed, 0))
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
        if self.updates_per_step is not None:
            steps = check.integer("TrainingConfig", "updates_per_step", self.updates_per_step)
            object.__setattr__(self, "updates_per_step", steps)
        for name in ("n_envs", "buffer_size", "batch_size", "eval_every", "eval_strides", "torch_threads"):
            object.__setattr__(self, name, check.integer("TrainingConfig", name, getattr(self, name)))
        for name, high in (("n_envs", MAX_N_ENVS), ("eval_strides", MAX_EVAL_STRIDES)):
            if getattr(self, name) > high:
                raise ValueError(f"TrainingConfig.{name} must be at most {high}, got {getattr(self, name)}")
        if not isinstance(self.env, EnvConfig):
            raise ValueError(f"TrainingConfig.env must be an EnvConfig, got {type(self.env).__name__}")
        need, cap = self.memory_bytes(), memory_cap()
        if need > cap:
            raise ValueError(
                f"TrainingConfig.buffer_size = {self.buffer_size} with n_envs = {self.n_envs} and "
                f"env.visited_capacity = {self.env.visited_capacity} needs an estimated {need / 2**30:.3g} GiB "
                f"(replay buffer {self._buffer_bytes() / 2**30:.3g} GiB at {TRANSITION_BYTES} bytes per transition, "
                f"visited states {self._visited_bytes() / 2**30:.3g} GiB), above the cap of {cap / 2**30:.3g} GiB "
                f"(half the RAM or 8 GiB; ${MEMORY_CAP_ENV} overrides): lower buffer_size"
            )
        for name, high in (("learning_rate", math.inf), ("gamma", 1.0), ("tau", 1.0)):
            object.__setattr__(
                self,
                name,
                check.real("TrainingConfig", name, getattr(self, name), low=0.0, high=high, high_open=high == math.inf),
            )
        object.__setattr__(
            self,
            "action_noise",
            check.real("TrainingConfig", "action_noise", self.action_noise, low=0.0, low_open=False),
        )

    @property
    def stages(self) -> tuple[int, ...]:
        """The phases this config trains by default: 1, 2, 3 and, with a push stage, 4."""
        return (*PHASES, PUSH_PHASE) if self.push is not None else tuple(PHASES)

    def stage_config(self, phase: int) -> PhaseConfig:
        """The stopping rule of ``phase`` (1-3: ``phases``; 4: the push stage's)."""
        if phase == PUSH_PHASE and self.push is not None:
            return self.push.stopping
        return self.phases[phase - 1]

    def stage_weights(self, phase: int) -> RewardWeights:
        """The reward weights of ``phase`` (1-3: Table 2's; 4: the push stage's)."""
        if phase == PUSH_PHASE and self.push is not None:
            return self.push.weights
        return RewardWeights.phase(phase)

    @property
    def evaluation_rules(self) -> ScoringRules:
        """The rules of training's periodic evaluations: the env's failed-stride R_s and speed scale but
        no limit, so an evaluation reports a policy's friction demand rather than ending on it."""
        return ScoringRules(failed_survival=self.env.failed_survival, speed_scale=self.env.speed_scale)

    def _buffer_bytes(self) -> int:
        # SB3 keeps buffer_size // n_envs rows (at least one) of n_envs transitions each.
        return max(self.buffer_size // self.n_envs, 1) * self.n_envs * TRANSITION_BYTES

    def _visited_bytes(self) -> int:
        return self.n_envs * self.env.visited_capacity * VISITED_BYTES

    def memory_bytes(self) -> int:
        """Estimated bytes allocated up front: the replay buffer (as SB3 sizes it, plus the reward
        terms) and the sub-envs' visited-state buffers. Networks and optimisers are not counted."""
        return self._buffer_bytes() + self._visited_bytes()

    def for_profile(self, profile: Profile) -> TrainingConfig:
        """This config with ``profile``'s gait in its env: its ``v_ref`` and, when the env sets no
        friction limit of its own, the profile's (``max_friction`` and ``friction``), so a stride
        that needs more friction than the profile's gait allows ends the episode as a slip. The
        paper profile has no limit: its config is unchanged but for ``v_ref``."""
        spec = profile.gait
        env = dataclasses.replace(self.env, v_ref=spec.v_ref)
        if math.isinf(env.max_friction) and math.isfinite(spec.max_friction):
            env = dataclasses.replace(env, max_friction=spec.max_friction, friction=spec.friction)
        return dataclasses.replace(self, env=env)

    @classmethod
    def default_for(cls, profile: Profile) -> TrainingConfig:
        """``profile``'s default training (``sebic train --profile NAME`` without ``--config``): its
        shipped config file (:meth:`~sebic.profiles.Profile.training_path`) or, for a profile without
        one, the library's defaults; either with the profile's gait (:meth:`for_profile`)."""
        path = profile.training_path()
        return (cls() if path is None else serialisation.load(cls, path)).for_profile(profile)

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
    ``episodes`` (each a dict ``phase, end, return, length, R_s, R_f, R_v, R_e, R_r``: ``end`` is the
    agent's stride count when the episode ended, the rest sums over the episode's strides), the
    plateau ``checkpoints`` ``(strides, mean return)`` and the periodic ``evaluations`` (each the
    :meth:`~sebic.control.evaluation.PolicyEvaluation.summary` of the deterministic policy plus ``end``);
    for the push stage, ``recovery``: the record of its R_r target (:func:`~sebic.rl.push_stage.own_cycle`);
    ``skipped``: phase 1 was not trained because the warm start's clone already held its maximum
    (:attr:`~sebic.rl.warm_start.WarmStartConfig.skip_held_phase1`)."""

    phase: int
    weights: RewardWeights
    strides: int
    plateau: bool
    episodes: list[dict[str, float]]
    checkpoints: list[tuple[int, float]]
    evaluations: list[dict[str, Any]] = field(default_factory=list)
    seconds: float = 0.0
    recovery: dict[str, Any] | None = None
    skipped: bool = False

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
            **({"recovery": self.recovery} if self.recovery is not None else {}),
            **({"skipped": True} if self.skipped else {}),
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
            data.get("recovery"),
            bool(data.get("skipped", False)),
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
    #: What bounded the run's strides: each phase's ``max_strides`` and the warm start's demonstration
    #: strides, requested and as capped (:func:`sebic.rl.training.demo_strides`).
    limits: dict[str, Any] = field(default_factory=dict)

    @property
    def episodes(self) -> list[dict[str, float]]:
        """Every phase's episode log, in order."""
        return [ep for p in self.phases for ep in p.episodes]

    @property
    def warm_start_seconds(self) -> float:
        """Wall time (s) of the warm start's demonstrations, actor cloning and critic warm-up; 0 cold."""
        warm = self.warm_start or {}
        return sum(float(warm.get(part, {}).get("seconds", 0.0)) for part in ("demonstrations", "clone", "critic"))

    @property
    def demo_strides(self) -> int:
        """The warm start's demonstration strides (0 for a cold start)."""
        return int((self.warm_start or {}).get("demonstrations", {}).get("strides", 0))

    def summary(self) -> dict[str, Any]:
        """JSON-ready: per-phase strides, plateau, episodes, final evaluation; warm start; timings."""
        return {
            "parameters": self.parameters,
            "paper_parameters": PAPER_PARAMETERS,
            "warm_start": self.warm_start,
            "seconds": self.seconds,
            "sim_seconds": self.sim_seconds,
            "sim_share": self.sim_seconds / self.seconds if self.seconds > 0 else math.nan,
            "limits": self.limits,
            "phases": [p.to_dict() for p in self.phases],
        }
