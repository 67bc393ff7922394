"""Basins of attraction of stride controllers: from which perturbed touchdowns around the gait's
fixed point ``s*`` each controller returns to its undisturbed gait (specified in ``docs/basins.md``).

Modules, in import order:

- :mod:`~sebic.analysis.basins.sampling`: :class:`BasinSampling` (the seeded distribution in
  STATE_SCALE units), :class:`ReturnCriterion`, :class:`RaySearch`, :func:`admissible` touchdowns;
- :mod:`~sebic.analysis.basins.runs`: batched runs with early exit, the ray bisection;
- :mod:`~sebic.analysis.basins.results`: :class:`BasinResults` and its JSON file;
- :mod:`~sebic.analysis.basins.study`: :func:`compute_basins`, in parallel through :mod:`sebic.parallel`.
"""

from sebic.analysis.basins.results import BasinResults, ControllerBasin, RayRadius, summary_lines
from sebic.analysis.basins.runs import AWAY, INADMISSIBLE, RETURNED, batch_invariant, return_runs, row_actions
from sebic.analysis.basins.sampling import (
    DEFAULT_RADII,
    DEFAULT_SAMPLES,
    RAYS,
    BasinSampling,
    RaySearch,
    ReturnCriterion,
    admissible,
    ray_label,
)
from sebic.analysis.basins.study import (
    DEFAULT_CONTROLLERS,
    compute_basins,
    reference_states,
)
from sebic.analysis.profile_controllers import profile_controllers

__all__ = [
    "AWAY",
    "DEFAULT_CONTROLLERS",
    "DEFAULT_RADII",
    "DEFAULT_SAMPLES",
    "INADMISSIBLE",
    "RAYS",
    "RETURNED",
    "BasinResults",
    "BasinSampling",
    "ControllerBasin",
    "RayRadius",
    "RaySearch",
    "ReturnCriterion",
    "admissible",
    "batch_invariant",
    "compute_basins",
    "profile_controllers",
    "ray_label",
    "reference_states",
    "return_runs",
    "row_actions",
    "summary_lines",
]
