"""The paper's three-phase TD3 training (section 2-4, Table 2): one agent, one replay buffer, three reward weightings.

- :class:`ReweightableReplayBuffer`: an SB3 :class:`ReplayBuffer` that also stores each transition's four
  reward terms (``R_s, R_f, R_v, R_e`` from the env's ``info``), so :meth:`~ReweightableReplayBuffer.reweight`
  can rewrite every stored reward for new weights, exactly as the env would have computed it.
- :class:`PhaseConfig` / :class:`TrainingConfig`: frozen settings (stride caps, plateau criterion, TD3).
- :func:`train_phases`: optionally warm-starts from the baseline (:mod:`sebic.rl.warm_start`), then
  trains phase 1, 2, 3 in sequence on a :class:`~sebic.rl.vec_env.SebicVecEnv`; between phases the
  env's weights change and the buffer is re-weighted. ``learning_starts`` (random warm-up) applies
  to a cold start's phase 1 only: the step counter carries over, so later phases never warm up
  again, and a warm start has none. With ``out_dir`` it logs, checkpoints and resumes
  (:class:`~sebic.rl.checkpoints.RunDirectory`). With ``config.push`` (:class:`~sebic.rl.config.PushStage`)
  a fourth phase follows: phase 3's task under random hip pushes with the recovery term R_r. With
  ``config.env.v_ref_range`` the policy is speed-conditioned: the speed family's gain schedule
  (:mod:`sebic.rl.speed_schedule`) warm-starts, anchors and starts it, and it is evaluated at several speeds.

One "stride" is one env step of one sub-env (SB3's ``num_timesteps``).
"""

from __future__ import annotations

import dataclasses
import math
import random
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.utils import set_random_seed
from torch import nn
from tqdm.auto import tqdm

from sebic.control.evaluation import evaluate_controller
from sebic.control.rewards import TERMS, RewardWeights
from sebic.optim import Gait, load_baseline, validate_gait
from sebic.optim.gain_schedule import GainSchedule
from sebic.rl.checkpoints import RunDirectory
from sebic.rl.config import PUSH_PHASE, PhaseResult, TrainingConfig, TrainingResult
from sebic.rl.encoder import StateEncoder
from sebic.rl.env import EnvConfig
from sebic.rl.policy import PolicyController, features_kwargs
from sebic.rl.push_stage import policy_state, start_push_stage
from sebic.rl.pushes import evaluate_under_pushes
from sebic.rl.replay import ReweightableReplayBuffer
from sebic.rl.residual import ResidualAction, ZeroResidual
from sebic.rl.speed_schedule import evaluation_speeds, speed_schedule
from sebic.rl.td3_bc import TD3BC, FeedbackReference, ScheduledReference
from sebic.rl.vec_env import SebicVecEnv
from sebic.rl.warm_start import clone_actor, collect_demonstrations, warm_up_critics

#: Phase 1's largest return per stride: R_s = 2 (the hip never loads its virtual surface) plus R_f = 1.
PHASE1_MAXIMUM = 3.0


def parameter_count(model: TD3) -> int:
    """Trainable parameters of the actor and the twin critics (not their target copies).

    With ``net_arch=[256, 256]``, 6-D observations and actions: actor ``(6*256+256) + (256*256+256) +
    (256*6+6) = 69,126``, each critic ``(12*256+256) + (256*256+256) + (256+1) = 69,377``, in all
    207,880. The paper reports about 136,500, close to one actor plus one critic (138,503); it does
    not say what it counted. The input normalisation has no trainable parameters.
    """
    modules = [model.policy.actor, model.policy.critic]
    return sum(p.numel() for m in modules for p in m.parameters() if p.requires_grad)


def mlp_parameter_count(n_in: int, hidden: Sequence[int], n_out: int) -> int:
    """Weights and biases of a fully connected net ``n_in -> hidden... -> n_out``."""
    sizes = [n_in, *hidden, n_out]
    return sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:], strict=True))


# ---- training -------------------------------------------------------------------------------------


class _PhaseCallback(BaseCallback):
    """Logs episodes (per-term sums), evaluates periodically, stops the phase on its plateau or cap."""

    def __init__(
        self,
        phase: int,
        config: TrainingConfig,
        gait: Gait,
        bar: tqdm | None,
        best_path: Path | None,
        schedule: GainSchedule | None = None,
        residual: ResidualAction | None = None,
    ) -> None:
        super().__init__()
        self.schedule = schedule
        self.residual = residual
        self.phase = phase
        self.training = config
        self.config = config.stage_config(phase)
        self.gait = gait
        self.bar = bar
        self.best_path = best_path
        self.best_return = -math.inf
        self.best_state: dict[str, th.Tensor] | None = None
        self.recovery_target: np.ndarray | None = None  # the push stage's R_r target (None: the gait's)
        self.start = 0
        self.episodes: list[dict[str, float]] = []
        self.checkpoints: list[tuple[int, float]] = []
        self.evaluations: list[dict[str, Any]] = []
        self.plateau = False
        self._acc = [self._empty() for _ in range(config.n_envs)]
        self._next_check = self.config.patience
        push_every = config.push.eval_every if phase == PUSH_PHASE and config.push is not None else None
        self.eval_every = push_every or config.eval_every
        self._next_eval = self.eval_every

    @staticmethod
    def _empty() -> dict[str, float]:
        return {"return": 0.0, "length": 0, **{name: 0.0 for name in TERMS}}

    @property
    def strides(self) -> int:
        return self.num_timesteps - self.start

    def _on_training_start(self) -> None:
        self.start = self.model.num_timesteps
        self.evaluate()  # the policy the phase starts from

    def _on_step(self) -> bool:
        rewards, dones, infos = self.locals["rewards"], self.locals["dones"], self.locals["infos"]
        if self.bar is not None:
            self.bar.update(len(infos))
        for i, info in enumerate(infos):
            acc = self._acc[i]
            acc["return"] += float(rewards[i])
            acc["length"] += 1
            for name in TERMS:
                acc[name] += float(info[name])
            if dones[i]:
                episode = {"phase": self.phase, "end": self.num_timesteps, **acc}
                self.episodes.append(episode)
                self._acc[i] = self._empty()
                for key in ("return", "length", *TERMS):
                    self.logger.record_mean(f"episode/{key}", episode[key])
        if self.strides >= self._next_eval:
            self._next_eval += self.eval_every
            self.evaluate()
        if self.strides >= self._next_check:
            self._next_check += self.config.patience
            if len(self.episodes) >= self.config.window:
                mean = float(np.mean([ep["return"] for ep in self.episodes[-self.config.window :]]))
                previous = self.checkpoints[-1][1] if self.checkpoints else None
                self.checkpoints.append((self.strides, mean))
                if self.bar is not None:
                    self.bar.set_postfix(phase=self.phase, mean_return=f"{mean:.2f}")
                if (
                    previous is not None
                    and mean - previous < self.config.tolerance
                    and self.strides >= self.config.min_strides
                ):
                    self.plateau = True
                    return False
        return self.strides < self.config.max_strides

    def _controller(self) -> PolicyController:
        return PolicyController(self.model.policy, self.gait.leg.actuation.bounds, residual=self.residual)

    def evaluate(self) -> dict[str, Any]:
        """Run the deterministic policy from the fixed point; keep it if it is the phase's best so far."""
        if self.schedule is not None:
            return self._evaluate_speeds(self.schedule)
        controller = self._controller()
        run = {
            "gait": self.gait,
            "v_ref": self.training.env.v_ref,
            "weights": self.training.stage_weights(self.phase),
            "fixed_point": self.recovery_target,
            "rules": self.training.evaluation_rules,
        }
        ev = evaluate_controller(controller, self.training.eval_strides, **run)
        row = {"phase": self.phase, "end": self.num_timesteps, **ev.summary()}
        score = float(np.sum(ev.returns))  # a fall scores its few strides only
        if self.phase == PUSH_PHASE:  # the push stage's policy is judged under pushes too
            pushed = evaluate_under_pushes(controller, self.training.eval_strides, **run)
            row["pushes"] = pushed
            score += sum(p["return"] for p in pushed.values())
            row["push_score"] = score
        self.model.policy.set_training_mode(False)
        self.evaluations.append(row)
        for key in ("mean_return", "mean_velocity", "effort", "stance_fraction"):
            self.logger.record(f"eval/{key}", row[key])
        self._keep_if_best(score, controller, ev.summary())
        return row

    def _keep_if_best(self, score: float, controller: PolicyController, summary: dict[str, Any]) -> None:
        if score > self.best_return:
            self.best_return = score
            self.best_state = policy_state(self.model.policy)
            if self.best_path is not None:
                controller.meta = {
                    "phase": self.phase,
                    "end": self.num_timesteps,
                    "evaluation": summary,
                    "profile": self.gait.profile or "paper",  # as the run's policy.pt records it
                }
                if self.training.env.v_ref_range is not None:
                    controller.meta["v_ref_range"] = list(self.training.env.v_ref_range)
                    controller.meta["v_ref"] = self.training.env.v_ref
                controller.save(self.best_path)

    def _evaluate_speeds(self, schedule: GainSchedule) -> dict[str, Any]:
        """A speed-conditioned policy's evaluation: one run at each of :func:`evaluation_speeds`, from
        the schedule's fixed point there; the score sums their returns. The row's own entries are the
        run at the middle speed's, ``speeds`` holds every run's summary."""
        controller = self._controller()
        weights = self.training.stage_weights(self.phase)
        summaries, score = {}, 0.0
        for v in evaluation_speeds(self.training.env.v_ref_range, schedule):
            controller.set_v_ref(v)
            ev = evaluate_controller(
                controller,
                self.training.eval_strides,
                gait=self.gait,
                v_ref=v,
                start=schedule.fixed_point(v),
                weights=weights,
                fixed_point=schedule.fixed_point(v),
                rules=self.training.evaluation_rules,
            )
            summaries[f"{v:g}"] = ev.summary()
            score += float(np.sum(ev.returns))
        self.model.policy.set_training_mode(False)
        middle = list(summaries.values())[len(summaries) // 2]
        row = {"phase": self.phase, "end": self.num_timesteps, **middle, "speeds": summaries, "speed_score": score}
        self.evaluations.append(row)
        for key in ("mean_return", "mean_velocity", "effort", "stance_fraction"):
            self.logger.record(f"eval/{key}", row[key])
        self._keep_if_best(score, controller, {"speed_score": score, "speeds": summaries})
        return row


def make_model(config: TrainingConfig, env: SebicVecEnv) -> TD3BC:
    """The TD3 agent of ``config`` on ``env``, with a :class:`ReweightableReplayBuffer` and the input
    normalisation :class:`~sebic.rl.policy.ImpactStateFeatures` around the env gait's fixed point.

    With a warm start and ``bc_alpha`` its actor loss has the pull towards the env gait's stride
    feedback (:class:`~sebic.rl.td3_bc.TD3BC`); otherwise it is SB3's TD3.
    """
    n_actions = env.action_space.shape[0]
    gait = env.envs[0].gait
    schedule = env.envs[0].schedule if config.env.v_ref_range is not None else None
    reference: nn.Module | None = None
    if config.warm_start is not None and config.bc_alpha is not None:
        if env.envs[0].residual is not None:  # the schedule is the residual's zero
            reference = ZeroResidual()
        else:
            reference = FeedbackReference(gait.controller()) if schedule is None else ScheduledReference(schedule)
    noise = None
    if config.action_noise > 0:
        noise = NormalActionNoise(np.zeros(n_actions), config.action_noise * np.ones(n_actions))
    learning_starts = 0 if config.warm_start is not None else config.learning_starts
    return TD3BC(
        "MlpPolicy",
        env,
        bc_alpha=config.bc_alpha or 2.5,
        bc_reference=reference,
        learning_rate=config.learning_rate,
        buffer_size=config.buffer_size,
        learning_starts=learning_starts,
        batch_size=config.batch_size,
        tau=config.tau,
        gamma=config.gamma,
        train_freq=1,
        gradient_steps=-1 if config.updates_per_step is None else config.updates_per_step,
        action_noise=noise,
        replay_buffer_class=ReweightableReplayBuffer,
        policy_kwargs={
            "net_arch": {"pi": list(config.net_arch), "qf": list(config.net_arch)},
            **features_kwargs(gait.impact_state, encoder=config.encoder, v_ref_range=config.env.v_ref_range),
        },
        seed=config.seed,
        device="cpu",
        verbose=0,
    )


def seed_everything(seed: int) -> None:
    """Seed Python, NumPy and torch (SB3's :func:`set_random_seed` plus ``torch.manual_seed``)."""
    random.seed(seed)
    set_random_seed(seed)
    th.manual_seed(seed)


def demo_strides(config: TrainingConfig, phases: Sequence[int]) -> int:
    """Demonstration strides the warm start runs: ``warm_start.demo_strides`` capped at the largest
    ``max_strides`` of the ``phases`` trained (0 for a cold start). A run whose phases are capped
    at N strides (``sebic train --strides N``) thus also runs at most N demonstration strides."""
    if config.warm_start is None:
        return 0
    return min(config.warm_start.demo_strides, max(config.stage_config(p).max_strides for p in phases))


def _warm_start(
    model: TD3,
    env: SebicVecEnv,
    gait: Gait,
    config: TrainingConfig,
    phases: tuple[int, ...],
    n_demo: int,
    bar: tqdm | None,
) -> dict:
    ws = config.warm_start
    assert ws is not None
    capped = dataclasses.replace(ws, demo_strides=n_demo)
    teacher = env.envs[0].schedule if config.env.v_ref_range is not None else gait.controller()
    demos = collect_demonstrations(model, env, teacher, capped, seed=config.seed, progress=bar)
    clone = clone_actor(model, demos, ws, seed=config.seed)
    skip = ws.skip_held_phase1 and phases[0] == 1 and len(phases) > 1
    held = _phase1_held(model, gait, config, env.envs[0].residual) if skip else None
    if held is not None and held["held"]:  # the critics learn the reward of the phase that trains first
        env.set_weights(config.stage_weights(phases[1]))
        buffer = model.replay_buffer
        assert isinstance(buffer, ReweightableReplayBuffer)
        buffer.reweight(config.stage_weights(phases[1]))
    critic = warm_up_critics(model, ws.critic_steps)
    env.sim_seconds = 0.0  # the demonstrations are reported on their own
    return {
        "config": ws.to_dict(),
        "demonstrations": {
            "requested": ws.demo_strides,
            "cap": n_demo,
            "strides": demos.strides,
            "episodes": demos.episodes,
            "terminations": demos.terminations,
            "seconds": demos.seconds,
        },
        "clone": asdict(clone),
        "critic": asdict(critic),
        **({"phase1_held": held} if held is not None else {}),
    }


def train_phases(
    config: TrainingConfig | None = None,
    progress: bool = False,
    phases: Sequence[int] | None = None,
    *,
    gait: Gait | None = None,
    out_dir: str | Path | None = None,
) -> TrainingResult:
    """Train one TD3 agent through ``phases`` (default ``config.stages``: 1, 2, 3, and 4 with a push
    stage) with Table 2's weights (phase 4: the push stage's, under its random pushes).

    ``gait`` (default: the shipped baseline) is the env's gait and, when ``config.warm_start`` is
    set, the source of the warm start (its LQR stride feedback). Before each phase after the
    first the env's weights change and the replay buffer is re-weighted to them; the env is reset
    so no episode straddles two weightings.

    ``out_dir`` (optional) receives ``config.json``, the checkpoint of every finished stage (warm
    start, phases: ``model.zip``, ``buffer.pkl``, RNG states, ``result.json``), ``episodes.csv``,
    ``evaluations.csv``, SB3 CSV and TensorBoard logs in ``logs/``, each phase's best evaluated
    policy (``phaseK/best_policy.pt``), ``policy.pt`` (the last phase's best) and
    ``training.json``. Calling again with the same ``out_dir`` and config resumes after the last
    finished stage (same numbers as an uninterrupted run); a different config is refused.

    Nothing is written to ``out_dir`` before the inputs have passed validation: the config (on
    construction), the gait (:func:`~sebic.optim.validate_gait`: an ok gait whose fixed point
    re-simulates to itself) and the encoder file. The run directory is locked for the call
    (a second concurrent run on it is refused), and a phase that is (re)started clears its
    ``logs/phaseK/`` first.
    """
    # Every input is checked before anything is written to out_dir (RunDirectory creates it).
    config, phases, gait, schedule = _checked_inputs(config, phases, gait)
    run = RunDirectory(out_dir, config, phases, gait) if out_dir is not None else None
    try:
        return _train(config, phases, gait, run, progress, schedule)
    finally:
        if run is not None:
            run.close()


def check_inputs(
    config: TrainingConfig | None, phases: Sequence[int], gait: Gait | None
) -> tuple[TrainingConfig, tuple[int, ...], Gait]:
    """The inputs of :func:`train_phases` checked, with their defaults filled in (the default config,
    the shipped baseline): ``ValueError`` naming a bad config, phase list, gait or speed range,
    ``FileNotFoundError`` for a missing encoder file. Writes nothing."""
    return _checked_inputs(config, phases, gait)[:3]


def _checked_inputs(
    config: TrainingConfig | None, phases: Sequence[int], gait: Gait | None
) -> tuple[TrainingConfig, tuple[int, ...], Gait, GainSchedule | None]:
    """:func:`check_inputs` and the gain schedule of a speed-conditioned config (``None`` otherwise)."""
    config = config if config is not None else TrainingConfig()
    if not isinstance(config, TrainingConfig):
        raise ValueError(f"config must be a TrainingConfig, got {type(config).__name__}")
    phases = tuple(config.stages if phases is None else phases)
    allowed = config.stages
    if (
        not phases
        or any(isinstance(p, bool) or p not in allowed for p in phases)
        or list(phases) != sorted(set(phases))
    ):
        extra = "" if config.push is not None else f" (phase {PUSH_PHASE} needs TrainingConfig.push)"
        raise ValueError(f"phases must be increasing, distinct values of {list(allowed)}{extra}, got {phases!r}")
    gait = gait if gait is not None else load_baseline()
    validate_gait(gait)
    if config.encoder is not None:
        if config.env.v_ref_range is not None:
            raise ValueError("TrainingConfig.encoder codes the 6-D impact state; it cannot serve env.v_ref_range")
        _check_encoder(config.encoder, gait.profile or "paper")
    # a speed range within the family's speeds, every LQR found (None without a range)
    return config, phases, gait, speed_schedule(config, gait)


def _check_encoder(path: str | Path, profile: str) -> None:
    """``FileNotFoundError`` if ``path`` is missing, ``ValueError`` naming it unless it is a state encoder
    file of ``profile`` (the gait's; an encoder that records none counts as the paper's)."""
    if not Path(path).is_file():
        raise FileNotFoundError(f"TrainingConfig.encoder: no state encoder file at {path}")
    try:
        encoder = StateEncoder.load(path)
    except Exception as exc:  # torch's unpickling errors have many types
        raise ValueError(f"TrainingConfig.encoder: {path} is not a state encoder file ({exc})") from None
    recorded = encoder.profile or "paper"
    if recorded != profile:
        raise ValueError(
            f"TrainingConfig.encoder: {path} was trained on profile {recorded!r} states, not on the gait's {profile!r}"
        )


def _train(
    config: TrainingConfig,
    phases: tuple[int, ...],
    gait: Gait,
    run: RunDirectory | None,
    progress: bool,
    schedule: GainSchedule | None = None,
) -> TrainingResult:
    """The body of :func:`train_phases` once its inputs are checked and ``run`` (if any) is locked;
    ``schedule`` the gain schedule of a speed-conditioned config."""
    t_start = time.perf_counter()
    th.set_num_threads(config.torch_threads)
    seed_everything(config.seed)
    env = SebicVecEnv(config.n_envs, config.env, seed=config.seed, gait=gait, schedule=schedule)
    env.set_weights(config.stage_weights(phases[0]))
    caps = sum(config.stage_config(p).max_strides for p in phases)
    demo = demo_strides(config, phases)
    bar = tqdm(total=caps + demo, unit="stride", desc="sebic train", disable=not progress, dynamic_ncols=True)
    results: list[PhaseResult] = []
    warm: dict[str, Any] | None = None
    model: TD3 | None = None
    resumed = run.resume(env) if run is not None else None
    sim_before = env.sim_seconds  # restored with a resumed run's env: its earlier stages' share is not this call's
    if resumed is not None:
        model, results, warm = resumed
        bar.update(demo + sum(r.strides for r in results))
        bar.total -= sum(config.stage_config(r.phase).max_strides - r.strides for r in results)
    else:
        model = make_model(config, env)
        if config.warm_start is not None:
            bar.set_description("sebic train: warm start")
            warm = _warm_start(model, env, gait, config, phases, demo, bar)
            if run is not None:
                run.save_stage("warm", model, env, {"warm_start": warm})
    buffer = model.replay_buffer
    assert isinstance(buffer, ReweightableReplayBuffer)
    done = {r.phase for r in results}
    best_state: dict[str, th.Tensor] | None = None  # the last trained phase's best policy
    for phase in phases:
        if phase in done:
            continue
        t_phase = time.perf_counter()
        weights = config.stage_weights(phase)
        skipped = phase == 1 and bool(((warm or {}).get("phase1_held") or {}).get("held"))
        if not skipped:  # a skipped phase 1 leaves the env and buffer on phase 2's weights (the warm start's)
            env.set_weights(weights)
            env.set_pushes(config.push.pushes if phase == PUSH_PHASE and config.push is not None else None)
            buffer.reweight(weights)
            model._last_obs = None  # reset the env at the next learn()
        first = model.num_timesteps == 0
        best = run.path / f"phase{phase}" / "best_policy.pt" if run is not None else None
        bar.set_description(f"sebic train: phase {phase}")
        if run is not None:  # a restarted phase's logs replace the interrupted attempt's
            model.set_logger(configure(str(run.clear_logs(phase)), ["csv", "tensorboard"]))
        callback = _PhaseCallback(phase, config, gait, bar if progress else None, best, schedule, env.envs[0].residual)
        recovery = None
        if phase == PUSH_PHASE:
            saved = run.path / "phase3" / "best_policy.pt" if run is not None else None
            recovery = start_push_stage(model, env, gait, config, best_state, saved)
            callback.recovery_target = np.asarray(recovery["target"])
        pc = config.stage_config(phase)
        if skipped:  # the clone's evaluation is the phase's one evaluation
            callback.evaluations.append({"phase": 1, "end": model.num_timesteps, **warm["phase1_held"]["evaluation"]})
            callback.best_state = policy_state(model.policy)
        else:
            # The callback stops at the cap; the extra n_envs only keeps SB3's own limit out of the way.
            model.learn(
                total_timesteps=pc.max_strides + config.n_envs,
                callback=callback,
                reset_num_timesteps=first,
                log_interval=4,
            )
        if not callback.evaluations or callback.evaluations[-1]["end"] != model.num_timesteps:
            callback.evaluate()  # the phase's final policy
        bar.total -= pc.max_strides - callback.strides
        bar.refresh()
        result = PhaseResult(
            phase,
            weights,
            callback.strides,
            callback.plateau,
            callback.episodes,
            callback.checkpoints,
            callback.evaluations,
            time.perf_counter() - t_phase,
            recovery,
            skipped,
        )
        best_state = callback.best_state
        results.append(result)
        if run is not None:
            run.save_stage(f"phase{phase}", model, env, {"result": result.to_dict()})
            run.write_logs(results)
    bar.close()
    seconds, sim_seconds = time.perf_counter() - t_start, env.sim_seconds - sim_before
    out = TrainingResult(model, results, parameter_count(model), warm, seconds, sim_seconds)
    out.limits = {
        "phase_max_strides": {str(p): config.stage_config(p).max_strides for p in phases},
        "demo_strides_requested": config.warm_start.demo_strides if config.warm_start is not None else 0,
        "demo_strides_cap": demo,
    }
    if run is not None:
        out.best_policy = run.finish(out)
    return out


def _phase1_held(
    model: TD3, gait: Gait, config: TrainingConfig, residual: ResidualAction | None = None
) -> dict[str, Any]:
    """The warm start's actor evaluated as phase 1's evaluations run it (``eval_strides`` from the gait's
    fixed point, phase 1's weights): ``evaluation`` (its summary) and ``held``, whether it scores phase
    1's maximum, R_s + R_f = 3, on every stride of a full-length run."""
    controller = PolicyController(model.policy, gait.leg.actuation.bounds, residual=residual)
    ev = evaluate_controller(
        controller,
        config.eval_strides,
        gait=gait,
        v_ref=config.env.v_ref,
        weights=config.stage_weights(1),
        rules=config.evaluation_rules,
    )
    model.policy.set_training_mode(False)
    full = ev.strides == ev.requested and not ev.termination
    return {"evaluation": ev.summary(), "held": bool(full and float(np.min(ev.returns)) >= PHASE1_MAXIMUM - 1e-9)}


def evaluate(policy: Any, config: EnvConfig, seeds: Sequence[int], weights: RewardWeights | int) -> list[float]:
    """Undiscounted returns of one episode per seed; ``policy(obs (1, 6)) -> actions (1, 6)``."""
    returns = []
    for seed in seeds:
        env = SebicVecEnv(1, config, seed=int(seed))
        env.set_weights(weights)
        obs = env.reset()
        ret, done = 0.0, False
        while not done:
            obs, reward, dones, _ = env.step(np.asarray(policy(obs), dtype=np.float32).reshape(1, -1))
            ret += float(reward[0])
            done = bool(dones[0])
        returns.append(ret)
    return returns
