"""Stride feedback: LQR on the linearised stride map stabilises the (open-loop unstable) test gait."""

from dataclasses import replace

import numpy as np
import pytest

from sebic.model import ActionBounds, Leg
from sebic.optim.fixed_point import polish_fixed_point
from sebic.optim.stride_feedback import StrideFeedback, default_weights, from_lqr, simulate_strides
from tests.optim import test_fixed_point as gait

N_STRIDES = 15
TOL = 1e-3
# Impact-state perturbations: each component alone, both signs, plus random combinations.
SCALE = np.array([0.02, 0.02, 0.2, 0.2, 0.05, 0.05])  # rad, rad, rad/s, rad/s, m/s, m/s
PERTURBATIONS = [sign * SCALE[i] * np.eye(6)[i] for i in range(6) for sign in (1.0, -1.0)] + [
    SCALE * np.random.default_rng(k).uniform(-1.0, 1.0, 6) for k in range(4)
]
NO_PUSH = np.array([0.0, 0.0, 100.0, 100.0, 0.0, 0.0])  # the stance never ends


@pytest.fixture(scope="module")
def leg():
    return Leg()


@pytest.fixture(scope="module")
def polished(leg):
    """The test gait of ``test_fixed_point``, polished on the current simulator (0 to 2 iterations)."""
    fp = polish_fixed_point(leg, gait.S_STAR, gait.THETA_STAR, v_ref=gait.V_REF)
    assert fp.ok, fp.message
    return fp


@pytest.fixture(scope="module")
def star(polished):
    return polished.impact_state, polished.theta


@pytest.fixture(scope="module")
def jac(polished):
    return polished.jacobian


@pytest.fixture(scope="module")
def controller(leg, star, jac):
    return StrideFeedback.from_lqr(leg, *star, jacobian=jac)


def distance(r, s_star: np.ndarray) -> float:
    return float(np.max(np.abs(r.impact_state - s_star))) if r.ok else float("inf")


def test_lqr_stabilises_the_linearised_stride_map(star, jac, controller):
    open_loop = np.max(np.abs(np.linalg.eigvals(jac.A)))
    closed_loop = np.max(np.abs(np.linalg.eigvals(jac.A + jac.B @ controller.K)))
    assert open_loop > 1.5
    assert closed_loop < 0.75
    np.testing.assert_array_equal(controller.action(star[0]), star[1])


def test_closed_loop_returns_to_the_gait_and_open_loop_does_not(leg, star, controller):
    s_star, theta_star = star
    rows = []
    for d in PERTURBATIONS:
        s0 = s_star + d
        closed = simulate_strides(leg, s0, controller, N_STRIDES)
        opened = simulate_strides(leg, s0, theta_star, N_STRIDES)
        assert len(closed) == N_STRIDES and all(r.ok for r in closed)
        d_closed = distance(closed[-1], s_star)
        d_open = distance(opened[-1], s_star) if len(opened) == N_STRIDES else np.inf
        starts = np.vstack([s0] + [r.impact_state for r in closed[:-1]])
        assert all(leg.actuation.bounds.contains(a) for a in controller.action(starts))
        within = [k + 1 for k, r in enumerate(closed) if distance(r, s_star) <= TOL]
        rows.append((d_open, d_closed, within[0] if within else None))
    table = "\n".join(f"open {o:.2e}  closed {c:.2e}  closed within {TOL:g} from stride {k}" for o, c, k in rows)
    print(f"\nmax |s_N - s*| after N = {N_STRIDES} strides, {len(rows)} perturbations:\n{table}")
    d_open = np.array([r[0] for r in rows])
    d_closed = np.array([r[1] for r in rows])
    assert np.all(d_closed <= TOL), table
    assert np.all(d_open > 100 * d_closed), table  # the open loop leaves (max |lambda| 1.77)
    assert np.all(d_open > 0.1), table


def test_open_loop_drifts_away_from_a_tiny_perturbation(leg, star, controller):
    # Linear growth 1.77^k: 1e-6 becomes about 5e-4 in 11 strides; the controller shrinks it.
    s_star, theta_star = star
    s0 = s_star + 1e-6 * np.eye(6)[4]
    opened = simulate_strides(leg, s0, theta_star, 11)
    closed = simulate_strides(leg, s0, controller, 11)
    assert distance(opened[-1], s_star) > 1e-4
    assert distance(closed[-1], s_star) < 1e-5


def test_action_shapes_clipping_and_validation(star, controller):
    s_star, theta_star = star
    b = controller.bounds
    batch = s_star + np.outer(np.linspace(-1, 1, 5), SCALE)
    out = controller.action(batch)
    assert out.shape == (5, 6)
    for row, s in zip(out, batch, strict=True):
        np.testing.assert_array_equal(row, controller.action(s))
    np.testing.assert_allclose(out[2], theta_star)
    far = controller.action(s_star + 50 * SCALE)
    assert b.contains(far) and np.any((far == b.low) | (far == b.high))  # saturated
    for bad in (s_star[:5], np.zeros((2, 5)), np.zeros((2, 6, 1)), np.full(6, np.nan), "s", None):
        with pytest.raises(ValueError):
            controller.action(bad)


def test_feedback_fields_are_validated_and_frozen(star, controller):
    with pytest.raises(ValueError):
        StrideFeedback(*star, np.zeros((6, 5)), controller.bounds)
    with pytest.raises(ValueError):
        StrideFeedback(*star, np.zeros((6, 6)), bounds=(0, 1))
    with pytest.raises(ValueError):
        controller.K[0, 0] = 1.0  # read-only


def test_heavier_action_weight_gives_smaller_gains(leg, star, jac, controller):
    Q, R = default_weights(leg.actuation.bounds, star[1])
    soft = from_lqr(leg, *star, Q=np.diag(Q), R=100 * R, jacobian=jac)
    scaled = np.sqrt(np.diag(R))[:, None]  # gains in units of the action scales
    assert np.linalg.norm(scaled * soft.K) < np.linalg.norm(scaled * controller.K)
    assert np.max(np.abs(np.linalg.eigvals(jac.A + jac.B @ soft.K))) < 1.0


def test_lqr_failures_raise_value_errors(leg, star, jac):
    s_star, theta_star = star
    with pytest.raises(ValueError, match="stabilis"):  # B = 0 cannot move the unstable multiplier
        StrideFeedback.from_lqr(leg, s_star, theta_star, jacobian=replace(jac, B=np.zeros((6, 6))))
    with pytest.raises(ValueError, match="not a fixed point"):
        StrideFeedback.from_lqr(leg, s_star + 0.01, theta_star)
    with pytest.raises(ValueError, match="not ok"):
        StrideFeedback.from_lqr(leg, s_star, NO_PUSH)
    with pytest.raises(ValueError, match="positive definite"):
        StrideFeedback.from_lqr(leg, s_star, theta_star, R=np.zeros(6), jacobian=jac)
    with pytest.raises(ValueError, match="symmetric"):
        StrideFeedback.from_lqr(leg, s_star, theta_star, Q=np.triu(np.ones((6, 6))), jacobian=jac)
    with pytest.raises(ValueError):
        StrideFeedback.from_lqr(leg, s_star, theta_star, Q=np.eye(5), jacobian=jac)


def test_simulate_strides_stops_at_the_first_failed_stride(leg, star, controller):
    s_star, theta_star = star
    out = simulate_strides(leg, s_star, NO_PUSH, 5)
    assert len(out) == 1 and not out[0].ok
    assert simulate_strides(leg, s_star, controller, 0) == []
    few = simulate_strides(leg, s_star, theta_star, 3)
    assert len(few) == 3 and all(r.ok for r in few)
    assert all(distance(r, s_star) < 1e-8 for r in few)  # a fixed point, for a few strides
    with pytest.raises(ValueError):
        simulate_strides(leg, s_star, theta_star[:5], 3)
    with pytest.raises(ValueError):
        simulate_strides(leg, s_star, theta_star, -1)


def test_tighter_bounds_clip_the_actions(star, controller):
    s_star, theta_star = star
    narrow = ActionBounds(lower=tuple(theta_star - 1e-9), upper=tuple(theta_star + 1e-9))
    pinned = StrideFeedback(s_star, theta_star, controller.K, narrow)
    np.testing.assert_allclose(pinned.action(s_star + SCALE), theta_star, atol=1e-9)
