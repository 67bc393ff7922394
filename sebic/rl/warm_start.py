"""Warm start of TD3 from the model-based baseline: demonstrations, behaviour cloning, critic warm-up.

The optimiser's stride feedback (:meth:`sebic.optim.Gait.controller`, LQR around the baseline's
fixed point) already walks at ``v_ref``; for a speed-conditioned policy the gain schedule of the
speed family (:class:`~sebic.optim.gain_schedule.GainSchedule`) walks at each episode's speed.
Instead of starting TD3 from random actions:

1. :func:`collect_demonstrations` runs that controller in the training env with Gaussian
   exploration noise on its scaled action (sub-env ``i`` uses ``noise[i % len(noise)]``; the larger
   levels fall now and then, so the buffer also holds failures) and stores every transition in the
   agent's replay buffer, actions in the policy's scaled units ``[-1, 1]``. It also returns, for
   every state seen, the controller's noise-free scaled action: the cloning targets.
2. :func:`clone_actor` fits the actor to those targets (Adam on the mean squared error of scaled
   actions, 70/30 split, stopping once the held-out MSE is at most ``tolerance``) and copies it into
   the target actor.
3. :func:`warm_up_critics` fits the twin critics to the cloned actor's value with TD3's own critic
   update (target-policy smoothing, clipped double Q, Polyak-averaged targets), the actor fixed.

Then TD3 trains as usual, with no random-action phase (``learning_starts = 0``).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3 import TD3
from stable_baselines3.common.utils import polyak_update

from sebic.model import validation as check
from sebic.optim.gain_schedule import GainSchedule
from sebic.optim.stride_feedback import StrideFeedback
from sebic.rl.vec_env import SebicVecEnv


@dataclass(frozen=True)
class WarmStartConfig:
    """Settings of the warm start.

    - ``demo_strides``: demonstration strides stored in the replay buffer (over all sub-envs);
      :func:`~sebic.rl.training.train_phases` caps it at the largest ``max_strides`` of the phases it
      trains (:func:`~sebic.rl.training.demo_strides`).
    - ``demo_noise``: standard deviations of the Gaussian noise on the scaled action, cycled over
      the sub-envs. 0.05 is survived for 30-stride episodes; 0.1 often falls within one.
    - ``tolerance``: the held-out MSE on scaled actions the cloned actor must reach.
    - ``clone_steps`` / ``clone_batch`` / ``clone_lr``: the cap on Adam steps, batch size, step size.
    - ``critic_steps``: critic updates with the actor fixed.
    - ``skip_held_phase1``: skip phase 1 when the cloned actor already holds its maximum, R_s = 2 and
      R_f = 1 on every stride of the evaluation from the gait's fixed point (``False``, the default:
      phase 1 always trains). Phase 1 rewards only those two terms, so it has nothing left to teach
      such an actor, and on its flat reward the actor drifts: during phase 1 three of the realisable
      profile's five warm-started seeds wandered down to 0.6-1.0 m/s from a clone at 1.34-1.39 m/s.
      The phase is then recorded
      with 0 strides, its one evaluation and ``skipped``; when the clone does not hold it, it trains.
    """

    demo_strides: int = 20_000
    demo_noise: tuple[float, ...] = (0.02, 0.05, 0.05, 0.1)
    tolerance: float = 1e-3
    clone_steps: int = 20_000
    clone_batch: int = 256
    clone_lr: float = 1e-3
    critic_steps: int = 10_000
    skip_held_phase1: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.skip_held_phase1, bool):
            raise ValueError(f"WarmStartConfig.skip_held_phase1 must be true or false, got {self.skip_held_phase1!r}")
        for name in ("demo_strides", "clone_steps", "clone_batch"):
            object.__setattr__(self, name, check.integer("WarmStartConfig", name, getattr(self, name)))
        object.__setattr__(self, "critic_steps", check.integer("WarmStartConfig", "critic_steps", self.critic_steps, 0))
        noise = self.demo_noise
        if isinstance(noise, str | bytes) or not hasattr(noise, "__iter__"):
            raise ValueError(f"WarmStartConfig.demo_noise must be a sequence of numbers, got {noise!r}")
        values = tuple(noise)
        if not values:
            raise ValueError("WarmStartConfig.demo_noise must not be empty")
        values = tuple(
            check.real("WarmStartConfig", "demo_noise", v, low=0.0, high=1.0, low_open=False) for v in values
        )
        object.__setattr__(self, "demo_noise", tuple(float(v) for v in values))
        object.__setattr__(self, "tolerance", check.real("WarmStartConfig", "tolerance", self.tolerance, low=0.0))
        object.__setattr__(self, "clone_lr", check.real("WarmStartConfig", "clone_lr", self.clone_lr, low=0.0))

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class Demonstrations:
    """What :func:`collect_demonstrations` stored and saw.

    ``observations`` (k, d) float32 (d = 6, or 7 with the reference speed) and ``targets`` (k, 6)
    float32: each state the controller acted in and its noise-free scaled action. ``episodes``,
    ``terminations`` counted over all sub-envs.
    """

    observations: np.ndarray
    targets: np.ndarray
    strides: int
    episodes: int
    terminations: int
    seconds: float


@dataclass(frozen=True)
class CloneReport:
    """Behaviour cloning: Adam ``steps``, final ``train_mse`` and held-out ``val_mse`` (scaled actions)."""

    steps: int
    train_mse: float
    val_mse: float
    reached: bool
    seconds: float


@dataclass(frozen=True)
class CriticReport:
    """Critic warm-up: ``steps``, the mean critic loss over the first and the last 10 % of the steps."""

    steps: int
    first_loss: float
    last_loss: float
    seconds: float


def scaled_actions(controller: StrideFeedback | GainSchedule, env: SebicVecEnv) -> np.ndarray:
    """The controller's actions at the sub-envs' current impact states, in scaled units (n, 6); a
    :class:`~sebic.optim.gain_schedule.GainSchedule` acts at each sub-env's reference speed. With
    residual actions (``EnvConfig.residual``) they are the corrections that make those actions."""
    bounds = env.leg.actuation.bounds
    if isinstance(controller, GainSchedule):
        thetas = [controller.action(e.impact_state, e.v_ref) for e in env.envs]
    else:
        thetas = [controller.action(e.impact_state) for e in env.envs]
    unit = np.clip(bounds.to_unit(np.stack(thetas)), -1.0, 1.0)
    return np.stack([e.policy_action(u) for e, u in zip(env.envs, unit, strict=True)])


def collect_demonstrations(
    model: TD3,
    env: SebicVecEnv,
    controller: StrideFeedback | GainSchedule,
    config: WarmStartConfig,
    seed: int = 0,
    progress: Any = None,
) -> Demonstrations:
    """Run ``controller`` + noise in ``env`` for ``config.demo_strides`` strides into ``model.replay_buffer``.

    Transitions are stored as SB3's ``_store_transition`` would (``next_obs`` of a finished
    episode is its ``terminal_observation``; truncations are marked as timeouts by the buffer).
    ``progress`` (a tqdm bar, optional) is advanced by the strides done.
    """
    if not isinstance(controller, StrideFeedback | GainSchedule):
        raise ValueError(f"controller must be a StrideFeedback or a GainSchedule, got {type(controller).__name__}")
    t = time.perf_counter()
    rng = np.random.default_rng(seed)
    n = env.num_envs
    sigma = np.array([config.demo_noise[i % len(config.demo_noise)] for i in range(n)])[:, None]
    buffer = model.replay_buffer
    obs = env.reset()
    seen_obs, seen_targets = [], []
    strides = episodes = terminations = 0
    while strides < config.demo_strides:
        clean = scaled_actions(controller, env)
        actions = np.clip(clean + sigma * rng.standard_normal(clean.shape), -1.0, 1.0).astype(np.float32)
        seen_obs.append(obs.copy())
        seen_targets.append(clean.astype(np.float32))
        new_obs, rewards, dones, infos = env.step(actions)
        next_obs = new_obs.copy()
        for i, done in enumerate(dones):
            if done:
                next_obs[i] = infos[i]["terminal_observation"]
                episodes += 1
                terminations += int(bool(infos[i]["termination"]))
        buffer.add(obs, next_obs, actions, rewards, dones, infos)
        obs = new_obs
        strides += n
        if progress is not None:
            progress.update(n)
    return Demonstrations(
        np.concatenate(seen_obs), np.concatenate(seen_targets), strides, episodes, terminations, time.perf_counter() - t
    )


def actor_mse(model: TD3, observations: np.ndarray, targets: np.ndarray) -> float:
    """Mean squared error of the actor's scaled actions against ``targets`` (k, 6)."""
    with th.no_grad():
        out = model.actor(th.as_tensor(observations, dtype=th.float32))
        return float(F.mse_loss(out, th.as_tensor(targets, dtype=th.float32)))


def clone_actor(model: TD3, demos: Demonstrations, config: WarmStartConfig, seed: int = 0) -> CloneReport:
    """Fit ``model.actor`` to ``demos.targets`` (see the module docstring); copies it into ``actor_target``."""
    t = time.perf_counter()
    gen = np.random.default_rng(seed)
    k = len(demos.observations)
    order = gen.permutation(k)
    n_train = max(1, int(round(0.7 * k)))
    train, val = order[:n_train], order[n_train:] if k - n_train > 0 else order[:n_train]
    x = th.as_tensor(demos.observations, dtype=th.float32)
    y = th.as_tensor(demos.targets, dtype=th.float32)
    actor = model.actor
    actor.set_training_mode(True)
    optimiser = th.optim.Adam(actor.parameters(), lr=config.clone_lr)
    scheduler = th.optim.lr_scheduler.ReduceLROnPlateau(optimiser, factor=0.5, patience=3)
    steps, val_mse, check_every = 0, math.inf, 250
    while steps < config.clone_steps:
        idx = th.as_tensor(train[gen.integers(0, len(train), config.clone_batch)])
        loss = F.mse_loss(actor(x[idx]), y[idx])
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        steps += 1
        if steps % check_every == 0:
            val_mse = actor_mse(model, demos.observations[val], demos.targets[val])
            scheduler.step(val_mse)
            if val_mse <= config.tolerance:
                break
    actor.set_training_mode(False)
    val_mse = actor_mse(model, demos.observations[val], demos.targets[val])
    train_mse = actor_mse(model, demos.observations[train], demos.targets[train])
    model.actor_target.load_state_dict(actor.state_dict())
    return CloneReport(steps, train_mse, val_mse, val_mse <= config.tolerance, time.perf_counter() - t)


def warm_up_critics(model: TD3, steps: int, batch_size: int | None = None) -> CriticReport:
    """``steps`` TD3 critic updates on ``model.replay_buffer`` with the actor (and its target) fixed."""
    t = time.perf_counter()
    batch_size = batch_size or model.batch_size
    losses: list[float] = []
    model.policy.set_training_mode(True)
    for _ in range(steps):
        data = model.replay_buffer.sample(batch_size)
        with th.no_grad():
            noise = data.actions.clone().normal_(0, model.target_policy_noise)
            noise = noise.clamp(-model.target_noise_clip, model.target_noise_clip)
            next_actions = (model.actor_target(data.next_observations) + noise).clamp(-1, 1)
            next_q = th.min(
                th.cat(model.critic_target(data.next_observations, next_actions), dim=1), dim=1, keepdim=True
            )[0]
            target = data.rewards + (1 - data.dones) * model.gamma * next_q
        current = model.critic(data.observations, data.actions)
        loss = sum(F.mse_loss(q, target) for q in current)
        model.critic.optimizer.zero_grad()
        loss.backward()
        model.critic.optimizer.step()
        polyak_update(model.critic.parameters(), model.critic_target.parameters(), model.tau)
        losses.append(float(loss.detach()))
    model.policy.set_training_mode(False)
    tenth = max(1, steps // 10)
    first = float(np.mean(losses[:tenth])) if losses else math.nan
    last = float(np.mean(losses[-tenth:])) if losses else math.nan
    return CriticReport(steps, first, last, time.perf_counter() - t)
