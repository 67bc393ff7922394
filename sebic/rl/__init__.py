"""sebic.rl: the hopper as a reinforcement-learning problem, one decision per stride.

- The reward terms (R_s, R_f, R_v, R_e), Table 2's phase weights and the controller evaluation
  live in the torch-free :mod:`sebic.control` (re-exported here).
- :mod:`sebic.rl.env`: :class:`SebicEnv`, a Gymnasium env whose step is one stride (observation:
  the 6-D impact state; action: the six pulse parameters scaled to ``[-1, 1]``).
- :mod:`sebic.rl.vec_env`: :class:`SebicVecEnv`, an SB3 ``VecEnv`` of ``n`` envs simulated in one
  batched call per step.
- :mod:`sebic.rl.encoder`: the paper's 6-3-6 state encoder.
- :mod:`sebic.rl.training`: three-phase TD3 (:func:`train_phases`, :class:`TrainingConfig`), with the
  warm start of :mod:`sebic.rl.warm_start`, :class:`~sebic.rl.td3_bc.TD3BC`, and run directories
  (:mod:`sebic.rl.checkpoints`).
- :mod:`sebic.rl.policy`: a trained policy as a stride controller, and the shipped one (:func:`load_policy`).
- :mod:`sebic.rl.residual`: :class:`ResidualAction`, a policy that corrects the gain schedule's
  action instead of replacing it (``EnvConfig.residual``).

>>> from sebic.rl import SebicEnv
>>> env = SebicEnv()
>>> obs, info = env.reset(seed=0)
>>> obs, reward, terminated, truncated, info = env.step(env.baseline_action)
>>> info["status"]
'ok'
"""

from sebic.control.evaluation import PolicyEvaluation, evaluate_controller
from sebic.control.rewards import PHASES, SWITCH_DISTANCE, TERMS, RewardWeights, reward_terms, total
from sebic.rl.config import PhaseConfig, TrainingConfig, TrainingResult
from sebic.rl.env import DEFAULT_RESET_NOISE, OBSERVATION_HIGH, OBSERVATION_NAMES, EnvConfig, SebicEnv
from sebic.rl.policy import PolicyController, load_policy
from sebic.rl.registration import ENV_ID, register_envs
from sebic.rl.residual import ResidualAction
from sebic.rl.training import train_phases
from sebic.rl.vec_env import SebicVecEnv
from sebic.rl.warm_start import WarmStartConfig

register_envs()

__all__ = [
    "ENV_ID",
    "DEFAULT_RESET_NOISE",
    "OBSERVATION_HIGH",
    "OBSERVATION_NAMES",
    "PHASES",
    "SWITCH_DISTANCE",
    "TERMS",
    "EnvConfig",
    "PhaseConfig",
    "PolicyController",
    "PolicyEvaluation",
    "ResidualAction",
    "TrainingConfig",
    "TrainingResult",
    "WarmStartConfig",
    "RewardWeights",
    "SebicEnv",
    "SebicVecEnv",
    "evaluate_controller",
    "load_policy",
    "reward_terms",
    "total",
    "train_phases",
]
