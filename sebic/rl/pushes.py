"""Random hip pushes for the optional push stage of training: one push per episode, drawn at reset.

:class:`PushDistribution` says how a :class:`~sebic.rl.env.SebicEnv` draws an episode's push
(:meth:`PushDistribution.sample`, from the env's own seeded generator ``np_random``, so seeded
resets, :meth:`~sebic.rl.env.SebicEnv.get_state` / ``set_state`` and resumed runs repeat it):

1. with probability ``probability`` the episode is pushed at all (else it runs undisturbed);
2. the push is *constant* (non-vanishing: from its onset to the episode's end) with probability
   ``constant_share``, else a *vanishing* square pulse;
3. its amplitude, a fraction of the body weight, is uniform in ``constant_amplitude`` or
   ``pulse_amplitude``; a pulse's width (s) is uniform in ``pulse_width``;
4. its onset (s after the episode's first touchdown, the env's clock) is uniform in ``onset``;
5. its direction is forward (+x) or backward (-x) with equal probability.

The default covers the paper's Table 3 cases (100 % BW for 0.1 s, 60 % BW for 0.4 s, 14 % BW
constant, each in both directions; :data:`EVALUATION_PUSHES`), and pushes between them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sebic.control.controllers import StrideController
from sebic.control.episode import DEFAULT_RULES, ScoringRules
from sebic.control.evaluation import evaluate_controller
from sebic.control.rewards import RewardWeights
from sebic.model import HipDisturbance, SquarePulse
from sebic.model import validation as check
from sebic.optim import Gait

#: Width (s) standing for "until the episode ends" in a constant push (longer than any episode).
CONSTANT_WIDTH = 1.0e6
#: The push stage's fixed evaluation pushes: the paper's Table 3 cases, ``(fraction of BW, width in
#: s or None for constant)``; each is applied in both directions at :data:`EVALUATION_ONSET`.
EVALUATION_PUSHES: tuple[tuple[float, float | None], ...] = ((1.0, 0.1), (0.6, 0.4), (0.14, None))
#: Onset (s after the evaluation run's start) of the evaluation pushes.
EVALUATION_ONSET = 2.0


def _range(owner: str, name: str, value: Any, *, positive: bool = False) -> tuple[float, float]:
    """``value`` as ``(low, high)``: two finite numbers, ``0 <= low <= high`` (``low > 0`` if ``positive``)."""
    if isinstance(value, str) or not hasattr(value, "__len__") or len(value) != 2:
        raise ValueError(f"{owner}.{name} must be a (low, high) pair, got {value!r}")
    low, high = (check.finite(owner, name, v) for v in value)
    if low < 0 or high < 0 or (positive and low <= 0):
        raise ValueError(f"{owner}.{name} must be {'positive' if positive else 'non-negative'}, got {value!r}")
    if low > high:
        raise ValueError(f"{owner}.{name} must have low <= high, got {value!r}")
    return (low, high)


@dataclass(frozen=True)
class PushDistribution:
    """How an episode's push is drawn (module docstring).

    - ``probability``: chance that an episode is pushed, in [0, 1].
    - ``constant_share``: share of the pushes that are constant (non-vanishing), in [0, 1].
    - ``pulse_amplitude``, ``constant_amplitude``: ``(low, high)`` amplitudes as fractions of the
      body weight (BW, >= 0), of a vanishing pulse and of a constant push.
    - ``pulse_width``: ``(low, high)`` width (s, > 0) of a vanishing pulse.
    - ``onset``: ``(low, high)`` onset (s, >= 0) after the episode's first touchdown.
    - ``limit_friction``: whether a pushed episode ends on the env's friction limit
      (``EnvConfig.max_friction``) like any other (default ``True``). ``False`` frees the pushed
      episodes (the simulator's stick-slip ground carries them, as in the robustness protocol);
      unpushed episodes keep the limit. Measured on the realisable profile: a push raises the
      ground's horizontal force at once, and the best phase-3 policy (its demand 0.800) exceeds 0.8
      at the first pushed stride of every Table 3 push; freed, the policy drifts within 1,000
      strides to a gait that slips (ground demand 0.90) even undisturbed.

    A field out of range raises one ``ValueError`` naming it.
    """

    probability: float = 0.8
    constant_share: float = 0.3
    pulse_amplitude: tuple[float, float] = (0.3, 1.0)
    pulse_width: tuple[float, float] = (0.1, 0.4)
    constant_amplitude: tuple[float, float] = (0.05, 0.15)
    onset: tuple[float, float] = (1.0, 5.0)
    limit_friction: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.limit_friction, bool):
            raise ValueError(f"PushDistribution.limit_friction must be a bool, got {self.limit_friction!r}")
        for name in ("probability", "constant_share"):
            value = check.real(
                "PushDistribution", name, getattr(self, name), low=0.0, high=1.0, low_open=False, high_open=False
            )
            object.__setattr__(self, name, value)
        for name in ("pulse_amplitude", "constant_amplitude", "onset"):
            object.__setattr__(self, name, _range("PushDistribution", name, getattr(self, name)))
        object.__setattr__(
            self, "pulse_width", _range("PushDistribution", "pulse_width", self.pulse_width, positive=True)
        )

    def sample(self, rng: np.random.Generator, body_weight: float) -> HipDisturbance | None:
        """One episode's push for a leg of ``body_weight`` (N), drawn from ``rng``; ``None``: no push.

        Always draws the same six numbers from ``rng`` (pushed?, kind, amplitude, width, onset,
        direction), so the generator's stream does not depend on the outcome.
        """
        u = rng.random(6)
        if u[0] >= self.probability:
            return None
        constant = bool(u[1] < self.constant_share)
        lo, hi = self.constant_amplitude if constant else self.pulse_amplitude
        fraction = lo + (hi - lo) * u[2]
        if fraction == 0.0:
            return None
        width = CONSTANT_WIDTH if constant else self.pulse_width[0] + (self.pulse_width[1] - self.pulse_width[0]) * u[3]
        onset = self.onset[0] + (self.onset[1] - self.onset[0]) * u[4]
        sign = 1.0 if u[5] < 0.5 else -1.0
        return HipDisturbance(pulses=(SquarePulse(sign * fraction * body_weight, width, onset),))


def describe(push: HipDisturbance | None, body_weight: float) -> dict[str, float | str]:
    """A push of :meth:`PushDistribution.sample` as plain numbers: ``kind`` (``"none"``, ``"pulse"``,
    ``"constant"``), ``amplitude_bw`` (signed fraction of BW), ``width`` (s; inf if constant) and ``onset`` (s)."""
    if push is None or not push.pulses:
        return {"kind": "none", "amplitude_bw": 0.0, "width": 0.0, "onset": math.nan}
    p = push.pulses[0]
    constant = p.width >= CONSTANT_WIDTH
    return {
        "kind": "constant" if constant else "pulse",
        "amplitude_bw": p.amplitude / body_weight,
        "width": math.inf if constant else p.width,
        "onset": p.onset,
    }


def evaluation_pushes(body_weight: float) -> list[tuple[str, HipDisturbance]]:
    """The push stage's evaluation pushes (:data:`EVALUATION_PUSHES`, both directions), named
    like ``"+100%BW/0.1s"`` or ``"-14%BW"``, for a leg of ``body_weight`` (N)."""
    out = []
    for fraction, width in EVALUATION_PUSHES:
        for sign in (1.0, -1.0):
            name = f"{'+' if sign > 0 else '-'}{100 * fraction:.0f}%BW" + (f"/{width:g}s" if width else "")
            pulse = SquarePulse(sign * fraction * body_weight, width or CONSTANT_WIDTH, EVALUATION_ONSET)
            out.append((name, HipDisturbance(pulses=(pulse,))))
    return out


def evaluate_under_pushes(
    controller: StrideController,
    strides: int,
    *,
    gait: Gait,
    v_ref: float,
    weights: RewardWeights,
    fixed_point: np.ndarray | None = None,
    rules: ScoringRules = DEFAULT_RULES,
) -> dict[str, dict[str, Any]]:
    """Run ``controller`` for ``strides`` strides from the gait's fixed point under each of
    :func:`evaluation_pushes`, scored under ``rules``; per push name: ``strides`` run, ``return``
    (summed under ``weights``), ``termination`` (``None`` if it survived) and ``mean_R_r`` (the recovery
    term's mean, towards ``fixed_point``, by default the gait's)."""
    out = {}
    for name, push in evaluation_pushes(gait.leg.body_weight):
        ev = evaluate_controller(
            controller,
            strides,
            gait=gait,
            v_ref=v_ref,
            weights=weights,
            disturbance=push,
            fixed_point=fixed_point,
            rules=rules,
        )
        out[name] = {
            "strides": ev.strides,
            "return": float(np.sum(ev.returns)),
            "termination": ev.termination or None,
            "mean_R_r": ev.mean_terms()["R_r"],
        }
    return out
