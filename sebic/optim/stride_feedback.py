"""Stride-to-stride feedback around a periodic gait.

Event-based control, one decision per stride: at each touchdown the controller reads the impact
state ``s_k`` (6,) and sets the stride's action

    theta_k = clip(theta* + K (s_k - s*), bounds)

with ``(s*, theta*)`` a fixed point of the stride map (:func:`sebic.optim.fixed_point.
polish_fixed_point`) and ``K`` (6, 6) the gain. :meth:`StrideFeedback.from_lqr` takes ``K`` from
discrete-time LQR on the linearised stride map ``ds_{k+1} = A ds_k + B dtheta_k`` (``A = dS/ds``,
``B = dS/dtheta``, AD Jacobians at the fixed point), minimising
``sum_k ds_k^T Q ds_k + dtheta_k^T R dtheta_k``.

Default weights (:func:`default_weights`) are Bryson's rule, inverse squared "acceptable"
deviations, because the entries have very different units:

- ``Q = diag(1 / STATE_SCALE^2)``, ``STATE_SCALE`` = 0.05 rad (both angles), 0.5 rad/s (both
  rates), 0.1 m/s (both velocities);
- ``R = diag(1 / action_scale^2)``: amplitudes 5 % of the bounds' span (N; 200 N with the default
  bounds), ``sigma`` 25 % of ``sigma*`` (1/s^2), ``mu`` 10 ms.

Clipping: an action entry of ``theta*`` at (or near) a bound saturates in one direction, and the
closed loop is then only as good as the unclipped entries allow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from sebic.model import ActionBounds, Leg, StrideResult
from sebic.model import validation as check
from sebic.model.impact_state import STATE_SCALE
from sebic.model.sensitivity import StrideJacobian

#: Default action scales: amplitude share of the bounds' span, sigma share of sigma*, mu (s).
AMPLITUDE_SHARE = 0.05
SIGMA_SHARE = 0.25
MU_SCALE = 0.01


def action_scales(bounds: ActionBounds, theta_star: np.ndarray) -> np.ndarray:
    """Typical action deviations (6,) in SI units, used for the default ``R`` and the solver's scaling."""
    th = check.vector("theta_star", theta_star, 6)
    span = bounds.high - bounds.low
    amp = AMPLITUDE_SHARE * np.where(span[0:2] > 0, span[0:2], 1.0)
    sig = SIGMA_SHARE * np.maximum(np.abs(th[2:4]), np.maximum(bounds.low[2:4], 1.0))
    return np.concatenate([amp, sig, [MU_SCALE, MU_SCALE]])


def default_weights(bounds: ActionBounds, theta_star: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(Q, R)``, each (6, 6) diagonal: inverse squares of :data:`STATE_SCALE` and :func:`action_scales`."""
    return np.diag(1.0 / STATE_SCALE**2), np.diag(1.0 / action_scales(bounds, theta_star) ** 2)


def _weight(name: str, value: object, scale: np.ndarray, *, definite: bool) -> np.ndarray:
    """A (6, 6) symmetric weight from a (6, 6) matrix or a (6,) diagonal; PSD (``definite``: PD).

    Symmetry and definiteness are judged on ``diag(scale) W diag(scale)`` (the weight in units of the
    typical deviations), since the entries of ``W`` in SI units can span many orders of magnitude.
    """
    arr = np.asarray(value, dtype=float)
    if arr.shape == (6,):
        arr = np.diag(arr)
    if arr.shape != (6, 6) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite (6, 6) matrix or (6,) diagonal, got shape {arr.shape}")
    scaled = scale[:, None] * arr * scale[None, :]
    top = max(float(np.max(np.abs(scaled))), 1e-300)
    if not np.allclose(scaled, scaled.T, rtol=0.0, atol=1e-10 * top):
        raise ValueError(f"{name} must be symmetric")
    eig = np.linalg.eigvalsh(0.5 * (scaled + scaled.T))
    if (definite and eig[0] <= 1e-12 * top) or (not definite and eig[0] < -1e-12 * top):
        kind = "definite" if definite else "semi-definite"
        raise ValueError(f"{name} must be positive {kind}; smallest eigenvalue in scaled units {eig[0]:.3e}")
    return 0.5 * (arr + arr.T)


def lqr_solution(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, scales: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(K, P)`` of the discrete LQR of ``ds' = A ds + B dtheta`` with weights ``Q`` (6, 6, impact-state
    units) and ``R`` (6, 6, action units): the gain ``K`` (6, 6, ``dtheta = K ds``) and the Riccati
    solution ``P`` (6, 6, SciPy's, symmetric to rounding: the loop's cost-to-go ``ds' P ds``). Solved in scaled actions
    ``dtheta = diag(scales) u`` (:func:`action_scales`; the columns of ``B`` differ by ~10 orders of
    magnitude). ``ValueError`` when no finite stabilising solution exists."""
    D = np.diag(scales)
    Bu, Ru = B @ D, D @ R @ D
    try:
        P = scipy.linalg.solve_discrete_are(A, Bu, Q, Ru)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(
            f"discrete LQR failed: no stabilising Riccati solution for the linearised stride map "
            f"(is (A, B) stabilisable?): {exc}"
        ) from exc
    if not np.all(np.isfinite(P)):
        raise ValueError("discrete LQR failed: the Riccati solution is not finite")
    Ku = -np.linalg.solve(Ru + Bu.T @ P @ Bu, Bu.T @ P @ A)
    return D @ Ku, P


@dataclass(frozen=True)
class StrideFeedback:
    """Linear stride feedback ``theta = clip(theta_star + K (s - s_star), bounds)``.

    ``s_star`` (6,) impact state and ``theta_star`` (6,) action of the gait, ``K`` (6, 6) in action
    units per impact-state unit, ``bounds`` the box the action is clipped to.
    """

    s_star: np.ndarray
    theta_star: np.ndarray
    K: np.ndarray
    bounds: ActionBounds

    def __post_init__(self) -> None:
        object.__setattr__(self, "s_star", check.vector("StrideFeedback.s_star", self.s_star, 6).copy())
        object.__setattr__(self, "theta_star", check.vector("StrideFeedback.theta_star", self.theta_star, 6).copy())
        K = np.array(self.K, dtype=float)
        if K.shape != (6, 6) or not np.all(np.isfinite(K)):
            raise ValueError(f"StrideFeedback.K must be a finite (6, 6) array, got shape {K.shape}")
        object.__setattr__(self, "K", K)
        if not isinstance(self.bounds, ActionBounds):
            raise ValueError(f"StrideFeedback.bounds must be an ActionBounds, got {type(self.bounds).__name__}")
        for name in ("s_star", "theta_star", "K"):
            getattr(self, name).setflags(write=False)

    def action(self, s: np.ndarray) -> np.ndarray:
        """The action(s) for impact state(s) ``s``: (6,) gives (6,), (n, 6) gives (n, 6); always in bounds."""
        try:
            arr = None if isinstance(s, str) else np.asarray(s, dtype=float)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.ndim not in (1, 2) or arr.shape[-1] != 6:
            raise ValueError(f"s must be numeric of shape (6,) or (n, 6), got {s!r:.80}")
        batch = check.batch("s", arr, 6)  # finite
        out = self.bounds.clip(self.theta_star + (batch - self.s_star) @ self.K.T)
        return out[0] if arr.ndim == 1 else out

    @classmethod
    def from_lqr(
        cls,
        leg: Leg,
        s_star: np.ndarray,
        theta_star: np.ndarray,
        Q: np.ndarray | None = None,
        R: np.ndarray | None = None,
        *,
        jacobian: StrideJacobian | None = None,
        fixed_point_tol: float = 1e-6,
    ) -> StrideFeedback:
        """Discrete LQR gain on the stride map linearised at the gait ``(s_star, theta_star)``.

        ``Q`` (6, 6) or its (6,) diagonal weighs the impact-state deviation, ``R`` the action's;
        ``None`` takes :func:`default_weights`. ``jacobian`` reuses an AD Jacobian at the gait (e.g.
        ``FixedPointResult.jacobian``); otherwise it is computed. The bounds are
        ``leg.actuation.bounds``.

        Raises ``ValueError`` when the stride from the gait is not ok, the gait is not a fixed point
        (``max |S(s*) - s*| > fixed_point_tol``), the weights are invalid, the Riccati equation has
        no stabilising solution (``(A, B)`` not stabilisable, or ill-posed), or the resulting loop
        ``A + B K`` is not stable.
        """
        s_star = check.vector("s_star", s_star, 6)
        theta_star = check.vector("theta_star", theta_star, 6)
        bounds = leg.actuation.bounds
        if jacobian is None:
            r = leg.stride(s_star, theta_star)  # cheap check first: the AD pass of a failing stride is slow
            if not r.ok:
                raise ValueError(f"the stride from the gait is not ok (status {r.status.label})")
            jacobian = leg.stride_jacobian(s_star, theta_star)
        elif not isinstance(jacobian, StrideJacobian):
            raise ValueError(f"jacobian must be a StrideJacobian, got {type(jacobian).__name__}")
        if not jacobian.ok:
            raise ValueError(f"the stride from the gait is not ok (status {jacobian.nominal.status.label})")
        gap = float(np.max(np.abs(jacobian.nominal.impact_state - s_star)))
        if gap > fixed_point_tol:
            raise ValueError(
                f"(s_star, theta_star) is not a fixed point of the stride map: max |S(s*) - s*| = "
                f"{gap:.3e} > {fixed_point_tol:.1e} (polish it with polish_fixed_point)"
            )
        Q0, R0 = default_weights(bounds, theta_star)
        scales = action_scales(bounds, theta_star)
        Q = Q0 if Q is None else _weight("Q", Q, STATE_SCALE, definite=False)
        R = R0 if R is None else _weight("R", R, scales, definite=True)
        A, B = jacobian.A, jacobian.B
        K, _ = lqr_solution(A, B, Q, R, scales)
        rho = float(np.max(np.abs(np.linalg.eigvals(A + B @ K))))
        if not rho < 1.0:
            raise ValueError(
                f"discrete LQR failed: the closed loop A + B K has spectral radius {rho:.4f} >= 1 "
                f"((A, B) is not stabilisable at this gait)"
            )
        return cls(s_star=s_star, theta_star=theta_star, K=K, bounds=bounds)


#: Module-level alias of :meth:`StrideFeedback.from_lqr`.
from_lqr = StrideFeedback.from_lqr


def simulate_strides(
    leg: Leg, s0: np.ndarray, controller_or_theta: StrideFeedback | np.ndarray, n: int
) -> list[StrideResult]:
    """Run ``n`` strides from impact state ``s0`` (6,), one :meth:`~sebic.model.Leg.stride` each.

    ``controller_or_theta``: a :class:`StrideFeedback` (closed loop: each stride's action from its
    impact state) or a fixed action (6,) (open loop, used as given). Returns the strides in order;
    stops after the first stride that is not ``ok`` (it is the last entry), so the list can be
    shorter than ``n``. Stride ``k``'s start state is ``s0`` for ``k = 0``, else the previous
    stride's ``impact_state``.
    """
    s = check.vector("s0", s0, 6)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
        raise ValueError(f"n must be a non-negative integer, got {n!r}")
    if isinstance(controller_or_theta, StrideFeedback):
        policy = controller_or_theta.action
    else:
        theta = check.vector("theta", controller_or_theta, 6)

        def policy(_: np.ndarray) -> np.ndarray:
            return theta

    out: list[StrideResult] = []
    for _ in range(int(n)):
        r = leg.stride(s, policy(s))
        out.append(r)
        if not r.ok:
            break
        s = r.impact_state
    return out
