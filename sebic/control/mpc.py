"""Constrained stride MPC: at each touchdown, a QP over the next ``N`` strides of the linearised stride map.

Around the gait's fixed point ``(s*, theta*)`` the stride map is ``ds_{k+1} = A ds_k + B dtheta_k``
(``A = dS/ds``, ``B = dS/dtheta``, AD Jacobians as for the LQR, :mod:`sebic.optim.stride_feedback`).
From the impact state ``s_0`` the controller solves

    min  sum_{j<N} ds_j' Q ds_j + dtheta_j' R dtheta_j + ds_N' P ds_N
    s.t. bounds.low <= theta* + dtheta_j <= bounds.high          (every j < N)
         |dtheta_j| <= trust_region * action_scales                  (every j < N; default 1)
         lo <= c* + C_s ds_j + C_theta dtheta_j + slack,  ... - slack <= hi   (optional, j < n_c)

over ``dtheta_0 .. dtheta_{N-1}`` (condensed: the predicted ``ds_j`` are eliminated) and applies
``theta* + dtheta_0``. ``P`` is the LQR's Riccati solution by default, so with no bound active the
first action is the LQR action exactly. The optional constraints ``c`` are the linearised stance
fraction and friction demand of the predicted strides (forward differences of
:class:`sebic.optim.stride_functions.StrideFunctions` at the gait, one batched call of 13 strides at
construction), softened by a quadratic slack penalty so that the QP always has a solution.

The QP (CasADi ``conic``; plugins :data:`SOLVERS`) is built once; a decision changes only the linear
term and, with constraints, the constraint bounds. The model is not re-linearised along the
predicted strides (a possible extension). Actions are computed row by row; each QP starts cold, so
a row's action does not depend on its batch-mates or on earlier decisions.

A QP that fails (solver status not successful, an exception, a non-finite solution) never stops a
run: that row gets the clipped LQR action, and :attr:`StrideMPC.failures` records
``(decision index, status)``; :attr:`StrideMPC.decisions` counts the rows decided and
:attr:`StrideMPC.fallbacks` the failures. The record lives in the controller object of the process
that ran it (worker processes of a parallel study keep their own copies).
"""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from sebic.control.controllers import Feedback, _name, _states
from sebic.model import ActionBounds, Leg
from sebic.model import validation as check
from sebic.model.impact_state import STATE_SCALE
from sebic.optim import Gait
from sebic.optim.stride_feedback import StrideFeedback, _weight, action_scales, default_weights, lqr_solution
from sebic.optim.stride_functions import ROW, StrideFunctions

#: CasADi QP plugins the controller knows how to configure (and silence).
SOLVERS: tuple[str, ...] = ("qpoases", "osqp", "qrqp", "proxqp", "highs")
TERMINALS: tuple[str, ...] = ("riccati", "none")
#: Friction demand the constraint limits: the contact's peak |F_x|/F_y, or the ground's own.
FRICTIONS: tuple[str, ...] = ("contact", "ground")
#: Scale of a constrained quantity's slack (stance fraction and friction demand are both O(0.01)).
SLACK_SCALE = 0.01


@dataclass(frozen=True)
class MPCConfig:
    """Parameters of :class:`StrideMPC`.

    ``horizon`` N >= 1 strides; ``Q`` (6, 6) or its (6,) diagonal (PSD), ``R`` likewise (PD),
    ``None``: Bryson's defaults of :func:`~sebic.optim.stride_feedback.default_weights`;
    ``terminal``: ``"riccati"`` (the LQR's ``P`` for ``Q``, ``R``), ``"none"`` (no terminal cost) or
    a (6, 6) PSD matrix (per impact-state unit squared); ``solver`` one of :data:`SOLVERS`;
    ``max_iter`` the solver's iteration limit (qpOASES working-set recalculations), ``None`` the
    plugin's default.

    Constraints (off by default): ``stance_fraction`` ``(low, high)`` and ``max_friction`` on the
    linearised stance fraction and friction demand (``friction``: one of :data:`FRICTIONS`) of the
    first ``constrained_strides`` predicted strides (``None``: all ``horizon``); each violation is
    penalised by ``slack_weight * (violation / 0.01)^2`` instead of being infeasible.

    ``trust_region``: every planned action also stays within ``trust_region`` action scales of
    ``theta*`` (:func:`~sebic.optim.stride_feedback.action_scales`: 5 % of the amplitude span, 25 %
    of ``sigma*``, 10 ms), where the linearised map is trusted; ``None``: the bounds only. The
    default 1.0 is what makes the MPC survive the paper profile's forward pushes (docs/api/control.md).
    """

    horizon: int = 5
    Q: np.ndarray | None = None
    R: np.ndarray | None = None
    terminal: str | np.ndarray = "riccati"
    solver: str = "qpoases"
    max_iter: int | None = None
    stance_fraction: tuple[float, float] | None = None
    max_friction: float | None = None
    friction: str = "contact"
    constrained_strides: int | None = 1
    slack_weight: float = 1.0e4
    trust_region: float | None = 1.0

    def __post_init__(self) -> None:
        owner = "MPCConfig"
        check.integer(owner, "horizon", self.horizon, minimum=1)
        if self.Q is not None:
            object.__setattr__(self, "Q", _weight(f"{owner}.Q", self.Q, STATE_SCALE, definite=False))
        if self.R is not None:  # definiteness needs the gait's action scales: checked by StrideMPC
            R = np.asarray(self.R, dtype=float)
            if R.shape not in ((6,), (6, 6)) or not np.all(np.isfinite(R)):
                raise ValueError(f"{owner}.R must be a finite (6, 6) matrix or (6,) diagonal, got shape {R.shape}")
        if isinstance(self.terminal, str):
            check.choice(owner, "terminal", self.terminal, TERMINALS)
        else:
            P = _weight(f"{owner}.terminal", self.terminal, STATE_SCALE, definite=False)
            object.__setattr__(self, "terminal", P)
        check.choice(owner, "solver", self.solver, SOLVERS)
        if self.max_iter is not None:
            check.integer(owner, "max_iter", self.max_iter, minimum=1)
        if self.stance_fraction is not None:
            lo, hi = (check.finite(owner, "stance_fraction", v) for v in _pair(owner, self.stance_fraction))
            if not 0.0 <= lo < hi <= 1.0:
                raise ValueError(f"{owner}.stance_fraction must satisfy 0 <= low < high <= 1, got {(lo, hi)}")
            object.__setattr__(self, "stance_fraction", (lo, hi))
        if self.max_friction is not None:
            object.__setattr__(self, "max_friction", check.positive(owner, "max_friction", self.max_friction))
        check.choice(owner, "friction", self.friction, FRICTIONS)
        if self.constrained_strides is not None:
            n = check.integer(owner, "constrained_strides", self.constrained_strides, minimum=1)
            if n > self.horizon:
                raise ValueError(f"{owner}.constrained_strides must be at most horizon {self.horizon}, got {n}")
        check.positive(owner, "slack_weight", self.slack_weight)
        if self.trust_region is not None:
            object.__setattr__(self, "trust_region", check.positive(owner, "trust_region", self.trust_region))

    @property
    def constrained(self) -> bool:
        return self.stance_fraction is not None or self.max_friction is not None


def _pair(owner: str, value: object) -> tuple[object, object]:
    if isinstance(value, str) or not hasattr(value, "__len__") or len(value) != 2:
        raise ValueError(f"{owner}.stance_fraction must be a (low, high) pair, got {value!r}")
    return value[0], value[1]


def _solver_options(config: MPCConfig) -> dict:
    """Plugin options: silent, no exception on failure, the iteration limit if given."""
    it = config.max_iter
    opts: dict = {"error_on_fail": False}
    if config.solver == "qpoases":
        opts.update(printLevel="none", sparse=False)
        if it is not None:
            opts["nWSR"] = it
    elif config.solver == "osqp":
        osqp = {"verbose": False, "eps_abs": 1e-8, "eps_rel": 1e-8, "polish": True, "max_iter": 20000}
        opts["osqp"] = osqp if it is None else {**osqp, "max_iter": it}
    elif config.solver == "qrqp":
        opts.update(print_iter=False, print_header=False, print_info=False)
        if it is not None:
            opts["max_iter"] = it
    elif config.solver == "proxqp":
        opts["proxqp"] = {"eps_abs": 1e-9} if it is None else {"eps_abs": 1e-9, "max_iter": it}
    else:  # highs
        opts["highs"] = {"output_flag": False}
    return opts


@contextmanager
def _quiet_stdout():
    """Silence C-level stdout (qpOASES prints its banner once per process, whatever its print level)."""
    sys.stdout.flush()
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # captured or replaced stdout: nothing to redirect
        yield
        return
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


@dataclass(eq=False)
class StrideMPC:
    """Constrained stride MPC around ``gait`` (module docstring); a :class:`StrideController`.

    ``config`` an :class:`MPCConfig`; ``bounds`` overrides the leg's action bounds (default
    ``gait.leg.actuation.bounds``). Construction computes the AD Jacobian at the gait (and, with
    constraints, 13 strides for their sensitivities) and builds the QP once.
    """

    gait: Gait
    config: MPCConfig = field(default_factory=MPCConfig)
    bounds: ActionBounds | None = None
    name: str = "MPC"

    def __post_init__(self) -> None:
        if not isinstance(self.gait, Gait) or not self.gait.ok:
            raise ValueError("StrideMPC.gait must be an ok sebic.optim.Gait")
        if not isinstance(self.config, MPCConfig):
            raise ValueError(f"StrideMPC.config must be an MPCConfig, got {type(self.config).__name__}")
        _name("StrideMPC", self.name)
        leg: Leg = self.gait.leg
        self.bounds = leg.actuation.bounds if self.bounds is None else self.bounds
        if not isinstance(self.bounds, ActionBounds):
            raise ValueError(f"StrideMPC.bounds must be an ActionBounds, got {type(self.bounds).__name__}")
        self.s_star = np.asarray(self.gait.impact_state, dtype=float).copy()
        self.theta_star = np.asarray(self.gait.theta, dtype=float).copy()
        cfg, N = self.config, self.config.horizon
        scales = action_scales(self.bounds, self.theta_star)
        Q0, R0 = default_weights(self.bounds, self.theta_star)
        Q = Q0 if cfg.Q is None else cfg.Q
        R = R0 if cfg.R is None else _weight("MPCConfig.R", cfg.R, scales, definite=True)
        jac = leg.stride_jacobian(self.s_star, self.theta_star)
        if not jac.ok:
            raise ValueError(f"StrideMPC: the stride from the gait is not ok (status {jac.nominal.status.label})")
        A, D = jac.A, np.diag(scales)  # scaled actions theta = theta* + D u, as in StrideFeedback.from_lqr
        Bu, Ru = jac.B @ D, D @ R @ D
        P_lqr = lqr_solution(A, jac.B, Q, R, scales)[1]
        P_lqr = 0.5 * (P_lqr + P_lqr.T)  # the gain from the symmetrised P, as the MPC always had it (bit for bit)
        Ku = -np.linalg.solve(Ru + Bu.T @ P_lqr @ Bu, Bu.T @ P_lqr @ A)
        #: The LQR of the same weights: the fallback (clipped) and the unconstrained limit.
        self.lqr = StrideFeedback(self.s_star, self.theta_star, D @ Ku, self.bounds)
        self._fallback = Feedback(self.lqr)
        if isinstance(cfg.terminal, np.ndarray):
            P = cfg.terminal
        else:
            P = P_lqr if cfg.terminal == "riccati" else np.zeros((6, 6))
        #: Terminal weight (6, 6) in impact-state units.
        self.P = P
        # Condensed prediction ds_j = Sx[j] ds_0 + Su[j] U (j = 0..N), U = [u_0; ...; u_{N-1}] (6N,).
        Sx = np.zeros((N + 1, 6, 6))
        Su = np.zeros((N + 1, 6, 6 * N))
        Sx[0] = np.eye(6)
        for j in range(N):
            Sx[j + 1] = A @ Sx[j]
            Su[j + 1] = A @ Su[j]
            Su[j + 1][:, 6 * j : 6 * j + 6] = Bu
        W = [Q] * N + [P]  # state weight of ds_0 .. ds_N (ds_0's term is constant)
        H = 2.0 * np.kron(np.eye(N), Ru)
        G = np.zeros((6 * N, 6))  # linear term g = G ds_0
        for j in range(1, N + 1):
            H += 2.0 * Su[j].T @ W[j] @ Su[j]
            G += 2.0 * Su[j].T @ W[j] @ Sx[j]
        self._Sx, self._Su, self._H_plain, self._G_plain = Sx, Su, 0.5 * (H + H.T), G
        lo_u = (self.bounds.low - self.theta_star) / scales
        hi_u = (self.bounds.high - self.theta_star) / scales
        if cfg.trust_region is not None:  # where the linearisation is trusted, in action scales
            lo_u, hi_u = np.maximum(lo_u, -cfg.trust_region), np.minimum(hi_u, cfg.trust_region)
        self._lbx, self._ubx = np.tile(lo_u, N), np.tile(hi_u, N)
        self._build_constraints(leg, scales)
        self._solver: ca.Function | None = None
        #: Rows decided so far, and ``(decision index, solver status)`` of each that fell back to the LQR.
        self.decisions = 0
        self.failures: list[tuple[int, str]] = []

    def _build_constraints(self, leg: Leg, scales: np.ndarray) -> None:
        """Linear soft constraints ``lba - Ca ds_0 <= A_c x <= uba - Ca ds_0`` (x = [U; slacks])."""
        cfg, N = self.config, self.config.horizon
        n_u = 6 * N
        rows: list[tuple[str, float, float]] = []
        if cfg.stance_fraction is not None:
            rows.append(("stance_fraction", *cfg.stance_fraction))
        if cfg.max_friction is not None:
            rows.append(("friction" if cfg.friction == "contact" else "ground_friction", -np.inf, cfg.max_friction))
        self.constraint_values: dict[str, float] = {}
        if not rows:
            self._H = self._H_plain
            self._G = self._G_plain
            self._Ac = np.zeros((0, n_u))
            self._Ca = np.zeros((0, 6))
            self._lba0 = self._uba0 = np.zeros(0)
            self._n_slack = 0
            return
        x_scale = np.concatenate([STATE_SCALE, np.abs(self.theta_star) + scales])
        f, J = StrideFunctions(leg, x_scale).values(np.concatenate([self.s_star, self.theta_star]) / x_scale)
        if not np.all(np.isfinite(J)):
            raise ValueError("StrideMPC: the constraint sensitivities are not finite (a perturbed stride failed)")
        J = J / x_scale[None, :]  # per physical unit
        n_c = N if cfg.constrained_strides is None else cfg.constrained_strides
        n_s = len(rows) * n_c  # one slack per quantity and stride, in units of SLACK_SCALE
        A_rows, C_rows, lo, hi = [], [], [], []
        for j in range(n_c):
            for name, low, high in rows:
                c_s, c_th = J[ROW[name], :6], J[ROW[name], 6:] * scales  # per scaled action
                a = c_s @ self._Su[j]
                a[6 * j : 6 * j + 6] += c_th
                A_rows.append(a)
                C_rows.append(c_s @ self._Sx[j])
                lo.append(low - f[ROW[name]])
                hi.append(high - f[ROW[name]])
                self.constraint_values[name] = float(f[ROW[name]])
        Au, Ca = np.array(A_rows), np.array(C_rows)
        E = SLACK_SCALE * np.eye(n_s)
        # c + e >= low and c - e <= high, e >= 0: a violation costs slack_weight e^2.
        self._Ac = np.block([[Au, E], [Au, -E]])
        self._Ca = np.vstack([Ca, Ca])
        inf = np.full(n_s, np.inf)
        self._lba0 = np.concatenate([np.array(lo), -inf])
        self._uba0 = np.concatenate([inf, np.array(hi)])
        H = np.zeros((n_u + n_s, n_u + n_s))
        H[:n_u, :n_u] = self._H_plain
        H[n_u:, n_u:] = 2.0 * cfg.slack_weight * np.eye(n_s)
        self._H, self._G = H, np.vstack([self._G_plain, np.zeros((n_s, 6))])
        self._lbx = np.concatenate([self._lbx, np.zeros(n_s)])
        self._ubx = np.concatenate([self._ubx, inf])
        self._n_slack = n_s

    # -- the QP -------------------------------------------------------------------------------

    def _qp(self) -> ca.Function:
        """The CasADi QP, built on first use (and again after unpickling)."""
        if self._solver is None:
            n = self._H.shape[0]
            self._H_dm = ca.DM(self._H)
            self._A_dm = ca.DM(self._Ac) if self._Ac.size else ca.DM(0, n)
            sparsity = {"h": self._H_dm.sparsity(), "a": self._A_dm.sparsity()}
            with _quiet_stdout():
                self._solver = ca.conic("stride_mpc", self.config.solver, sparsity, _solver_options(self.config))
                self._solve(np.zeros(6))  # the first call prints qpOASES' banner
        return self._solver

    def _solve(self, ds: np.ndarray) -> tuple[np.ndarray | None, str]:
        """``(U (6N,) or None, status)`` for the impact-state deviation ``ds`` (6,)."""
        off = self._Ca @ ds
        quiet = _quiet_stdout() if self.config.solver == "osqp" else nullcontext()  # OSQP's polish prints
        try:
            with quiet:
                sol = self._solver(
                    h=self._H_dm,
                    g=self._G @ ds,
                    a=self._A_dm,
                    lbx=self._lbx,
                    ubx=self._ubx,
                    lba=self._lba0 - off,
                    uba=self._uba0 - off,
                )
            stats = self._solver.stats()
        except RuntimeError as exc:
            return None, f"error: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
        status = str(stats.get("return_status", "unknown"))
        x = np.asarray(sol["x"], dtype=float).ravel()
        if not stats.get("success", False) or not np.all(np.isfinite(x)):
            return None, status
        return x[: 6 * self.config.horizon], status

    def plan(self, state: np.ndarray) -> np.ndarray | None:
        """The planned actions (N, 6) (physical units) from impact state ``state`` (6,); ``None`` if the QP fails."""
        s = check.vector("StrideMPC.plan: state", state, 6)
        self._qp()
        U, _ = self._solve(s - self.s_star)
        if U is None:
            return None
        scales = action_scales(self.bounds, self.theta_star)
        return self.bounds.clip(self.theta_star + U.reshape(-1, 6) * scales)

    def actions(self, states: np.ndarray) -> np.ndarray:
        """Actions (n, 6) for impact states (n, 6): the first planned action of each row, in bounds."""
        S = _states("StrideMPC", states)
        self._qp()
        scales = action_scales(self.bounds, self.theta_star)
        out = np.empty_like(S)
        for i, s in enumerate(S):
            U, status = self._solve(s - self.s_star)
            if U is None:
                self.failures.append((self.decisions, status))
                out[i] = self._fallback.actions(s[None, :])[0]
            else:
                out[i] = self.theta_star + scales * U[:6]
            self.decisions += 1
        return self.bounds.clip(out)  # the solver meets the box to its tolerance; clip its rounding

    @property
    def fallbacks(self) -> int:
        """How many decisions fell back to the clipped LQR action (:attr:`failures` lists them)."""
        return len(self.failures)

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        for key in ("_solver", "_H_dm", "_A_dm"):
            state.pop(key, None)
        state["_solver"] = None
        return state


def mpc_controller(gait: Gait) -> StrideMPC:
    """The registry's ``mpc``: :class:`StrideMPC` around ``gait`` with the default :class:`MPCConfig`."""
    return StrideMPC(gait)


__all__ = ["FRICTIONS", "SOLVERS", "TERMINALS", "MPCConfig", "StrideMPC", "mpc_controller"]
