"""Periodic impulsive gaits by direct collocation (CasADi ``Opti``, IPOPT with the exact Hessian).

Formulation: one stride from touchdown to the next touchdown as two phases with free durations,
**stance** (foot in the soft ground, the Gaussian pulses on) then **flight** (no ground, no pulses),
each on its own mesh of Legendre or Radau collocation intervals. Decision variables: the impact
state ``s`` (6), the action ``theta`` (6), the phase durations, the states at every collocation
point, and optionally passive-element parameters (rest angles, stiffnesses, dampings: co-design).

Why two phases suit the soft ground: the Geyer–Herr vertical force is continuous in the state, so
inside the stance it is a smooth function (its clip at zero is smoothed, see
:func:`sebic.model.ground.vertical_force_smooth`), and the phase boundaries are exactly the
simulator's events: the stance starts at touchdown (foot at the origin, moving down) and ends when
the foot leaves the ground (``y_foot = 0``, rising), which closes the contact gate of the actuation.
Friction is the discontinuous part of the law. In the stance it is smoothed as an elasto-plastic
contact: the sticking spring-damper acts on the foot's distance from a friction anchor, and the
anchor, a ninth stance state starting at the touchdown point, is dragged with the foot once the
force reaches the sliding cone (see :func:`_phase_dynamics`). That reproduces stick, slip and
re-stick without discrete modes; the stick/slide hysteresis (``mu_stick`` against ``mu_slide``) is
left to the polish. The foot stays in the ground all stance (no bounce). The flight clears
``clearance`` (the simulator's liftoff rule) and ends at the next touchdown.

Constraints: periodic impact state; mean forward speed ``v_ref``; hip above the virtual surface at
every node (so ``R_s = 2``); the action within ``leg.actuation.bounds`` (the same bounds as the RL
environment's). Optional: stance-fraction bounds, peak force, minimum pulse width, friction
demand. Objectives: ``"effort"`` (the paper's ``E_t``), ``"force_squared"`` (integral of
``|F_ag|^2``), ``"peak_force"`` (the larger amplitude).

The collocated stride is close to, not exactly, a simulated one (smoothing, and the simulator's
own slide at liftoff when the ground unloads); :mod:`sebic.optim.fixed_point` then polishes it on
the simulator's stride map.

With a ``schedule`` (:mod:`sebic.optim.contact_schedule`) the stance is instead one phase per
segment of the simulator's own sequence of slides, sticks and unloaded spells, each with its exact
law and free duration, joined at the events that end them, with the conditions that keep each in its
mode at every node; no anchor state and no smoothing but the sticking law's ``sign(dx)`` (1e-5 m).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence

import casadi as ca
import numpy as np

from sebic.model import Leg
from sebic.model import validation as check
from sebic.model.actuation import contact_pulse, gaussian_force, generalised_force
from sebic.model.dynamics import solve_inertia
from sebic.model.generated import leg_equations as eqs
from sebic.model.ground import GROUND, smooth_max0, stick_force_smooth, vertical_force_smooth
from sebic.model.leg import IMPACT_INDEX
from sebic.model.passive import PASSIVE_VECTOR_SIZE, passive_torque
from sebic.model.results import StrideResult
from sebic.optim.action_scaling import FORCE_SCALE, TIME_SCALE, WIDTH_SCALE, to_unit, unit_bounds
from sebic.optim.collocation_options import CollocationOptions, CollocationResult
from sebic.optim.contact_schedule import Segment, boundary_residual, path_residuals, segment_dynamics
from sebic.optim.design_variables import PASSIVE_NAMES

#: IPOPT iterations of a warm-started re-solve (:meth:`GaitNLP.resolve`): one at a neighbouring
#: speed takes 7-13.
WARM_ITER = 30
#: IPOPT's options for it: the start's multipliers, a monotone barrier from a small one, and the start
#: pushed off its bounds by almost nothing. On the paper profile's branch from the 1.5 m/s optimum
#: the adaptive barrier took 19-26 iterations to 1.6 and 1.7 m/s and did not get back to 1.5 m/s
#: within 30; this takes 9-13.
WARM_IPOPT = {
    "warm_start_init_point": "yes",
    "mu_strategy": "monotone",
    "mu_init": 1e-6,
    **{f"warm_start_{k}": 1e-8 for k in ("bound_push", "mult_bound_push", "slack_bound_push", "slack_bound_frac")},
    "warm_start_bound_frac": 1e-8,
}


def _phase_dynamics(leg: Leg, stance: bool) -> ca.Function:
    """``f(x, t, theta, pp) -> (xdot, ground (2,), actuation (2,))`` for one phase (SX).

    Flight: ``x`` is the leg state (8,). Stance: ``x`` is the leg state plus the friction anchor
    ``a`` (9,), an elasto-plastic smoothing of the stick/slip law: the ground's horizontal force is
    the sticking spring-damper on ``dx = x_foot - a``; the anchor is dragged with the foot, smoothly,
    once that force reaches the cone ``mu_slide F_y`` while the foot moves outwards (sliding).
    """
    n = 9 if stance else 8
    x, t, theta, pp = ca.SX.sym("x", n), ca.SX.sym("t"), ca.SX.sym("theta", 6), ca.SX.sym("pp", PASSIVE_VECTOR_SIZE)
    q, v = x[0:4], x[4:8]
    lp = ca.DM(leg.leg.vector())
    gp = ca.DM(leg.ground.vector(leg.body_weight))
    E = eqs.contact_jacobian(q, lp)
    foot = eqs.foot_position(q, lp)
    foot_vel = eqs.foot_velocity(q, v, lp)
    tau = passive_torque(q, v, pp)
    extra = []
    if stance:
        f_y = vertical_force_smooth(foot[1], foot_vel[1], gp)
        dx = foot[0] - x[8]
        k_x, mu = GROUND.of(gp)["k_x"], leg.ground.mu_slide
        ratio = k_x * ca.fabs(dx) / (mu * f_y + 1.0)
        outward = 0.5 * (1 + ca.tanh(dx * foot_vel[0] / 1e-6))
        drag = 0.5 * (1 + ca.tanh((ratio - 1) / 0.02)) * outward
        anchor_rate = drag * foot_vel[0]
        f_x = stick_force_smooth(dx, foot_vel[0] - anchor_rate, gp)
        ground = ca.vertcat(f_x, f_y)
        act = gaussian_force(t, theta)
        tau = tau + E.T @ ground + generalised_force(leg.actuation, E, act)
        extra = [anchor_rate]
    else:
        ground = ca.DM.zeros(2)
        act = ca.DM.zeros(2)
    rhs = tau - eqs.coriolis(q, v, lp) - eqs.gravity(q, lp)
    xdot = ca.vertcat(v, solve_inertia(eqs.mass_matrix(q, lp), rhs), *extra)
    return ca.Function("f_stance" if stance else "f_flight", [x, t, theta, pp], [ca.cse(xdot), ground, act])


class _IterationLimit(ca.Callback):
    """IPOPT's iteration callback (``nlpsol``'s ``iteration_callback``): asks it to stop once
    ``count`` reaches ``limit``, so that one built solver serves several iteration limits."""

    def __init__(self, opti: ca.Opti, limit: int) -> None:
        ca.Callback.__init__(self)
        self.shape = (opti.nx, opti.ng, opti.np)
        self.sizes = {"x": opti.nx, "lam_x": opti.nx, "g": opti.ng, "lam_g": opti.ng, "f": 1, "lam_p": opti.np}
        self.count, self.limit = 0, limit
        self.construct("iteration_limit", {})

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "stop"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.sizes[ca.nlpsol_out(i)], 1)

    def eval(self, arg: list) -> list:
        self.count += 1
        return [1 if self.count > self.limit else 0]


class GaitNLP:
    """The NLP, built once for a leg and options; :meth:`solve` may be called many times (warm starts).

    ``v_ref`` is an NLP parameter, so re-solving at another speed reuses the problem. ``schedule``:
    the stance's segments (:func:`~sebic.optim.contact_schedule.contact_schedule`, each collocated with
    ``n_stance`` shared by duration, at least 8 each), or None for the one smoothed stance phase.
    """

    def __init__(
        self, leg: Leg, options: CollocationOptions | None = None, schedule: Sequence[Segment] | None = None
    ) -> None:
        self.leg = leg
        self.options = opt = options or CollocationOptions()
        #: The last periodic (proximal) solution of a continuation, before the final optimisation.
        self.last_feasible: CollocationResult | None = None
        self.opti = opti = ca.Opti()
        lp = ca.DM(leg.leg.vector())
        bounds = leg.actuation.bounds
        bw = leg.body_weight
        tau_pts = [0.0, *ca.collocation_points(opt.degree, opt.scheme)]
        C, D, B = _collocation_coefficients(tau_pts)

        self.v_ref = opti.parameter()
        opti.set_value(self.v_ref, opt.v_ref)
        # Periodicity gap (homotopy from a simulated, non-periodic stride): 0 for a periodic gait.
        self.gap = opti.parameter(6)
        opti.set_value(self.gap, np.zeros(6))
        self.s = opti.variable(6)
        # The action in O(1) units: amplitudes in kN, pulse widths (FWHM) and centres in 10 ms.
        self.u = opti.variable(6)
        width = WIDTH_SCALE * self.u[2:4]
        self.theta = ca.vertcat(FORCE_SCALE * self.u[0:2], 4 * np.log(2) / width**2, TIME_SCALE * self.u[4:6])
        self.schedule = schedule = tuple(schedule) if schedule is not None else None
        self._ts = opti.variable(1 if schedule is None else len(schedule))
        self._tf = opti.variable()
        self.T_s = TIME_SCALE * ca.sum1(self._ts)
        self.T_f = 10 * TIME_SCALE * self._tf
        base = leg.passive.vector()
        self.free = {name: opti.variable() for name in opt.free_passive}
        pp = ca.vertcat(*[self.free.get(n, base[i]) for i, n in enumerate(PASSIVE_NAMES)])
        self.pp = pp

        q0 = ca.vertcat(self.s[0], self.s[1], 0, 0)
        foot0 = eqs.foot_position(q0, lp)
        x0 = ca.vertcat(self.s[0], self.s[1], -foot0[0], -foot0[1], self.s[2:6])

        if schedule is None:  # one smoothed stance; the friction anchor (a ninth state) starts at the touchdown
            plan = [("stance", opt.n_stance, self.T_s, _phase_dynamics(leg, True), ca.vertcat(x0, 0), None, None)]
        else:
            counts = _segment_intervals(schedule, opt.n_stance)
            nexts = [*schedule[1:], None]
            plan = [
                (f"stance{i}", n_i, TIME_SCALE * self._ts[i], segment_dynamics(leg, seg), None, seg, nxt)
                for i, (seg, n_i, nxt) in enumerate(zip(schedule, counts, nexts, strict=True))
            ]
        plan.append(("flight", opt.n_flight, self.T_f, _phase_dynamics(leg, False), None, None, None))
        self.phases = {}
        effort = 0
        force_sq = 0
        x_start, t_start = x0, 0
        for name, n, T, f, first, segment, following in plan:
            nx = f.size1_in(0)
            h = T / n
            X = [opti.variable(nx) for _ in range(n + 1)]
            opti.subject_to(X[0] == (x_start if first is None else first))
            anchor = eqs.foot_position(X[0][0:4], lp)[0] if segment is not None else None
            nodes = []
            for k in range(n):
                Xc = [opti.variable(nx) for _ in range(opt.degree)]
                x_end = D[0] * X[k]
                for j in range(1, opt.degree + 1):
                    xp = C[0, j] * X[k] + sum(C[r, j] * Xc[r - 1] for r in range(1, opt.degree + 1))
                    t_j = t_start + h * (k + tau_pts[j])
                    args = (Xc[j - 1], t_j, self.theta, pp) + (() if segment is None else (anchor,))
                    xdot, ground, act = f(*args)
                    opti.subject_to(h * xdot == xp)
                    x_end = x_end + D[j] * Xc[j - 1]
                    if name != "flight":
                        effort = effort + B[j] * h * ca.sqrt(ca.sumsqr(act) + 1e-6)
                        force_sq = force_sq + B[j] * h * ca.sumsqr(act)
                    nodes.append((Xc[j - 1], ground, act))
                opti.subject_to(X[k + 1] == x_end)
            self.phases[name] = {"X": X, "nodes": nodes, "n": n, "f": f, "T": T, "t0": t_start, "anchor": anchor}
            if segment is not None:
                for xc, ground, _ in nodes:
                    for r in path_residuals(leg, segment, xc, ground, following):
                        opti.subject_to(r >= 0)
            x_start, t_start = X[n][0:8], t_start + T
        if schedule is not None:
            names = [f"stance{i}" for i in range(len(schedule))]
            for i in range(len(schedule) - 1):
                ph = self.phases[names[i]]
                x_e = ph["X"][-1]
                args = (x_e, ph["t0"] + ph["T"], self.theta, pp, ph["anchor"])
                opti.subject_to(boundary_residual(leg, schedule[i], schedule[i + 1], x_e, ph["f"](*args)[1]) == 0)
            opti.subject_to(opti.bounded(0, self._ts, opt.stance_time[1] / TIME_SCALE))
        self.stance_names = [n for n in self.phases if n != "flight"]

        # Node constraints.
        h_v = leg.surface.height
        for xc, ground, act in (node for n_ in self.stance_names for node in self.phases[n_]["nodes"]):
            foot = eqs.foot_position(xc[0:4], lp)
            opti.subject_to(foot[1] <= 0)
            opti.subject_to(xc[3] >= h_v)
            if opt.friction is not None and schedule is None:
                total = ground + contact_pulse(leg.actuation, act)
                opti.subject_to(ca.fabs(total[0]) <= opt.friction * total[1] + 0.1 * bw * opt.friction)
            if opt.max_ground_bw is not None:
                opti.subject_to(ground[1] <= opt.max_ground_bw * bw)
            if opt.friction is not None and schedule is not None:  # the ground's own, above the floor
                floor = leg.settings.grf_floor * bw
                allowance = opt.friction * ground[1] + smooth_max0(floor - ground[1], 1e-3 * bw)
                opti.subject_to(opti.bounded(-allowance, ground[0], allowance))
        flight_nodes = self.phases["flight"]["nodes"]
        for xc, _, _ in flight_nodes:
            opti.subject_to(eqs.foot_position(xc[0:4], lp)[1] >= 0)
            opti.subject_to(xc[3] >= h_v)
        mid = flight_nodes[len(flight_nodes) // 2][0]
        opti.subject_to(eqs.foot_position(mid[0:4], lp)[1] >= opt.clearance)

        # Events, periodicity, speed.
        x_lo = self.phases[self.stance_names[-1]]["X"][-1]
        foot_lo = eqs.foot_position(x_lo[0:4], lp)
        opti.subject_to(foot_lo[1] == 0)
        opti.subject_to(eqs.foot_velocity(x_lo[0:4], x_lo[4:8], lp)[1] >= 0)
        x_td = self.phases["flight"]["X"][-1]
        opti.subject_to(eqs.foot_position(x_td[0:4], lp)[1] == 0)
        opti.subject_to(eqs.foot_velocity(x_td[0:4], x_td[4:8], lp)[1] <= -0.05)
        T = self.T_s + self.T_f
        if opt.periodic:
            opti.subject_to(x_td[IMPACT_INDEX] - self.s == self.gap)
            opti.subject_to(x_td[2] - x0[2] == self.v_ref * T)
        self.x_td, self.x0 = x_td, x0
        opti.subject_to(eqs.foot_velocity(q0, self.s[2:6], lp)[1] <= -0.05)

        # Bounds.
        lo, hi = unit_bounds(bounds.low, bounds.high)
        opti.subject_to(opti.bounded(lo, self.u, hi))
        opti.subject_to(opti.bounded(opt.stance_time[0], self.T_s, opt.stance_time[1]))
        opti.subject_to(opti.bounded(opt.flight_time[0], self.T_f, opt.flight_time[1]))
        for n_, var in self.free.items():
            lo, hi = opt.passive_range(n_)
            opti.subject_to(opti.bounded(lo, var, hi))
        if opt.stance_fraction is not None:
            opti.subject_to(opti.bounded(opt.stance_fraction[0] * T, self.T_s, opt.stance_fraction[1] * T))
        if opt.max_force is not None:
            opti.subject_to(opti.bounded(-opt.max_force, self.theta[0:2], opt.max_force))
        if opt.min_width is not None:
            opti.subject_to(width >= opt.min_width)
        opti.subject_to(opti.bounded(-0.5 * np.pi, self.s[1] - 0, 0.5))  # knee within a sane range

        objectives = {
            "effort": effort / (self.v_ref * T),
            "force_squared": force_sq,
            "peak_force": ca.fmax(ca.fabs(self.theta[0]), ca.fabs(self.theta[1])),
        }
        self.effort = effort / (self.v_ref * T)
        scale = {"effort": 1.0, "force_squared": 1e-3, "peak_force": 1e-3}[opt.objective]
        # Proximal term for continuation: (weight, reference) are parameters; weight 0 when solving.
        self.w_obj, self.w_prox = opti.parameter(), opti.parameter()
        self.prox_ref = opti.parameter(12)
        opti.set_value(self.w_obj, 1.0)
        opti.set_value(self.w_prox, 0.0)
        opti.set_value(self.prox_ref, np.zeros(12))
        prox = ca.sumsqr(ca.vertcat(self.s, self.u) - self.prox_ref)
        opti.minimize(self.w_obj * scale * objectives[opt.objective] + self.w_prox * prox)
        self._max_iter: int | None = None
        self.set_max_iter(opt.max_iter)

    def set_max_iter(self, max_iter: int) -> None:
        """At most ``max_iter`` IPOPT iterations per solve from now on. The solver (exact Hessian,
        MUMPS, adaptive barrier) is built once, with IPOPT's own limit at ten times the options' (its
        expansion costs about as much as 150 iterations on a scheduled stance); a lower limit is an
        iteration callback that stops IPOPT there, a higher one rebuilds it."""
        max_iter = check.integer("GaitNLP.set_max_iter", "max_iter", max_iter, 1)
        if self._max_iter is None or max_iter > self._max_iter:
            self._build(max(max_iter, 10 * self.options.max_iter))
        self._limit.limit = max_iter

    def _build(self, cap: int) -> None:
        """IPOPT on the problem as it stands (also after constraints added since), at most ``cap``
        iterations, the iteration callback sized to it."""
        limit = self._limit.limit if self._max_iter is not None else cap
        self._max_iter = cap
        self._limit = _IterationLimit(self.opti, limit)
        self._warm_solvers: dict[int, ca.Opti] = {}  # resolve's, per iteration limit
        self.opti.solver(
            "ipopt", {"print_time": False, "expand": True, "iteration_callback": self._limit}, self._ipopt(cap)
        )

    def _ipopt(self, cap: int) -> dict:
        """IPOPT's options: exact Hessian, MUMPS, adaptive barrier, at most ``cap`` iterations."""
        return {
            "max_iter": cap,
            "tol": self.options.tol,
            "print_level": self.options.print_level,
            "hessian_approximation": "exact",
            "linear_solver": "mumps",
            "mu_strategy": "adaptive",
            "nlp_scaling_method": "gradient-based",
            # A scheduled stance's pulse near an event makes the KKT matrix numerically singular
            # unless the constraint block is always regularised.
            **({"perturb_always_cd": "yes"} if self.schedule is not None else {}),
        }

    # ---- initial guesses -------------------------------------------------------------------------

    def guess_from_stride(self, stride: StrideResult, theta: np.ndarray) -> None:
        """Initialise every variable from a simulated stride (its trajectory) and its action."""
        if stride.trajectory is None:
            raise ValueError("guess_from_stride needs a stride simulated with trajectory=True")
        tr = stride.trajectory
        t_lo = stride.stance_time
        # The friction anchor: the foot while it slides, the point where it stuck while it sticks.
        anchor = tr.foot[:, 0].copy()
        for i in range(1, len(anchor)):
            if tr.stick[i] and tr.stick[i - 1]:
                anchor[i] = anchor[i - 1]
        xa = np.column_stack([tr.x, anchor])
        opti = self.opti
        opti.set_initial(self.s, tr.x[0][IMPACT_INDEX])
        opti.set_initial(self.u, to_unit(np.asarray(theta, dtype=float)))
        if self.schedule is None:
            edges = np.array([0.0, t_lo])
        else:
            durations = np.array([seg.duration for seg in self.schedule])
            edges = np.concatenate([[0.0], np.cumsum(durations) * t_lo / max(durations.sum(), 1e-12)])
        opti.set_initial(self._ts, np.diff(edges) / TIME_SCALE)
        opti.set_initial(self._tf, (stride.stride_time - t_lo) / (10 * TIME_SCALE))
        spans = [*zip(edges[:-1], edges[1:], strict=True), (t_lo, stride.stride_time)]
        for name, (t0, t1) in zip(self.phases, spans, strict=True):
            ph = self.phases[name]
            n = ph["n"]
            grid = np.linspace(t0, t1, n + 1)
            nx = ph["X"][0].shape[0]
            for k, X in enumerate(ph["X"]):
                opti.set_initial(X, _interp(tr.t, xa[:, :nx], grid[k]))
            tau = np.asarray(ca.collocation_points(self.options.degree, self.options.scheme))
            for idx, (xc, _, _) in enumerate(ph["nodes"]):
                k, j = divmod(idx, self.options.degree)
                opti.set_initial(xc, _interp(tr.t, xa[:, :nx], t0 + (t1 - t0) * (k + tau[j]) / n))
        base = self.leg.passive.vector()
        for n_, var in self.free.items():
            opti.set_initial(var, base[PASSIVE_NAMES.index(n_)])

    # ---- solve -----------------------------------------------------------------------------------

    def solve(
        self,
        v_ref: float | None = None,
        warm: dict | None = None,
        gap: np.ndarray | None = None,
        proximal: np.ndarray | None = None,
        proximal_weight: float | None = None,
    ) -> CollocationResult:
        """Solve (from the current initial guess, or ``warm``, a previous result's ``warm``).

        Continuation aids: ``gap`` (6,) relaxes periodicity to ``s_next - s = gap`` (default 0);
        ``proximal`` (12,), the scaled ``[s, u]`` to stay near, replaces the objective by the
        squared distance to it (default: the real objective), or, with ``proximal_weight``, adds
        that distance times the weight to it (a proximal-point step).
        """
        opti = self.opti
        self._set(v_ref, warm, gap, proximal, proximal_weight)
        if self._limit.shape != (opti.nx, opti.ng, opti.np):  # constraints added since the build
            self._build(self._max_iter)
        self._limit.count = 0
        return self._run(opti)

    def resolve(self, v_ref: float, warm: dict, max_iter: int = WARM_ITER) -> CollocationResult:
        """The real problem at ``v_ref`` by IPOPT started at ``warm`` (a previous result's ``warm``)
        with its primal and dual values (``warm_start_init_point``), at most ``max_iter`` iterations.

        For a neighbouring optimum on the same schedule (options :data:`WARM_IPOPT`): :meth:`solve`
        restarts IPOPT's multipliers and barrier, so from the 1.5 m/s optimum of the paper profile
        it takes 20 iterations to 1.6 m/s and fails at 1.55 and 1.4 m/s, where this takes 7-13.
        Its solver shares the cold one's derivative functions, so building it costs about 0.2 s (on
        the first call after a :meth:`solve`, which builds those). No gap, no proximal term; the
        iteration limit is its own, not :meth:`set_max_iter`'s.
        """
        if not isinstance(warm, dict) or not {"x", "lam_g"} <= set(warm):
            raise ValueError("GaitNLP.resolve.warm must be a previous result's warm (x and lam_g)")
        max_iter = check.integer("GaitNLP.resolve", "max_iter", max_iter, 1)
        opti = self.opti
        if self._limit.shape != (opti.nx, opti.ng, opti.np):
            raise RuntimeError("GaitNLP.resolve: constraints were added since the last solve; solve first")
        self._set(check.positive("resolve", "v_ref", v_ref), warm, None, None, None)
        if max_iter not in self._warm_solvers:
            try:
                cold = opti.advanced.casadi_solver  # built by a solve
                shared = {k: cold.get_function(f"nlp_{k}") for k in ("hess_l", "jac_g", "grad_f")}
            except RuntimeError as exc:
                raise RuntimeError("GaitNLP.resolve needs a solve first (its derivative functions)") from exc
            warm_opti = opti.copy()
            options = {"print_time": False, "expand": True, "hess_lag": shared["hess_l"]}
            options.update(jac_g=shared["jac_g"], grad_f=shared["grad_f"])
            warm_opti.solver("ipopt", options, {**self._ipopt(max_iter), **WARM_IPOPT})
            self._warm_solvers[max_iter] = warm_opti
        warm_opti = self._warm_solvers[max_iter]
        for par in (self.gap, self.w_obj, self.w_prox, self.v_ref):
            warm_opti.set_value(par, opti.value(par))
        warm_opti.set_initial(warm_opti.x, warm["x"])
        warm_opti.set_initial(warm_opti.lam_g, warm["lam_g"])
        return self._run(warm_opti)

    def _set(
        self,
        v_ref: float | None,
        warm: dict | None,
        gap: np.ndarray | None,
        proximal: np.ndarray | None,
        proximal_weight: float | None,
    ) -> None:
        """The parameters and the start of a solve (see :meth:`solve`)."""
        opti = self.opti
        opti.set_value(self.gap, np.zeros(6) if gap is None else gap)
        keep = proximal is None or proximal_weight is not None
        opti.set_value(self.w_obj, 1.0 if keep else 0.0)
        opti.set_value(self.w_prox, 0.0 if proximal is None else (proximal_weight or 1.0))
        if proximal is not None:
            opti.set_value(self.prox_ref, proximal)
        if v_ref is not None:
            opti.set_value(self.v_ref, check.positive("solve", "v_ref", v_ref))
        if warm is not None:
            opti.set_initial(opti.x, warm["x"])
            opti.set_initial(opti.lam_g, warm["lam_g"])

    def _run(self, opti: ca.Opti) -> CollocationResult:
        """IPOPT on ``opti`` (this NLP or its warm copy) as it is set, timed; the result or why not
        (an iteration callback's stop is IPOPT's iteration limit)."""
        t = time.perf_counter()
        try:
            sol = opti.solve()
        except RuntimeError as exc:
            stats = opti.stats()
            status = stats.get("return_status", str(exc).splitlines()[-1])
            message = f"IPOPT failed: {'Maximum_Iterations_Exceeded' if status == 'User_Requested_Stop' else status}"
            return self._failed(message, int(stats.get("iter_count", -1)), time.perf_counter() - t)
        elapsed = time.perf_counter() - t
        warm_start = {"x": sol.value(opti.x), "lam_g": sol.value(opti.lam_g)}
        return self._result(sol.value, int(opti.stats().get("iter_count", -1)), elapsed, warm_start)

    def _failed(self, message: str, iterations: int, elapsed: float) -> CollocationResult:
        nan = float("nan")
        return CollocationResult(False, message, iterations, elapsed, None, None, nan, nan, nan, self.leg.passive)

    def _result(self, value: object, iterations: int, elapsed: float, warm_start: dict) -> CollocationResult:
        """A converged solve's result, reading every expression through ``value`` (a solution's)."""
        passive = dataclasses.replace(self.leg.passive, **{n_: float(value(v)) for n_, v in self.free.items()})
        ts, xs, gs, acts = [], [], [], []
        t0 = 0.0
        for i, ph in enumerate(self.phases.values()):
            Tv = float(value(ph["T"]))
            anchor = () if ph["anchor"] is None else (float(value(ph["anchor"])),)
            for k, X in enumerate(ph["X"]):
                if i > 0 and k == 0:
                    continue
                xv = np.asarray(value(X)).ravel()
                tk = t0 + Tv * k / ph["n"]
                _, g, a = ph["f"](xv, tk, value(self.theta), value(self.pp), *anchor)
                ts.append(tk)
                xs.append(xv[0:8])
                gs.append(np.asarray(g).ravel())
                acts.append(np.asarray(a).ravel())
            t0 += Tv
        return CollocationResult(
            ok=True,
            message="solved",
            iterations=iterations,
            solve_time=elapsed,
            impact_state=np.asarray(value(self.s)).ravel(),
            theta=np.asarray(value(self.theta)).ravel(),
            stance_time=float(value(self.T_s)),
            flight_time=float(value(self.T_f)),
            objective=float(value(self.effort)),
            passive=passive,
            t=np.array(ts),
            x=np.array(xs),
            ground=np.array(gs),
            actuation=np.array(acts),
            warm=warm_start,
        )


def _segment_intervals(schedule: Sequence[Segment], total: int, least: int = 8) -> list[int]:
    """Collocation intervals per stance segment: ``total`` shared by duration, at least ``least`` each."""
    durations = np.array([seg.duration for seg in schedule], dtype=float)
    share = durations / durations.sum() if durations.sum() > 0 else np.full(len(schedule), 1 / len(schedule))
    return [max(least, round(total * w)) for w in share]


def _interp(t: np.ndarray, x: np.ndarray, ti: float) -> np.ndarray:
    return np.array([np.interp(ti, t, x[:, j]) for j in range(x.shape[1])])


def _collocation_coefficients(tau: list[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lagrange collocation matrices: ``C[r, j]`` derivative of basis r at point j, ``D[r]`` basis at
    1 (continuity), ``B[r]`` quadrature weights (CasADi's direct-collocation example)."""
    d = len(tau) - 1
    C, D, B = np.zeros((d + 1, d + 1)), np.zeros(d + 1), np.zeros(d + 1)
    for j in range(d + 1):
        p = np.poly1d([1.0])
        for r in range(d + 1):
            if r != j:
                p *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = p(1.0)
        dp = np.polyder(p)
        for r in range(d + 1):
            C[j, r] = dp(tau[r])
        B[j] = np.polyint(p)(1.0)
    return C, D, B
