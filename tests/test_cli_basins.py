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
