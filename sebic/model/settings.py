"""Simulation settings: step sizes, the liftoff rule and the limits that end a stride."""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np

from sebic.model import validation as check
from sebic.model.layout import SETTING_NAMES

#: Accepted step sizes (s): below them a stride takes millions of steps.
H_GROUND_RANGE = (1e-6, 1e-2)
H_AIR_RANGE = (1e-5, 2e-2)
#: Largest accepted stride and stance limits (s).
T_LIMIT = 600.0
#: Largest accepted wall-clock budget of one simulator call (s).
WALL_LIMIT = 86_400.0


@dataclass(frozen=True)
class SimulationSettings:
    """Fixed RK4 step sizes per phase (s) and stride limits.

    - ``h_ground`` (s): step while the foot is on or near the ground. The soft ground is stiff (its
      damping reaches ``k_y delta / v_y_max``, about 2 kN s/m, against an effective foot mass near
      1 kg), so this step is small. The default meets 1e-4 agreement with the scipy reference.
    - ``h_air`` (s): step in flight, which is not stiff.
    - ``clearance`` (m): the foot must rise this high out of contact for the stance to end.
    - ``t_stance_max`` (s): a stance longer than this is ``no_liftoff``.
    - ``t_max`` (s): a stride longer than this is ``timeout``.
    - ``fall_height`` (m): a hip below this is ``fell`` (so is a knee below the ground).
    - ``grf_floor``: friction demand counts only where the vertical force exceeds this share of BW.
    - ``stiff_factor``: on the ground a step is also capped at ``stiff_factor / rate``, ``rate`` the
      ground dampers' decay rate at the foot (RK4 is stable on the negative real axis to 2.78).
    - ``chunk``: steps per compiled call; affects speed only.
    - ``max_wall_time`` (s): wall-clock budget of one simulator call (a stride batch or a rollout);
      columns still running when it is spent end ``diverged``. So does a column out of its step
      budget, :meth:`step_budget`.

    Accepted ranges (``ValueError`` naming the field otherwise): ``h_ground`` in
    :data:`H_GROUND_RANGE`, ``h_air`` in :data:`H_AIR_RANGE` and not below ``h_ground``;
    ``t_stance_max``, ``t_max`` in (0, :data:`T_LIMIT`]; ``max_wall_time`` in (0, :data:`WALL_LIMIT`].
    Steps below the ranges would take hours (or never end) at a few microseconds per step.
    """

    h_ground: float = 2.0e-4
    h_air: float = 1.5e-3
    clearance: float = 0.002
    t_stance_max: float = 1.5
    t_max: float = 3.0
    fall_height: float = 0.25
    grf_floor: float = 0.1
    stiff_factor: float = 1.5
    chunk: int = 256
    max_wall_time: float = 600.0

    def __post_init__(self) -> None:
        for name in ("h_ground", "h_air", "clearance", "t_stance_max", "t_max", "fall_height", "max_wall_time"):
            check.positive("SimulationSettings", name, getattr(self, name))
        for name, (low, high) in (
            ("h_ground", H_GROUND_RANGE),
            ("h_air", H_AIR_RANGE),
            ("t_stance_max", (0.0, T_LIMIT)),
            ("t_max", (0.0, T_LIMIT)),
            ("max_wall_time", (0.0, WALL_LIMIT)),
        ):
            if not low <= getattr(self, name) <= high:
                raise ValueError(
                    f"SimulationSettings.{name} must be in [{low:g}, {high:g}] s, got {getattr(self, name)!r}"
                )
        check.non_negative("SimulationSettings", "grf_floor", self.grf_floor)
        check.positive("SimulationSettings", "stiff_factor", self.stiff_factor)
        if isinstance(self.chunk, bool) or not isinstance(self.chunk, numbers.Integral) or self.chunk < 1:
            raise ValueError(f"SimulationSettings.chunk must be a positive integer, got {self.chunk!r}")
        object.__setattr__(self, "chunk", int(self.chunk))
        if self.h_ground > self.h_air:
            raise ValueError("SimulationSettings.h_ground must not exceed h_air")

    def step_budget(self, duration: float) -> int:
        """Most steps one column may take to simulate ``duration`` (s): 20 times the steps at
        ``h_ground``, plus 10 000 (steps are shorter than ``h_ground`` only where the stiffness cap or
        an event cuts them)."""
        return 20 * int(duration / self.h_ground) + 10_000

    def vector(self, *, stride_mode: bool, t_stop: float, ground: bool) -> np.ndarray:
        """Packed settings in ``SETTING_NAMES`` order, shape (11,)."""
        values = {
            "h_ground": self.h_ground,
            "h_air": self.h_air,
            "clearance": self.clearance,
            "t_stance_max": self.t_stance_max,
            "t_max": self.t_max,
            "fall_height": self.fall_height,
            "stride_mode": float(stride_mode),
            "t_stop": t_stop,
            "ground_on": float(ground),
            "grf_floor": self.grf_floor,
            "stiff_factor": self.stiff_factor,
        }
        return np.array([values[n] for n in SETTING_NAMES], dtype=float)
