"""Fixed points of the simulator's stride map (Newton polish) and their Floquet multipliers."""

import numpy as np
import pytest

from sebic.model import ActionBounds, ActuationParams, Leg
from sebic.optim.fixed_point import FixedPointResult, polish_fixed_point
from sebic.optim.floquet import floquet_multipliers, max_multiplier, multipliers_of

# The test gait (a stand-in for the optimiser's default gait until the NLP exists): 1.5 m/s,
# stride 0.305 s, stance 21 % with the foot sticking for most of it, E_t 28.8 N s/m, open-loop
# unstable (max |lambda| 1.77). Found by a random search over starts (keeping gaits whose foot
# sticks), reproducible as: one open-loop stride of Leg() from s0 = [-1.442, -0.284, 0.494,
# -0.641, 0.773, -1.808] with theta0 = [-45.342, 2238.893, 125169.7, 163260.3, 0.052, 0.063],
# then polish_fixed_point(leg, that stride's impact state, theta0, v_ref=1.5) (6 iterations,
# simulator of commit 06a3b25). Stored to full precision; the tests polish it first (0 to 2
# iterations), so that small changes of the simulator's numerics (event location, step sizes) do
# not break them, and require the polished gait to stay within 1e-4 of it.
S_STAR = np.array(
    [
        -1.5075822580576077,
        -0.42953027703348434,
        2.540521166323234,
        1.6808506197584543,
        0.4801061596388417,
        -1.0402675169529934,
    ]
)
THETA_STAR = np.array(
    [
        613.9716712459714,
        3657.3990315851743,
        124835.64990886195,
        157181.3931968578,
        0.051893112666226454,
        0.0625088913063251,
    ]
)
V_REF = 1.5

# A gait whose foot slides through the whole stance (polished from the open-loop hopping action
# [180, 1400, 2000, 3000, 0.05, 0.1] of the issue, v_ref=1.5): stance 71 %, never sticks.
S_SLIDE = np.array(
    [
        -1.794115270263246,
        -0.723338511877705,
        0.024825996129185943,
        2.245574365062429,
        1.4827190401647938,
        0.04336777077109256,
    ]
)
THETA_SLIDE = np.array(
    [
        99.75382212472515,
        1203.966668442459,
        1994.4004425437925,
        2948.18148031261,
        0.049830006781312955,
        0.10003999132714621,
    ]
)


@pytest.fixture(scope="module")
def leg():
    return Leg()


@pytest.fixture(scope="module")
def at_star(leg):
    return polish_fixed_point(leg, S_STAR, THETA_STAR, v_ref=V_REF)


@pytest.fixture(scope="module")
def star(at_star):
    """The polished test gait ``(s*, theta*)``."""
    assert at_star.ok, at_star.message
    return at_star.impact_state, at_star.theta


def assert_gait(leg: Leg, fp: FixedPointResult, v_ref: float | None) -> None:
    """``fp`` is a fixed point of ``leg.stride`` (checked with a fresh stride) at ``v_ref``, in bounds."""
    assert fp.ok, fp.message
    r = leg.stride(fp.impact_state, fp.theta)
    assert r.ok
    assert np.max(np.abs(r.impact_state - fp.impact_state)) <= 1e-6
    np.testing.assert_array_equal(r.impact_state, fp.stride.impact_state)  # the result is the simulator's
    assert fp.residual <= 1e-8
    if v_ref is not None:
        assert abs(r.mean_velocity / v_ref - 1) <= 5e-3
        assert abs(fp.speed_error) <= 1e-4
    assert leg.actuation.bounds.contains(fp.theta)
    assert fp.jacobian is not None and fp.jacobian.ok


def test_stored_gait_is_a_fixed_point(leg, at_star):
    assert_gait(leg, at_star, V_REF)
    assert at_star.iterations <= 3
    np.testing.assert_allclose(at_star.impact_state, S_STAR, atol=1e-4)
    np.testing.assert_allclose(at_star.theta, THETA_STAR, rtol=1e-4)
    r = at_star.stride
    assert 0.15 < r.stance_fraction < 0.3
    assert r.effort == pytest.approx(28.8, abs=0.1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_polish_from_a_perturbed_start_returns_to_a_fixed_point(leg, seed):
    rng = np.random.default_rng(seed)
    s0 = S_STAR + rng.normal(size=6) * np.array([0.02, 0.02, 0.1, 0.1, 0.02, 0.02])
    theta0 = THETA_STAR + rng.normal(size=6) * np.array([20.0, 20.0, 2e3, 2e3, 5e-4, 5e-4])
    start_gap = np.max(np.abs(leg.stride(s0, theta0).impact_state - s0))
    assert start_gap > 1e-2
    fp = polish_fixed_point(leg, s0, theta0, v_ref=V_REF)
    assert_gait(leg, fp, V_REF)
    assert 1 <= fp.iterations <= 30
    # The minimum-norm steps keep the gait near the start (the solutions form a family).
    assert np.max(np.abs(fp.impact_state - S_STAR)) < 0.2


def test_polish_reaches_another_speed(leg):
    fp = polish_fixed_point(leg, S_STAR, THETA_STAR, v_ref=1.6)
    assert_gait(leg, fp, 1.6)
    assert fp.stride.mean_velocity == pytest.approx(1.6, rel=1e-4)


def test_chord_steps_save_ad_passes_and_reach_the_same_fixed_point(leg, monkeypatch):
    """The chord steps (reusing the Jacobian once the residual is small) need fewer AD passes than
    Newton's, land on the same fixed point, and the result carries the Jacobian at its own point."""
    import sebic.optim.fixed_point as fixed_point

    passes = []
    real = Leg.stride_jacobian
    monkeypatch.setattr(Leg, "stride_jacobian", lambda self, *a, **k: passes.append(1) or real(self, *a, **k))
    chord = polish_fixed_point(leg, S_STAR, THETA_STAR, v_ref=1.6)
    n_chord = len(passes)
    passes.clear()
    monkeypatch.setattr(fixed_point, "CHORD_BELOW", 0.0)  # every step a Newton step
    newton = polish_fixed_point(leg, S_STAR, THETA_STAR, v_ref=1.6)
    assert_gait(leg, chord, 1.6)
    assert_gait(leg, newton, 1.6)
    assert n_chord < len(passes) == newton.iterations + 1
    np.testing.assert_allclose(chord.impact_state, newton.impact_state, atol=1e-8)
    np.testing.assert_allclose(chord.theta / newton.theta, 1.0, atol=1e-8)
    own = real(leg, chord.impact_state, chord.theta)
    np.testing.assert_array_equal(chord.jacobian.A, own.A)
    np.testing.assert_array_equal(chord.jacobian.B, own.B)


def test_with_the_action_fixed_the_fixed_point_is_isolated(leg, star):
    # No multiplier at 1: for a fixed action Newton on s alone returns to s* itself.
    s_star, theta_star = star
    s0 = s_star + np.array([0.01, -0.01, 0.05, -0.05, 0.01, 0.01])
    fp = polish_fixed_point(leg, s0, theta_star, v_ref=None, free_theta=False)
    assert_gait(leg, fp, None)
    np.testing.assert_array_equal(fp.theta, theta_star)
    assert np.isnan(fp.speed_error)
    np.testing.assert_allclose(fp.impact_state, s_star, atol=1e-6)


def test_polish_keeps_the_action_in_tighter_bounds(leg):
    # A_y* = 3657 N is outside these bounds: the start is clipped and the gait found inside.
    bounds = ActionBounds(upper=(2000.0, 3500.0, 1e6, 1e6, 0.3, 0.3))
    tight = leg.with_(actuation=ActuationParams(bounds=bounds))
    fp = polish_fixed_point(tight, S_STAR, THETA_STAR, v_ref=V_REF)
    assert_gait(tight, fp, V_REF)
    assert fp.theta[1] <= 3500.0


def test_failing_polish_reports_the_reason(leg):
    # With the action fixed, a 20 m/s gait is overdetermined (7 equations, 6 unknowns): no solution.
    fp = polish_fixed_point(leg, S_STAR, THETA_STAR, v_ref=20.0, free_theta=False)
    assert not fp.ok
    assert "not converged" in fp.message and "best max |S(s)-s|" in fp.message
    assert np.isfinite(fp.residual) and abs(fp.speed_error) > 1e-3
    # A start that never lifts off.
    fp = polish_fixed_point(leg, S_STAR, np.array([0.0, 0.0, 100.0, 100.0, 0.0, 0.0]), v_ref=V_REF)
    assert not fp.ok and "starting stride is not ok" in fp.message and fp.jacobian is None
    # Out of iterations.
    fp = polish_fixed_point(leg, S_STAR + 0.01, THETA_STAR, v_ref=V_REF, max_iter=0)
    assert not fp.ok and "max_iter" in fp.message and fp.iterations == 0


@pytest.mark.parametrize("kwargs", [{"v_ref": -1.0}, {"v_ref": 0.0}, {"tol": 0.0}, {"max_iter": -1}, {"max_iter": 2.5}])
def test_invalid_arguments_raise(leg, kwargs):
    with pytest.raises(ValueError):
        polish_fixed_point(leg, S_STAR, THETA_STAR, **kwargs)
    with pytest.raises(ValueError):
        polish_fixed_point(leg, S_STAR[:5], THETA_STAR)


# ---- Floquet multipliers ----------------------------------------------------------------------


def test_floquet_multipliers_match_finite_differences(leg, at_star, star):
    lam = floquet_multipliers(leg, *star)
    assert lam.shape == (6,) and np.iscomplexobj(lam)
    assert np.all(np.diff(np.abs(lam)) <= 1e-12)  # sorted by modulus, descending
    np.testing.assert_allclose(lam, multipliers_of(at_star.jacobian.A), atol=1e-12)
    # A 1e-3 step keeps differences robust to small jumps of the stride map (before commit 9ca4922
    # they were ~3e-6 here: noise ~3e-2 at the default 1e-4 step, ~3e-3 at 1e-3); now FD and AD
    # multipliers agree to ~1e-4 at this step and ~1e-6 at the default one.
    fd = leg.stride_jacobian(*star, method="fd", rel_step=1e-3)
    assert fd.ok
    lam_fd = np.linalg.eigvals(fd.A)
    for a, b in ((lam, lam_fd), (lam_fd, lam)):
        assert np.max(np.min(np.abs(a[:, None] - b[None, :]), axis=1)) < 2e-2
    assert max_multiplier(leg, *star) == pytest.approx(np.abs(lam[0]))


def test_sticking_gait_is_open_loop_unstable_with_no_multiplier_at_one(leg, star):
    lam = floquet_multipliers(leg, *star)
    assert np.abs(lam[0]) == pytest.approx(1.772, abs=0.01)
    assert np.min(np.abs(lam - 1.0)) > 0.1


def test_sliding_gait_has_an_exact_neutral_speed_direction(leg):
    # Galilean invariance of the sliding stance: v_x changes nothing but itself.
    fp = polish_fixed_point(leg, S_SLIDE, THETA_SLIDE, v_ref=V_REF)
    assert_gait(leg, fp, V_REF)
    np.testing.assert_allclose(fp.impact_state, S_SLIDE, atol=1e-4)
    jac = fp.jacobian
    np.testing.assert_allclose(jac.A[:, 4], np.eye(6)[4], atol=1e-9)
    lam = multipliers_of(jac.A)
    assert np.min(np.abs(lam - 1.0)) < 1e-9
    assert np.abs(lam[1]) < 0.95


def test_multipliers_reject_bad_input(leg):
    with pytest.raises(ValueError):
        multipliers_of(np.eye(5))
    with pytest.raises(ValueError, match="not ok"):
        floquet_multipliers(leg, S_STAR, np.array([0.0, 0.0, 100.0, 100.0, 0.0, 0.0]))
