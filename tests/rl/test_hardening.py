"""Hardening of training inputs: bounded configs, nothing written before validation, the run lock,
one TensorBoard file per phase after a resume, gait files checked as gaits, --strides bounding the warm start."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from sebic.optim import Gait, load_baseline, validate_gait
from sebic.rl.checkpoints import RunDirectory
from sebic.rl.config import MEMORY_CAP_ENV, TRANSITION_BYTES, TrainingConfig
from sebic.rl.env import EnvConfig, SebicEnv
from sebic.rl.training import _PhaseCallback, train_phases
from tests.rl.conftest import tiny_config

# ---- 1. bounded configs ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "field"),
    [({"n_envs": 100_000}, "n_envs"), ({"eval_strides": 100_000_000}, "eval_strides")],
)
def test_sizes_are_bounded(changes, field):
    with pytest.raises(ValueError, match=f"TrainingConfig.{field} must be at most"):
        TrainingConfig(**changes)


def test_the_replay_buffer_estimate_is_refused_above_the_cap(monkeypatch):
    with pytest.raises(ValueError, match=r"buffer_size = 100000000000 .* GiB .* above the cap"):
        TrainingConfig(buffer_size=100_000_000_000)
    cfg = TrainingConfig(buffer_size=1000, n_envs=4)
    assert cfg.memory_bytes() == 1000 * TRANSITION_BYTES + 4 * cfg.env.visited_capacity * 48
    monkeypatch.setenv(MEMORY_CAP_ENV, str(cfg.memory_bytes() - 1))
    with pytest.raises(ValueError, match="above the cap"):
        TrainingConfig(buffer_size=1000, n_envs=4)
    monkeypatch.setenv(MEMORY_CAP_ENV, str(cfg.memory_bytes()))
    TrainingConfig(buffer_size=1000, n_envs=4)


def test_env_sizes_are_bounded():
    with pytest.raises(ValueError, match="EnvConfig.max_strides must be at most"):
        EnvConfig(max_strides=10**9)
    with pytest.raises(ValueError, match="EnvConfig.visited_capacity must be at most"):
        EnvConfig(visited_capacity=10**9)


# ---- 3. gait files are checked as gaits -------------------------------------------------------------


@pytest.fixture(scope="module")
def baseline_data():
    return load_baseline().to_dict()


def _write(tmp_path, data, name="gait.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda d: [d], "must hold a JSON object, got a list"),
        (lambda d: {**d, "ok": "false"}, "field 'ok' must be a JSON boolean"),
        (lambda d: {k: v for k, v in d.items() if k != "impact_state"}, "field 'impact_state' is missing"),
        (lambda d: {k: v for k, v in d.items() if k != "leg"}, "field 'leg' is missing"),
        (lambda d: {**d, "theta": [*d["theta"][:5], "1"]}, "field 'theta'"),
        (lambda d: {**d, "impact_state": d["impact_state"][:5]}, "field 'impact_state' must be a finite array"),
        (lambda d: {**d, "lqr_gain": [[1.0] * 6] * 5}, "field 'lqr_gain'"),
        (lambda d: {**d, "leg": {**d["leg"], "leg": {**d["leg"]["leg"], "m1": -1}}}, "field 'leg.leg'"),
    ],
)
def test_ill_formed_gait_files_name_the_file_and_field(tmp_path, baseline_data, edit, match):
    path = _write(tmp_path, edit(json.loads(json.dumps(baseline_data))))
    with pytest.raises(ValueError, match=match) as info:
        Gait.load(path)
    assert str(path) in str(info.value)


def test_nan_in_a_gait_file_is_refused(tmp_path, baseline_data):
    text = json.dumps(baseline_data).replace(str(baseline_data["theta"][0]), "NaN", 1)
    path = tmp_path / "nan.json"
    path.write_text(text)
    with pytest.raises(ValueError, match="field 'theta' must be a finite array"):
        Gait.load(path)


def test_validate_gait_resimulates_the_fixed_point(baseline_data):
    gait = load_baseline()
    assert validate_gait(gait) < 1e-9
    off = dataclasses.replace(gait, impact_state=gait.impact_state + np.array([0, 0, 0, 0, 0.01, 0]))
    with pytest.raises(ValueError, match=r"residual max \|S\(s\*\) - s\*\| = [0-9.e-]+ > 1e-06"):
        validate_gait(off)
    outside = dataclasses.replace(gait, theta=gait.theta * np.array([1, 1, -1, 1, 1, 1]))
    with pytest.raises(ValueError, match="sigma_x"):
        validate_gait(outside)
    with pytest.raises(ValueError, match="not an ok gait"):
        validate_gait(dataclasses.replace(gait, ok=False, message="failed"))


# ---- 2. nothing is written before validation; the lock; one event file per phase ---------------------


def test_an_invalid_gait_leaves_no_directory(tmp_path):
    gait = load_baseline()
    bad = dataclasses.replace(gait, impact_state=gait.impact_state + 0.05)
    out = tmp_path / "run"
    with pytest.raises(ValueError, match="residual"):
        train_phases(tiny_config(), phases=(1,), gait=bad, out_dir=out)
    assert not out.exists()
    nan = dataclasses.replace(gait, impact_state=np.full(6, np.nan))
    with pytest.raises(ValueError, match="finite"):
        train_phases(tiny_config(), phases=(1,), gait=nan, out_dir=out)
    with pytest.raises(FileNotFoundError, match="encoder"):
        train_phases(dataclasses.replace(tiny_config(), encoder=str(tmp_path / "none.pt")), out_dir=out)
    (tmp_path / "junk.pt").write_bytes(b"not a torch file")
    with pytest.raises(ValueError, match="not a state encoder file"):
        train_phases(dataclasses.replace(tiny_config(), encoder=str(tmp_path / "junk.pt")), out_dir=out)
    assert not out.exists()
    # an existing, empty out_dir stays empty
    out.mkdir()
    with pytest.raises(ValueError, match="residual"):
        train_phases(tiny_config(), phases=(1,), gait=bad, out_dir=out)
    assert list(out.iterdir()) == []


def test_a_locked_run_directory_is_refused(tmp_path):
    cfg, gait = tiny_config(), load_baseline()
    with RunDirectory(tmp_path, cfg, (1,), gait):
        # flock locks belong to an open file description: a second RunDirectory here conflicts too
        with pytest.raises(ValueError, match=rf"run directory {tmp_path} is in use by process {os.getpid()}"):
            RunDirectory(tmp_path, cfg, (1,), gait)
        # ... and so does another process
        code = textwrap.dedent(
            f"""
            from sebic.optim import load_baseline
            from sebic.rl.checkpoints import RunDirectory
            from tests.rl.conftest import tiny_config
            try:
                RunDirectory({str(tmp_path)!r}, tiny_config(), (1,), load_baseline())
            except ValueError as exc:
                print(exc)
            """
        )
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([os.getcwd(), os.environ.get("PYTHONPATH", "")])}
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
        assert f"is in use by process {os.getpid()}" in out.stdout
    RunDirectory(tmp_path, cfg, (1,), gait).close()  # released


def test_config_json_is_written_atomically(tmp_path):
    RunDirectory(tmp_path, tiny_config(), (1,), load_baseline()).close()
    assert json.loads((tmp_path / "config.json").read_text())["config"]["seed"] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [".lock", "config.json"]


def test_a_resumed_phase_keeps_one_event_file(tmp_path, monkeypatch):
    cfg = tiny_config(warm=False, caps=(40, 40, 40))
    train_phases(cfg, phases=(1,), out_dir=tmp_path)
    original = _PhaseCallback._on_step

    def interrupted(self):
        if self.phase == 2 and self.strides >= 20:
            raise KeyboardInterrupt
        return original(self)

    monkeypatch.setattr(_PhaseCallback, "_on_step", interrupted)
    with pytest.raises(KeyboardInterrupt):
        train_phases(cfg, phases=(1, 2), out_dir=tmp_path)
    assert len(list((tmp_path / "logs" / "phase2").glob("events.out.tfevents.*"))) == 1
    monkeypatch.setattr(_PhaseCallback, "_on_step", original)
    train_phases(cfg, phases=(1, 2), out_dir=tmp_path)  # the lock was released by the interrupted call
    assert len(list((tmp_path / "logs" / "phase2").glob("events.out.tfevents.*"))) == 1
    assert len(list((tmp_path / "logs" / "phase1").glob("events.out.tfevents.*"))) == 1


# ---- 7. --strides bounds the warm start too --------------------------------------------------------


def test_phase_caps_bound_the_demonstrations(tmp_path):
    cfg = tiny_config(caps=(40, 30, 30))  # 400 demonstration strides requested
    result = train_phases(cfg, phases=(1,), out_dir=tmp_path)
    assert result.warm_start["demonstrations"]["strides"] == 40
    summary = json.loads((tmp_path / "training.json").read_text())
    assert summary["limits"] == {"phase_max_strides": {"1": 40}, "demo_strides_requested": 400, "demo_strides_cap": 40}


def test_the_env_still_refuses_failed_gaits():
    with pytest.raises(ValueError, match="ok"):
        SebicEnv(gait=dataclasses.replace(load_baseline(), ok="false"))
