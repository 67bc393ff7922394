"""Residual actions: a policy that corrects the model-based controller instead of replacing it.

With ``EnvConfig.residual = r > 0`` the agent's action ``a`` in ``[-1, 1]^6`` is not the pulse
parameters themselves but a correction of the gain schedule's (Silver et al. 2018, "Residual policy
learning"; Johannink et al. 2019):

    u = clip(u_base(s, v_ref) + r a, -1, 1),   theta = bounds.from_unit(u)

where ``u_base`` is the schedule's action (:class:`~sebic.optim.gain_schedule.GainSchedule`: the LQR
stride feedback of the speed family's gait nearest ``v_ref``) in the same scaled units. ``r`` is the
largest correction as a share of the scaled box's half-width: 0.25 lets each parameter move a
quarter of the way from the box's middle to its edge, either way, from where the schedule puts it.
A policy that outputs 0 is the schedule, so it tracks v_ref from the start, and whatever the
phases teach it stays within ``r`` of a controller that does. Without a speed range the base is the
training gait's own stride feedback, a schedule of one speed.

:class:`ResidualAction` composes and inverts the map and travels with the policy
(:class:`~sebic.rl.policy.PolicyController` records it in the policy's JSON), so a saved policy
acts the same in evaluation, robustness studies and the report as in training.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch as th
from torch import nn

from sebic.model import ActionBounds
from sebic.model import validation as check
from sebic.optim import Gait
from sebic.optim.gain_schedule import GainSchedule

#: The largest residual scale: 2 lets a correction reach any point of the box from any base.
RESIDUAL_HIGH = 2.0


@dataclass(frozen=True)
class ResidualAction:
    """``u = clip(u_base(s, v_ref) + scale a, -1, 1)`` (module docstring): ``schedule`` the base,
    ``scale`` in ``(0, RESIDUAL_HIGH]``."""

    schedule: GainSchedule
    scale: float

    def __post_init__(self) -> None:
        if not isinstance(self.schedule, GainSchedule):
            raise ValueError(f"ResidualAction.schedule must be a GainSchedule, got {type(self.schedule).__name__}")
        scale = check.real("ResidualAction", "scale", self.scale, low=0.0, high=RESIDUAL_HIGH, high_open=False)
        object.__setattr__(self, "scale", scale)

    @classmethod
    def around_gait(cls, gait: Gait, scale: float) -> ResidualAction:
        """The residual on ``gait``'s own LQR stride feedback (a schedule of the gait's one speed)."""
        effort = float(gait.metrics.get("effort", float("nan")))
        schedule = GainSchedule((gait.options.v_ref,), (gait.controller(),), (effort,), gait.profile)
        return cls(schedule, scale)

    @property
    def bounds(self) -> ActionBounds:
        """The action box the schedule's feedbacks clip to."""
        return self.schedule.feedbacks[0].bounds

    def base(self, states: np.ndarray, v_ref: float) -> np.ndarray:
        """The schedule's scaled actions (n, 6) at impact states (n, 6) and reference speed ``v_ref`` (m/s)."""
        s = check.batch("states", states, 6)
        return np.clip(self.bounds.to_unit(self.schedule.action(s, v_ref)), -1.0, 1.0)

    def compose(self, states: np.ndarray, v_ref: float, actions: np.ndarray) -> np.ndarray:
        """The scaled actions (n, 6) the residual ``actions`` (n, 6) in ``[-1, 1]`` make at ``states`` (n, 6)."""
        a = np.clip(np.asarray(actions, dtype=float).reshape(-1, 6), -1.0, 1.0)
        return np.clip(self.base(states, v_ref) + self.scale * a, -1.0, 1.0)

    def relative(self, states: np.ndarray, v_ref: float, unit: np.ndarray) -> np.ndarray:
        """The residual actions (n, 6) nearest to making the scaled actions ``unit`` (n, 6): the inverse
        of :meth:`compose`, clipped to ``[-1, 1]`` where ``unit`` lies beyond the residual's reach."""
        u = np.asarray(unit, dtype=float).reshape(-1, 6)
        return np.clip((u - self.base(states, v_ref)) / self.scale, -1.0, 1.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (the policy file's ``residual`` entry)."""
        return {"scale": self.scale, "schedule": self.schedule.to_dict()}

    @classmethod
    def from_dict(cls, data: dict[str, Any], bounds: ActionBounds) -> ResidualAction:
        """What :meth:`to_dict` wrote, on ``bounds``; ``ValueError`` naming what is wrong."""
        if not isinstance(data, dict) or "scale" not in data or "schedule" not in data:
            raise ValueError(f"a residual record needs 'scale' and 'schedule', got {data!r:.80}")
        return cls(GainSchedule.from_dict(data["schedule"], bounds), data["scale"])


class ZeroResidual(nn.Module):
    """TD3+BC's reference for a residual policy: the schedule itself, a residual of zero (batch, 6)."""

    def forward(self, obs: th.Tensor) -> th.Tensor:
        return th.zeros(obs.shape[0], 6, dtype=obs.dtype, device=obs.device)


__all__ = ["RESIDUAL_HIGH", "ResidualAction", "ZeroResidual"]
