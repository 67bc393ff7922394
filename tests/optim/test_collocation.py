"""The collocation NLP: it reproduces a simulated stride (as a boundary-value problem) and closes
a periodic gait by continuation."""

import numpy as np
import pytest

from sebic.model import Leg
from sebic.model.leg import IMPACT_INDEX
from sebic.optim.action_scaling import to_unit
from sebic.optim.baseline import KICK_GUESS
from sebic.optim.collocation import GaitNLP, _collocation_coefficients
from sebic.optim.collocation_options import CollocationOptions


def test_collocation_coefficients_integrate_polynomials_exactly():
    import casadi as ca

    tau = [0.0, *ca.collocation_points(3, "radau")]
    C, D, B = _collocation_coefficients(tau)
    assert D.sum() == pytest.approx(1.0)
    for k in range(4):  # quadrature of t^k on [0, 1], derivative of t^k at the points
        assert sum(B[j] * tau[j] ** k for j in range(4)) == pytest.approx(1 / (k + 1))
        for j in range(1, 4):
            assert sum(C[r, j] * tau[r] ** k for r in range(4)) == pytest.approx(k * tau[j] ** (k - 1) if k else 0)


@pytest.fixture(scope="module")
def kick():
    leg = Leg()
    s, th = KICK_GUESS
    return leg, s, th, leg.stride(s, th, trajectory=True)


def test_collocated_stride_follows_the_simulated_one(kick):
    leg, s, th, stride = kick
    nlp = GaitNLP(leg, CollocationOptions(periodic=False, max_iter=100))
    nlp.opti.subject_to(nlp.s == s)
    nlp.opti.subject_to(nlp.u == to_unit(th))
    nlp.guess_from_stride(stride, th)
    res = nlp.solve()
    assert res.ok
    # Phase durations from the events; the next impact state within the smoothing's reach.
    assert res.stance_time == pytest.approx(stride.stance_time, rel=0.1)
    assert res.stance_time + res.flight_time == pytest.approx(stride.stride_time, rel=0.05)
    next_state = res.x[-1][IMPACT_INDEX]
    assert np.max(np.abs(next_state[:2] - stride.impact_state[:2])) < 0.05
    np.testing.assert_allclose(res.x[0][IMPACT_INDEX], s, atol=1e-9)
    # Foot on the ground at both ends.
    assert abs(leg.foot_position(res.x[-1][:4])[1]) < 1e-8


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"n_stance": 0}, "n_stance"),
        ({"degree": 2.5}, "degree"),
        ({"scheme": "euler"}, "scheme"),
        ({"objective": "speed"}, "objective"),
        ({"stance_fraction": (0.6, 0.3)}, "stance_fraction"),
        ({"friction": -0.8}, "friction"),
        ({"free_passive": ("k_foo",)}, "free_passive"),
    ],
)
def test_options_name_the_bad_field(changes, field):
    with pytest.raises(ValueError, match=field):
        CollocationOptions(**changes)
