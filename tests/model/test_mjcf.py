"""MJCF export: the MuJoCo model's inertias, kinematics, energy and free flight against sebic's own
simulator, refusal of stiffening springs, the URDF and the ``sebic export`` command."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

mujoco = pytest.importorskip("mujoco")

from sebic.cli import app  # noqa: E402
from sebic.model import HipSurfaceParams, Leg, LegParams, PassiveParams, SimulationSettings  # noqa: E402
from sebic.model.mjcf import (  # noqa: E402
    JOINT_NAMES,
    leg_mjcf,
    leg_urdf,
    mujoco_state_to_sebic,
    sebic_state_to_mujoco,
    write_mjcf,
)

H = 1e-4  # s, RK4 step of both simulators
T = 0.3  # s of free flight
#: Full sebic states [theta_hip, theta_knee, x, y, omega_hip, omega_knee, v_x, v_y]; hips stay high.
STATES = np.array(
    [
        [-np.pi / 2, -0.35, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        [-1.2, -0.5, 0.1, 1.0, 3.0, -2.0, 1.0, 0.5],
        [-2.0, 0.4, -0.3, 1.5, -4.0, 6.0, -0.5, 2.0],
        [0.3, -1.9, 2.0, 1.2, 8.0, -10.0, 2.5, 1.0],
        [-1.0, -0.1, 0.0, 2.0, -1.0, 1.0, 0.0, -1.0],
    ]
)


def flight_leg(**passive: float) -> Leg:
    """A leg whose flight is the MJCF model's: fine RK4 steps, hip surface off (it is not exported)."""
    return Leg(
        passive=PassiveParams(**passive),
        surface=HipSurfaceParams(stiffness=0.0),
        settings=SimulationSettings(h_ground=H, h_air=H),
    )


def model(leg: Leg, *, passive: bool = True, timestep: float = H):
    return mujoco.MjModel.from_xml_string(leg_mjcf(leg, passive=passive, timestep=timestep))


def mujoco_flight(m, x0: np.ndarray, duration: float) -> np.ndarray:
    """sebic states (n + 1, 8) after each of the n = duration / timestep MuJoCo steps from ``x0``."""
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = sebic_state_to_mujoco(x0)
    out = [mujoco_state_to_sebic(d.qpos, d.qvel)]
    for _ in range(round(duration / m.opt.timestep)):
        mujoco.mj_step(m, d)
        out.append(mujoco_state_to_sebic(d.qpos, d.qvel))
    return np.array(out)


def mujoco_energy(m, x: np.ndarray) -> float:
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = sebic_state_to_mujoco(x)
    mujoco.mj_forward(m, d)
    mujoco.mj_energyPos(m, d)
    mujoco.mj_energyVel(m, d)
    return float(d.energy[0] + d.energy[1])


def test_model_matches_leg_params() -> None:
    lp = LegParams(m1=4.0, m2=1.5, l1=0.5, l2=0.45, d=0.06, g=9.5)
    pp = PassiveParams(k_hip=80.0, k_knee=40.0, b_hip=1.0, b_knee=3.0, rest_hip=-1.4, rest_knee=-0.5)
    m = model(Leg(leg=lp, passive=pp))
    assert (m.nq, m.nv, m.nbody) == (4, 4, 3)
    assert tuple(m.joint(i).name for i in range(4)) == JOINT_NAMES
    slide, hinge = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE
    assert list(m.jnt_type) == [slide, slide, hinge, hinge]
    np.testing.assert_array_equal(m.jnt_axis, [[1, 0, 0], [0, 0, 1], [0, -1, 0], [0, -1, 0]])
    thigh, shank = m.body("thigh").id, m.body("shank").id
    np.testing.assert_array_equal(m.body_mass[[thigh, shank]], [lp.m1, lp.m2])
    for body, mass, length in ((thigh, lp.m1, lp.l1), (shank, lp.m2, lp.l2)):
        about_hinge = mass * (length**2 + lp.d**2) / 12  # sebic's bar inertia about the COM
        np.testing.assert_allclose(m.body_inertia[body], [mass * lp.d**2 / 6, about_hinge, about_hinge], rtol=1e-15)
        np.testing.assert_allclose(m.body_ipos[body], [length / 2, 0, 0], rtol=1e-15)
    np.testing.assert_allclose(m.body_pos[shank], [lp.l1, 0, 0])
    assert m.body_mass.sum() == pytest.approx(lp.mass)
    np.testing.assert_array_equal(m.opt.gravity, [0, 0, -lp.g])
    np.testing.assert_array_equal(m.jnt_stiffness, [0, 0, pp.k_hip, pp.k_knee])
    np.testing.assert_array_equal(m.qpos_spring[2:], [pp.rest_hip, pp.rest_knee])
    np.testing.assert_array_equal(m.dof_damping, [0, 0, pp.b_hip, pp.b_knee])
    np.testing.assert_array_equal(m.qpos0, np.zeros(4))  # ref = 0: joint angles are sebic's angles
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 and m.opt.timestep == H
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    off = model(Leg(leg=lp, passive=pp), passive=False)
    assert not off.jnt_stiffness.any() and not off.dof_damping.any()


def test_xml_states_what_is_left_out() -> None:
    xml = leg_mjcf(Leg())
    for word in ("soft ground", "pulses", "hip surface", "disturbances"):
        assert word in xml.split("<compiler")[0]


def test_state_mapping_and_kinematics() -> None:
    leg = Leg()
    m = model(leg)
    d = mujoco.MjData(m)
    qpos, qvel = sebic_state_to_mujoco(STATES)
    assert qpos.shape == qvel.shape == (len(STATES), 4)
    np.testing.assert_array_equal(mujoco_state_to_sebic(qpos, qvel), STATES)
    for x in STATES:
        d.qpos[:], d.qvel[:] = sebic_state_to_mujoco(x)
        mujoco.mj_forward(m, d)
        foot, knee = d.site("foot").xpos, d.body("shank").xpos
        np.testing.assert_allclose(foot[[0, 2]], leg.foot_position(x[0:4]), atol=1e-14)
        np.testing.assert_allclose(knee[[0, 2]], leg.knee_position(x[0:4]), atol=1e-14)
        assert foot[1] == knee[1] == 0.0
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, m.site("foot").id, vel, 0)
        sebic_foot_vel = leg.contact_jacobian(x[0:4]) @ x[4:8]
        np.testing.assert_allclose(vel[[3, 5]], sebic_foot_vel, atol=1e-13)
    with pytest.raises(ValueError, match="shape"):
        sebic_state_to_mujoco(np.zeros(6))
    with pytest.raises(ValueError, match="shape"):
        mujoco_state_to_sebic(np.zeros(4), np.zeros(3))


@pytest.mark.parametrize("passive", [True, False], ids=["passive", "no-passive"])
def test_free_flight_agrees_with_sebic(passive: bool) -> None:
    """Same RK4 step: the trajectories agree at every step. MuJoCo at half the step: the end states
    still agree, so both are converged (RK4 error at H about 3e-11) and not merely the same scheme."""
    leg = flight_leg()
    same, finer = model(leg, passive=passive), model(leg, passive=passive, timestep=H / 2)
    worst_same = worst_finer = 0.0
    for x0 in STATES:
        ref = leg.rollout(x0, T, ground=False, passive=passive)
        assert ref.status.label == "finished"
        assert len(ref.t) == round(T / H) + 1 and ref.t[-1] == pytest.approx(T, abs=1e-12)
        traj = mujoco_flight(same, x0, T)
        assert traj.shape == ref.x.shape
        worst_same = max(worst_same, np.abs(traj - ref.x).max())
        worst_finer = max(worst_finer, np.abs(mujoco_flight(finer, x0, T)[-1] - ref.x[-1]).max())
        assert np.abs(ref.x[-1] - x0).max() > 0.1  # the leg really moved
    assert worst_same < 1e-9, worst_same
    assert worst_finer < 1e-9, worst_finer


def test_passive_elements_change_the_flight() -> None:
    """Guard against a comparison that cannot fail: springs and dampers move the end state by far more than 1e-9."""
    leg = flight_leg()
    x0 = STATES[1]
    with_passive = mujoco_flight(model(leg), x0, T)[-1]
    without = mujoco_flight(model(leg, passive=False), x0, T)[-1]
    assert np.abs(with_passive - without).max() > 1e-2


def test_energy() -> None:
    leg = flight_leg()
    for passive in (True, False):
        m = model(leg, passive=passive)
        for x in STATES:
            assert mujoco_energy(m, x) == pytest.approx(sum(leg.energy(x, passive=passive)), abs=1e-10)
    # Springs without dampers conserve energy in flight; the dampers dissipate it.
    undamped = flight_leg(b_hip=0.0, b_knee=0.0)
    m, md = model(undamped), model(leg)
    for x0 in STATES[1:]:
        energies = [sum(undamped.energy(x)) for x in mujoco_flight(m, x0, T)]
        assert np.ptp(energies) < 1e-8 * max(1.0, abs(energies[0]))
        damped = np.array([sum(leg.energy(x)) for x in mujoco_flight(md, x0, T)])
        assert np.all(np.diff(damped) <= 1e-9) and damped[-1] < damped[0] - 1e-3


def test_stiffening_springs_are_refused() -> None:
    stiff = Leg(passive=PassiveParams(spring="stiffening", cubic_knee=3.0))
    with pytest.raises(ValueError, match=r"PassiveParams\.cubic_knee.*stiffening"):
        leg_mjcf(stiff)
    with pytest.raises(ValueError, match=r"PassiveParams\.cubic_hip"):
        leg_mjcf(Leg(passive=PassiveParams(spring="stiffening", cubic_hip=1.0)))
    model(stiff, passive=False)  # without the passive elements there is nothing to refuse
    model(Leg(passive=PassiveParams(spring="stiffening")))  # zero cubic terms: a linear spring
    for bad in (0.0, -1e-3, float("nan")):
        with pytest.raises(ValueError, match="timestep"):
            leg_mjcf(Leg(), timestep=bad)


def test_write_mjcf(tmp_path: Path) -> None:
    path = write_mjcf(Leg(), tmp_path / "leg.xml")
    assert path == tmp_path / "leg.xml"
    assert mujoco.MjModel.from_xml_path(str(path)).nq == 4
    with pytest.raises(ValueError, match="directory"):
        write_mjcf(Leg(), tmp_path)
    with pytest.raises(ValueError, match="does not exist"):
        write_mjcf(Leg(), tmp_path / "missing" / "leg.xml")


def test_urdf() -> None:
    lp, pp = LegParams(), PassiveParams()
    text = leg_urdf(Leg())
    root = ET.fromstring(text)
    links = {e.get("name"): e for e in root.iter("link")}
    joints = {e.get("name"): e for e in root.iter("joint")}
    assert set(joints) == set(JOINT_NAMES)
    assert [joints[n].get("type") for n in JOINT_NAMES] == ["prismatic", "prismatic", "continuous", "continuous"]
    assert joints["hip"].find("axis").get("xyz") == "0 -1 0"
    assert float(joints["hip"].find("dynamics").get("damping")) == pp.b_hip
    assert float(joints["knee"].find("dynamics").get("damping")) == pp.b_knee
    for name, mass, length in (("thigh", lp.m1, lp.l1), ("shank", lp.m2, lp.l2)):
        inertial = links[name].find("inertial")
        assert float(inertial.find("mass").get("value")) == mass
        inertia = inertial.find("inertia")
        about_hinge = mass * (length**2 + lp.d**2) / 12
        assert float(inertia.get("iyy")) == float(inertia.get("izz")) == pytest.approx(about_hinge, rel=1e-15)
        assert float(inertia.get("ixx")) == pytest.approx(mass * lp.d**2 / 6, rel=1e-15)
        assert inertial.find("origin").get("xyz") == f"{length / 2!r} 0 0"
    assert "NOT EXPORTED" in text and "spring" in text
    no_passive = ET.fromstring(leg_urdf(Leg(), passive=False))
    dampers = [j.find("dynamics") for j in no_passive.iter("joint") if j.get("type") == "continuous"]
    assert [float(e.get("damping")) for e in dampers] == [0.0, 0.0]


def invoke(*args: str | Path):
    return CliRunner().invoke(app, ["export", *map(str, args)])


def test_cli_export_writes_files(tmp_path: Path) -> None:
    xml, urdf = tmp_path / "leg.xml", tmp_path / "leg.urdf"
    res = invoke("--mjcf", xml, "--urdf", urdf)
    assert res.exit_code == 0, res.output
    assert f"wrote {xml}" in res.stdout and f"wrote {urdf}" in res.stdout
    assert xml.read_text() == leg_mjcf(Leg()) and urdf.read_text() == leg_urdf(Leg())
    assert mujoco.MjModel.from_xml_path(str(xml)).nq == 4
    res = invoke("--mjcf", tmp_path / "only.xml", "--timestep", "0.001")
    assert res.exit_code == 0, res.output
    assert mujoco.MjModel.from_xml_path(str(tmp_path / "only.xml")).opt.timestep == 1e-3


@pytest.mark.parametrize(
    "args",
    [
        [],
        ["--mjcf", "{tmp}"],
        ["--mjcf", "{tmp}/missing/leg.xml"],
        ["--mjcf", "{tmp}/a.xml", "--urdf", "{tmp}/file.txt/leg.urdf"],
        ["--mjcf", "{tmp}/a.xml", "--urdf", "{tmp}/a.xml"],
        ["--mjcf", "{tmp}/a.xml", "--timestep", "0"],
    ],
    ids=["no-output", "directory", "missing-folder", "parent-is-file", "same-file", "bad-timestep"],
)
def test_cli_export_bad_options(tmp_path: Path, args: list[str]) -> None:
    (tmp_path / "file.txt").write_text("x")
    before = sorted(tmp_path.rglob("*"))
    res = invoke(*(a.format(tmp=tmp_path) for a in args))
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith("error: ") and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert sorted(tmp_path.rglob("*")) == before  # nothing written
