"""``sebic report``: assemble the report from its sections and write it."""

from __future__ import annotations

import platform
import time
from datetime import UTC, datetime
from pathlib import Path

from sebic.model import Leg
from sebic.report.document import Document


def metadata_section(timings: dict[str, float]) -> str:
    """Versions, machine and timings of this build, as Markdown."""
    import casadi
    import numpy
    import scipy
    import sympy

    import sebic

    rows = [
        "| item | value |",
        "|---|---|",
        f"| built | {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')} |",
        f"| sebic | {sebic.__version__} |",
        f"| python | {platform.python_version()} ({platform.machine()}) |",
        f"| casadi / sympy / numpy / scipy | {casadi.__version__} / {sympy.__version__} / {numpy.__version__} / "
        f"{scipy.__version__} |",
    ]
    rows += [f"| time: {name} | {seconds:.2f} s |" for name, seconds in timings.items()]
    return "## Run metadata\n\n" + "\n".join(rows)


def build_report(out_dir: Path, leg: Leg | None = None, *, progress: bool = True) -> list[Path]:
    """Write ``report.md``, ``index.html`` and ``figures/`` into ``out_dir``; returns the paths written."""
    from sebic.report.baseline_section import add_baseline_section
    from sebic.report.model_section import add_model_section
    from sebic.report.passive_section import add_passive_section
    from sebic.report.survey_section import add_survey_section

    leg = leg or Leg()
    doc = Document(out_dir=Path(out_dir), title="sebic report")
    doc.add(
        "Event-based impulsive control of a planar hopping leg: the symbolic model, its simulator, "
        "and (in later sections) the trajectory-optimisation baseline and the TD3 policy."
    )
    t = time.perf_counter()
    steps = [("model", lambda: add_model_section(doc, leg)), ("baseline", lambda: add_baseline_section(doc)),
             ("survey", lambda: add_survey_section(doc)), ("passive", lambda: add_passive_section(doc))]
    timings: dict[str, float] = {}
    for name, step in steps:
        if progress:
            print(f"[report] {name} ...", flush=True)
        t_step = time.perf_counter()
        timings.update({f"{name}: {k}": v for k, v in (step() or {}).items()})
        timings[name] = time.perf_counter() - t_step
    timings["total"] = time.perf_counter() - t
    doc.add(metadata_section(timings))
    return doc.write()
