"""A periodic collocated gait from a simulated stride, by continuation (:class:`GaitNLP`).

A stride simulated from a guess is rarely periodic or at the target speed, and IPOPT started far
from a periodic gait often fails. :func:`solve_from_stride` first collocates the stride as it is
(its own periodicity gap and speed, a boundary-value problem), then closes the gap and moves the
speed in warm-started steps, then minimises.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from sebic.model.leg import IMPACT_INDEX
from sebic.model.results import StrideResult
from sebic.optim.action_scaling import to_unit
from sebic.optim.collocation import GaitNLP
from sebic.optim.collocation_options import CollocationResult

#: A start whose periodicity gap (impact-state units) and speed error (m/s) are both below this is
#: already periodic at the target speed: :func:`solve_from_stride` skips its continuation.
CLOSED_GAP = 1e-6


def solve_from_stride(
    nlp: GaitNLP,
    stride: StrideResult,
    theta: np.ndarray,
    *,
    steps: int = 4,
    final_iter: int | None = None,
    progress: bool = False,
) -> CollocationResult:
    """Periodic gait by continuation from a simulated stride (which need not be periodic).

    1. collocate the stride as it is: its own periodicity gap and speed, staying near its ``s`` and
       ``theta`` (a proximal objective), which converges like a boundary-value problem;
    2. close the gap and move the speed to ``options.v_ref`` in ``steps`` warm-started proximal
       solves, each staying near the previous solution (a failed step is halved, up to five times;
       none when the stride is already periodic at that speed, :data:`CLOSED_GAP`, and one first
       when it is periodic at another speed, a neighbouring gait);
    3. solve the real problem (the chosen objective) from there, in at most ``final_iter`` IPOPT
       iterations (default ten times ``options.max_iter``).
    """
    target = nlp.options.v_ref
    gap0 = stride.impact_state - stride.trajectory.x[0][IMPACT_INDEX]
    v0 = stride.mean_velocity
    nlp.guess_from_stride(stride, theta)
    ref = np.concatenate([stride.trajectory.x[0][IMPACT_INDEX], to_unit(np.asarray(theta, dtype=float))])
    res = nlp.solve(v_ref=v0, gap=gap0, proximal=ref)
    if not res.ok:
        return dataclasses.replace(res, message=f"collocating the initial stride: {res.message}")
    total_iter, total_time = res.iterations, res.solve_time
    lam, step, halvings = 0.0, 1.0 / steps, 0
    if np.max(np.abs(gap0)) < CLOSED_GAP:  # a fixed point already: only the speed moves
        if abs(v0 - target) < CLOSED_GAP:
            lam = 1.0  # at the target speed: nothing to continue
        step = 1.0  # a neighbouring gait: the whole way first, halved if it fails
    while lam < 1.0 - 1e-12:
        trial = min(1.0, lam + step)
        ref = np.concatenate([res.impact_state, to_unit(res.theta)])
        nxt = nlp.solve(v_ref=v0 + trial * (target - v0), gap=(1 - trial) * gap0, warm=res.warm, proximal=ref)
        total_iter += max(nxt.iterations, 0)
        total_time += nxt.solve_time
        if progress:
            print(f"  continuation {trial:5.3f}: {nxt.message} ({nxt.iterations} it)", flush=True)
        if nxt.ok:
            res, lam = nxt, trial
            step = min(2 * step, 1.0 / steps)
        else:
            halvings += 1
            step /= 2
            if halvings > 5:
                return dataclasses.replace(
                    nxt,
                    message=f"continuation stalled at {lam:.3f}: {nxt.message}",
                    iterations=total_iter,
                    solve_time=total_time,
                )
    nlp.last_feasible = res
    nlp.set_max_iter(10 * nlp.options.max_iter if final_iter is None else final_iter)
    final = nlp.solve(v_ref=target, warm=res.warm)
    nlp.set_max_iter(nlp.options.max_iter)
    if progress:
        print(f"  optimise: {final.message} ({final.iterations} it)", flush=True)
    return dataclasses.replace(
        final, iterations=total_iter + max(final.iterations, 0), solve_time=total_time + final.solve_time
    )


__all__ = ["CLOSED_GAP", "solve_from_stride"]
