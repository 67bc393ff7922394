"""Collocation on the simulator's own contact law: the schedule read from a stride, each segment's
force law against the simulator's, the collocated stride against the simulated one, and the
scheduled collocation's optimum against the simulator method's."""

import numpy as np
import pytest

from sebic import profiles
from sebic.model.generated import leg_equations as eqs
from sebic.model.leg import IMPACT_INDEX
from sebic.optim import BaselineOptions, Gait, GaitConstraints, optimise_gait
from sebic.optim.action_scaling import interior_action, to_unit
from sebic.optim.collocation import GaitNLP
from sebic.optim.collocation_options import CollocationOptions
from sebic.optim.contact_schedule import Segment, contact_schedule, segment_dynamics
from sebic.optim.recovery import RecoveryBound

SCHEDULED = CollocationOptions(contact="scheduled")


@pytest.fixture(scope="module", params=["paper", "realisable"])
def baseline_stride(request):
    gait = profiles.load(request.param).baseline_gait()
    return request.param, gait, gait.leg.stride(gait.impact_state, gait.theta, trajectory=True)


def test_the_schedule_of_each_baseline_is_read_in_order_and_covers_the_stance(baseline_stride) -> None:
    name, gait, stride = baseline_stride
    schedule = contact_schedule(stride)
    kinds = [(seg.kind, seg.direction) for seg in schedule]
    touchdown = gait.leg.foot_velocity(stride.trajectory.x[0])
    first = int(np.sign(touchdown[0]))
    expected = {"paper": [("slide", first), ("stick", 0), ("free", 0)]}
    expected["realisable"] = [("slide", first), ("stick", 0), ("slide", first), ("free", 0)]
    assert kinds == expected[name]
    assert schedule[0].armed and not any(seg.armed for seg in schedule[1:])
    assert sum(seg.duration for seg in schedule) == pytest.approx(stride.stance_time, abs=1e-12)


def test_each_segments_law_gives_the_simulators_ground_force(baseline_stride) -> None:
    """Along the simulated stance, each segment's force law (from its state alone, the stick's anchor
    where it began) equals the simulator's ground force to within the sticking law's sign smoothing."""
    _, gait, stride = baseline_stride
    tr, leg = stride.trajectory, gait.leg
    schedule = contact_schedule(stride)
    edges = np.concatenate([[0.0], np.cumsum([seg.duration for seg in schedule])])
    lp, pp = leg.leg.vector(), leg.passive.vector()
    worst = 0.0
    for seg, t0, t1 in zip(schedule, edges[:-1], edges[1:], strict=True):
        inside = np.flatnonzero((tr.t > t0 + 1e-9) & (tr.t < t1 - 1e-9))
        if not len(inside):  # a one-step segment: no sample inside it
            continue
        anchor = float(np.asarray(eqs.foot_position(tr.x[inside[0] - 1][:4], lp))[0, 0])
        f = segment_dynamics(leg, seg)
        for j in inside:
            ground = np.asarray(f(tr.x[j], tr.t[j], gait.theta, pp, anchor)[1]).ravel()
            worst = max(worst, float(np.max(np.abs(ground - tr.ground[j]))))
    assert worst < 0.05  # N, against forces of up to 14 BW


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"kind": "hop"}, "kind"),
        ({"kind": "slide"}, "direction"),
        ({"kind": "stick", "direction": 1}, "direction"),
        ({"kind": "free", "armed": True}, "armed"),
        ({"kind": "stick", "duration": -1.0}, "duration"),
    ],
)
def test_segments_name_the_bad_field(fields: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Segment(**fields)


def test_a_stride_without_its_trajectory_has_no_schedule() -> None:
    gait = profiles.load("paper").baseline_gait()
    with pytest.raises(ValueError, match="trajectory=True"):
        contact_schedule(gait.leg.stride(gait.impact_state, gait.theta))


def _collocated_miss(gait: Gait, schedule_it: bool) -> float:
    """Max |collocated - simulated next impact state| of the stride from the gait's point (the action
    2 % inside its bounds: a boundary-value problem fixing an action at a bound has no interior)."""
    leg = gait.leg
    theta = interior_action(leg.actuation.bounds, gait.theta)
    u = to_unit(theta)
    stride = leg.stride(gait.impact_state, theta, trajectory=True)
    schedule = contact_schedule(stride) if schedule_it else None
    nlp = GaitNLP(leg, CollocationOptions(periodic=False, n_stance=30, n_flight=40, max_iter=300), schedule=schedule)
    nlp.opti.subject_to(nlp.s == gait.impact_state)
    nlp.opti.subject_to(nlp.u == u)
    nlp.guess_from_stride(stride, theta)
    res = nlp.solve()
    assert res.ok, res.message
    return float(np.max(np.abs(res.x[-1][IMPACT_INDEX] - stride.impact_state)))


def test_the_scheduled_stance_collocates_the_simulated_stride() -> None:
    """The paper baseline's stride as a boundary-value problem: on the simulator's schedule the
    collocated next impact state is the simulated one to 2e-3 (the mesh); on the smoothed contact it
    misses by more than 0.3 (its friction has no discrete modes)."""
    gait = profiles.load("paper").baseline_gait()
    scheduled = _collocated_miss(gait, True)
    assert scheduled < 2e-3
    assert _collocated_miss(gait, False) > 100 * scheduled


def test_scheduled_collocation_finds_the_simulator_methods_optimum_under_the_realisable_limits() -> None:
    """From the realisable profile's start, under its stance and ground-friction limits: the collocated
    optimum has the simulator method's E_t (to 0.05 %) on a schedule the simulator confirms; polished
    onto the simulator's optimum (a short move), it is the simulator method's fixed point to 1e-6 and
    meets every limit."""
    prof = profiles.load("realisable")
    sim = optimise_gait(prof.leg, prof.gait.options(), guess=prof.gait.start())
    collocated = prof.gait.options(method="collocation", collocation=SCHEDULED)
    col = optimise_gait(prof.leg, collocated, guess=prof.gait.start())
    assert sim.ok and col.ok, (sim.message, col.message)
    assert col.collocation["objective"] == pytest.approx(sim.metrics["effort"], rel=5e-4)
    assert 0 < col.polish["moved_state"] < 1e-2 and abs(col.polish["moved_effort"]) < 5e-4
    assert np.max(np.abs(col.impact_state - sim.impact_state)) < 1e-6
    assert col.metrics["effort"] == pytest.approx(sim.metrics["effort"], rel=1e-9)
    assert col.collocation["message"] == "solved" and col.collocation["rounds"] >= 1
    assert not prof.gait.constraints().violations(col.leg, col.impact_state, col.theta)
    assert 0.3 <= col.metrics["stance_fraction"] <= 0.6 and col.metrics["ground_friction"] <= 0.8 + 1e-6


def test_from_the_sqps_own_optimum_the_schedule_iteration_ends_on_a_stationary_point() -> None:
    """Started at the realisable SQP's optimum, IPOPT's full minimisation does not converge on the
    schedule there (its last slide lasts one simulator step); the proximal steps reach a point they
    no longer move, which ends the iteration with the cold run's E_t."""
    prof = profiles.load("realisable")
    sim = optimise_gait(prof.leg, prof.gait.options(), guess=prof.gait.start())
    collocated = prof.gait.options(method="collocation", collocation=SCHEDULED)
    col = optimise_gait(prof.leg, collocated, guess=(sim.impact_state, sim.theta))
    assert col.ok, col.message
    assert col.collocation["rounds"] >= 2
    assert col.metrics["effort"] == pytest.approx(sim.metrics["effort"], rel=5e-4)


def test_collocation_takes_only_the_limits_it_can_apply() -> None:
    limits = GaitConstraints(stance_fraction=(0.3, 0.6), max_friction=0.8, friction="ground")
    with pytest.raises(ValueError, match="contact='scheduled'"):
        BaselineOptions(method="collocation", constraints=limits)
    with pytest.raises(ValueError, match="no recovery"):
        BaselineOptions(method="collocation", collocation=SCHEDULED, constraints=limits, recovery=RecoveryBound())
    with pytest.raises(ValueError, match="friction='ground'"):
        BaselineOptions(method="collocation", collocation=SCHEDULED, constraints=GaitConstraints(max_friction=0.8))
    capped = BaselineOptions(method="collocation", collocation=SCHEDULED, constraints=limits, max_peak_bw=20.0)
    opts = capped.collocation_options()
    assert opts.stance_fraction == (0.3, 0.6) and opts.friction == 0.8 and opts.contact == "scheduled"
    assert opts.max_ground_bw == 20.0
    with pytest.raises(ValueError, match="contact"):
        CollocationOptions(contact="rigid")
