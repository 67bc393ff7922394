"""The shipped gait survey: every entry is a gait of the simulator that meets its stated constraints."""

import json
from importlib.resources import files

import numpy as np
import pytest

from sebic.model import ActionBounds, ActuationParams, Leg
from sebic.optim.gait_search import stick_time_fraction

SURVEY = json.loads(files("sebic.data").joinpath("gait_survey.json").read_text())["gaits"]


@pytest.mark.parametrize("gait", SURVEY, ids=[g["name"] for g in SURVEY])
def test_survey_gait_is_a_fixed_point_within_its_constraints(gait):
    bounds = ActionBounds.hardware() if gait["bounds"] == "hardware" else ActionBounds()
    leg = Leg(actuation=ActuationParams(model=gait["model"], bounds=bounds))
    s, th = np.array(gait["s"]), np.array(gait["theta"])
    assert bounds.contains(th)
    r = leg.stride(s, th, trajectory=True)
    assert r.ok
    assert np.max(np.abs(r.impact_state - s)) < 1e-6
    assert r.int_hip_surface == 0.0
    if gait["constraints"].startswith("b"):
        assert 0.30 <= r.stance_fraction <= 0.60
        assert r.peak_friction <= 0.8 + 1e-6
    if "stick" in gait["constraints"]:
        assert stick_time_fraction(r) >= 0.10
    else:
        assert r.mean_velocity == pytest.approx(1.5, rel=1e-4)
