"""Stride-map Jacobians: stable under the difference step, and a second-order accurate linearisation."""

import numpy as np
import pytest

from sebic.model import Leg, sigma_for_width

S0 = np.array([-np.pi / 2 + 0.25, -0.35, 0.0, 0.0, 1.0, -0.5])
THETA = np.array([100.0, 900.0, sigma_for_width(0.05), sigma_for_width(0.05), 0.05, 0.05])


@pytest.fixture(scope="module")
def jac():
    return Leg().stride_jacobian(S0, THETA)


def test_jacobian_does_not_depend_on_the_difference_step(jac):
    other = Leg().stride_jacobian(S0, THETA, rel_step=1e-6)
    assert jac.ok and other.ok
    np.testing.assert_allclose(other.A, jac.A, rtol=2e-3, atol=1e-5)
    np.testing.assert_allclose(other.B, jac.B, rtol=2e-3, atol=1e-9)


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
        change = np.max(np.abs(r.impact_state - jac.nominal.impact_state))
        assert errors[-1] < 0.1 * change
    # Quartering the perturbation divides a second-order remainder by about 16.
    assert errors[0] / errors[1] > 8


def test_metric_jacobian_matches_a_one_sided_difference(jac):
    leg = Leg()
    h = 1e-4
    r = leg.stride(S0 + np.array([0, 0, 0, 0, h, 0]), THETA)
    slope = (r.stride_time - jac.nominal.stride_time) / h
    assert slope == pytest.approx(jac.metrics_ds[0, 4], rel=2e-2, abs=1e-6)
