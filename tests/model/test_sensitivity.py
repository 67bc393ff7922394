"""Stride-map Jacobians: AD agrees with finite differences and is a second-order linearisation."""

import numpy as np
import pytest

from sebic.model import Leg, sigma_for_width

S0 = np.array([-np.pi / 2 + 0.25, -0.35, 0.0, 0.0, 1.0, -0.5])
THETA = np.array([100.0, 900.0, sigma_for_width(0.05), sigma_for_width(0.05), 0.05, 0.05])


@pytest.fixture(scope="module")
def jac():
    return Leg().stride_jacobian(S0, THETA)


def test_ad_nominal_is_the_simulated_stride(jac):
    r = Leg().stride(S0, THETA)
    assert jac.ok
    np.testing.assert_allclose(jac.nominal.impact_state, r.impact_state, atol=1e-12)


def test_ad_agrees_with_central_differences(jac):
    fd = Leg().stride_jacobian(S0, THETA, method="fd", rel_step=1e-4)
    np.testing.assert_allclose(jac.A, fd.A, atol=1e-4)
    scale = np.abs(fd.B).max(axis=0)
    np.testing.assert_allclose(jac.B / scale, fd.B / scale, atol=1e-3)
    np.testing.assert_allclose(jac.metrics_ds, fd.metrics_ds, atol=1e-4)


def test_linearisation_error_is_second_order(jac):
    leg = Leg()
    rng = np.random.default_rng(3)
    direction_s = rng.normal(size=6) * 1e-2
    direction_t = rng.normal(size=6) * np.array([10.0, 10.0, 50.0, 50.0, 1e-3, 1e-3])
    errors = []
    for scale in (1.0, 0.25):
        ds, dt = scale * direction_s, scale * direction_t
        r = leg.stride(S0 + ds, THETA + dt)
        predicted = jac.nominal.impact_state + jac.A @ ds + jac.B @ dt
        errors.append(np.max(np.abs(r.impact_state - predicted)))
        assert errors[-1] < 0.05 * np.max(np.abs(r.impact_state - jac.nominal.impact_state))
    assert errors[0] / errors[1] > 8  # quartering the step divides a second-order remainder by ~16


def test_stride_time_derivative_matches_a_secant(jac):
    h = 1e-3
    e = np.zeros(6)
    e[4] = h
    rp, rm = Leg().stride(S0 + e, THETA), Leg().stride(S0 - e, THETA)
    assert (rp.stride_time - rm.stride_time) / (2 * h) == pytest.approx(jac.metrics_ds[0, 4], rel=2e-2)


def test_passive_parameter_derivatives_match_central_differences(jac):
    from dataclasses import replace

    leg = Leg()
    full = leg.stride_jacobian(S0, THETA, passive=True)
    np.testing.assert_allclose(full.A, jac.A, atol=1e-12)
    for i, name in enumerate(("k_hip", "k_knee", "b_hip", "b_knee", "rest_hip", "rest_knee")):
        h = 1e-4 * max(1.0, abs(getattr(leg.passive, name)))
        plus = leg.with_(passive=replace(leg.passive, **{name: getattr(leg.passive, name) + h})).stride(S0, THETA)
        minus = leg.with_(passive=replace(leg.passive, **{name: getattr(leg.passive, name) - h})).stride(S0, THETA)
        fd = (plus.impact_state - minus.impact_state) / (2 * h)
        np.testing.assert_allclose(full.C[:, i], fd, atol=1e-4 * max(1.0, np.abs(fd).max()))


@pytest.mark.parametrize("passive", [False, True])
def test_the_compiled_derivative_gives_the_virtual_machines_numbers_to_the_bit(jac, passive):
    """The forward derivative compiled to C (the default backend) and on CasADi's VM: the same bits."""
    compiled = Leg(backend="compiled").stride_jacobian(S0, THETA, passive=passive)
    vm = Leg(backend="vm").stride_jacobian(S0, THETA, passive=passive)
    names = ("A", "B", "metrics_ds", "metrics_dtheta") + (("C", "metrics_dpassive") if passive else ())
    for name in names:
        np.testing.assert_array_equal(getattr(compiled, name), getattr(vm, name), err_msg=name)
    np.testing.assert_array_equal(compiled.A, jac.A)
