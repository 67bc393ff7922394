"""The speed family behind a speed-conditioned policy: its gain schedule and its evaluation speeds.

A config with ``env.v_ref_range`` trains one policy for the speeds of that range. The gaits of the
profile's speed family (:func:`sebic.optim.gain_schedule.load_speed_family`, or the file
``TrainingConfig.speed_family``) give, through their :class:`~sebic.optim.gain_schedule.GainSchedule`:

- the warm start's demonstrations and cloning targets (the schedule acting at each sub-env's speed);
- TD3+BC's anchor (:class:`~sebic.rl.td3_bc.ScheduledReference`);
- the episodes' baseline starts (the fixed point nearest the episode's speed) and the periodic
  evaluations' starts (:func:`evaluation_speeds`).
"""

from __future__ import annotations

import json
from pathlib import Path

from sebic.optim import Gait
from sebic.optim.gain_schedule import GainSchedule, load_speed_family
from sebic.optim.speed_family import SpeedFamily
from sebic.rl.config import TrainingConfig


def read_family(path: str | Path) -> SpeedFamily:
    """A speed family file (``sebic family --out``); ``ValueError`` naming it when it is not one."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"TrainingConfig.speed_family: no speed family file at {path}")
    try:
        return SpeedFamily.from_dict(json.loads(path.read_text()))
    except (ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"TrainingConfig.speed_family: {path} is not a speed family file ({exc})") from None


def speed_schedule(config: TrainingConfig, gait: Gait) -> GainSchedule | None:
    """The gain schedule of ``config``'s speed range on ``gait``'s leg (``None`` without
    ``env.v_ref_range``): the family's gaits within the range. ``ValueError`` when the family is of
    another profile than the gait, or the range is outside what it covers."""
    if config.env.v_ref_range is None:
        return None
    profile = gait.profile or "paper"
    family = load_speed_family(profile) if config.speed_family is None else read_family(config.speed_family)
    recorded = family.profile or "paper"
    if recorded != profile:
        raise ValueError(f"the speed family belongs to profile {recorded!r}, the gait to {profile!r}")
    low, high = config.env.v_ref_range
    try:
        return GainSchedule.from_family(family, gait.leg, low, high)
    except ValueError as exc:
        raise ValueError(f"TrainingConfig.env.v_ref_range: {exc}") from None


def evaluation_speeds(v_ref_range: tuple[float, float], schedule: GainSchedule) -> tuple[float, ...]:
    """The speeds (m/s) a speed-conditioned policy is evaluated at: the schedule's speeds nearest the
    range's ends and middle (distinct, increasing)."""
    low, high = v_ref_range
    picks = {schedule.speeds[schedule.index(v)] for v in (low, 0.5 * (low + high), high)}
    return tuple(sorted(picks))
