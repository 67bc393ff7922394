"""The collocation NLP's scaled action: amplitudes in kN, pulse widths (FWHM) and centres in 10 ms.

The physical action ``theta = [A_x, A_y, sigma_x, sigma_y, mu_x, mu_y]`` (N, 1/s^2, s) spans seven
orders of magnitude and its ``sigma`` is the inverse square of a width; IPOPT works on
``u = [A / kN, FWHM / 10 ms, mu / 10 ms]``, every entry of order one.
"""

from __future__ import annotations

import numpy as np

from sebic.model import ActionBounds

FORCE_SCALE = 1000.0  # N
TIME_SCALE = 0.01  # s
WIDTH_SCALE = 0.01  # s


def to_unit(theta: np.ndarray) -> np.ndarray:
    """Physical action to the NLP's scaled variables ``[A / kN, FWHM / 10 ms, mu / 10 ms]``."""
    width = 2 * np.sqrt(np.log(2) / theta[2:4])
    return np.concatenate([theta[0:2] / FORCE_SCALE, width / WIDTH_SCALE, theta[4:6] / TIME_SCALE])


def from_unit(u: np.ndarray) -> np.ndarray:
    """The NLP's scaled action back to the physical one (the inverse of :func:`to_unit`)."""
    width = u[2:4] * WIDTH_SCALE
    return np.concatenate([u[0:2] * FORCE_SCALE, 4 * np.log(2) / width**2, u[4:6] * TIME_SCALE])


def interior_action(bounds: ActionBounds, theta: np.ndarray, margin: float = 0.02) -> np.ndarray:
    """``theta`` (6,) moved ``margin`` of the NLP's scaled bounds (at least ``margin`` units) inside
    ``bounds``: a problem that fixes an action by an equality at its bound has no interior for IPOPT."""
    lo, hi = unit_bounds(bounds.low, bounds.high)
    u = np.clip(to_unit(theta), lo + margin * np.maximum(1, np.abs(lo)), hi - margin * np.maximum(1, np.abs(hi)))
    return from_unit(u)


def unit_bounds(low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The box ``[low, high]`` (6,) of physical actions as bounds (6,), (6,) on the scaled ones."""
    a, b = to_unit(low), to_unit(high)
    return np.minimum(a, b), np.maximum(a, b)  # a larger sigma is a narrower pulse
