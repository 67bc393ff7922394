"""Robustness studies run apart and merged: equal to the study of all their controllers run together
(everything but the timings), and refused with the difference named when they measured other things."""

from __future__ import annotations

import dataclasses
import json

import pytest

from sebic.analysis.robustness import RobustnessResults, compute_robustness, merge_studies
from sebic.optim import Gait, load_baseline


@pytest.fixture(scope="module")
def gait() -> Gait:
    return load_baseline()


@pytest.fixture(scope="module")
def apart(gait: Gait) -> tuple[RobustnessResults, RobustnessResults]:
    return tuple(compute_robustness([name], quick=True, gait=gait) for name in ("open-loop", "lqr"))


def _measured(results: RobustnessResults) -> str:
    data = results.to_dict()
    del data["timings"]
    data["sweep"]["wall_time"] = None
    return json.dumps(data, sort_keys=True)


def test_merged_studies_are_the_study_run_together(gait: Gait, apart: tuple[RobustnessResults, ...]) -> None:
    together = compute_robustness(["open-loop", "lqr"], quick=True, gait=gait)
    merged = merge_studies(*apart)
    assert merged.controllers == ("open-loop", "LQR") == together.controllers
    assert _measured(merged) == _measured(together)
    assert merged.timings["total"] == pytest.approx(sum(a.timings["total"] for a in apart))
    assert merge_studies(apart[0]) == apart[0]


def test_studies_of_other_things_are_refused(apart: tuple[RobustnessResults, ...]) -> None:
    one, other = apart
    with pytest.raises(ValueError, match="differ in quick"):
        merge_studies(one, dataclasses.replace(other, quick=False))
    with pytest.raises(ValueError, match="differ in profile"):
        merge_studies(one, dataclasses.replace(other, profile="realisable"))
    with pytest.raises(ValueError, match="differ in gait"):
        merge_studies(one, dataclasses.replace(other, gait="codesign.json"))
    with pytest.raises(ValueError, match=r"controllers in more than one study: \['open-loop'\]"):
        merge_studies(one, one)
    with pytest.raises(ValueError, match="one study ran the pulse sweep and another did not"):
        merge_studies(one, dataclasses.replace(other, sweep=None))
    grid = dataclasses.replace(other.sweep.grid, widths=tuple(2 * w for w in other.sweep.grid.widths))
    with pytest.raises(ValueError, match="swept different pulse grids"):
        merge_studies(one, dataclasses.replace(other, sweep=dataclasses.replace(other.sweep, grid=grid)))
    with pytest.raises(ValueError, match="no studies given"):
        merge_studies()
