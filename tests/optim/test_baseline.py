"""The baseline pipeline and the shipped default gait."""

import numpy as np
import pytest
from typer.testing import CliRunner

from sebic.cli import app
from sebic.model import ActuationParams, Leg
from sebic.optim import BaselineOptions, Gait, load_baseline, optimise_gait, simulate_strides
from sebic.optim.baseline import DEFAULT_GUESS, stride_metrics


@pytest.fixture(scope="module")
def shipped() -> Gait:
    return load_baseline()


@pytest.fixture(scope="module")
def resolved() -> Gait:
    return optimise_gait()


def test_shipped_baseline_is_a_fixed_point_of_the_simulator(shipped):
    assert shipped.ok
    r = shipped.leg.stride(shipped.impact_state, shipped.theta)
    assert r.ok
    assert np.max(np.abs(r.impact_state - shipped.impact_state)) <= 1e-6
    assert r.mean_velocity == pytest.approx(shipped.options.v_ref, rel=5e-3)
    assert r.int_hip_surface == 0.0  # R_s = 2
    assert shipped.leg.actuation.bounds.contains(shipped.theta)
    assert r.effort == pytest.approx(shipped.metrics["effort"], rel=1e-9)


def test_stride_metrics_name_both_force_families(shipped):
    """The contact force (ground + pulses, the shipped numbers) beside the ground's alone."""
    m = stride_metrics(shipped.leg, shipped.impact_state, shipped.theta)
    for key in ("peak_grf_bw", "peak_friction", "stance_fraction", "effort"):
        assert m[key] == pytest.approx(shipped.metrics[key], rel=1e-9), key
    # The pulse presses the planted foot down: the ground alone carries far less than the contact.
    assert 10.0 < m["peak_ground_bw"] < m["peak_grf_bw"] / 2
    # The foot slides at mu_slide under load; no loaded slip, so the demand stops there.
    assert m["ground_friction"] == pytest.approx(shipped.leg.ground.mu_slide, abs=1e-9)
    assert 0.5 * m["stance_fraction"] < m["bearing_fraction"] < m["stance_fraction"]


def test_resolving_reproduces_the_shipped_baseline(shipped, resolved):
    assert resolved.ok
    assert resolved.metrics["effort"] == pytest.approx(shipped.metrics["effort"], rel=1e-6)
    np.testing.assert_allclose(resolved.impact_state, shipped.impact_state, atol=1e-6)
    np.testing.assert_allclose(resolved.theta / shipped.theta, 1.0, atol=1e-6)


def test_the_optimum_lowers_effort_along_the_fixed_point_family(resolved):
    history = resolved.polish["effort_history"]
    assert history[-1] < 0.9 * history[0]
    assert all(b < a for a, b in zip(history, history[1:], strict=False))


def test_multipliers_are_the_eigenvalues_of_a_finite_difference_jacobian(shipped):
    fd = shipped.leg.stride_jacobian(shipped.impact_state, shipped.theta, method="fd", rel_step=1e-6)
    eig = np.sort(np.abs(np.linalg.eigvals(fd.A)))[::-1]
    np.testing.assert_allclose(np.sort(np.abs(shipped.multipliers))[::-1], eig, atol=1e-4)


def test_lqr_feedback_returns_to_the_gait_faster_than_the_open_loop(shipped):
    ctrl = shipped.controller()
    leg = shipped.leg
    delta = np.array([0.02, -0.02, 0.2, -0.2, 0.05, 0.05])
    closed = simulate_strides(leg, shipped.impact_state + delta, ctrl, 12)
    opened = simulate_strides(leg, shipped.impact_state + delta, shipped.theta, 12)
    assert all(r.ok for r in closed) and len(closed) == 12
    d_closed = np.max(np.abs(closed[-1].impact_state - shipped.impact_state))
    d_open = np.max(np.abs(opened[-1].impact_state - shipped.impact_state)) if opened[-1].ok else np.inf
    assert d_closed < 1e-3
    assert d_closed < d_open


def test_json_round_trip(shipped, tmp_path):
    again = Gait.load(shipped.save(tmp_path / "g.json"))
    np.testing.assert_array_equal(again.impact_state, shipped.impact_state)
    np.testing.assert_array_equal(again.lqr_gain, shipped.lqr_gain)
    np.testing.assert_array_equal(again.multipliers, shipped.multipliers)
    assert again.leg == shipped.leg and again.options == shipped.options


def test_warm_started_resolve_at_another_speed(shipped):
    g = optimise_gait(options=BaselineOptions(v_ref=1.6, max_iter=3), guess=(shipped.impact_state, shipped.theta))
    assert g.ok
    assert g.metrics["mean_velocity"] == pytest.approx(1.6, rel=1e-6)


def test_a_failed_search_is_a_status_and_is_never_written(tmp_path):
    leg = Leg(actuation=ActuationParams(model="joint_torque"))  # the external model's gait does not hop with it
    g = optimise_gait(leg, BaselineOptions(max_iter=2), guess=DEFAULT_GUESS)
    assert not g.ok and "no gait" in g.message
    with pytest.raises(ValueError, match="failed gait"):
        g.save(tmp_path / "bad.json")
    out = tmp_path / "cli.json"
    args = ["optimise", "--actuation", "joint_torque", "--vref", "20", "--out", str(out), "--quiet"]
    result = CliRunner().invoke(app, args)  # from the survey's joint-torque gait: 20 m/s is out of reach
    assert result.exit_code == 1
    assert not out.exists()


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="v_ref"):
        BaselineOptions(v_ref=-1.0)
    with pytest.raises(ValueError, match="method"):
        BaselineOptions(method="magic")
    result = CliRunner().invoke(app, ["optimise", "--bounds", "tight"])
    assert result.exit_code == 2 and "bounds" in result.output


def test_gait_with_numpy_scalars_in_its_records_saves(shipped, tmp_path):
    from dataclasses import replace

    g = replace(shipped, polish={**shipped.polish, "ok": np.True_, "residual": np.float64(1e-12)})
    again = Gait.load(g.save(tmp_path / "np.json"))
    assert again.polish["ok"] is True and again.polish["residual"] == 1e-12


@pytest.mark.parametrize(
    "name", ["baseline.json", "baseline_realisable.json", "gait_realisable_capped.json", "gait_realisable_survey.json"]
)
def test_every_shipped_gait_records_what_its_stride_measures(name):
    """The stored metrics of each shipped gait equal a fresh stride's; the realisable baseline meets
    the realisable limits. The survey gait does not: its foot slips out of sticking just under the
    force floor, where the ground friction demand at the floor crossing is 0.895."""
    from importlib.resources import files

    from sebic import profiles

    gait = Gait.load(files("sebic.data").joinpath(name))
    fresh = stride_metrics(gait.leg, gait.impact_state, gait.theta)
    for key, value in fresh.items():
        if isinstance(value, float):
            assert gait.metrics[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
    if gait.profile == "realisable":
        prof = profiles.load("realisable")
        broken = prof.gait.constraints().violations(gait.leg, gait.impact_state, gait.theta)
        if name in ("baseline_realisable.json", "gait_realisable_capped.json"):
            assert broken == ()
        else:
            assert broken == ("ground friction demand 0.8953 above 0.8",)
            r = gait.leg.stride(gait.impact_state, gait.theta)
            floor = gait.leg.settings.grf_floor * gait.leg.body_weight
            assert 0.9 * floor < r.slip_load < floor and r.stick_friction == pytest.approx(r.ground_friction)


def test_the_capped_gait_is_what_its_command_finds(tmp_path):
    """``sebic optimise --profile realisable --max-peak-bw 23.5`` (make baseline) from the profile's start:
    the shipped capped gait, its ground-only peak at the cap, E_t above the uncapped baseline's."""
    from importlib.resources import files

    shipped = Gait.load(files("sebic.data").joinpath("gait_realisable_capped.json"))
    out = tmp_path / "capped.json"
    args = [
        "optimise",
        "--profile",
        "realisable",
        "--max-peak-bw",
        "23.5",
        "--out",
        str(out),
        "--no-figures",
        "--quiet",
    ]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    again = Gait.load(out)
    assert again.options.max_peak_bw == 23.5 and again.profile == "realisable"
    assert again.metrics["peak_ground_bw"] <= 23.5 + 1e-9
    assert again.metrics["effort"] == pytest.approx(shipped.metrics["effort"], rel=1e-9)
    np.testing.assert_allclose(again.impact_state, shipped.impact_state, rtol=0, atol=1e-9)
    baseline = Gait.load(files("sebic.data").joinpath("baseline_realisable.json"))
    assert again.metrics["effort"] > baseline.metrics["effort"]
