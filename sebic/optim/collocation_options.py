"""Settings and outcome of the periodic-gait NLP (:class:`sebic.optim.collocation.GaitNLP`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sebic.model import PassiveParams
from sebic.model import validation as check
from sebic.optim.design_variables import PASSIVE_BOUNDS, PASSIVE_NAMES

SCHEMES = ("radau", "legendre")
OBJECTIVES = ("effort", "force_squared", "peak_force")
#: Contact models of the stance: one smoothed phase, or the simulator's law segment by segment
#: (:mod:`sebic.optim.contact_schedule`, solved by :func:`sebic.optim.scheduled_gait.solve_scheduled`).
CONTACTS = ("smoothed", "scheduled")


@dataclass(frozen=True)
class CollocationOptions:
    """Settings of the periodic-gait NLP. Times in s, forces in N, speeds in m/s.

    ``contact`` (:data:`CONTACTS`): ``"smoothed"``, one stance phase under the smoothed law
    (:mod:`sebic.optim.collocation`), or ``"scheduled"``, the simulator's own law segment by segment, for
    which :func:`~sebic.optim.baseline.optimise_gait` runs :func:`~sebic.optim.scheduled_gait.solve_scheduled`
    (a :class:`~sebic.optim.collocation.GaitNLP` takes the schedule itself). ``friction`` limits the
    demand of the contact force (ground plus pulses) at every stance node, with a slack of 0.1 BW; on a
    schedule it limits the ground's own demand where its vertical force is above the simulator's floor (``grf_floor``).
    ``max_ground_bw`` caps the ground's vertical force at every stance node (body weights); between
    nodes and at events the simulated peak can be higher (the realisable gait at a 9 BW cap: 9.017).
    """

    v_ref: float = 1.5
    scheme: str = "radau"
    degree: int = 3
    n_stance: int = 30
    n_flight: int = 20
    objective: str = "effort"
    stance_fraction: tuple[float, float] | None = None
    max_force: float | None = None
    min_width: float | None = None
    friction: float | None = None
    max_ground_bw: float | None = None
    free_passive: tuple[str, ...] = ()
    passive_bounds: tuple[tuple[str, float, float], ...] = ()
    clearance: float = 0.005
    periodic: bool = True
    stance_time: tuple[float, float] = (0.002, 0.6)
    flight_time: tuple[float, float] = (0.02, 0.8)
    max_iter: int = 500
    tol: float = 1e-8
    print_level: int = 0
    contact: str = "smoothed"

    def __post_init__(self) -> None:
        check.positive("CollocationOptions", "v_ref", self.v_ref)
        check.choice("CollocationOptions", "contact", self.contact, CONTACTS)
        check.choice("CollocationOptions", "scheme", self.scheme, SCHEMES)
        check.choice("CollocationOptions", "objective", self.objective, OBJECTIVES)
        for name in ("degree", "n_stance", "n_flight", "max_iter"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"CollocationOptions.{name} must be a positive integer, got {value!r}")
        for name in ("max_force", "min_width", "friction", "max_ground_bw"):
            if getattr(self, name) is not None:
                check.positive("CollocationOptions", name, getattr(self, name))
        for name in ("stance_fraction", "stance_time", "flight_time"):
            pair = getattr(self, name)
            if pair is not None and (len(pair) != 2 or not 0 <= pair[0] < pair[1]):
                raise ValueError(f"CollocationOptions.{name} must be (low, high) with 0 <= low < high, got {pair!r}")
        for name in self.free_passive:
            check.choice("CollocationOptions", "free_passive", name, PASSIVE_NAMES)
        check.positive("CollocationOptions", "clearance", self.clearance)

    def passive_range(self, name: str) -> tuple[float, float]:
        for n, lo, hi in self.passive_bounds:
            if n == name:
                return lo, hi
        return PASSIVE_BOUNDS[name]


@dataclass(frozen=True)
class CollocationResult:
    """The NLP's outcome. ``ok`` is IPOPT's success; arrays are None when the solve failed.

    ``t`` (n,) s and ``x`` (n, 8) are the collocated trajectory at the interval ends (stance then
    flight); ``ground`` and ``actuation`` (n, 2) N; ``passive`` the (possibly optimised) passive
    parameters.
    """

    ok: bool
    message: str
    iterations: int
    solve_time: float
    impact_state: np.ndarray | None
    theta: np.ndarray | None
    stance_time: float
    flight_time: float
    objective: float
    passive: PassiveParams
    t: np.ndarray | None = field(default=None, repr=False)
    x: np.ndarray | None = field(default=None, repr=False)
    ground: np.ndarray | None = field(default=None, repr=False)
    actuation: np.ndarray | None = field(default=None, repr=False)
    warm: dict | None = field(default=None, repr=False)
