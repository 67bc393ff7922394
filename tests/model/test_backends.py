"""The simulator's backends: C compiled by the system compiler vs CasADi's virtual machine.

Both evaluate the same CasADi step function, so their results agree to rounding. ``"auto"`` falls
back to the VM with a ``RuntimeWarning`` when no compiler is found.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from sebic.model import ActuationParams, HipDisturbance, Leg, SquarePulse, Status, sigma_for_width
from sebic.model import compiled as compiled_mod
from sebic.model.results import StrideResult

W = sigma_for_width
S0 = np.array([-math.pi / 2 + 0.25, -0.35, 0.0, 0.0, 1.0, -0.5])
STATES = np.array([S0, [-math.pi / 2 + 0.3, -0.45, -1.0, 0.5, 1.3, -0.7]])
THETAS = np.array([[100.0, 900.0, W(0.05), W(0.05), 0.05, 0.05], [0.0, 3000.0, W(0.05), W(0.003), 0.05, 0.01]])
TOL = 1e-12

needs_compiler = pytest.mark.skipif(compiled_mod.find_compiler() is None, reason="no C compiler")

SCALARS = (
    "stride_time",
    "stance_time",
    "stride_length",
    "mean_velocity",
    "int_actuation",
    "int_hip_surface",
    "actuation_work",
    "peak_friction",
    "peak_grf",
    "peak_actuation",
    "peak_ground_force",
    "ground_friction",
    "bearing_time",
    "slip_load",
    "stick_friction",
)


def _assert_same(a: StrideResult, b: StrideResult) -> None:
    assert a.status == b.status
    assert a.events == b.events
    np.testing.assert_allclose(a.state, b.state, rtol=0, atol=TOL)
    for name in SCALARS:
        assert getattr(a, name) == pytest.approx(getattr(b, name), rel=TOL, abs=TOL), name


JOINT_TORQUE_WINDOW = Leg(actuation=ActuationParams(model="joint_torque", gate="window", window=0.025))


@needs_compiler
@pytest.mark.parametrize("leg", [Leg(), JOINT_TORQUE_WINDOW], ids=["external", "joint_torque_window"])
def test_compiled_and_vm_strides_agree(leg: Leg) -> None:
    dist = HipDisturbance(pulses=(SquarePulse(leg.body_weight, 0.1, 0.01),))
    fast = leg.with_(backend="compiled").strides(STATES, THETAS, disturbance=dist)
    vm = leg.with_(backend="vm").strides(STATES, THETAS, disturbance=dist)
    assert [r.status for r in fast] == [Status.OK, Status.OK]
    for a, b in zip(fast, vm, strict=True):
        _assert_same(a, b)


@needs_compiler
def test_compiled_and_vm_trajectories_agree() -> None:
    a = Leg(backend="compiled").stride(S0, THETAS[0], trajectory=True)
    b = Leg(backend="vm").stride(S0, THETAS[0], trajectory=True)
    _assert_same(a, b)
    np.testing.assert_allclose(a.trajectory.t, b.trajectory.t, rtol=0, atol=TOL)
    np.testing.assert_allclose(a.trajectory.x, b.trajectory.x, rtol=0, atol=TOL)
    np.testing.assert_array_equal(a.trajectory.stick, b.trajectory.stick)


@needs_compiler
def test_compiled_and_vm_rollouts_agree() -> None:
    leg = Leg()
    x0 = leg.full_state(S0)
    x0[3] += 0.05
    a = leg.with_(backend="compiled").rollout(x0, 0.15, THETAS[0])
    b = leg.with_(backend="vm").rollout(x0, 0.15, THETAS[0])
    assert a.status == b.status == Status.FINISHED
    assert a.t.shape == b.t.shape
    np.testing.assert_allclose(a.t, b.t, rtol=0, atol=TOL)
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=TOL)
    np.testing.assert_allclose(a.trajectory.ground, b.trajectory.ground, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(a.trajectory.contact, b.trajectory.contact)
    assert a.int_actuation == pytest.approx(b.int_actuation, rel=TOL, abs=TOL)


@pytest.fixture
def no_compiler(monkeypatch: pytest.MonkeyPatch, tmp_path):
    """No C compiler on the system, and an empty cache (no compiled library can be reused)."""
    monkeypatch.setattr(compiled_mod, "find_compiler", lambda: None)
    monkeypatch.setenv("SEBIC_CACHE", str(tmp_path))
    compiled_mod._compiled_functions.cache_clear()
    yield tmp_path
    compiled_mod._compiled_functions.cache_clear()  # forget nothing of the fake environment


def test_auto_falls_back_to_vm_without_compiler(no_compiler) -> None:
    leg = Leg(backend="auto")
    with pytest.warns(RuntimeWarning, match="virtual machine"):
        r = leg.stride(S0, THETAS[0])
    assert r.status == Status.OK
    _assert_same(r, Leg(backend="vm").stride(S0, THETAS[0]))
    assert not list(no_compiler.iterdir()), "nothing is compiled or cached"


def test_compiled_backend_raises_without_compiler(no_compiler) -> None:
    with pytest.raises(RuntimeError, match="compiler"):
        Leg(backend="compiled").stride(S0, THETAS[0])


def test_vm_backend_never_warns(no_compiler) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = Leg(backend="vm").stride(S0, THETAS[0])
    assert r.status == Status.OK


def test_unknown_backend_is_rejected() -> None:
    with pytest.raises(ValueError, match="backend"):
        Leg(backend="gpu")
