"""Sensitivities of the stride map ``s_next = S(s, theta)``.

Default ``method="ad"``: forward-mode automatic differentiation (CasADi) through the simulator's
own hybrid steps, 12 directions (6 impact-state + 6 action) carried through every chunk. On the
leg's ``backend`` (``auto``: compiled where a C compiler is found, else CasADi's virtual machine)
the derivative of a chunk is C compiled once per machine into the simulator's disk cache
(:data:`~sebic.model.compiled.DERIVATIVE_CFLAGS`: about a minute the first time) and then runs
about 9x faster than on the virtual machine, with the same numbers to the bit. It is the exact
derivative of the numerical stride map with the discrete decisions held, including the moving event
times (the located crossings are differentiated too).

``method="fd"``: central differences over one batched call of ``2 * 12 + 1`` strides, for checks.
The numerical stride map is smooth enough for them: event times are located to round-off and
steps restart at each event, so the map is smooth between changes of the event sequence.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Protocol

import casadi as ca
import numpy as np

from sebic.model import validation as check
from sebic.model.actuation import ActuationParams
from sebic.model.body import LegParams
from sebic.model.compiled import DERIVATIVE_CFLAGS, load_compiled, on_backend, vm_functions
from sebic.model.ground import GroundParams
from sebic.model.layout import NP, NZ, P, Status, Z
from sebic.model.passive import PASSIVE_VECTOR_SIZE
from sebic.model.results import StrideResult
from sebic.model.settings import SimulationSettings
from sebic.model.stride_state import IMPACT_INDEX, initial_z, stride_result

#: Stride metrics whose derivatives are returned beside the state's, in this order.
METRIC_NAMES = ("stride_time", "stride_length", "mean_velocity", "int_actuation", "int_hip_surface")
METHODS = ("ad", "fd")
_N_DIR = 12


class StrideModel(Protocol):
    """What the sensitivities need of a leg model (:class:`sebic.model.leg.Leg` is one)."""

    @property
    def leg(self) -> LegParams: ...
    @property
    def ground(self) -> GroundParams: ...
    @property
    def actuation(self) -> ActuationParams: ...
    @property
    def settings(self) -> SimulationSettings: ...
    @property
    def backend(self) -> str: ...
    def full_states(self, impact_states: np.ndarray) -> np.ndarray: ...
    def param_vector(self, *, stride_mode: bool) -> np.ndarray: ...
    def contact_jacobian(self, q: np.ndarray) -> np.ndarray: ...
    def foot_position(self, q: np.ndarray) -> np.ndarray: ...
    def strides(
        self, impact_states: np.ndarray, thetas: np.ndarray, *, check_bounds: bool = True
    ) -> list[StrideResult]: ...


@dataclass(frozen=True)
class StrideJacobian:
    """Jacobians at ``(s, theta)``: ``A = dS/ds`` (6, 6), ``B = dS/dtheta`` (6, 6), and the metrics'
    (``len(METRIC_NAMES)``, 6) each; ``nominal`` is the stride at the point itself; ``ok`` is
    False when the stride (or, for ``fd``, any perturbed stride) did not end ``ok``. With
    ``passive=True`` (AD only) also ``C = dS/dp`` (6, 8) and the metrics' (5, 8), ``p`` the
    passive parameters in ``PassiveParams.vector()`` order."""

    A: np.ndarray
    B: np.ndarray
    metrics_ds: np.ndarray
    metrics_dtheta: np.ndarray
    nominal: StrideResult
    ok: bool
    C: np.ndarray | None = None
    metrics_dpassive: np.ndarray | None = None


@lru_cache(maxsize=8)
def _forward_chunk(chunk: int, n_dir: int) -> ca.Function:
    """``(z, theta, P, dz (NZ, n), dtheta (6, n), dP (NP, n)) -> (z_next, dz_next)`` over ``chunk`` steps."""
    fold = vm_functions(chunk).fold
    z, theta, params = fold.mx_in()
    dz, dth, dp = ca.MX.sym("dz", NZ, n_dir), ca.MX.sym("dtheta", 6, n_dir), ca.MX.sym("dP", NP, n_dir)
    zn = fold(z, theta, params)
    dzn = fold.forward(n_dir)(z, theta, params, zn, dz, dth, dp)
    return ca.Function("stride_forward", [z, theta, params, dz, dth, dp], [zn, dzn])


@lru_cache(maxsize=8)
def _compiled_forward_chunk(chunk: int, n_dir: int) -> ca.Function:
    return load_compiled([_forward_chunk(chunk, n_dir)], _library(chunk, n_dir), DERIVATIVE_CFLAGS)[0]


def _library(chunk: int, n_dir: int) -> str:
    return f"sebic_forward{chunk}_{n_dir}"


def forward_chunk(chunk: int, n_dir: int, backend: str = "auto") -> ca.Function:
    """The forward derivative of ``chunk`` steps in ``n_dir`` directions (:func:`_forward_chunk`'s
    signature) on ``backend`` (:func:`sebic.model.compiled.on_backend`)."""
    return on_backend(
        _library(chunk, n_dir),
        lambda: _compiled_forward_chunk(chunk, n_dir),
        lambda: _forward_chunk(chunk, n_dir),
        backend,
    )


def _metrics(r: StrideResult) -> np.ndarray:
    return np.array([getattr(r, n) for n in METRIC_NAMES])


def _ad(leg: StrideModel, s: np.ndarray, th: np.ndarray, passive: bool = False) -> StrideJacobian:
    chunk = leg.settings.chunk
    n_dir = _N_DIR + (PASSIVE_VECTOR_SIZE if passive else 0)
    fwd = forward_chunk(chunk, n_dir, leg.backend)
    x0 = leg.full_states(s[None, :])
    z0 = initial_z(
        x0,
        np.zeros(1),
        leg.leg.vector(),
        clearance=leg.settings.clearance,
        v_limit=leg.ground.v_limit,
        in_stride=True,
        ground=True,
    )[:, 0]
    params = leg.param_vector(stride_mode=True)
    E0 = leg.contact_jacobian(x0[0, 0:4])
    dz = np.zeros((NZ, n_dir))
    dz[0:2, 0:2] = np.eye(2)
    dz[2:4, 0:2] = -E0[:, 0:2]  # the hip sits where the foot at the origin puts it
    dz[4:8, 2:6] = np.eye(4)
    dth = np.zeros((6, n_dir))
    dth[:, 6:12] = np.eye(6)
    dp = np.zeros((NP, n_dir))
    if passive:
        dp[P["passive"], 12:] = np.eye(PASSIVE_VECTOR_SIZE)
    z = z0.copy()
    max_chunks = 20 * int(leg.settings.t_max / leg.settings.h_ground) // chunk + 10
    for _ in range(max_chunks):
        zn, dzn = fwd(z, th, params, dz, dth, dp)
        z, dz = np.asarray(zn).ravel(), np.asarray(dzn)
        if z[Z["status"]] != Status.RUNNING:
            break
    else:
        z[Z["status"]] = Status.DIVERGED
    foot_x = leg.foot_position(z[0:4])[0]
    nominal = stride_result(z0, z, foot_x, None)
    J = dz[IMPACT_INDEX]
    T = nominal.stride_time
    d_time = dz[Z["t"]]
    d_length = leg.contact_jacobian(z[0:4])[0] @ dz[0:4]
    dx0 = np.zeros(n_dir)
    dx0[0:2] = -E0[0, 0:2]
    d_velocity = (dz[2] - dx0) / T - (z[2] - z0[2]) / T**2 * d_time
    M = np.vstack([d_time, d_length, d_velocity, dz[Z["int_actuation"]], dz[Z["int_hip_surface"]]])
    return StrideJacobian(
        A=J[:, :6],
        B=J[:, 6:12],
        metrics_ds=M[:, :6],
        metrics_dtheta=M[:, 6:12],
        nominal=nominal,
        ok=nominal.ok,
        C=J[:, 12:] if passive else None,
        metrics_dpassive=M[:, 12:] if passive else None,
    )


def _fd(leg: StrideModel, s: np.ndarray, th: np.ndarray, rel_step: float) -> StrideJacobian:
    step_s = rel_step * np.maximum(np.abs(s), 1.0)
    span = leg.actuation.bounds.high - leg.actuation.bounds.low
    step_t = rel_step * np.maximum(np.abs(th), 1e-3 * np.where(span > 0, span, 1.0))
    steps = np.concatenate([step_s, step_t])
    base = np.concatenate([s, th])
    pts = [base]
    for i in range(_N_DIR):
        for sign in (1.0, -1.0):
            p = base.copy()
            p[i] += sign * steps[i]
            pts.append(p)
    pts_arr = np.array(pts)
    # The central differences of an action at its bound step outside the box: allowed here.
    results = leg.strides(pts_arr[:, :6], pts_arr[:, 6:], check_bounds=False)
    cols, mcols = [], []
    for i in range(_N_DIR):
        rp, rm = results[1 + 2 * i], results[2 + 2 * i]
        cols.append((rp.impact_state - rm.impact_state) / (2 * steps[i]))
        mcols.append((_metrics(rp) - _metrics(rm)) / (2 * steps[i]))
    J, M = np.column_stack(cols), np.column_stack(mcols)
    return StrideJacobian(
        A=J[:, :6],
        B=J[:, 6:],
        metrics_ds=M[:, :6],
        metrics_dtheta=M[:, 6:],
        nominal=results[0],
        ok=all(r.ok for r in results),
    )


def stride_jacobian(
    leg: StrideModel,
    impact_state: np.ndarray,
    theta: np.ndarray,
    *,
    method: str = "ad",
    rel_step: float = 1e-4,
    passive: bool = False,
) -> StrideJacobian:
    """Jacobians of the stride map and its metrics at ``(impact_state, theta)``.

    ``rel_step`` is the relative difference step of ``method="fd"``, in ``(0, 0.1]`` (checked for
    either method: a zero step would divide by zero); ``passive`` adds the derivatives with respect
    to the passive parameters (AD only). ``theta``'s sigmas must be positive; with ``"fd"`` they must
    stay positive after the step.
    """
    s = check.vector("impact_state", impact_state, 6)
    th = check.vector("theta", theta, 6)
    check.choice("stride_jacobian", "method", method, METHODS)
    rel_step = check.real("stride_jacobian", "rel_step", rel_step, low=0.0, high=0.1, high_open=False)
    if not np.all(th[2:4] > 0):
        raise ValueError(f"stride_jacobian: sigma_x and sigma_y must be positive, got {th[2:4].tolist()}")
    if passive and method != "ad":
        raise ValueError("stride_jacobian: passive=True needs method='ad'")
    return _ad(leg, s, th, passive) if method == "ad" else _fd(leg, s, th, rel_step)
