"""sebic.model: the symbolic leg, its generated CasADi functions, and the stride simulator.

>>> from sebic.model import Leg
>>> leg = Leg()                      # paper defaults
>>> leg.mass_matrix([-1.57, -0.35, 0.0, 0.9]).shape
(4, 4)
"""

from sebic.model.actuation import ACTION_NAMES, ActionBounds, ActuationParams, pulse_width, sigma_for_width
from sebic.model.body import LegParams
from sebic.model.disturbance import HipDisturbance, SquarePulse
from sebic.model.ground import GroundParams
from sebic.model.hip_surface import HipSurfaceParams
from sebic.model.impact_state import IMPACT_INDEX, IMPACT_NAMES, IMPACT_UNITS, STATE_SCALE, scaled_distance
from sebic.model.layout import Status
from sebic.model.leg import Leg
from sebic.model.passive import PassiveParams
from sebic.model.results import Rollout, StrideResult, Trajectory
from sebic.model.settings import SimulationSettings

__all__ = [
    "ACTION_NAMES",
    "IMPACT_INDEX",
    "IMPACT_NAMES",
    "IMPACT_UNITS",
    "STATE_SCALE",
    "ActionBounds",
    "ActuationParams",
    "GroundParams",
    "HipDisturbance",
    "HipSurfaceParams",
    "Leg",
    "LegParams",
    "PassiveParams",
    "Rollout",
    "SimulationSettings",
    "SquarePulse",
    "Status",
    "StrideResult",
    "Trajectory",
    "pulse_width",
    "scaled_distance",
    "sigma_for_width",
]
