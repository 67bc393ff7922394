"""Strides per second: compiled C, CasADi's VM and the scipy reference, on the same strides.

Representative strides: a hop from the impact state ``S0`` with 50 ms vertical and horizontal
pulses (stride about 0.21 s, stance about 30 ms, 8.5 BW peak), and a short "kick" (44 BW, 3 ms
pulses, stance about 7 ms), perturbed slightly so no two are identical. One core (no threads).
"""

from __future__ import annotations

import os
import time

import numpy as np

from sebic.model import Leg, sigma_for_width

S0 = np.array([-np.pi / 2 + 0.25, -0.35, 0.0, 0.0, 1.0, -0.5])
THETA_HOP = np.array([100.0, 900.0, sigma_for_width(0.05), sigma_for_width(0.05), 0.05, 0.05])
S_KICK = np.array([-np.pi / 2 + 0.2, -0.4, -1.0, 0.5, 1.5, -0.8])
THETA_KICK = np.array([-200.0, 3000.0, sigma_for_width(0.003), sigma_for_width(0.003), 0.004, 0.005])


def workload(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` impact states and actions (n, 6) each: half hops, half kicks, jittered."""
    rng = np.random.default_rng(seed)
    s = np.where(np.arange(n)[:, None] % 2 == 0, S0, S_KICK) + rng.normal(scale=0.01, size=(n, 6))
    th = np.where(np.arange(n)[:, None] % 2 == 0, THETA_HOP, THETA_KICK) * (1 + rng.normal(scale=0.01, size=(n, 6)))
    return s, th


def _rate(fn, count: int, repeat: int = 3) -> float:  # noqa: ANN001
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return count / best


def main() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from sebic.model.reference import reference_stride

    s, th = workload(200)
    compiled, vm = Leg(backend="compiled"), Leg(backend="vm")
    compiled.stride(s[0], th[0])  # compile / load once
    vm.stride(s[0], th[0])

    results = compiled.strides(s, th)
    ok = sum(r.ok for r in results)
    mean_t = np.mean([r.stride_time for r in results])
    mean_stance = np.mean([r.stance_time for r in results])
    batched = _rate(lambda: compiled.strides(s, th), len(s))
    single = _rate(lambda: [compiled.stride(a, b) for a, b in zip(s[:50], th[:50], strict=True)], 50)
    vm_rate = _rate(lambda: [vm.stride(a, b) for a, b in zip(s[:4], th[:4], strict=True)], 4, repeat=1)
    n_ref = 4
    t = time.perf_counter()
    ref = [reference_stride(compiled, a, b) for a, b in zip(s[:n_ref], th[:n_ref], strict=True)]
    ref_rate = n_ref / (time.perf_counter() - t)
    err = max(np.max(np.abs(r.impact_state - q.impact_state)) for r, q in zip(ref, results[:n_ref], strict=True))

    print("== stride throughput (one core) ==")
    print(f"workload: {len(s)} strides, {ok} ok, mean stride {mean_t * 1e3:.0f} ms, "
          f"mean stance {mean_stance * 1e3:.1f} ms")
    print(f"settings: h_ground {compiled.settings.h_ground:g} s, h_air {compiled.settings.h_air:g} s")
    print(f"compiled, batched   {batched:9.0f} strides/s")
    print(f"compiled, one call  {single:9.0f} strides/s")
    print(f"CasADi VM           {vm_rate:9.1f} strides/s")
    print(f"scipy reference     {ref_rate:9.2f} strides/s (Radau, rtol 1e-10, located events)")
    print(f"ratio compiled(batched)/reference {batched / ref_rate:9.0f}x   (target >= 100x)")
    print(f"ratio compiled(one call)/reference {single / ref_rate:8.0f}x")
    print(f"ratio compiled(batched)/VM        {batched / vm_rate:9.0f}x")
    print(f"max |fast - reference| next impact state over {n_ref} strides: {err:.2e} (target 1e-4)")
