"""An episode of strides as the rewards see it: running totals, the score of each stride, its end.

The learning environment (:class:`sebic.rl.SebicEnv`) and the controller evaluation
(:func:`sebic.control.evaluate_controller`) both score strides through :func:`score_stride`, so the
reward terms and terminations of an evaluation are exactly those of training.

:class:`ScoringRules` holds the rules both share beyond the reward weights. A stride *terminates*
the episode when its status is not ``ok`` (``"status"``), when its ``int f_v dt`` (the virtual hip
surface's push, N s) exceeds ``f_v_limit`` (``"f_v_limit"``), or when its friction demand exceeds
``max_friction`` (``"friction"``: the foot would slip on a ground of that friction coefficient).
``friction`` names the demand: ``"contact"``, the force on the foot from below at step ends
(``StrideResult.peak_friction``), or ``"ground"``, the ground's own ``|F_x| / F_y`` at step ends,
located events and floor crossings (``StrideResult.ground_friction``). The paper's reward has no friction limit
(``max_friction = inf``); the realisable profile sets its ``0.8``. ``failed_survival`` is the R_s of
a failed stride (:data:`~sebic.control.rewards.FAILED_SURVIVAL`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sebic.control.rewards import FAILED_SURVIVAL, RewardWeights, reward_terms, total
from sebic.model import StrideResult
from sebic.model import validation as check

#: Reasons an episode ends early, as :attr:`ScoredStride.termination` gives them ("" = it goes on).
TERMINATIONS: tuple[str, ...] = ("", "status", "f_v_limit", "friction")
#: Which friction demand ``max_friction`` limits.
FRICTION_MEASURES: tuple[str, ...] = ("contact", "ground")
#: Relative slack of the friction test (a gait held exactly at the limit passes).
FRICTION_RTOL = 1e-9


@dataclass(frozen=True)
class ScoringRules:
    """How a stride is scored and when it ends a run, beyond the reward weights (see the module docstring).

    ``f_v_limit`` (N s, ``>= 0``; inf: none) and ``max_friction`` (``>= 0``; inf: none, the paper's) end
    a run; ``friction`` is the demand ``max_friction`` limits (:data:`FRICTION_MEASURES`);
    ``failed_survival`` the R_s of a failed stride; ``speed_scale`` (m/s) the speed error's unit in
    R_v (1, the paper's). The defaults are an evaluation's: no limit on either, R_s = 0 on a failed
    stride; training's env takes its own from
    :attr:`sebic.rl.EnvConfig.rules` (there ``f_v_limit`` defaults to 5 N s)."""

    f_v_limit: float = math.inf
    max_friction: float = math.inf
    friction: str = "contact"
    failed_survival: str = "zero"
    speed_scale: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "speed_scale", check.positive("ScoringRules", "speed_scale", self.speed_scale))
        for name in ("f_v_limit", "max_friction"):
            value = check.real("ScoringRules", name, getattr(self, name), low=0.0, high=math.inf, high_open=False)
            object.__setattr__(self, name, value)
        check.choice("ScoringRules", "friction", self.friction, FRICTION_MEASURES)
        check.choice("ScoringRules", "failed_survival", self.failed_survival, FAILED_SURVIVAL)


#: The rules of an evaluation that sets none: no limits, R_s = 0 on a failed stride.
DEFAULT_RULES = ScoringRules()


@dataclass
class EpisodeProgress:
    """Running totals of an episode: ``distance`` (m, the foot's world x), ``t`` (s since the
    episode's first touchdown) and ``strides`` taken."""

    distance: float = 0.0
    t: float = 0.0
    strides: int = 0


@dataclass(frozen=True)
class ScoredStride:
    """One stride's reward ``terms`` (``R_s, R_f, R_v, R_e, R_r``), its weighted ``reward`` and
    ``termination`` (one of :data:`TERMINATIONS`)."""

    terms: dict[str, float]
    reward: float
    termination: str

    @property
    def terminated(self) -> bool:
        return self.termination != ""


def score_stride(
    result: StrideResult,
    progress: EpisodeProgress,
    *,
    v_ref: float,
    weights: RewardWeights | int | Sequence[float],
    rules: ScoringRules = DEFAULT_RULES,
    fixed_point: np.ndarray | None = None,
) -> ScoredStride:
    """Score ``result`` (the stride that started at ``progress``) under ``rules`` and advance
    ``progress`` past it.

    The terms use the foot's distance before the stride and the gait's ``fixed_point`` (6,) for
    R_r (:func:`~sebic.control.rewards.reward_terms`; ``None``: R_r = 0); non-finite stride lengths
    and times (a diverged stride) add nothing to the totals.
    """
    if not isinstance(rules, ScoringRules):
        raise ValueError(f"rules must be a ScoringRules, got {type(rules).__name__}")
    terms = reward_terms(result, progress.distance, v_ref, fixed_point, rules.failed_survival, rules.speed_scale)
    reward = total(terms, weights)
    progress.distance += result.stride_length if math.isfinite(result.stride_length) else 0.0
    progress.t += result.stride_time if math.isfinite(result.stride_time) else 0.0
    progress.strides += 1
    termination = ""
    if not result.ok:
        termination = "status"
    elif not result.int_hip_surface <= rules.f_v_limit:
        termination = "f_v_limit"
    elif friction_demand(result, rules.friction) > rules.max_friction * (1.0 + FRICTION_RTOL):
        termination = "friction"
    return ScoredStride(terms, float(reward), termination)


def friction_demand(result: StrideResult, friction: str = "contact") -> float:
    """The stride's friction demand of kind ``friction`` (:data:`FRICTION_MEASURES`); NaN counts as 0."""
    if friction not in FRICTION_MEASURES:
        raise ValueError(f"friction must be one of {FRICTION_MEASURES}, got {friction!r}")
    value = result.ground_friction if friction == "ground" else result.peak_friction
    return float(value) if math.isfinite(value) else 0.0
