"""A stride's functions and their forward-difference Jacobian in one batched simulator call.

For the SQP-type searches on the fixed-point family (:mod:`sebic.optim.constrained`,
:func:`sebic.optim.gait_search.continue_in_speed`): at a point ``x`` of scaled unknowns
``[s, theta] / scale`` (12,), :meth:`StrideFunctions.values` returns the function vector ``f`` (12,)
of the stride from ``(s, theta)`` and ``df/dx`` (12, 12), both from one call of 13 strides
(:meth:`sebic.model.Leg.strides`): the point and a forward step along each unknown (backwards where
the step would leave the action bounds). Rows (:data:`ROWS`): the periodicity ``S(s) - s`` (6),
the mean speed (m/s), the stance fraction, the contact friction demand, the peak ground force
(the ground's own, BW), ``E_t`` (N s/m), the ground's own friction demand and the demand while
the foot sticks continued past a loaded slip (``stick_friction_continued``): a slip out of
sticking above the force floor pins the demand at ``mu_stick`` whatever the gait does, so there
the row is ``mu_stick`` plus the slip's load above the floor (``StrideResult.slip_load``, in BW).
It is continuous where the slip moves below the floor (the demand at the floor crossing then tends
to ``mu_stick``) and gives a search that must remove the slip its gradient. (While the foot slides
the demand is ``mu_slide`` exactly, whatever the gait does.) A stride that is not ok
gives NaN rows. The last point's values are cached (and the last point's ``f`` alone). With
``central=True`` the Jacobian is of second order (:data:`CENTRAL_STEP`, ``1 + 2 n`` strides), for the
refinement of an optimum (:func:`sebic.optim.active_set.refine_on_face`).

Co-design: with ``free_passive`` (names of :class:`~sebic.model.PassiveParams` fields) the point
is ``[s, theta, p] / scale`` (12 + m,), ``p`` those parameters inside
:data:`~sebic.optim.design_variables.PASSIVE_BOUNDS`, and the Jacobian has 12 + m columns (13 + m
strides per call, each with its own design).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from sebic.model import Leg, PassiveParams
from sebic.optim.design_variables import PASSIVE_BOUNDS, check_free_passive, passive_design

#: Row names of :meth:`StrideFunctions.values`.
ROWS: tuple[str, ...] = (
    *(f"periodicity_{i}" for i in range(6)),
    "speed",
    "stance_fraction",
    "friction",
    "peak_ground_bw",
    "effort",
    "ground_friction",
    "stick_friction_continued",
)
ROW = {name: i for i, name in enumerate(ROWS)}
#: Forward-difference step (scaled units).
FD_STEP = 1e-6
#: Step of the second-order differences (``central=True``, scaled units): their truncation error is
#: of order CENTRAL_STEP^2, and the stride's rounding noise (near 1e-13 in E_t) is divided by a step
#: ten times the forward one's.
CENTRAL_STEP = 1e-5


class StrideFunctions:
    """Values and forward-difference Jacobians of :data:`ROWS` for ``leg`` at scaled points
    (``scale`` (12 + m,), ``m = len(free_passive)``, the design inside ``passive_bounds``)."""

    def __init__(
        self,
        leg: Leg,
        scale: np.ndarray,
        free_passive: tuple[str, ...] = (),
        passive_bounds: Mapping[str, tuple[float, float]] = PASSIVE_BOUNDS,
        central: bool = False,
    ) -> None:
        self.central = bool(central)
        self.free_passive = check_free_passive("StrideFunctions", free_passive)
        self.passive_bounds = passive_bounds
        self.leg, self.scale = leg, np.asarray(scale, dtype=float)
        if self.scale.shape != (12 + len(self.free_passive),):
            raise ValueError(f"StrideFunctions: scale must have shape ({12 + len(self.free_passive)},)")
        b = leg.actuation.bounds
        p_lo, p_hi = (np.array([passive_bounds[n][i] for n in self.free_passive]) for i in (0, 1))
        #: Scaled box of the unknowns: free impact state, the action and the design inside their bounds.
        self.lo = np.concatenate([np.full(6, -np.inf), b.low, p_lo]) / self.scale
        self.hi = np.concatenate([np.full(6, np.inf), b.high, p_hi]) / self.scale
        self._key: bytes | None = None
        self._val: tuple[np.ndarray, np.ndarray] | None = None
        self._key_f: bytes | None = None
        self._val_f: np.ndarray | None = None

    def designs(self, Z: np.ndarray) -> list[PassiveParams] | None:
        """The passive design of each unscaled point of ``Z`` (n, 12 + m); None without co-design."""
        if not self.free_passive:
            return None
        return [passive_design(self.leg.passive, self.free_passive, z[12:], self.passive_bounds) for z in Z]

    def _rows(self, X: np.ndarray) -> np.ndarray:
        """:data:`ROWS` (n, 13) of the strides from the scaled points ``X`` (n, 12 + m), in one call."""
        Z = X * self.scale
        F = np.full((len(Z), len(ROWS)), np.nan)
        bw = self.leg.body_weight
        floor = self.leg.settings.grf_floor * bw
        mu_stick = self.leg.ground.mu_stick
        results = self.leg.strides(Z[:, :6], Z[:, 6:12], passive=self.designs(Z))
        for i, (z, r) in enumerate(zip(Z, results, strict=True)):
            if r.ok:
                extra = [
                    r.mean_velocity,
                    r.stance_fraction,
                    r.peak_friction,
                    r.peak_ground_force / bw,
                    r.effort,
                    r.ground_friction,
                    mu_stick + (r.slip_load - floor) / bw if r.slip_load > floor else r.stick_friction,
                ]
                F[i] = np.concatenate([r.impact_state - z[:6], extra])
        return F

    def value(self, x: np.ndarray) -> np.ndarray:
        """``f`` (13,) at ``x`` (12 + m,) alone: one stride (a trial point that may be rejected), bit for
        bit the first row of :meth:`values` (the strides of a batch do not interact)."""
        key = x.tobytes()
        if self._key == key:
            return self._val[0]
        if self._key_f != key:
            self._key_f, self._val_f = key, self._rows(x[None, :])[0]
        return self._val_f

    def values(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(f (13,), df/dx (13, 12 + m))`` at ``x`` (12 + m,)."""
        if self._key == x.tobytes():
            return self._val
        if self.central:
            J, F0 = self._second_order(x)
            self._key, self._val = x.tobytes(), (F0, J)
            return self._val
        sign = np.where(x + FD_STEP <= self.hi, 1.0, -1.0)
        F = self._rows(np.vstack([x, x + FD_STEP * np.diag(sign)]))
        J = ((F[1:] - F[0]) / (FD_STEP * sign)[:, None]).T
        self._key, self._val = x.tobytes(), (F[0], J)
        return self._val

    def _second_order(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(df/dx, f)`` by second-order differences in one call of ``1 + 2 n`` strides: central
        where both steps stay in the box, else the one-sided three-point formula away from the bound."""
        n, h = x.size, CENTRAL_STEP
        inside = (x + h <= self.hi) & (x - h >= self.lo)
        side = np.where(inside, 0.0, np.where(x + h > self.hi, -1.0, 1.0))  # 0: central, else the direction
        E = h * np.eye(n)
        first = np.where(inside[:, None], x + E, x + side[:, None] * E)
        second = np.where(inside[:, None], x - E, x + 2 * side[:, None] * E)
        F = self._rows(np.vstack([x, first, second]))
        F0, F1, F2 = F[0], F[1 : n + 1], F[n + 1 :]
        central = (F1 - F2) / (2 * h)
        one_sided = (-3 * F0 + 4 * F1 - F2) / (2 * h * np.where(side == 0, 1.0, side))[:, None]
        return np.where(inside[:, None], central, one_sided).T, F0
