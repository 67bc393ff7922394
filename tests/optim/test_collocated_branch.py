"""Warm re-solves of the scheduled collocation: IPOPT from a neighbouring optimum's primal and dual
values on the same NLP, and the branch of gaits in speed built on them (paper and realisable profiles)."""

import dataclasses

import numpy as np
import pytest

from sebic import profiles
from sebic.optim import BaselineOptions, Gait, collocated_branch, optimise_constrained, optimise_gait, validate_gait
from sebic.optim.baseline import optimise_gait_with_run
from sebic.optim.collocated_branch import LONG_ITER, CollocatedBranch
from sebic.optim.collocation import WARM_ITER, GaitNLP
from sebic.optim.collocation_continuation import solve_from_stride
from sebic.optim.collocation_options import CollocationOptions
from sebic.optim.contact_schedule import contact_schedule

SCHEDULED = CollocationOptions(contact="scheduled")


@pytest.fixture(scope="module")
def paper_nlp():
    """The paper baseline's schedule collocated at 1.5 m/s: the NLP and its optimum."""
    prof = profiles.load("paper")
    gait = prof.baseline_gait()
    stride = prof.leg.stride(gait.impact_state, gait.theta, trajectory=True)
    options = prof.gait.options(method="collocation", collocation=SCHEDULED).collocation_options()
    nlp = GaitNLP(prof.leg, dataclasses.replace(options, max_iter=150), schedule=contact_schedule(stride))
    res = solve_from_stride(nlp, stride, gait.theta, final_iter=100)
    assert res.ok, res.message
    return nlp, res


def test_a_warm_resolve_lands_on_the_cold_solvers_optimum_in_fewer_iterations(paper_nlp) -> None:
    """At 1.6 m/s from the 1.5 m/s optimum, the warm-started solver and the cold one (IPOPT's own
    initialisation from the same point) reach the same optimum, the warm one in fewer iterations
    (11 against 22 when written). At 1.5 m/s itself the warm re-solve stays at the optimum."""
    nlp, res = paper_nlp
    warm = nlp.resolve(1.6, res.warm)
    cold = nlp.solve(v_ref=1.6, warm=res.warm)
    assert warm.ok and cold.ok, (warm.message, cold.message)
    assert warm.objective == pytest.approx(cold.objective, rel=1e-7)
    assert np.max(np.abs(warm.impact_state - cold.impact_state)) < 1e-5
    assert np.allclose(warm.theta, cold.theta, rtol=1e-5)
    assert warm.iterations < cold.iterations, (warm.iterations, cold.iterations)
    assert warm.objective < res.objective  # faster is cheaper per metre here
    same = nlp.resolve(1.5, res.warm)
    assert same.ok and same.objective == pytest.approx(res.objective, rel=1e-9)
    assert np.max(np.abs(same.impact_state - res.impact_state)) < 1e-6


def test_a_resolve_refuses_what_it_cannot_start_from(paper_nlp) -> None:
    nlp, res = paper_nlp
    with pytest.raises(ValueError, match="warm"):
        nlp.resolve(1.6, {"x": res.warm["x"]})
    with pytest.raises(ValueError, match="v_ref"):
        nlp.resolve(0.0, res.warm)
    prof = profiles.load("paper")
    fresh = GaitNLP(prof.leg, SCHEDULED, schedule=nlp.schedule)
    with pytest.raises(RuntimeError, match="needs a solve first"):
        fresh.resolve(1.6, res.warm)


def test_a_branch_from_the_shipped_gait_goes_cold_once_then_warm_to_simulator_optima() -> None:
    """From the shipped paper baseline (no collocated run): the first speed is the cold path from
    that gait, and says so; the next is warm. Both are fixed points of the simulator at their speed
    from which its own SQP finds no lower E_t (to 1e-5)."""
    prof = profiles.load("paper")
    options = prof.gait.options(method="collocation", collocation=SCHEDULED)
    branch = CollocatedBranch(prof.leg, options, prof.baseline_gait())
    first = branch.at(1.6)
    assert first.ok, first.message
    assert first.collocation["warm"] is False
    assert first.collocation["warm_failure"] == "no collocated optimum to re-solve"
    second = branch.at(1.7)
    assert second.ok, second.message
    assert second.collocation["warm"] is True and second.collocation["rounds"] == 0
    assert (branch.cold_solves, branch.warm_solves) == (1, 1)
    assert branch.gait is second
    for gait, v in ((first, 1.6), (second, 1.7)):
        validate_gait(gait)
        assert gait.options.v_ref == v and abs(gait.metrics["mean_velocity"] - v) < 1e-9
        sqp = optimise_constrained(prof.leg, gait.impact_state, gait.theta, v_ref=v)
        assert sqp.ok and sqp.effort >= gait.metrics["effort"] * (1 - 1e-5)
    assert second.metrics["effort"] < first.metrics["effort"]


def test_a_branch_takes_only_the_scheduled_collocation() -> None:
    prof = profiles.load("paper")
    gait = prof.baseline_gait()
    with pytest.raises(ValueError, match="contact='scheduled'"):
        CollocatedBranch(prof.leg, BaselineOptions(), gait)
    with pytest.raises(ValueError, match="contact='scheduled'"):
        CollocatedBranch(prof.leg, BaselineOptions(method="collocation"), gait)
    with pytest.raises(ValueError, match="free_passive"):
        CollocatedBranch(
            prof.leg, BaselineOptions(method="collocation", collocation=SCHEDULED, free_passive=("k_hip",)), gait
        )
    with pytest.raises(ValueError, match="BaselineOptions"):
        CollocatedBranch.start(prof.leg, {"v_ref": 1.5})
    failed = dataclasses.replace(gait, ok=False, message="no gait near the start")
    with pytest.raises(ValueError, match="no gait to continue from"):
        CollocatedBranch(prof.leg, BaselineOptions(method="collocation", collocation=SCHEDULED), failed).at(1.6)


@pytest.fixture(scope="module")
def realisable_run():
    """The realisable profile's scheduled collocation at 1.5 m/s from its start: gait and run."""
    prof = profiles.load("realisable")
    options = prof.gait.options(method="collocation", collocation=SCHEDULED)
    gait, run = optimise_gait_with_run(prof.leg, options, guess=prof.gait.start())
    assert gait.ok and run is not None and run.ok, gait.message
    return prof, options, gait, run


def _simulator_gait_at_14(prof: profiles.Profile, start: Gait) -> Gait:
    sim = optimise_gait(prof.leg, prof.gait.options(v_ref=1.4), guess=(start.impact_state, start.theta))
    assert sim.ok, sim.message
    return sim


def test_where_the_short_resolves_fail_the_long_one_goes_the_whole_step(realisable_run) -> None:
    """The realisable optimum's collocation does not re-solve to 1.4 m/s in 30 iterations, nor at any
    halving of the step (its vertical pulse is a flat direction); the long re-solve gets there (112
    iterations when written), and the polish lands on the simulator method's own gait at 1.4 m/s
    (to 1e-6) under the profile's limits."""
    prof, options, gait, run = realisable_run
    branch = CollocatedBranch(prof.leg, options, gait, run)
    slower = branch.at(1.4)
    assert slower.ok, slower.message
    assert slower.collocation["warm"] is True
    assert WARM_ITER < slower.collocation["iterations"] <= LONG_ITER
    assert (branch.cold_solves, branch.warm_solves) == (0, 1) and branch.gait is slower
    sim = _simulator_gait_at_14(prof, gait)
    assert slower.metrics["effort"] == pytest.approx(sim.metrics["effort"], rel=1e-6)
    assert not prof.gait.constraints().violations(prof.leg, slower.impact_state, slower.theta)


def test_where_every_warm_resolve_fails_the_branch_takes_the_cold_path_and_says_so(
    realisable_run, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With the long re-solve as short as the others, 1.5 to 1.4 m/s on the realisable profile has no
    warm path: the step is the cold path from the branch's gait, recorded with IPOPT's reason, and it
    lands on the same gait as the simulator method (to 1e-6)."""
    monkeypatch.setattr(collocated_branch, "LONG_ITER", WARM_ITER)
    prof, options, gait, run = realisable_run
    branch = CollocatedBranch(prof.leg, options, gait, run)
    slower = branch.at(1.4)
    assert slower.ok, slower.message
    assert slower.collocation["warm"] is False
    assert slower.collocation["warm_failure"].startswith("the warm re-solve failed (IPOPT failed")
    assert (branch.cold_solves, branch.warm_solves) == (1, 0) and branch.gait is slower
    sim = _simulator_gait_at_14(prof, gait)
    assert slower.metrics["effort"] == pytest.approx(sim.metrics["effort"], rel=1e-6)
    assert not prof.gait.constraints().violations(prof.leg, slower.impact_state, slower.theta)
