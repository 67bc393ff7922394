"""sebic.analysis: analyses of stride controllers on the leg.

- :mod:`sebic.analysis.controllers`: the stride-controller protocol (``name``, batched
  ``actions(states (n, 6)) -> thetas (n, 6)`` in physical units) and the baseline's open loop and
  LQR feedback.
- :mod:`sebic.analysis.robustness`: the paper's push-recovery protocol (Table 3), pulse sweeps and
  constant-push limits, run in parallel through joblib or Dask.

>>> from sebic.analysis import baseline_controllers
>>> sorted(baseline_controllers())
['LQR', 'open-loop']
"""

from sebic.analysis.controllers import (
    BASELINE_NAMES,
    Feedback,
    OpenLoop,
    StrideController,
    baseline_controllers,
    resolve_controllers,
)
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
    run_robustness,
    sweep_pulses,
    table3,
)

__all__ = [
    "BASELINE_NAMES",
    "DEFAULT_PULSE_GRID",
    "PAPER_TABLE3",
    "QUICK_PULSE_GRID",
    "CaseResult",
    "Feedback",
    "OpenLoop",
    "PulseGrid",
    "PulseSweep",
    "Push",
    "PushLimit",
    "RobustnessProtocol",
    "RobustnessResults",
    "StrideController",
    "Table3Row",
    "baseline_controllers",
    "compute_robustness",
    "constant_push_limits",
    "paper_cases",
    "resolve_controllers",
    "run_paper_cases",
    "run_pushes",
    "run_robustness",
    "sweep_pulses",
    "table3",
]
