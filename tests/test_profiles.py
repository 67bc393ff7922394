"""Profiles: the shipped ones are what they say, files load and fail clearly, artefacts are checked."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from sebic import profiles
from sebic.model import ActionBounds, ActuationParams, Leg
from sebic.optim import load_baseline


def test_shipped_profiles() -> None:
    assert profiles.available() == ("paper", "realisable")
    paper = profiles.load("paper")
    assert paper.leg == Leg() and paper.leg.actuation == ActuationParams()
    assert paper.gait.v_ref == 1.5 and paper.gait.stance_fraction == (0.0, 1.0) and math.isinf(paper.gait.max_friction)
    real = profiles.load("realisable")
    assert real.leg.actuation.model == "joint_torque"
    assert real.leg.actuation.bounds == ActionBounds.hardware()
    assert real.leg.with_(actuation=ActuationParams()) == Leg()  # only the actuation differs
    c = real.gait.constraints()
    assert c.stance_fraction == (0.3, 0.6) and c.max_friction == 0.8


def test_the_paper_profile_owns_the_shipped_baseline() -> None:
    gait = profiles.load("paper").baseline_gait()
    assert gait.leg == load_baseline().leg
    with pytest.raises(ValueError, match="ships no baseline"):
        dataclasses.replace(profiles.load("realisable"), baseline="").baseline_gait()


def test_the_realisable_baseline_is_a_constrained_fixed_point() -> None:
    """The shipped realisable gait, re-simulated: periodic, at 1.5 m/s, inside its limits and bounds."""
    p = profiles.load("realisable")
    gait = p.baseline_gait()
    assert gait.profile == "realisable" and gait.leg == p.leg
    r = p.leg.stride(gait.impact_state, gait.theta)
    assert r.ok and np.max(np.abs(r.impact_state - gait.impact_state)) <= 1e-8
    assert abs(r.mean_velocity - 1.5) <= 1.5e-4
    assert p.gait.constraints().violations(p.leg, gait.impact_state, gait.theta) == ()
    assert p.leg.actuation.bounds.contains(gait.theta)
    # open-loop unstable (|lambda| 1.22), stabilised by its stride feedback
    assert gait.max_multiplier > 1.0
    jac = p.leg.stride_jacobian(gait.impact_state, gait.theta)
    closed = jac.A + jac.B @ gait.lqr_gain
    assert np.max(np.abs(np.linalg.eigvals(closed))) < 1.0
    start = p.leg.stride(*p.gait.start())
    assert r.effort <= start.effort  # the SQP did not raise E_t from the cold start
    assert r.effort < 0.75 * 25.34  # below the optimum reached from the survey's gait (25.34)


def test_the_realisable_baseline_does_not_slip_at_a_finer_step() -> None:
    """Its ground friction demand stays at mu_slide with a quarter of the ground step: the limit is met
    by the stride, not by the sampling. (The optimum reached from the survey's gait reads 0.80 at the
    default step but 0.885 at a quarter of it: a loaded slip the coarse step misses.)"""
    import dataclasses

    p = profiles.load("realisable")
    gait = p.baseline_gait()
    fine = p.leg.with_(settings=dataclasses.replace(p.leg.settings, h_ground=p.leg.settings.h_ground / 4))
    r = fine.stride(gait.impact_state, gait.theta)
    assert r.ok and r.ground_friction <= 0.8 + 1e-9
    assert abs(r.effort - gait.metrics["effort"]) <= 1e-5 * gait.metrics["effort"]


@pytest.mark.parametrize(
    ("name", "gait_file"), [("paper", "baseline.json"), ("realisable", "gait_realisable_survey.json")]
)
def test_each_profile_ships_a_state_encoder_of_its_own_states(name: str, gait_file: str) -> None:
    """The encoder records its profile, was trained on the default 15,000 states (70 / 30) and codes the
    gait its policies train on inside its code box; its held-out reconstruction is the paper's quality."""
    from importlib import resources

    from sebic.optim import Gait
    from sebic.rl.encoder import StateEncoder

    enc = StateEncoder.load(profiles.load(name).encoder_path())
    assert enc.profile == name and enc.report is not None
    assert (enc.report.n_train, enc.report.n_eval, enc.report.seed) == (10_500, 4_500, 0)
    assert enc.report.eval_r2_mean >= 0.97 and enc.report.accuracy >= 0.97  # the paper: "97 % accuracy"
    gait = Gait.load(resources.files("sebic").joinpath("data", gait_file))
    code = enc.encode(gait.impact_state)
    assert np.all(code > enc.code_low.numpy()) and np.all(code < enc.code_high.numpy())
    scale = (enc.high - enc.low).numpy()
    assert np.max(np.abs(enc.reconstruct(gait.impact_state) - gait.impact_state) / scale) < 0.05
    with pytest.raises(FileNotFoundError, match="sebic encoder --profile x"):
        dataclasses.replace(profiles.load(name), name="x", encoder="").encoder_path()


def test_artefacts_of_another_profile_are_refused() -> None:
    real, paper = profiles.load("realisable"), profiles.load("paper")
    paper.check(None, "old.json")  # made before profiles: the paper's
    paper.check("paper", "x.json")
    with pytest.raises(ValueError, match=r"gait\.json belongs to profile 'paper', not to 'realisable'"):
        real.check("paper", "gait.json")


def test_profile_files(tmp_path: Path) -> None:
    good = tmp_path / "soft.toml"
    good.write_text('name = "soft"\n[leg.ground]\nstatic_penetration = 0.02\n[gait]\nv_ref = 1.2\n')
    p = profiles.load(good)
    assert p.name == "soft" and p.leg.ground.static_penetration == 0.02 and p.gait.v_ref == 1.2
    assert profiles.load(str(good)) == p
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\n[leg.ground]\nstiffnes = 3\n')
    with pytest.raises(ValueError, match=r"bad\.toml.*unknown field.*stiffnes"):
        profiles.load(bad)
    bad.write_text('name = "bad"\n[gait]\nv_ref = -1\n')
    with pytest.raises(ValueError, match=r"bad\.toml.*v_ref must be positive"):
        profiles.load(bad)
    with pytest.raises(ValueError, match="unknown profile 'fast'; shipped: paper, realisable"):
        profiles.load("fast")
    with pytest.raises(ValueError, match="no such file"):
        profiles.load(tmp_path / "missing.toml")


def test_a_scenario_takes_the_profile_for_what_it_does_not_set(tmp_path: Path) -> None:
    from sebic.model.scenario import load_scenario

    path = tmp_path / "drop.toml"
    path.write_text('kind = "drop"\n[ground]\nmu_slide = 0.7\n')
    real = profiles.load("realisable")
    sc = load_scenario(path, base=real.leg)
    assert sc.actuation == real.leg.actuation and sc.ground.mu_slide == 0.7  # the file's own value wins
    assert load_scenario(path).actuation == ActuationParams()  # no base: sebic's defaults
