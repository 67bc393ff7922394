"""Per-decision time of the stride MPC (paper profile, one core): horizons 5 and 10, with and without the
stance-fraction constraint, against the LQR's action and one simulated stride measured in the same run.

The states are the baseline's impact state jittered by up to a few :data:`STATE_SCALE` (so some rows
saturate the vertical amplitude and the trust region); each decision is one row (``actions`` of a
(1, 6) batch), as at a touchdown. Target: at most 5 ms per decision.
"""

from __future__ import annotations

import time

import numpy as np

from sebic.control.controllers import Feedback
from sebic.control.mpc import MPCConfig, StrideMPC
from sebic.model.impact_state import STATE_SCALE
from sebic.optim import load_baseline

N_STATES = 200
TARGET_MS = 5.0


def _per_call(fn, states: np.ndarray, repeat: int = 3) -> float:
    """Best-of-``repeat`` seconds per row of ``fn(row (1, 6))``."""
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        for s in states:
            fn(s[None, :])
        best = min(best, (time.perf_counter() - t) / len(states))
    return best


def main() -> None:
    gait = load_baseline()
    leg = gait.leg
    rng = np.random.default_rng(0)
    states = gait.impact_state + rng.normal(size=(N_STATES, 6)) * 2.0 * STATE_SCALE
    lqr = Feedback(gait.controller())
    leg.stride(gait.impact_state, gait.theta)  # load the compiled stride
    t_stride = _per_call(lambda s: leg.stride(s[0], gait.theta), states[:20])
    t_lqr = _per_call(lqr.actions, states)
    print("== stride MPC, paper profile (one core): time per decision ==")
    print(f"one simulated stride (Leg.stride): {t_stride * 1e3:.2f} ms; LQR action: {t_lqr * 1e3:.3f} ms")
    print(f"{'config':<28} {'solver':<8} {'ms/decision':>11} {'/LQR':>7} {'/stride':>8} {'fallbacks':>9}  target")
    for horizon in (5, 10):
        for label, extra in (("", {}), (" + stance", {"stance_fraction": (0.12, 0.6), "constrained_strides": None})):
            for solver in ("qpoases", "osqp"):
                mpc = StrideMPC(gait, MPCConfig(horizon=horizon, solver=solver, **extra))
                mpc.actions(states[:1])  # build the QP
                t = _per_call(mpc.actions, states)
                ok = "ok" if t * 1e3 <= TARGET_MS else f"over {TARGET_MS:g} ms"
                print(
                    f"{'N = ' + str(horizon) + label:<28} {solver:<8} {t * 1e3:11.3f} {t / t_lqr:7.0f} "
                    f"{t / t_stride:8.3f} {mpc.fallbacks:9d}  {ok}"
                )


if __name__ == "__main__":
    main()
