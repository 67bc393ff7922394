"""Stride-map stability: Floquet multipliers of a periodic gait.

At a fixed point ``S(s*, theta*) = s*`` of the stride map (impact state ``s`` (6,) at one
touchdown to the next, action held), small deviations evolve as ``ds_{k+1} = A ds_k`` with
``A = dS/ds`` (6, 6), the Jacobian of the Poincaré (return) map on the touchdown section. Its
eigenvalues are the gait's (nontrivial) Floquet multipliers; the gait is open-loop (orbitally)
stable when every one lies inside the unit circle, ``max |lambda| < 1``.

No trivial multiplier from translation: the impact state ``[theta_hip, theta_knee, omega_hip,
omega_knee, v_x, v_y]`` holds no position. The horizontal position ``x`` (along which the dynamics
are invariant) is dropped, and the hip height is fixed by the touchdown condition (foot on the
ground), so the section removes both the translation and the flow direction of the orbit.

What the numbers show (``tests/optim/test_fixed_point.py``):

- A gait whose foot sticks during the stance (the test gait ``S_STAR``, ``THETA_STAR`` at
  1.5 m/s, stance 21 %, foot sticking for most of it) has no multiplier near 1:
  ``|lambda|`` = 1.772, 0.791, 0.035, 0.013 (a complex pair), ~1e-9. It is open-loop unstable.
- A gait whose foot slides through the whole stance has a multiplier exactly 1, with eigenvector
  ``v_x``: the column of ``A`` for ``v_x`` is exactly ``e_{v_x}``. Not translation but Galilean
  invariance of the sliding phase: the sliding friction ``-dir mu_slide F_y`` depends only on the
  sliding direction, the springs and dampers on the joints, the hip surface on the height, so
  adding a uniform horizontal velocity to the whole leg changes nothing but ``v_x``. Such gaits
  come in a family parametrised by speed (a fixed point at any ``v_ref``; ``E_t`` falls as the
  speed grows), and are at best neutrally stable in speed. Many gaits found with the default
  bounds (the short "kick-bounce" ones included) are of this kind: check ``max |lambda|`` against
  1 with a margin, not just ``< 1``.
- One multiplier is often near zero: the stiff, heavily damped soft ground forgets a direction
  of the touchdown state.
- AD and finite-difference Jacobians give the same multipliers (to ~1e-6 at the test gait).
"""

from __future__ import annotations

import numpy as np

from sebic.model import Leg
from sebic.model import validation as check


def floquet_multipliers(leg: Leg, impact_state: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """The six eigenvalues (complex, shape (6,)) of ``A = dS/ds`` at ``(impact_state, theta)``,
    sorted by modulus, largest first (ties: by argument).

    ``A`` is the AD Jacobian of the simulator's stride map. Meaningful as Floquet multipliers at a
    fixed point (see :func:`sebic.optim.fixed_point.polish_fixed_point`); raises ``ValueError`` when
    the stride from the point does not end ``ok``.
    """
    s = check.vector("impact_state", impact_state, 6)
    th = check.vector("theta", theta, 6)
    r = leg.stride(s, th)  # cheap check first: the AD pass of a failing stride can take seconds
    if not r.ok:
        raise ValueError(f"the stride from this point is not ok (status {r.status.label})")
    jac = leg.stride_jacobian(s, th)
    if not jac.ok:
        raise ValueError(f"the AD stride from this point is not ok (status {jac.nominal.status.label})")
    return multipliers_of(jac.A)


def multipliers_of(A: np.ndarray) -> np.ndarray:
    """Eigenvalues of a stride-map Jacobian ``A`` (6, 6), complex, sorted by modulus descending."""
    A = np.asarray(A, dtype=float)
    if A.shape != (6, 6) or not np.all(np.isfinite(A)):
        raise ValueError(f"A must be a finite (6, 6) array, got shape {A.shape}")
    lam = np.linalg.eigvals(A).astype(complex)
    order = np.lexsort((-np.angle(lam), -np.abs(lam)))
    return lam[order]


def max_multiplier(leg: Leg, impact_state: np.ndarray, theta: np.ndarray) -> float:
    """``max |lambda|`` over the Floquet multipliers; the gait is open-loop stable when it is < 1."""
    return float(np.abs(floquet_multipliers(leg, impact_state, theta)[0]))
