"""A training run's directory: its config, stage checkpoints, logs, and resuming after an interruption.

Layout of ``out_dir`` (written by :func:`sebic.rl.training.train_phases`)::

    .lock                  held (``fcntl.flock``) by the process running in the directory; holds its pid
    config.json            the TrainingConfig and the gait's fixed point (a resume must match both,
                           except that a run without the push stage may be extended by one),
                           written atomically once the inputs have passed validation
    warm/ phase1/ ...      one folder per finished stage (phase4: the optional push stage):
                           model.zip (SB3, with optimiser states),
                           buffer.pkl (replay buffer, only the latest stage keeps it), rng.pkl (Python,
                           NumPy, torch and every sub-env's RNG and visited states), stage.json
                           (written last: a stage without it is unfinished and is redone)
    phaseK/best_policy.pt  the phase's best evaluated policy (and its .json)
    logs/phaseK/           SB3's CSV (progress.csv) and TensorBoard event files of the phase's last
                           attempt (a restarted phase clears the interrupted attempt's)
    episodes.csv           every episode: phase, end (stride count), return, length, R_s, R_f, R_v, R_e, R_r
    evaluations.csv        every periodic evaluation of the deterministic policy (push stage: push_score,
                           its summed return undisturbed and under the evaluation pushes)
    policy.pt, policy.json the last phase's best policy: what `sebic evaluate` and the report read
    training.json          the run's summary (phases, warm start, timings)
"""

from __future__ import annotations

import csv
import fcntl
import json
import os
import pickle
import random
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import TD3

from sebic.optim import Gait
from sebic.rl.config import PhaseResult, TrainingConfig, TrainingResult
from sebic.rl.td3_bc import TD3BC
from sebic.rl.vec_env import SebicVecEnv

STAGES = ("warm", "phase1", "phase2", "phase3", "phase4")
EPISODE_COLUMNS = ("phase", "end", "return", "length", "R_s", "R_f", "R_v", "R_e", "R_r")
EVALUATION_COLUMNS = (
    "phase",
    "end",
    "strides",
    "termination",
    "mean_velocity",
    "velocity_error",
    "stance_fraction",
    "effort",
    "friction_demand",
    "mean_return",
    "mean_R_s",
    "mean_R_f",
    "mean_R_v",
    "mean_R_e",
    "mean_R_r",
    "push_score",
)


def _normalised(data: Any) -> Any:
    return json.loads(json.dumps(data))


def _differences(a: Any, b: Any, where: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for key in sorted(set(a) | set(b)):
            out += _differences(a.get(key), b.get(key), f"{where}.{key}" if where else key)
        return out
    return [] if a == b else [where or "<root>"]


_ABSENT = object()


def _lookup(data: Any, dotted: str) -> Any:
    """``data``'s entry at the dotted path ``a.b.c`` (as :func:`_differences` names it), or ``_ABSENT``."""
    for key in dotted.split("."):
        if not isinstance(data, dict) or key not in data:
            return _ABSENT
        data = data[key]
    return data


def write_atomically(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and ``os.replace``:
    a reader sees the old file or the whole new one, never a partial one."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


class RunDirectory:
    """The folder of one training run (see the module docstring).

    Construct it only once the run's inputs have passed validation: it creates the folder, takes
    its lock and writes ``config.json``. The lock (``fcntl.flock`` on ``.lock``, held until
    :meth:`close`) refuses a second run directory on the same folder, from another process or from
    this one, with ``ValueError("run directory X is in use by process P")``. Use it as a context
    manager or call :meth:`close`.
    """

    def __init__(self, path: str | Path, config: TrainingConfig, phases: tuple[int, ...], gait: Gait) -> None:
        self.path = Path(path)
        if self.path.exists() and not self.path.is_dir():
            raise ValueError(f"out_dir {self.path} exists and is not a directory")
        self.config = config
        self.phases = phases
        #: The profile the gait belongs to (a gait made before profiles: the paper's), recorded in the outputs.
        self.profile = gait.profile or "paper"
        identity = _normalised(
            {
                "config": config.to_dict(),
                "gait": {"impact_state": gait.impact_state.tolist(), "theta": gait.theta.tolist()},
            }
        )
        self.path.mkdir(parents=True, exist_ok=True)
        self._lock = self._acquire()
        try:
            stored = self.path / "config.json"
            if stored.is_file():
                try:
                    previous = json.loads(stored.read_text())
                except json.JSONDecodeError:
                    raise ValueError(f"{stored} is not valid JSON; delete {self.path} to start afresh") from None
                diff = _differences(previous, identity)
                if diff == ["config.push"] and previous["config"].get("push") is None:
                    # Phases 1-3 do not depend on the push stage: a finished run may gain it.
                    write_atomically(stored, json.dumps(identity, indent=2) + "\n")
                elif diff:
                    older = [d for d in diff if _lookup(previous, d) is _ABSENT]
                    hint = (
                        f"; {', '.join(older)} did not exist when it was trained: add the value it was "
                        "trained with to its config.json to resume it"
                        if older
                        else ""
                    )
                    raise ValueError(
                        f"{self.path} holds a run with a different configuration (differs in: "
                        f"{', '.join(diff[:6])}); use another out_dir or delete it{hint}"
                    )
            else:
                write_atomically(stored, json.dumps(identity, indent=2) + "\n")
        except BaseException:
            self.close()
            raise

    # ---- the lock ---------------------------------------------------------------------------------

    def _acquire(self) -> int:
        """Take the folder's lock (non-blocking) and record this process's pid in it; the fd."""
        fd = os.open(self.path / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise ValueError(
                f"run directory {self.path} is in use by process {holder}; wait for it to finish or use another out_dir"
            ) from None
        except BaseException:
            os.close(fd)
            raise
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        return fd

    def close(self) -> None:
        """Release the lock (idempotent). The ``.lock`` file stays: removing it could race a new run."""
        fd, self._lock = getattr(self, "_lock", None), None
        if fd is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_UN)
            finally:
                os.close(fd)

    def __enter__(self) -> RunDirectory:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        self.close()

    def clear_logs(self, phase: int) -> Path:
        """Empty ``logs/phaseK/`` before phase ``K`` (re)starts: an interrupted attempt's partial
        ``progress.csv`` and TensorBoard events would otherwise sit beside the new ones (two event
        files of the same steps). Returns the folder."""
        folder = self.path / "logs" / f"phase{phase}"
        if folder.exists():
            shutil.rmtree(folder)
        return folder

    # ---- stages -----------------------------------------------------------------------------------

    def finished(self) -> list[str]:
        """Finished stages, in order."""
        return [s for s in STAGES if (self.path / s / "stage.json").is_file()]

    def save_stage(self, stage: str, model: TD3, env: SebicVecEnv, record: dict[str, Any]) -> None:
        """Checkpoint ``stage``: model, buffer, RNG and env states, then ``stage.json`` (``record``)."""
        folder = self.path / stage
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "stage.json").unlink(missing_ok=True)
        model.save(folder / "model.zip")
        model.save_replay_buffer(folder / "buffer.pkl")
        envs = [e.get_state() for e in env.envs]
        # SB3's action noise draws from NumPy's legacy global generator, so its state is saved too.
        rng = {
            "python": random.getstate(),
            "numpy": np.random.get_state(),  # noqa: NPY002
            "torch": th.get_rng_state(),
            "envs": envs,
            "sim_seconds": env.sim_seconds,
        }
        with open(folder / "rng.pkl", "wb") as fh:
            pickle.dump(rng, fh)
        (folder / "stage.json").write_text(json.dumps(record, indent=1) + "\n")
        for other in STAGES:
            if other != stage:
                (self.path / other / "buffer.pkl").unlink(missing_ok=True)

    def resume(self, env: SebicVecEnv) -> tuple[TD3, list[PhaseResult], dict[str, Any] | None] | None:
        """Load the last finished stage into ``env``'s agent; ``None`` when nothing is finished.

        Returns ``(model, finished phase results, warm-start record or None)``.
        """
        done = self.finished()
        if not done:
            return None
        last = self.path / done[-1]
        if not (last / "buffer.pkl").is_file():
            raise ValueError(f"{last} has no buffer.pkl; the run cannot resume from it (delete {self.path})")
        model = TD3BC.load(last / "model.zip", env=env, device="cpu")
        model.load_replay_buffer(last / "buffer.pkl")
        with open(last / "rng.pkl", "rb") as fh:
            rng = pickle.load(fh)
        random.setstate(rng["python"])
        np.random.set_state(rng["numpy"])  # noqa: NPY002
        th.set_rng_state(rng["torch"])
        for e, state in zip(env.envs, rng["envs"], strict=True):
            e.set_state(state)
        env.sim_seconds = rng["sim_seconds"]
        env._reset_seeds()  # TD3.load re-seeded the env; its RNG states above are the ones to continue from
        results = [
            PhaseResult.from_dict(json.loads((self.path / s / "stage.json").read_text())["result"])
            for s in done
            if s != "warm"
        ]
        warm = None
        if "warm" in done:
            warm = json.loads((self.path / "warm" / "stage.json").read_text())["warm_start"]
        return model, results, warm

    # ---- logs and the result ----------------------------------------------------------------------

    def write_logs(self, results: list[PhaseResult]) -> None:
        """Rewrite ``episodes.csv`` and ``evaluations.csv`` from the finished phases."""
        with open(self.path / "episodes.csv", "w", newline="") as fh:
            writer = csv.DictWriter(fh, EPISODE_COLUMNS, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(ep for r in results for ep in r.episodes)
        with open(self.path / "evaluations.csv", "w", newline="") as fh:
            writer = csv.DictWriter(fh, EVALUATION_COLUMNS, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(ev for r in results for ev in r.evaluations)

    def finish(self, result: TrainingResult) -> Path | None:
        """Write ``training.json``; copy the last phase's best policy to ``policy.pt``; returns its path."""
        summary = result.summary()
        summary["config"] = self.config.to_dict()
        summary["profile"] = self.profile
        (self.path / "training.json").write_text(json.dumps(summary, indent=1) + "\n")
        if not result.phases:
            return None
        best = self.path / f"phase{result.phases[-1].phase}" / "best_policy.pt"
        if not best.is_file():
            return None
        target = self.path / "policy.pt"
        shutil.copyfile(best, target)
        meta = json.loads(best.with_suffix(".json").read_text())
        meta["training"] = {"config": self.config.to_dict(), "phases": [p.phase for p in result.phases]}
        meta["profile"] = self.profile
        target.with_suffix(".json").write_text(json.dumps(meta, indent=2) + "\n")
        return target
