"""sebic.analysis: studies of stride controllers on the leg.

- :mod:`sebic.analysis.robustness`: the paper's push-recovery protocol (Table 3), pulse sweeps and
  constant-push limits, run in parallel through joblib or Dask (:mod:`sebic.parallel`).

Controllers come from :mod:`sebic.control` (the protocol, the baseline's open loop and LQR, the
registry that also resolves learned policies); figures of the results are drawn by
:mod:`sebic.report`.
"""

from sebic.analysis.robustness import (
    DEFAULT_PULSE_GRID,
    PAPER_TABLE3,
    QUICK_PULSE_GRID,
    CaseResult,
    PulseGrid,
    PulseSweep,
    Push,
    PushLimit,
    RobustnessProtocol,
    RobustnessResults,
    Table3Row,
    compute_robustness,
    constant_push_limits,
    paper_cases,
    run_paper_cases,
    run_pushes,
    sweep_pulses,
    table3,
)

__all__ = [
    "DEFAULT_PULSE_GRID",
    "PAPER_TABLE3",
    "QUICK_PULSE_GRID",
    "CaseResult",
    "PulseGrid",
    "PulseSweep",
    "Push",
    "PushLimit",
    "RobustnessProtocol",
    "RobustnessResults",
    "Table3Row",
    "compute_robustness",
    "constant_push_limits",
    "paper_cases",
    "run_paper_cases",
    "run_pushes",
    "sweep_pulses",
    "table3",
]
