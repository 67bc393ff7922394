"""Run directories: logs, checkpoints, and resuming exactly where an interrupted run stopped."""

from __future__ import annotations

import csv
import dataclasses
import json

import numpy as np
import pytest
import torch as th

from sebic.rl.policy import PolicyController
from sebic.rl.training import train_phases
from tests.rl.conftest import tiny_config


def _timeless(data):
    if isinstance(data, dict):
        return {k: _timeless(v) for k, v in data.items() if k != "seconds"}
    return data


def _params(result) -> list[th.Tensor]:
    return [p.detach().clone() for p in result.model.policy.parameters()]


def test_resumed_run_equals_the_uninterrupted_one(tmp_path):
    cfg = tiny_config()
    whole = train_phases(cfg, out_dir=tmp_path / "whole")
    first = train_phases(cfg, phases=(1,), out_dir=tmp_path / "resumed")  # "interrupted" after phase 1
    assert [p.phase for p in first.phases] == [1]
    resumed = train_phases(cfg, out_dir=tmp_path / "resumed")
    assert [p.phase for p in resumed.phases] == [1, 2, 3]
    assert _timeless(resumed.warm_start) == _timeless(json.loads(json.dumps(whole.warm_start)))
    for a, b in zip(whole.phases, resumed.phases, strict=True):
        assert a.episodes == b.episodes
        assert [e["mean_return"] for e in a.evaluations] == [e["mean_return"] for e in b.evaluations]
    for a, b in zip(_params(whole), _params(resumed), strict=True):
        assert th.equal(a, b)
    n = whole.model.replay_buffer.n_stored
    np.testing.assert_array_equal(whole.model.replay_buffer.rewards[:n], resumed.model.replay_buffer.rewards[:n])
    # the simulation share counts this call's strides only, as its wall time does: phases 2-3 here, none again
    assert 0 < resumed.sim_seconds < resumed.seconds
    again = train_phases(cfg, out_dir=tmp_path / "resumed")
    assert (
        again.sim_seconds == 0.0 and json.loads((tmp_path / "resumed" / "training.json").read_text())["sim_share"] == 0
    )


def test_run_directory_holds_logs_checkpoints_and_the_best_policy(tmp_path):
    cfg = tiny_config(caps=(60, 60, 60))
    result = train_phases(cfg, out_dir=tmp_path)
    for name in ("config.json", "training.json", "episodes.csv", "evaluations.csv", "policy.pt", "policy.json"):
        assert (tmp_path / name).is_file(), name
    for stage in ("warm", "phase1", "phase2", "phase3"):
        assert (tmp_path / stage / "stage.json").is_file()
    assert (tmp_path / "phase3" / "buffer.pkl").is_file() and not (tmp_path / "phase1" / "buffer.pkl").exists()
    for phase in (1, 2, 3):
        logs = tmp_path / "logs" / f"phase{phase}"
        assert (logs / "progress.csv").is_file() and any(logs.glob("events.out.tfevents.*"))
    with open(tmp_path / "episodes.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(result.episodes) > 0
    assert {int(r["phase"]) for r in rows} == {1, 2, 3}
    # the shipped file is the best evaluation of the last phase (start included)
    policy = PolicyController.load(result.best_policy)
    best = max(result.phases[-1].evaluations, key=lambda e: e["mean_return"] * e["strides"])
    assert policy.meta["evaluation"]["mean_return"] == pytest.approx(best["mean_return"])
    assert policy.meta["training"]["config"] == json.loads(json.dumps(cfg.to_dict()))
    summary = json.loads((tmp_path / "training.json").read_text())
    assert 0 < summary["sim_share"] < 1 and summary["parameters"] == 207_880
    for phase in (1, 2, 3):  # each phase's best names its profile, so `sebic evaluate --profile` takes it
        assert PolicyController.load(tmp_path / f"phase{phase}" / "best_policy.pt").meta["profile"] == "paper"


def test_a_run_directory_refuses_a_different_config(tmp_path):
    cfg = tiny_config(caps=(30, 30, 30))
    train_phases(cfg, phases=(1,), out_dir=tmp_path)
    with pytest.raises(ValueError, match="seed"):
        train_phases(dataclasses.replace(cfg, seed=5), out_dir=tmp_path)
    with pytest.raises(ValueError, match="phases"):
        train_phases(cfg, phases=(3, 1), out_dir=tmp_path)


def test_a_run_from_before_a_config_field_is_refused_with_a_hint(tmp_path):
    """A stored config without a field today's config has (an older sebic's run): refused, the field named,
    and resumable once the value it was trained with is written in."""
    cfg = tiny_config(caps=(30, 30, 30))
    train_phases(cfg, phases=(1,), out_dir=tmp_path)
    stored = tmp_path / "config.json"
    data = json.loads(stored.read_text())
    del data["config"]["env"]["failed_survival"]
    stored.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"config\.env\.failed_survival did not exist when it was trained"):
        train_phases(cfg, out_dir=tmp_path)
    data["config"]["env"]["failed_survival"] = "zero"
    stored.write_text(json.dumps(data))
    assert [p.phase for p in train_phases(cfg, out_dir=tmp_path).phases] == [1, 2, 3]
