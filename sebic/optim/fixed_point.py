"""Periodic gaits as fixed points of the simulator's own stride map.

A gait is a pair ``(s*, theta*)`` with ``S(s*, theta*) = s*``, ``S`` the stride map of
:meth:`sebic.model.Leg.stride` (impact state ``s`` (6,) at one touchdown to the next) and
``theta`` (6,) the action. :func:`polish_fixed_point` refines an approximate gait (for instance
the solution of a collocation NLP, whose smoothed contact law differs slightly from the
simulator's) until the simulator itself repeats it.

Method: damped Gauss-Newton on the residual

    r(s, theta) = [S(s, theta) - s ;  mean_velocity(s, theta) - v_ref]     (7,) or (6,)

(the speed row, in m/s, only when ``v_ref`` is given) with the AD stride sensitivities
(:meth:`sebic.model.Leg.stride_jacobian`). The unknowns are ``s`` (6) and, with
``free_theta=True``, ``theta`` (6): the system is underdetermined, and each step is the
minimum-norm solution in scaled variables (:func:`variable_scales`: impact state unscaled, since
its entries are rad, rad/s and m/s of order one; amplitudes by the bounds' span; ``sigma`` by its
starting value; ``mu`` by 10 ms), so the polished gait stays close to the starting point. The
action is kept in ``leg.actuation.bounds``: entries at a bound whose step points outwards are held
(removed from the step and the step recomputed), and each trial point is projected onto the box.
A backtracking line search on ``||r||_2`` accepts the first trial that decreases it
sufficiently; a trial whose stride does not end ``ok`` is a rejected step, not an error. After a
step that shrinks ``||r||`` at least tenfold to below 1e-4 (:data:`CHORD_RATIO`,
:data:`CHORD_BELOW`) the next step reuses the same Jacobian (a chord step: one stride instead of
an AD pass, about 50 times cheaper); a chord step that fails its line search refreshes the
Jacobian and retries. The result always carries the Jacobian at its own point. On the paper
profile a warm solve (1.5 -> 1.6 m/s) takes 7 AD passes instead of 9 and the cold one 49 instead
of 64, reaching the same gait to 1e-8.

Safety net for a non-smooth map. Newton converges quadratically where the stride map is smooth
(residuals of 1e-13 are typical). Before commit 9ca4922 the map had small, dense jumps (about 1e-6
in the impact state under input changes of 1e-9, from where the event location ended its step),
and near convergence trials landed on jumped pieces; it is now smooth to ~1e-12 at the test gaits,
but step-count changes at events can still cause jumps at the level of the integrator's error.
When the line search fails, the full and half steps are retried from 32 nearby points in the null
space of the scaled Jacobian (one batched call, :func:`_rescue`); the message counts such rescues.

With ``free_theta`` and a ``v_ref``, the fixed points form a family (12 unknowns, 7 equations),
so the result is *a* fixed point near the start, not a particular one. Gaits whose foot slides
through the whole stance have an exactly neutral speed direction (see :mod:`sebic.optim.floquet`),
so for them any ``v_ref`` is reachable by changing ``v_x`` alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sebic.model import Leg, StrideResult
from sebic.model import validation as check
from sebic.model.sensitivity import METRIC_NAMES, StrideJacobian

#: Acceptance thresholds: periodicity (max abs over the six components) and relative speed error.
PERIODICITY_TOL = 1e-8
SPEED_TOL = 1e-4
#: Scale (s) of the pulse centres ``mu`` in the scaled variables.
MU_SCALE = 0.01
_V = METRIC_NAMES.index("mean_velocity")
_MIN_STEP = 2.0**-12  # smallest line-search fraction
_ARMIJO = 1e-4
#: Chord steps: after a step that shrinks ``||r||`` at least ``CHORD_RATIO``-fold to at most
#: ``CHORD_BELOW``, the next step reuses the Jacobian (one stride instead of an AD pass); a chord step
#: that fails refreshes it. Below 1e-4 the chord moves the polished point by under 1e-8, so re-solving
#: reproduces the shipped gaits; from 1e-3 it moves the optimiser's stopping point by 1e-5.
CHORD_RATIO = 0.1
CHORD_BELOW = 1e-4


@dataclass(frozen=True)
class FixedPointResult:
    """Outcome of :func:`polish_fixed_point`.

    ``impact_state`` (6,) and ``theta`` (6,) are the final (on failure: the best) point, ``stride``
    the simulator's stride from it, ``residual`` = ``max |S(s, theta) - s|`` there (rad, rad/s,
    m/s mixed, as the impact state), ``speed_error`` = ``(mean_velocity - v_ref) / v_ref`` (NaN when
    no ``v_ref`` was given), ``iterations`` the Newton steps taken, ``jacobian`` the AD stride
    Jacobian at the final point (``None`` when its stride is not ``ok``). ``message`` says why the
    iteration stopped and, on failure, the reason and the best residual reached.
    """

    ok: bool
    message: str
    impact_state: np.ndarray
    theta: np.ndarray
    stride: StrideResult
    residual: float
    speed_error: float
    iterations: int
    jacobian: StrideJacobian | None


def variable_scales(leg: Leg, theta: np.ndarray) -> np.ndarray:
    """Scales (12,) of the unknowns ``[s, theta]`` used by the minimum-norm step.

    ``s``: 1 (rad, rad/s, m/s). ``A_x``, ``A_y``: the bounds' span (N; 1 where the span is zero).
    ``sigma_x``, ``sigma_y``: their value in ``theta`` (1/s^2), at least the lower bound.
    ``mu_x``, ``mu_y``: :data:`MU_SCALE` (s).
    """
    b = leg.actuation.bounds
    span = b.high - b.low
    th = np.asarray(theta, dtype=float)
    amp = np.where(span[0:2] > 0, span[0:2], 1.0)
    sig = np.maximum(np.abs(th[2:4]), np.maximum(b.low[2:4], 1.0))
    return np.concatenate([np.ones(6), amp, sig, [MU_SCALE, MU_SCALE]])


def _residual(r: StrideResult, s: np.ndarray, v_ref: float | None) -> np.ndarray:
    per = r.impact_state - s
    return per if v_ref is None else np.append(per, r.mean_velocity - v_ref)


def _speed_error(r: StrideResult, v_ref: float | None) -> float:
    return float("nan") if v_ref is None else float((r.mean_velocity - v_ref) / v_ref)


def _converged(res: np.ndarray, v_ref: float | None, per_tol: float, speed_tol: float) -> bool:
    if np.max(np.abs(res[:6])) > per_tol:
        return False
    return v_ref is None or abs(res[6] / v_ref) <= speed_tol


def _jacobian_matrix(jac: StrideJacobian, v_ref: float | None, free_theta: bool) -> np.ndarray:
    """d r / d [s, theta] (rows: residual; columns: the unknowns)."""
    top = np.hstack([jac.A - np.eye(6), jac.B]) if free_theta else jac.A - np.eye(6)
    if v_ref is None:
        return top
    row = np.concatenate([jac.metrics_ds[_V], jac.metrics_dtheta[_V]]) if free_theta else jac.metrics_ds[_V]
    return np.vstack([top, row])


def _min_norm_step(
    J: np.ndarray, res: np.ndarray, scale: np.ndarray, z: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """Minimum-norm (scaled) Gauss-Newton step, holding bounded entries whose step points outwards."""
    n = J.shape[1]
    free = np.ones(n, dtype=bool)
    dz = np.zeros(n)
    for _ in range(n + 1):
        dz = np.zeros(n)
        if np.any(free):
            Js = J[:, free] * scale[free]
            d, *_ = np.linalg.lstsq(Js, -res, rcond=1e-12)
            dz[free] = scale[free] * d
        tol = 1e-12 * np.maximum(scale, 1.0)
        blocked = free & (((z <= lo + tol) & (dz < 0)) | ((z >= hi - tol) & (dz > 0)))
        if not np.any(blocked):
            break
        free &= ~blocked
    return dz


def _trial(z: np.ndarray, th: np.ndarray, free_theta: bool) -> tuple[np.ndarray, np.ndarray]:
    return z[:6], (z[6:] if free_theta else th)


def _line_search(
    leg: Leg,
    z: np.ndarray,
    dz: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    th: np.ndarray,
    v_ref: float | None,
    free_theta: bool,
    norm0: float,
) -> tuple[tuple[np.ndarray, np.ndarray, StrideResult] | None, list[str]]:
    """Backtracking on ``||r||`` along the projected step; ``(s, theta)`` of the accepted trial or ``None``."""
    alpha, rejected = 1.0, []
    while alpha >= _MIN_STEP:
        st, tht = _trial(np.clip(z + alpha * dz, lo, hi), th, free_theta)
        rt = leg.stride(st, tht)
        if rt.ok:
            if np.linalg.norm(_residual(rt, st, v_ref)) <= (1.0 - _ARMIJO * alpha) * norm0:
                return (st, tht, rt), rejected
        else:
            rejected.append(rt.status.label)
        alpha *= 0.5
    return None, rejected


def _rescue(
    leg: Leg,
    z: np.ndarray,
    dz: np.ndarray,
    J: np.ndarray,
    scale: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    th: np.ndarray,
    v_ref: float | None,
    free_theta: bool,
    norm0: float,
    *,
    seed: int,
) -> tuple[tuple[np.ndarray, np.ndarray, StrideResult] | None, list[str]]:
    """Retry the full and half Newton steps from nearby points, in one batched call.

    Where the simulated stride map has small jumps (a piecewise-smooth map), a trial near
    convergence can land on a jumped piece and fail the decrease test although the linear model is
    right. Moving the trial within
    the null space of the scaled residual Jacobian (where the residual is unchanged to first order;
    by 1e-6 in scaled units), or by 1e-9 when there is no null space, draws other branches.
    """
    rng = np.random.default_rng(seed)
    Js = J * scale
    _, sv, vt = np.linalg.svd(Js)
    rank = int(np.sum(sv > 1e-10 * sv[0])) if sv.size else 0
    null = vt[rank:].T  # (n, n - rank), orthonormal in scaled variables
    n_cand = 16
    cands = []
    for alpha in (1.0, 0.5):
        for _ in range(n_cand):
            if null.shape[1]:
                xi = null @ rng.normal(scale=1e-6, size=null.shape[1])
            else:
                xi = rng.normal(scale=1e-9, size=z.size)
            cands.append(np.clip(z + alpha * dz + scale * xi, lo, hi))
    pts = np.array([np.concatenate(_trial(c, th, free_theta)) for c in cands])
    results = leg.strides(pts[:, :6], pts[:, 6:])
    order, rejected = [], []
    for i, (p, r) in enumerate(zip(pts, results, strict=True)):
        if not r.ok:
            rejected.append(r.status.label)
            continue
        order.append((float(np.linalg.norm(_residual(r, p[:6], v_ref))), i))
    # Confirm with the single-stride path (the result a caller will see), best candidate first.
    for nrm, i in sorted(order):
        if nrm > norm0 * (1.0 - _ARMIJO * 0.5):
            break
        st, tht = pts[i, :6].copy(), pts[i, 6:].copy()
        rt = leg.stride(st, tht)
        if rt.ok and np.linalg.norm(_residual(rt, st, v_ref)) <= norm0 * (1.0 - _ARMIJO * 0.5):
            return (st, tht, rt), rejected
    return None, rejected


def polish_fixed_point(
    leg: Leg,
    impact_state: np.ndarray,
    theta: np.ndarray,
    *,
    v_ref: float | None = 1.5,
    free_theta: bool = True,
    tol: float = 1e-9,
    max_iter: int = 30,
) -> FixedPointResult:
    """Newton-polish ``(impact_state, theta)`` into a fixed point of ``leg``'s stride map.

    Parameters
    ----------
    leg : the model whose :meth:`~sebic.model.Leg.stride` defines the map; its
        ``actuation.bounds`` bound ``theta``.
    impact_state : (6,) starting impact state ``[theta_hip, theta_knee, omega_hip, omega_knee,
        v_x, v_y]`` (rad, rad/s, m/s).
    theta : (6,) starting action ``[A_x, A_y, sigma_x, sigma_y, mu_x, mu_y]``; clipped to the
        bounds first.
    v_ref : target stride-mean speed (m/s; ``mean_velocity``), or ``None`` for any speed.
    free_theta : also solve for the action; otherwise only the impact state moves (square Newton
        with ``theta`` fixed).
    tol : target of the iteration: it stops once ``max |S(s) - s| <= tol`` and the relative speed
        error ``<= tol`` too (or at ``max_iter``, or when no step decreases ``||r||``).
    max_iter : Newton steps at most.

    Returns
    -------
    FixedPointResult, ``ok`` when at the end ``max |S(s) - s| <= 1e-8`` (:data:`PERIODICITY_TOL`)
    and ``|speed_error| <= 1e-4`` (:data:`SPEED_TOL`); otherwise ``ok=False`` with the reason and
    the best residual reached. A failure never raises; invalid arguments do (``ValueError``).
    """
    s = check.vector("impact_state", impact_state, 6).copy()
    bounds = leg.actuation.bounds
    th = bounds.clip(check.vector("theta", theta, 6))
    if v_ref is not None:
        v_ref = check.positive("polish_fixed_point", "v_ref", v_ref)
    tol = check.positive("polish_fixed_point", "tol", tol)
    if isinstance(max_iter, bool) or not isinstance(max_iter, int | np.integer) or max_iter < 0:
        raise ValueError(f"polish_fixed_point.max_iter must be a non-negative integer, got {max_iter!r}")

    scale_all = variable_scales(leg, th)
    n_free = 12 if free_theta else 6
    scale = scale_all[:n_free]
    lo = np.concatenate([np.full(6, -np.inf), bounds.low])[:n_free]
    hi = np.concatenate([np.full(6, np.inf), bounds.high])[:n_free]

    def result(
        ok: bool, message: str, s: np.ndarray, th: np.ndarray, r: StrideResult, it: int, jac: StrideJacobian | None
    ) -> FixedPointResult:
        resid = float(np.max(np.abs(r.impact_state - s))) if r.ok else float("inf")
        return FixedPointResult(ok, message, s.copy(), th.copy(), r, resid, _speed_error(r, v_ref), it, jac)

    # The residual always comes from the simulator's own stride (the result callers see); the AD
    # pass (CasADi's VM) supplies the derivatives only.
    stride = leg.stride(s, th)
    if not stride.ok:
        return result(False, f"the starting stride is not ok (status {stride.status.label})", s, th, stride, 0, None)
    res = _residual(stride, s, v_ref)
    jac = leg.stride_jacobian(s, th)
    if not jac.ok:
        return result(False, f"the AD stride is not ok (status {jac.nominal.status.label})", s, th, stride, 0, None)

    def summary(res: np.ndarray) -> str:
        text = f"max |S(s)-s| = {np.max(np.abs(res[:6])):.3e}"
        return text if v_ref is None else text + f", speed error {res[6] / v_ref:+.3e}"

    it = rescues = 0
    current = True  # whether ``jac`` is the Jacobian at (s, th) (chord steps reuse an older one)
    stop = f"reached max_iter = {max_iter}"
    while True:
        if _converged(res, v_ref, tol, tol):
            stop = "target tolerance reached"
            break
        if it >= max_iter:
            break
        J = _jacobian_matrix(jac, v_ref, free_theta)
        z = np.concatenate([s, th])[:n_free]
        dz = _min_norm_step(J, res, scale, z, lo, hi)
        norm0 = float(np.linalg.norm(res))
        if np.all(np.isfinite(dz)) and np.max(np.abs(dz / scale)) >= 1e-15:
            accepted, rejected_status = _line_search(leg, z, dz, lo, hi, th, v_ref, free_theta, norm0)
        else:
            accepted, rejected_status = None, []
        if accepted is None and not current:  # a chord step that failed: refresh the Jacobian, retry
            jac, current = leg.stride_jacobian(s, th), True
            if not jac.ok:
                stop = f"the AD stride at an accepted point is not ok (status {jac.nominal.status.label})"
                break
            continue
        if not np.all(np.isfinite(dz)) or np.max(np.abs(dz / scale)) < 1e-15:
            stop = "the Newton step vanished (the residual's Jacobian has no useful direction)"
            break
        if accepted is None:
            accepted, more = _rescue(leg, z, dz, J, scale, lo, hi, th, v_ref, free_theta, norm0, seed=it)
            rejected_status += more
            rescues += accepted is not None
        if accepted is None:
            why = "no step along the Newton direction decreases ||r||"
            if rejected_status:
                why += f" ({len(rejected_status)} trial strides not ok: {sorted(set(rejected_status))})"
            stop = why
            break
        s, th, stride = accepted[0].copy(), np.asarray(accepted[1], dtype=float).copy(), accepted[2]
        res = _residual(stride, s, v_ref)
        it += 1
        if float(np.linalg.norm(res)) <= min(CHORD_RATIO * norm0, CHORD_BELOW):
            current = False  # the model still predicts well: the next step reuses it
            continue
        jac, current = leg.stride_jacobian(s, th), True
        if not jac.ok:  # cannot happen unless the AD pass and the simulator disagree
            stop = f"the AD stride at an accepted point is not ok (status {jac.nominal.status.label})"
            break
    if not current:  # the result carries the Jacobian at its own point
        jac = leg.stride_jacobian(s, th)

    ok = _converged(res, v_ref, PERIODICITY_TOL, SPEED_TOL)
    extra = f", {rescues} rescued steps" if rescues else ""
    if ok:
        msg = f"converged in {it} iterations{extra} ({stop}): {summary(res)}"
    else:
        msg = f"not converged after {it} iterations{extra}: {stop}; best {summary(res)}"
    return result(ok, msg, s, th, stride, it, jac if jac.ok else None)
