"""Stride MPC: the LQR's first action when no bound is active (an independent DARE), actions within
the bounds and trust region, survival of a forward push that fells the clipped LQR (paper profile),
soft stance-fraction constraints met by the linearised plan, the fallback record, config errors."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from sebic.control.controllers import Feedback
from sebic.control.mpc import MPCConfig, StrideMPC
from sebic.control.registry import resolve
from sebic.model import ActionBounds, HipDisturbance, SquarePulse
from sebic.model.impact_state import STATE_SCALE
from sebic.optim import Gait, load_baseline
from sebic.optim.stride_feedback import StrideFeedback, action_scales, default_weights
from sebic.optim.stride_functions import ROW, StrideFunctions

WIDE = ActionBounds(lower=(-1e6, -1e6, 1.0, 1.0, -10.0, -10.0), upper=(1e6, 1e6, 1e9, 1e9, 10.0, 10.0))


@pytest.fixture(scope="module")
def gait() -> Gait:
    return load_baseline()  # the paper profile's gait: A_y = 3996 N, 4 N under its 4 kN bound


@pytest.fixture(scope="module")
def mpc(gait: Gait) -> StrideMPC:
    return resolve("mpc", gait=gait)


@pytest.fixture(scope="module")
def pushed(gait: Gait) -> np.ndarray:
    """The impact state after a stride under a forward hip push of 1 BW for 0.1 s (Table 3's first case)."""
    push = HipDisturbance(pulses=(SquarePulse(gait.leg.body_weight, 0.1, 10.0),))
    r = gait.leg.stride(gait.impact_state, gait.theta, disturbance=push, t0=10.0)
    assert r.ok
    return r.impact_state


def _run(gait: Gait, controller, s: np.ndarray, n: int) -> tuple[int, np.ndarray, list[np.ndarray]]:
    """Strides survived (of ``n``), the last impact state and the actions taken."""
    taken = []
    for k in range(n):
        theta = controller.actions(s[None, :])[0]
        taken.append(theta)
        r = gait.leg.stride(s, theta)
        if not r.ok:
            return k, s, taken
        s = r.impact_state
    return n, s, taken


@pytest.mark.parametrize("horizon", [1, 6])
def test_unconstrained_first_action_is_the_lqr_action(gait: Gait, horizon: int) -> None:
    Q, R = default_weights(gait.leg.actuation.bounds, gait.theta)
    cfg = MPCConfig(horizon=horizon, Q=Q, R=R, trust_region=None)
    mpc = StrideMPC(gait, cfg, bounds=WIDE)
    lqr = StrideFeedback.from_lqr(gait.leg, gait.impact_state, gait.theta, Q, R)
    states = gait.impact_state + np.random.default_rng(3).normal(size=(6, 6)) * 0.5 * STATE_SCALE
    expected = gait.theta + (states - gait.impact_state) @ lqr.K.T  # unclipped: WIDE is never active
    got = mpc.actions(states)
    rel = np.abs(got - expected) / np.abs(expected - gait.theta).max(axis=0)
    assert np.max(rel) < 1e-8
    assert mpc.fallbacks == 0 and mpc.decisions == 6


def test_terminal_cost_matters_for_a_short_horizon(gait: Gait) -> None:
    s = gait.impact_state + 0.5 * STATE_SCALE
    with_p = StrideMPC(gait, MPCConfig(horizon=1, trust_region=None), bounds=WIDE).actions(s[None])[0]
    without = StrideMPC(gait, MPCConfig(horizon=1, trust_region=None, terminal="none"), bounds=WIDE).actions(s[None])
    assert not np.allclose(with_p, without[0], rtol=1e-3, atol=0.0)


def test_actions_stay_in_bounds_and_trust_region(gait: Gait, mpc: StrideMPC) -> None:
    states = gait.impact_state + np.random.default_rng(4).normal(size=(20, 6)) * 5 * STATE_SCALE
    out = mpc.actions(states)
    b = gait.leg.actuation.bounds
    assert np.all(out >= b.low) and np.all(out <= b.high)
    step = np.abs(out - gait.theta) / action_scales(b, gait.theta)
    assert np.max(step) <= 1.0 + 1e-6
    assert np.any(np.isclose(out[:, 1], b.high[1]))  # the vertical amplitude saturates for some rows
    # Batch invariance and pickling (worker processes): the same action row by row and after a round trip.
    assert np.allclose(out[7], mpc.actions(states[7:8])[0], rtol=1e-12, atol=0.0)
    clone = pickle.loads(pickle.dumps(mpc))
    assert np.allclose(clone.actions(states[:3]), out[:3], rtol=1e-12, atol=0.0)


def test_mpc_survives_a_forward_push_that_fells_the_lqr(gait: Gait, mpc: StrideMPC, pushed: np.ndarray) -> None:
    lqr = Feedback(gait.controller())
    n_lqr, _, lqr_actions = _run(gait, lqr, pushed, 20)
    assert n_lqr < 20  # the clipped LQR falls (no liftoff), its A_y clipped at the bound
    assert any(np.isclose(a[1], gait.leg.actuation.bounds.high[1]) for a in lqr_actions)
    before = mpc.fallbacks
    n_mpc, s, taken = _run(gait, mpc, pushed, 20)
    assert n_mpc == 20
    b = gait.leg.actuation.bounds
    assert all(np.all(a >= b.low) and np.all(a <= b.high) for a in taken)
    dev0 = np.linalg.norm((pushed - gait.impact_state) / STATE_SCALE)
    assert np.linalg.norm((s - gait.impact_state) / STATE_SCALE) < 0.05 * dev0  # back at the gait
    assert mpc.fallbacks == before


def test_stance_fraction_constraint_holds_on_the_linearised_plan(gait: Gait, pushed: np.ndarray) -> None:
    low = 0.15  # the gait's stance fraction is 0.163; the pushed state's unconstrained plan goes below
    cfg = MPCConfig(horizon=4, stance_fraction=(low, 0.6), constrained_strides=None, trust_region=None)
    mpc = StrideMPC(gait, cfg)
    free = StrideMPC(gait, MPCConfig(horizon=4, trust_region=None))
    # Independent linearisation: StrideFunctions' forward differences in the physical units.
    scale = np.concatenate([STATE_SCALE, np.abs(gait.theta) + action_scales(gait.leg.actuation.bounds, gait.theta)])
    f, J = StrideFunctions(gait.leg, scale).values(np.concatenate([gait.impact_state, gait.theta]) / scale)
    row = J[ROW["stance_fraction"]] / scale

    def first_stance(controller: StrideMPC) -> float:
        theta = controller.actions(pushed[None])[0]
        return f[ROW["stance_fraction"]] + row @ np.concatenate([pushed - gait.impact_state, theta - gait.theta])

    assert first_stance(free) < low - 0.01
    assert first_stance(mpc) == pytest.approx(low, abs=2e-3)  # soft: the slack leaves a small violation
    assert mpc.constraint_values["stance_fraction"] == pytest.approx(gait.metrics["stance_fraction"], abs=1e-6)


def test_a_failing_qp_falls_back_to_the_clipped_lqr(gait: Gait, pushed: np.ndarray) -> None:
    mpc = StrideMPC(gait, MPCConfig(horizon=5, max_iter=1))  # one working-set change: too few here
    states = np.vstack([gait.impact_state, pushed])
    out = mpc.actions(states)
    assert mpc.decisions == 2 and mpc.fallbacks >= 1
    index, status = mpc.failures[-1]
    assert index == 1 and isinstance(status, str) and status
    assert np.allclose(out[1], Feedback(mpc.lqr).actions(pushed[None])[0], rtol=1e-12, atol=0.0)


def test_a_raising_solver_falls_back(gait: Gait, mpc: StrideMPC) -> None:
    clone = pickle.loads(pickle.dumps(mpc))
    clone._qp()

    def broken(**_: object) -> None:
        raise RuntimeError("solver exploded")

    clone._solver = broken
    s = gait.impact_state + 0.2 * STATE_SCALE
    out = clone.actions(np.vstack([s, s]))
    n = clone.decisions
    assert clone.failures[-2:] == [(n - 2, "error: solver exploded"), (n - 1, "error: solver exploded")]
    assert np.allclose(out, Feedback(clone.lqr).actions(np.vstack([s, s])), rtol=1e-12, atol=0.0)


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"horizon": 0}, "horizon"),
        ({"Q": -np.eye(6)}, "Q"),
        ({"solver": "gurobi"}, "solver"),
        ({"terminal": "lyapunov"}, "terminal"),
        ({"terminal": -np.eye(6)}, "terminal"),
        ({"horizon": 2, "constrained_strides": 3}, "constrained_strides"),
        ({"stance_fraction": (0.6, 0.3)}, "stance_fraction"),
        ({"trust_region": 0.0}, "trust_region"),
        ({"R": np.ones(5)}, "R"),
    ],
)
def test_bad_config_names_the_field(changes: dict, field: str) -> None:
    with pytest.raises(ValueError, match=rf"MPCConfig\.{field}"):
        MPCConfig(**changes)


def test_r_must_be_positive_definite(gait: Gait) -> None:
    with pytest.raises(ValueError, match=r"MPCConfig\.R must be positive definite"):
        StrideMPC(gait, MPCConfig(R=np.diag([1.0, 1.0, 1.0, 1.0, 1.0, 0.0])))
