"""``sebic evaluate``: run a stride controller for a number of strides and measure its gait.

Any stride controller (``actions(states (n, 6)) -> theta (n, 6)`` in physical units: the trained
policy, the open-loop baseline, the LQR stride feedback) is run from the gait's fixed point without
noise, each stride scored by :func:`sebic.control.episode.score_stride`, the scoring of the
learning environment, so the metrics and reward terms are exactly those of training. The targets
of a walking controller are checked by :meth:`PolicyEvaluation.targets`:

- no termination over the strides run (100 for the targets);
- mean forward velocity within 5 % of ``v_ref`` (the distance-weighted mean: total hip travel over
  total time);
- ``R_s = 2`` on every stride (the hip never touches its virtual surface);

and, given a profile's gait (:class:`~sebic.profiles.GaitSpec`) and the baseline's ``E_t``:

- the friction demand the profile limits (``friction``: the ground's own for the realisable
  profile) at most ``max_friction`` on every stride (the paper's claim that mu_s >= 0.8 suffices);
- force-bearing stance (``bearing_fraction``: the share of the stride with the ground force above
  its floor) within the profile's ``stance_fraction`` bounds on every stride;
- mean ``E_t`` within 5 % of the baseline's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sebic.control.controllers import StrideController, validate_controller
from sebic.control.episode import DEFAULT_RULES, FRICTION_RTOL, EpisodeProgress, ScoringRules, score_stride
from sebic.control.rewards import TERMS, RewardWeights
from sebic.model import HipDisturbance, StrideResult
from sebic.model import validation as check
from sebic.optim import Gait, load_baseline
from sebic.profiles import GaitSpec

#: Relative speed error allowed by the targets.
SPEED_TOLERANCE = 0.05
#: Relative E_t difference to the baseline's allowed by the profile targets.
EFFORT_TOLERANCE = 0.05


@dataclass
class PolicyEvaluation:
    """``strides`` strides of one controller; per-stride arrays have length ``strides`` (fewer if it ended).

    ``impact_states`` (k+1, 6): the start state and each stride's end state; ``thetas`` (k, 6);
    ``terms`` (k, 5) in :data:`~sebic.control.rewards.TERMS` order; ``velocity`` (m/s),
    ``stance_fraction``, ``effort`` (N s/m), ``friction`` and ``peak_grf_bw`` (the contact force's
    max |F_x|/F_y and vertical peak in BW: ground + pulses in the external model, the simulator's
    ``peak_friction`` and ``peak_grf``), ``ground_friction`` and ``peak_ground_bw`` (the same of the
    ground force alone, the friction the ground must supply), ``bearing_fraction`` (share of the
    stride with the ground's vertical force above the floor), ``stride_time`` (s), ``stride_length``
    (m): each (k,). See :class:`sebic.model.StrideResult` for the definitions.
    """

    name: str
    v_ref: float
    requested: int
    termination: str
    impact_states: np.ndarray
    thetas: np.ndarray
    terms: np.ndarray
    velocity: np.ndarray
    stance_fraction: np.ndarray
    effort: np.ndarray
    friction: np.ndarray
    peak_grf_bw: np.ndarray
    ground_friction: np.ndarray
    peak_ground_bw: np.ndarray
    bearing_fraction: np.ndarray
    stride_time: np.ndarray
    stride_length: np.ndarray
    weights: RewardWeights = field(default_factory=lambda: RewardWeights.phase(3))

    @property
    def strides(self) -> int:
        return len(self.velocity)

    @property
    def survived(self) -> bool:
        """All requested strides ran with no termination."""
        return self.termination == "" and self.strides == self.requested

    @property
    def mean_velocity(self) -> float:
        """Hip travel over time (m/s), summed over the strides."""
        hip = float(np.sum(self.velocity * self.stride_time))
        time = float(np.sum(self.stride_time))
        return hip / time if time > 0 else math.nan

    @property
    def returns(self) -> np.ndarray:
        """Per-stride reward under ``weights`` (k,)."""
        return self.terms @ self.weights.as_array()

    def mean_terms(self) -> dict[str, float]:
        return {name: float(np.mean(self.terms[:, i])) if self.strides else math.nan for i, name in enumerate(TERMS)}

    def targets(self, spec: GaitSpec | None = None, baseline_effort: float | None = None) -> dict[str, bool]:
        """The targets (module docstring) on this evaluation; the profile's too given its gait ``spec``
        and the E_t one given ``baseline_effort`` (N s/m)."""
        err = abs(self.mean_velocity - self.v_ref) / self.v_ref
        out = {
            f"no termination over {self.requested} strides": self.survived,
            f"mean velocity within {SPEED_TOLERANCE:.0%} of v_ref": bool(err <= SPEED_TOLERANCE),
            "R_s = 2 on every stride": bool(self.strides > 0 and np.all(self.terms[:, 0] == 2.0)),
        }
        any_ = self.strides > 0
        if spec is not None and math.isfinite(spec.max_friction):
            demand = self.ground_friction if spec.friction == "ground" else self.friction
            limit = spec.max_friction * (1.0 + FRICTION_RTOL)
            out[f"{spec.friction} friction demand <= {spec.max_friction:g} on every stride"] = bool(
                any_ and np.all(demand <= limit)
            )
        if spec is not None and tuple(spec.stance_fraction) != (0.0, 1.0):
            lo, hi = spec.stance_fraction
            inside = (self.bearing_fraction >= lo) & (self.bearing_fraction <= hi)
            out[f"force-bearing stance {lo:.0%}-{hi:.0%} on every stride"] = bool(any_ and np.all(inside))
        if baseline_effort is not None:
            rel = abs(float(np.mean(self.effort)) - baseline_effort) / baseline_effort if any_ else math.inf
            out[f"E_t within {EFFORT_TOLERANCE:.0%} of the baseline's ({baseline_effort:.2f})"] = bool(
                rel <= EFFORT_TOLERANCE
            )
        return out

    def summary(self) -> dict[str, Any]:
        """Scalar metrics (JSON-ready): means over the strides (``stance_fraction``, ``effort``,
        ``bearing_fraction``) and maxima (``friction_demand`` and ``peak_grf_bw`` of the contact
        force, ``ground_friction_demand`` and ``peak_ground_bw`` of the ground force alone)."""
        return {
            "controller": self.name,
            "strides": self.strides,
            "requested": self.requested,
            "termination": self.termination or None,
            "v_ref": self.v_ref,
            "mean_velocity": self.mean_velocity,
            "velocity_error": (self.mean_velocity - self.v_ref) / self.v_ref,
            "stance_fraction": float(np.mean(self.stance_fraction)),
            "effort": float(np.mean(self.effort)),
            "friction_demand": float(np.max(self.friction)) if self.strides else math.nan,
            "peak_grf_bw": float(np.max(self.peak_grf_bw)) if self.strides else math.nan,
            "ground_friction_demand": float(np.max(self.ground_friction)) if self.strides else math.nan,
            "peak_ground_bw": float(np.max(self.peak_ground_bw)) if self.strides else math.nan,
            "bearing_fraction": float(np.mean(self.bearing_fraction)),
            "mean_return": float(np.mean(self.returns)) if self.strides else math.nan,
            **{f"mean_{k}": v for k, v in self.mean_terms().items()},
            "targets": self.targets(),
        }

    def to_dict(self) -> dict[str, Any]:
        """Summary plus the per-stride data (limit-cycle plots)."""
        arrays = {
            name: getattr(self, name).tolist()
            for name in (
                "impact_states",
                "thetas",
                "terms",
                "velocity",
                "stance_fraction",
                "effort",
                "friction",
                "peak_grf_bw",
                "ground_friction",
                "peak_ground_bw",
                "bearing_fraction",
                "stride_time",
                "stride_length",
            )
        }
        return {**self.summary(), "weights": self.weights.as_array().tolist(), "per_stride": arrays}

    def trajectories(self, gait: Gait | None = None, last: int | None = None) -> list[StrideResult]:
        """Re-simulate the strides (the ``last`` ones, default all) with trajectories, for plots.

        Each starts at its recorded time, so the results equal the evaluation's strides exactly.
        """
        leg = (gait or load_baseline()).leg
        k = self.strides if last is None else min(last, self.strides)
        idx = list(range(self.strides - k, self.strides))
        t0 = np.concatenate([[0.0], np.cumsum(self.stride_time)])[idx]
        return leg.strides(self.impact_states[idx], self.thetas[idx], t0=t0, trajectory=True) if k else []


def evaluate_controller(
    controller: StrideController,
    strides: int = 21,
    *,
    gait: Gait | None = None,
    v_ref: float = 1.5,
    start: np.ndarray | None = None,
    weights: RewardWeights | int = 3,
    disturbance: HipDisturbance | None = None,
    fixed_point: np.ndarray | None = None,
    rules: ScoringRules = DEFAULT_RULES,
) -> PolicyEvaluation:
    """Run ``controller`` for ``strides`` strides from ``start`` (default: the gait's fixed point).

    ``disturbance`` (optional) pushes the hip, its times in seconds since the run's start; R_r
    measures the distance to ``fixed_point`` (6,), by default the gait's fixed point. ``rules``
    (:class:`~sebic.control.episode.ScoringRules`; default: no friction or ``f_v`` limit, R_s = 0 on a
    failed stride) are training's when given its env's (``EnvConfig.rules``): a stride beyond a
    limit ends the run as it ends an episode there.

    Each stride is simulated on ``gait.leg`` (default gait: the shipped baseline) with the
    controller's action clipped to the leg's bounds, and scored by
    :func:`~sebic.control.episode.score_stride` exactly as in training. The run ends early
    (``termination`` says why) when a stride fails; nothing raises.
    """
    strides = check.integer("evaluate_controller", "strides", strides, 1)
    controller = validate_controller(controller)
    gait = gait or load_baseline()
    leg = gait.leg
    bounds = leg.actuation.bounds
    w = RewardWeights.of(weights)
    s = np.asarray(gait.impact_state if start is None else check.vector("start", start, 6), dtype=float).copy()
    target = gait.impact_state if fixed_point is None else check.vector("fixed_point", fixed_point, 6)
    progress = EpisodeProgress()
    states, thetas, rows = [s.copy()], [], []
    termination = ""
    for _ in range(strides):
        theta = np.asarray(controller.actions(s[None, :]), dtype=float).reshape(6)
        if not np.all(np.isfinite(theta)):
            raise ValueError(f"controller {controller.name!r} returned a non-finite action {theta.tolist()}")
        theta = bounds.clip(theta)
        result = leg.stride(s, theta, t0=progress.t, disturbance=disturbance)
        scored = score_stride(
            result,
            progress,
            v_ref=v_ref,
            weights=w,
            rules=rules,
            fixed_point=target,
        )
        s = np.asarray(result.impact_state, dtype=float).copy()
        thetas.append(theta)
        states.append(s.copy())
        rows.append((result, scored))
        if scored.terminated:
            termination = result.status.label if not result.ok else scored.termination
            break

    def col(key: str) -> np.ndarray:
        return np.array([getattr(r, key) for r, _ in rows], dtype=float)

    return PolicyEvaluation(
        name=controller.name,
        v_ref=float(v_ref),
        requested=strides,
        termination=termination,
        impact_states=np.array(states),
        thetas=np.array(thetas).reshape(-1, 6),
        terms=np.array([[sc.terms[t] for t in TERMS] for _, sc in rows], dtype=float).reshape(-1, len(TERMS)),
        velocity=col("mean_velocity"),
        stance_fraction=col("stance_fraction"),
        effort=col("effort"),
        friction=col("peak_friction"),
        peak_grf_bw=col("peak_grf") / leg.body_weight,
        ground_friction=col("ground_friction"),
        peak_ground_bw=col("peak_ground_force") / leg.body_weight,
        bearing_fraction=col("bearing_fraction"),
        stride_time=col("stride_time"),
        stride_length=col("stride_length"),
        weights=w,
    )
