"""The realisable leg on a ground of static friction 0.8 (``examples/realisable_mu08.toml``): the
paper's claim that mu_s >= 0.8 suffices, as a profile whose friction limit holds by physics."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from sebic import profiles
from sebic.cli import app
from sebic.model import STATE_SCALE
from sebic.optim import Gait

PROFILE = Path(__file__).resolve().parents[1] / "examples" / "realisable_mu08.toml"


@pytest.fixture(scope="module")
def mu08() -> profiles.Profile:
    return profiles.load(PROFILE)


def test_the_profile_is_the_realisable_one_but_for_static_friction(mu08):
    real = profiles.load("realisable")
    assert mu08.name == "realisable-mu08"
    assert mu08.leg.ground.mu_stick == 0.8 == mu08.leg.ground.mu_slide
    assert real.leg.ground.mu_stick == 0.9
    assert mu08.leg.with_(ground=real.leg.ground) == real.leg
    assert mu08.gait == real.gait


def test_its_gait_is_what_its_command_finds_and_the_realisable_baseline_moved_little(mu08, tmp_path):
    """``sebic optimise --profile examples/realisable_mu08.toml`` from the profile's start gives the
    shipped ``gait_realisable_mu08.json``; the realisable baseline, which never asks its loaded
    stance for more than the sliding friction, is within 1e-4 of it (impact state) and 2e-4 N s/m
    (E_t)."""
    out = tmp_path / "mu08.json"
    args = ["optimise", "--profile", str(PROFILE), "--out", str(out), "--no-figures", "--quiet"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    again, shipped = Gait.load(out), mu08.baseline_gait()
    assert again.profile == shipped.profile == "realisable-mu08"
    assert again.metrics["effort"] == pytest.approx(shipped.metrics["effort"], rel=1e-9)
    np.testing.assert_allclose(again.impact_state, shipped.impact_state, rtol=0, atol=1e-9)
    assert mu08.gait.constraints().violations(shipped.leg, shipped.impact_state, shipped.theta) == ()
    base = Gait.load(files("sebic.data").joinpath("baseline_realisable.json"))
    assert np.max(np.abs(shipped.impact_state - base.impact_state)) < 1e-4
    assert abs(shipped.metrics["effort"] - base.metrics["effort"]) < 2e-4


def test_the_ground_never_demands_more_than_its_static_friction(mu08):
    """From 40 touchdowns perturbed by up to half the state scale, under the baseline's LQR: on the
    realisable ground (mu_stick 0.9) more than a third of the strides slip out of sticking under
    load at a demand of 0.9; on this ground no stride's ground demand exceeds 0.8 (to rounding)."""
    real = profiles.load("realisable")
    gait = real.baseline_gait()
    K = gait.controller()
    rng = np.random.default_rng(0)
    starts = gait.impact_state + 0.5 * STATE_SCALE * rng.uniform(-1, 1, (40, 6))
    demand = {}
    for name, prof in (("mu08", mu08), ("realisable", real)):
        actions = np.array([prof.leg.actuation.bounds.clip(K.action(s)) for s in starts])
        runs = prof.leg.strides(starts, actions)
        assert all(r.ok for r in runs)
        demand[name] = np.array([r.ground_friction for r in runs])
    assert np.max(demand["mu08"]) <= 0.8 + 1e-6
    assert np.sum(demand["realisable"] > 0.8 + 1e-6) > 40 / 3
    assert np.max(demand["realisable"]) == pytest.approx(0.9, abs=1e-6)


def test_its_artefacts_are_not_the_realisable_profiles(mu08):
    real = profiles.load("realisable")
    with pytest.raises(ValueError, match="belongs to profile 'realisable-mu08', not to 'realisable'"):
        real.check(mu08.baseline_gait().profile, "gait_realisable_mu08.json")


def test_the_shipped_seed_study_trained_on_this_ground_within_its_friction():
    """``seeds_realisable_mu08.json`` (make seeds-variants): five seeds on this profile with slips simulated,
    warm-started from its baseline; every final policy's ground friction demand is at most 0.8, with
    no episode limit to keep it there."""
    from sebic.report import shipped

    study = shipped.load_seed_variants("realisable")["static friction 0.8"]
    assert study["profile"] == "realisable-mu08" and study["config"]["env"]["max_friction"] == 1.0
    finals = [s["final"] for s in study["summaries"]]
    assert [s["seed"] for s in study["summaries"]] == [0, 1, 2, 3, 4]
    assert all(f["ground_friction_demand"] <= 0.8 + 1e-6 and f["termination"] is None for f in finals)
    met = [all(f["targets"].values()) for f in finals]
    assert met == [abs(f["velocity_error"]) <= 0.05 for f in finals]  # the speed is the only target missed


def test_the_fast_learners_study_is_the_fast_learner_on_this_ground():
    """``seeds_realisable_mu08_fast.json``: the same profile and episode rule with the fast learner's
    16 sub-envs, 4 gradient steps per batched step and batches of 512; friction within 0.8 on every seed."""
    from sebic.report import shipped

    variants = shipped.load_seed_variants("realisable")
    fast, plain = variants["static friction 0.8, fast learner"], variants["static friction 0.8"]
    config = fast["config"]
    assert fast["profile"] == "realisable-mu08" and config["env"] == plain["config"]["env"]
    assert (config["n_envs"], config["updates_per_step"], config["batch_size"]) == (16, 4, 512)
    assert all(s["final"]["ground_friction_demand"] <= 0.8 + 1e-6 for s in fast["summaries"])


def test_the_residual_study_is_the_fast_learner_correcting_the_lqr_on_this_ground():
    """``seeds_realisable_mu08_residual.json``: the fast learner's study on this ground with the action a
    correction of at most 0.25 to the baseline's LQR (``EnvConfig.residual``); all else as the fast one."""
    from sebic.report import shipped

    variants = shipped.load_seed_variants("realisable")
    res, fast = variants["static friction 0.8, residual on the LQR"], variants["static friction 0.8, fast learner"]
    env, fast_env = dict(res["config"]["env"]), dict(fast["config"]["env"])
    assert res["profile"] == "realisable-mu08" and env.pop("residual") == 0.25 and fast_env.pop("residual", 0.0) == 0
    assert env == fast_env and {k: v for k, v in res["config"].items() if k != "env"} == {
        k: v for k, v in fast["config"].items() if k != "env"
    }
    finals = [s["final"] for s in res["summaries"]]
    assert [s["seed"] for s in res["summaries"]] == [0, 1, 2, 3, 4]
    assert all(f["ground_friction_demand"] <= 0.8 + 1e-6 and f["termination"] is None for f in finals)


def test_the_short_warm_start_residual_keeps_every_target_from_its_1008_demonstrations():
    """``seeds_realisable_mu08_residual_short.json``: the residual study with 1,000 demonstrations
    (1,008, whole batches of the 16 sub-envs) and phase 1 skipped. On every seed phase 1 is skipped,
    the clone's first evaluation already earns 95 % of the baseline's phase-3 return, so the measure is
    the demonstrations (recomputed from the curve), and the final policy meets the three targets at a
    ground friction demand of at most 0.8."""
    from sebic.report import shipped
    from sebic.rl.seed_statistics import strides_to_return

    variants = shipped.load_seed_variants("realisable")
    short, res = (
        variants["static friction 0.8, the default"],
        variants["static friction 0.8, residual on the LQR"],
    )
    assert short["config"]["warm_start"] == {
        **res["config"]["warm_start"],
        "demo_strides": 1000,
        "skip_held_phase1": True,
    }
    assert {k: v for k, v in short["config"].items() if k != "warm_start"} == {
        k: v for k, v in res["config"].items() if k != "warm_start"
    }
    assert [s["seed"] for s in short["summaries"]] == [0, 1, 2, 3, 4]
    for s in short["summaries"]:
        f = s["final"]
        assert s["phases"][0] == {"phase": 1, "strides": 0, "plateau": False}
        assert f["strides_to_95"] == strides_to_return(s, 0.95 * short["baseline_return"]) == s["demo_strides"] == 1008
        assert all(f["targets"].values()) and f["termination"] is None
        assert f["ground_friction_demand"] <= 0.8 + 1e-6
