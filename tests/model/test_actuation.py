"""The actuation table's contract and the packed vectors' field maps.

Every model in ``ACTUATION_MODELS`` is one row of ``ACTUATION_TABLE``; the simulator (the SX the
compiled step integrates), the scipy reference and the collocation NLP all take the generalised
force of the pulses from that row. A new model is a new row (``test_a_new_model_is_one_table_row``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from sebic.model import (
    ActuationParams,
    GroundParams,
    HipDisturbance,
    HipSurfaceParams,
    Leg,
    PassiveParams,
    SquarePulse,
)
from sebic.model import actuation as act_mod
from sebic.model.actuation import (
    ACTUATION,
    ACTUATION_FIELDS,
    ACTUATION_MODELS,
    ACTUATION_TABLE,
    ActuationModel,
    contact_pulse,
    gaussian_force,
    generalised_force,
)
from sebic.model.body import LEG, body_weight
from sebic.model.disturbance import DISTURBANCE, MAX_PULSES, constant_push, pulse_slots
from sebic.model.dynamics import continuous_rhs
from sebic.model.ground import GROUND, GROUND_FIELDS
from sebic.model.hip_surface import SURFACE, SURFACE_FIELDS
from sebic.model.layout import N_CONTINUOUS, NP, NZ, P_BLOCKS, Z
from sebic.model.passive import PASSIVE, PASSIVE_FIELDS
from sebic.model.reference import _functions as reference_functions
from sebic.optim.collocation import _phase_dynamics

THETA = np.array([350.0, 1400.0, 2500.0, 3500.0, 0.03, 0.04])
T_PULSE = 0.035  # s since touchdown


def _random_e_f(rng: np.random.Generator) -> tuple[ca.DM, ca.DM]:
    return ca.DM(rng.standard_normal((2, 4))), ca.DM(100.0 * rng.standard_normal(2))


# ---- the table -------------------------------------------------------------------------------


def test_every_model_is_a_table_row_with_a_mapping() -> None:
    assert tuple(m.name for m in ACTUATION_TABLE) == ACTUATION_MODELS
    assert len(set(ACTUATION_MODELS)) == len(ACTUATION_MODELS)
    rng = np.random.default_rng(1)
    E, F = _random_e_f(rng)
    for i, row in enumerate(ACTUATION_TABLE):
        assert isinstance(row.pulse_on_contact, bool)
        assert np.asarray(row.generalised_force(E, F)).shape == (4, 1)
        params = ActuationParams(model=row.name)
        assert params.flag == i and params.pulse_on_contact is row.pulse_on_contact
        assert params.vector()[ACTUATION["model"]] == i


@pytest.mark.parametrize("model", ACTUATION_MODELS)
def test_every_way_of_naming_a_model_gives_its_mapping(model: str) -> None:
    """A name, the params, the numeric flag and the symbolic flag (evaluated) agree, on random E, F."""
    flag = ACTUATION_MODELS.index(model)
    sym = ca.SX.sym("flag")
    e_sym, f_sym = ca.SX.sym("E", 2, 4), ca.SX.sym("F", 2)
    tau_sym = ca.Function("tau", [sym, e_sym, f_sym], [generalised_force(sym, e_sym, f_sym)])
    pulse_sym = ca.Function("pulse", [sym, f_sym], [contact_pulse(sym, f_sym)])
    rng = np.random.default_rng(flag)
    for _ in range(5):
        E, F = _random_e_f(rng)
        want = np.asarray(ACTUATION_TABLE[flag].generalised_force(E, F)).ravel()
        for spec in (model, ActuationParams(model=model), float(flag), np.float64(flag), ca.DM(flag)):
            assert np.array_equal(np.asarray(generalised_force(spec, E, F)).ravel(), want)
        assert np.array_equal(np.asarray(tau_sym(flag, E, F)).ravel(), want)
        on_contact = ACTUATION_TABLE[flag].pulse_on_contact
        pulse = np.asarray(pulse_sym(flag, F)).ravel()
        assert np.array_equal(pulse, np.asarray(F).ravel() if on_contact else np.zeros(2))
        known = np.asarray(contact_pulse(model, F) + ca.DM.zeros(2)).ravel()
        assert np.array_equal(known, pulse)


def test_a_bad_flag_is_refused() -> None:
    E, F = _random_e_f(np.random.default_rng(0))
    for bad in (-1.0, float(len(ACTUATION_MODELS)), float("nan"), "torque"):
        with pytest.raises(ValueError):
            generalised_force(bad, E, F)


def test_the_paper_models_map_as_documented() -> None:
    E, F = _random_e_f(np.random.default_rng(3))
    e, f = np.asarray(E), np.asarray(F).ravel()
    assert np.allclose(np.asarray(generalised_force("external", E, F)).ravel(), e.T @ f, rtol=1e-14)
    want = np.concatenate([-(e[:, 0:2].T @ f), [0.0, 0.0]])
    assert np.allclose(np.asarray(generalised_force("joint_torque", E, F)).ravel(), want, rtol=1e-14)
    assert ActuationParams(model="external").pulse_on_contact
    assert not ActuationParams(model="joint_torque").pulse_on_contact


# ---- the three users agree -------------------------------------------------------------------


def _state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    q = np.array([-1.57, -0.35, 0.0, 0.88]) + np.array([0.3, 0.3, 0.05, 0.02]) * rng.standard_normal(4)
    return q, rng.standard_normal(4)


def _stance_z(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A state in contact during the stride's stance, clock at ``T_PULSE``: the gate is open."""
    z = np.zeros(NZ)
    z[0:4], z[4:8] = q, v
    z[Z["t"]], z[Z["phase"]], z[Z["contact"]], z[Z["direction"]] = T_PULSE, 0.0, 1.0, 1.0
    return z


def _tau_from_accel(leg: Leg, q: np.ndarray, accel_on: np.ndarray, accel_off: np.ndarray) -> np.ndarray:
    """The actuation's generalised force from accelerations with and without the pulses."""
    return leg.mass_matrix(q) @ (accel_on - accel_off)


def _simulator_accel(leg: Leg, z: np.ndarray, theta: np.ndarray) -> np.ndarray:
    xc, d, th, p = ca.SX.sym("xc", N_CONTINUOUS), ca.SX.sym("d", NZ), ca.SX.sym("theta", 6), ca.SX.sym("P", NP)
    t = ca.SX.sym("t")
    fn = ca.Function("rhs", [xc, d, th, p, t], [continuous_rhs(xc, d, th, p, t, t)])
    params = leg.param_vector(stride_mode=True)
    return np.asarray(fn(z[0:N_CONTINUOUS], z, theta, params, z[Z["t"]])).ravel()[4:8]


def _reference_accel(leg: Leg, z: np.ndarray, theta: np.ndarray) -> np.ndarray:
    params = leg.param_vector(stride_mode=True)
    ctx = ca.DM(np.concatenate([z, theta, params, [z[Z["t"]]]]))
    return np.asarray(reference_functions()["rhs"](z[0:N_CONTINUOUS], z[Z["t"]], ctx)).ravel()[4:8]


def _collocation_accel(leg: Leg, z: np.ndarray, theta: np.ndarray) -> np.ndarray:
    f = _phase_dynamics(leg, stance=True)
    x = np.concatenate([z[0:8], [leg.foot_position(z[0:4])[0]]])  # friction anchor under the foot
    xdot, _, _ = f(x, z[Z["t"]], theta, leg.passive.vector())
    return np.asarray(xdot).ravel()[4:8]


@pytest.mark.parametrize("model", ACTUATION_MODELS)
def test_simulator_reference_and_collocation_use_the_table(model: str) -> None:
    leg = Leg(actuation=ActuationParams(model=model))
    off = THETA * np.array([0, 0, 1, 1, 1, 1])  # zero amplitudes: no pulse
    rng = np.random.default_rng(7 + act_mod.ACTUATION_MODELS.index(model))  # the table as patched
    for _ in range(4):
        q, v = _state(rng)
        z = _stance_z(q, v)
        theta = THETA * rng.uniform(0.5, 1.5, 6)
        E = ca.DM(leg.contact_jacobian(q))
        F = gaussian_force(T_PULSE, theta)
        want = np.asarray(generalised_force(model, E, F)).ravel()
        scale = np.max(np.abs(want)) + 1.0
        for accel in (_simulator_accel, _reference_accel, _collocation_accel):
            tau = _tau_from_accel(leg, q, accel(leg, z, theta), accel(leg, z, off))
            assert np.allclose(tau, want, rtol=1e-9, atol=1e-9 * scale), accel.__name__


def test_a_new_model_is_one_table_row(monkeypatch: pytest.MonkeyPatch) -> None:
    """Adding a row (here a push on the hip) reaches the simulator, the reference and collocation."""
    row = ActuationModel("hip_push", lambda E, F: ca.vertcat(0, 0, F[0], F[1]), pulse_on_contact=False)
    monkeypatch.setattr(act_mod, "ACTUATION_TABLE", (*ACTUATION_TABLE, row))
    monkeypatch.setattr(act_mod, "ACTUATION_MODELS", (*ACTUATION_MODELS, row.name))
    reference_functions.cache_clear()
    try:
        test_simulator_reference_and_collocation_use_the_table("hip_push")
        assert Leg(actuation=ActuationParams(model="hip_push")).param_vector(stride_mode=True).shape == (NP,)
    finally:
        reference_functions.cache_clear()


# ---- field maps ------------------------------------------------------------------------------


def test_field_maps_define_the_packed_vectors() -> None:
    bw = 68.67
    ground = GroundParams(k_y=1.0e4)
    gp = GROUND.of(ground.vector(bw))
    assert len(ground.vector(bw)) == len(GROUND_FIELDS)
    assert gp["k_y"] == 1.0e4 and gp["k_x"] == ground.stiffness(bw)[1]
    for name in GROUND_FIELDS[2:]:
        assert gp[name] == getattr(ground, name)
    passive = PassiveParams(spring="stiffening", cubic_knee=0.7)
    pp = PASSIVE.of(passive.vector())
    assert all(pp[n] == getattr(passive, n) for n in PASSIVE_FIELDS)
    assert PASSIVE.of(PassiveParams(cubic_hip=0.0).vector())["cubic_hip"] == 0.0
    surface = HipSurfaceParams(height=0.6, stiffness=1000.0, damping=3.0)
    assert all(SURFACE.of(surface.vector())[n] == getattr(surface, n) for n in SURFACE_FIELDS)
    act = ActuationParams(model="joint_torque", gate="window", window=0.07)
    assert ACTUATION.pack(dict(zip(ACTUATION_FIELDS, act.vector(), strict=True))) == list(act.vector())
    assert ACTUATION.of(act.vector()).get("window_gate", "window") == (1.0, 0.07)
    leg = Leg()
    assert body_weight(leg.leg.vector()) == leg.body_weight
    assert LEG.of(leg.leg.vector())["l2"] == leg.leg.l2
    sizes = dict(P_BLOCKS)
    assert sizes["ground"] == len(GROUND) and sizes["passive"] == len(PASSIVE) and sizes["surface"] == len(SURFACE)
    assert sizes["actuation"] == len(ACTUATION) and sizes["disturbance"] == len(DISTURBANCE)
    assert sizes["leg"] == len(LEG)


def test_disturbance_accessors_name_the_pulse_slots() -> None:
    dist = HipDisturbance(2.5, (SquarePulse(30.0, 0.05, 0.1), SquarePulse(-5.0, 0.01, 0.4)))
    dv = dist.vector()
    assert constant_push(dv) == 2.5
    slots = pulse_slots(dv)
    assert len(slots) == MAX_PULSES
    assert slots[0] == (30.0, 0.1, 0.1 + 0.05) and slots[1] == (-5.0, 0.4, 0.4 + 0.01)
    assert all(s == (0.0, 0.0, 0.0) for s in slots[2:])
