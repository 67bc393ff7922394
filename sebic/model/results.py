"""Result records of the simulator: :class:`StrideResult` and :class:`Rollout`."""

from __future__ import annotations

import math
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
    in N s, ``actuation_work`` (J), ``effort`` is ``E_t`` = integral |F_ag| dt / distance (N s/m).
    When ``status`` is not ``ok``, the metrics describe the partial stride up to where it stopped.

    Two families of force metrics; "loaded" means a vertical force above the settings' floor
    (``SimulationSettings.grf_floor`` x BW, 10 % by default):

    - contact force, ground + pulses (ground only in the ``joint_torque`` model, which puts no pulse
      on the contact), sampled at the ends of integration steps after their transitions:
      ``peak_grf`` (N) the largest vertical force, ``peak_friction`` (1) the largest
      ``|F_x| / F_y`` while loaded; alias properties :attr:`peak_contact_force`,
      :attr:`contact_friction`. The names are kept for compatibility.
    - ground force ``F_pg`` alone, the force the ground's friction must supply, sampled at step ends
      and at located events' left limits (the instant of a slip): ``peak_ground_force`` (N) the
      largest vertical ground force, ``ground_friction`` (1) the largest ``|F_pg,x| / F_pg,y`` while
      the ground force is loaded, the instants its vertical force crosses the floor included (the
      friction demand on the ground; at most ``mu_stick``).

    Stance: ``stance_time`` (s) from the touchdown to the end of the last contact before the foot
    cleared the ground (the time with the foot at or below the surface, bounces included);
    ``bearing_time`` (s) the time within it with the ground's vertical force loaded (the foot
    bearing weight), floor crossings interpolated within a step; :attr:`stance_fraction` and
    :attr:`bearing_fraction` are each over ``stride_time``. ``slip_load`` (N) is the largest
    vertical ground force at which the foot slipped out of sticking (0: it never did); a slip out
    of sticking while loaded is what sets ``ground_friction`` to ``mu_stick``. ``stick_friction``
    (1) is ``ground_friction`` over the times the foot sticks; while it slides the ratio is
    ``mu_slide``. In the ``joint_torque`` model the two
    families coincide up to the extra left-limit samples of the ground-only ones. The ground-only
    fields default to NaN for records built without them.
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
    peak_ground_force: float = math.nan
    ground_friction: float = math.nan
    bearing_time: float = math.nan
    slip_load: float = math.nan
    stick_friction: float = math.nan
    trajectory: Trajectory | None = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        return self.status == Status.OK

    @property
    def stance_fraction(self) -> float:
        """``stance_time / stride_time`` (1): foot at or below the surface."""
        return self.stance_time / self.stride_time if self.stride_time > 0 else float("nan")

    @property
    def bearing_fraction(self) -> float:
        """``bearing_time / stride_time`` (1): the ground's vertical force above the floor."""
        return self.bearing_time / self.stride_time if self.stride_time > 0 else float("nan")

    @property
    def peak_contact_force(self) -> float:
        """``peak_grf`` (N): the largest vertical contact force, ground + pulses on the contact."""
        return self.peak_grf

    @property
    def contact_friction(self) -> float:
        """``peak_friction`` (1): the largest ``|F_x| / F_y`` of ground + pulses on the contact."""
        return self.peak_friction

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
