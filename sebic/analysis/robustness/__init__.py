"""Robustness to horizontal pushes at the hip: the paper's Table 3 protocol and sweeps beyond it.

The protocol (start, push, run, reference; the metrics: survival, recovery to the undisturbed
gait, settling on any cycle, reward changes) is specified in the documentation's robustness page
(``docs/robustness.md``). Modules, in import order:

- :mod:`~sebic.analysis.robustness.protocol`: :class:`Push`, :class:`RobustnessProtocol`, the
  paper's cases, :class:`PulseGrid`;
- :mod:`~sebic.analysis.robustness.runs`: simulated runs (:class:`RunSeries`), warmup, references;
- :mod:`~sebic.analysis.robustness.metrics`: :class:`CaseResult` and how a run is measured;
- :mod:`~sebic.analysis.robustness.results`: Table 3 rows, sweeps, limits, :class:`RobustnessResults`
  and their files;
- :mod:`~sebic.analysis.robustness.studies`: the studies, in parallel through :mod:`sebic.parallel`;
- :mod:`~sebic.analysis.robustness.merge`: studies of the same gait run apart, joined.
"""

from sebic.analysis.robustness.merge import merge_studies
from sebic.analysis.robustness.metrics import CaseResult
from sebic.analysis.robustness.protocol import (
    DEFAULT_PULSE_GRID,
    PAPER_PUSHES,
    PAPER_TABLE3,
    QUICK_PROTOCOL,
    QUICK_PULSE_GRID,
    PulseGrid,
    Push,
    RobustnessProtocol,
    paper_cases,
)
from sebic.analysis.robustness.results import (
    PulseSweep,
    PushLimit,
    RobustnessResults,
    Table3Row,
    save_results,
    summary_lines,
)
from sebic.analysis.robustness.runs import RunSeries
from sebic.analysis.robustness.studies import (
    compute_robustness,
    constant_push_limits,
    run_paper_cases,
    run_pushes,
    sweep_pulses,
    table3,
)

__all__ = [
    "DEFAULT_PULSE_GRID",
    "PAPER_PUSHES",
    "PAPER_TABLE3",
    "QUICK_PROTOCOL",
    "QUICK_PULSE_GRID",
    "CaseResult",
    "PulseGrid",
    "PulseSweep",
    "Push",
    "PushLimit",
    "RobustnessProtocol",
    "RobustnessResults",
    "RunSeries",
    "Table3Row",
    "compute_robustness",
    "constant_push_limits",
    "merge_studies",
    "paper_cases",
    "run_paper_cases",
    "run_pushes",
    "save_results",
    "summary_lines",
    "sweep_pulses",
    "table3",
]
