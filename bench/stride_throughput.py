"""Strides per second: compiled C, CasADi's VM and the scipy reference, on the same strides.

Three families of representative strides, each jittered so no two are identical (one core):

- ``hop``: 50 ms pulses from a fast touchdown (stride about 0.21 s, stance about 30 ms);
- ``kick``: a 3 ms, 44 BW vertical kick (stride about 0.17 s, stance about 7 ms), the short
  "kick-bounce" stride the paper's literal actuation needs for speed;
- ``long stance``: the steady part of ``examples/hop.toml`` (stride about 0.13 s, stance 55 to 67 %).
"""

from __future__ import annotations

import time

import numpy as np

from sebic.model import Leg, sigma_for_width

FAMILIES: dict[str, tuple[np.ndarray, np.ndarray]] = {
    "hop": (
        np.array([-np.pi / 2 + 0.25, -0.35, 0.0, 0.0, 1.0, -0.5]),
        np.array([100.0, 900.0, sigma_for_width(0.05), sigma_for_width(0.05), 0.05, 0.05]),
    ),
    "kick": (
        np.array([-np.pi / 2 + 0.2, -0.4, -1.0, 0.5, 1.5, -0.8]),
        np.array([-200.0, 3000.0, sigma_for_width(0.003), sigma_for_width(0.003), 0.004, 0.005]),
    ),
    "long stance": (None, np.array([180.0, 1400.0, 2000.0, 3000.0, 0.05, 0.1])),
}


def _long_stance_state(leg: Leg) -> np.ndarray:
    """The impact state after three strides of ``examples/hop.toml`` (a steady-looking stride)."""
    s = np.array([-np.pi / 2 + 0.25, -0.35, 0.0, 0.0, 1.0, -0.5])
    for _ in range(3):
        s = leg.stride(s, FAMILIES["long stance"][1]).impact_state
    return s


def workload(leg: Leg, family: str, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` jittered impact states and actions, (n, 6) each."""
    rng = np.random.default_rng(seed)
    s, th = FAMILIES[family]
    if s is None:
        s = _long_stance_state(leg)
    return s + rng.normal(scale=0.005, size=(n, 6)), th * (1 + rng.normal(scale=0.005, size=(n, 6)))


def _rate(fn, count: int, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return count / best


def main() -> None:
    from sebic.model.reference import reference_stride

    compiled, vm = Leg(backend="compiled"), Leg(backend="vm")
    print("== stride throughput (one core) ==")
    print(
        f"settings: h_ground {compiled.settings.h_ground:g} s, h_air {compiled.settings.h_air:g} s; "
        "reference: scipy Radau, rtol 1e-10, located events"
    )
    header = (
        f"{'family':<12} {'stride':>7} {'stance':>7} {'batched/s':>10} {'single/s':>9} {'VM/s':>7} "
        f"{'ref/s':>6} {'batched/ref':>11} {'single/ref':>10} {'max|fast-ref|':>13}"
    )
    print(header)
    worst = 0.0
    for family in FAMILIES:
        s, th = workload(compiled, family, 200)
        compiled.stride(s[0], th[0])
        vm.stride(s[0], th[0])
        results = compiled.strides(s, th)
        ok = [r for r in results if r.ok]
        batched = _rate(lambda s=s, th=th: compiled.strides(s, th), len(s))
        single = _rate(lambda s=s, th=th: [compiled.stride(a, b) for a, b in zip(s[:50], th[:50], strict=True)], 50)
        vm_rate = _rate(lambda s=s, th=th: [vm.stride(a, b) for a, b in zip(s[:5], th[:5], strict=True)], 5, 1)
        t = time.perf_counter()
        ref = [reference_stride(compiled, a, b) for a, b in zip(s[:3], th[:3], strict=True)]
        ref_rate = 3 / (time.perf_counter() - t)
        err = max(float(np.max(np.abs(r.impact_state - q.impact_state))) for r, q in zip(ref, results, strict=False))
        worst = max(worst, err)
        print(
            f"{family:<12} {np.mean([r.stride_time for r in ok]) * 1e3:5.0f}ms "
            f"{np.mean([r.stance_fraction for r in ok]) * 100:6.0f}% {batched:10.0f} {single:9.0f} {vm_rate:7.0f} "
            f"{ref_rate:6.2f} {batched / ref_rate:10.0f}x {single / ref_rate:9.0f}x {err:13.1e}"
            + ("" if len(ok) == len(results) else f"  ({len(results) - len(ok)} not ok)")
        )
    print(f"targets: >= 1000 strides/s, >= 100x the reference, agreement 1e-4 (worst here {worst:.1e})")
