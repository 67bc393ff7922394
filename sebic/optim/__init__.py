"""sebic.optim: the model-based baseline: periodic impulsive gaits by collocation, polished into
fixed points of the simulator, their Floquet multipliers, and LQR stride feedback."""

from sebic.optim.active_set import FaceRefinement
from sebic.optim.baseline import (
    DEFAULT_GUESS,
    GAIT_RESIDUAL_TOL,
    BaselineOptions,
    Gait,
    load_baseline,
    optimise_gait,
    validate_gait,
)
from sebic.optim.collocated_branch import CollocatedBranch
from sebic.optim.collocation import GaitNLP
from sebic.optim.collocation_continuation import solve_from_stride
from sebic.optim.collocation_options import CollocationOptions, CollocationResult
from sebic.optim.constrained import ConstrainedResult, optimise_constrained, refine_optimum
from sebic.optim.continuation import continue_gaits
from sebic.optim.fixed_point import FixedPointResult, polish_fixed_point
from sebic.optim.floquet import floquet_multipliers, max_multiplier, multipliers_of
from sebic.optim.frontier import GaitFrontier, gait_frontier
from sebic.optim.gait_search import GaitConstraints, continue_in_speed, screen_starts
from sebic.optim.shooting import ShootingResult, optimise_on_simulator
from sebic.optim.speed_family import SpeedFamily, speed_family
from sebic.optim.stride_feedback import StrideFeedback, simulate_strides

__all__ = [
    "DEFAULT_GUESS",
    "BaselineOptions",
    "CollocatedBranch",
    "CollocationOptions",
    "CollocationResult",
    "FaceRefinement",
    "FixedPointResult",
    "GaitConstraints",
    "Gait",
    "ShootingResult",
    "optimise_on_simulator",
    "GaitNLP",
    "StrideFeedback",
    "continue_in_speed",
    "continue_gaits",
    "ConstrainedResult",
    "optimise_constrained",
    "refine_optimum",
    "GaitFrontier",
    "gait_frontier",
    "SpeedFamily",
    "speed_family",
    "floquet_multipliers",
    "load_baseline",
    "validate_gait",
    "GAIT_RESIDUAL_TOL",
    "max_multiplier",
    "multipliers_of",
    "optimise_gait",
    "polish_fixed_point",
    "screen_starts",
    "simulate_strides",
    "solve_from_stride",
]
