"""Packed hybrid states of a simulation's start, and the :class:`StrideResult` read off its end.

Pure functions of the packed state ``z`` (:mod:`sebic.model.layout`), shared by the simulator
(:mod:`sebic.model.leg`) and its sensitivities (:mod:`sebic.model.sensitivity`).
"""

from __future__ import annotations

import numpy as np

from sebic.model.impact_state import IMPACT_INDEX
from sebic.model.kinematics import kinematics, mapped
from sebic.model.layout import NX, NZ, Status, Z
from sebic.model.results import StrideResult, Trajectory


def initial_z(
    x0: np.ndarray,
    t0: np.ndarray,
    leg_vector: np.ndarray,
    *,
    clearance: float,
    v_limit: float,
    in_stride: bool,
    ground: bool,
) -> np.ndarray:
    """Packed hybrid states (NZ, n) for full states ``x0`` (n, 8) starting at times ``t0`` (n,) s.

    ``leg_vector`` (6,) is ``LegParams.vector()``, ``clearance`` (m) the settings' liftoff height,
    ``v_limit`` (m/s) the ground's stick speed. ``in_stride`` puts the foot in contact (a stride
    starts at a touchdown); ``ground=False`` starts every column in the air phase, out of contact.
    """
    n = x0.shape[0]
    z = np.zeros((NZ, n))
    z[0:NX] = x0.T
    z[Z["t"]] = t0
    z[Z["t_touchdown"]] = t0
    kin = kinematics()
    p = np.repeat(np.asarray(leg_vector, dtype=float)[:, None], n, axis=1)
    foot = np.asarray(mapped(kin["foot_position"], n)(x0[:, 0:4].T, p))
    foot_vel = np.asarray(mapped(kin["foot_velocity"], n)(x0[:, 0:4].T, x0[:, 4:8].T, p))
    touching = ground & (in_stride | (foot[1] <= 0.0))
    near = ground & (foot[1] <= clearance)
    z[Z["phase"]] = np.where(touching | near, 0.0, 1.0)
    slow = np.abs(foot_vel[0]) < v_limit
    z[Z["contact"]] = touching
    z[Z["stick"]] = touching & slow
    z[Z["anchor"]] = np.where(touching, foot[0], 0.0)
    z[Z["direction"]] = np.where(foot_vel[0] >= 0, 1.0, -1.0)
    z[Z["armed"]] = touching & ~slow
    return z


def stride_result(z0: np.ndarray, z: np.ndarray, foot_x: float, trajectory: Trajectory | None) -> StrideResult:
    """The stride from packed state ``z0`` (NZ,) to ``z`` (NZ,); ``foot_x`` (m) is the final foot's x."""
    status = Status(int(z[Z["status"]]))
    x = z[0:NX].copy()
    t_start = z0[Z["t"]]
    t_end = z[Z["t"]]
    stride_time = t_end - t_start
    lifted = z[Z["lifted"]] > 0.5
    stance_time = (z[Z["t_contact_end"]] - t_start) if lifted else stride_time
    return StrideResult(
        status=status,
        impact_state=x[IMPACT_INDEX],
        state=x,
        stride_time=float(stride_time),
        stance_time=float(stance_time),
        stride_length=float(foot_x),
        mean_velocity=float((x[2] - z0[2]) / stride_time) if stride_time > 0 else float("nan"),
        int_actuation=float(z[Z["int_actuation"]]),
        int_hip_surface=float(z[Z["int_hip_surface"]]),
        actuation_work=float(z[Z["actuation_work"]]),
        peak_friction=float(z[Z["peak_friction"]]),
        peak_grf=float(z[Z["peak_grf"]]),
        peak_actuation=float(z[Z["peak_actuation"]]),
        events=int(z[Z["events"]]),
        peak_ground_force=float(z[Z["peak_ground_force"]]),
        ground_friction=float(z[Z["ground_friction"]]),
        bearing_time=float(z[Z["bearing_time"]]),
        slip_load=float(z[Z["slip_load"]]),
        stick_friction=float(z[Z["stick_friction"]]),
        trajectory=trajectory,
    )
