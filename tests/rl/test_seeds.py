"""Multi-seed training: one run directory per seed, resuming as an uninterrupted run, bit-for-bit seeds."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch as th

import sebic.rl.seeds as seeds_module
from sebic.control.controllers import Feedback
from sebic.control.evaluation import evaluate_controller
from sebic.optim import load_baseline
from sebic.rl.policy import PolicyController
from sebic.rl.seeds import AGGREGATE, SUMMARY, check_seeds, seed_config, seed_dir, train_seeds
from sebic.rl.training import train_phases
from sebic.rl.warm_start import WarmStartConfig
from tests.rl.conftest import tiny_config


def _config():
    cfg = tiny_config(caps=(30, 30, 30))
    return dataclasses.replace(cfg, warm_start=WarmStartConfig(demo_strides=200, critic_steps=20), eval_every=30)


def _timeless(data):
    if isinstance(data, dict):
        return {k: _timeless(v) for k, v in data.items() if k != "seconds"}
    if isinstance(data, list):
        return [_timeless(v) for v in data]
    return data


def _params(path) -> list[th.Tensor]:
    return list(PolicyController.load(path).policy.state_dict().values())


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    """Seeds 0 and 1 uninterrupted, in two worker processes."""
    out = tmp_path_factory.mktemp("seeds") / "whole"
    return out, train_seeds(_config(), (1, 0), out, n_jobs=2)


def test_each_seed_is_a_run_directory_and_seeds_json_gathers_them(whole):
    out, agg = whole
    assert agg["seeds"] == [0, 1] and [s["seed"] for s in agg["summaries"]] == [0, 1]
    assert json.loads((out / AGGREGATE).read_text()) == json.loads(json.dumps(agg))
    for s in agg["summaries"]:
        folder = seed_dir(out, s["seed"])
        assert json.loads((folder / SUMMARY).read_text()) == s
        stored = json.loads((folder / "config.json").read_text())["config"]
        assert stored["seed"] == s["seed"] and stored["torch_threads"] == 1
        meta = json.loads((folder / "policy.json").read_text())
        assert s["final"]["mean_return"] == meta["evaluation"]["mean_return"]
        assert s["final"]["ground_friction_demand"] == meta["evaluation"]["ground_friction_demand"]
        # the curve: every periodic evaluation of every phase (start, every 30 strides, end)
        assert [(e["phase"], e["end"]) for e in s["curve"]] == [(1, 0), (1, 30), (2, 30), (2, 60), (3, 60), (3, 90)]
    a, b = agg["summaries"]
    assert a["curve"][1:] != b["curve"][1:], "two seeds train differently"
    stats = agg["statistics"]
    assert stats["survival"] is None
    values = [s["final"]["effort"] for s in agg["summaries"]]
    assert stats["effort"]["values"] == values and stats["effort"]["iqm"] == pytest.approx(sum(values) / 2)
    # the warm-start measure: demonstrations plus agent strides to 95 % of the LQR's phase-3 return
    lqr = evaluate_controller(Feedback(load_baseline().controller()), 100, gait=load_baseline(), weights=3)
    assert agg["baseline_return"] == pytest.approx(float(np.mean(lqr.returns)), rel=1e-12)
    for s in agg["summaries"]:
        reached = [e for e in s["curve"] if e["phase3_return"] >= 0.95 * agg["baseline_return"]]
        expected = s["demo_strides"] + reached[0]["end"] if reached else None
        assert s["final"]["strides_to_95"] == expected and s["demo_strides"] == 30  # capped at the phase caps
        first = s["curve"][0]
        assert first["phase"] == 1 and first["phase3_return"] != first["mean_return"]  # phase 3's weights
        # the wall time: the phases' and the whole warm start's (demonstrations, cloning, critic warm-up)
        log = json.loads((seed_dir(out, s["seed"]) / "training.json").read_text())
        warm = log["warm_start"]
        parts = [p["seconds"] for p in log["phases"]]
        parts += [warm[k]["seconds"] for k in ("demonstrations", "clone", "critic")]
        assert warm["critic"]["seconds"] > 0 and s["seconds"] == pytest.approx(sum(parts), rel=1e-12)


def test_a_seed_reproduces_the_single_run_bit_for_bit(whole, tmp_path):
    out, agg = whole
    single = train_phases(seed_config(_config(), 1), out_dir=tmp_path / "single")
    target = 0.95 * agg["baseline_return"]
    assert _timeless(seeds_module.seed_summary(single, 1, "paper", target)) == _timeless(agg["summaries"][1])
    for x, y in zip(_params(single.best_policy), _params(seed_dir(out, 1) / "policy.pt"), strict=True):
        assert th.equal(x, y)


def test_an_interrupted_multi_seed_run_resumes_to_the_uninterrupted_one(whole, tmp_path, monkeypatch):
    out, agg = whole
    real = seeds_module.train_phases

    def killed_in_seed_1(config, **kwargs):
        if config.seed == 1:  # seed 0 finished; seed 1 killed after its phase 1
            real(config, **{**kwargs, "phases": (1,)})
            raise KeyboardInterrupt
        return real(config, **kwargs)

    monkeypatch.setattr(seeds_module, "train_phases", killed_in_seed_1)
    with pytest.raises(KeyboardInterrupt):
        train_seeds(_config(), (0, 1), tmp_path, n_jobs=1)
    assert (seed_dir(tmp_path, 0) / SUMMARY).is_file() and not (seed_dir(tmp_path, 1) / SUMMARY).exists()
    assert not (tmp_path / AGGREGATE).exists()
    monkeypatch.setattr(seeds_module, "train_phases", real)
    resumed = train_seeds(_config(), (0, 1), tmp_path, n_jobs=1)
    assert _timeless(resumed) == _timeless(json.loads(json.dumps(agg)))
    for seed in (0, 1):
        mine, theirs = seed_dir(out, seed) / "policy.pt", seed_dir(tmp_path, seed) / "policy.pt"
        for x, y in zip(_params(mine), _params(theirs), strict=True):
            assert th.equal(x, y)


@pytest.mark.parametrize(
    ("seeds", "message"),
    [((), "non-empty"), ((0, -1), "non-negative"), ((1, 2, 1), "repeat"), ((True,), "non-negative"), ("01", "seq")],
)
def test_bad_seeds_are_refused_before_anything_is_written(seeds, message, tmp_path):
    with pytest.raises(ValueError, match=message):
        train_seeds(_config(), seeds, tmp_path / "run")
    assert not (tmp_path / "run").exists()
    assert check_seeds([4, 0, 2]) == (0, 2, 4)
