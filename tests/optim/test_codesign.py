"""Co-design: springs and dampers as unknowns beside the gait."""

import numpy as np

from sebic.optim import BaselineOptions, load_baseline, optimise_gait
from sebic.optim.collocation import PASSIVE_BOUNDS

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
