"""`sebic report` end to end (what `make report` runs): every section, every figure, rendered in Chromium."""

from __future__ import annotations

import re

import pytest

from sebic.report.build import build_report
from sebic.report.shipped import data_file
from tests.report.test_browser_render import CHROMIUM, render

DATA = data_file("baseline.json").parent

SECTIONS = (
    "## The paper's claims, per profile",
    "## The model",
    "## Equations of motion",
    "## The baseline gait",
    "## Profiles: the paper's leg and a realisable one",
    "## Passive-element designs",
    "## The learned policy (TD3)",
    "## Robustness to pushes at the hip",
    "## Basins of attraction",
    "## Run metadata",
)


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("report")
    paths = build_report(out, progress=False)
    return out, paths


def test_report_has_every_section_and_figure(report):
    out, paths = report
    md = (out / "report.md").read_text()
    headings = re.findall(r"^## .*$", md, flags=re.M)
    for section in SECTIONS:
        assert any(h.startswith(section) for h in headings), (section, headings)
    referenced = re.findall(r"\]\((figures/[^)]+\.png)\)", md)
    assert len(referenced) >= 30 and len(set(referenced)) == len(referenced)
    assert all((out / f).is_file() for f in referenced)
    # the claims come first, with both profiles' columns and one row per claim
    claims = md[md.index("## The paper's claims") : md.index("## The model")]
    assert (
        "| claim | paper | paper: measured | paper: reproduced? | realisable: measured | realisable: reproduced? |"
        in claims
    )
    assert len([ln for ln in claims.splitlines() if ln.startswith("| ") and "**" in ln]) == 7
    # each profile's shipped policy meets its targets in its evaluation table (RL is the last column)
    rows = [ln for ln in md.splitlines() if ln.startswith("| no termination over 100 strides")]
    assert len(rows) == 2 and all(r.rstrip(" |").endswith("yes") for r in rows)
    base = md[md.index("## The baseline gait") : md.index("## Which gaits exist")]
    assert "| actuation | external | joint_torque |" in base
    assert "| profile limits met | yes | yes |" in base  # each shipped gait meets its profile's limits
    prof = md[md.index("## Profiles") : md.index("## The baseline gait")]
    assert "| paper | RL |" in prof and "| realisable | RL |" in prof
    robustness = md[md.index("## Robustness to pushes at the hip") : md.index("## Basins of attraction")]
    for profile in ("paper", "realisable"):
        part = robustness[robustness.index(f"### {profile} profile") :]
        if (DATA / f"robustness_{profile}.json").is_file():
            assert f"**Verdict, {profile} profile**" in part
            for controller in ("open-loop", "LQR", "MPC", "RL"):
                assert f"| {controller} |" in part, (profile, controller)
        else:
            assert part.split("\n\n")[1].startswith("**Not shipped:**")


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium (apt-get install chromium); .ci/run installs it")
def test_full_report_renders_every_image_in_chromium(report, tmp_path):
    out, _ = report
    page = (out / "index.html").read_text(encoding="utf-8")
    assert "src='figures/" not in page and 'src="figures/' not in page  # self-contained
    result = render(page, tmp_path)
    failed = [im for im in result["images"] if not im["ok"]]
    assert not failed, f"images that did not load: {failed[:3]}"
    n_figures = len(re.findall(r"\]\((figures/[^)]+\.png)\)", (out / "report.md").read_text()))
    assert sum(not im["equation"] for im in result["images"]) == n_figures
    assert result["errors"] == [] and result["console"] == []
