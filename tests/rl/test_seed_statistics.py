"""IQM and stratified-bootstrap intervals over seeds, against hand-computed and enumerated cases."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from sebic.rl.seed_statistics import (
    aligned_curves,
    bootstrap_interval,
    iqm,
    iqm_curve,
    seed_statistics,
    strides_to_return,
    survival_rate,
)


def test_iqm_of_hand_cases():
    # 8 values: sorted 1 2 | 3 4 6 7 | 10 100 -> (3 + 4 + 6 + 7) / 4
    assert iqm([10, 1, 7, 3, 100, 4, 2, 6]) == 5.0
    # 5 values: scipy trims floor(5/4) = 1 from each end -> (3 + 5 + 9) / 3
    assert iqm([5, 1, 9, 3, 100]) == pytest.approx(17 / 3, abs=1e-15)
    assert iqm([0, 1, 2, 10]) == 1.5
    assert iqm(np.array([[10, 1], [7, 3], [100, 4], [2, 6]])) == 5.0  # runs x tasks, flattened


def test_the_interval_holds_the_iqm_and_reproduces_with_its_seed():
    x = [10, 1, 7, 3, 100, 4, 2, 6]
    low, high = bootstrap_interval(x, seed=3)
    assert low <= iqm(x) <= high and 1 <= low < high <= 100
    assert bootstrap_interval(x, seed=3) == (low, high)
    # the 50,000-resample interval lies on the distribution's atoms; a short bootstrap shows the seed
    assert bootstrap_interval(x, reps=200, seed=3) != bootstrap_interval(x, reps=200, seed=4)
    assert bootstrap_interval([2.5] * 5) == (2.5, 2.5)


def test_two_seeds_give_exactly_their_range():
    # a resample of 2 values has IQM a, (a+b)/2 or b with probabilities 1/4, 1/2, 1/4: the 2.5 % and 97.5 %
    # points are a and b
    assert bootstrap_interval([4.0, 1.0], reps=20_000) == (1.0, 4.0)


@pytest.mark.parametrize(("size", "expected"), [(0.95, (0.0, 10.0)), (0.8, (0.5, 6.0))])
def test_the_interval_matches_the_enumerated_bootstrap_distribution(size, expected):
    x = np.array([0.0, 1.0, 2.0, 10.0])
    draws = np.array(list(itertools.product(x, repeat=4)))  # all 256 equally likely resamples
    exact = np.sort([iqm(d) for d in draws])
    cdf = np.arange(1, len(exact) + 1) / len(exact)
    q_low, q_high = exact[np.searchsorted(cdf, (1 - size) / 2)], exact[np.searchsorted(cdf, (1 + size) / 2)]
    # both quantiles lie well inside an atom of the distribution (P(IQM = 0) = 13/256, P(<= 0.5) = 43/256, ...)
    assert bootstrap_interval(x, reps=50_000, size=size, seed=1) == (q_low, q_high) == expected


def test_runs_are_resampled_within_each_task():
    # every stratified resample holds four values of each column: the IQM stays within [5, 8]
    # (pooled resampling could draw all from the first column, IQM near 1.5)
    scores = np.array([[0, 10], [1, 11], [2, 12], [3, 13]], dtype=float)
    low, high = bootstrap_interval(scores, reps=20_000)
    assert 5.0 <= low < high <= 8.0


@pytest.mark.parametrize(("kwargs", "field"), [({"reps": 0}, "reps"), ({"size": 1.0}, "size")])
def test_bad_bootstrap_settings_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        bootstrap_interval([1.0, 2.0], **kwargs)


def _summary(seed, final, curve):
    return {"seed": seed, "final": final, "curve": [{"end": e, "mean_return": v} for e, v in curve]}


def test_seed_statistics_of_eight_seeds_with_survival_and_a_missing_metric():
    values = [10, 1, 7, 3, 100, 4, 2, 6]
    rows = [
        _summary(s, {"mean_return": v, "velocity_error": 0.01 * v, "effort": 20.0, "ground_friction_demand": None}, [])
        for s, v in zip(range(7, -1, -1), values, strict=True)
    ]
    out = seed_statistics(rows, survival={s: s / 8 for s in range(8)}, reps=5_000)
    assert out["mean_return"].iqm == 5.0 and out["mean_return"].seeds == tuple(range(8))
    assert out["mean_return"].values == tuple(values[::-1])  # seed order
    assert out["velocity_error"].iqm == pytest.approx(0.05)
    assert out["effort"].low == out["effort"].high == 20.0
    assert out["ground_friction_demand"].n == 0 and math.isnan(out["ground_friction_demand"].iqm)
    assert out["survival"].iqm == pytest.approx((2 + 3 + 4 + 5) / 32)
    assert seed_statistics(rows, reps=100)["survival"] is None
    with pytest.raises(ValueError, match="seed"):
        seed_statistics(rows, survival={0: 1.0})
    with pytest.raises(ValueError, match="repeat"):
        seed_statistics([rows[0], rows[0]])


def test_curves_are_aligned_on_the_union_of_evaluation_strides():
    rows = [
        _summary(0, {}, [(0, 1.0), (10, 2.0), (20, 3.0), (20, 3.5)]),  # the phase's start re-evaluates at 20
        _summary(1, {}, [(0, 5.0), (15, 6.0)]),  # stopped early: holds its last value
    ]
    grid, values = aligned_curves(rows)
    np.testing.assert_array_equal(grid, [0, 10, 15, 20])
    np.testing.assert_array_equal(values, [[1.0, 2.0, 2.0, 3.5], [5.0, 5.0, 6.0, 6.0]])
    curve = iqm_curve(rows, reps=500)
    np.testing.assert_array_equal(curve.iqm, [3.0, 3.5, 4.0, 4.75])
    assert np.all(curve.low <= curve.iqm) and np.all(curve.iqm <= curve.high)
    np.testing.assert_array_equal(curve.low, values.min(axis=0))  # two seeds: exactly their range


def test_survival_rate_counts_the_controllers_cases_and_sweep():
    results = {
        "cases": [{"controller": "RL", "survived": True}, {"controller": "LQR", "survived": False}],
        "sweep": {"cases": [{"controller": "RL", "survived": False}] * 2 + [{"controller": "RL", "survived": True}]},
    }
    assert survival_rate(results) == 0.5
    assert survival_rate(results, "LQR") == 0.0
    with pytest.raises(ValueError, match="open-loop"):
        survival_rate(results, "open-loop")


def test_strides_to_return_counts_demonstrations_and_the_first_evaluation_that_reaches_it():
    curve = [{"end": e, "phase3_return": r} for e, r in ((0, 3.0), (5000, 5.8), (10000, 5.5), (15000, 6.1))]
    warm = {"curve": curve, "demo_strides": 20000}
    assert strides_to_return(warm, 5.7) == 25000.0  # the first evaluation at or above, not the best
    assert strides_to_return(warm, 3.0) == 20000.0  # the cloned actor already there: the demonstrations
    assert strides_to_return({"curve": curve}, 6.0) == 15000.0  # a cold start has none
    assert strides_to_return(warm, 7.0) == math.inf
