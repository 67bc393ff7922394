"""The impact state: the leg's state at touchdown, as every decision-maker sees it.

``s = [theta_hip, theta_knee, omega_hip, omega_knee, v_x, v_y]`` (rad, rad, rad/s, rad/s, m/s, m/s):
the full state ``x = [q, v]`` (8,) at a touchdown without the hip position, which the touchdown
condition (foot on the ground) and the translation invariance make redundant. One stride maps one
impact state to the next (:meth:`sebic.model.Leg.stride`).

:data:`STATE_SCALE` is the typical ("acceptable") deviation of each entry. It is the unit of every
distance between impact states in sebic (recovery tolerances, basins), of the LQR's default state
weight (Bryson's rule) and of the reset and exploration noise of the learning environment.
"""

from __future__ import annotations

import numpy as np

#: Names of the impact state's entries, in order.
IMPACT_NAMES: tuple[str, ...] = ("theta_hip", "theta_knee", "omega_hip", "omega_knee", "v_x", "v_y")
#: Their units.
IMPACT_UNITS: tuple[str, ...] = ("rad", "rad", "rad/s", "rad/s", "m/s", "m/s")
#: Index of the impact state's entries in the full state ``x = [q, v]`` (8,).
IMPACT_INDEX = np.array([0, 1, 4, 5, 6, 7])
#: Typical deviations (rad, rad, rad/s, rad/s, m/s, m/s): 0.05 rad, 0.5 rad/s, 0.1 m/s.
STATE_SCALE = np.array([0.05, 0.05, 0.5, 0.5, 0.1, 0.1])
STATE_SCALE.setflags(write=False)
IMPACT_INDEX.setflags(write=False)


def scaled_distance(states: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Per row of ``states`` (m, 6): ``min_r max_i |s_i - r_i| / STATE_SCALE_i`` over the rows ``r`` of
    ``reference`` (p, 6); shape (m,), dimensionless (the distance to the nearest reference state)."""
    a = np.asarray(states, dtype=float)[:, None, :]
    b = np.asarray(reference, dtype=float)[None, :, :]
    return np.min(np.max(np.abs(a - b) / STATE_SCALE, axis=2), axis=1)
