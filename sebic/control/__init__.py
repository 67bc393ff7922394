"""sebic.control: stride control without learning machinery (no torch).

One decision per stride: at each touchdown a controller reads the impact state and chooses the
stride's six pulse parameters.

- Impact-state conventions (defined in :mod:`sebic.model.impact_state`, re-exported here):
  :data:`IMPACT_NAMES`, :data:`IMPACT_INDEX`, :data:`STATE_SCALE`, :func:`scaled_distance`.
- :mod:`sebic.control.rewards`: the paper's per-stride reward terms and Table 2's phase weights.
- :mod:`sebic.control.episode`: an episode's running totals and the scoring of each stride.
- :mod:`sebic.control.controllers`: the stride-controller protocol, :class:`OpenLoop` and the LQR
  :class:`Feedback`.
- :mod:`sebic.control.mpc`: :class:`~sebic.control.mpc.StrideMPC`, a constrained stride MPC (``mpc``).
- :mod:`sebic.control.lookahead`: the sampled lookahead (``lookahead``) and the same search told the
  push (``oracle``); :mod:`sebic.control.recovery_planner`: the oracle planning a whole recovery
  (``planner``); :mod:`sebic.control.push_observer`: the lookahead estimating a lasting push from its
  own last stride (``observer``).
- :mod:`sebic.control.registry`: controllers by name or file (``open-loop``, ``lqr``, ``mpc``, ``rl``, ``PATH.pt``).
- :mod:`sebic.control.evaluation`: :func:`evaluate_controller`, a controller's gait and targets.

>>> from sebic.control import resolve
>>> resolve("open-loop").name
'open-loop'
"""

from sebic.control.controllers import Feedback, OpenLoop, StrideController, validate_controller
from sebic.control.episode import EpisodeProgress, ScoredStride, ScoringRules, score_stride
from sebic.control.evaluation import PolicyEvaluation, evaluate_controller
from sebic.control.registry import (
    BASELINE_NAMES,
    available,
    baseline_controllers,
    register,
    register_suffix,
    resolve,
    resolve_controllers,
)
from sebic.control.rewards import PHASES, SWITCH_DISTANCE, TERMS, RewardWeights, reward_terms, total
from sebic.model.impact_state import IMPACT_INDEX, IMPACT_NAMES, IMPACT_UNITS, STATE_SCALE, scaled_distance

__all__ = [
    "BASELINE_NAMES",
    "IMPACT_INDEX",
    "IMPACT_NAMES",
    "IMPACT_UNITS",
    "PHASES",
    "STATE_SCALE",
    "SWITCH_DISTANCE",
    "TERMS",
    "EpisodeProgress",
    "Feedback",
    "OpenLoop",
    "PolicyEvaluation",
    "RewardWeights",
    "ScoredStride",
    "ScoringRules",
    "StrideController",
    "available",
    "baseline_controllers",
    "evaluate_controller",
    "register",
    "register_suffix",
    "resolve",
    "resolve_controllers",
    "reward_terms",
    "score_stride",
    "scaled_distance",
    "total",
    "validate_controller",
]
