"""Parameter dataclasses: validation on construction, TOML/JSON round trips, argument checks, action scaling."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import tempfile
import typing
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sebic.model import (
    ActionBounds,
    ActuationParams,
    GroundParams,
    HipDisturbance,
    HipSurfaceParams,
    Leg,
    LegParams,
    PassiveParams,
    SimulationSettings,
    SquarePulse,
    pulse_width,
    sigma_for_width,
)
from sebic.model import serialisation as ser
from sebic.model.settings import H_AIR_RANGE, H_GROUND_RANGE, T_LIMIT

#: Every parameter dataclass, with the arguments it needs besides its defaults.
PARAM_CLASSES: dict[type, dict[str, object]] = {
    LegParams: {},
    PassiveParams: {},
    GroundParams: {},
    HipSurfaceParams: {},
    ActuationParams: {},
    ActionBounds: {},
    SquarePulse: {"amplitude": 10.0, "width": 0.1},
    HipDisturbance: {},
    SimulationSettings: {},
}


def _named(owner: str, field: str) -> str:
    """A regex that matches a message naming ``owner.field``."""
    return rf"\b{re.escape(owner)}\.{re.escape(field)}\b"


def _numeric_fields() -> list[tuple[type, str]]:
    """``(cls, field)`` for every field annotated as numbers.

    That is ``float``, ``int``, ``float | None`` and ``tuple[float, ...]``.
    """
    out = []
    for cls in PARAM_CLASSES:
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            hint = hints[f.name]
            args = set(typing.get_args(hint)) or {hint}
            if args & {float, int}:
                out.append((cls, f.name))
    return out


NUMERIC_FIELDS = _numeric_fields()


def _ids(case: tuple) -> str:
    return f"{case[0].__name__}.{case[1]}"


# ---- validation on construction -----------------------------------------------------------------


def test_the_numeric_field_list_is_complete() -> None:
    """A guard on the generic tests below: they must see the fields they are meant to cover."""
    names = {_ids(c) for c in NUMERIC_FIELDS}
    for expected in (
        "LegParams.m1",
        "LegParams.d",
        "PassiveParams.rest_knee",
        "GroundParams.k_y",
        "HipSurfaceParams.damping",
        "ActuationParams.window",
        "SquarePulse.onset",
        "HipDisturbance.constant",
        "SimulationSettings.h_ground",
        "SimulationSettings.chunk",
    ):
        assert expected in names
    for cls in PARAM_CLASSES:
        cls(**PARAM_CLASSES[cls])  # the defaults are valid


def _optional(cls: type, field: str) -> bool:
    return type(None) in typing.get_args(typing.get_type_hints(cls)[field])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "heavy", [1.0]], ids=repr)
@pytest.mark.parametrize("case", NUMERIC_FIELDS, ids=_ids)
def test_every_numeric_field_rejects_non_finite_and_non_numbers(case: tuple[type, str], bad: object) -> None:
    cls, field = case
    with pytest.raises(ValueError, match=_named(cls.__name__, field)):
        cls(**{**PARAM_CLASSES[cls], field: bad})


@pytest.mark.parametrize("case", [c for c in NUMERIC_FIELDS if not _optional(*c)], ids=_ids)
def test_required_numeric_fields_reject_none(case: tuple[type, str]) -> None:
    cls, field = case
    with pytest.raises(ValueError, match=_named(cls.__name__, field)):
        cls(**{**PARAM_CLASSES[cls], field: None})


POSITIVE = (
    [(LegParams, name) for name in ("m1", "m2", "l1", "l2", "d", "g")]
    + [
        (GroundParams, name)
        for name in ("v_y_max", "v_x_max", "v_limit", "static_penetration", "horizontal_deflection", "k_y", "k_x")
    ]
    + [
        (HipSurfaceParams, "height"),
        (ActuationParams, "window"),
        (SquarePulse, "width"),
    ]
    + [
        (SimulationSettings, name)
        for name in ("h_ground", "h_air", "clearance", "t_stance_max", "t_max", "fall_height", "stiff_factor")
        if name in {f.name for f in dataclasses.fields(SimulationSettings)}
    ]
)

NON_NEGATIVE = [(PassiveParams, name) for name in ("k_hip", "k_knee", "b_hip", "b_knee", "cubic_hip", "cubic_knee")] + [
    (GroundParams, "mu_slide"),
    (GroundParams, "mu_stick"),
    (HipSurfaceParams, "stiffness"),
    (HipSurfaceParams, "damping"),
    (SimulationSettings, "grf_floor"),
]


@pytest.mark.parametrize("bad", [0.0, -1e-9, -3.0], ids=repr)
@pytest.mark.parametrize("case", POSITIVE, ids=_ids)
def test_positive_fields_reject_zero_and_negative(case: tuple[type, str], bad: float) -> None:
    cls, field = case
    with pytest.raises(ValueError, match=_named(cls.__name__, field)):
        cls(**{**PARAM_CLASSES[cls], field: bad})


@pytest.mark.parametrize("case", NON_NEGATIVE, ids=_ids)
def test_non_negative_fields_reject_negative_and_accept_zero(case: tuple[type, str]) -> None:
    cls, field = case
    with pytest.raises(ValueError, match=_named(cls.__name__, field)):
        cls(**{**PARAM_CLASSES[cls], field: -1e-9})
    if field == "mu_stick":  # zero stick friction needs zero slide friction too
        GroundParams(mu_slide=0.0, mu_stick=0.0)
    else:
        cls(**{**PARAM_CLASSES[cls], field: 0.0})


@pytest.mark.parametrize(
    ("cls", "field", "bad"),
    [
        (PassiveParams, "spring", "quadratic"),
        (PassiveParams, "spring", "Linear"),
        (ActuationParams, "model", "torque"),
        (ActuationParams, "gate", "always"),
        (ActuationParams, "gate", ""),
        (Leg, "backend", "gpu"),
    ],
)
def test_choice_fields_reject_unknown_strings(cls: type, field: str, bad: str) -> None:
    with pytest.raises(ValueError, match=_named(cls.__name__, field)) as info:
        cls(**{field: bad})
    assert repr(bad) in str(info.value)


@pytest.mark.parametrize(
    ("build", "pattern"),
    [
        (lambda: PassiveParams(cubic_hip=1.0), r"cubic_hip"),
        (lambda: PassiveParams(spring="linear", cubic_knee=2.0), r"cubic_knee"),
        (lambda: GroundParams(mu_slide=0.9, mu_stick=0.8), r"GroundParams\.mu_stick"),
        (lambda: SimulationSettings(h_ground=1e-2, h_air=1e-3), r"SimulationSettings\.h_ground"),
        (lambda: SimulationSettings(chunk=0), r"SimulationSettings\.chunk"),
        (lambda: SimulationSettings(chunk=2.5), r"SimulationSettings\.chunk"),
        (lambda: ActionBounds(lower=(0.0,) * 5), r"ActionBounds\.lower"),
        (lambda: ActionBounds(upper=(1.0, 1.0, 1.0, 1.0, 1.0, math.nan)), r"ActionBounds\.upper"),
        (lambda: ActionBounds(lower=(0.0, 5000.0, 20.0, 20.0, 0.0, 0.0)), r"A_y"),
        (lambda: ActionBounds(upper=(2000.0, 4000.0, 1e6, 1e6, 0.3, -0.1)), r"mu_y"),
        (lambda: ActionBounds(lower=(-1.0, 0.0, 0.0, 20.0, 0.0, 0.0)), r"sigma_x"),
        (lambda: ActuationParams(bounds=(0.0,) * 6), r"ActuationParams\.bounds"),
        (lambda: HipDisturbance(pulses=tuple(SquarePulse(1.0, 0.1, i) for i in range(5))), r"HipDisturbance\.pulses"),
        (lambda: HipDisturbance(pulses=(1.0,)), r"HipDisturbance\.pulses"),
        (lambda: Leg(passive=LegParams()), r"Leg\.passive"),
        (lambda: Leg(leg={"m1": 5.0}), r"Leg\.leg"),
        (lambda: Leg(settings=None), r"Leg\.settings"),
    ],
)
def test_cross_field_and_structural_checks_name_the_field(build: typing.Callable[[], object], pattern: str) -> None:
    with pytest.raises(ValueError, match=pattern):
        build()


def _bool_case(case: tuple[type, str]) -> object:
    return case


@pytest.mark.parametrize("case", NUMERIC_FIELDS, ids=_ids)
def test_numeric_fields_reject_numeric_strings(case: tuple[type, str]) -> None:
    """A quoted number (e.g. ``m1 = "5"`` in TOML) must not slip through and stay a ``str``."""
    cls, field = case
    with pytest.raises(ValueError, match=_named(cls.__name__, field)):
        cls(**{**PARAM_CLASSES[cls], field: "5"})


@pytest.mark.parametrize("case", [_bool_case(c) for c in NUMERIC_FIELDS], ids=_ids)
def test_numeric_fields_reject_booleans(case: tuple[type, str]) -> None:
    cls, field = case
    with pytest.raises(ValueError, match=_named(cls.__name__, field)):
        cls(**{**PARAM_CLASSES[cls], field: True})


# ---- TOML and JSON round trips ------------------------------------------------------------------

FINITE = st.floats(allow_nan=False, allow_infinity=False)
POS = st.floats(min_value=0.0, exclude_min=True, allow_infinity=False)
NONNEG = st.floats(min_value=0.0, allow_infinity=False)

LEG_PARAMS = st.builds(LegParams, m1=POS, m2=POS, l1=POS, l2=POS, d=POS, g=POS)
PASSIVE = st.one_of(
    st.builds(
        PassiveParams,
        k_hip=NONNEG,
        k_knee=NONNEG,
        b_hip=NONNEG,
        b_knee=NONNEG,
        rest_hip=FINITE,
        rest_knee=FINITE,
        spring=st.just("linear"),
    ),
    st.builds(
        PassiveParams, k_hip=NONNEG, k_knee=NONNEG, spring=st.just("stiffening"), cubic_hip=NONNEG, cubic_knee=NONNEG
    ),
)


@st.composite
def grounds(draw: st.DrawFn) -> GroundParams:
    mu_slide = draw(st.floats(0.0, 2.0))
    return GroundParams(
        v_y_max=draw(POS),
        v_x_max=draw(POS),
        mu_slide=mu_slide,
        mu_stick=mu_slide + draw(st.floats(0.0, 1.0)),
        v_limit=draw(POS),
        static_penetration=draw(POS),
        horizontal_deflection=draw(POS),
        k_y=draw(st.none() | POS),
        k_x=draw(st.none() | POS),
    )


@st.composite
def action_bounds(draw: st.DrawFn, lo: float = -1e4, hi: float = 1e4, min_span: float = 0.0) -> ActionBounds:
    lower = draw(st.lists(st.floats(lo, hi), min_size=6, max_size=6))
    lower[2] = abs(lower[2]) + 1.0
    lower[3] = abs(lower[3]) + 1.0
    upper = [a + draw(st.floats(min_span, 1e4)) for a in lower]
    return ActionBounds(lower=tuple(lower), upper=tuple(upper))


SURFACE = st.builds(HipSurfaceParams, height=POS, stiffness=NONNEG, damping=NONNEG)
ACTUATION = st.builds(
    ActuationParams,
    model=st.sampled_from(["external", "joint_torque"]),
    gate=st.sampled_from(["contact", "window"]),
    window=POS,
    bounds=action_bounds(),
)
PULSE = st.builds(SquarePulse, amplitude=FINITE, width=POS, onset=FINITE)
DISTURBANCE = st.builds(HipDisturbance, constant=FINITE, pulses=st.lists(PULSE, max_size=4).map(tuple))


@st.composite
def simulation_settings(draw: st.DrawFn) -> SimulationSettings:
    h_air = draw(st.floats(*H_AIR_RANGE))
    return SimulationSettings(
        h_ground=draw(st.floats(H_GROUND_RANGE[0], min(h_air, H_GROUND_RANGE[1]))),
        h_air=h_air,
        clearance=draw(POS),
        t_stance_max=draw(st.floats(0.0, T_LIMIT, exclude_min=True)),
        t_max=draw(st.floats(0.0, T_LIMIT, exclude_min=True)),
        fall_height=draw(POS),
        grf_floor=draw(NONNEG),
        chunk=draw(st.integers(1, 4096)),
    )


LEGS = st.builds(
    Leg,
    leg=LEG_PARAMS,
    passive=PASSIVE,
    ground=grounds(),
    surface=SURFACE,
    actuation=ACTUATION,
    settings=simulation_settings(),
    backend=st.sampled_from(["auto", "compiled", "vm"]),
)

ANY_PARAMS = st.one_of(
    LEG_PARAMS, PASSIVE, grounds(), SURFACE, ACTUATION, action_bounds(), PULSE, DISTURBANCE, simulation_settings(), LEGS
)


def _round_trip(obj: object, suffix: str) -> object:
    with tempfile.TemporaryDirectory() as tmp:
        path = ser.dump(obj, Path(tmp) / f"params{suffix}")
        assert path.suffix == suffix
        return ser.load(type(obj), path)


@settings(max_examples=60, deadline=None)
@given(ANY_PARAMS, st.sampled_from([".toml", ".json"]))
def test_dump_load_round_trip_gives_an_equal_object(obj: object, suffix: str) -> None:
    back = _round_trip(obj, suffix)
    assert type(back) is type(obj)
    assert back == obj
    assert ser.from_dict(type(obj), ser.to_dict(obj)) == obj


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_round_trip_restores_nested_types(suffix: str) -> None:
    act = ActuationParams(model="joint_torque", gate="window", window=0.2, bounds=ActionBounds.hardware(1200.0, 0.02))
    back = _round_trip(act, suffix)
    assert back == act
    assert isinstance(back.bounds, ActionBounds)
    assert isinstance(back.bounds.lower, tuple) and isinstance(back.bounds.upper, tuple)

    dist = HipDisturbance(constant=-9.5, pulses=(SquarePulse(69.0, 0.1, 1.0), SquarePulse(-41.4, 0.4, 2.5)))
    back = _round_trip(dist, suffix)
    assert back == dist
    assert isinstance(back.pulses, tuple)
    assert all(isinstance(p, SquarePulse) for p in back.pulses)

    leg = Leg(ground=GroundParams(k_y=1e4), actuation=act, passive=PassiveParams(spring="stiffening", cubic_hip=0.5))
    back = _round_trip(leg, suffix)
    assert back == leg
    assert back.ground.k_x is None and back.ground.k_y == 1e4


def test_toml_file_is_readable_and_omits_unset_optionals(tmp_path: Path) -> None:
    path = ser.dump(Leg(), tmp_path / "leg.toml")
    text = path.read_text()
    assert "[actuation.bounds]" in text and "k_y" not in text
    data = json.loads(ser.dump(Leg(), tmp_path / "leg.json").read_text())
    assert data["ground"]["k_y"] is None
    assert data["actuation"]["bounds"]["lower"] == list(ActionBounds().lower)


@pytest.mark.parametrize(
    ("cls", "data", "names"),
    [
        (LegParams, {"m1": 5.0, "mass": 7.0}, ["mass"]),
        (LegParams, {"M1": 5.0, "l3": 0.1}, ["M1", "l3"]),
        (ActuationParams, {"bounds": {"lower": [0.0, 0.0, 20.0, 20.0, 0.0, 0.0], "lowr": []}}, ["lowr"]),
        (HipDisturbance, {"pulses": [{"amplitude": 1.0, "width": 0.1, "start": 0.0}]}, ["start"]),
        (Leg, {"passive": {"k_hip": 80.0, "K_knee": 40.0}}, ["K_knee"]),
        (Leg, {"ground_params": {}}, ["ground_params"]),
    ],
)
def test_unknown_keys_are_an_error_naming_them(cls: type, data: dict, names: list[str]) -> None:
    with pytest.raises(ValueError) as info:
        ser.from_dict(cls, data)
    for name in names:
        assert repr(name) in str(info.value)


def test_loading_a_file_with_an_unknown_key_names_it(tmp_path: Path) -> None:
    path = tmp_path / "leg.toml"
    path.write_text('backend = "vm"\n[leg]\nm1 = 4.0\nmas = 2.0\n')
    with pytest.raises(ValueError, match=r"LegParams.*'mas'"):
        ser.load(Leg, path)
    path.write_text("[settings]\nh_gound = 1e-4\n")
    with pytest.raises(ValueError, match=r"'h_gound'"):
        ser.load(Leg, path)


@pytest.mark.parametrize(
    ("name", "text", "pattern"),
    [
        ("bad.yaml", "m1: 5", r"unsupported extension"),
        ("bad.toml", "m1 = = 5", r"cannot parse"),
        ("bad.json", "{m1: 5}", r"cannot parse"),
        ("list.json", "[1, 2]", r"top level"),
        ("value.toml", 'm1 = "heavy"', r"LegParams\.m1"),
        ("neg.json", '{"m1": -5}', r"LegParams\.m1"),
        ("nan.toml", "m2 = nan", r"LegParams\.m2"),
    ],
)
def test_bad_files_raise_value_error(tmp_path: Path, name: str, text: str, pattern: str) -> None:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ValueError, match=pattern):
        ser.load(LegParams, path)


@pytest.mark.parametrize(
    ("cls", "data", "pattern"),
    [
        (SquarePulse, {"amplitude": 1.0}, r"SquarePulse.*missing.*'width'"),
        (HipDisturbance, {"pulses": [{"width": 0.1}]}, r"HipDisturbance\.pulses.*'amplitude'"),
        (Leg, {"passive": {"k_hip": -1.0}}, r"Leg\.passive.*PassiveParams\.k_hip"),
        (Leg, {"actuation": {"bounds": {"lower": [0.0] * 5}}}, r"Leg\.actuation.*ActionBounds\.lower"),
    ],
)
def test_nested_errors_say_where(cls: type, data: dict, pattern: str) -> None:
    with pytest.raises(ValueError, match=pattern):
        ser.from_dict(cls, data)


def test_bad_structure_and_missing_files_raise_value_error(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="no such file"):
        ser.load(LegParams, tmp_path / "missing.toml")
    with pytest.raises(ValueError, match="unsupported extension"):
        ser.dump(LegParams(), tmp_path / "leg.yaml")
    with pytest.raises(ValueError, match=r"ActuationParams\.bounds|ActionBounds"):
        ser.from_dict(ActuationParams, {"bounds": 3})
    with pytest.raises(ValueError, match=r"HipDisturbance\.pulses"):
        ser.from_dict(HipDisturbance, {"pulses": 3})
    with pytest.raises(ValueError, match=r"ActionBounds\.lower"):
        ser.from_dict(ActionBounds, {"lower": [1.0, 2.0]})


# ---- argument checks of the Leg API ---------------------------------------------------------------

LEG = Leg()
IMPACT = np.array([-1.3, -0.5, 0.0, 0.0, 1.5, -0.5])
THETA = np.array([0.0, 500.0, 100.0, 100.0, 0.05, 0.05])
X0 = np.array([-1.57, -0.35, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0])


def _with_nan(a: np.ndarray, i: int = 0) -> np.ndarray:
    b = np.array(a, dtype=float)
    b.flat[i] = math.nan
    return b


@pytest.mark.parametrize(
    ("call", "pattern"),
    [
        (lambda: LEG.rollout(X0[:7], 1.0), r"\bx0\b"),
        (lambda: LEG.rollout(X0[:, None], 1.0), r"\bx0\b"),
        (lambda: LEG.rollout(np.concatenate([X0, [0.0]]), 1.0), r"\bx0\b"),
        (lambda: LEG.rollout(_with_nan(X0, 3), 1.0), r"\bx0\b"),
        (lambda: LEG.rollout(np.where(np.arange(8) == 5, math.inf, X0), 1.0), r"\bx0\b"),
        (lambda: LEG.rollout(["a"] * 8, 1.0), r"\bx0\b"),
        (lambda: LEG.rollout(X0, 0.0), r"\bduration\b"),
        (lambda: LEG.rollout(X0, -1.0), r"\bduration\b"),
        (lambda: LEG.rollout(X0, math.nan), r"\bduration\b"),
        (lambda: LEG.rollout(X0, 1.0, theta=THETA[:5]), r"\btheta\b"),
        (lambda: LEG.rollout(X0, 1.0, theta=_with_nan(THETA, 2)), r"\btheta\b"),
        (lambda: LEG.stride(IMPACT[:5], THETA), r"\bimpact_states?\b"),
        (lambda: LEG.stride(np.zeros((2, 3, 6)), THETA), r"\bimpact_states?\b"),
        (lambda: LEG.stride(_with_nan(IMPACT, 4), THETA), r"\bimpact_states?\b"),
        (lambda: LEG.stride(IMPACT, THETA[:4]), r"\bthetas?\b"),
        (lambda: LEG.stride(IMPACT, np.concatenate([THETA, [1.0]])), r"\bthetas?\b"),
        (lambda: LEG.stride(IMPACT, _with_nan(THETA, 0)), r"\bthetas?\b"),
        (lambda: LEG.strides(np.tile(IMPACT, (3, 1)), np.tile(THETA, (2, 1))), r"thetas.*impact_states"),
        (lambda: LEG.strides(np.tile(IMPACT, (3, 1)), _with_nan(np.tile(THETA, (3, 1)), 13)), r"\bthetas\b"),
        (lambda: LEG.mass_matrix(X0[:3]), r"\bq\b"),
        (lambda: LEG.coriolis(X0[:4], _with_nan(X0[4:])), r"\bv\b"),
        (lambda: LEG.energy(X0[:7]), r"\bx\b"),
        (lambda: LEG.full_state(IMPACT[:5]), r"\bimpact_state\b"),
    ],
)
def test_leg_api_rejects_bad_shapes_and_nan_naming_the_argument(
    call: typing.Callable[[], object], pattern: str
) -> None:
    with pytest.raises(ValueError, match=pattern):
        call()


@pytest.mark.parametrize(
    "call",
    [
        lambda: LEG.stride(IMPACT, THETA, t0=math.nan),
        lambda: LEG.stride(IMPACT, THETA, t0=np.zeros(3)),
        lambda: LEG.strides(np.tile(IMPACT, (2, 1)), THETA, t0=np.zeros(3)),
        lambda: LEG.strides(np.tile(IMPACT, (2, 1)), THETA, t0=np.array([0.0, math.inf])),
    ],
    ids=["stride-nan", "stride-array", "strides-shape", "strides-inf"],
)
def test_strides_reject_a_bad_start_time(call: typing.Callable[[], object]) -> None:
    with pytest.raises(ValueError, match=r"\bt0\b"):
        call()


def test_stride_rejects_a_batch() -> None:
    """``stride`` is for one stride: a batch must not silently run and return only its first row."""
    with pytest.raises(ValueError, match=r"\bimpact_state\b"):
        LEG.stride(np.tile(IMPACT, (2, 1)), THETA)
    with pytest.raises(ValueError, match=r"\btheta\b"):
        LEG.stride(IMPACT, np.tile(THETA, (2, 1)))


@pytest.mark.parametrize(
    "call",
    [lambda: LEG.rollout(X0, 0.1, disturbance=69.0), lambda: LEG.stride(IMPACT, THETA, disturbance="push")],
    ids=["rollout", "stride"],
)
def test_simulators_reject_a_wrong_disturbance_type(call: typing.Callable[[], object]) -> None:
    with pytest.raises(ValueError, match=r"\bdisturbance\b"):
        call()


# ---- action scaling -----------------------------------------------------------------------------

BOUNDS = st.one_of(st.just(ActionBounds()), st.just(ActionBounds.hardware()), action_bounds(min_span=1e-2))
UNIT = st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6).map(np.array)
ANYWHERE = st.lists(st.floats(-1e6, 1e6), min_size=6, max_size=6).map(np.array)


def _scale(b: ActionBounds) -> np.ndarray:
    return np.maximum(np.abs(b.low), np.abs(b.high)) + 1.0


@settings(max_examples=100, deadline=None)
@given(BOUNDS, UNIT)
def test_from_unit_then_to_unit_is_the_identity(b: ActionBounds, u: np.ndarray) -> None:
    theta = b.from_unit(u)
    assert b.contains(theta)
    span = b.high - b.low
    np.testing.assert_allclose(b.to_unit(theta), u, rtol=0, atol=1e-12 * np.max(_scale(b) / span))


@settings(max_examples=100, deadline=None)
@given(BOUNDS, UNIT)
def test_to_unit_then_from_unit_is_the_identity_inside_the_box(b: ActionBounds, u: np.ndarray) -> None:
    theta = b.low + (u + 1) / 2 * (b.high - b.low)  # any point of the box
    unit = b.to_unit(theta)
    assert np.all(np.abs(unit) <= 1 + 1e-9)
    np.testing.assert_allclose(b.from_unit(unit), theta, rtol=0, atol=1e-12 * np.max(_scale(b)))


@settings(max_examples=100, deadline=None)
@given(BOUNDS, ANYWHERE)
def test_from_unit_clips_to_the_unit_box(b: ActionBounds, u: np.ndarray) -> None:
    theta = b.from_unit(u)
    assert np.all(theta >= b.low) and np.all(theta <= b.high)
    np.testing.assert_array_equal(theta, b.from_unit(np.clip(u, -1.0, 1.0)))


@pytest.mark.parametrize("b", [ActionBounds(), ActionBounds.hardware()], ids=["default", "hardware"])
def test_unit_box_corners_map_to_the_bounds(b: ActionBounds) -> None:
    np.testing.assert_array_equal(b.from_unit(-np.ones(6)), b.low)
    np.testing.assert_allclose(b.from_unit(np.ones(6)), b.high, rtol=1e-15)
    np.testing.assert_array_equal(b.from_unit(np.full(6, -7.0)), b.low)
    np.testing.assert_allclose(b.from_unit(np.full(6, 3.0)), b.high, rtol=1e-15)
    np.testing.assert_allclose(b.from_unit(np.zeros(6)), (b.low + b.high) / 2, rtol=1e-15)
    np.testing.assert_allclose(b.to_unit(b.low), -np.ones(6), atol=1e-15)
    np.testing.assert_allclose(b.to_unit(b.high), np.ones(6), atol=1e-15)
    # Batches of actions, shape (n, 6).
    u = np.linspace(-1.5, 1.5, 18).reshape(3, 6)
    assert b.from_unit(u).shape == (3, 6)
    np.testing.assert_allclose(b.to_unit(b.from_unit(u)), np.clip(u, -1, 1), atol=1e-12)


def test_degenerate_bounds_pin_the_parameter() -> None:
    b = ActionBounds(lower=(0.0, 0.0, 50.0, 20.0, 0.1, 0.0), upper=(0.0, 100.0, 50.0, 1e3, 0.1, 0.3))
    theta = b.from_unit(np.array([0.3, 0.0, -0.4, 0.0, 1.0, 0.0]))
    assert (theta[0], theta[2], theta[4]) == (0.0, 50.0, 0.1)
    assert np.all(np.isfinite(b.to_unit(theta)))


def test_hardware_bounds_and_pulse_width() -> None:
    b = ActionBounds.hardware(max_force=1500.0, min_width=0.010)
    assert b.high[2] == pytest.approx(sigma_for_width(0.010))
    assert pulse_width(b.high[2]) == pytest.approx(0.010)
    assert b.low[0] == -1500.0 and b.high[0] == 1500.0 and b.high[1] == 1500.0
    for width in (1.7e-3, 0.01, 0.1):
        assert pulse_width(sigma_for_width(width)) == pytest.approx(width, rel=1e-12)
    # Full width at half maximum: the pulse exp(-sigma t^2) is 1/2 at t = width / 2.
    sigma = sigma_for_width(0.02)
    assert math.exp(-sigma * 0.01**2) == pytest.approx(0.5, rel=1e-12)


# ---- array inputs: sebic.model.validation.vector / batch / numeric ---------------------------------

NOT_REAL_ARRAYS = [
    np.array(["1", "2", "3", "4", "5", "6"]),  # 'U'
    np.array([b"1", b"2", b"3", b"4", b"5", b"6"]),  # 'S'
    np.ones(6, dtype=bool),  # 'b'
    np.ones(6, dtype=complex),  # 'c': the imaginary part must not be dropped silently
    np.array([1.0, 2.0, 3.0, 4.0, 5.0, 1j]),
    np.array([1.0, 2.0, 3.0, 4.0, 5.0, "6"], dtype=object),  # 'O' holding a string
    np.array([1.0, 2.0, 3.0, 4.0, 5.0, None], dtype=object),
    [1.0, 2.0, 3.0, 4.0, 5.0, np.True_],
    [1.0, 2.0, 3.0, 4.0, 5.0, 2 + 0j],
    ["1", "2", "3", "4", "5", "6"],
]


@pytest.mark.parametrize("bad", NOT_REAL_ARRAYS, ids=lambda a: f"{type(a).__name__}-{getattr(a, 'dtype', '')}")
def test_vector_and_batch_reject_arrays_that_are_not_real_numbers(bad: object) -> None:
    from sebic.model import validation as check

    with pytest.raises(ValueError, match="theta"):
        check.vector("theta", bad, 6)
    with pytest.raises(ValueError, match="thetas"):
        check.batch("thetas", bad, 6)
    with pytest.raises(ValueError, match="thetas"):
        check.batch("thetas", [bad, bad] if not isinstance(bad, list) else [bad], 6)
    with pytest.raises(ValueError, match="theta"):
        Leg().stride(np.zeros(6), bad)


def test_vector_and_batch_accept_real_numbers_of_any_width() -> None:
    from sebic.model import validation as check

    for good in (np.arange(6), np.arange(6, dtype=np.float32), np.arange(6, dtype=np.uint8), list(range(6))):
        np.testing.assert_array_equal(check.vector("v", good, 6), np.arange(6.0))
    obj = np.array([1, 2.5, np.float32(3), 4, 5, 6], dtype=object)
    assert check.vector("v", obj, 6).dtype == np.float64
    assert check.batch("b", np.zeros((0, 6)), 6).shape == (0, 6)
    with pytest.raises(ValueError, match=r"rows \[1\]"):
        check.batch("b", [[0.0] * 6, [math.inf] + [0.0] * 5], 6)
