"""The gait frontier: caps walked down by continuation, rows re-simulated, branches merged into a Pareto front."""

from __future__ import annotations

import dataclasses
import json
import math
from importlib.resources import files

import numpy as np
import pytest

import sebic.optim.continuation as continuation
from sebic import profiles
from sebic.optim.design_variables import PASSIVE_BOUNDS
from sebic.optim.frontier import COLUMNS, GaitFrontier, gait_frontier, touchdown_foot_vy


def _fake_rows(pairs: list[tuple[float, float]], branch: int = 0) -> list[dict]:
    rows = []
    for peak, effort in pairs:
        row = dict.fromkeys(COLUMNS, 0.0)
        row.update(branch=branch, max_peak_bw=peak, ok=True, effort=effort, peak_ground_bw=peak, message="ok")
        rows.append(row)
    return rows


def test_pareto_keeps_the_non_dominated_points_of_all_branches() -> None:
    a = _fake_rows([(20.0, 18.0), (15.0, 22.0), (12.0, 30.0)])
    b = _fake_rows([(15.0, 25.0), (13.0, 27.0), (10.0, 40.0)], branch=1)
    front = GaitFrontier("realisable", 1.5, tuple(a + b), 1.0)
    assert [(r["peak_ground_bw"], r["effort"]) for r in front.pareto()] == [
        (10.0, 40.0),
        (12.0, 30.0),
        (13.0, 27.0),
        (15.0, 22.0),
        (20.0, 18.0),
    ]
    assert front.lowest()["peak_ground_bw"] == 10.0
    back = GaitFrontier.from_dict(json.loads(json.dumps(front.to_dict())))
    assert back == front
    with pytest.raises(ValueError, match="missing"):
        GaitFrontier.from_dict({"rows": []})


def test_caps_above_the_start_keep_it_and_a_failing_cap_stops_the_walk(monkeypatch: pytest.MonkeyPatch) -> None:
    prof = profiles.load("realisable")
    gait = prof.baseline_gait()
    top = gait.leg.stride(gait.impact_state, gait.theta).peak_ground_force / gait.leg.body_weight
    calls: list[float] = []

    def fake(leg: object, options: object, guess: object) -> object:
        calls.append(options.max_peak_bw)
        if options.max_peak_bw < top - 1.2:
            return dataclasses.replace(gait, ok=False, message="no gait meeting the constraints near the start")
        return dataclasses.replace(gait, options=options)

    monkeypatch.setattr(continuation, "optimise_gait", fake)
    front = gait_frontier(gait, [top + 5, top - 1, top - 2], min_step=0.2)
    assert [r["ok"] for r in front.rows] == [True, True, False]
    assert top + 5 not in calls  # the start already meets a cap above its peak
    assert "continuation stopped at max_peak_bw" in front.first_failure()["message"]
    assert front.rows[0]["effort"] == pytest.approx(gait.metrics["effort"], rel=1e-6)
    with pytest.raises(ValueError, match="caps must be positive"):
        gait_frontier(gait, [0.0])
    with pytest.raises(ValueError, match="share one leg"):
        gait_frontier([gait, profiles.load("paper").baseline_gait()], [10.0])


def test_branches_in_two_processes_give_the_rows_of_one_process() -> None:
    """``n_jobs=2`` runs one branch per worker: the rows equal the one-process rows bit for bit, and
    the frontier records what it searched under."""
    prof = profiles.load("realisable")
    gait = prof.baseline_gait()
    top = gait.leg.stride(gait.impact_state, gait.theta).peak_ground_force / gait.leg.body_weight
    options = dataclasses.replace(gait.options, max_iter=2)
    caps = [top - 0.25]
    one = gait_frontier([gait, gait], caps, options=options, n_jobs=1)
    two = gait_frontier([gait, gait], caps, options=options, n_jobs=2)
    assert one.rows == two.rows
    assert all(r["ok"] for r in one.rows) and one.rows[0]["peak_ground_bw"] <= caps[0] + 1e-9
    assert {**one.rows[0], "branch": 1} == one.rows[1]  # the same start walks the same way in either branch
    assert one.setup == {"free_passive": [], "min_damping": 0.0, "recovery": None}


def test_touchdown_foot_velocity_is_the_kinematics_of_the_impact_state() -> None:
    """Against a finite difference of the foot position along the full state's velocity."""
    gait = profiles.load("realisable").baseline_gait()
    x = gait.leg.full_state(gait.impact_state)
    h = 1e-7
    fd = (gait.leg.foot_position(x[:4] + h * x[4:]) - gait.leg.foot_position(x[:4] - h * x[4:])) / (2 * h)
    assert touchdown_foot_vy(gait) == pytest.approx(fd[1], rel=1e-6)
    assert touchdown_foot_vy(gait) < 0  # the foot lands moving down


def _shipped() -> GaitFrontier:
    return GaitFrontier.from_dict(json.loads(files("sebic.data").joinpath("frontier_realisable.json").read_text()))


def _assert_gait_of(leg: object, row: dict, c: object) -> None:
    """The row, re-simulated on ``leg``: a fixed point at 1.5 m/s with its E_t, inside ``c`` and its cap."""
    s, th = np.array(row["impact_state"]), np.array(row["theta"])
    r = leg.stride(s, th)
    assert r.ok and np.max(np.abs(r.impact_state - s)) <= 1e-6
    assert r.mean_velocity == pytest.approx(1.5, rel=1e-4)
    assert r.effort == pytest.approx(row["effort"], rel=1e-6)
    assert not c.violations(leg, s, th)
    assert r.peak_ground_force / leg.body_weight <= row["max_peak_bw"] + 1e-6 or math.isinf(row["max_peak_bw"])


def test_the_shipped_frontier_is_made_of_fixed_points_within_the_profile() -> None:
    """sebic/data/frontier_realisable.json (``make baseline``): every solved row re-simulated is a
    fixed point at 1.5 m/s meeting the realisable limits by the ground-only metrics and its cap."""
    front = _shipped()
    prof = profiles.load("realisable")
    leg, c = prof.leg, prof.gait.constraints()
    assert front.profile == "realisable" and len(front.pareto()) >= 10
    for row in front.ok_rows():
        _assert_gait_of(leg, row, c)
    efforts = [r["effort"] for r in front.pareto()]
    assert efforts == sorted(efforts, reverse=True)  # a lower peak costs effort
    # the default gait is the front's least-effort end (re-solved from the survey's branch, within
    # 0.1 %: the walk there finds a point 0.01 N s/m lower); the lowest peak is well below it
    gait = prof.baseline_gait()
    least = front.pareto()[-1]["effort"]
    assert least <= gait.metrics["effort"] + 1e-9 and least == pytest.approx(gait.metrics["effort"], rel=1e-3)
    assert front.lowest()["peak_ground_bw"] <= 9.0 + 1e-6
    # the touchdown spike grows with the foot's landing speed along the front
    vy = [r["touchdown_foot_vy"] for r in front.pareto()]
    assert all(a >= b - 1e-6 for a, b in zip(vy, vy[1:], strict=False))  # the two branches meet at the top


def test_the_shipped_codesigned_frontier_is_made_of_fixed_points_of_their_own_designs() -> None:
    """sebic/data/frontier_realisable_codesign.json (``make baseline``): each solved row, re-simulated on
    the realisable leg with the row's springs and dampers, is a fixed point at 1.5 m/s inside every limit
    and its cap, with a design inside the co-design bounds; the fixed design's leg does not hold it."""
    data = json.loads(files("sebic.data").joinpath("frontier_realisable_codesign.json").read_text())
    front = GaitFrontier.from_dict(data)
    prof = profiles.load("realisable")
    c = prof.gait.constraints()
    assert front.profile == "realisable" and len(front.ok_rows()) >= 10
    for row in front.ok_rows():
        assert set(row["passive"]) == {"k_hip", "k_knee", "b_hip", "b_knee", "rest_hip", "rest_knee"}
        for name, value in row["passive"].items():
            lo, hi = PASSIVE_BOUNDS[name]
            assert lo <= value <= hi
        _assert_gait_of(prof.leg.with_(passive=dataclasses.replace(prof.leg.passive, **row["passive"])), row, c)
        s, th = np.array(row["impact_state"]), np.array(row["theta"])
        assert np.max(np.abs(prof.leg.stride(s, th).impact_state - s)) > 1e-4  # the design is part of the gait


def test_the_bounded_codesigned_frontier_keeps_the_floor_and_returns_from_pushes() -> None:
    """sebic/data/frontier_realisable_robust.json (``make baseline``): each gait of its Pareto front,
    re-simulated on its own design, is a fixed point inside every limit, its dampers at or above the
    floor it records, and its LQR loop returns from every push of the recorded bound, checked here
    again on the nonlinear stride map."""
    from sebic.optim.recovery import RecoveryBound

    data = json.loads(files("sebic.data").joinpath("frontier_realisable_robust.json").read_text())
    front = GaitFrontier.from_dict(data)
    prof = profiles.load("realisable")
    c = prof.gait.constraints()
    floor, bound = front.setup["min_damping"], RecoveryBound(**front.setup["recovery"])
    assert front.profile == "realisable" and floor > 0 and len(front.pareto()) >= 3
    for row in front.pareto():
        leg = prof.leg.with_(passive=dataclasses.replace(prof.leg.passive, **row["passive"]))
        _assert_gait_of(leg, row, c)
        assert min(row["passive"]["b_hip"], row["passive"]["b_knee"]) >= floor
        assert bound.violation(leg, np.array(row["impact_state"]), np.array(row["theta"])) is None


def test_the_codesigned_gaits_barely_hold_under_their_lqr() -> None:
    """docs/design.md: the default gait's LQR returns from a 0.1-scaled push of the impact state; the
    co-designed 8 BW gait's falls from one a hundred times smaller, though its linear loop is stable."""
    from sebic.optim.stride_feedback import StrideFeedback

    prof = profiles.load("realisable")
    data = json.loads(files("sebic.data").joinpath("frontier_realisable_codesign.json").read_text())
    row = min(GaitFrontier.from_dict(data).ok_rows(), key=lambda r: r["peak_ground_bw"])
    leg = prof.leg.with_(passive=dataclasses.replace(prof.leg.passive, **row["passive"]))
    push = np.array([1.0, 1.0, 5.0, 5.0, 2.0, 2.0])

    def final_distance(leg: object, s: np.ndarray, th: np.ndarray, eps: float) -> float:
        fb = StrideFeedback.from_lqr(leg, s, th)
        x = s + eps * push
        for _ in range(60):
            r = leg.stride(x, fb.action(x))
            if not r.ok:
                return math.inf
            x = r.impact_state
        return float(np.max(np.abs(x - s)))

    base = prof.baseline_gait()
    assert final_distance(base.leg, base.impact_state, base.theta, 0.1) < 1e-9
    s, th = np.array(row["impact_state"]), np.array(row["theta"])
    jac = leg.stride_jacobian(s, th)
    K = StrideFeedback.from_lqr(leg, s, th).K
    assert np.max(np.abs(np.linalg.eigvals(jac.A + jac.B @ K))) < 1.0
    assert final_distance(leg, s, th, 1e-3) == math.inf
