"""Gaussian force pulses at the foot, the two ways of producing them, and the action bounds.

The action ``theta = [A_x, A_y, sigma_x, sigma_y, mu_x, mu_y]`` (paper order) defines
``F_x(t) = A_x exp(-sigma_x (t - mu_x)^2)`` and ``F_y(t) = A_y exp(-sigma_y (t - mu_y)^2)``, with
``t`` (s) from touchdown, ``A`` in N, ``sigma`` in 1/s^2 and ``mu`` in s. A pulse's full width at
half maximum is ``2 sqrt(ln 2 / sigma)``.

Actuation models (``ActuationParams.model``), defined once in :data:`ACTUATION_TABLE` (a new model
is a new row there: its name, its map from the foot force to generalised forces, and whether the
ground contact carries the pulse):

- ``"external"`` (the paper's): ``F_ag`` is an external force at the contact point, entering the
  dynamics as ``E^T F_ag``. Its power is ``F_ag . v_foot``: on a planted foot it does little work
  and mostly unloads the ground.
- ``"joint_torque"``: the same foot force made by joint torques ``tau = -J_q^T F_ag`` (``J_q`` the
  foot Jacobian's joint columns), a leg that pushes against the ground and does work while the
  foot is planted. The ground reaction then carries the force to the body.

Gating (``ActuationParams.gate``): ``"contact"`` (default) applies the pulses only while the foot
is in contact with the ground during the stride's stance (a discrete flag switched at located
contact events, so a bounce of the foot switches it off); ``"window"`` applies them from
touchdown for ``window`` seconds regardless of contact (in flight too).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
from casadi import DM, exp, if_else, vertcat

from sebic.model import validation as check
from sebic.model.fields import FieldMap

if TYPE_CHECKING:
    #: A CasADi value (SX for the compiled model, MX or DM elsewhere).
    CaValue = ca.SX | ca.MX | ca.DM


def _external(E: CaValue, force: CaValue) -> CaValue:
    """``E^T F``: the pulse is an external force at the contact point."""
    return E.T @ force


def _joint_torque(E: CaValue, force: CaValue) -> CaValue:
    """``[-J_q^T F, 0, 0]``: joint torques making the foot push with ``F`` (``J_q = E[:, 0:2]``)."""
    return vertcat(-(E[:, 0:2].T @ force), 0, 0)


@dataclass(frozen=True)
class ActuationModel:
    """One way of producing the pulses.

    - ``generalised_force(E, F) -> tau``: ``E`` (2, 4) the contact Jacobian, ``F`` (2,) the gated
      pulse force (N) at the foot, ``tau`` (4,) generalised forces (N m on the joints, N on the hip).
    - ``pulse_on_contact``: the pulse acts at the contact point, so the ground contact carries it in
      addition to the ground's own force (friction demand and peak GRF count it).
    """

    name: str
    generalised_force: Callable[[CaValue, CaValue], CaValue]
    pulse_on_contact: bool


#: The actuation models; the packed ``model`` field (:data:`ACTUATION_FIELDS`) is the row index.
ACTUATION_TABLE: tuple[ActuationModel, ...] = (
    ActuationModel("external", _external, pulse_on_contact=True),
    ActuationModel("joint_torque", _joint_torque, pulse_on_contact=False),
)

ACTION_NAMES = ("A_x", "A_y", "sigma_x", "sigma_y", "mu_x", "mu_y")
ACTUATION_MODELS = tuple(m.name for m in ACTUATION_TABLE)
GATES = ("contact", "window")

#: Order of the packed actuation vector (:meth:`ActuationParams.vector`): ``model`` the index in
#: ``ACTUATION_MODELS``, ``window_gate`` 1 for the ``"window"`` gate else 0, ``window`` (s).
ACTUATION_FIELDS: tuple[str, ...] = ("model", "window_gate", "window")
ACTUATION = FieldMap(ACTUATION_FIELDS)
ACTUATION_VECTOR_SIZE = len(ACTUATION_FIELDS)


def pulse_width(sigma: float | np.ndarray) -> float | np.ndarray:
    """Full width at half maximum (s) of ``exp(-sigma t^2)``."""
    return 2.0 * np.sqrt(math.log(2.0) / np.asarray(sigma, dtype=float))


def sigma_for_width(width: float) -> float:
    """The ``sigma`` (1/s^2) whose pulse has full width at half maximum ``width`` (s)."""
    return 4.0 * math.log(2.0) / width**2


@dataclass(frozen=True)
class ActionBounds:
    """Box bounds of the six action parameters, in ``ACTION_NAMES`` order and SI units.

    The single definition shared by the simulator, the optimiser and the RL environment (which
    maps ``[-1, 1]^6`` affinely onto it). The paper gives none. The default set is wide on
    purpose: amplitudes up to 4 kN and pulses down to 1.7 ms wide admit the short "kick-bounce"
    gaits that reach 1.5 m/s with the paper's literal actuation (docs/design.md, "Actuation"). ``hardware()`` is a
    set a designer would accept: |A| <= 1.5 kN, pulses at least 10 ms wide.
    """

    lower: tuple[float, ...] = (-2000.0, 0.0, 20.0, 20.0, 0.0, 0.0)
    upper: tuple[float, ...] = (2000.0, 4000.0, 1.0e6, 1.0e6, 0.3, 0.3)

    def __post_init__(self) -> None:
        lo = check.vector("ActionBounds.lower", self.lower, 6)
        hi = check.vector("ActionBounds.upper", self.upper, 6)
        for i, name in enumerate(ACTION_NAMES):
            if not lo[i] <= hi[i]:
                raise ValueError(f"ActionBounds: lower {name} {lo[i]} exceeds upper {hi[i]}")
        if lo[2] <= 0 or lo[3] <= 0:
            raise ValueError("ActionBounds: sigma_x and sigma_y lower bounds must be positive")

    @classmethod
    def hardware(cls, max_force: float = 1500.0, min_width: float = 0.010) -> ActionBounds:
        """Moderate peak force (N) and pulses at least ``min_width`` (s) wide."""
        s_max = sigma_for_width(min_width)
        return cls(lower=(-max_force, 0.0, 20.0, 20.0, 0.0, 0.0), upper=(max_force, max_force, s_max, s_max, 0.3, 0.3))

    @property
    def low(self) -> np.ndarray:
        return np.asarray(self.lower, dtype=float)

    @property
    def high(self) -> np.ndarray:
        return np.asarray(self.upper, dtype=float)

    def contains(self, theta: np.ndarray, tol: float = 1e-9) -> bool:
        theta = np.asarray(theta, dtype=float)
        return bool(np.all(theta >= self.low - tol) and np.all(theta <= self.high + tol))

    def clip(self, theta: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(theta, dtype=float), self.low, self.high)

    def to_unit(self, theta: np.ndarray) -> np.ndarray:
        """Physical action(s) ``(..., 6)`` to the scaled box ``[-1, 1]^6``."""
        span = np.where(self.high > self.low, self.high - self.low, 1.0)
        return 2.0 * (np.asarray(theta, dtype=float) - self.low) / span - 1.0

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Scaled action(s) in ``[-1, 1]^6`` (clipped to it first) to physical units."""
        u = np.clip(np.asarray(u, dtype=float), -1.0, 1.0)
        return self.low + (u + 1.0) * 0.5 * (self.high - self.low)


@dataclass(frozen=True)
class ActuationParams:
    """How the Gaussian pulses act: ``model``, ``gate`` and the gate ``window`` (s), plus the bounds."""

    model: str = "external"
    gate: str = "contact"
    window: float = 0.3
    bounds: ActionBounds = ActionBounds()

    def __post_init__(self) -> None:
        check.choice("ActuationParams", "model", self.model, ACTUATION_MODELS)
        check.choice("ActuationParams", "gate", self.gate, GATES)
        check.positive("ActuationParams", "window", self.window)
        if not isinstance(self.bounds, ActionBounds):
            raise ValueError("ActuationParams.bounds must be an ActionBounds")

    @property
    def flag(self) -> int:
        """The model's index in ``ACTUATION_MODELS`` (the packed ``model`` field)."""
        return ACTUATION_MODELS.index(self.model)

    @property
    def pulse_on_contact(self) -> bool:
        """Whether the ground contact carries the pulse (see :class:`ActuationModel`)."""
        return ACTUATION_TABLE[self.flag].pulse_on_contact

    def vector(self) -> np.ndarray:
        """The packed settings in ``ACTUATION_FIELDS`` order, shape (``ACTUATION_VECTOR_SIZE``,)."""
        values = {"model": self.flag, "window_gate": float(self.gate == "window"), "window": self.window}
        return np.array(ACTUATION.pack(values), dtype=float)


def _resolve(model: str | ActuationParams | float | CaValue) -> ActuationModel | None:
    """The table row of a known model, or None for a symbolic (SX/MX) flag."""
    if isinstance(model, ActuationParams):
        return ACTUATION_TABLE[model.flag]
    if isinstance(model, str):
        check.choice("actuation", "model", model, ACTUATION_MODELS)
        return ACTUATION_TABLE[ACTUATION_MODELS.index(model)]
    if isinstance(model, (ca.SX, ca.MX)) and not model.is_constant():
        return None
    try:
        flag = round(float(ca.evalf(model)) if isinstance(model, (ca.SX, ca.MX)) else float(model))
    except (TypeError, ValueError):
        flag = -1
    if not 0 <= flag < len(ACTUATION_TABLE):
        raise ValueError(f"actuation model flag must be an index in {ACTUATION_MODELS}, got {model!r}")
    return ACTUATION_TABLE[flag]


def _select(flag: CaValue, values: list[CaValue]) -> CaValue:
    """``values[i]`` for the flag nearest ``i`` (an ``if_else`` chain; above the table: the last)."""
    out = values[-1]
    for i in range(len(values) - 2, -1, -1):
        out = if_else(flag < i + 0.5, values[i], out)
    return out


def generalised_force(model: str | ActuationParams | float | CaValue, E: CaValue, force: CaValue) -> CaValue:
    """Generalised forces ``tau`` (4,) of the gated pulse force ``force`` (2,) N, ``E`` (2, 4).

    ``model`` is a known model (a name, an :class:`ActuationParams`, or the numeric flag: the map
    of that model alone) or the packed symbolic flag ``ap["model"]`` (SX/MX: every model's map,
    chosen at run time with ``if_else``).
    """
    row = _resolve(model)
    if row is not None:
        return row.generalised_force(E, force)
    return _select(model, [m.generalised_force(E, force) for m in ACTUATION_TABLE])


def contact_pulse(model: str | ActuationParams | float | CaValue, force: CaValue | np.ndarray) -> CaValue | np.ndarray:
    """The part (2,) of the pulse force ``force`` (N) that the ground contact carries: ``force`` for
    a model with ``pulse_on_contact``, else zero (for a known model a scalar 0, which broadcasts).
    ``model`` as in :func:`generalised_force`."""
    row = _resolve(model)
    if row is not None:
        return force if row.pulse_on_contact else 0.0

    zero = DM.zeros(force.shape[0])
    return _select(model, [force if m.pulse_on_contact else zero for m in ACTUATION_TABLE])


def gaussian_force(t, theta):
    """``[F_x, F_y]`` (N) of the pulses at time ``t`` (s) since touchdown, before gating."""
    a_x, a_y, s_x, s_y, m_x, m_y = (theta[i] for i in range(6))
    return vertcat(a_x * exp(-s_x * (t - m_x) ** 2), a_y * exp(-s_y * (t - m_y) ** 2))
