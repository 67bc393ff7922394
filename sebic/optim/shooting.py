"""Optimal gaits directly on the simulator's stride map: projected gradient on the family of
fixed points.

With the action free, the fixed points of the stride map at a given speed form a manifold (12
unknowns ``[s, theta]``, 7 equations: periodicity and speed). Each iteration takes the gradient of
``E_t`` (AD stride sensitivities), projects it onto the tangent space of that manifold (the null
space of the constraint Jacobian, in scaled variables), steps along it, and returns to the manifold
with :func:`sebic.optim.fixed_point.polish_fixed_point`; a step is accepted when the polished
point's ``E_t`` is lower (backtracking otherwise). Every iterate is a gait of the simulator itself,
with its exact event semantics, so this is the method whose result needs no correction; the
collocation NLP is faster per iteration but its smoothed friction only approximates the ground.
Action bounds are kept by projecting steps onto the box.

Co-design: with ``free_passive`` (names of :class:`~sebic.model.PassiveParams` fields), those
parameters join the unknowns (their AD sensitivities come from the same forward pass), bounded by
:data:`sebic.optim.design_variables.PASSIVE_BOUNDS`; each step moves them too, then the polish returns
``(s, theta)`` to the fixed-point family of the leg with the new springs and dampers.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from sebic.model import Leg
from sebic.model import validation as check
from sebic.model.sensitivity import METRIC_NAMES
from sebic.optim.design_variables import PASSIVE_NAMES, passive_scale, with_passive
from sebic.optim.fixed_point import FixedPointResult, polish_fixed_point, variable_scales

_ROW = {name: i for i, name in enumerate(METRIC_NAMES)}


@dataclass(frozen=True)
class ShootingResult:
    """Outcome of :func:`optimise_on_simulator`: ``ok`` (a gait was found and the iteration
    stopped on a small projected gradient or step), ``message``, the gait (a
    :class:`~sebic.optim.fixed_point.FixedPointResult`), its ``effort`` E_t (N s/m) per iteration in
    ``history``, the ``iterations`` and wall time (s); ``leg`` the model of the gait (with the
    co-designed passive parameters, if any)."""

    ok: bool
    message: str
    gait: FixedPointResult
    history: tuple[float, ...]
    iterations: int
    solve_time: float
    leg: Leg | None = None

    @property
    def effort(self) -> float:
        return self.gait.stride.effort


def _effort_gradient(fp: FixedPointResult, dp: np.ndarray | None) -> np.ndarray:
    j, r = fp.jacobian, fp.stride
    rows = {
        name: np.concatenate(
            [j.metrics_ds[_ROW[name]], j.metrics_dtheta[_ROW[name]], [] if dp is None else dp[_ROW[name]]]
        )
        for name in ("int_actuation", "stride_length")
    }
    length = r.stride_length
    return rows["int_actuation"] / abs(length) - r.int_actuation * np.sign(length) * rows["stride_length"] / length**2


def optimise_on_simulator(
    leg: Leg,
    impact_state: np.ndarray,
    theta: np.ndarray,
    *,
    v_ref: float = 1.5,
    max_iter: int = 40,
    step: float = 0.05,
    tol: float = 1e-4,
    free_passive: tuple[str, ...] = (),
) -> ShootingResult:
    """Lower-``E_t`` fixed point of ``leg``'s stride map at ``v_ref``, from a nearby start.

    ``step`` is the first trial step's length in scaled variables; ``tol`` stops the iteration when
    the relative decrease of ``E_t`` over an accepted step falls below it; ``free_passive`` names the
    passive parameters to co-design.
    """
    check.vector("impact_state", impact_state, 6)
    check.vector("theta", theta, 6)
    check.positive("optimise_on_simulator", "v_ref", v_ref)
    for name in free_passive:
        check.choice("optimise_on_simulator", "free_passive", name, PASSIVE_NAMES)
    idx = [PASSIVE_NAMES.index(n) for n in free_passive]
    t_start = time.perf_counter()
    fp = polish_fixed_point(leg, impact_state, theta, v_ref=v_ref)
    if not fp.ok:
        return ShootingResult(
            False, f"no gait near the start: {fp.message}", fp, (), 0, time.perf_counter() - t_start, leg
        )
    b = leg.actuation.bounds
    history = [fp.stride.effort]
    message = f"stopped after {max_iter} iterations"
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007
        p_now = leg.passive.vector()[idx]
        scale = np.concatenate(
            [variable_scales(leg, fp.theta), [passive_scale(n, v) for n, v in zip(free_passive, p_now, strict=True)]]
        )
        j = fp.jacobian
        dpm = None
        Cp = np.zeros((6, 0))
        dvp = np.zeros(0)
        if free_passive:
            j = leg.stride_jacobian(fp.impact_state, fp.theta, passive=True)
            Cp, dpm = j.C[:, idx], j.metrics_dpassive[:, idx]
            dvp = dpm[_ROW["mean_velocity"]]
        C = np.vstack(
            [
                np.hstack([j.A - np.eye(6), j.B, Cp]),
                np.concatenate([j.metrics_ds[_ROW["mean_velocity"]], j.metrics_dtheta[_ROW["mean_velocity"]], dvp]),
            ]
        )
        C = C * scale
        g = _effort_gradient(dataclasses.replace(fp, jacobian=j), dpm) * scale
        if not (np.all(np.isfinite(C)) and np.all(np.isfinite(g))):
            message = "non-finite sensitivities at the current gait"
            break
        _, sv, vt = np.linalg.svd(C)
        null = vt[np.sum(sv > 1e-9 * sv[0]) :].T
        d = -null @ (null.T @ g)
        if np.linalg.norm(d) < 1e-12:
            message = "projected gradient vanished"
            break
        d /= np.linalg.norm(d)
        z = np.concatenate([fp.impact_state, fp.theta, p_now]) / scale
        accepted = False
        for trial_step in step * 0.5 ** np.arange(6):
            x = (z + trial_step * d) * scale
            th = b.clip(x[6:12])
            trial_leg = with_passive(leg, free_passive, x[12:])
            cand = polish_fixed_point(trial_leg, x[:6], th, v_ref=v_ref)
            if cand.ok and cand.stride.effort < fp.stride.effort and cand.stride.int_hip_surface == 0.0:
                accepted = True
                break
        if not accepted:
            message = "no descent step (a local minimum on the fixed-point family, at this resolution)"
            break
        gain = (fp.stride.effort - cand.stride.effort) / fp.stride.effort
        fp, leg = cand, trial_leg
        history.append(fp.stride.effort)
        if gain < tol:
            message = f"relative decrease {gain:.1e} below {tol:g}"
            break
        step = min(2 * trial_step, 0.5)
    return ShootingResult(True, message, fp, tuple(history), it, time.perf_counter() - t_start, leg)
