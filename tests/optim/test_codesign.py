"""Co-design: springs and dampers as unknowns beside the gait."""

import dataclasses

import numpy as np
import pytest

from sebic import profiles
from sebic.optim import BaselineOptions, load_baseline, optimise_gait
from sebic.optim.constrained import optimise_constrained, violations
from sebic.optim.design_variables import PASSIVE_BOUNDS

FREE = ("k_hip", "k_knee", "b_hip", "b_knee")


def test_codesign_lowers_effort_below_the_fixed_design_optimum():
    base = load_baseline()
    g = optimise_gait(base.leg, BaselineOptions(max_iter=3, free_passive=FREE), guess=(base.impact_state, base.theta))
    assert g.ok
    history = g.polish["effort_history"]
    assert history[0] == base.metrics["effort"] or abs(history[0] - base.metrics["effort"]) < 1e-6
    assert history[-1] < history[0]
    # The result is a gait of the co-designed leg, and its passive parameters moved within their bounds.
    r = g.leg.stride(g.impact_state, g.theta)
    assert np.max(np.abs(r.impact_state - g.impact_state)) < 1e-6
    moved = [name for name in FREE if getattr(g.leg.passive, name) != getattr(base.leg.passive, name)]
    assert moved
    for name in FREE:
        lo, hi = PASSIVE_BOUNDS[name]
        assert lo <= getattr(g.leg.passive, name) <= hi
    # Parameters not named stay as they were.
    assert g.leg.passive.rest_hip == base.leg.passive.rest_hip


def test_constrained_codesign_keeps_the_limits_on_the_leg_it_designs():
    """The SQP with a free knee damper: a gait of the new leg (not of the old), inside every limit."""
    prof = profiles.load("realisable")
    base = prof.baseline_gait()
    opts = prof.gait.options(max_iter=1, free_passive=("b_knee",))
    g = optimise_gait(base.leg, opts, guess=(base.impact_state, base.theta))
    assert g.ok, g.message
    assert g.leg.passive.b_knee < base.leg.passive.b_knee  # a damper only dissipates: less of it costs less
    assert g.metrics["effort"] < base.metrics["effort"]
    assert dataclasses.replace(g.leg.passive, b_knee=base.leg.passive.b_knee) == base.leg.passive
    r = g.leg.stride(g.impact_state, g.theta)
    assert np.max(np.abs(r.impact_state - g.impact_state)) < 1e-6
    assert np.max(np.abs(base.leg.stride(g.impact_state, g.theta).impact_state - g.impact_state)) > 1e-4
    assert not violations(g.leg, g.impact_state, g.theta, opts.constraints, opts.max_peak_bw)


@pytest.mark.parametrize("names", [("b_knee", "b_knee"), ("spring",)])
def test_bad_design_variables_are_refused(names):
    base = load_baseline()
    with pytest.raises(ValueError, match="free_passive"):
        optimise_constrained(base.leg, base.impact_state, base.theta, free_passive=names)
