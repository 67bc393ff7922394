"""The start of the push stage (phase 4): which policy it refines and which cycle R_r pulls towards.

The push stage rewards a *return* after a push (the recovery term R_r of
:mod:`sebic.control.rewards`). Returning means coming back to the cycle the policy walks when
nothing pushes it, which is not the baseline's fixed point ``s*``: a trained policy settles on
its own cycle, some way from the gait it was warm-started from (for the shipped realisable policy
0.40 state-scale units from the profile's baseline).
Pulling towards ``s*`` would teach the policy to leave its own gait.

So the stage starts from phase 3's best evaluated policy (the one ``policy.pt`` of a run without
the push stage holds), runs it undisturbed from ``s*`` for :data:`CYCLE_STRIDES` strides, and
takes the last touchdown as the recovery target when the run has closed on a period-1 cycle (the
last two touchdowns within :data:`CYCLE_TOLERANCE`). Otherwise (the policy falls, or wanders on
no cycle) the target stays ``s*``, and the record says so.

With a warm start's TD3+BC pull (:mod:`sebic.rl.td3_bc`) and ``PushStage.anchor == "policy"`` (the
default), the pull's reference becomes a frozen copy of that phase-3 policy (:func:`frozen_actor`)
instead of the baseline's stride feedback, which belongs to another gait.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import torch as th

from sebic.control.evaluation import evaluate_controller
from sebic.model import scaled_distance
from sebic.optim import Gait
from sebic.rl.config import PUSH_PHASE, TrainingConfig
from sebic.rl.policy import PolicyController
from sebic.rl.replay import ReweightableReplayBuffer
from sebic.rl.td3_bc import TD3BC
from sebic.rl.vec_env import SebicVecEnv

#: Undisturbed strides run from ``s*`` before the last touchdown is taken as the policy's cycle.
CYCLE_STRIDES = 60
#: Largest scaled distance (units of ``STATE_SCALE``) between the last two touchdowns of a closed cycle.
CYCLE_TOLERANCE = 1.0e-3


def own_cycle(controller: PolicyController, gait: Gait, v_ref: float) -> dict[str, Any]:
    """The recovery target of ``controller`` on ``gait`` (module docstring), as a record:
    ``target`` (6,) list, ``source`` (``"own cycle"`` or ``"gait"``, with ``reason`` for the
    latter), ``closure`` (scaled distance between the last two touchdowns; ``None`` after a fall)
    and ``distance_to_gait`` (scaled distance of the target to ``s*``)."""
    ev = evaluate_controller(controller, CYCLE_STRIDES, gait=gait, v_ref=v_ref)
    s_star = np.asarray(gait.impact_state, dtype=float)
    states = ev.impact_states
    if ev.termination:
        record = {"source": "gait", "reason": f"the policy ends undisturbed: {ev.termination}", "closure": None}
        target = s_star
    else:
        closure = float(scaled_distance(states[-1:], states[-2:-1])[0])
        record = {"closure": closure}
        if closure <= CYCLE_TOLERANCE:
            target = states[-1]
            record["source"] = "own cycle"
        else:
            target = s_star
            record.update(source="gait", reason=f"no period-1 cycle after {CYCLE_STRIDES} strides")
    record["target"] = np.asarray(target, dtype=float).tolist()
    record["distance_to_gait"] = float(scaled_distance(np.asarray(target)[None], s_star[None])[0])
    return record


def frozen_actor(actor: th.nn.Module) -> th.nn.Module:
    """A frozen copy of ``actor`` (observations (batch, 6) -> scaled actions): the TD3+BC reference
    of the push stage, so the stage refines phase 3's policy instead of drifting from it."""
    ref = copy.deepcopy(actor).eval()
    for p in ref.parameters():
        p.requires_grad_(False)
    return ref


def policy_state(policy: th.nn.Module) -> dict[str, th.Tensor]:
    """A detached copy of ``policy``'s ``state_dict`` (actor, critics and their targets)."""
    return {k: v.detach().clone() for k, v in policy.state_dict().items()}


def start_push_stage(
    model: TD3BC,
    env: SebicVecEnv,
    gait: Gait,
    config: TrainingConfig,
    best_state: dict[str, th.Tensor] | None,
    saved: Path | None = None,
) -> dict[str, Any]:
    """Load phase 3's best policy into ``model`` (``best_state``, else the file ``saved``), make
    it the actor's TD3+BC reference (``anchor="policy"``), and aim R_r, the env's and the replay
    buffer's, at that policy's own cycle (:func:`~sebic.rl.push_stage.own_cycle`); the record."""
    if best_state is None and saved is not None and saved.is_file():
        # The saved weights only: building a policy to hold them would draw from torch's RNG.
        best_state = th.load(saved, map_location="cpu", weights_only=False)["state_dict"]
    if best_state is not None:
        model.policy.load_state_dict(best_state)
    assert config.push is not None
    if config.push.anchor == "policy" and model.bc_reference is not None:
        model.bc_reference = frozen_actor(model.policy.actor)
    if config.push.bc_alpha is not None:
        model.bc_alpha = config.push.bc_alpha
    controller = PolicyController(model.policy, gait.leg.actuation.bounds, residual=env.envs[0].residual)
    record = own_cycle(controller, gait, config.env.v_ref)
    model.policy.set_training_mode(True)
    record["start"] = "phase 3's best policy" if best_state is not None else "the model as it stands"
    target = np.asarray(record["target"])
    env.set_recovery_target(target)
    buffer = model.replay_buffer
    assert isinstance(buffer, ReweightableReplayBuffer)
    buffer.retarget_recovery(target)  # the stored strides' R_r, towards the same cycle
    buffer.reweight(config.stage_weights(PUSH_PHASE))
    return record
