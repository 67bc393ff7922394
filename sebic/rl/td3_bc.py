"""TD3 with a pull towards a reference controller (TD3+BC, Fujimoto & Gu 2021), for warm-started training.

After the warm start the actor equals the baseline's stride feedback, but its critics are still
rough; plain TD3 then follows their errors and, in phase 1 (whose reward ignores speed), drifts
to slow, safe hopping within a few thousand strides (measured: 1.49 -> 0.3 m/s). :class:`TD3BC`
keeps TD3's critic update and changes only the actor's loss to

    L_actor = -lambda * mean Q1(s, pi(s)) + mean ||pi(s) - pi_ref(s)||^2,   lambda = alpha / mean |Q1(s, pi(s))|

(scaled actions; ``lambda`` is not differentiated). ``pi_ref`` is :class:`FeedbackReference`, the
stride feedback written in torch. ``alpha`` trades return against staying near the reference;
TD3+BC's 2.5 is the default. Without a reference it is SB3's TD3 unchanged.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3 import TD3
from stable_baselines3.common.utils import polyak_update
from torch import nn

from sebic.optim.gain_schedule import GainSchedule
from sebic.optim.stride_feedback import StrideFeedback


class FeedbackReference(nn.Module):
    """``StrideFeedback.action`` in the policy's units: observations (batch, 6) -> scaled actions (batch, 6).

    ``u = to_unit(clip(theta* + K (s - s*), bounds))``, float32; equal to the NumPy controller to
    float32 rounding.
    """

    def __init__(self, feedback: StrideFeedback) -> None:
        super().__init__()
        if not isinstance(feedback, StrideFeedback):
            raise ValueError(f"feedback must be a StrideFeedback, got {type(feedback).__name__}")
        low, high = feedback.bounds.low, feedback.bounds.high
        span = np.where(high > low, high - low, 1.0)
        for name, value in (
            ("s_star", feedback.s_star),
            ("theta_star", feedback.theta_star),
            ("K", feedback.K),
            ("low", low),
            ("high", high),
            ("span", span),
        ):
            self.register_buffer(name, th.tensor(np.array(value, dtype=float), dtype=th.float32))

    def forward(self, obs: th.Tensor) -> th.Tensor:
        theta = self.theta_star + (obs - self.s_star) @ self.K.T
        theta = th.minimum(th.maximum(theta, self.low), self.high)
        return (2.0 * (theta - self.low) / self.span - 1.0).clamp(-1.0, 1.0)


class ScheduledReference(nn.Module):
    """``GainSchedule.action`` in the policy's units: speed-conditioned observations (batch, 7), the
    impact state and ``v_ref``, to scaled actions (batch, 6), each row by the feedback of the gait
    nearest its ``v_ref`` (ties to the slower); equal to the NumPy schedule to float32 rounding."""

    def __init__(self, schedule: GainSchedule) -> None:
        super().__init__()
        if not isinstance(schedule, GainSchedule):
            raise ValueError(f"schedule must be a GainSchedule, got {type(schedule).__name__}")
        bounds = schedule.feedbacks[0].bounds
        low, high = bounds.low, bounds.high
        span = np.where(high > low, high - low, 1.0)
        fbs = schedule.feedbacks
        for name, value in (
            ("speeds", np.array(schedule.speeds)),
            ("s_star", np.stack([f.s_star for f in fbs])),
            ("theta_star", np.stack([f.theta_star for f in fbs])),
            ("K", np.stack([f.K for f in fbs])),
            ("low", low),
            ("high", high),
            ("span", span),
        ):
            self.register_buffer(name, th.tensor(np.array(value, dtype=float), dtype=th.float32))

    def forward(self, obs: th.Tensor) -> th.Tensor:
        j = th.argmin((obs[:, 6:7] - self.speeds[None, :]).abs(), dim=1)
        ds = obs[:, :6] - self.s_star[j]
        theta = self.theta_star[j] + th.einsum("bij,bj->bi", self.K[j], ds)
        theta = th.minimum(th.maximum(theta, self.low), self.high)
        return (2.0 * (theta - self.low) / self.span - 1.0).clamp(-1.0, 1.0)


class TD3BC(TD3):
    """SB3's :class:`TD3` with the actor loss of the module docstring when ``bc_reference`` is set.

    ``bc_alpha`` (> 0) is ``alpha``; ``bc_reference`` maps observations to scaled reference actions.
    Both are saved with the model.
    """

    def __init__(self, *args: Any, bc_alpha: float = 2.5, bc_reference: nn.Module | None = None, **kwargs: Any) -> None:
        if not (isinstance(bc_alpha, int | float) and not isinstance(bc_alpha, bool) and bc_alpha > 0):
            raise ValueError(f"bc_alpha must be a positive number, got {bc_alpha!r}")
        self.bc_alpha = float(bc_alpha)
        self.bc_reference = bc_reference
        super().__init__(*args, **kwargs)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        if self.bc_reference is None:
            return super().train(gradient_steps, batch_size)
        # SB3 2.x TD3.train, the actor loss changed (marked below).
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        actor_losses, critic_losses, bc_losses = [], [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
            discounts = data.discounts if data.discounts is not None else self.gamma
            with th.no_grad():
                noise = data.actions.clone().data.normal_(0, self.target_policy_noise)
                noise = noise.clamp(-self.target_noise_clip, self.target_noise_clip)
                next_actions = (self.actor_target(data.next_observations) + noise).clamp(-1, 1)
                next_q = th.cat(self.critic_target(data.next_observations, next_actions), dim=1)
                next_q, _ = th.min(next_q, dim=1, keepdim=True)
                target_q = data.rewards + (1 - data.dones) * discounts * next_q
            current_q = self.critic(data.observations, data.actions)
            critic_loss = sum(F.mse_loss(q, target_q) for q in current_q)
            assert isinstance(critic_loss, th.Tensor)
            critic_losses.append(critic_loss.item())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()
            if self._n_updates % self.policy_delay == 0:
                pi = self.actor(data.observations)
                q = self.critic.q1_forward(data.observations, pi)
                lam = self.bc_alpha / q.abs().mean().detach().clamp_min(1e-6)  # changed: TD3+BC
                with th.no_grad():
                    reference = self.bc_reference(data.observations)
                bc = F.mse_loss(pi, reference)
                actor_loss = -lam * q.mean() + bc
                actor_losses.append(actor_loss.item())
                bc_losses.append(bc.item())
                self.actor.optimizer.zero_grad()
                actor_loss.backward()
                self.actor.optimizer.step()
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)
                polyak_update(self.critic_batch_norm_stats, self.critic_batch_norm_stats_target, 1.0)
                polyak_update(self.actor_batch_norm_stats, self.actor_batch_norm_stats_target, 1.0)
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if actor_losses:
            self.logger.record("train/actor_loss", np.mean(actor_losses))
            self.logger.record("train/bc_loss", np.mean(bc_losses))
        self.logger.record("train/critic_loss", np.mean(critic_losses))
        return None
