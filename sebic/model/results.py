"""Result records of the simulator: :class:`StrideResult` and :class:`Rollout`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sebic.model.layout import Status


@dataclass(frozen=True)
class Trajectory:
    """Samples at the end of every integration step (irregular in time; events land on samples).

    Shapes: ``t`` (n,) s; ``x`` (n, 8) full state; ``ground`` (n, 2) F_pg N; ``actuation`` (n, 2)
    gated F_ag N; ``f_v`` (n,) N; ``disturbance`` (n,) N; ``contact`` (n,) bool; ``stick`` (n,) bool;
    ``foot`` (n, 2) m.
    """

    t: np.ndarray
    x: np.ndarray
    ground: np.ndarray
    actuation: np.ndarray
    f_v: np.ndarray
    disturbance: np.ndarray
    contact: np.ndarray
    stick: np.ndarray
    foot: np.ndarray

    def resample(self, dt: float) -> Trajectory:
        """Linear interpolation onto a uniform grid of spacing ``dt`` (s), for plots and exports."""
        grid = np.arange(self.t[0], self.t[-1] + 0.5 * dt, dt)

        def interp(a: np.ndarray) -> np.ndarray:
            a2 = a.reshape(len(self.t), -1).astype(float)
            out = np.column_stack([np.interp(grid, self.t, a2[:, j]) for j in range(a2.shape[1])])
            return out.reshape((len(grid), *a.shape[1:]))

        idx = np.clip(np.searchsorted(self.t, grid, side="right") - 1, 0, len(self.t) - 1)
        return Trajectory(
            t=grid,
            x=interp(self.x),
            ground=interp(self.ground),
            actuation=interp(self.actuation),
            f_v=interp(self.f_v),
            disturbance=interp(self.disturbance),
            contact=self.contact[idx],
            stick=self.stick[idx],
            foot=interp(self.foot),
        )


@dataclass(frozen=True)
class StrideResult:
    """One stride from a touchdown to the next.

    ``impact_state`` (6,) is the next touchdown's ``[theta_hip, theta_knee, omega_hip, omega_knee,
    v_x, v_y]``; ``state`` (8,) the full state there (foot at ``(stride_length, 0)``). Times in s,
    lengths in m, ``mean_velocity`` (m/s) is the hip's displacement over the stride time, integrals
    in N s, ``effort`` is ``E_t`` = integral |F_ag| dt / distance (N s/m), ``peak_friction`` is the
    largest ``|F_x| / F_y`` over contact (where ``F_y`` exceeds the settings' floor), ``peak_grf``
    (N) the largest vertical force on the foot from below, ``actuation_work`` (J). When ``status``
    is not ``ok``, the metrics describe the partial stride up to where it stopped.
    """

    status: Status
    impact_state: np.ndarray
    state: np.ndarray
    stride_time: float
    stance_time: float
    stride_length: float
    mean_velocity: float
    int_actuation: float
    int_hip_surface: float
    actuation_work: float
    peak_friction: float
    peak_grf: float
    peak_actuation: float
    events: int
    trajectory: Trajectory | None = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        return self.status == Status.OK

    @property
    def stance_fraction(self) -> float:
        return self.stance_time / self.stride_time if self.stride_time > 0 else float("nan")

    @property
    def effort(self) -> float:
        """``E_t``: integral of |F_ag| over the stride divided by the distance travelled (N s/m)."""
        dist = abs(self.stride_length)
        return self.int_actuation / dist if dist > 1e-9 else float("inf")


@dataclass(frozen=True)
class Rollout:
    """A simulation over a fixed duration from a full state; ``status`` is ``finished`` unless it stopped early."""

    status: Status
    trajectory: Trajectory
    int_actuation: float
    int_hip_surface: float
    actuation_work: float

    @property
    def t(self) -> np.ndarray:
        return self.trajectory.t

    @property
    def x(self) -> np.ndarray:
        return self.trajectory.x
