"""Rollout trajectories: compiled outputs equal the VM's, sampling keeps every k-th step and every
event, the memory cap refuses oversized trajectories up front, and runs end within their budgets."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from sebic.model import Leg, SimulationSettings, Status, sigma_for_width
from sebic.model import compiled as compiled_mod
from sebic.model.trajectory import Samples

FIELDS = ("t", "x", "ground", "actuation", "f_v", "disturbance", "contact", "stick", "foot")
S0 = np.array([-math.pi / 2 + 0.25, -0.35, 0.0, 0.0, 1.0, -0.5])
THETA = np.array([100.0, 900.0, sigma_for_width(0.05), sigma_for_width(0.05), 0.05, 0.05])

needs_compiler = pytest.mark.skipif(compiled_mod.find_compiler() is None, reason="no C compiler")


def drop_state(leg: Leg, height: float = 0.05) -> np.ndarray:
    """At rest, thigh down, knee flexed, foot ``height`` above the ground (examples/drop.toml)."""
    q = np.array([-1.5707963, -0.35, 0.0, 0.0])
    foot = leg.foot_position(q)
    return np.array([q[0], q[1], -foot[0], height - foot[1], 0.0, 0.0, 0.0, 0.0])


def hop_state(leg: Leg) -> np.ndarray:
    """Above a touchdown, falling and moving forward: with ``THETA`` it hops (many events)."""
    x0 = leg.full_state(S0)
    x0[3] += 0.05
    return x0


def _assert_same(a, b, atol: float = 0.0) -> None:
    assert a.t.shape == b.t.shape
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        if x.dtype == bool or atol == 0.0:
            np.testing.assert_array_equal(x, y, err_msg=name)
        else:
            np.testing.assert_allclose(x, y, rtol=0, atol=atol, err_msg=name)


@needs_compiler
def test_compiled_and_vm_rollout_trajectories_agree() -> None:
    leg = Leg()
    x0 = hop_state(leg)
    a = leg.with_(backend="compiled").rollout(x0, 0.4, THETA)
    b = leg.with_(backend="vm").rollout(x0, 0.4, THETA)
    assert a.status == b.status == Status.FINISHED
    assert np.count_nonzero(np.diff(a.trajectory.contact)) >= 10, "lands and bounces (events)"
    _assert_same(a.trajectory, b.trajectory, atol=1e-12)


@needs_compiler
def test_compiled_and_vm_stride_trajectories_agree() -> None:
    a = Leg(backend="compiled").stride(S0, THETA, trajectory=True)
    b = Leg(backend="vm").stride(S0, THETA, trajectory=True)
    assert a.status == b.status == Status.OK
    _assert_same(a.trajectory, b.trajectory, atol=1e-12)


@needs_compiler
def test_compiled_outputs_equal_the_vm_outputs_on_the_same_samples() -> None:
    leg = Leg(backend="compiled")
    x0, th = hop_state(leg), THETA[:, None]
    params = leg.param_vector(stride_mode=False, t_stop=0.3)[:, None]
    z0 = leg._initial_z(x0[None, :], np.zeros(1), in_stride=False, ground=True)
    sim = compiled_mod.chunk_functions(leg.settings.chunk, "compiled")
    samples = Samples(z0[:, 0])
    leg._advance(sim, z0, th, params, leg.settings.step_budget(0.3), samples)
    fast = leg._trajectory(sim, samples, th, params)
    slow = leg._trajectory(compiled_mod.vm_functions(leg.settings.chunk), samples, th, params)
    _assert_same(fast, slow)


def _event_rows(traj) -> tuple[np.ndarray, np.ndarray]:
    """Rows of located events (contact or stick changes) and of their left limits (the rows before)."""
    mode = traj.contact.astype(int) * 2 + traj.stick.astype(int)
    events = np.flatnonzero(mode[1:] != mode[:-1]) + 1
    return events, events - 1


@pytest.mark.parametrize("k", [7, 50])
def test_sample_every_keeps_every_kth_step_and_all_events(k: int) -> None:
    leg = Leg()
    x0 = hop_state(leg)
    full = leg.rollout(x0, 0.4, THETA).trajectory
    thin = leg.rollout(x0, 0.4, THETA, sample_every=k).trajectory
    events, lefts = _event_rows(full)
    assert len(events) >= 10
    steps = np.setdiff1d(np.arange(len(full.t)), lefts)  # distinct steps, in order (z0 is 0)
    keep = set(steps[::k]) | set(events) | set(lefts) | {len(full.t) - 1}
    idx = np.array(sorted(keep))
    assert len(thin.t) == len(idx) < len(full.t)
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(thin, name), getattr(full, name)[idx], err_msg=name)


def test_oversized_rollout_is_refused_before_simulating() -> None:
    leg = Leg()
    start = time.perf_counter()
    with pytest.raises(ValueError, match=r"up to \d+ MiB.*sample_every") as info:
        leg.rollout(drop_state(leg), 1e6)
    assert time.perf_counter() - start < 1.0
    assert "max_bytes" in str(info.value)
    with pytest.raises(ValueError, match="max_bytes"):
        leg.rollout(drop_state(leg), 1.0, max_bytes=1000)
    with pytest.raises(ValueError, match="sample_every"):
        leg.rollout(drop_state(leg), 1.0, sample_every=0)


@pytest.mark.parametrize(
    ("field", "value"),
    [("h_ground", 1e-12), ("h_ground", 0.05), ("h_air", 1e-7), ("h_air", 0.5), ("t_max", 1e4), ("max_wall_time", 0)],
)
def test_settings_out_of_range_are_rejected(field: str, value: float) -> None:
    kwargs = {field: value}
    if field == "h_ground" and value > 0.02:
        kwargs["h_air"] = 0.02
    with pytest.raises(ValueError, match=rf"SimulationSettings\.{field}"):
        SimulationSettings(**kwargs)


def test_wall_time_budget_ends_the_run_diverged() -> None:
    leg = Leg(settings=SimulationSettings(max_wall_time=1e-6, chunk=16))
    leg.rollout(drop_state(leg), 0.01)  # compiles (or loads) this chunk size first: not part of the budget
    start = time.perf_counter()
    r = leg.rollout(drop_state(leg), 5.0)
    assert time.perf_counter() - start < 5.0
    assert r.status == Status.DIVERGED
    assert r.t[-1] < 5.0


def test_step_budget_ends_the_run_diverged(monkeypatch: pytest.MonkeyPatch) -> None:
    leg = Leg(settings=SimulationSettings(chunk=16))
    assert leg.settings.step_budget(1.0) == 20 * 5000 + 10_000
    monkeypatch.setattr(SimulationSettings, "step_budget", lambda self, duration: 100)
    r = leg.rollout(drop_state(leg), 1.0)
    assert r.status == Status.DIVERGED
    assert r.t[-1] < 0.5
    assert leg.stride(S0, THETA).status == Status.DIVERGED
