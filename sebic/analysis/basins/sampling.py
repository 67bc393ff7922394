"""The perturbed touchdowns of a basin study: a seeded distribution of impact states around the
gait's fixed point ``s*`` in :data:`~sebic.model.STATE_SCALE` units, which of them are touchdowns
the leg can have, and the rays along the impact-state axes (specified in ``docs/basins.md``)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sebic.analysis.robustness import RobustnessProtocol
from sebic.model import IMPACT_NAMES, STATE_SCALE, Leg
from sebic.model import validation as check
from sebic.model.serialisation import from_dict, to_dict

#: Radii (STATE_SCALE units, Euclidean) of the default sampling: 8 shells of 250 samples each, from
#: twice the return tolerance to where the shipped controllers' shares fall well below one.
DEFAULT_RADII: tuple[float, ...] = (1.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0)
#: Samples of the default sampling.
DEFAULT_SAMPLES = 2000
#: The twelve rays of the per-direction radii: ``(axis index, sign)``, +theta_hip first.
RAYS: tuple[tuple[int, int], ...] = tuple((i, sign) for i in range(6) for sign in (1, -1))
_PROTOCOL = RobustnessProtocol()


def ray_label(axis: int, sign: int) -> str:
    """``"+theta_hip"``, ``"-v_y"``, ...: a ray's name."""
    return f"{'+' if sign > 0 else '-'}{IMPACT_NAMES[axis]}"


@dataclass(frozen=True)
class BasinSampling:
    """``samples`` perturbed impact states on the shells of ``radii`` (STATE_SCALE units, Euclidean,
    strictly increasing, 0 allowed: ``s*`` itself), equal counts per shell (the remainder of
    ``samples / len(radii)`` to the first shells), directions uniform on the unit 6-sphere in scaled
    coordinates, drawn from ``seed``. A draw that is not an admissible touchdown (:func:`admissible`)
    is drawn again; ``max_draws`` bounds the draws per sample kept."""

    samples: int = DEFAULT_SAMPLES
    radii: tuple[float, ...] = DEFAULT_RADII
    seed: int = 0
    max_draws: int = 50

    def __post_init__(self) -> None:
        owner = "BasinSampling"
        if isinstance(self.radii, str) or not isinstance(self.radii, Sequence | np.ndarray) or len(self.radii) == 0:
            raise ValueError(f"{owner}.radii must be a non-empty list of numbers, got {self.radii!r}")
        radii = tuple(check.non_negative(owner, "radii", r) for r in self.radii)
        if any(b <= a for a, b in zip(radii, radii[1:], strict=False)):
            raise ValueError(f"{owner}.radii must be strictly increasing, got {list(radii)}")
        object.__setattr__(self, "radii", radii)
        check.integer(owner, "samples", self.samples, len(radii))
        check.integer(owner, "seed", self.seed, 0)
        check.integer(owner, "max_draws", self.max_draws, 1)

    @property
    def counts(self) -> tuple[int, ...]:
        """Samples per shell, in the order of :attr:`radii`."""
        k = len(self.radii)
        return tuple(self.samples // k + (1 if i < self.samples % k else 0) for i in range(k))

    @property
    def radius_index(self) -> np.ndarray:
        """Each sample's shell (index into :attr:`radii`), (samples,) int: shell-major order."""
        return np.repeat(np.arange(len(self.radii)), self.counts)

    def indices_in(self, larger: BasinSampling) -> np.ndarray:
        """Where this sampling's samples lie among ``larger``'s, (samples,) int: the first ``counts[k]``
        of each of its shells. Every shell draws from its own generator, in order, so with the same seed
        and radii a sampling's samples are the first of each shell of any larger one, and two studies
        are paired on them (``ValueError`` if the seeds or radii differ or a shell of ``larger`` is smaller)."""
        if not isinstance(larger, BasinSampling) or (larger.seed, larger.radii) != (self.seed, self.radii):
            raise ValueError("BasinSampling.indices_in: the samplings must share seed and radii")
        if any(a > b for a, b in zip(self.counts, larger.counts, strict=True)):
            raise ValueError(f"BasinSampling.indices_in: {self.counts} samples per shell exceed {larger.counts}")
        starts = np.concatenate([[0], np.cumsum(larger.counts)[:-1]])
        return np.concatenate([start + np.arange(n) for start, n in zip(starts, self.counts, strict=True)])

    def draw(self, leg: Leg, s_star: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
        """``(states (samples, 6), drawn per shell)``: the admissible samples around ``s_star`` (6,),
        shell-major, and how many draws each shell took (``ValueError`` past ``max_draws``)."""
        s0 = check.vector("BasinSampling.draw: s_star", s_star, 6)
        if not admissible(leg, s0[None, :])[0]:
            raise ValueError("BasinSampling.draw: s_star is not an admissible touchdown")
        seeds = np.random.SeedSequence(self.seed).spawn(len(self.radii))
        states, drawn = [], []
        for radius, count, seq in zip(self.radii, self.counts, seeds, strict=True):
            rng = np.random.default_rng(seq)
            kept: list[np.ndarray] = []
            n_kept = n_drawn = 0
            while n_kept < count:
                if n_drawn >= self.max_draws * count:
                    raise ValueError(
                        f"BasinSampling: only {n_kept} of {count} admissible touchdowns at radius {radius:g} "
                        f"in {n_drawn} draws; lower that radius"
                    )
                block = perturbed(s0, radius, unit_directions(rng, count - n_kept))
                ok = admissible(leg, block)
                kept.append(block[ok])
                n_kept += int(ok.sum())
                n_drawn += len(block)
            states.append(np.concatenate(kept)[:count])
            drawn.append(n_drawn)
        return np.concatenate(states), tuple(drawn)

    def to_dict(self) -> dict[str, Any]:
        return to_dict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> BasinSampling:
        return from_dict(cls, data)


@dataclass(frozen=True)
class ReturnCriterion:
    """A sample *returns* when, within ``horizon`` strides, ``recovery_run`` consecutive touchdowns
    (the sample itself is touchdown 0) lie within ``recovery_tol`` (STATE_SCALE units, the distance
    of :func:`~sebic.model.scaled_distance`) of the controller's undisturbed gait; every stride up
    to there must end ``ok``. Defaults: the robustness protocol's recovery (tolerance 0.5, 3 in a row)."""

    horizon: int = 30
    recovery_tol: float = _PROTOCOL.recovery_tol
    recovery_run: int = _PROTOCOL.recovery_run

    def __post_init__(self) -> None:
        check.integer("ReturnCriterion", "recovery_run", self.recovery_run, 1)
        check.integer("ReturnCriterion", "horizon", self.horizon, max(1, self.recovery_run - 1))
        object.__setattr__(self, "recovery_tol", check.positive("ReturnCriterion", "recovery_tol", self.recovery_tol))

    def to_dict(self) -> dict[str, Any]:
        return to_dict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ReturnCriterion:
        return from_dict(cls, data)


@dataclass(frozen=True)
class RaySearch:
    """Bisection of the largest returning radius along each ray :data:`RAYS` on ``[0, upper]``
    (STATE_SCALE units) until the bracket is at most ``tol`` wide (defaults 32 and 1/8: 8 halvings,
    every midpoint exact in binary)."""

    upper: float = 32.0
    tol: float = 1.0 / 8.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "upper", check.positive("RaySearch", "upper", self.upper))
        object.__setattr__(self, "tol", check.positive("RaySearch", "tol", self.tol))

    @property
    def halvings(self) -> int:
        """Bisection steps after the test at ``upper``."""
        return max(0, math.ceil(math.log2(self.upper / self.tol) - 1e-12))

    def to_dict(self) -> dict[str, Any]:
        return to_dict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RaySearch:
        return from_dict(cls, data)


def unit_directions(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` directions (n, 6) uniform on the unit 6-sphere (normalised standard normals)."""
    g = rng.standard_normal((n, 6))
    return g / np.linalg.norm(g, axis=1, keepdims=True)


def perturbed(s_star: np.ndarray, radius: float | np.ndarray, directions: np.ndarray) -> np.ndarray:
    """``s* + radius * direction * STATE_SCALE`` (n, 6): ``radius`` scalar or (n,), ``directions`` (n, 6)."""
    r = np.asarray(radius, dtype=float).reshape(-1, 1)
    return np.asarray(s_star, dtype=float)[None, :] + r * np.asarray(directions, dtype=float) * STATE_SCALE


def ray_directions() -> np.ndarray:
    """The unit directions (12, 6) of :data:`RAYS`."""
    out = np.zeros((len(RAYS), 6))
    for k, (axis, sign) in enumerate(RAYS):
        out[k, axis] = sign
    return out


def admissible(leg: Leg, states: np.ndarray) -> np.ndarray:
    """Which impact states (n, 6) are touchdowns the leg can have, (n,) bool: with the foot on the
    ground (as :meth:`~sebic.model.Leg.strides` places it), the hip above the simulator's fall height
    and the knee above the ground (else the stride starts fallen), and the foot moving down
    (vertical foot velocity < 0: it arrives at the ground from above)."""
    s = check.batch("admissible: states", states, 6)
    x = leg.full_states(s)
    out = np.zeros(len(s), dtype=bool)
    for i, xi in enumerate(x):
        q, v = xi[:4], xi[4:]
        knee_y = leg.knee_position(q)[1]
        foot_vy = (leg.contact_jacobian(q) @ v)[1]
        out[i] = xi[3] > leg.settings.fall_height and knee_y > 0.0 and foot_vy < 0.0
    return out
