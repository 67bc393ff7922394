"""Per-decision time of the sampled lookahead (realisable profile, one core), against the LQR's action
and one batched ``Leg.strides`` call of as many strides as a search simulates, measured in the same run.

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


if __name__ == "__main__":
    main()
