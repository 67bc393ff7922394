"""The stability bound: a gait's own LQR loop must return from finite pushes (sebic.optim.recovery)."""

import dataclasses
import json
from importlib.resources import files

import numpy as np
import pytest

from sebic import profiles
from sebic.model import STATE_SCALE
from sebic.optim import BaselineOptions, optimise_gait
from sebic.optim.constrained import violations
from sebic.optim.design_variables import PASSIVE_BOUNDS, codesign_bounds
from sebic.optim.recovery import RecoveryBound


@pytest.fixture(scope="module")
def realisable() -> profiles.Profile:
    return profiles.load("realisable")


def _codesigned(prof: profiles.Profile, cap: float) -> tuple:
    """The shipped co-designed frontier's gait at ``cap`` (BW) on the branch from the survey: leg, s*, theta*."""
    data = json.loads(files("sebic.data").joinpath("frontier_realisable_codesign.json").read_text())
    row = next(r for r in data["rows"] if r["ok"] and r["branch"] == 1 and r["max_peak_bw"] == cap)
    leg = prof.leg.with_(passive=dataclasses.replace(prof.leg.passive, **row["passive"]))
    return leg, np.array(row["impact_state"]), np.array(row["theta"])


@pytest.mark.parametrize(
    ("field", "value"), [("radius", 0.0), ("radius", -1.0), ("horizon", 0), ("contraction", 1.0), ("contraction", 0)]
)
def test_bad_bounds_name_the_field(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=f"RecoveryBound.{field}"):
        RecoveryBound(**{field: value})


def test_the_pushes_move_one_entry_each_by_the_radius_in_state_scale_units() -> None:
    s = np.array([-1.0, 0.1, -6.0, -1.5, 4.0, 0.2])
    starts = RecoveryBound(radius=0.25).starts(s)
    assert starts.shape == (12, 6)
    delta = (starts - s) / STATE_SCALE
    np.testing.assert_allclose(delta[:6], 0.25 * np.eye(6), atol=1e-12)
    np.testing.assert_allclose(delta[6:], -0.25 * np.eye(6), atol=1e-12)


def test_the_default_gait_recovers_and_a_fragile_codesigned_gait_does_not(realisable: profiles.Profile) -> None:
    """docs/design.md: both loops are linearly stable, but only the default gait's returns from a push."""
    bound = RecoveryBound()
    base = realisable.baseline_gait()
    d = bound.distances(base.leg, base.impact_state, base.theta)
    assert np.all(d < 1e-3 * bound.radius)  # contracts well past the bound's tenth
    assert bound.violation(base.leg, base.impact_state, base.theta) is None
    leg, s, th = _codesigned(realisable, 8.0)
    d = bound.distances(leg, s, th)
    assert np.sum(np.isinf(d)) >= 10  # nearly every push makes the leg fall
    why = bound.violation(leg, s, th)
    assert why is not None and "of 12 pushes" in why and "fall" in why


def test_the_damper_floor_raises_only_the_dampers_lower_bounds() -> None:
    bounds = codesign_bounds(0.5)
    assert bounds["b_hip"] == (0.5, PASSIVE_BOUNDS["b_hip"][1]) and bounds["b_knee"] == (
        0.5,
        PASSIVE_BOUNDS["b_knee"][1],
    )
    assert {n: b for n, b in bounds.items() if not n.startswith("b_")} == {
        n: b for n, b in PASSIVE_BOUNDS.items() if not n.startswith("b_")
    }
    with pytest.raises(ValueError, match="min_damping"):
        codesign_bounds(-0.1)
    with pytest.raises(ValueError, match="min_damping"):
        codesign_bounds(1e3)


def test_options_refuse_a_damper_floor_without_a_codesigned_damper() -> None:
    with pytest.raises(ValueError, match="min_damping"):
        BaselineOptions(min_damping=0.5)
    with pytest.raises(ValueError, match="min_damping"):
        BaselineOptions(min_damping=0.5, recovery=RecoveryBound(), free_passive=("k_hip",))
    with pytest.raises(ValueError, match="recovery"):
        BaselineOptions(recovery=0.5)
    with pytest.raises(ValueError, match="simulator"):
        BaselineOptions(recovery=RecoveryBound(), method="collocation")


def test_a_floored_codesign_under_the_bound_keeps_both(realisable: profiles.Profile, tmp_path) -> None:
    """One SQP step that lowers the knee damper (it only dissipates) stops at the floor, and the
    gait it accepts recovers from every push."""
    base = realisable.baseline_gait()
    floor = base.leg.passive.b_knee - 0.5
    opts = realisable.gait.options(max_iter=1, free_passive=("b_knee",), min_damping=floor, recovery=RecoveryBound())
    g = optimise_gait(base.leg, opts, guess=(base.impact_state, base.theta))
    assert g.ok, g.message
    assert floor <= g.leg.passive.b_knee < base.leg.passive.b_knee
    assert g.metrics["effort"] < base.metrics["effort"]
    assert not violations(g.leg, g.impact_state, g.theta, opts.constraints, opts.max_peak_bw, opts.recovery)
    assert type(g).load(g.save(tmp_path / "gait.json")).options == opts  # the bound travels with the gait


def test_the_shipped_bounded_codesigned_gait_recovers_where_the_fixed_design_falls(
    realisable: profiles.Profile,
) -> None:
    """sebic/data/codesign_realisable_robust.json (``make baseline``): a fixed point of its own leg inside
    the profile's limits, dampers at or above its floor, meeting its bound; and, re-run here, its LQR
    recovers from the paper's forward 100 % BW, 0.1 s pulse, under which the fixed design's LQR falls
    (docs/design.md)."""
    from sebic.analysis.robustness import paper_cases
    from sebic.analysis.robustness.studies import run_pushes
    from sebic.optim import Gait

    gait = Gait.load(files("sebic.data").joinpath("codesign_realisable_robust.json"))
    assert gait.profile == "realisable" and gait.options.min_damping > 0 and gait.options.recovery is not None
    r = gait.leg.stride(gait.impact_state, gait.theta)
    assert r.ok and np.max(np.abs(r.impact_state - gait.impact_state)) <= 1e-6
    assert not realisable.gait.constraints().violations(gait.leg, gait.impact_state, gait.theta)
    assert min(gait.leg.passive.b_hip, gait.leg.passive.b_knee) >= gait.options.min_damping
    assert gait.options.recovery.violation(gait.leg, gait.impact_state, gait.theta) is None
    assert r.effort < realisable.baseline_gait().metrics["effort"]  # cheaper than the fixed design, too
    push = paper_cases(gait.leg.body_weight, 1)[0]
    assert push.key == "pulse_100bw_0.1s" and push.amplitude > 0
    (ours,) = run_pushes(["lqr"], [push], gait=gait)
    (fixed,) = run_pushes(["lqr"], [push], gait=realisable.baseline_gait())
    assert ours.survived and ours.recovery is not None and ours.recovery <= 10
    assert not fixed.survived
