"""One full default training, timed, and where its wall time goes.

Trains seed 0 of a profile's default training from start to finished policy (default: the realisable
profile's, ``sebic/data/train_realisable.toml``: the fast residual on the LQR with the short warm
start, warm-started from the profile's baseline; ``sebic train --profile realisable``) and splits its
wall time into the warm start (demonstrations, actor cloning, critic warm-up), simulation (the env's
batched strides and scoring in the phases), learner (SB3's ``TD3.train``, the gradient steps) and the
rest (evaluations, inference, replay-buffer writes, checkpoints). Then the final policy's evaluation
targets (100 strides from the baseline's fixed point, the ones ``sebic train`` checks), and as the
reference measured in the same run the plain learner's cost per stride (4 sub-envs, one gradient step
per stride, the library's default; :func:`bench.training.training_split`): the strides this run took,
at that cost. Target: the full default training <= 10 minutes on this 2-core machine, targets met.
"""

from __future__ import annotations

import dataclasses
import json
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from stable_baselines3 import TD3

from bench.training import CANDIDATES, training_split
from sebic import profiles
from sebic.rl.config import TrainingConfig
from sebic.rl.td3_bc import TD3BC
from sebic.rl.training import train_phases

TARGET_MINUTES = 10.0


def full_training(profile: str = "realisable", seed: int = 0) -> dict:
    """Wall time (s) of ``profile``'s default training (:meth:`TrainingConfig.default_for`) and its split
    (s): ``warm_start``, ``sim``, ``learner``, ``other``; ``strides`` (demonstrations and phases),
    ``targets`` of the final policy's evaluation."""
    prof = profiles.load(profile)
    cfg = dataclasses.replace(TrainingConfig.default_for(prof), seed=seed)
    learner, depth = [0.0], [0]
    originals = {cls: cls.__dict__["train"] for cls in (TD3, TD3BC)}

    def timed(train: Callable[..., None]) -> Callable[..., None]:
        def timed_train(self: TD3, *args: object, **kwargs: object) -> None:
            depth[0] += 1  # TD3BC.train may call TD3.train: count the outer call only
            t0 = time.perf_counter()
            try:
                train(self, *args, **kwargs)
            finally:
                depth[0] -= 1
                if depth[0] == 0:
                    learner[0] += time.perf_counter() - t0

        return timed_train

    for cls, train in originals.items():
        cls.train = timed(train)  # type: ignore[method-assign]
    try:
        with tempfile.TemporaryDirectory() as out:
            t = time.perf_counter()
            result = train_phases(cfg, gait=prof.baseline_gait(), out_dir=out)
            wall = time.perf_counter() - t
            meta = json.loads(Path(result.best_policy).with_suffix(".json").read_text()) if result.best_policy else {}
    finally:
        for cls, train in originals.items():
            cls.train = train  # type: ignore[method-assign]
    warm_s = result.warm_start_seconds
    evaluation = meta.get("evaluation", {})
    return {
        "wall": wall,
        "warm_start": warm_s,
        "sim": result.sim_seconds,
        "learner": learner[0],
        "other": wall - warm_s - result.sim_seconds - learner[0],
        "demo_strides": result.demo_strides,
        "phase_strides": sum(p.strides for p in result.phases),
        "targets": evaluation.get("targets", {}),
        "velocity_error": evaluation.get("velocity_error"),
        "effort": evaluation.get("effort"),
        "friction": evaluation.get("ground_friction_demand"),
    }


def main() -> None:
    prof = profiles.load("realisable")
    ref = training_split(prof.baseline_gait(), CANDIDATES[0])
    run = full_training()
    w = run["wall"]
    strides = run["demo_strides"] + run["phase_strides"]
    print(f"== full training: the realisable profile's default ({prof.training}), seed 0 ==")
    print(
        f"{w / 60:.1f} min (target <= {TARGET_MINUTES:g} min): warm start {100 * run['warm_start'] / w:.1f} %, "
        f"simulation {100 * run['sim'] / w:.1f} %, learner {100 * run['learner'] / w:.1f} %, "
        f"other {100 * run['other'] / w:.1f} %; {run['demo_strides']} demonstration + "
        f"{run['phase_strides']} agent strides"
    )
    at_default = strides / ref["strides_per_s"]
    print(
        f"  the same strides at the plain learner's cost ({ref['strides_per_s']:.0f} strides/s, 4 sub-envs, "
        f"1 update per stride, measured in this run): {at_default / 60:.1f} min; this run {w / at_default:.2f}x of that"
    )
    met = all(run["targets"].values()) if run["targets"] else False
    print(
        f"  final policy: speed error {100 * (run['velocity_error'] or float('nan')):+.2f} %, E_t {run['effort']:.3f}, "
        f"ground friction {run['friction']:.3f}; training targets {'met' if met else 'NOT met'}: {run['targets']}"
    )
