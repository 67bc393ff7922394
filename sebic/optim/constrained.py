"""Minimum-effort gaits under gait constraints, directly on the simulator's stride map (SQP).

The unknowns are ``z = [s, theta]`` (12, scaled by :func:`~sebic.optim.fixed_point.variable_scales`).
Each outer iteration solves, with SciPy's SLSQP (a sequential quadratic programme), the problem

    min  E_t(z)
    s.t. S(s, theta) - s = 0 (6),  mean_velocity(z) = v_ref,
         stance_lo <= stance_fraction(z) <= stance_hi,  friction(z) <= max_friction,
         peak_ground_force(z) <= max_peak_bw BW  (optional; the ground's own, events included),
         theta in the leg's bounds,
         |z - z_k| <= trust  (a box around the current gait, in scaled units)

with every function and its forward-difference gradient from **one batched call** of 13 strides
(:meth:`sebic.model.Leg.strides`), then polishes the result into an exact fixed point at ``v_ref``
(:func:`~sebic.optim.fixed_point.polish_fixed_point`) and accepts it only if a fresh stride meets
every constraint and lowers ``E_t``; otherwise the trust box halves. Every accepted iterate is a
gait of the simulator itself, so the result needs no correction.

The friction row is the demand the constraints name (``GaitConstraints.friction``): the contact
force's at step ends, or the ground's own at step ends, located events and floor crossings. When
the ground's demand is limited between ``mu_slide`` and ``mu_stick``, the SQP's row is the demand
while the foot sticks, continued past a loaded slip (``StrideFunctions``'
``stick_friction_continued``): such a slip pins the demand at ``mu_stick``, and its load above the
floor tells the SQP which way removes it; a sliding foot's demand is ``mu_slide`` whatever the gait. Acceptance always
checks the demand itself. A start that violates the constraints is first moved onto them: an SQP
on the squared violation of the inequalities (plus a small pull towards the start) under the
fixed-point and speed equalities alone, whose linearisation cannot be inconsistent as the
inequalities' can be far from them, then the nearest point meeting every constraint from there, in
a trust box that doubles twice while it fails. It stops early when a larger box's least violation is
no smaller than the last box's. (The realisable uncapped walk's failing step from 1.55 to 1.6 m/s,
where no gait keeps the friction limit, ran all three boxes and failed in each; the second box's
least violation was already above the first's.)

Warm starts. Before any of that, the start's active set (its rows at their limits, its actions at
their bounds) is carried to ``v_ref`` by continuation (:func:`sebic.optim.active_set.solve_active_set`).
A KKT point there ends the solve; otherwise the solve goes on as above, from the start. On the
realisable profile, from the optimum at 1.5 m/s, this gives the descent's own gait at 1.4 m/s
(``E_t`` equal to 1e-9) in 1.3 s instead of 39 s.

Co-design: ``free_passive`` (names of :class:`~sebic.model.PassiveParams` fields) joins those
parameters to the unknowns, ``z = [s, theta, p]``, inside
:data:`~sebic.optim.design_variables.PASSIVE_BOUNDS`; every iterate is then a fixed point of the
leg with its own springs and dampers, and the result carries that leg. ``min_damping`` raises the
dampers' lower bound (:func:`~sebic.optim.design_variables.codesign_bounds`).

Stability: ``recovery`` (a :class:`~sebic.optim.recovery.RecoveryBound`) admits only iterates whose
own LQR loop returns from finite pushes. It is checked on the nonlinear stride map, not linearised,
so it filters the accepted iterates and the descent stops where the next step would lose it (the
start must meet it).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

from sebic.model import Leg
from sebic.model import validation as check
from sebic.optim.active_set import FaceRefinement, refine_on_face, solve_active_set
from sebic.optim.design_variables import (
    check_free_passive,
    codesign_bounds,
    passive_scale,
    passive_values,
    with_passive,
)
from sebic.optim.fixed_point import FixedPointResult, polish_fixed_point, variable_scales
from sebic.optim.gait_search import GaitConstraints
from sebic.optim.recovery import RecoveryBound
from sebic.optim.stride_functions import ROW, ROWS, StrideFunctions

#: The SQP holds the stance fraction and the sticking foot's friction demand this far inside their
#: limits (1): the polish into an exact fixed point moves them a little.
STANCE_MARGIN = 1e-4
FRICTION_MARGIN = 1e-4
#: SLSQP's stopping tolerance on the change of ``E_t`` (N s/m) within one trust box. The gradients are
#: forward differences (:data:`~sebic.optim.stride_functions.FD_STEP`), so changes much below this
#: are noise: at 1e-10 every box solve of the realisable 16 BW branch's warm step from 1.6 to 1.7 m/s
#: ran to its 50 iterations (124-351 strides each).
SLSQP_FTOL = 1e-8
#: Weight of the distance to the start in the restoration's objective (scaled units).
RESTORE_PULL = 1e-4


@dataclass(frozen=True)
class ConstrainedResult:
    """Outcome of :func:`optimise_constrained`: ``ok`` when a gait meeting every constraint was
    found; the gait (:class:`~sebic.optim.fixed_point.FixedPointResult`, ``None`` if none),
    ``history`` of E_t (N s/m) over accepted iterations, ``violations`` of the last point when not
    ``ok`` (each names the constraint), ``iterations``, wall time ``solve_time`` (s) and the
    ``leg`` the gait is a fixed point of (with its co-designed passive elements, if any)."""

    ok: bool
    message: str
    gait: FixedPointResult | None
    history: tuple[float, ...]
    violations: tuple[str, ...]
    iterations: int
    solve_time: float
    leg: Leg | None = None

    @property
    def effort(self) -> float:
        return self.gait.stride.effort if self.gait is not None else math.nan


def _constraints(
    problem: StrideFunctions, v_ref: float, c: GaitConstraints, max_peak_bw: float | None
) -> tuple[list[dict], np.ndarray, np.ndarray]:
    lo, hi = c.stance_fraction
    fr = c.max_friction if math.isfinite(c.max_friction) else 1e9
    pk = max_peak_bw if max_peak_bw is not None else 1e9
    ground = problem.leg.ground
    # Between mu_slide and mu_stick, the ground's demand is limited through the demand while sticking,
    # continued past a loaded slip (which would pin it at mu_stick, with no gradient), held
    # FRICTION_MARGIN inside; the slides' demand is mu_slide, within the limit whatever the gait.
    continued = c.friction == "ground" and ground.mu_slide <= fr < ground.mu_stick
    friction_row = {"ground": "ground_friction", "contact": "friction"}[c.friction]
    friction_row = "stick_friction_continued" if continued else friction_row
    # inequality rows g(x) >= 0: stance - lo, hi - stance (each STANCE_MARGIN inside, so that the
    # polish's drift keeps them), fr - friction, pk - peak
    A = np.zeros((4, len(ROWS)))
    A[0, ROW["stance_fraction"]], A[1, ROW["stance_fraction"]] = 1.0, -1.0
    A[2, ROW[friction_row]], A[3, ROW["peak_ground_bw"]] = -1.0, -1.0
    b = np.array([-lo - STANCE_MARGIN, hi - STANCE_MARGIN, fr - (FRICTION_MARGIN if continued else 0.0), pk])

    def eq(x: np.ndarray) -> np.ndarray:
        f = problem.value(x)
        return np.nan_to_num(np.append(f[:6], f[ROW["speed"]] - v_ref), nan=10.0)

    def eq_jac(x: np.ndarray) -> np.ndarray:
        return np.nan_to_num(problem.values(x)[1][:7])

    def ineq(x: np.ndarray) -> np.ndarray:
        return np.nan_to_num(A @ problem.value(x) + b, nan=-10.0)

    def ineq_jac(x: np.ndarray) -> np.ndarray:
        return np.nan_to_num(A @ problem.values(x)[1])

    cons = [{"type": "eq", "fun": eq, "jac": eq_jac}, {"type": "ineq", "fun": ineq, "jac": ineq_jac}]
    return cons, A, b


def violations(
    leg: Leg,
    s: np.ndarray,
    theta: np.ndarray,
    constraints: GaitConstraints,
    max_peak_bw: float | None = None,
    recovery: RecoveryBound | None = None,
) -> tuple[str, ...]:
    """The constraints the stride from ``(s, theta)`` violates, each named (empty: none). The
    recovery bound, the costly one, is checked last and only when every other constraint holds."""
    out = list(constraints.violations(leg, s, theta))
    if max_peak_bw is not None and not out:
        peak = leg.stride(s, theta).peak_ground_force / leg.body_weight
        if peak > max_peak_bw + 1e-9:
            out.append(f"peak ground force {peak:.3f} BW above {max_peak_bw} BW")
    if recovery is not None and not out:
        why = recovery.violation(leg, s, theta)
        out.extend([why] if why else [])
    return tuple(out)


@threadpool_limits.wrap(limits=1, user_api="blas")
def refine_optimum(
    leg: Leg,
    impact_state: np.ndarray,
    theta: np.ndarray,
    *,
    v_ref: float = 1.5,
    constraints: GaitConstraints | None = None,
    max_peak_bw: float | None = None,
) -> FaceRefinement:
    """The gait ``(impact_state (6,), theta (6,))`` near a constrained optimum of this module's
    problem, refined on its active face by Newton steps on ``E_t``
    (:func:`~sebic.optim.active_set.refine_on_face`): its ``point`` is the refined ``[s, theta]``,
    a fixed point at ``v_ref`` on the same rows and bounds, with its second-order verdict."""
    s = check.vector("impact_state", impact_state, 6)
    th = leg.actuation.bounds.clip(check.vector("theta", theta, 6))
    scale = variable_scales(leg, th)
    problem = StrideFunctions(leg, scale, central=True)
    _, A, b = _constraints(
        problem, check.positive("refine_optimum", "v_ref", v_ref), constraints or GaitConstraints(), max_peak_bw
    )
    return refine_on_face(problem, np.concatenate([s, th]) / scale, v_ref, A, b)


@threadpool_limits.wrap(limits=1, user_api="blas")
def optimise_constrained(
    leg: Leg,
    impact_state: np.ndarray,
    theta: np.ndarray,
    *,
    v_ref: float = 1.5,
    constraints: GaitConstraints | None = None,
    max_peak_bw: float | None = None,
    max_iter: int = 30,
    trust: float = 0.2,
    tol: float = 1e-4,
    free_passive: tuple[str, ...] = (),
    min_damping: float = 0.0,
    recovery: RecoveryBound | None = None,
) -> ConstrainedResult:
    """Lowest-``E_t`` fixed point of ``leg`` at ``v_ref`` meeting ``constraints`` near the start.

    ``max_peak_bw`` bounds the peak vertical force (in body weights); ``trust`` is the first trust
    box (scaled units); ``tol`` stops on a relative E_t decrease below it; ``free_passive`` names
    the passive parameters to co-design, starting from ``leg.passive`` (its dampers raised to
    ``min_damping``, N m s/rad, if below); ``recovery`` the stability bound. A failure never raises:
    it is a result with ``ok=False``, the reason and the violated constraints. BLAS runs on one
    thread inside: SLSQP's path depends on the thread count's rounding, so a solve in a worker
    process (one thread) and in the main process (one per core) would otherwise differ.
    """
    s = check.vector("impact_state", impact_state, 6).copy()
    th = leg.actuation.bounds.clip(check.vector("theta", theta, 6))
    v_ref = check.positive("optimise_constrained", "v_ref", v_ref)
    max_iter = check.integer("optimise_constrained", "max_iter", max_iter, 0)
    trust = check.positive("optimise_constrained", "trust", trust)
    if max_peak_bw is not None:
        max_peak_bw = check.positive("optimise_constrained", "max_peak_bw", max_peak_bw)
    constraints = constraints or GaitConstraints()
    free = check_free_passive("optimise_constrained", free_passive)
    bounds = codesign_bounds(check.non_negative("optimise_constrained", "min_damping", min_damping))
    if recovery is not None and not isinstance(recovery, RecoveryBound):
        raise ValueError(f"optimise_constrained.recovery must be a RecoveryBound, got {recovery!r}")
    t_start = time.perf_counter()
    Solution = tuple[FixedPointResult, Leg]  # a fixed point and the leg (design) it belongs to

    def done(ok: bool, message: str, gait: Solution | None, history: list[float], it: int) -> ConstrainedResult:
        """The result; an ok ``gait`` has just met every constraint (:func:`meets`), a failed one is checked."""
        fp, at = gait if gait is not None else (None, None)
        checked = not ok and fp is not None
        bad = violations(at, fp.impact_state, fp.theta, constraints, max_peak_bw, recovery) if checked else ()
        return ConstrainedResult(ok, message, fp, tuple(history), bad, it, time.perf_counter() - t_start, at)

    leg = with_passive(leg, free, passive_values(leg, free), bounds)  # the start's design inside the bounds
    p0 = passive_values(leg, free)
    scale = np.concatenate([variable_scales(leg, th), [passive_scale(n, v) for n, v in zip(free, p0, strict=True)]])
    problem = StrideFunctions(leg, scale, free, bounds)
    cons, A, b = _constraints(problem, v_ref, constraints, max_peak_bw)

    def point(gait: Solution) -> np.ndarray:
        fp, at = gait
        return np.concatenate([fp.impact_state, fp.theta, passive_values(at, free)]) / scale

    def meets(gait: Solution) -> bool:
        fp, at = gait
        return fp.ok and not violations(at, fp.impact_state, fp.theta, constraints, max_peak_bw, recovery)

    def solve(x0: np.ndarray, objective: str, box: float) -> np.ndarray:
        """One SLSQP solve in the box ``x0 +- box``: ``effort`` (the descent step), ``distance`` (the
        nearest point meeting every constraint) or ``violation`` (the least squared violation of the
        inequalities under the equalities alone, whose linearisation cannot be inconsistent as the
        inequalities' can be far from them)."""
        lo = np.maximum(problem.lo, x0 - box)
        hi = np.minimum(problem.hi, x0 + box)
        ineq, ineq_jac = cons[1]["fun"], cons[1]["jac"]

        def fun(x: np.ndarray) -> float:
            if objective == "effort":
                return float(np.nan_to_num(problem.value(x)[ROW["effort"]], nan=1e6))
            if objective == "violation":
                return float(np.sum(np.minimum(ineq(x), 0.0) ** 2) + RESTORE_PULL * np.sum((x - x0) ** 2))
            return float(np.sum((x - x0) ** 2))

        def jac(x: np.ndarray) -> np.ndarray:
            if objective == "effort":
                return np.nan_to_num(problem.values(x)[1][ROW["effort"]])
            if objective == "violation":
                return 2.0 * np.minimum(ineq(x), 0.0) @ ineq_jac(x) + 2.0 * RESTORE_PULL * (x - x0)
            return 2.0 * (x - x0)

        bounds = list(zip(lo, hi, strict=True))
        opts = {"maxiter": 50, "ftol": SLSQP_FTOL}
        active = cons[:1] if objective == "violation" else cons
        res = minimize(fun, x0, jac=jac, method="SLSQP", bounds=bounds, constraints=active, options=opts)
        return np.clip(res.x, lo, hi)

    def polish(x: np.ndarray) -> Solution:
        z = x * scale
        at = with_passive(leg, free, z[12:], bounds)
        return polish_fixed_point(at, z[:6], leg.actuation.bounds.clip(z[6:12]), v_ref=v_ref, max_iter=20), at

    # A warm start from a neighbouring optimum keeps its active set: a KKT point there ends the solve.
    face = solve_active_set(problem, np.concatenate([s, th, p0]) / scale, v_ref, A, b)
    if face.kkt:
        gait = polish(face.x)
        if meets(gait) and gait[0].stride.int_hip_surface == 0.0:
            return done(True, "a KKT point on the start's active set", gait, [gait[0].stride.effort], 0)
    gait = polish_fixed_point(leg, s, th, v_ref=v_ref), leg
    if not meets(gait):
        # move the start onto the constraints: the nearest feasible point, then polish
        fp = gait[0]
        x0 = np.concatenate([fp.impact_state if fp.ok else s, fp.theta if fp.ok else th, p0]) / scale
        least, restored = math.inf, None
        for box in (trust, 2 * trust, 4 * trust):
            # least violation first, then the nearest point meeting every constraint from there
            near = solve(x0, "violation", box)
            cand = polish(solve(near, "distance", box))
            if meets(cand):
                restored = cand
                break
            violation = float(np.sum(np.minimum(cons[1]["fun"](near), 0.0) ** 2))
            if violation >= least:  # a larger box found no less violated point: a larger still will not
                break
            least = violation
        if restored is None:
            last = cand if cand[0].ok else (gait if fp.ok else None)
            why = "no gait meeting the constraints near the start"
            return done(False, why, last, [], 0)
        gait = restored
    fp = gait[0]
    history = [fp.stride.effort]
    message, it, box = f"stopped after {max_iter} iterations", 0, trust
    for it in range(1, max_iter + 1):  # noqa: B007
        cand = polish(solve(point(gait), "effort", box))
        good = cand[0].ok and cand[0].stride.effort < fp.stride.effort and cand[0].stride.int_hip_surface == 0.0
        if good and meets(cand):
            gain = (fp.stride.effort - cand[0].stride.effort) / fp.stride.effort
            gait = cand
            fp = gait[0]
            history.append(fp.stride.effort)
            if gain < tol:
                message = f"relative decrease {gain:.1e} below {tol:g}"
                break
            box = min(2 * box, 1.0)
        else:
            box /= 2
            if box < 1e-3:
                message = "no feasible descent step (a constrained local minimum at this resolution)"
                break
    return done(True, message, gait, history, it)
