"""Stride controllers: the protocol, open loop and LQR feedback (equal to StrideFeedback.action, batch
invariant bit for bit), the baseline's pair, and name resolution with clear errors."""

from __future__ import annotations

import numpy as np
import pytest

from sebic.control import registry
from sebic.control.controllers import Feedback, OpenLoop, StrideController
from sebic.control.registry import BASELINE_NAMES, baseline_controllers, resolve, resolve_controllers
from sebic.optim import Gait, load_baseline

SPREAD = np.array([0.03, 0.03, 0.3, 0.3, 0.2, 0.2])


@pytest.fixture(scope="module")
def gait() -> Gait:
    return load_baseline()


@pytest.fixture(scope="module")
def states(gait: Gait) -> np.ndarray:
    return gait.impact_state + np.random.default_rng(1).normal(size=(9, 6)) * SPREAD


def test_open_loop_repeats_theta(gait: Gait, states: np.ndarray) -> None:
    ol = OpenLoop(gait.theta)
    out = ol.actions(states)
    assert out.shape == (9, 6) and np.array_equal(out, np.tile(gait.theta, (9, 1)))
    assert ol.name == "open-loop" and isinstance(ol, StrideController)
    with pytest.raises(ValueError, match="theta"):
        OpenLoop(np.array([1.0, 2.0]))


def test_feedback_is_the_lqr_law_and_batch_invariant(gait: Gait, states: np.ndarray) -> None:
    fb = Feedback(gait.controller())
    out = fb.actions(states)
    ref = gait.controller().action(states)
    scale = np.abs(ref) + 1e-6
    assert np.all(np.abs(out - ref) <= 1e-12 * scale + 1e-15)
    bounds = gait.leg.actuation.bounds
    assert np.all(out >= bounds.low) and np.all(out <= bounds.high)
    # A row's action does not depend on its batch-mates, bit for bit (StrideFeedback.action's matrix
    # product does not promise that; the robustness study's batched = per-case results rely on it).
    for i in range(len(states)):
        assert np.array_equal(fb.actions(states[i : i + 1])[0], out[i])
    assert np.array_equal(fb.actions(states[3:7]), out[3:7])
    # At the fixed point it is theta*.
    assert np.allclose(fb.actions(gait.impact_state[None, :])[0], gait.theta, rtol=0, atol=1e-9)


def test_actions_reject_bad_states(gait: Gait) -> None:
    for ctrl in baseline_controllers(gait).values():
        with pytest.raises(ValueError, match="states"):
            ctrl.actions(np.full((2, 6), np.nan))
        with pytest.raises(ValueError, match="states"):
            ctrl.actions(np.zeros((2, 5)))


def test_baseline_controllers_and_resolution(gait: Gait) -> None:
    ctrls = baseline_controllers(gait)
    assert tuple(ctrls) == ("open-loop", "LQR") and all(c.name == n for n, c in ctrls.items())
    assert BASELINE_NAMES == ("open-loop", "lqr")
    assert [c.name for c in resolve_controllers(None, gait=gait)] == ["open-loop", "LQR"]
    assert [c.name for c in resolve_controllers(["LQR"], gait=gait)] == ["LQR"]
    assert [c.name for c in resolve_controllers("open-loop", gait=gait)] == ["open-loop"]
    mixed = resolve_controllers([OpenLoop(gait.theta, name="mine"), "lqr"], gait=gait)
    assert [c.name for c in mixed] == ["mine", "LQR"]
    known = "open-loop, lqr, mpc, lookahead, oracle, planner, observer, guarded, rl"
    with pytest.raises(ValueError, match=f"unknown controller 'PPO'; known: {known}"):
        resolve_controllers(["open-loop", "PPO"], gait=gait)
    with pytest.raises(ValueError, match="unique.*open-loop"):
        resolve_controllers(["open-loop", OpenLoop(gait.theta)], gait=gait)
    with pytest.raises(ValueError, match="no callable actions"):
        resolve_controllers([type("NoActions", (), {"name": "x"})()], gait=gait)
    with pytest.raises(ValueError, match="name"):
        resolve_controllers([object()], gait=gait)
    with pytest.raises(ValueError, match="no controllers"):
        resolve_controllers([], gait=gait)


def test_registry_names_files_and_plugins(gait: Gait, tmp_path) -> None:
    """The registry resolves names case-insensitively, files by suffix, and string factories lazily."""
    lqr = resolve("LQR", gait=gait)
    assert isinstance(lqr, Feedback) and np.array_equal(lqr.feedback.K, gait.lqr_gain)
    assert isinstance(resolve(" Open-Loop ", gait=gait), OpenLoop)
    with pytest.raises(ValueError, match="does not exist"):
        resolve(tmp_path / "missing.pt", gait=gait)
    with pytest.raises(ValueError, match="unknown controller .*policy.zip"):
        resolve(tmp_path / "policy.zip", gait=gait)
    with pytest.raises(ValueError, match="already registered"):
        registry.register("lqr", lambda g: OpenLoop(g.theta))
    # a plugin registered by "module:attribute" is imported only when resolved
    registry.register("half-open-loop", "tests.control.plugin_controller:half_open_loop")
    try:
        ctrl = resolve("half-open-loop", gait=gait)
        assert ctrl.name == "half" and np.allclose(ctrl.theta, gait.theta / 2)
    finally:
        registry._NAMED.pop("half-open-loop")
