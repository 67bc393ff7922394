"""A warm start's active set carried to a new speed: the KKT point of a neighbouring optimum's face.

For the constrained SQP (:mod:`sebic.optim.constrained`), whose inequality rows read
``A f(x) + b >= 0`` over the stride functions ``f`` (:mod:`sebic.optim.stride_functions`) at the
scaled unknowns ``x = [s, theta] / scale`` (12,; 12 + m with m co-designed passive parameters). A
gait that is optimal at one speed usually stays on the same face at a nearby speed: the same rows
at their limits, the same actions at their bounds. :func:`solve_active_set` keeps that face and
walks the speed from the start's to ``v_ref``:

- the rows within :data:`ACTIVE_TOL` of zero and the unknowns at a bound are the active set;
- at each target speed, damped Gauss-Newton (minimum norm, bounded unknowns held) solves the
  fixed-point equalities ``S(s) - s = 0`` (6), ``mean_velocity = target`` and the active rows
  ``= 0``; a target whose Newton solve fails halves the speed increment (continuation);
- at ``v_ref`` the gradient of ``E_t`` is split into the active constraints' gradients by least
  squares. The point is a KKT point of the SQP's problem when that split is exact (relative
  residual below :data:`KKT_TOL`), every inequality's multiplier is non-negative and every
  inequality holds.

:func:`refine_on_face` is the second-order end of the same face: from a point near a constrained
optimum it holds the face and takes Newton steps on ``E_t`` in the face's tangent space (the
reduced Hessian of the Lagrangian by finite differences of the gradients at points restored onto
the face), to the noise floor of the gradients (give it second-order ones: ``StrideFunctions(...,
central=True)``, as :func:`sebic.optim.constrained.refine_optimum` does). It reports the reduced Hessian's
eigenvalues: a strict minimum has them all positive, a weak one some in a flat band around zero; a
negative one says the point is not a smooth minimum (a saddle, or a kink of the stride map, for
example where an event crosses an integrator step).

A trial point costs one stride, a Jacobian one batched call of 13 (forward differences; 13 + m), taken
only where a trial is accepted. The friction row has kinks (it is sampled at located instants and
interpolated floor crossings), so the line search often needs many halvings; its merit lets an
active row move to its feasible side. On the realisable profile a warm solve from the 1.5 m/s
optimum to 1.4 m/s simulates 232 strides (``python -m bench constrained``; the SQP's descent took 39 s)
and lands on the SQP's own gait.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sebic.optim.stride_functions import ROW, StrideFunctions

#: A row within ACTIVE_TOL of its limit (or an unknown within 1e-9 relative of its bound) is active.
ACTIVE_TOL = 1e-3
#: Gauss-Newton steps per target speed (16: on the realisable profile the solve from the 1.5 m/s
#: optimum straight to 1.4 m/s converges at its 12th step; a cap of 12 failed it at a residual of
#: 1e-10 and walked on in halves, 556 strides instead of 232), the residual (max abs) that ends
#: them, line-search halvings (deep: at a kink of the friction row the first-order model holds only
#: very near), and the
#: strides the whole continuation may simulate (a trial point is one, a Jacobian BATCH, or BATCH + m
#: with m co-designed passive parameters).
NEWTON_STEPS = 16
RESIDUAL_TOL = 1e-11
HALVINGS = 10
BATCH = 13
MAX_STRIDES = 300 * BATCH
#: Weight of an active row's slack (its feasible side) in the line search's merit.
SLACK_WEIGHT = 1e-2
#: Smallest speed increment of the continuation, as a share of the whole change.
MIN_INCREMENT = 1.0 / 64
#: Relative residual of the split of grad E_t into the active constraints' gradients accepted as KKT.
KKT_TOL = 1e-4
_EQ = [*range(6), ROW["speed"]]
#: :func:`refine_on_face`: a row within FACE_ROW_TOL of its limit is held (the SQP's optimum holds its
#: rows exactly at their margins); an unknown within FACE_BOUND_TOL (scaled) of a bound that ``E_t``'s
#: gradient pushes it against is moved onto it and held; the Hessian's difference step (scaled); the
#: relative reduced gradient that ends the steps (with second-order differences of the stride
#: functions the paper optimum reaches 4e-10; forward differences stall near 1e-8); and the Newton
#: steps allowed.
FACE_ROW_TOL = 1e-6
FACE_BOUND_TOL = 1e-2
HESSIAN_STEP = 1e-4
STATIONARY_TOL = 1e-9
REFINE_STEPS = 8
#: A reduced-Hessian eigenvalue within FLAT_CURVATURE * E_t of zero (per squared scaled unit) is a
#: flat direction: along it E_t changes by under 0.005 % over a whole scaled unit. The realisable
#: optimum has three (its vertical pulse is gated off before it acts); the paper's smallest is 1.3e-3 E_t.
FLAT_CURVATURE = 1e-4


@dataclass(frozen=True)
class ActiveSetResult:
    """Outcome of :func:`solve_active_set`. ``x`` (12 + m,) is the scaled point reached at ``v_ref``
    on the start's face (``None`` if the continuation failed), ``kkt`` whether it is a KKT point,
    ``multipliers`` those of the active inequalities (rows, then bounds; >= 0 at a KKT point),
    ``message`` the reason when not ``kkt``, ``strides`` the strides simulated (a trial point one,
    a Jacobian :data:`BATCH`)."""

    x: np.ndarray | None
    kkt: bool
    multipliers: np.ndarray
    message: str
    strides: int


def _merit(r: np.ndarray) -> float:
    """Line-search merit: the equalities' residual, the active rows' violations and, weighted by
    :data:`SLACK_WEIGHT`, their slack: past a kink of a row its slope changes, and a step that
    leaves a row on its feasible side is then still progress."""
    g = r[len(_EQ) :]
    return float(np.linalg.norm(np.concatenate([r[: len(_EQ)], np.minimum(g, 0.0), SLACK_WEIGHT * np.maximum(g, 0.0)])))


def _newton(
    problem: StrideFunctions,
    x: np.ndarray,
    target: float,
    A: np.ndarray,
    b: np.ndarray,
    rows: np.ndarray,
    free: np.ndarray,
) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray] | None, int]:
    """Gauss-Newton on the face's equalities at ``target`` m/s from ``x``: ``((x, f, J) or None, strides)``."""

    def residual(f: np.ndarray) -> np.ndarray:
        return np.concatenate([f[:6], [f[ROW["speed"]] - target], (A @ f + b)[rows]])

    f, J = problem.values(x)
    r, strides = residual(f), 0
    for _ in range(NEWTON_STEPS):
        if np.max(np.abs(r)) <= RESIDUAL_TOL:
            return (x, f, J), strides
        Jr = np.vstack([J[_EQ], (A @ J)[rows]])
        dx = np.zeros(x.size)
        dx[free] = np.linalg.lstsq(Jr[:, free], -r, rcond=1e-12)[0]
        for alpha in 0.5 ** np.arange(HALVINGS + 1):
            xt = np.clip(x + alpha * dx, problem.lo, problem.hi)
            ft, strides = problem.value(xt), strides + 1  # one stride; the Jacobian only where it is accepted
            if np.all(np.isfinite(ft)) and _merit(residual(ft)) < (1.0 - 1e-4 * alpha) * _merit(r):
                (f, J), strides = problem.values(xt), strides + x.size + 1
                x, r = xt, residual(f)
                break
        else:
            return None, strides
    return ((x, f, J) if np.max(np.abs(r)) <= RESIDUAL_TOL else None), strides


def solve_active_set(
    problem: StrideFunctions, x0: np.ndarray, v_ref: float, A: np.ndarray, b: np.ndarray
) -> ActiveSetResult:
    """Carry the active set at ``x0`` (12 + m,, scaled) to ``v_ref`` (m/s) and test it for a KKT point.

    ``A`` (4, rows) and ``b`` (4,) define the inequalities ``A f + b >= 0``. Never raises on a
    failed solve: the result says why.
    """
    f, J = problem.values(x0)
    strides = x0.size + 1
    if not np.all(np.isfinite(f)):
        return ActiveSetResult(None, False, np.zeros(0), "the start's stride is not ok", strides)
    rows = np.flatnonzero(A @ f + b <= ACTIVE_TOL)
    tol = 1e-9 * np.maximum(1.0, np.abs(x0))
    at_lo, at_hi = x0 <= problem.lo + tol, x0 >= problem.hi - tol
    free = ~(at_lo | at_hi)
    x, v0, t, dt = x0.copy(), float(f[ROW["speed"]]), 0.0, 1.0
    while True:
        t_try = min(1.0, t + dt)
        step, n = _newton(problem, x, v0 + t_try * (v_ref - v0), A, b, rows, free)
        strides += n
        if strides > MAX_STRIDES:
            return ActiveSetResult(None, False, np.zeros(0), f"more than {MAX_STRIDES} strides on the face", strides)
        if step is None:
            dt = (t_try - t) / 2
            if dt < MIN_INCREMENT:
                return ActiveSetResult(
                    None, False, np.zeros(0), f"no solution on the face beyond {t:.0%} of the way", strides
                )
            continue
        (x, f, J), t, dt = step, t_try, min(2 * dt, 1.0)
        if t >= 1.0:
            break
    # grad E = G^T lam: equalities (either sign), then the inequalities' gradients (lam >= 0)
    G = np.vstack([J[_EQ], (A @ J)[rows], np.eye(x.size)[at_lo], -np.eye(x.size)[at_hi]])
    grad = J[ROW["effort"]]
    lam = np.linalg.lstsq(G.T, grad, rcond=1e-12)[0]
    mult, scale = lam[len(_EQ) :], np.linalg.norm(grad)
    if np.any(A @ f + b < -RESIDUAL_TOL):
        return ActiveSetResult(x, False, mult, "an inactive inequality is violated on the face", strides)
    if np.linalg.norm(G.T @ lam - grad) > KKT_TOL * scale:
        return ActiveSetResult(x, False, mult, "E_t still descends along the face", strides)
    if np.any(mult < -KKT_TOL * scale):
        return ActiveSetResult(x, False, mult, "an active inequality's multiplier is negative", strides)
    return ActiveSetResult(x, True, mult, "KKT point", strides)


@dataclass(frozen=True)
class FaceRefinement:
    """Outcome of :func:`refine_on_face`. ``x`` (12 + m,) the scaled point reached (``None`` if the
    start could not be restored onto its face), ``point`` the same unscaled, ``[s, theta, p]``.
    ``ok`` when it is a local minimum on the face: relative reduced gradient ``reduced_gradient`` at
    most :data:`STATIONARY_TOL`, no ``eigenvalues`` of the reduced Hessian of the Lagrangian (per
    squared scaled unit) below the flat band (:data:`FLAT_CURVATURE`; the message says "strict" when
    all are above it, "weak" with the number of flat ones), every active inequality's
    ``multipliers`` non-negative (rows, then bounds). ``effort`` (N s/m) there; ``steps`` Newton steps taken,
    ``strides`` simulated."""

    ok: bool
    message: str
    x: np.ndarray | None
    effort: float
    reduced_gradient: float
    eigenvalues: np.ndarray
    multipliers: np.ndarray
    steps: int
    strides: int
    scale: np.ndarray = field(default_factory=lambda: np.ones(0), repr=False)

    @property
    def point(self) -> np.ndarray | None:
        return None if self.x is None else self.x * self.scale


def refine_on_face(
    problem: StrideFunctions, x0: np.ndarray, v_ref: float, A: np.ndarray, b: np.ndarray
) -> FaceRefinement:
    """Newton on ``E_t`` along the face of ``x0`` (12 + m,, scaled, near a constrained optimum) at
    ``v_ref`` (m/s): the module docstring. ``A`` (4, rows), ``b`` (4,) the inequalities
    ``A f + b >= 0``. Never raises on a failed solve: the result says why."""
    f, J = problem.values(x0)
    strides, none = x0.size + 1, np.zeros(0)
    if not np.all(np.isfinite(f)):
        return FaceRefinement(False, "the start's stride is not ok", None, np.nan, np.nan, none, none, 0, strides)
    rows = np.flatnonzero(A @ f + b <= FACE_ROW_TOL)
    grad0 = J[ROW["effort"]]
    at_lo = (x0 <= problem.lo + FACE_BOUND_TOL) & (grad0 > 0)
    at_hi = (x0 >= problem.hi - FACE_BOUND_TOL) & (grad0 < 0)
    free = ~(at_lo | at_hi)
    start = np.where(at_lo, problem.lo, np.where(at_hi, problem.hi, x0))
    step, n = _newton(problem, start, v_ref, A, b, rows, free)
    strides += n
    if step is None:
        why = "the start could not be restored onto its face"
        return FaceRefinement(False, why, None, np.nan, np.nan, none, none, 0, strides)
    x, f, J = step

    def reduced(J: np.ndarray, lam: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The face's tangent basis Z, its multipliers and grad L on the free unknowns (``lam`` held if given)."""
        G = np.vstack([J[_EQ], (A @ J)[rows]])[:, free]
        _, sv, vt = np.linalg.svd(G)
        Z = vt[int(np.sum(sv > 1e-10 * sv[0])) :].T
        g = J[ROW["effort"]][free]
        lam = np.linalg.lstsq(G.T, g, rcond=None)[0] if lam is None else lam
        return Z, lam, g - G.T @ lam

    Z, lam, gL = reduced(J)
    scale = max(float(np.linalg.norm(J[ROW["effort"]][free])), 1e-12)  # E_t's gradient, the yardstick
    eig, steps, stalled = none, 0, ""
    for steps in range(REFINE_STEPS + 1):  # noqa: B007
        rg = Z.T @ gL
        H = np.zeros((Z.shape[1], Z.shape[1]))
        for j in range(Z.shape[1]):  # H Z_j: the Lagrangian's gradient at a point moved along Z_j, restored
            xj = x.copy()
            xj[free] += HESSIAN_STEP * Z[:, j]
            moved, n = _newton(problem, xj, v_ref, A, b, rows, free)
            strides += n
            if moved is None:
                stalled = "a Hessian point could not be restored onto the face"
                break
            H[:, j] = (Z.T @ reduced(moved[2], lam)[2] - rg) / HESSIAN_STEP
        if stalled:
            break
        eig, V = np.linalg.eigh(0.5 * (H + H.T))
        if np.linalg.norm(rg) <= STATIONARY_TOL * scale or steps == REFINE_STEPS:
            break
        dz = -V @ ((V.T @ rg) / np.maximum(np.abs(eig), 1e-8))
        for alpha in 0.5 ** np.arange(HALVINGS + 1):
            xt = x.copy()
            xt[free] += alpha * (Z @ dz)
            trial, n = _newton(problem, xt, v_ref, A, b, rows, free)
            strides += n
            if trial is None:
                continue
            Zt, lam_t, gLt = reduced(trial[2])
            if np.linalg.norm(Zt.T @ gLt) < np.linalg.norm(rg) or trial[1][ROW["effort"]] < f[ROW["effort"]]:
                (x, f, J), Z, lam, gL = trial, Zt, lam_t, gLt
                break
        else:
            stalled = "no Newton step on the face lowers E_t or its reduced gradient"
            break
    # grad E = G^T lam over every unknown: the inequalities' multipliers (rows, then bounds) must be >= 0
    G = np.vstack([J[_EQ], (A @ J)[rows], np.eye(x.size)[at_lo], -np.eye(x.size)[at_hi]])
    mult = np.linalg.lstsq(G.T, J[ROW["effort"]], rcond=1e-12)[0][len(_EQ) :]
    rel = float(np.linalg.norm(Z.T @ gL) / scale)
    flat = FLAT_CURVATURE * abs(float(f[ROW["effort"]]))
    ok = False
    if stalled or rel > STATIONARY_TOL:
        message = f"{stalled or 'out of steps'}: relative reduced gradient {rel:.1e}"
    elif eig.size and eig.min() < -flat:
        message = (
            f"the reduced Hessian has the eigenvalue {eig.min():.3g}: not a smooth minimum on the face "
            "(a saddle, or a kink of the stride map)"
        )
    elif np.any(mult < -KKT_TOL * scale):
        message = "an active inequality's multiplier is negative"
    else:
        ok, n_flat = True, int(np.sum(np.abs(eig) <= flat))
        message = "a strict local minimum on its face" if n_flat == 0 else f"a weak minimum on its face ({n_flat} flat)"
    return FaceRefinement(ok, message, x, float(f[ROW["effort"]]), rel, eig, mult, steps, strides, problem.scale)
