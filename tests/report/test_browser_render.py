"""The report's ``index.html`` renders in a real headless Chromium: every image loads, no console errors.

The page is built by the real report code (:class:`sebic.report.document.Document`) but kept small: a
couple of real figures, a generated equation rendered by mathtext, a table. A copy of the page gets
two injected scripts: one first in ``<head>`` that records errors (``window`` error events, which
include failed resource loads in the capture phase, unhandled rejections, ``console.error`` and
``console.warn``), and one that after ``load`` writes a JSON summary of every ``<img>`` (``complete``,
``naturalWidth``) and the recorded errors into ``<pre id="sebic-render-result">``. Chromium runs with
``--dump-dom`` and ``--enable-logging=stderr``; the test parses the dumped DOM and also fails on any
``CONSOLE`` line Chromium logs (the report has no scripts of its own, so it should log nothing).

Negative cases show the check can fail: a broken image data URI and a script error are detected.
Skipped only when Chromium (``/usr/bin/chromium``, Debian package ``chromium``) is not installed;
``.ci/run`` installs it.
"""

from __future__ import annotations

import html
import json
import os
import re
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sebic.model.codegen import EQUATIONS_DOC, GENERATED_DIR
from sebic.report.document import Document

CHROMIUM = "/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else shutil.which("chromium")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="headless Chromium not installed (/usr/bin/chromium; apt-get install chromium)"
)

RESULT_ID = "sebic-render-result"
#: First in <head>: record every error the page raises or logs.
CAPTURE_JS = """<script>
window.__sebicErrors = [];
window.addEventListener("error", function (e) {
  var t = e.target;
  if (t && t !== window && t.tagName) {
    var what = String(t.src || t.href).slice(0, 60);
    window.__sebicErrors.push("resource failed: <" + t.tagName.toLowerCase() + "> " + what);
  } else {
    window.__sebicErrors.push("error: " + e.message);
  }
}, true);
window.addEventListener("unhandledrejection", function (e) { window.__sebicErrors.push("rejection: " + e.reason); });
["error", "warn"].forEach(function (level) {
  var orig = console[level];
  console[level] = function () {
    window.__sebicErrors.push("console." + level + ": " + Array.prototype.join.call(arguments, " "));
    return orig.apply(console, arguments);
  };
});
</script>"""
#: Last in <body>: after load, summarise the images and the recorded errors as JSON in the DOM.
RESULT_JS = """<script>
window.addEventListener("load", function () {
  setTimeout(function () {
    var images = Array.prototype.map.call(document.images, function (img) {
      return {alt: (img.alt || "").slice(0, 80), equation: img.parentElement.className === "eq",
              complete: img.complete, width: img.naturalWidth, height: img.naturalHeight,
              ok: img.complete && img.naturalWidth > 0};
    });
    var out = document.createElement("pre");
    out.id = "RESULT_ID";
    out.textContent = JSON.stringify({images: images, errors: window.__sebicErrors});
    document.body.appendChild(out);
  }, 0);
});
</script>""".replace("RESULT_ID", RESULT_ID)
CONSOLE_LINE = re.compile(r":CONSOLE(?:[(:]\d+\)?)?\] (.*)$", re.MULTILINE)


def instrument(page: str) -> str:
    """``page`` with the capture script first in ``<head>`` and the result script last in ``<body>``."""
    head = page.index("<head>") + len("<head>")
    page = page[:head] + CAPTURE_JS + page[head:]
    body = page.rindex("</body>")
    return page[:body] + RESULT_JS + page[body:]


def render(page: str, tmp: Path) -> dict:
    """Load the instrumented ``page`` in headless Chromium; the summary plus Chromium's console lines."""
    path = tmp / "page.html"
    path.write_text(instrument(page), encoding="utf-8")
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-extensions",
        "--enable-logging=stderr",
        "--v=0",
        f"--user-data-dir={tmp / 'profile'}",
        "--virtual-time-budget=5000",
        "--dump-dom",
        path.as_uri(),
    ]
    env = {**os.environ, "HOME": str(tmp)}  # keep Chromium's caches out of the real home
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env, check=False)
    m = re.search(rf'<pre id="{RESULT_ID}">(.*?)</pre>', proc.stdout, re.DOTALL)
    assert proc.returncode == 0 and m, (
        f"chromium exited {proc.returncode} without the result element\n"
        f"stdout: {proc.stdout[-2000:]}\nstderr: {proc.stderr[-4000:]}"
    )
    result = json.loads(html.unescape(m.group(1)))
    result["console"] = CONSOLE_LINE.findall(proc.stderr)
    return result


def _png_width(png: bytes) -> int:
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">I", png[16:20])[0]


@pytest.fixture(scope="module")
def report_page(tmp_path_factory: pytest.TempPathFactory) -> tuple[Document, str]:
    """A small report written by the real code: two figures, generated equations, a table."""
    from sebic.optim import load_baseline
    from sebic.report.gait_figures import joint_figure
    from sebic.report.passive_figures import effort_heatmap, heatmap_axes
    from sebic.report.passive_section import load_shipped_table

    doc = Document(tmp_path_factory.mktemp("report"), "sebic render test")
    lines = (GENERATED_DIR / EQUATIONS_DOC).read_text().splitlines()
    equations = [ln for ln in lines if ln.startswith("$$")]
    d23 = next(ln for ln in equations if "D_{23}" in ln)
    doc.add(
        "## Equations\n\nThe equations of motion, generated by `sebic derive`, with inline $q$:\n\n"
        f"{equations[0]}\n{d23}"
    )
    gait = load_baseline()
    stride = gait.leg.stride(gait.impact_state, gait.theta, trajectory=True)
    doc.figure(joint_figure(stride), "joints", "Baseline: hip and knee over one stride.")
    table = load_shipped_table()
    doc.figure(
        effort_heatmap(table, *heatmap_axes(table), spring=table.grid.springs[0]),
        "heatmap",
        "E_t over the design grid.",
    )
    doc.add(
        "| quantity | value |\n|---|---|\n"
        f"| impact state | `{np.round(gait.impact_state, 4).tolist()}` |\n| E_t | {stride.effort:.3f} N s/m |"
    )
    paths = doc.write()
    page = next(p for p in paths if p.name == "index.html")
    return doc, page.read_text(encoding="utf-8")


def test_report_page_renders_every_image_without_console_errors(report_page, tmp_path):
    doc, page = report_page
    assert "src='figures/" not in page and 'src="figures/' not in page  # self-contained
    result = render(page, tmp_path)
    images = result["images"]
    n_equations = sum(im["equation"] for im in images)
    assert n_equations == page.count("<div class='eq'><img") == 2, "both display equations render as images"
    assert len(images) == len(doc.figures) + n_equations
    failed = [im for im in images if not im["ok"]]
    assert not failed, f"images that did not load: {failed}"
    assert result["errors"] == []
    assert result["console"] == []
    # The figures decode to the PNGs the Document made (width from the PNG header).
    figure_widths = [im["width"] for im in images if not im["equation"]]
    assert figure_widths == [_png_width(png) for png in doc.figures.values()]


def test_a_broken_image_is_detected(tmp_path):
    good = Document(tmp_path / "good", "t")
    page = good.html().replace(
        "</body>", "<p><img alt='broken' src='data:image/png;base64,iVBORw0KGgoAAAANSUhEUg=='></p></body>"
    )
    result = render(page, tmp_path)
    assert [im["alt"] for im in result["images"] if not im["ok"]] == ["broken"]
    assert any("resource failed: <img>" in e for e in result["errors"])


def test_a_console_error_is_detected(tmp_path):
    page = (
        Document(tmp_path / "doc", "t")
        .html()
        .replace("</body>", "<script>console.error('sebic-boom'); notAFunction();</script></body>")
    )
    result = render(page, tmp_path)
    assert any("sebic-boom" in e for e in result["errors"])
    assert any("notAFunction" in e for e in result["errors"])
    assert any("sebic-boom" in line for line in result["console"])
