"""``sebic basins``: the files written, the manifest, and the printed summary against basins.json."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from sebic.analysis.basins import BasinResults, summary_lines
from sebic.cli import app
from sebic.outputs import MANIFEST


def test_basins_writes_its_results_and_figures(tmp_path: Path) -> None:
    out = tmp_path / "basins"
    args = ["basins", "--controllers", "open-loop", "--samples", "8", "--seed", "4", "--jobs", "1", "--out", str(out)]
    res = CliRunner().invoke(app, [*args, "--quiet"])
    assert res.exit_code == 0, res.output
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["command"] == "basins"
    assert manifest["files"] == ["basins.json", "figures/basin_rays.png", "figures/basin_shares.png"]
    results = BasinResults.load(out / "basins.json")
    assert results.profile == "paper" and results.names == ("open-loop",)
    assert results.sampling.samples == 8 and results.sampling.seed == 4 and results.sampling.counts == (1,) * 8
    for line in summary_lines(results)[1:]:
        assert line in res.stdout
    for png in ("basin_rays.png", "basin_shares.png"):
        assert (out / "figures" / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_basins_gait_perturbs_that_gait_and_records_it(tmp_path: Path) -> None:
    from sebic.optim import Gait

    capped = Path("sebic/data/gait_realisable_capped.json")
    out = tmp_path / "basins"
    args = ["basins", "--profile", "realisable", "--gait", str(capped), "--controllers", "lqr"]
    res = CliRunner().invoke(app, [*args, "--samples", "8", "--jobs", "1", "--out", str(out), "--quiet"])
    assert res.exit_code == 0, res.output
    results = BasinResults.load(out / "basins.json")
    gait = Gait.load(capped)
    assert results.gait == capped.name and results.profile == "realisable"
    assert results.s_star == tuple(gait.impact_state)
    assert json.loads((out / MANIFEST).read_text())["options"]["gait"] == str(capped)
    baseline = BasinResults.load(Path("sebic/data/basins_realisable.json"))
    assert baseline.gait is None and baseline.s_star != results.s_star
