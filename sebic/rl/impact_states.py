"""Feasible impact states: touchdown states the leg actually reaches, for training the state encoder.

A state is *feasible* when it is the ``impact_state`` of a simulated stride whose status is ``ok``,
i.e. it was reached by a real touchdown of the simulator from some start state and some action in
the bounds. The set is grown from the shipped baseline gait (:func:`sebic.optim.load_baseline`) in
``generations`` rounds, so that it covers the neighbourhood an RL agent visits: episodes that start
near the gait and then take actions anywhere from "close to the gait's feedback" to "uniform in the
action box".

Procedure (:func:`generate_impact_states`; all randomness from one ``numpy.random.default_rng(seed)``
drawn in a fixed order, so the set is a deterministic function of ``(n, seed, gait, leg)``):

1. Parents. Generation 0 starts every stride from the gait's impact state ``s*`` perturbed by
   ``s* + c STATE_SCALE * N(0, I)``, with ``c`` uniform in ``[0, state_noise]`` per stride
   (``STATE_SCALE`` = 0.05 rad, 0.5 rad/s, 0.1 m/s; the first parent is ``s*`` itself). These
   perturbed starts are not themselves in the set: they need not be reachable. In a later generation
   a share ``restart_share`` of the parents is drawn the same way (episode resets) and the rest
   uniformly from the feasible states found by the previous generation (episodes continuing).
2. Actions, per stride: with probability ``uniform_share`` uniform in ``leg.actuation.bounds`` (what
   an untrained policy does: the RL action box maps affinely onto the bounds); otherwise the
   baseline's LQR stride feedback ``theta* + K (s - s*)`` plus Gaussian noise ``f * action_scales``
   (200 N on the amplitudes, 25 % of ``sigma*`` on the sigmas, 10 ms on the mus), with ``f``
   log-uniform in ``[feedback_noise[0], feedback_noise[1]]``; clipped to the bounds.
3. Simulate the batch with :meth:`~sebic.model.Leg.strides` (chunks of ``chunk``) and keep the next
   impact states of the strides whose status is ``ok``.

Each generation contributes an equal quota of ``n / generations`` states (the remainder goes to the
first generations), proposing batches until the quota is met; with the default leg and settings
about 95 % of the strides are ok (the others mostly ``no_liftoff``). A generation short of its
quota after ``max_batches`` batches raises ``RuntimeError``. The simulator runs about 550 strides/s
on two cores, so the :data:`DEFAULT_SIZE` set (the encoder's training set) takes about 35 s.

The set has heavy tails: the random actions occasionally end in touchdowns with joint rates over
10 rad/s or ``v_x`` over 10 m/s (the 1-99 % quantiles span about -2 to 5 rad/s and -1.5 to 3.5 m/s).
They are kept: they are real touchdowns an exploring agent reaches.

``gait`` is the centre of the search (its ``s*``, ``theta*`` and LQR gain; default: the shipped paper
baseline, :func:`sebic.optim.load_baseline`), so a profile's encoder set is grown around that
profile's gait. ``leg=None`` takes the gait's leg; another leg keeps the gait's ``s*``, ``theta*``
and gain as the centre of the search, with that leg's bounds; the states are then feasible for that leg.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sebic.model import STATE_SCALE, Leg
from sebic.optim import Gait, load_baseline
from sebic.optim.stride_feedback import StrideFeedback, action_scales

#: Size of the set the shipped state encoder is trained on (70 / 30 split: 10 500 / 4 500).
DEFAULT_SIZE = 15_000


@dataclass(frozen=True)
class ImpactStateSet:
    """Feasible impact states and how each was reached.

    ``states`` (n, 6) the next impact states of ok strides, ``parents`` (n, 6) the start states of
    those strides, ``actions`` (n, 6) their actions (in bounds), ``generation`` (n,) int. Replaying
    ``leg.stride(parents[i], actions[i])`` gives an ok stride ending at ``states[i]``.
    ``proposed`` and ``ok`` count the strides simulated and the ok ones over all generations.
    """

    states: np.ndarray
    parents: np.ndarray
    actions: np.ndarray
    generation: np.ndarray
    proposed: int
    ok: int

    @property
    def ok_share(self) -> float:
        return self.ok / self.proposed if self.proposed else float("nan")


def _check_count(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def generate_impact_states(
    n: int,
    seed: int,
    leg: Leg | None = None,
    *,
    gait: Gait | None = None,
    generations: int = 4,
    uniform_share: float = 0.25,
    restart_share: float = 0.2,
    state_noise: float = 2.0,
    feedback_noise: tuple[float, float] = (0.25, 4.0),
    batch: int | None = None,
    chunk: int = 512,
    max_batches: int = 50,
) -> ImpactStateSet:
    """``n`` feasible impact states grown from the baseline gait (see the module docstring)."""
    n = _check_count("n", n, 1)
    generations = _check_count("generations", generations, 1)
    chunk = _check_count("chunk", chunk, 1)
    max_batches = _check_count("max_batches", max_batches, 1)
    for name, share in (("uniform_share", uniform_share), ("restart_share", restart_share)):
        if not 0.0 <= float(share) <= 1.0:
            raise ValueError(f"{name} must be in [0, 1], got {share!r}")
    lo_f, hi_f = (float(v) for v in feedback_noise)
    if not 0.0 < lo_f <= hi_f:
        raise ValueError(f"feedback_noise must be (low, high) with 0 < low <= high, got {feedback_noise!r}")
    if not float(state_noise) >= 0.0:
        raise ValueError(f"state_noise must be non-negative, got {state_noise!r}")

    gait = load_baseline() if gait is None else gait
    if not isinstance(gait, Gait) or gait.impact_state is None or gait.theta is None or gait.lqr_gain is None:
        raise ValueError("gait must be a Gait with a fixed point, an action and an LQR gain (or None: the baseline)")
    leg = gait.leg if leg is None else leg
    if not isinstance(leg, Leg):
        raise ValueError(f"leg must be a Leg or None, got {type(leg).__name__}")
    bounds = leg.actuation.bounds
    s_star = gait.impact_state
    feedback = StrideFeedback(s_star, gait.theta, gait.lqr_gain, bounds)
    noise_scale = action_scales(bounds, gait.theta)
    rng = np.random.default_rng(seed)

    def restarts(m: int) -> np.ndarray:
        c = rng.uniform(0.0, state_noise, size=(m, 1))
        return s_star + c * STATE_SCALE * rng.standard_normal((m, 6))

    def actions_for(parents: np.ndarray) -> np.ndarray:
        m = parents.shape[0]
        uniform = rng.uniform(size=m) < uniform_share
        f = np.exp(rng.uniform(np.log(lo_f), np.log(hi_f), size=(m, 1)))
        noisy = feedback.action(parents) + f * noise_scale * rng.standard_normal((m, 6))
        box = bounds.from_unit(rng.uniform(-1.0, 1.0, size=(m, 6)))
        return bounds.clip(np.where(uniform[:, None], box, noisy))

    quotas = [n // generations + (1 if g < n % generations else 0) for g in range(generations)]
    batch_size = batch if batch is not None else max(64, int(1.2 * max(quotas)))
    batch_size = _check_count("batch", batch_size, 1)
    out_s, out_p, out_a, out_g = [], [], [], []
    previous: np.ndarray | None = None
    proposed = n_ok = 0
    for g, quota in enumerate(quotas):
        found_s: list[np.ndarray] = []
        found_p: list[np.ndarray] = []
        found_a: list[np.ndarray] = []
        count = 0
        for _ in range(max_batches):
            if count >= quota:
                break
            if previous is None:
                parents = restarts(batch_size)
                if g == 0 and proposed == 0:
                    parents[0] = s_star
            else:
                restart = rng.uniform(size=batch_size) < restart_share
                picked = previous[rng.integers(0, previous.shape[0], size=batch_size)]
                parents = np.where(restart[:, None], restarts(batch_size), picked)
            thetas = actions_for(parents)
            for start in range(0, batch_size, chunk):
                results = leg.strides(parents[start : start + chunk], thetas[start : start + chunk])
                ok = np.array([r.ok for r in results])
                nxt = np.array([r.impact_state for r in results])
                found_s.append(nxt[ok])
                found_p.append(parents[start : start + chunk][ok])
                found_a.append(thetas[start : start + chunk][ok])
                count += int(ok.sum())
                n_ok += int(ok.sum())
            proposed += batch_size
        if count < quota:
            raise RuntimeError(f"generation {g}: only {count} of {quota} feasible states in {max_batches} batches")
        gen_s = np.concatenate(found_s)[:quota]
        out_s.append(gen_s)
        out_p.append(np.concatenate(found_p)[:quota])
        out_a.append(np.concatenate(found_a)[:quota])
        out_g.append(np.full(quota, g, dtype=int))
        previous = np.concatenate(found_s)  # every ok state of this generation seeds the next
    return ImpactStateSet(
        states=np.concatenate(out_s),
        parents=np.concatenate(out_p),
        actions=np.concatenate(out_a),
        generation=np.concatenate(out_g),
        proposed=proposed,
        ok=n_ok,
    )


def feasible_impact_states(n: int, seed: int, leg: Leg | None = None, *, gait: Gait | None = None) -> np.ndarray:
    """``n`` feasible impact states (n, 6) for ``seed`` (:func:`generate_impact_states` with its defaults)."""
    return generate_impact_states(n, seed, leg, gait=gait).states
