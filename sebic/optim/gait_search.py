"""Searching for periodic gaits of the simulator: random one-stride screening, and continuation in
speed under gait constraints (stance fraction, friction demand, sticking foot).

- :func:`screen_starts` draws random touchdown states and actions (:class:`StartRanges`), runs
  each start's stride and up to ``iterates`` further strides with the action held (batched
  :meth:`~sebic.model.Leg.strides`), and keeps the starts closest to periodic: good starting points
  for :func:`~sebic.optim.fixed_point.polish_fixed_point` with ``v_ref=None`` (a fixed point at
  whatever speed).
- :func:`continue_in_speed` moves a fixed point in speed towards ``v_goal`` while keeping
  :class:`GaitConstraints`. Each step solves, with SLSQP, for the point nearest the current gait
  (in the scaled variables of :func:`~sebic.optim.fixed_point.variable_scales`) that is periodic,
  at the target speed and inside the stance and friction limits (forward-difference gradients
  from one batched call of 13 strides), then polishes it with ``polish_fixed_point`` at the target
  speed and accepts it only if a fresh stride satisfies every constraint. The step grows after a
  success and halves after a failure. The constraints are checked on the simulator's own stride,
  so an accepted gait is a fixed point of ``leg.stride`` to 1e-8.

Friction demand (``StrideResult.peak_friction``) is capped by the ground's sliding friction
(``GroundParams.mu_slide``, 0.8 by default) whenever the foot slides, and almost every contact
starts with a short slide: a demand of exactly 0.8 means "never more than sliding friction", and
the constraint compares with a small tolerance. Gaits whose foot slides through the whole stance
("skating") are exactly neutral in speed (:mod:`sebic.optim.floquet`): with the external actuation
model their horizontal pulse acts as a thruster. ``GaitConstraints.min_stick_fraction`` > 0 excludes
them.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from sebic.model import Leg, StrideResult
from sebic.model import validation as check
from sebic.model.actuation import pulse_width
from sebic.optim.fixed_point import polish_fixed_point, variable_scales
from sebic.optim.stride_functions import ROW, StrideFunctions

#: Targets at or below this speed (m/s) are polished without the speed row (``polish_fixed_point``
#: needs a positive ``v_ref``) and accepted when within :data:`LOW_SPEED_TOL` of the target.
LOW_SPEED = 0.05
LOW_SPEED_TOL = 2e-3


@dataclass(frozen=True)
class StartRanges:
    """Where :func:`screen_starts` draws its starts.

    ``impact_low``/``impact_high``: box of the touchdown state ``[theta_hip, theta_knee, omega_hip,
    omega_knee, v_x, v_y]`` (rad, rad/s, m/s), uniform. Actions, inside the leg's bounds: ``A_x``
    uniform on ``[max(low, -high/2), high]`` (mostly forward), ``A_y`` uniform on the bounds; pulse
    widths log-uniform between the narrowest the bounds allow and ``max_width`` (s); centres
    ``mu`` uniform on ``[0, max_centre]`` (s, from touchdown).
    """

    impact_low: tuple[float, ...] = (-1.9, -0.9, -3.0, -3.0, 0.0, -2.0)
    impact_high: tuple[float, ...] = (-1.2, -0.1, 3.0, 3.0, 2.0, -0.3)
    max_width: float = 0.12
    max_centre: float = 0.2

    def __post_init__(self) -> None:
        lo = check.vector("StartRanges.impact_low", self.impact_low, 6)
        hi = check.vector("StartRanges.impact_high", self.impact_high, 6)
        if np.any(lo > hi):
            raise ValueError("StartRanges: impact_low exceeds impact_high")
        check.positive("StartRanges", "max_width", self.max_width)
        check.positive("StartRanges", "max_centre", self.max_centre)

    def sample(self, leg: Leg, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """``n`` starts: impact states (n, 6) and actions (n, 6), the actions inside ``leg``'s bounds."""
        b = leg.actuation.bounds
        s = rng.uniform(np.asarray(self.impact_low), np.asarray(self.impact_high), size=(n, 6))
        w_min = float(pulse_width(b.high[2:4]).max())
        w_max = max(w_min, min(self.max_width, float(pulse_width(b.low[2:4]).min())))
        widths = np.exp(rng.uniform(math.log(w_min), math.log(w_max), size=(n, 2)))
        th = np.column_stack(
            [
                rng.uniform(max(b.low[0], -0.5 * b.high[0]), b.high[0], n),
                rng.uniform(b.low[1], b.high[1], n),
                4.0 * math.log(2.0) / widths**2,
                rng.uniform(b.low[4], min(b.high[4], self.max_centre), n),
                rng.uniform(b.low[5], min(b.high[5], self.max_centre), n),
            ]
        )
        return s, b.clip(th)


@dataclass(frozen=True)
class Candidate:
    """A screened start: ``impact_state`` (6,) and ``theta`` (6,) of the most nearly periodic
    stride along its iterates, ``mismatch`` = ``max |S(s) - s|`` there, ``iterate`` (0 = the drawn
    start itself), and that stride's ``speed`` (m/s), ``stance_fraction``, ``peak_friction``."""

    impact_state: np.ndarray
    theta: np.ndarray
    mismatch: float
    iterate: int
    speed: float
    stance_fraction: float
    peak_friction: float


@dataclass(frozen=True)
class ScreenResult:
    """Outcome of :func:`screen_starts`: the kept ``candidates`` (closest to periodic first), the
    number of starts ``n``, the ``seed``, ``status_counts`` of the starts' first strides and the
    wall time (s)."""

    candidates: tuple[Candidate, ...]
    n: int
    seed: int
    status_counts: dict[str, int]
    solve_time: float


def screen_starts(
    leg: Leg,
    n: int,
    *,
    seed: int,
    ranges: StartRanges | None = None,
    iterates: int = 4,
    keep: int = 50,
    batch: int = 500,
    t_stance_max: float = 0.4,
    t_max: float = 0.8,
) -> ScreenResult:
    """Random one-stride starts of ``leg``, ranked by how nearly their strides repeat.

    Each of the ``n`` starts (drawn by ``ranges`` from ``numpy.random.default_rng(seed)``) runs one
    stride and then up to ``iterates`` more with its action held, while the strides end ``ok``; the
    start's score is the smallest ``max |S(s_k) - s_k|`` along the way (a stable gait draws nearby
    starts towards it, so iterating finds more of them). The screening runs with the stance and
    stride limits shortened to ``t_stance_max`` and ``t_max`` (s): strides that would end
    ``no_liftoff`` or ``timeout`` dominate the cost of a batch otherwise. Polish the kept
    candidates with ``polish_fixed_point(leg, c.impact_state, c.theta, v_ref=None)``.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"screen_starts.n must be a positive integer, got {n!r}")
    for name, value in (("iterates", iterates), ("keep", keep), ("batch", batch)):
        if isinstance(value, bool) or not isinstance(value, int) or value < (0 if name == "iterates" else 1):
            raise ValueError(
                f"screen_starts.{name} must be a {'non-negative' if name == 'iterates' else 'positive'}"
                f" integer, got {value!r}"
            )
    check.positive("screen_starts", "t_stance_max", t_stance_max)
    check.positive("screen_starts", "t_max", t_max)
    ranges = ranges or StartRanges()
    t_start = time.perf_counter()
    fast = leg.with_(settings=dataclasses.replace(leg.settings, t_stance_max=t_stance_max, t_max=t_max))
    rng = np.random.default_rng(seed)
    starts, thetas = ranges.sample(leg, n, rng)
    best = np.full(n, np.inf)
    best_s = starts.copy()
    best_k = np.full(n, -1)
    metrics = np.full((n, 3), np.nan)
    counts: dict[str, int] = {}
    for i0 in range(0, n, batch):
        idx = np.arange(i0, min(n, i0 + batch))
        s = starts[idx].copy()
        alive = np.ones(idx.size, dtype=bool)
        for k in range(iterates + 1):
            live = np.flatnonzero(alive)
            if live.size == 0:
                break
            for j, r in zip(live, fast.strides(s[live], thetas[idx[live]]), strict=True):
                if k == 0:
                    counts[r.status.label] = counts.get(r.status.label, 0) + 1
                if not r.ok or not np.all(np.isfinite(r.impact_state)):
                    alive[j] = False
                    continue
                d = float(np.max(np.abs(r.impact_state - s[j])))
                if d < best[idx[j]]:
                    best[idx[j]], best_s[idx[j]], best_k[idx[j]] = d, s[j], k
                    metrics[idx[j]] = (r.mean_velocity, r.stance_fraction, r.peak_friction)
                s[j] = r.impact_state
    order = [i for i in np.argsort(best, kind="stable") if np.isfinite(best[i])][:keep]
    cands = tuple(
        Candidate(best_s[i].copy(), thetas[i].copy(), float(best[i]), int(best_k[i]), *map(float, metrics[i]))
        for i in order
    )
    return ScreenResult(cands, n, seed, counts, time.perf_counter() - t_start)


def stick_time_fraction(result: StrideResult) -> float:
    """Share of the contact time in which the foot sticks (needs ``trajectory=True``); NaN without contact."""
    tr = result.trajectory
    if tr is None:
        raise ValueError("stick_time_fraction needs a stride simulated with trajectory=True")
    contact = tr.contact.astype(bool)
    dt = np.diff(tr.t, prepend=tr.t[0])
    total = float(dt[contact].sum())
    return float(dt[contact & tr.stick.astype(bool)].sum() / total) if total > 0 else float("nan")


#: What :class:`GaitConstraints` can limit as the friction demand.
FRICTION_MEASURES = ("contact", "ground")


@dataclass(frozen=True)
class GaitConstraints:
    """Limits a gait must meet: ``stance_fraction`` in ``[low, high]``, the friction demand at most
    ``max_friction`` (+ ``friction_tol``), and the foot sticking for at least
    ``min_stick_fraction`` of the contact time (0 admits skating gaits).

    ``friction``: which friction demand is limited: ``"contact"``, the force on the foot from below
    at step ends (``StrideResult.peak_friction``: ground plus pulses in the external model), or
    ``"ground"``, the ground's own ``|F_x| / F_y`` at every step end and located event
    (``StrideResult.ground_friction``; a loaded slip out of sticking reaches ``mu_stick`` there).
    """

    stance_fraction: tuple[float, float] = (0.0, 1.0)
    max_friction: float = math.inf
    min_stick_fraction: float = 0.0
    friction_tol: float = 1e-6
    friction: str = "contact"

    def friction_of(self, result: StrideResult) -> float:
        """The limited friction demand of a stride (see ``friction``)."""
        return result.ground_friction if self.friction == "ground" else result.peak_friction

    def __post_init__(self) -> None:
        lo, hi = check.vector("GaitConstraints.stance_fraction", self.stance_fraction, 2)
        if not 0.0 <= lo <= hi <= 1.0:
            raise ValueError(f"GaitConstraints.stance_fraction must satisfy 0 <= low <= high <= 1, got {(lo, hi)}")
        if isinstance(self.max_friction, bool) or not float(self.max_friction) > 0:  # inf allowed: no limit
            raise ValueError(f"GaitConstraints.max_friction must be positive, got {self.max_friction!r}")
        check.non_negative("GaitConstraints", "min_stick_fraction", self.min_stick_fraction)
        check.non_negative("GaitConstraints", "friction_tol", self.friction_tol)
        if self.min_stick_fraction > 1.0:
            raise ValueError("GaitConstraints.min_stick_fraction must be at most 1")
        check.choice("GaitConstraints", "friction", self.friction, FRICTION_MEASURES)

    @classmethod
    def paper_like(cls, min_stick_fraction: float = 0.0) -> GaitConstraints:
        """Stance 30 to 60 % of the stride and friction demand at most 0.8 (docs/design.md, "Actuation")."""
        return cls(stance_fraction=(0.3, 0.6), max_friction=0.8, min_stick_fraction=min_stick_fraction)

    @property
    def limits_shape(self) -> bool:
        """Whether the stance or friction limits restrict anything (they enter the SLSQP step)."""
        return self.stance_fraction != (0.0, 1.0) or math.isfinite(self.max_friction)

    def violations(self, leg: Leg, impact_state: np.ndarray, theta: np.ndarray) -> tuple[str, ...]:
        """The constraints the stride of ``leg`` from ``(impact_state, theta)`` violates (empty: none)."""
        needs_traj = self.min_stick_fraction > 0.0
        r = leg.stride(impact_state, theta, trajectory=needs_traj)
        if not r.ok:
            return (f"stride not ok ({r.status.label})",)
        out = []
        lo, hi = self.stance_fraction
        if not lo <= r.stance_fraction <= hi:
            out.append(f"stance fraction {r.stance_fraction:.4f} outside [{lo}, {hi}]")
        demand = self.friction_of(r)
        if demand > self.max_friction + self.friction_tol:
            out.append(f"{self.friction} friction demand {demand:.4f} above {self.max_friction}")
        if needs_traj:
            stick = stick_time_fraction(r)
            if not stick >= self.min_stick_fraction:
                out.append(f"stick fraction {stick:.3f} below {self.min_stick_fraction}")
        return tuple(out)


@dataclass(frozen=True)
class SpeedStep:
    """One step of :func:`continue_in_speed`: the ``target`` speed (m/s), whether it was
    ``accepted``, and the polished point's stride ``speed``, ``stance_fraction``,
    ``peak_friction``, ``effort`` (E_t) and ``note`` (the polish message or the violations)."""

    target: float
    accepted: bool
    speed: float
    stance_fraction: float
    peak_friction: float
    effort: float
    note: str


@dataclass(frozen=True)
class SpeedContinuation:
    """Outcome of :func:`continue_in_speed`.

    ``ok`` when a gait at ``v_goal`` was reached; ``impact_state``/``theta`` (6,) the last accepted
    gait, the one nearest ``v_goal`` (``None`` when not even the start could be made feasible),
    ``speed`` its speed (m/s; NaN without one), ``steps`` every attempted step in order,
    ``solve_time`` (s).
    """

    ok: bool
    message: str
    impact_state: np.ndarray | None
    theta: np.ndarray | None
    speed: float
    steps: tuple[SpeedStep, ...]
    solve_time: float


class _Step:
    """The SLSQP problem of one continuation step (scaled variables, FD gradients, one cache entry)."""

    def __init__(self, leg: Leg, scale: np.ndarray, constraints: GaitConstraints, margin: float) -> None:
        self.leg, self.scale, self.c, self.margin = leg, scale, constraints, margin
        self.functions = StrideFunctions(leg, scale)
        self.lo, self.hi = self.functions.lo, self.functions.hi

    def values(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``f = [S(s) - s (6), speed, stance fraction, friction]`` and ``df/dx`` (9, 12) at ``x``."""
        f, J = self.functions.values(x)
        rows = [*range(8), ROW["ground_friction" if self.c.friction == "ground" else "friction"]]
        return f[rows], J[rows]

    def solve(self, x0: np.ndarray, target: float, max_iter: int) -> np.ndarray:
        def eq(x: np.ndarray) -> np.ndarray:
            f = self.values(x)[0]
            return np.nan_to_num(np.append(f[:6], f[6] - target), nan=10.0)

        def eq_jac(x: np.ndarray) -> np.ndarray:
            return np.nan_to_num(self.values(x)[1][:7])

        cons = [{"type": "eq", "fun": eq, "jac": eq_jac}]
        if self.c.limits_shape:
            lo, hi = self.c.stance_fraction
            A = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
            fr = self.c.max_friction if math.isfinite(self.c.max_friction) else 1e9
            c0 = np.array([-(lo + self.margin), hi - self.margin, fr])
            cons.append(
                {
                    "type": "ineq",
                    "fun": lambda x: np.nan_to_num(A @ self.values(x)[0][6:9] + c0, nan=-10.0),
                    "jac": lambda x: np.nan_to_num(A @ self.values(x)[1][6:9]),
                }
            )
        res = minimize(
            lambda x: float(np.sum((x - x0) ** 2)),
            x0,
            jac=lambda x: 2.0 * (x - x0),
            method="SLSQP",
            bounds=list(zip(self.lo, self.hi, strict=True)),
            constraints=cons,
            options={"maxiter": max_iter, "ftol": 1e-12},
        )
        return res.x


def continue_in_speed(
    leg: Leg,
    impact_state: np.ndarray,
    theta: np.ndarray,
    *,
    v_goal: float = 1.5,
    constraints: GaitConstraints | None = None,
    dv: float = 0.1,
    max_dv: float = 0.2,
    min_dv: float = 0.01,
    margin: float = 0.005,
    max_iter: int = 40,
    time_limit: float = 300.0,
) -> SpeedContinuation:
    """Continue the gait near ``(impact_state, theta)`` in speed towards ``v_goal`` under ``constraints``.

    The start is first made a constrained fixed point at its own stride's speed (one step with that
    target) unless it already is one (periodic to 1e-8 and satisfying the constraints). Then targets
    ``v + dv`` (capped at ``v_goal``; ``v_goal`` may be below the start's speed, the steps then go
    down) are tried: an accepted step multiplies ``dv`` by 1.5 (at most ``max_dv``), a rejected one
    halves it; the continuation stops at ``v_goal``, when ``dv`` falls below ``min_dv`` or after
    ``time_limit`` (s). ``margin`` tightens the stance limits inside the SLSQP step (the polish that
    follows moves the point slightly); ``max_iter`` bounds SLSQP's iterations per step. Action
    bounds are ``leg.actuation.bounds``. Returns the accepted gait nearest ``v_goal`` (see
    :class:`SpeedContinuation`); a failure never raises, invalid arguments do (``ValueError``).
    """
    s = check.vector("impact_state", impact_state, 6).copy()
    th = leg.actuation.bounds.clip(check.vector("theta", theta, 6))
    v_goal = check.finite("continue_in_speed", "v_goal", v_goal)
    for name, value in (("dv", dv), ("max_dv", max_dv), ("min_dv", min_dv), ("time_limit", time_limit)):
        check.positive("continue_in_speed", name, value)
    check.non_negative("continue_in_speed", "margin", margin)
    constraints = constraints or GaitConstraints()
    t_start = time.perf_counter()
    problem = _Step(leg, variable_scales(leg, th), constraints, margin)
    steps: list[SpeedStep] = []

    def attempt(target: float) -> tuple[bool, np.ndarray, np.ndarray]:
        x = problem.solve(np.concatenate([s, th]) / problem.scale, target, max_iter)
        z = x * problem.scale
        low = target <= LOW_SPEED
        fp = polish_fixed_point(
            leg, z[:6], leg.actuation.bounds.clip(z[6:]), v_ref=None if low else target, max_iter=20
        )
        r = fp.stride
        note = fp.message
        ok = fp.ok and (not low or abs(r.mean_velocity - target) <= LOW_SPEED_TOL)
        if ok:
            bad = constraints.violations(leg, fp.impact_state, fp.theta)
            ok, note = not bad, "; ".join(bad) or note
        steps.append(
            SpeedStep(
                float(target),
                ok,
                float(r.mean_velocity),
                float(r.stance_fraction),
                float(r.peak_friction),
                float(r.effort),
                note,
            )
        )
        return ok, fp.impact_state, fp.theta

    def result(ok: bool, message: str, best: tuple[float, np.ndarray, np.ndarray] | None) -> SpeedContinuation:
        v, bs, bt = best if best is not None else (float("nan"), None, None)
        return SpeedContinuation(ok, message, bs, bt, float(v), tuple(steps), time.perf_counter() - t_start)

    r0 = leg.stride(s, th)
    if not r0.ok:
        return result(False, f"the starting stride is not ok ({r0.status.label})", None)
    v = float(r0.mean_velocity)
    periodic = float(np.max(np.abs(r0.impact_state - s))) <= 1e-8
    if not (periodic and not constraints.violations(leg, s, th)):
        ok, s_new, th_new = attempt(v)
        if not ok:
            return result(False, f"no constrained fixed point near the start ({steps[-1].note})", None)
        s, th = s_new, th_new
    best = (v, s.copy(), th.copy())
    direction = 1.0 if v_goal >= v else -1.0
    while direction * (v_goal - v) > 1e-12:
        if time.perf_counter() - t_start > time_limit:
            return result(False, f"time limit reached at {v:.4f} m/s", best)
        target = v + direction * dv
        target = min(target, v_goal) if direction > 0 else max(target, v_goal)
        ok, s_new, th_new = attempt(target)
        if ok:
            s, th, v = s_new, th_new, target
            best = (v, s.copy(), th.copy())
            dv = min(1.5 * dv, max_dv)
        else:
            dv *= 0.5
            if dv < min_dv:
                return result(False, f"step fell below min_dv at {v:.4f} m/s ({steps[-1].note})", best)
    return result(True, f"reached {v_goal} m/s in {len(steps)} steps", best)
