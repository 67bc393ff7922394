"""``SebicEnv``: the one-legged hopper as a Gymnasium environment, one step per stride.

The agent acts once per stride, at touchdown: it reads the impact state and chooses the two
Gaussian foot-force pulses of the coming stance (paper sections 2-2 to 2-4). The simulator
(:meth:`sebic.model.Leg.stride`) then runs to the next touchdown, where the reward is computed
(:mod:`sebic.control.rewards`) and the next decision is due.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sebic.control.episode import FRICTION_MEASURES, EpisodeProgress, ScoringRules, score_stride
from sebic.control.rewards import FAILED_SURVIVAL, RewardWeights
from sebic.model import ACTION_NAMES, IMPACT_NAMES, STATE_SCALE, HipDisturbance, Leg, StrideResult
from sebic.model import validation as check
from sebic.optim import Gait, load_baseline
from sebic.optim.gain_schedule import GainSchedule
from sebic.rl.pushes import PushDistribution, describe
from sebic.rl.residual import RESIDUAL_HIGH, ResidualAction

#: Names of the observation's entries: the impact state's (:data:`sebic.model.IMPACT_NAMES`).
OBSERVATION_NAMES: tuple[str, ...] = IMPACT_NAMES
#: Observation box half-widths: angles (rad), joint rates (rad/s), hip velocity (m/s).
OBSERVATION_HIGH = np.array([2 * np.pi, 2 * np.pi, 200.0, 200.0, 50.0, 50.0], dtype=np.float32)
#: Default reset noise (standard deviations, rad, rad, rad/s, rad/s, m/s, m/s): half the stride
#: feedback's "acceptable" deviations (``sebic.optim.stride_feedback.STATE_SCALE``).
DEFAULT_RESET_NOISE: tuple[float, ...] = tuple(float(x) for x in 0.5 * STATE_SCALE)
RESET_MODES = ("baseline", "visited")
#: Upper bounds of :class:`EnvConfig`'s sizes: an episode of 100000 strides is about 11 hours of
#: hopping; a million visited states are 48 MB per sub-env (allocated up front).
MAX_EPISODE_STRIDES = 100_000
MAX_VISITED_CAPACITY = 1_000_000
#: Observation kinds: the 6-D impact state, or it and the episode's reference speed (7-D).
OBSERVATIONS = ("impact", "impact_speed")
#: Half-width of the speed-conditioned observation's last entry, the reference speed (m/s).
V_REF_HIGH = 50.0


@dataclass(frozen=True)
class EnvConfig:
    """Settings of :class:`SebicEnv`.

    - ``v_ref`` (m/s): reference speed of the speed term R_v.
    - ``phase``: training phase 1, 2 or 3, whose Table-2 weights set the reward; ``weights``
      (a :class:`RewardWeights` or four numbers), when given, overrides it.
    - ``max_strides``: the episode is truncated after this many strides. The paper ends a stable
      episode after a fixed number of strides ``d`` without giving it; 30 strides of the baseline
      gait are about 18 m and 12 s (the foot passes 1 m in the second stride).
    - ``reset_mode``: ``"baseline"`` starts at the shipped baseline's fixed point plus Gaussian
      noise; ``"visited"`` starts at a uniformly drawn impact state of an earlier ok stride
      (falling back to ``"baseline"`` while none is stored), as the paper does.
    - ``reset_noise``: standard deviations (6,) of the start-state noise, in observation order
      (rad, rad, rad/s, rad/s, m/s, m/s); zeros start exactly at the fixed point.
    - ``f_v_limit`` (N s): an episode terminates when a stride's ``int f_v dt`` (the virtual hip
      surface's push, the stability penalty) exceeds this; ``math.inf`` disables the check. The
      default, 5 N s, is about 70 ms of the full body weight (69 N) resting on the surface
      (``R_s`` = 0.33 there): the leg has collapsed.
    - ``max_friction``: an episode terminates when a stride's friction demand of kind
      ``friction`` (``"contact"`` or ``"ground"``, :func:`~sebic.control.episode.friction_demand`)
      exceeds this: the foot would slip on a ground of that friction coefficient. ``math.inf``
      (the paper's reward, the default) disables it; the realisable profile sets 0.8 on the ground's
      own force.
    - ``failed_survival``: R_s of a stride that fails (:data:`~sebic.control.rewards.FAILED_SURVIVAL`):
      ``"zero"`` (the default) or ``"partial"``, its partial ``2 / (int f_v dt + 1)``, the rule the
      shipped paper-profile policy was trained under.
    - ``visited_capacity``: the number of most recent visited impact states kept for
      ``reset_mode="visited"`` (a ring buffer, allocated up front). ``max_strides`` is at most
      :data:`MAX_EPISODE_STRIDES`, ``visited_capacity`` at most :data:`MAX_VISITED_CAPACITY`.
    - ``v_ref_range`` (m/s): ``(low, high)`` to condition the policy on speed: each reset draws the
      episode's reference speed uniformly from it (the env's ``np_random``, before the start state),
      R_v measures against it, and the observation gains it as a seventh entry. ``None`` (the
      default): every episode's reference is ``v_ref``.
    - ``speed_scale`` (m/s): the speed error's unit in R_v, ``exp(-((v - v_ref) / speed_scale)^2)``;
      1 (the default) is the paper's, under which a speed 0.3 m/s off still earns 91 % of R_v.
    - ``observation``: ``"impact"``, the 6-D impact state, or ``"impact_speed"``, the impact state
      and the episode's reference speed (7-D); set to ``"impact_speed"`` when ``v_ref_range`` is given
      and refused without it.
    - ``disturbance``: an optional horizontal push at the hip; its times are seconds since the
      episode's first touchdown.
    - ``pushes``: an optional :class:`~sebic.rl.pushes.PushDistribution`: each reset draws the
      episode's push from it (the env's ``np_random``), added to ``disturbance``. ``None`` (the
      default, the paper's training) draws nothing.
    - ``residual``: 0 (the default, the paper's): the action is the pulse parameters. ``r`` in
      ``(0, 2]``: the action corrects the gain schedule's (the training gait's stride feedback
      without ``v_ref_range``) by at most ``r`` in scaled units (:mod:`sebic.rl.residual`).
    """

    v_ref: float = 1.5
    phase: int = 1
    weights: RewardWeights | None = None
    max_strides: int = 30
    reset_mode: str = "baseline"
    reset_noise: tuple[float, ...] = DEFAULT_RESET_NOISE
    f_v_limit: float = 5.0
    max_friction: float = math.inf
    friction: str = "contact"
    failed_survival: str = "zero"
    visited_capacity: int = 10_000
    observation: str = "impact"
    disturbance: HipDisturbance | None = None
    pushes: PushDistribution | None = None
    v_ref_range: tuple[float, float] | None = None
    speed_scale: float = 1.0
    residual: float = 0.0

    def __post_init__(self) -> None:
        r = check.real(
            "EnvConfig", "residual", self.residual, low=0.0, high=RESIDUAL_HIGH, low_open=False, high_open=False
        )
        object.__setattr__(self, "residual", r)
        object.__setattr__(self, "v_ref", check.positive("EnvConfig", "v_ref", self.v_ref))
        object.__setattr__(self, "speed_scale", check.positive("EnvConfig", "speed_scale", self.speed_scale))
        if self.v_ref_range is not None:
            pair = self.v_ref_range
            if isinstance(pair, str | bytes) or not hasattr(pair, "__len__") or len(pair) != 2:
                raise ValueError(f"EnvConfig.v_ref_range must be two speeds (low, high) in m/s, got {pair!r}")
            low, high = (check.positive("EnvConfig", "v_ref_range", v) for v in pair)
            if high < low:
                raise ValueError(f"EnvConfig.v_ref_range must have low <= high, got ({low}, {high})")
            object.__setattr__(self, "v_ref_range", (float(low), float(high)))
            if self.observation == "impact":
                object.__setattr__(self, "observation", "impact_speed")
        RewardWeights.phase(self.phase)  # validates
        if self.weights is not None:
            object.__setattr__(self, "weights", RewardWeights.of(self.weights))
        for name in ("max_strides", "visited_capacity"):
            object.__setattr__(self, name, check.integer("EnvConfig", name, getattr(self, name)))
        for name, high in (("max_strides", MAX_EPISODE_STRIDES), ("visited_capacity", MAX_VISITED_CAPACITY)):
            if getattr(self, name) > high:
                raise ValueError(f"EnvConfig.{name} must be at most {high}, got {getattr(self, name)}")
        check.choice("EnvConfig", "reset_mode", self.reset_mode, RESET_MODES)
        noise = check.vector("EnvConfig.reset_noise", self.reset_noise, 6)
        if np.any(noise < 0):
            raise ValueError(f"EnvConfig.reset_noise must be non-negative, got {noise.tolist()}")
        object.__setattr__(self, "reset_noise", tuple(float(x) for x in noise))
        limit = check.real("EnvConfig", "f_v_limit", self.f_v_limit, low=0.0, high=math.inf, high_open=False)
        object.__setattr__(self, "f_v_limit", limit)
        mu = check.real("EnvConfig", "max_friction", self.max_friction, low=0.0, high=math.inf, high_open=False)
        object.__setattr__(self, "max_friction", mu)
        check.choice("EnvConfig", "friction", self.friction, FRICTION_MEASURES)
        check.choice("EnvConfig", "failed_survival", self.failed_survival, FAILED_SURVIVAL)
        check.choice("EnvConfig", "observation", self.observation, OBSERVATIONS)
        if self.observation == "impact_speed" and self.v_ref_range is None:
            raise ValueError("EnvConfig.observation 'impact_speed' needs a v_ref_range to draw the speeds from")
        if self.disturbance is not None and not isinstance(self.disturbance, HipDisturbance):
            raise ValueError(f"EnvConfig.disturbance must be a HipDisturbance, got {type(self.disturbance).__name__}")
        if self.pushes is not None and not isinstance(self.pushes, PushDistribution):
            raise ValueError(f"EnvConfig.pushes must be a PushDistribution, got {type(self.pushes).__name__}")

    @property
    def observation_dim(self) -> int:
        """Entries of the observation: 6, or 7 with the reference speed."""
        return 7 if self.observation == "impact_speed" else 6

    @property
    def reward_weights(self) -> RewardWeights:
        """``weights`` if given, else the weights of ``phase``."""
        return self.weights if self.weights is not None else RewardWeights.phase(self.phase)

    @property
    def rules(self) -> ScoringRules:
        """The episode's :class:`~sebic.control.episode.ScoringRules`: ``f_v_limit``, ``max_friction``,
        ``friction``, ``failed_survival`` and ``speed_scale``."""
        return ScoringRules(self.f_v_limit, self.max_friction, self.friction, self.failed_survival, self.speed_scale)


@dataclass(frozen=True)
class StrideRequest:
    """A stride to simulate (:meth:`SebicEnv.begin_step`): from ``impact_state`` (6,) with action
    ``theta`` (6,, physical units) at episode time ``t0`` (s) under ``disturbance``; ``clipped``
    says whether the scaled action had to be clipped into ``[-1, 1]``."""

    impact_state: np.ndarray
    theta: np.ndarray
    t0: float
    clipped: bool
    disturbance: HipDisturbance | None = None


class SebicEnv(gym.Env[np.ndarray, np.ndarray]):
    """The one-legged hopper, one step per stride (touchdown to touchdown).

    Registered with Gymnasium as ``sebic/Stride-v0`` when :mod:`sebic.rl` is imported
    (``gymnasium.make("sebic/Stride-v0", phase=3)``, or ``gymnasium.make("sebic.rl:sebic/Stride-v0")``
    to import it on the way).

    **Arguments** ``SebicEnv(config=None, *, leg=None, gait=None, render_mode=None, **options)``:

    ====================  ======================  ==================================================
    argument              default                 meaning
    ====================  ======================  ==================================================
    ``config``            ``EnvConfig()``         all settings (:class:`EnvConfig`)
    ``gait``              the shipped baseline    the gait whose fixed point starts episodes
    ``leg``               ``gait.leg``            the model and its action bounds
    ``v_ref``             1.5                     reference speed of R_v (m/s)
    ``phase``             1                       Table 2's reward weights of phase 1, 2 or 3
    ``weights``           None                    four weights overriding ``phase``
    ``max_strides``       30                      strides before truncation
    ``reset_mode``        ``"baseline"``          start at the fixed point plus noise, or ``"visited"``
    ``reset_noise``       half of STATE_SCALE     start-state noise (6,), observation units
    ``f_v_limit``         5.0                     N s of hip-surface push that ends an episode
    ``max_friction``      inf                     friction demand that ends an episode (a slip)
    ``friction``          ``"contact"``           which demand: ``"contact"`` or ``"ground"``
    ``failed_survival``   ``"zero"``              R_s of a failed stride: ``"zero"`` or ``"partial"``
    ``visited_capacity``  10000                   visited impact states kept for resets
    ``disturbance``       None                    a hip push (:class:`~sebic.model.HipDisturbance`)
    ``pushes``            None                    a random push per episode (:class:`~sebic.rl.pushes.PushDistribution`)
    ``v_ref_range``       None                    (low, high): draw each episode's v_ref, observe it
    ``speed_scale``       1.0                     the speed error's unit in R_v (m/s; the paper's: 1)
    ``residual``          0.0                     > 0: the action corrects the gain schedule's by at most this
    ====================  ======================  ==================================================

    ``schedule`` (a :class:`~sebic.optim.gain_schedule.GainSchedule`, needed with ``v_ref_range``)
    gives the speed-conditioned episodes their start: the fixed point of its gait nearest the
    episode's reference speed.

    Keyword ``options`` are :class:`EnvConfig` fields; they replace those of ``config``.

    **Version history**

    - v0: one step per stride; 6-D impact-state observation; rewards of the paper's Table 2;
      the optional friction termination (``max_friction``, off by default) added within v0, since
      the default episode is unchanged; so were the recovery term ``R_r`` (weight 0 unless set)
      and the optional random pushes (``pushes``, off by default), and ``failed_survival``
      (its default ``"zero"`` changed a failed stride's R_s within v0; ``"partial"`` restores it),
      and the speed-conditioned episodes (``v_ref_range``, off by default; a 7-D observation),
      and residual actions (``residual``, off by default).

    **Observation** ``Box(-high, high, (6,), float32)``, the impact state at touchdown (``(7,)`` with
    ``v_ref_range``: the episode's reference speed follows):

    ===  ==============  =================================================  ======  =====
    i    name            meaning                                            unit    high
    ===  ==============  =================================================  ======  =====
    0    ``theta_hip``   thigh's absolute angle from +x (down is -pi/2)     rad     2 pi
    1    ``theta_knee``  shank's angle relative to the thigh                rad     2 pi
    2    ``omega_hip``   thigh's angular velocity                           rad/s   200
    3    ``omega_knee``  knee's angular velocity                            rad/s   200
    4    ``v_x``         hip's horizontal velocity                          m/s     50
    5    ``v_y``         hip's vertical velocity                            m/s     50
    6    ``v_ref``       the episode's reference speed (``v_ref_range`` only) m/s     50
    ===  ==============  =================================================  ======  =====

    The bounds are wide (an ok stride stays far inside); values outside are clipped into the box
    (``info["observation_clipped"]``), non-finite ones (a diverged stride) become 0. The
    simulation continues from the unclipped float64 state, not from the float32 observation.

    **Action** ``Box(-1, 1, (6,), float32)``, mapped affinely onto ``leg.actuation.bounds`` by
    :meth:`ActionBounds.from_unit` (the single bounds definition), in the paper's order:

    ===  ===========  =============================================  =======
    i    name         meaning                                        unit
    ===  ===========  =============================================  =======
    0    ``A_x``      amplitude of the horizontal pulse              N
    1    ``A_y``      amplitude of the vertical pulse                N
    2    ``sigma_x``  ``F_x = A_x exp(-sigma_x (t - mu_x)^2)``       1/s^2
    3    ``sigma_y``  ``F_y = A_y exp(-sigma_y (t - mu_y)^2)``       1/s^2
    4    ``mu_x``     time of the horizontal pulse's peak            s
    5    ``mu_y``     time of the vertical pulse's peak              s
    ===  ===========  =============================================  =======

    Times ``t`` and ``mu`` count from touchdown. Entries outside ``[-1, 1]`` (including +-inf) are
    clipped to it (``info["action_clipped"]``); a NaN entry raises ``ValueError``; so do a wrong
    shape and entries that are not real numbers (strings, booleans, complex numbers). The pulses
    act at the foot only while it is in contact.

    **Reward** ``R_t = w_s R_s + w_f R_f + w_v R_v + w_e R_e + w_r R_r`` per stride
    (:mod:`sebic.control.rewards`; R_r measures the distance to the gait's fixed point, ``w_r = 0``
    in the paper's phases), weights from ``config.phase`` / ``config.weights`` or :meth:`set_weights`.
    ``info`` holds each term, so any phase's reward can be recomputed exactly with :func:`sebic.control.rewards.total`.

    **Start state** ``reset_mode="baseline"``: the baseline gait's fixed point plus
    ``N(0, reset_noise^2)`` noise per entry from ``self.np_random`` (same seed, same start).
    ``reset_mode="visited"``: a uniform draw (``self.np_random``) from the last
    ``visited_capacity`` impact states reached by ok, non-terminating strides (no noise added);
    the baseline start while none is stored. With ``v_ref_range`` the reset then draws the
    episode's reference speed, and the baseline start is the fixed point of the schedule's gait
    nearest it; ``reset(options={"v_ref": v})`` sets it instead, :meth:`set_v_ref` changes it
    within the episode. The buffer is the env's own and persists across
    resets (seeded ones too); :meth:`clear_visited` empties it. ``reset(options={"impact_state":
    s})`` starts at ``s`` (6,) instead. Each episode starts at time 0 with the foot at x = 0.
    With a push distribution (``config.pushes`` or :meth:`set_pushes`) the reset then draws the
    episode's push (:meth:`~sebic.rl.pushes.PushDistribution.sample`, ``self.np_random``).

    **Episode end** *terminated* when a stride's status is not ``ok`` (the leg fell, did not lift
    off, timed out or diverged; its partial metrics are scored), its ``int f_v dt`` exceeds
    ``config.f_v_limit``, or its friction demand exceeds ``config.max_friction``
    (``info["termination"]`` says which). *Truncated* after
    ``config.max_strides`` strides (and never on a terminating stride). Stepping an ended
    episode raises ``RuntimeError``; call :meth:`reset`.

    **Info** after a step: ``R_s, R_f, R_v, R_e, R_r``; ``status`` (label), ``ok``, ``termination``
    (``""``, ``"status"``, ``"f_v_limit"`` or ``"friction"``); ``mean_velocity`` (m/s), ``stride_length`` (m),
    ``stride_time`` (s), ``stance_fraction``, ``effort`` (E_t, N s/m), ``int_hip_surface`` (N s),
    ``peak_friction`` (friction demand max |F_x|/F_y of the contact force), ``ground_friction``
    (the ground's own), ``peak_grf_bw``, ``theta`` (6,) the
    action in physical units, ``action_clipped``, ``observation_clipped``, ``impact_state`` (6,)
    float64, ``distance`` (foot's world x, m), ``t`` (s since the episode's start) and ``stride``
    (strides so far), ``v_ref`` (m/s, the stride's reference speed). After a reset: ``impact_state``,
    ``reset_source`` (``"baseline"``, ``"visited"`` or ``"options"``), ``push``
    (:func:`~sebic.rl.pushes.describe` of the drawn push) and ``v_ref``.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        config: EnvConfig | None = None,
        *,
        leg: Leg | None = None,
        gait: Gait | None = None,
        schedule: GainSchedule | None = None,
        render_mode: str | None = None,
        **options: Any,
    ) -> None:
        if render_mode is not None:
            raise ValueError(f"SebicEnv does not render; render_mode must be None, got {render_mode!r}")
        self.render_mode = None
        config = config if config is not None else EnvConfig()
        if not isinstance(config, EnvConfig):
            raise ValueError(f"config must be an EnvConfig, got {type(config).__name__}")
        unknown = sorted(set(options) - {f.name for f in dataclasses.fields(EnvConfig)})
        if unknown:
            raise ValueError(f"SebicEnv: unknown options {unknown}; options are EnvConfig fields")
        self.config = dataclasses.replace(config, **options) if options else config
        self.gait = gait if gait is not None else load_baseline()
        if not isinstance(self.gait, Gait) or self.gait.ok is not True:
            raise ValueError("gait must be an ok sebic.optim.Gait")
        self.leg = leg if leg is not None else self.gait.leg
        if not isinstance(self.leg, Leg):
            raise ValueError(f"leg must be a sebic.model.Leg, got {type(self.leg).__name__}")
        self.bounds = self.leg.actuation.bounds
        self.schedule = schedule
        if self.config.v_ref_range is not None:
            if not isinstance(schedule, GainSchedule):
                raise ValueError("SebicEnv with v_ref_range needs a GainSchedule (schedule=) for its starts")
            low, high = self.config.v_ref_range
            s_low, s_high = schedule.range
            if low < s_low - 1e-9 or high > s_high + 1e-9:
                raise ValueError(
                    f"EnvConfig.v_ref_range ({low}, {high}) m/s is outside the schedule's speeds "
                    f"[{s_low}, {s_high}] m/s"
                )
        self.residual: ResidualAction | None = None
        if self.config.residual > 0:
            self.residual = (
                ResidualAction(schedule, self.config.residual)
                if self.config.v_ref_range is not None
                else ResidualAction.around_gait(self.gait, self.config.residual)
            )
        self._high = OBSERVATION_HIGH if self.config.observation_dim == 6 else np.append(OBSERVATION_HIGH, V_REF_HIGH)
        self._high = self._high.astype(np.float32)
        self.observation_space = spaces.Box(-self._high, self._high, dtype=np.float32)
        self._v_ref = self.config.v_ref
        self.action_space = spaces.Box(-1.0, 1.0, shape=(6,), dtype=np.float32)
        self._weights = self.config.reward_weights
        self._start = np.asarray(self.gait.impact_state, dtype=float).copy()
        self._recovery_target = self._start.copy()
        self._noise = np.asarray(self.config.reset_noise, dtype=float)
        self._visited = np.zeros((self.config.visited_capacity, 6))
        self._n_visited = 0  # total ever stored; the buffer holds min(n, capacity)
        self._state: np.ndarray | None = None
        self._progress = EpisodeProgress()
        self._done = True
        self._pushes = self.config.pushes
        self._disturbance = self.config.disturbance  # the episode's: config.disturbance plus its push
        self._pushed = False  # whether this episode drew a push
        self._rules = self.config.rules
        self._free_rules = dataclasses.replace(self._rules, max_friction=math.inf)  # a pushed episode's, unlimited

    # ---- public helpers ---------------------------------------------------------------------

    @property
    def weights(self) -> RewardWeights:
        """The reward weights in use."""
        return self._weights

    def set_weights(self, weights: RewardWeights | int | Sequence[float]) -> None:
        """Change the reward weights: a phase (1, 2, 3), a :class:`RewardWeights` or four numbers."""
        self._weights = RewardWeights.of(weights)

    @property
    def v_ref(self) -> float:
        """The current reference speed of R_v (m/s): ``config.v_ref``, or the episode's drawn one."""
        return self._v_ref

    def set_v_ref(self, v_ref: float) -> None:
        """Change the reference speed from the next stride on (m/s; with ``v_ref_range``, within it)."""
        v = check.positive("set_v_ref", "v_ref", v_ref)
        if self.config.v_ref_range is not None:
            low, high = self.config.v_ref_range
            if not low - 1e-9 <= v <= high + 1e-9:
                raise ValueError(f"v_ref {v} m/s is outside the env's v_ref_range ({low}, {high}) m/s")
        self._v_ref = v

    @property
    def pushes(self) -> PushDistribution | None:
        """The push distribution each reset draws from (``None``: no pushes)."""
        return self._pushes

    def set_pushes(self, pushes: PushDistribution | None) -> None:
        """Draw each later episode's push from ``pushes`` (``None``: stop pushing); from the next reset."""
        if pushes is not None and not isinstance(pushes, PushDistribution):
            raise ValueError(f"pushes must be a PushDistribution or None, got {type(pushes).__name__}")
        self._pushes = pushes

    @property
    def friction_limit(self) -> float:
        """The friction limit of the current episode: ``config.max_friction``, or none (inf) in a pushed
        episode whose push distribution does not limit friction (``PushDistribution.limit_friction``)."""
        free = self._pushed and self._pushes is not None and not self._pushes.limit_friction
        return math.inf if free else self.config.max_friction

    @property
    def recovery_target(self) -> np.ndarray:
        """The impact state (6,) the recovery term R_r measures the distance to (default: the gait's ``s*``)."""
        return self._recovery_target.copy()

    def set_recovery_target(self, state: np.ndarray | None) -> None:
        """Measure R_r towards ``state`` (6,), for example the policy's own undisturbed cycle;
        ``None``: the gait's fixed point again. From the next stride."""
        target = self._start if state is None else check.vector("recovery_target", state, 6)
        self._recovery_target = np.asarray(target, dtype=float).copy()

    @property
    def disturbance(self) -> HipDisturbance | None:
        """The current episode's hip disturbance (``config.disturbance`` plus the drawn push)."""
        return self._disturbance

    @property
    def baseline_action(self) -> np.ndarray:
        """The baseline gait's action in the scaled box, shape (6,) float32."""
        return np.clip(self.bounds.to_unit(self.gait.theta), -1.0, 1.0).astype(np.float32)

    @property
    def visited_states(self) -> np.ndarray:
        """Copy of the stored visited impact states, shape (k, 6), oldest first."""
        cap = self.config.visited_capacity
        if self._n_visited <= cap:
            return self._visited[: self._n_visited].copy()
        head = self._n_visited % cap
        return np.concatenate([self._visited[head:], self._visited[:head]])

    def clear_visited(self) -> None:
        """Forget the visited impact states."""
        self._n_visited = 0

    @property
    def impact_state(self) -> np.ndarray | None:
        """The current impact state (6,), float64 (``None`` before the first reset)."""
        return None if self._state is None else self._state.copy()

    # ---- Gymnasium API ----------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        options = options or {}
        unknown = set(options) - {"impact_state", "v_ref"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; allowed: ['impact_state', 'v_ref']")
        if "v_ref" in options and self.config.v_ref_range is None:
            raise ValueError("reset option 'v_ref' needs an env with v_ref_range")
        if self.config.v_ref_range is not None:  # drawn before the start, which depends on it
            low, high = self.config.v_ref_range
            self.set_v_ref(options["v_ref"] if "v_ref" in options else float(self.np_random.uniform(low, high)))
        if "impact_state" in options:
            state, source = check.vector("options['impact_state']", options["impact_state"], 6).copy(), "options"
        elif self.config.reset_mode == "visited" and self._n_visited > 0:
            k = int(self.np_random.integers(min(self._n_visited, self.config.visited_capacity)))
            state, source = self._visited[k].copy(), "visited"
        else:
            start = self._start if self.config.v_ref_range is None else self.schedule.fixed_point(self._v_ref)
            state = start + self._noise * self.np_random.standard_normal(6)
            source = "baseline"
        push = self._pushes.sample(self.np_random, self.leg.body_weight) if self._pushes is not None else None
        base = self.config.disturbance
        self._disturbance = base if push is None else push if base is None else base + push
        self._pushed = push is not None
        self._state = state
        self._progress = EpisodeProgress()
        self._done = False
        obs, _ = self._observe(state)
        info = {
            "impact_state": state.copy(),
            "reset_source": source,
            "push": describe(push, self.leg.body_weight),
            "v_ref": self._v_ref,
        }
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        request = self.begin_step(action)
        result = self.leg.stride(request.impact_state, request.theta, t0=request.t0, disturbance=request.disturbance)
        return self.end_step(request, result)

    def close(self) -> None:
        """Nothing to release."""

    # ---- the step, in two halves (SebicVecEnv simulates between them, batched) ----------------

    def begin_step(self, action: np.ndarray) -> StrideRequest:
        """First half of :meth:`step`: validate ``action`` (6,) and return the stride to simulate.

        ``step(a)`` is ``end_step(req, leg.stride(req.impact_state, req.theta, t0=req.t0,
        disturbance=req.disturbance))`` with ``req = begin_step(a)``; a batched caller
        (:class:`~sebic.rl.vec_env.SebicVecEnv`) simulates many requests in one call in between.
        """
        if self._done or self._state is None:
            raise RuntimeError("the episode has ended (or never started); call reset()")
        a = check.numeric("action", action)  # strings, booleans, complex numbers are refused
        if a.shape != (6,):
            raise ValueError(f"action must have shape (6,), got {a.shape}")
        bad = np.isnan(a)
        if np.any(bad):
            names = [ACTION_NAMES[i] for i in np.flatnonzero(bad)]
            raise ValueError(f"action has NaN in {names}: {a.tolist()}")
        clipped = bool(np.any(np.abs(a) > 1.0))
        unit = a if self.residual is None else self.residual.compose(self._state, self._v_ref, a)[0]
        theta = self.bounds.from_unit(unit)
        return StrideRequest(self._state.copy(), theta, self._progress.t, clipped, self._disturbance)

    def policy_action(self, unit: np.ndarray) -> np.ndarray:
        """The agent's action (6,) that makes the scaled pulse parameters ``unit`` (6,) at the current
        impact state: ``unit`` itself, or with ``residual`` the correction that does (clipped to
        ``[-1, 1]``, :meth:`~sebic.rl.residual.ResidualAction.relative`)."""
        if self.residual is None or self._state is None:
            return np.asarray(unit, dtype=float)
        return self.residual.relative(self._state, self._v_ref, unit)[0]

    def end_step(
        self, request: StrideRequest, result: StrideResult
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Second half of :meth:`step`: score ``result`` (the simulated ``request``), advance the episode
        and return ``(observation, reward, terminated, truncated, info)``."""
        theta, clipped = request.theta, request.clipped
        cfg = self.config
        scored = score_stride(
            result,
            self._progress,
            v_ref=self._v_ref,
            weights=self._weights,
            rules=self._free_rules if math.isinf(self.friction_limit) else self._rules,
            fixed_point=self._recovery_target,
        )
        terms, reward, termination = scored.terms, scored.reward, scored.termination
        terminated = scored.terminated
        truncated = not terminated and self._progress.strides >= cfg.max_strides
        state = np.asarray(result.impact_state, dtype=float).copy()
        obs, obs_clipped = self._observe(state)
        if not terminated and not obs_clipped:
            self._remember(state)
        self._state = state
        self._done = terminated or truncated
        info: dict[str, Any] = dict(terms)
        info.update(
            status=result.status.label,
            ok=result.ok,
            termination=termination,
            mean_velocity=result.mean_velocity,
            stride_length=result.stride_length,
            stride_time=result.stride_time,
            stance_fraction=result.stance_fraction,
            effort=result.effort,
            int_hip_surface=result.int_hip_surface,
            peak_friction=result.peak_friction,
            ground_friction=result.ground_friction,
            peak_grf_bw=result.peak_grf / self.leg.body_weight,
            theta=np.array(theta, dtype=float),
            action_clipped=clipped,
            observation_clipped=obs_clipped,
            impact_state=state.copy(),
            distance=self._progress.distance,
            t=self._progress.t,
            stride=self._progress.strides,
            v_ref=self._v_ref,
        )
        return obs, float(reward), bool(terminated), bool(truncated), info

    # ---- the env's complete state (checkpoints) -----------------------------------------------

    def get_state(self) -> dict[str, Any]:
        """Everything that makes this env's future: its RNG, visited-state buffer, reward weights, push
        distribution, recovery target and episode (with its push; a picklable dict; :meth:`set_state`
        restores it exactly)."""
        return {
            "rng": self.np_random.bit_generator.state,
            "visited": self._visited.copy(),
            "n_visited": self._n_visited,
            "weights": self._weights.as_array().tolist(),
            "state": None if self._state is None else self._state.copy(),
            "progress": dataclasses.asdict(self._progress),
            "done": self._done,
            "pushes": self._pushes,
            "disturbance": self._disturbance,
            "pushed": self._pushed,
            "recovery_target": self._recovery_target.copy(),
            "v_ref": self._v_ref,
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned (from an env of the same config)."""
        visited = np.asarray(state["visited"], dtype=float)
        if visited.shape != self._visited.shape:
            raise ValueError(f"visited buffer has shape {visited.shape}, this env's is {self._visited.shape}")
        self.np_random.bit_generator.state = state["rng"]
        self._visited[:] = visited
        self._n_visited = int(state["n_visited"])
        self._weights = RewardWeights.of(state["weights"])
        self._state = None if state["state"] is None else np.asarray(state["state"], dtype=float).copy()
        self._progress = EpisodeProgress(**state["progress"])
        self._done = bool(state["done"])
        self.set_pushes(state.get("pushes", self.config.pushes))
        self._disturbance = state.get("disturbance", self.config.disturbance)
        self._pushed = bool(state.get("pushed", False))
        self.set_recovery_target(state.get("recovery_target"))
        self._v_ref = float(state.get("v_ref", self.config.v_ref))

    def _observe(self, state: np.ndarray) -> tuple[np.ndarray, bool]:
        """The float32 observation (6,) of impact state ``state`` (7,: and the reference speed) and
        whether the state had to be clipped."""
        finite = np.where(np.isfinite(state), state, 0.0)
        high = OBSERVATION_HIGH.astype(float)  # float32 values: the cast below cannot leave the box
        obs = np.clip(finite, -high, high)
        clipped = bool(np.any(obs != state))
        if self.config.observation_dim == 7:
            obs = np.append(obs, min(self._v_ref, V_REF_HIGH))
        return obs.astype(np.float32), clipped

    def _remember(self, state: np.ndarray) -> None:
        self._visited[self._n_visited % self.config.visited_capacity] = state
        self._n_visited += 1
