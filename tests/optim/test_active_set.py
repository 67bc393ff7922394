"""The active-set continuation: exact KKT points and multipliers on a problem solved by hand, the
failures it reports, and the realisable baseline carried to another speed. The refinement on a
face: the hand problem's minimum with its reduced Hessian, a saddle refused, and the paper
optimum reached from two starts."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sebic import profiles
from sebic.optim.active_set import refine_on_face, solve_active_set
from sebic.optim.constrained import optimise_constrained, refine_optimum, violations
from sebic.optim.stride_functions import ROW, ROWS

C = np.array([0.1, -0.2, 0.3, 0.0, 1.0, -0.5])  # the fixed point's impact state


class HandProblem:
    """Stride functions with a known optimum: S(s) - s = s - C, speed = x6 + x7, friction = x6^2,
    E_t = (x6 - 2)^2 + x7^2 - x8 with x8 <= 1. Under speed = v and friction <= L (active:
    x6 = sqrt(L)), the KKT multipliers are mu_friction = (v + 2 - 2 sqrt(L)) / sqrt(L) and
    mu_bound(x8) = 1."""

    def __init__(self) -> None:
        self.lo = np.concatenate([np.full(6, -np.inf), np.full(6, -10.0)])
        self.hi = np.concatenate([np.full(6, np.inf), np.full(2, 10.0), [1.0], np.full(3, 10.0)])

    def value(self, x: np.ndarray) -> np.ndarray:
        return self.values(x)[0]

    def values(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f, J = np.zeros(len(ROWS)), np.zeros((len(ROWS), 12))
        f[:6], J[:6, :6] = x[:6] - C, np.eye(6)
        f[ROW["speed"]], J[ROW["speed"], 6:8] = x[6] + x[7], 1.0
        f[ROW["stance_fraction"]] = 0.45
        f[ROW["friction"]], J[ROW["friction"], 6] = x[6] ** 2, 2 * x[6]
        f[ROW["effort"]] = (x[6] - 2) ** 2 + x[7] ** 2 - x[8]
        J[ROW["effort"], 6:9] = 2 * (x[6] - 2), 2 * x[7], -1.0
        return f, J


def _inequalities(limit: float) -> tuple[np.ndarray, np.ndarray]:
    A = np.zeros((4, len(ROWS)))
    A[0, ROW["stance_fraction"]], A[1, ROW["stance_fraction"]] = 1.0, -1.0
    A[2, ROW["friction"]] = -1.0
    return A, np.array([-0.3, 0.6, limit, 1e9])


def _start(limit: float, v0: float) -> np.ndarray:
    x = np.zeros(12)
    x[:6], x[6], x[8] = C + 0.01, np.sqrt(limit), 1.0  # off the fixed point: Newton repairs it
    x[7] = v0 - x[6]
    return x


@pytest.mark.parametrize(("limit", "v_ref"), [(1.0, 1.2), (0.81, 2.5), (1.44, 0.7)])
def test_reaches_the_hand_solved_kkt_point_and_its_multipliers(limit: float, v_ref: float) -> None:
    A, b = _inequalities(limit)
    res = solve_active_set(HandProblem(), _start(limit, 1.5), v_ref, A, b)
    root = np.sqrt(limit)
    assert res.kkt, res.message
    np.testing.assert_allclose(res.x[:6], C, atol=1e-11)
    assert res.x[6] == pytest.approx(root, abs=1e-11) and res.x[7] == pytest.approx(v_ref - root, abs=1e-11)
    assert res.x[8] == 1.0  # held at its bound
    np.testing.assert_allclose(res.multipliers, [(v_ref + 2 - 2 * root) / root, 1.0], rtol=1e-9)


def test_a_constraint_that_should_be_released_is_not_called_kkt() -> None:
    """At v = -0.5 the unconstrained optimum x6 = 0.75 lies inside friction <= 1: mu = -0.5."""
    A, b = _inequalities(1.0)
    res = solve_active_set(HandProblem(), _start(1.0, 1.5), -0.5, A, b)
    assert not res.kkt and "multiplier is negative" in res.message
    assert res.multipliers[0] == pytest.approx(-0.5, rel=1e-9)
    assert res.x is not None and res.x[6] == pytest.approx(1.0, abs=1e-11)  # a feasible point on the face


def test_a_start_off_every_limit_is_not_a_kkt_point() -> None:
    A, b = _inequalities(4.0)  # friction 1 < 4: inactive, and E_t descends in x6 at v = 1.5
    res = solve_active_set(HandProblem(), _start(1.0, 1.5), 1.5, A, b)
    assert not res.kkt and "descends" in res.message


def test_the_realisable_optimum_carried_to_1_4_m_s_is_the_sqp_descents_gait() -> None:
    """From the SQP's optimum at 1.5 m/s (re-solved from the shipped baseline, as ``bench
    constrained`` does), the SQP's descent to 1.4 m/s (before the active-set start: 39 s) ended at
    E_t = 18.7575025481 N s/m with the friction row and sigma_x's bound active; the continuation
    reaches the same gait as a KKT point."""
    p = profiles.load("realisable")
    leg, limits = p.leg, p.gait.constraints()
    s0, th0 = p.gait.start()
    opt = optimise_constrained(leg, s0, th0, v_ref=1.5, constraints=limits)
    assert opt.ok and "KKT" not in opt.message  # the shipped baseline is not on the optimum's face
    res = optimise_constrained(leg, opt.gait.impact_state, opt.gait.theta, v_ref=1.4, constraints=limits)
    assert res.ok and "KKT" in res.message, res.message
    fp = res.gait
    assert violations(leg, fp.impact_state, fp.theta, limits) == ()
    r = leg.stride(fp.impact_state, fp.theta)
    assert np.max(np.abs(r.impact_state - fp.impact_state)) <= 1e-8 and abs(r.mean_velocity - 1.4) <= 1.4e-4
    assert r.effort == pytest.approx(18.7575025481, rel=1e-8)
    assert fp.theta[2] == pytest.approx(leg.actuation.bounds.high[2], rel=1e-12)  # held at its bound


class SaturatingSpeed(HandProblem):
    """As :class:`HandProblem` with speed = x6 + tanh(x7): on the face x6 = sqrt(L) no speed at or
    beyond sqrt(L) + 1 exists."""

    def values(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f, J = super().values(x)
        f[ROW["speed"]], J[ROW["speed"], 7] = x[6] + np.tanh(x[7]), 1.0 - np.tanh(x[7]) ** 2
        return f, J


def test_a_speed_the_face_cannot_reach_is_a_reported_failure() -> None:
    A, b = _inequalities(1.0)
    start = _start(1.0, 1.5)
    start[7] = np.arctanh(0.5)
    reached = solve_active_set(SaturatingSpeed(), start, 1.9, A, b)
    assert reached.kkt and np.tanh(reached.x[7]) == pytest.approx(0.9, abs=1e-10)
    res = solve_active_set(SaturatingSpeed(), start, 2.5, A, b)
    assert not res.kkt and res.x is None
    share = float(res.message.removeprefix("no solution on the face beyond ").split("%")[0])
    assert 40 <= share < 50  # speed 2.0, half of the way from 1.5 to 2.5, is the face's supremum


class CurvedHand(HandProblem):
    """As :class:`HandProblem` with ``curvature * (x9^2 + x10^2 + x11^2) / 2`` added to E_t: every
    unknown is then curved on the face (eigenvalues ``curvature``; 2 along ``x6 - x7`` when the
    friction row is free)."""

    scale = np.ones(12)

    def __init__(self, curvature: float = 1.0) -> None:
        super().__init__()
        self.curvature = curvature

    def values(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f, J = super().values(x)
        f[ROW["effort"]] += 0.5 * self.curvature * np.sum(x[9:] ** 2)
        J[ROW["effort"], 9:] += self.curvature * x[9:]
        return f, J


def _near(limit: float, x6: float) -> np.ndarray:
    x = _start(limit, 1.5)
    x[6], x[7], x[8], x[9:] = x6, 1.5 - x6, 0.995, (0.3, -0.2, 0.1)  # x8 within reach of its bound
    return x


def test_refinement_reaches_the_hand_minimum_with_its_reduced_hessian() -> None:
    """Friction free (limit 4): x6 = (2 + v) / 2, x7 = (v - 2) / 2, x8 on its bound (multiplier 1),
    x9.. = 0, reduced Hessian eigenvalues 1, 1, 1 and 2. Friction active (limit 1, the start on it):
    x6 = 1, multipliers (v + 2 - 2) / 1 = 1.5 and 1, eigenvalues 1, 1, 1."""
    A, b = _inequalities(4.0)
    res = refine_on_face(CurvedHand(), _near(4.0, 1.2), 1.5, A, b)
    assert res.ok, res.message
    np.testing.assert_allclose(res.x[:6], C, atol=1e-11)
    np.testing.assert_allclose(res.x[6:], [1.75, -0.25, 1.0, 0.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(res.eigenvalues, [1.0, 1.0, 1.0, 2.0], atol=1e-6)
    np.testing.assert_allclose(res.multipliers, [1.0], rtol=1e-9)
    assert res.effort == pytest.approx(0.25**2 * 2 - 1.0, abs=1e-12) and res.reduced_gradient < 1e-9
    A, b = _inequalities(1.0)
    res = refine_on_face(CurvedHand(), _near(1.0, 1.0), 1.5, A, b)
    assert res.ok, res.message
    np.testing.assert_allclose(res.x[6:], [1.0, 0.5, 1.0, 0.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(res.eigenvalues, [1.0, 1.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(res.multipliers, [1.5, 1.0], rtol=1e-9)


def test_a_saddle_on_the_face_is_not_called_a_minimum() -> None:
    """With curvature -1 the point x9.. = 0 is stationary on the face but a saddle: the refinement
    stops there and says so; from beside it, it descends away (E_t falls without bound)."""
    A, b = _inequalities(1.0)
    start = _near(1.0, 1.0)
    start[9:] = 0.0
    res = refine_on_face(CurvedHand(curvature=-1.0), start, 1.5, A, b)
    assert not res.ok and "eigenvalue -1:" in res.message and "not a smooth minimum" in res.message
    assert res.reduced_gradient < 1e-9 and res.steps == 0
    np.testing.assert_allclose(res.eigenvalues, [-1.0, -1.0, -1.0], atol=1e-6)
    away = refine_on_face(CurvedHand(curvature=-1.0), _near(1.0, 1.0), 1.5, A, b)
    assert not away.ok and away.effort < res.effort - 1.0


def test_the_paper_optimum_is_one_strict_minimum_at_half_the_ground_step() -> None:
    """At half the default ground step (the default's integrator kink at the optimum gone, see ``bench
    optimiser``), from the shipped paper baseline and from it moved 1e-3 in scaled units: the same
    strict minimum, a fixed point at 1.5 m/s below the start's E_t, with the vertical pulse held at its
    4 kN bound (a positive multiplier)."""
    p = profiles.load("paper")
    g = p.baseline_gait()
    leg = p.leg.with_(settings=dataclasses.replace(p.leg.settings, h_ground=1e-4))
    z = np.concatenate([g.impact_state, g.theta])
    moved = z + np.concatenate([np.ones(6), leg.actuation.bounds.high - leg.actuation.bounds.low]) * 1e-3 * (
        np.random.default_rng(0).normal(size=12)
    )
    ends = [refine_optimum(leg, w[:6], w[6:], v_ref=1.5) for w in (z, moved)]
    for r in ends:
        assert r.ok, r.message
        assert r.effort < leg.stride(g.impact_state, g.theta).effort
        assert np.all(r.eigenvalues > 0) and r.multipliers.shape == (1,) and r.multipliers[0] > 0
        run = leg.stride(r.point[:6], r.point[6:])
        assert np.max(np.abs(run.impact_state - r.point[:6])) < 1e-9 and run.mean_velocity == pytest.approx(
            1.5, abs=1e-9
        )
    assert ends[0].point[7] == leg.actuation.bounds.high[1]
    assert np.max(np.abs(ends[0].point[:6] - ends[1].point[:6])) < 1e-6
    assert ends[0].effort == pytest.approx(ends[1].effort, rel=1e-9)
