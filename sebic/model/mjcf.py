"""Export the leg as a MuJoCo MJCF model (and, without springs, as URDF).

What is exported (``leg_mjcf``): the two links with their masses (kg), centres of mass (m) and full
inertia tensors (kg m^2), the hip as a planar slider pair, the hip and knee hinges, gravity
(m/s^2), and the linear joint springs (N m/rad, rest angles in rad) and viscous dampers
(N m s/rad) of :class:`~sebic.model.passive.PassiveParams`. Options: MuJoCo's RK4 integrator with
a fixed step (s), contacts disabled.

What is NOT exported: the soft ground, the Gaussian foot-force pulses (actuation), the virtual
hip surface and the hip disturbances. The file is therefore the leg in free flight only; the file
says so in an XML comment. Stiffening (cubic) springs have no MJCF joint-stiffness equivalent and
are refused with a ``ValueError`` naming the field.

Coordinate mapping. sebic's plane is x (forward) and y (up); MuJoCo's model lives in its x-z
plane: sebic x -> MuJoCo x, sebic y -> MuJoCo z. A counter-clockwise sebic angle (x towards y)
rotates MuJoCo's x towards z, which is a positive rotation about MuJoCo's **-y** axis, so both
hinges have ``axis="0 -1 0"`` and their joint angles equal sebic's angles with the same sign.

Structure (one MuJoCo body per link, no massless bodies): body ``thigh`` carries the joint chain
``hip_x`` (slide along x), ``hip_z`` (slide along z), ``hip`` (hinge at the hip point). Its frame
has the world's orientation at zero joint angles and the thigh lies along its local +x, so the
hinge angle is the thigh's absolute angle from +x (``ref = 0``, no offset). Body ``shank`` sits
at the knee, ``(l1, 0, 0)`` in the thigh frame, with hinge ``knee``, the angle relative to the
thigh. The hip point itself is massless, as in sebic.

``qpos`` / ``qvel`` (4,) order and their sebic counterparts (all signs +1)::

    qpos = [x, y, theta_hip, theta_knee]            = q[[2, 3, 0, 1]]
    qvel = [v_x, v_y, omega_hip, omega_knee]        = v[[2, 3, 0, 1]]

Use :func:`sebic_state_to_mujoco` and :func:`mujoco_state_to_sebic` to convert.

Link inertia: a bar of length ``l`` with a square ``d x d`` cross-section, about its centre and
in its own frame (x along the bar): ``diaginertia = [m d^2/6, m (l^2+d^2)/12, m (l^2+d^2)/12]``.
Only the middle entry (about the hinge axis y) enters the planar dynamics; it is sebic's
``m (l^2 + d^2) / 12``.

``leg_urdf`` writes the same kinematic tree and inertias as URDF (two prismatic joints with
massless links, then continuous joints), with the dampers as ``<dynamics damping>``. URDF has no
joint springs and no gravity: the springs are left out (an XML comment lists them).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sebic.model.leg import Leg

#: Index into sebic's ``q`` (and ``v``) of each MuJoCo ``qpos`` (and ``qvel``) entry.
QPOS_FROM_Q = np.array([2, 3, 0, 1])
#: Index into MuJoCo's ``qpos`` (and ``qvel``) of each sebic ``q`` (and ``v``) entry.
Q_FROM_QPOS = np.argsort(QPOS_FROM_Q)
#: MuJoCo joint names in ``qpos`` order.
JOINT_NAMES = ("hip_x", "hip_z", "hip", "knee")

_OMITTED = (
    "Exported by sebic (sebic.model.mjcf): the leg in free flight only. Left out: the soft ground, "
    "the Gaussian foot-force pulses (actuation), the virtual hip surface and the hip disturbances. "
    "Contacts are disabled. sebic y (up) is MuJoCo z; hinges turn about -y so that joint angles "
    "equal sebic's (counter-clockwise in the x-z plane seen from -y). "
    "qpos = [x, z, theta_hip (absolute), theta_knee (relative)]."
)


def _f(value: float) -> str:
    """A float written so that it parses back exactly (shortest round-trip repr)."""
    return repr(float(value))


def _bar_inertia(m: float, length: float, width: float) -> tuple[float, float, float]:
    """Principal inertias (kg m^2) of a ``length x width x width`` bar about its centre, x along the bar."""
    axial = m * 2 * width**2 / 12
    transverse = m * (length**2 + width**2) / 12
    return axial, transverse, transverse


def _check_linear_springs(leg: Leg) -> None:
    p = leg.passive
    if p.spring == "stiffening":
        for name in ("cubic_hip", "cubic_knee"):
            if getattr(p, name) != 0.0:
                raise ValueError(
                    f"PassiveParams.{name} = {getattr(p, name)!r}: stiffening (cubic) springs cannot be expressed as "
                    "MJCF joint stiffness; export a linear spring (spring='linear') or pass passive=False"
                )


def leg_mjcf(leg: Leg | None = None, *, passive: bool = True, timestep: float = 1e-4) -> str:
    """The leg as a MuJoCo MJCF XML string (see the module docstring for the mapping).

    ``passive=False`` leaves out the springs and dampers (as ``Leg.rollout(..., passive=False)``).
    ``timestep`` (s) is MuJoCo's fixed RK4 step. Raises ``ValueError`` for stiffening springs
    with a nonzero cubic coefficient (when ``passive``) or a non-positive timestep.
    """
    leg = Leg() if leg is None else leg
    if not isinstance(leg, Leg):
        raise ValueError(f"leg must be a Leg, got {type(leg).__name__}")
    if not (isinstance(timestep, int | float) and np.isfinite(timestep) and timestep > 0):
        raise ValueError(f"timestep must be a positive number of seconds, got {timestep!r}")
    lp, pp = leg.leg, leg.passive
    if passive:
        _check_linear_springs(leg)
        k_hip, k_knee, b_hip, b_knee = pp.k_hip, pp.k_knee, pp.b_hip, pp.b_knee
    else:
        k_hip = k_knee = b_hip = b_knee = 0.0
    rest_hip, rest_knee = pp.rest_hip, pp.rest_knee
    i1 = " ".join(map(_f, _bar_inertia(lp.m1, lp.l1, lp.d)))
    i2 = " ".join(map(_f, _bar_inertia(lp.m2, lp.l2, lp.d)))
    hd = _f(lp.d / 2)

    def hinge(name: str, k: float, b: float, rest: float) -> str:
        return (
            f'<joint name="{name}" type="hinge" pos="0 0 0" axis="0 -1 0" ref="0" '
            f'stiffness="{_f(k)}" springref="{_f(rest)}" damping="{_f(b)}"/>'
        )

    passive_note = (
        f"Passive: hip spring k={_f(k_hip)} N m/rad about the absolute thigh angle, rest {_f(rest_hip)} rad; "
        f"knee spring k={_f(k_knee)} N m/rad about the relative knee angle, rest {_f(rest_knee)} rad; "
        f"dampers b_hip={_f(b_hip)}, b_knee={_f(b_knee)} N m s/rad."
        if passive
        else "Passive elements (springs, dampers) left out (passive=False)."
    )
    return f"""<mujoco model="sebic_leg">
  <!-- {_OMITTED} -->
  <!-- {passive_note} -->
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{_f(timestep)}" integrator="RK4" gravity="0 0 {_f(-lp.g)}">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="thigh" pos="0 0 0">
      <joint name="hip_x" type="slide" pos="0 0 0" axis="1 0 0" ref="0" stiffness="0" damping="0"/>
      <joint name="hip_z" type="slide" pos="0 0 0" axis="0 0 1" ref="0" stiffness="0" damping="0"/>
      {hinge("hip", k_hip, b_hip, rest_hip)}
      <inertial pos="{_f(lp.l1 / 2)} 0 0" mass="{_f(lp.m1)}" diaginertia="{i1}"/>
      <geom name="thigh" type="box" pos="{_f(lp.l1 / 2)} 0 0" size="{_f(lp.l1 / 2)} {hd} {hd}" contype="0"
            conaffinity="0" rgba="0.2 0.4 0.8 1"/>
      <site name="hip" pos="0 0 0" size="{hd}"/>
      <body name="shank" pos="{_f(lp.l1)} 0 0">
        {hinge("knee", k_knee, b_knee, rest_knee)}
        <inertial pos="{_f(lp.l2 / 2)} 0 0" mass="{_f(lp.m2)}" diaginertia="{i2}"/>
        <geom name="shank" type="box" pos="{_f(lp.l2 / 2)} 0 0" size="{_f(lp.l2 / 2)} {hd} {hd}" contype="0"
              conaffinity="0" rgba="0.8 0.4 0.2 1"/>
        <site name="foot" pos="{_f(lp.l2)} 0 0" size="{hd}"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def leg_urdf(leg: Leg | None = None, *, passive: bool = True) -> str:
    """The leg as a URDF XML string: same tree, frames and inertias as :func:`leg_mjcf`.

    URDF lacks joint springs, a planar joint with rotation and gravity: the hip is two prismatic
    joints with massless links, the springs are left out (listed in a comment), the dampers are
    ``<dynamics damping>`` (dropped with ``passive=False``). Gravity is the simulator's (-z).
    """
    leg = Leg() if leg is None else leg
    if not isinstance(leg, Leg):
        raise ValueError(f"leg must be a Leg, got {type(leg).__name__}")
    lp, pp = leg.leg, leg.passive
    b_hip, b_knee = (pp.b_hip, pp.b_knee) if passive else (0.0, 0.0)
    springs = (
        f"NOT EXPORTED (URDF has no joint springs): hip spring k={_f(pp.k_hip)} N m/rad, rest {_f(pp.rest_hip)} rad "
        f"(absolute thigh angle); knee spring k={_f(pp.k_knee)} N m/rad, rest {_f(pp.rest_knee)} rad ({pp.spring})."
        if passive
        else "Passive elements left out (passive=False)."
    )

    def link(name: str, m: float, length: float) -> str:
        ixx, iyy, izz = map(_f, _bar_inertia(m, length, lp.d))
        hd = _f(lp.d / 2)
        return f"""  <link name="{name}">
    <inertial>
      <origin xyz="{_f(length / 2)} 0 0" rpy="0 0 0"/>
      <mass value="{_f(m)}"/>
      <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/>
    </inertial>
    <visual>
      <origin xyz="{_f(length / 2)} 0 0" rpy="0 0 0"/>
      <geometry><box size="{_f(length)} {_f(2 * float(hd))} {_f(2 * float(hd))}"/></geometry>
    </visual>
  </link>"""

    return f"""<?xml version="1.0"?>
<robot name="sebic_leg">
  <!-- {_OMITTED} -->
  <!-- URDF: no gravity (the simulator's, {_f(lp.g)} m/s^2 along -z), no ground. {springs} -->
  <link name="world"/>
  <link name="hip_x_link"/>
  <link name="hip_z_link"/>
{link("thigh", lp.m1, lp.l1)}
{link("shank", lp.m2, lp.l2)}
  <joint name="hip_x" type="prismatic">
    <parent link="world"/>
    <child link="hip_x_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1e6" upper="1e6" effort="0" velocity="1e6"/>
  </joint>
  <joint name="hip_z" type="prismatic">
    <parent link="hip_x_link"/>
    <child link="hip_z_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1e6" upper="1e6" effort="0" velocity="1e6"/>
  </joint>
  <joint name="hip" type="continuous">
    <parent link="hip_z_link"/>
    <child link="thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <dynamics damping="{_f(b_hip)}" friction="0"/>
  </joint>
  <joint name="knee" type="continuous">
    <parent link="thigh"/>
    <child link="shank"/>
    <origin xyz="{_f(lp.l1)} 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <dynamics damping="{_f(b_knee)}" friction="0"/>
  </joint>
</robot>
"""


def _write(text: str, path: str | Path) -> Path:
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{path} is a directory, not a file")
    if not path.parent.is_dir():
        raise ValueError(f"the folder of {path} does not exist")
    try:
        path.write_text(text)
    except OSError as exc:
        raise ValueError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path


def write_mjcf(leg: Leg | None, path: str | Path, *, passive: bool = True, timestep: float = 1e-4) -> Path:
    """Write :func:`leg_mjcf` to ``path`` and return it; ``ValueError`` for a bad path (nothing written)."""
    return _write(leg_mjcf(leg, passive=passive, timestep=timestep), path)


def write_urdf(leg: Leg | None, path: str | Path, *, passive: bool = True) -> Path:
    """Write :func:`leg_urdf` to ``path`` and return it; ``ValueError`` for a bad path (nothing written)."""
    return _write(leg_urdf(leg, passive=passive), path)


def sebic_state_to_mujoco(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(qpos, qvel)`` of sebic full state(s) ``x`` of shape (8,) or (n, 8); each is (4,) or (n, 4)."""
    x = np.asarray(x, dtype=float)
    if x.shape[-1:] != (8,) or x.ndim > 2:
        raise ValueError(f"x must have shape (8,) or (n, 8), got {x.shape}")
    return x[..., 0:4][..., QPOS_FROM_Q].copy(), x[..., 4:8][..., QPOS_FROM_Q].copy()


def mujoco_state_to_sebic(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """sebic full state(s) ``x`` (8,) or (n, 8) of MuJoCo ``qpos`` and ``qvel``, each (4,) or (n, 4)."""
    qpos, qvel = np.asarray(qpos, dtype=float), np.asarray(qvel, dtype=float)
    if qpos.shape != qvel.shape or qpos.shape[-1:] != (4,) or qpos.ndim > 2:
        raise ValueError(f"qpos and qvel must both have shape (4,) or (n, 4), got {qpos.shape} and {qvel.shape}")
    return np.concatenate([qpos[..., Q_FROM_QPOS], qvel[..., Q_FROM_QPOS]], axis=-1)
