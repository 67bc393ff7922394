"""Per-decision time of the sampled lookahead (realisable profile, one core), against the LQR's action
and one batched ``Leg.strides`` call of as many strides as a search simulates, measured in the same run;
then the push observer's estimate per touchdown against one stride.

The states are the baseline's impact state jittered by 2 :data:`STATE_SCALE` (so every row is farther
than the trigger and searches). The search's floor is its strides: ``candidates * (1 + depth)`` of
them in ``1 + depth`` batched calls; the ratio ``/strides`` shows the overhead above that floor.
"""

from __future__ import annotations

import time

import numpy as np

from sebic import profiles
from sebic.control.controllers import Feedback
from sebic.control.lookahead import LookaheadConfig, StrideLookahead
from sebic.control.push_observer import estimate_push
from sebic.model import HipDisturbance
from sebic.model.impact_state import STATE_SCALE

N_STATES = 10


def _per_call(fn, states: np.ndarray) -> float:
    t = time.perf_counter()
    for s in states:
        fn(s[None, :])
    return (time.perf_counter() - t) / len(states)


def main() -> None:
    gait = profiles.load("realisable").baseline_gait()
    leg = gait.leg
    rng = np.random.default_rng(0)
    states = gait.impact_state + rng.normal(size=(N_STATES, 6)) * 2.0 * STATE_SCALE
    lqr = Feedback(gait.controller())
    t_lqr = _per_call(lqr.actions, states)
    print("== sampled lookahead, realisable profile (one core): time per searched decision ==")
    print(f"LQR action: {t_lqr * 1e3:.3f} ms")
    print(f"{'config':<26} {'strides':>7} {'s/decision':>10} {'/LQR':>8} {'/strides':>8} {'fallbacks':>9}")
    for samples, uniform, depth in ((128, 32, 1), (32, 8, 1), (128, 32, 0)):
        la = StrideLookahead(gait, LookaheadConfig(samples=samples, uniform=uniform, depth=depth))
        n = la.candidates
        block = np.repeat(gait.impact_state[None], n, axis=0)
        thetas = np.repeat(gait.theta[None], n, axis=0)
        t = time.perf_counter()
        for _ in range(1 + depth):
            leg.strides(block, thetas)
        t_strides = time.perf_counter() - t
        t_dec = _per_call(la.actions, states)
        print(
            f"{f'{samples}+{uniform} cand., depth {depth}':<26} {n * (1 + depth):7d} {t_dec:10.3f} "
            f"{t_dec / t_lqr:8.0f} {t_dec / t_strides:8.2f} {la.fallbacks:9d}"
        )

    _observer(gait)


def _observer(gait) -> None:
    """The push observer's estimate per touchdown, against one stride measured in the same run: under a
    constant 14 % BW push (Gauss-Newton converging) and undisturbed (one batched call of two strides)."""
    leg = gait.leg
    s, theta = np.asarray(gait.impact_state), np.asarray(gait.theta)
    estimate_push(leg, s, theta, leg.stride(s, theta, disturbance=HipDisturbance(constant=1.0)).impact_state)  # load
    t = time.perf_counter()
    for _ in range(N_STATES):
        leg.stride(s, theta)
    t_stride = (time.perf_counter() - t) / N_STATES
    print("== push observer, realisable profile (one core): the estimate per touchdown ==")
    print(f"one stride (reference unit): {t_stride * 1e3:.1f} ms")
    for label, push in (("undisturbed", None), ("constant 14 % BW", HipDisturbance(constant=0.14 * leg.body_weight))):
        reached = leg.stride(s, theta, disturbance=push).impact_state
        t = time.perf_counter()
        for _ in range(N_STATES):
            est = estimate_push(leg, s, theta, reached)
        dt = (time.perf_counter() - t) / N_STATES
        share = est.force / leg.body_weight
        print(f"{label:<18} {dt * 1e3:7.1f} ms = {dt / t_stride:5.1f} strides (estimate {share:+.4f} BW)")


if __name__ == "__main__":
    main()
