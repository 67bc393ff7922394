"""Rollout cost per simulated second: stepping and trajectory post-processing, before and after.

``Leg().rollout(x0, 1.0)`` from the drop of ``examples/drop.toml`` (the passive leg released at
rest, foot 5 cm up; it lands and bounces). "before" is the former path, rebuilt here: every
chunk's states converted by a plain CasADi call, then numpy (stack, drop repeats, insert the
left limits at events) and the outputs mapped over all samples on CasADi's virtual machine.
"after" is ``Leg.rollout``'s: chunks streamed into :class:`sebic.model.trajectory.Samples`, the
compiled outputs function called once on all kept samples, no numpy/DM conversions (one core).
"""

from __future__ import annotations

import time

import numpy as np

from sebic.model import Leg
from sebic.model.compiled import chunk_functions
from sebic.model.kinematics import mapped
from sebic.model.layout import N_CONTINUOUS, Z
from sebic.model.trajectory import Samples, assemble, output_function

DURATION = 1.0


def drop_state(leg: Leg, height: float = 0.05) -> np.ndarray:
    """Full state (8,) at rest: thigh down, knee flexed 20 deg, foot ``height`` (m) above the ground."""
    q = np.array([-1.5707963, -0.35, 0.0, 0.0])
    foot = leg.foot_position(q)
    return np.array([q[0], q[1], -foot[0], height - foot[1], 0.0, 0.0, 0.0, 0.0])


def _inputs(leg: Leg, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    params = leg.param_vector(stride_mode=False, t_stop=DURATION)[:, None]
    z0 = leg._initial_z(x0[None, :], np.zeros(1), in_stride=False, ground=True)
    return z0, np.zeros((6, 1)), params


def before(leg: Leg, x0: np.ndarray) -> tuple[float, float, object]:
    """The former path: (stepping s, post-processing s, trajectory)."""
    z, th, params = _inputs(leg, x0)
    sim = chunk_functions(leg.settings.chunk, leg.backend)
    t0 = time.perf_counter()
    samples = [z.copy()]
    for _ in range(leg.settings.step_budget(DURATION) // leg.settings.chunk + 2):
        out = np.asarray(sim.accum(z, th, params))
        samples.append(out)
        z = out[:, -1:]
        if z[Z["status"], 0] != 0:
            break
    t1 = time.perf_counter()
    zs = np.hstack(samples)
    changed = (np.diff(zs[Z["t"]]) > 0) | (zs[Z["events"], 1:] != zs[Z["events"], :-1])
    zs = zs[:, np.concatenate([[True], changed])]
    ev = np.flatnonzero(zs[Z["events"], 1:] != zs[Z["events"], :-1]) + 1
    pre = zs[:, ev].copy()
    pre[N_CONTINUOUS:] = zs[N_CONTINUOUS:, ev - 1]
    pre[Z["t"]] = zs[Z["t"], ev]
    zs = np.insert(zs, ev, pre, axis=1)
    n = zs.shape[1]
    out = np.asarray(mapped(output_function(), n)(zs, np.repeat(th, n, axis=1), np.repeat(params, n, axis=1)))
    traj = assemble(zs, out)
    return t1 - t0, time.perf_counter() - t1, traj


def after(leg: Leg, x0: np.ndarray) -> tuple[float, float, object]:
    """``Leg.rollout``'s path: (stepping s, post-processing s, trajectory)."""
    z, th, params = _inputs(leg, x0)
    sim = chunk_functions(leg.settings.chunk, leg.backend)
    t0 = time.perf_counter()
    samples = Samples(z[:, 0])
    leg._advance(sim, z, th, params, leg.settings.step_budget(DURATION), samples)
    t1 = time.perf_counter()
    traj = leg._trajectory(sim, samples, th, params)
    return t1 - t0, time.perf_counter() - t1, traj


def _best(fn, leg: Leg, x0: np.ndarray, repeat: int) -> tuple[float, float, object]:
    runs = [fn(leg, x0) for _ in range(repeat)]
    return min(r[0] for r in runs), min(r[1] for r in runs), runs[-1][2]


def _same(a: object, b: object) -> bool:
    names = ("t", "x", "ground", "actuation", "f_v", "disturbance", "contact", "stick", "foot")
    return all(np.array_equal(getattr(a, n), getattr(b, n)) for n in names)


def main(repeat: int = 5) -> None:
    print("== rollout (one core): ms per simulated second, drop from 5 cm, 1 s ==")
    print(f"{'backend':<9} {'path':<7} {'stepping':>9} {'post':>8} {'total':>8} {'samples':>8}  same arrays")
    for backend in ("compiled", "vm"):
        leg = Leg(backend=backend)
        x0 = drop_state(leg)
        leg.rollout(x0, DURATION)  # compile / warm up
        rows = {"before": _best(before, leg, x0, repeat), "after": _best(after, leg, x0, repeat)}
        same = _same(rows["before"][2], rows["after"][2])
        for path, (step, post, traj) in rows.items():
            print(
                f"{backend:<9} {path:<7} {step * 1e3 / DURATION:9.1f} {post * 1e3 / DURATION:8.1f} "
                f"{(step + post) * 1e3 / DURATION:8.1f} {len(traj.t):8d}  {same}"
            )
        (s0, p0, _), (s1, p1, _) = rows["before"], rows["after"]
        print(f"{backend:<9} ratio   {s0 / s1:8.1f}x {p0 / p1:7.1f}x {(s0 + p0) / (s1 + p1):7.1f}x")
        t = time.perf_counter()
        leg.rollout(x0, DURATION)
        print(f"{backend:<9} Leg.rollout total {1e3 * (time.perf_counter() - t) / DURATION:.1f} ms")
