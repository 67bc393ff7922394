"""Passive parameters as design variables (co-design): their names, default bounds and scales.

A co-design search moves some :class:`~sebic.model.PassiveParams` fields (``free_passive``) with
the gait. Every method keeps them in :data:`PASSIVE_BOUNDS` (or the bounds of
:func:`codesign_bounds`, which can raise the dampers' floor) and steps them in the scaled units of
:func:`passive_scale`; :func:`with_passive` gives the leg with a new design.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import numpy as np

from sebic.model import Leg, PassiveParams
from sebic.model import validation as check
from sebic.model.passive import PASSIVE_FIELDS

#: Names of the passive parameters a search may free, in the packed vector's order.
PASSIVE_NAMES: tuple[str, ...] = PASSIVE_FIELDS

#: Default bounds of each free passive parameter: N m/rad, N m s/rad, rad, rad^-2.
PASSIVE_BOUNDS: dict[str, tuple[float, float]] = {
    "k_hip": (10.0, 400.0),
    "k_knee": (5.0, 300.0),
    "b_hip": (0.0, 20.0),
    "b_knee": (0.0, 20.0),
    "rest_hip": (-np.pi / 2 - 0.8, -np.pi / 2 + 0.8),
    "rest_knee": (-1.5, 0.3),
    "cubic_hip": (0.0, 20.0),
    "cubic_knee": (0.0, 20.0),
}


DAMPERS: tuple[str, ...] = ("b_hip", "b_knee")


def codesign_bounds(min_damping: float = 0.0) -> dict[str, tuple[float, float]]:
    """:data:`PASSIVE_BOUNDS` with both dampers' lower bound raised to ``min_damping`` (N m s/rad).

    A co-design without a floor drives the dampers to zero (a damper only takes out energy the
    pulses must put back); a real joint has friction, so a floor is the physical bound.
    """
    floor = check.non_negative("codesign_bounds", "min_damping", min_damping)
    top = min(PASSIVE_BOUNDS[n][1] for n in DAMPERS)
    if floor > top:
        raise ValueError(f"codesign_bounds.min_damping must be at most {top} N m s/rad, got {floor}")
    return {n: (max(lo, floor), hi) if n in DAMPERS else (lo, hi) for n, (lo, hi) in PASSIVE_BOUNDS.items()}


def check_free_passive(owner: str, names: Sequence[str]) -> tuple[str, ...]:
    """``names`` as a tuple, each a :data:`PASSIVE_NAMES` entry and none repeated (``ValueError`` naming ``owner``)."""
    names = tuple(names)
    for name in names:
        check.choice(owner, "free_passive", name, PASSIVE_NAMES)
    if len(set(names)) != len(names):
        raise ValueError(f"{owner}.free_passive repeats a name: {names}")
    return names


def passive_scale(name: str, value: float) -> float:
    """The scaled unit of passive parameter ``name`` at ``value``: 0.1 rad (rest angles), else ``max(|value|, 1)``."""
    return 0.1 if name.startswith("rest") else max(abs(value), 1.0)


def passive_values(leg: Leg, names: Sequence[str]) -> np.ndarray:
    """The leg's current values of the passive parameters ``names``, shape (len(names),)."""
    return np.array([getattr(leg.passive, n) for n in names], dtype=float)


def passive_design(
    passive: PassiveParams,
    names: Sequence[str],
    values: Sequence[float],
    bounds: Mapping[str, tuple[float, float]] = PASSIVE_BOUNDS,
) -> PassiveParams:
    """``passive`` with the parameters ``names`` set to ``values``, each clipped to its ``bounds``."""
    changes = {n: float(np.clip(v, *bounds[n])) for n, v in zip(names, values, strict=True)}
    return dataclasses.replace(passive, **changes) if changes else passive


def with_passive(
    leg: Leg,
    names: Sequence[str],
    values: Sequence[float],
    bounds: Mapping[str, tuple[float, float]] = PASSIVE_BOUNDS,
) -> Leg:
    """``leg`` with the passive parameters ``names`` set to ``values``, each clipped to its ``bounds``."""
    return leg.with_(passive=passive_design(leg.passive, names, values, bounds)) if names else leg
