"""Runs of a stride controller from many perturbed touchdowns at once, each stopped as soon as its
fate is known: returned to the undisturbed gait, failed, or unable to return within the horizon."""

from __future__ import annotations

import numpy as np

from sebic.analysis.basins.sampling import ReturnCriterion, admissible, perturbed, ray_directions
from sebic.control.controllers import Feedback, OpenLoop, StrideController
from sebic.model import Leg, scaled_distance
from sebic.model import validation as check

#: A sample that returned (:class:`~sebic.analysis.basins.ReturnCriterion`).
RETURNED = "returned"
#: Every stride ended ok, but it was not back within the horizon.
AWAY = "away"
#: A ray's state that is no admissible touchdown (:func:`~sebic.analysis.basins.admissible`).
INADMISSIBLE = "inadmissible"


def batch_invariant(controller: StrideController) -> bool:
    """Whether ``controller.actions(S)[i]`` equals ``controller.actions(S[i:i+1])[0]`` bit for bit: its
    ``batch_invariant`` attribute, or True for :class:`OpenLoop` and :class:`Feedback` (documented so)."""
    flag = getattr(controller, "batch_invariant", None)
    return bool(flag) if flag is not None else isinstance(controller, OpenLoop | Feedback)


def row_actions(controller: StrideController, states: np.ndarray) -> np.ndarray:
    """Actions (n, 6) for states (n, 6), each row as if alone: one batched call for a batch-invariant
    controller, one call per row otherwise (a learned policy's matrix products round by batch size),
    so that a sample's run does not depend on its batch-mates (chunking, ``n_jobs``)."""
    if batch_invariant(controller) or len(states) <= 1:
        th = np.asarray(controller.actions(states), dtype=float)
    else:
        th = np.vstack([np.asarray(controller.actions(states[i : i + 1]), dtype=float) for i in range(len(states))])
    if th.shape != (len(states), 6) or not np.all(np.isfinite(th)):
        raise ValueError(
            f"controller {controller.name!r}: actions must return finite values of shape ({len(states)}, 6), "
            f"got shape {th.shape}"
        )
    return th


def return_runs(
    leg: Leg, controller: StrideController, states: np.ndarray, reference: np.ndarray, criterion: ReturnCriterion
) -> tuple[tuple[str, ...], tuple[int | None, ...], int]:
    """Run ``controller`` from each row of ``states`` (n, 6), the rows still undecided as one batched
    ``Leg.strides`` call per stride, against ``reference`` (m, 6), the undisturbed gait's touchdowns.

    Returns ``(outcomes, return_strides, strides)``: per row :data:`RETURNED`, :data:`AWAY` or the
    status label of the stride that failed (``"fell"``, ``"no_liftoff"``, ...); per row the stride
    (touchdown index) that starts its run of ``recovery_run`` close touchdowns, or None; and the
    number of strides simulated. A row stops once returned, failed, or too late to return."""
    s = check.batch("return_runs: states", states, 6).copy()
    ref = check.batch("return_runs: reference", reference, 6)
    n, run, tol = len(s), criterion.recovery_run, criterion.recovery_tol
    outcome: list[str | None] = [None] * n
    when: list[int | None] = [None] * n
    streak = (scaled_distance(s, ref) <= tol).astype(int)
    active = np.arange(n)
    strides = 0
    for k in range(criterion.horizon + 1):  # k: the touchdown just reached
        if k > 0:
            results = leg.strides(s[active], row_actions(controller, s[active]))
            strides += len(active)
            ok = np.array([r.ok for r in results], dtype=bool)
            for row, r in zip(active, results, strict=True):
                if r.ok:
                    s[row] = r.impact_state
                else:
                    outcome[row] = r.status.label
            active = active[ok]
            close = scaled_distance(s[active], ref) <= tol if active.size else np.zeros(0, dtype=bool)
            streak[active] = np.where(close, streak[active] + 1, 0)
        back = streak[active] >= run
        for row in active[back]:
            outcome[row], when[row] = RETURNED, k - run + 1
        late = ~back & (k + run - streak[active] > criterion.horizon)  # cannot complete the run in time
        for row in active[late]:
            outcome[row] = AWAY
        active = active[~back & ~late]
        if active.size == 0:
            break
    for row in active:  # only when the loop ran out; the late test makes this empty
        outcome[row] = AWAY
    return tuple(str(o) for o in outcome), tuple(when), strides


def ray_search(
    leg: Leg,
    controller: StrideController,
    s_star: np.ndarray,
    reference: np.ndarray,
    criterion: ReturnCriterion,
    upper: float,
    halvings: int,
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...], int]:
    """Bisection along the rays :data:`~sebic.analysis.basins.RAYS` (all twelve in lockstep, one batch).

    Returns ``(returned (12,), failed (12,), failure (12,), strides)``: the largest radius found to
    return (0 if none), the smallest found not to (NaN when ``upper`` returned), what happened there
    (:data:`INADMISSIBLE` or the outcome of :func:`return_runs`), and the strides simulated."""
    dirs = ray_directions()
    total = 0

    def verdicts(radii: np.ndarray, rows: np.ndarray) -> list[str]:
        nonlocal total
        states = perturbed(s_star, radii, dirs[rows])
        ok = admissible(leg, states)
        out = [INADMISSIBLE] * len(rows)
        if ok.any():
            res, _, strides = return_runs(leg, controller, states[ok], reference, criterion)
            total += strides
            for j, o in zip(np.flatnonzero(ok), res, strict=True):
                out[j] = o
        return out

    m = len(dirs)
    lo, hi = np.zeros(m), np.full(m, float(upper))
    failure = verdicts(hi, np.arange(m))
    bracketed = np.array([f != RETURNED for f in failure])
    lo[~bracketed] = upper
    rows = np.flatnonzero(bracketed)
    for _ in range(halvings if rows.size else 0):
        mid = 0.5 * (lo[rows] + hi[rows])
        for row, r, v in zip(rows, mid, verdicts(mid, rows), strict=True):
            if v == RETURNED:
                lo[row] = r
            else:
                hi[row], failure[row] = r, v
    hi[~bracketed] = np.nan
    failure = [f if b else RETURNED for f, b in zip(failure, bracketed, strict=True)]
    return lo, hi, tuple(failure), total
