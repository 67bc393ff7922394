"""`sebic report` end to end (what `make report` runs): every section, every figure, rendered in Chromium."""

from __future__ import annotations

import re

import pytest

from sebic.report.build import build_report
from tests.report.test_browser_render import CHROMIUM, render

SECTIONS = (
    "## The model",
    "## Equations of motion",
    "## The baseline gait",
    "## Profiles: the paper's leg and a realisable one",
    "## Passive-element designs",
    "## The learned policy (TD3)",
    "## Robustness to pushes at the hip",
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
    assert len(referenced) >= 20 and len(set(referenced)) == len(referenced)
    assert all((out / f).is_file() for f in referenced)
    # the shipped policy meets its targets in the evaluation table (RL is the last column)
    rows = [ln for ln in md.splitlines() if ln.startswith("| no termination over 100 strides")]
    assert rows and rows[0].rstrip(" |").endswith("yes")
    prof = md[md.index("## Profiles") : md.index("## Which gaits exist")]
    assert "| paper | external |" in prof and "| realisable | joint_torque |" in prof
    realisable_row = next(ln for ln in prof.splitlines() if ln.startswith("| realisable"))
    assert realisable_row.rstrip(" |").endswith("yes")  # the shipped gait meets its profile's limits
    robustness = md[md.index("## Robustness to pushes at the hip") :]
    for controller in ("open-loop", "LQR", "RL"):
        assert f"| {controller} |" in robustness, controller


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
