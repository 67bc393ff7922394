"""A stability bound a gait search can enforce: the gait's own LQR loop returns from finite pushes.

Linear stability is not enough on the stride map. It is piecewise smooth: a stick-slip switch or
an extra contact event near the fixed point changes its Jacobian from one side to the other. A gait
whose closed loop has spectral radius 0.8 in the AD Jacobian at the point can still fall from a push
of 1e-4 (a co-designed realisable gait does, docs/design.md). :class:`RecoveryBound` tests the
nonlinear map instead: from ``s* + radius * STATE_SCALE_i * e_i`` for every state direction ``i``
and both signs (12 starts, in one batched call per stride), the loop ``theta = theta* + K (s - s*)``
(:meth:`~sebic.optim.stride_feedback.StrideFeedback.from_lqr`, the default Bryson weights) must
walk ``horizon`` strides, every one ok, and end within ``contraction * radius`` of ``s*``
(:func:`~sebic.model.scaled_distance`, STATE_SCALE units).

The bound is a filter, not a smooth constraint: the constrained SQP (:mod:`sebic.optim.constrained`)
accepts an iterate only if it passes, so a search under it stops where the next step would lose it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sebic.model import STATE_SCALE, Leg, scaled_distance
from sebic.model import validation as check
from sebic.optim.stride_feedback import StrideFeedback


@dataclass(frozen=True)
class RecoveryBound:
    """Pushes of ``radius`` (STATE_SCALE units) along each of the 6 impact-state directions, both
    signs, from which the gait's LQR loop must come back to within ``contraction * radius`` of the
    gait in ``horizon`` strides, every stride ok. Defaults: half a typical deviation, 30 strides
    (the basins' horizon), a tenfold contraction."""

    radius: float = 0.5
    horizon: int = 30
    contraction: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", check.positive("RecoveryBound", "radius", self.radius))
        check.integer("RecoveryBound", "horizon", self.horizon, 1)
        c = check.positive("RecoveryBound", "contraction", self.contraction)
        if c >= 1.0:
            raise ValueError(f"RecoveryBound.contraction must be below 1, got {c}")
        object.__setattr__(self, "contraction", c)

    def starts(self, s_star: np.ndarray) -> np.ndarray:
        """The pushed impact states (12, 6): ``s* +- radius * STATE_SCALE_i e_i``, + first."""
        s = check.vector("s_star", s_star, 6)
        push = self.radius * np.diag(STATE_SCALE)
        return np.vstack([s + push, s - push])

    def distances(self, leg: Leg, s_star: np.ndarray, theta_star: np.ndarray) -> np.ndarray:
        """Each push's distance (12,) from the gait after ``horizon`` strides of the LQR loop
        (STATE_SCALE units; ``inf`` where a stride failed, or where no LQR gain exists)."""
        try:
            loop = StrideFeedback.from_lqr(leg, s_star, theta_star)
        except ValueError:
            return np.full(12, np.inf)
        x = self.starts(s_star)
        alive = np.ones(len(x), dtype=bool)
        for _ in range(self.horizon):
            idx = np.flatnonzero(alive)
            if not len(idx):
                break
            results = leg.strides(x[idx], loop.action(x[idx]))
            for i, r in zip(idx, results, strict=True):
                alive[i] = r.ok
                if r.ok:
                    x[i] = r.impact_state
        out = scaled_distance(x, np.asarray(s_star, dtype=float)[None, :])
        return np.where(alive, out, np.inf)

    def violation(self, leg: Leg, s_star: np.ndarray, theta_star: np.ndarray) -> str | None:
        """``None`` when every push comes back, else what failed (a constraint message)."""
        d = self.distances(leg, s_star, theta_star)
        bad = d > self.contraction * self.radius
        if not bad.any():
            return None
        fell = int(np.sum(np.isinf(d)))
        return (
            f"recovery: {int(bad.sum())} of 12 pushes of {self.radius:g} STATE_SCALE do not return within "
            f"{self.contraction * self.radius:g} in {self.horizon} strides under the gait's LQR ({fell} fall)"
        )
