"""The paper-claims table: the two-Gaussian fit and each row's verdict against its definition."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from sebic.report import claims
from sebic.report.claims import (
    ProfileEvidence,
    claim_rows,
    fit_gaussians,
    friction_verdict,
    grf_verdict,
    push_verdict,
    stable_verdict,
    stance_verdict,
    two_gaussians,
)


def test_fit_recovers_a_synthetic_two_gaussian_signal() -> None:
    t = np.linspace(0.0, 0.12, 400)
    true = (2.5, 0.03, 0.008, 1.6, 0.08, 0.012)
    fit = fit_gaussians(t, two_gaussians(t, *true))
    np.testing.assert_allclose(fit.two, true, rtol=1e-3)
    assert fit.r2_two > 0.9999 and fit.r2_one < 0.95 and fit.peaks == 2
    assert grf_verdict(fit) == "yes"


def test_one_gaussian_fits_as_one_peak_and_is_only_partly_two() -> None:
    t = np.linspace(0.0, 0.1, 300)
    y = claims.gaussian(t, 3.0, 0.05, 0.01)
    fit = fit_gaussians(t, y)
    np.testing.assert_allclose(fit.one, (3.0, 0.05, 0.01), rtol=1e-4)
    assert fit.r2_one > 0.9999 and fit.peaks == 1 and grf_verdict(fit) == "partly"


def test_noise_fits_badly() -> None:
    t = np.linspace(0.0, 0.1, 300)
    y = np.random.default_rng(0).uniform(0.0, 1.0, t.size)
    fit = fit_gaussians(t, y)
    assert fit.r2_two < claims.R2_GOOD and grf_verdict(fit) == "no"


def test_fit_refuses_bad_input() -> None:
    with pytest.raises(ValueError, match="at least 8"):
        fit_gaussians(np.arange(3.0), np.ones(3))
    with pytest.raises(ValueError, match="no positive peak"):
        fit_gaussians(np.arange(10.0), np.zeros(10))


def test_stance_verdict_flips_at_the_tolerances() -> None:
    assert stance_verdict(0.44, 0.36) == "yes"
    assert stance_verdict(0.46, 0.44) == "partly"  # contact stance left the +-5 % band
    assert stance_verdict(0.53, 0.48) == "partly"
    assert stance_verdict(0.51, 0.51) == "no"
    assert stance_verdict(0.16, 0.15) == "no"


def test_friction_verdict_flips_when_a_demand_crosses_0_8() -> None:
    assert friction_verdict(0.8, 0.8) == "yes"
    assert friction_verdict(0.8, 0.801) == "partly"
    assert friction_verdict(0.9, 0.9) == "no"
    assert friction_verdict(0.79, None) == "yes" and friction_verdict(0.81, None) == "no"


def test_stable_verdict() -> None:
    assert stable_verdict(1.5, 0.99, None) == "yes"
    assert stable_verdict(1.5, 1.01, 0.6) == "partly"
    assert stable_verdict(1.5, 1.01, 1.2) == "no"
    assert stable_verdict(1.6, 0.5, 0.3) == "no"  # not near 1.5 m/s


def results(recoveries: dict[tuple[str, int], int | None], survived: bool = True) -> SimpleNamespace:
    """Fake robustness results: one controller per (name, direction) case of the 100 % BW pulse."""
    cases = [
        SimpleNamespace(
            controller=name,
            push=SimpleNamespace(key="pulse_100bw_0.1s", amplitude=100.0 * d),
            recovery=rec,
            survived=survived,
        )
        for (name, d), rec in recoveries.items()
    ]
    return SimpleNamespace(cases=cases, limits=[], quick=False)


def test_table3_verdict_takes_the_best_controller_and_flips_at_the_paper_count() -> None:
    key = "pulse_100bw_0.1s"
    ok = results({("LQR", 1): 12, ("MPC", 1): 10, ("LQR", -1): 4})
    assert push_verdict(ok, key) == ("+x: MPC in 10; -x: LQR in 4", "yes")
    slow = results({("LQR", 1): 11, ("LQR", -1): 4})
    assert push_verdict(slow, key)[1] == "partly"
    none = results({("LQR", 1): None, ("LQR", -1): None}, survived=False)
    assert push_verdict(none, key) == ("+x: none recovers (all fall); -x: none recovers (all fall)", "no")
    # a winner whose own undisturbed gait needs more friction than the profile allows is marked
    marked = push_verdict(ok, key, {"MPC": 0.9, "LQR": 0.8}, 0.8)
    assert marked == ("+x: MPC in 10 (whose own gait needs ground friction 0.90); -x: LQR in 4", "yes")
    assert push_verdict(ok, key, {"MPC": 0.9}) == push_verdict(ok, key)  # no limit, no mark


def test_rows_say_not_shipped_without_a_robustness_study() -> None:
    t = np.linspace(0.0, 0.1, 200)
    e = ProfileEvidence(
        "x", 0.4, 0.4, 0.7, 0.75, 100, t, two_gaussians(t, 2, 0.03, 0.01, 1.5, 0.07, 0.01), 1.5, 0.8, 0.4, None
    )
    rows = {r.key: r for r in claim_rows(e)}
    assert [rows[k].verdict for k in ("stance", "friction", "grf", "stable")] == ["yes"] * 4
    assert rows["constant_14bw"].verdict == "n/a" and "robustness_x.json" in rows["constant_14bw"].measured
    md = claims.claims_markdown([e])
    assert md.splitlines()[0] == "| claim | paper | x: measured | x: reproduced? |"
    assert md.count("**yes**") == 4
