"""The constrained SQP on the fixed-point family: feasible fixed points, lower E_t, infeasibility reported."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from sebic import profiles
from sebic.optim import BaselineOptions, constrained
from sebic.optim.baseline import default_start
from sebic.optim.constrained import optimise_constrained, violations
from sebic.optim.fixed_point import polish_fixed_point
from sebic.optim.gait_search import GaitConstraints


@pytest.fixture(scope="module")
def realisable() -> profiles.Profile:
    return profiles.load("realisable")


def test_descends_while_keeping_every_constraint(realisable: profiles.Profile) -> None:
    """From the survey's gait for this leg (the profile's own start is already its optimum)."""
    leg, spec = realisable.leg, realisable.gait
    s0, th0 = default_start(leg)
    start = leg.stride(s0, th0)
    res = optimise_constrained(leg, s0, th0, v_ref=1.5, constraints=spec.constraints(), max_iter=2)
    assert res.ok and res.violations == (), res.message
    fp = res.gait
    r = leg.stride(fp.impact_state, fp.theta)  # a fresh stride of the simulator
    assert r.ok and np.max(np.abs(r.impact_state - fp.impact_state)) <= 1e-8
    assert abs(r.mean_velocity - 1.5) <= 1.5e-4
    assert 0.3 <= r.stance_fraction <= 0.6 and r.peak_friction <= 0.8 + 1e-6
    assert leg.actuation.bounds.contains(fp.theta)
    assert res.history[0] == pytest.approx(start.effort, rel=1e-6)
    assert r.effort < start.effort and list(res.history) == sorted(res.history, reverse=True)


def test_an_infeasible_set_is_a_reported_failure(realisable: profiles.Profile) -> None:
    leg, spec = realisable.leg, realisable.gait
    s0, th0 = spec.start()
    tight = GaitConstraints(stance_fraction=(0.9, 1.0), max_friction=0.8)
    res = optimise_constrained(leg, s0, th0, v_ref=1.5, constraints=tight, max_iter=1)
    assert not res.ok and "no gait meeting the constraints" in res.message
    assert res.violations and any("stance fraction" in v for v in res.violations)
    assert violations(leg, s0, th0, tight)  # the start violates it too


def test_the_restoration_stops_when_a_larger_box_finds_no_less_violated_point(
    realisable: profiles.Profile, monkeypatch: pytest.MonkeyPatch
) -> None:
    """SLSQP replaced by one that never moves: every box's least violation is the start's, so the
    second box ends the restoration, as a reported failure; a decreasing violation would go on to the third."""
    leg, spec = realisable.leg, realisable.gait
    s0, th0 = spec.start()
    tight = GaitConstraints(stance_fraction=(0.9, 1.0), max_friction=0.8)
    boxes: list[float] = []

    def still(fun, x0, jac, method, bounds, constraints, options):  # noqa: ANN001, ANN202
        if len(constraints) == 1:  # the least-violation solve: equalities only
            boxes.append(max(hi - lo for lo, hi in bounds if np.isfinite(hi - lo)) / 2)
        return SimpleNamespace(x=np.asarray(x0, dtype=float))

    monkeypatch.setattr(constrained, "minimize", still)
    res = optimise_constrained(leg, s0, th0, v_ref=1.5, constraints=tight, max_iter=1)
    assert not res.ok and "no gait meeting the constraints" in res.message
    assert len(boxes) == 2 and boxes[1] == pytest.approx(2 * boxes[0])


def test_options_refuse_constraints_where_they_cannot_apply() -> None:
    with pytest.raises(ValueError, match="need method='simulator'"):
        BaselineOptions(method="collocation", constraints=GaitConstraints.paper_like())
    with pytest.raises(ValueError, match="max_peak_bw must be positive"):
        BaselineOptions(max_peak_bw=0.0)
    limits = GaitConstraints(stance_fraction=(0.3, 0.6), max_friction=0.8, friction="ground")
    assert profiles.load("realisable").gait.options().constraints == limits
    assert profiles.load("paper").gait.options() == BaselineOptions()


def test_a_loaded_slip_out_of_sticking_is_moved_below_the_floor(realisable: profiles.Profile) -> None:
    """At 1.49 m/s the realisable baseline's fixed point slips out of sticking as the foot unloads,
    just above the force floor: the ground's demand is pinned at mu_stick (0.9) and has no gradient
    there. The SQP limits the slip's load instead, and finds a gait inside every limit."""
    leg, spec = realisable.leg, realisable.gait
    base = realisable.baseline_gait()
    floor = leg.settings.grf_floor * leg.body_weight
    start = polish_fixed_point(leg, base.impact_state, base.theta, v_ref=1.49)
    r0 = leg.stride(start.impact_state, start.theta)
    assert r0.slip_load > floor and r0.ground_friction == pytest.approx(leg.ground.mu_stick, abs=1e-6)
    res = optimise_constrained(base.leg, base.impact_state, base.theta, v_ref=1.49, constraints=spec.constraints())
    assert res.ok and res.violations == (), res.message
    r = leg.stride(res.gait.impact_state, res.gait.theta)
    assert r.ok and abs(r.mean_velocity - 1.49) <= 1.5e-4
    assert r.ground_friction <= 0.8 + 1e-6 and r.slip_load <= floor
    assert 0.3 <= r.stance_fraction <= 0.6


def _solve_at_1_4(base_profile: str) -> tuple[list[float], list[float]]:
    p = profiles.load(base_profile)
    base = p.baseline_gait()
    res = optimise_constrained(
        base.leg, base.impact_state, base.theta, v_ref=1.4, constraints=p.gait.constraints(), max_iter=0
    )
    return list(res.history), res.gait.impact_state.tolist()


def test_a_worker_process_finds_the_same_gait_bit_for_bit() -> None:
    """SLSQP's path depends on BLAS's rounding, which depends on its thread count (one per core in
    the main process, one in a worker); the solve pins it to one thread. The restoration from the
    baseline to 1.4 m/s is a case where a two-thread BLAS ends elsewhere (18.899 instead of 18.906)."""
    from sebic.parallel import parallel_map

    here = _solve_at_1_4("realisable")
    (there,) = parallel_map(_solve_at_1_4, [("realisable",)], n_jobs=2)
    assert here == there
