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

A trial point costs one stride, a Jacobian one batched call of 13 (forward differences; 13 + m), taken
only where a trial is accepted. The friction row has kinks (it is sampled at located instants and
interpolated floor crossings), so the line search often needs many halvings; its merit lets an
active row move to its feasible side. On the realisable profile a warm solve from the 1.5 m/s
optimum to 1.4 m/s simulates 232 strides (``python -m bench constrained``; the SQP's descent took 39 s)
and lands on the SQP's own gait.
"""

from __future__ import annotations

from dataclasses import dataclass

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
