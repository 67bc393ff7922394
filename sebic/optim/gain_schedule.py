"""The gain-scheduled baseline: one LQR stride feedback per gait of a speed family, chosen by speed.

A :class:`~sebic.optim.speed_family.SpeedFamily` holds the least-effort gait of a leg at each speed.
:meth:`GainSchedule.from_family` takes the family's ok gaits within a speed range and computes, at
each, the LQR stride feedback :meth:`~sebic.optim.stride_feedback.StrideFeedback.from_lqr` (Bryson
weights, AD Jacobians at the fixed point; about 0.15 s per gait). At a reference speed ``v_ref`` the
schedule acts with the feedback of the gait nearest in speed (ties go to the slower gait):

    theta = clip(theta*_j + K_j (s - s*_j), bounds),   j = argmin_i |v_i - v_ref|

Between two family speeds it therefore walks at the nearer one; the family's spacing (0.1 m/s for
the shipped ones) bounds that error at half the spacing.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from importlib.resources import files

import numpy as np

from sebic.model import ActionBounds, Leg
from sebic.model import validation as check
from sebic.optim.speed_family import SpeedFamily
from sebic.optim.stride_feedback import StrideFeedback

#: Slack (m/s) when testing that a speed range lies within a family's speeds (their float rounding).
RANGE_SLACK = 1e-9
#: The shipped speed family of a profile, in ``sebic/data``.
FAMILY_RESOURCE = "speed_family_{profile}.json"


def load_speed_family(profile: str) -> SpeedFamily:
    """The shipped speed family of ``profile`` (``sebic/data/speed_family_PROFILE.json``; ``make
    baseline`` regenerates it); ``ValueError`` when none is shipped."""
    entry = files("sebic.data").joinpath(FAMILY_RESOURCE.format(profile=profile))
    if not entry.is_file():
        raise ValueError(f"profile {profile!r} ships no speed family (sebic family --profile {profile})")
    return SpeedFamily.from_dict(json.loads(entry.read_text()))


@dataclass(frozen=True)
class GainSchedule:
    """Stride feedbacks at increasing ``speeds`` (k,) m/s: ``feedbacks[i]`` the LQR feedback of the
    family's gait at ``speeds[i]``, ``efforts[i]`` its E_t (N s/m, the family's optimum there);
    ``profile`` the family's."""

    speeds: tuple[float, ...]
    feedbacks: tuple[StrideFeedback, ...]
    efforts: tuple[float, ...]
    profile: str | None = None

    def __post_init__(self) -> None:
        speeds = tuple(float(v) for v in self.speeds)
        if not speeds or len(self.feedbacks) != len(speeds) or len(self.efforts) != len(speeds):
            raise ValueError("GainSchedule needs one feedback and one effort per speed, and at least one speed")
        if any(b <= a for a, b in zip(speeds[:-1], speeds[1:], strict=True)):
            raise ValueError(f"GainSchedule.speeds must increase, got {list(speeds)}")
        if not all(isinstance(f, StrideFeedback) for f in self.feedbacks):
            raise ValueError("GainSchedule.feedbacks must be StrideFeedback")
        object.__setattr__(self, "speeds", speeds)
        object.__setattr__(self, "feedbacks", tuple(self.feedbacks))
        object.__setattr__(self, "efforts", tuple(float(e) for e in self.efforts))

    @classmethod
    def from_family(
        cls, family: SpeedFamily, leg: Leg, low: float | None = None, high: float | None = None
    ) -> GainSchedule:
        """The schedule of ``family``'s ok gaits with speeds in ``[low, high]`` (default: all), on ``leg``
        (the family's leg; its fixed points are checked to re-simulate on it within 1e-6).

        ``ValueError`` when ``[low, high]`` is not within the family's ok speeds (naming both ranges),
        when the range holds no ok gait, or when the LQR of a gait fails (naming its speed).
        """
        if not isinstance(family, SpeedFamily):
            raise ValueError(f"family must be a SpeedFamily, got {type(family).__name__}")
        rows = sorted(family.ok_rows(), key=lambda r: r["v_ref"])
        if not rows:
            raise ValueError("the speed family has no ok gait")
        v_min, v_max = rows[0]["v_ref"], rows[-1]["v_ref"]
        lo = v_min if low is None else check.positive("GainSchedule", "low", low)
        hi = v_max if high is None else check.positive("GainSchedule", "high", high)
        if hi < lo:
            raise ValueError(f"speed range [{lo}, {hi}] m/s is empty (high below low)")
        if lo < v_min - RANGE_SLACK or hi > v_max + RANGE_SLACK:
            raise ValueError(
                f"speed range [{lo}, {hi}] m/s is outside what the speed family covers, "
                f"[{v_min}, {v_max}] m/s (profile {family.profile!r})"
            )
        chosen = [r for r in rows if lo - RANGE_SLACK <= r["v_ref"] <= hi + RANGE_SLACK]
        if not chosen:
            raise ValueError(f"the speed family has no ok gait within [{lo}, {hi}] m/s")
        feedbacks = []
        for r in chosen:
            try:
                feedbacks.append(StrideFeedback.from_lqr(leg, np.array(r["impact_state"]), np.array(r["theta"])))
            except ValueError as exc:
                raise ValueError(f"the speed family's gait at {r['v_ref']} m/s has no LQR feedback: {exc}") from None
        return cls(
            tuple(r["v_ref"] for r in chosen), tuple(feedbacks), tuple(r["effort"] for r in chosen), family.profile
        )

    @property
    def range(self) -> tuple[float, float]:
        """The lowest and highest scheduled speed (m/s)."""
        return self.speeds[0], self.speeds[-1]

    def index(self, v_ref: float) -> int:
        """The index of the scheduled speed nearest ``v_ref`` (m/s; ties to the slower)."""
        v = check.real("GainSchedule", "v_ref", v_ref, low=-math.inf, low_open=True)
        return int(np.argmin(np.abs(np.asarray(self.speeds) - v)))

    def feedback(self, v_ref: float) -> StrideFeedback:
        """The feedback of the gait nearest ``v_ref``."""
        return self.feedbacks[self.index(v_ref)]

    def action(self, state: np.ndarray, v_ref: float) -> np.ndarray:
        """The schedule's action (6,) (or (n, 6)) for impact state(s) ``state`` at reference speed ``v_ref``."""
        return self.feedback(v_ref).action(state)

    def fixed_point(self, v_ref: float) -> np.ndarray:
        """The impact state ``s*`` (6,) of the gait nearest ``v_ref``."""
        return self.feedback(v_ref).s_star.copy()

    def effort(self, v_ref: float) -> float:
        """The family's optimal E_t (N s/m) at the speed nearest ``v_ref``."""
        return self.efforts[self.index(v_ref)]

    def to_dict(self) -> dict:
        """JSON-ready: the speeds, efforts, profile and each feedback's ``s_star``, ``theta_star`` and
        ``K`` (the bounds are the owner's to record; :meth:`from_dict` takes them back)."""
        fbs = self.feedbacks
        return {
            "speeds": list(self.speeds),
            "efforts": list(self.efforts),
            "profile": self.profile,
            "s_star": [f.s_star.tolist() for f in fbs],
            "theta_star": [f.theta_star.tolist() for f in fbs],
            "K": [f.K.tolist() for f in fbs],
        }

    @classmethod
    def from_dict(cls, data: dict, bounds: ActionBounds) -> GainSchedule:
        """The schedule :meth:`to_dict` wrote, its feedbacks clipped to ``bounds``; ``ValueError`` naming
        the missing or malformed entry."""
        try:
            rows = zip(data["s_star"], data["theta_star"], data["K"], strict=True)
            feedbacks = tuple(StrideFeedback(np.array(s), np.array(t), np.array(k), bounds) for s, t, k in rows)
            return cls(tuple(data["speeds"]), feedbacks, tuple(data["efforts"]), data.get("profile"))
        except (KeyError, TypeError) as exc:
            raise ValueError(f"not a gain schedule record (missing or malformed {exc})") from None
