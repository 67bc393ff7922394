"""Simulation scenarios: a drop test or a sequence of strides, read from a TOML/JSON file.

A scenario file holds a :class:`Scenario` as nested tables (every table optional except the one its
``kind`` needs)::

    kind = "strides"             # or "drop"

    [strides]
    impact_state = [-1.3208, -0.35, 0.0, 0.0, 1.0, -0.5]   # [theta_hip, theta_knee, omega_hip, omega_knee, v_x, v_y]
    theta = [180.0, 1400.0, 2000.0, 3000.0, 0.05, 0.1]     # [A_x, A_y, sigma_x, sigma_y, mu_x, mu_y]
    count = 5

    [passive]                    # any model component: leg, passive, ground, surface, actuation, settings
    k_hip = 100.0

    [[disturbance.pulses]]       # horizontal hip pushes, absolute time (s)
    amplitude = 35.0
    width = 0.1
    onset = 0.5

:func:`run_scenario` simulates it and returns a :class:`ScenarioResult` whose trajectory is in
absolute time and world coordinates; :func:`save_data` writes it as NPZ or CSV.
"""

from __future__ import annotations

import csv
import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sebic.model import validation as check
from sebic.model.actuation import ActuationParams
from sebic.model.body import LegParams
from sebic.model.disturbance import HipDisturbance
from sebic.model.ground import GroundParams
from sebic.model.hip_surface import HipSurfaceParams
from sebic.model.impact_state import IMPACT_NAMES, IMPACT_UNITS
from sebic.model.layout import Status
from sebic.model.leg import Leg
from sebic.model.passive import PassiveParams
from sebic.model.results import Rollout, StrideResult, Trajectory
from sebic.model.serialisation import from_dict, read_table, to_dict
from sebic.model.settings import SimulationSettings

KINDS = ("drop", "strides")
FORMATS = ("npz", "csv")

#: Columns of the trajectory CSV: (name, unit).
TRAJECTORY_COLUMNS: tuple[tuple[str, str], ...] = (
    ("t", "s"),
    ("theta_hip", "rad"),
    ("theta_knee", "rad"),
    ("x", "m"),
    ("y", "m"),
    ("omega_hip", "rad/s"),
    ("omega_knee", "rad/s"),
    ("v_x", "m/s"),
    ("v_y", "m/s"),
    ("F_x", "N"),
    ("F_y", "N"),
    ("F_ag_x", "N"),
    ("F_ag_y", "N"),
    ("f_v", "N"),
    ("F_dist", "N"),
    ("contact", "1"),
    ("stick", "1"),
    ("foot_x", "m"),
    ("foot_y", "m"),
)

#: Scalar per-stride metrics saved by :func:`save_data`: (name, unit).
STRIDE_METRICS: tuple[tuple[str, str], ...] = (
    ("t0", "s"),
    ("stride_time", "s"),
    ("stance_time", "s"),
    ("stance_fraction", "1"),
    ("bearing_time", "s"),
    ("bearing_fraction", "1"),
    ("stride_length", "m"),
    ("mean_velocity", "m/s"),
    ("int_actuation", "N s"),
    ("int_hip_surface", "N s"),
    ("actuation_work", "J"),
    ("effort", "N s/m"),
    ("peak_friction", "1"),
    ("peak_grf", "N"),
    ("peak_actuation", "N"),
    ("peak_ground_force", "N"),
    ("ground_friction", "1"),
    ("offset", "m"),
)


def _float_tuple(owner: str, name: str, value: object, size: int) -> tuple[float, ...]:
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise ValueError(f"{owner}.{name} must be a list of {size} numbers, got {value!r}")
    try:
        arr = check.vector(f"{owner}.{name}", value, size)
    except ValueError as exc:
        raise ValueError(str(exc)) from None
    return tuple(float(v) for v in arr)


def _count(owner: str, name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"{owner}.{name} must be a positive integer, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class DropSpec:
    """A drop test: the leg released at rest (joint rates zero) with its foot ``height`` (m) above the ground.

    The foot starts at world ``x = 0``; the joint angles (rad) set the pose, ``v_x``/``v_y`` (m/s)
    the hip's initial velocity. ``duration`` (s) of the rollout; ``theta`` (6,), if given, the
    Gaussian pulses fired at every touchdown (clock from that touchdown).
    """

    height: float = 0.05
    theta_hip: float = -math.pi / 2
    theta_knee: float = -0.35
    v_x: float = 0.0
    v_y: float = 0.0
    duration: float = 2.0
    theta: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", check.non_negative("DropSpec", "height", self.height))
        for name in ("theta_hip", "theta_knee", "v_x", "v_y"):
            object.__setattr__(self, name, check.finite("DropSpec", name, getattr(self, name)))
        object.__setattr__(self, "duration", check.positive("DropSpec", "duration", self.duration))
        if self.theta is not None:
            object.__setattr__(self, "theta", _float_tuple("DropSpec", "theta", self.theta, 6))

    def initial_state(self, leg: Leg) -> np.ndarray:
        """Full state (8,) with the foot at ``(0, height)``."""
        q = np.array([self.theta_hip, self.theta_knee, 0.0, 0.0])
        foot = leg.foot_position(q)
        return np.array(
            [self.theta_hip, self.theta_knee, -foot[0], self.height - foot[1], 0.0, 0.0, self.v_x, self.v_y]
        )


@dataclass(frozen=True)
class StrideSpec:
    """``count`` strides from the touchdown ``impact_state`` (6,), each with the same action ``theta`` (6,)."""

    impact_state: tuple[float, ...]
    theta: tuple[float, ...]
    count: int = 5

    def __post_init__(self) -> None:
        object.__setattr__(self, "impact_state", _float_tuple("StrideSpec", "impact_state", self.impact_state, 6))
        object.__setattr__(self, "theta", _float_tuple("StrideSpec", "theta", self.theta, 6))
        object.__setattr__(self, "count", _count("StrideSpec", "count", self.count))


_COMPONENTS: tuple[tuple[str, type], ...] = (
    ("leg", LegParams),
    ("passive", PassiveParams),
    ("ground", GroundParams),
    ("surface", HipSurfaceParams),
    ("actuation", ActuationParams),
    ("settings", SimulationSettings),
    ("drop", DropSpec),
    ("disturbance", HipDisturbance),
)


@dataclass(frozen=True)
class Scenario:
    """What to simulate (``kind``: ``"drop"`` or ``"strides"``), on which model, under which hip push.

    ``strides`` is required when ``kind == "strides"``. ``disturbance`` times are absolute (s): from
    the rollout's start for a drop, from the first touchdown for strides.
    """

    kind: str = "drop"
    leg: LegParams = field(default_factory=LegParams)
    passive: PassiveParams = field(default_factory=PassiveParams)
    ground: GroundParams = field(default_factory=GroundParams)
    surface: HipSurfaceParams = field(default_factory=HipSurfaceParams)
    actuation: ActuationParams = field(default_factory=ActuationParams)
    settings: SimulationSettings = field(default_factory=SimulationSettings)
    drop: DropSpec = field(default_factory=DropSpec)
    strides: StrideSpec | None = None
    disturbance: HipDisturbance = field(default_factory=HipDisturbance)

    def __post_init__(self) -> None:
        check.choice("Scenario", "kind", self.kind, KINDS)
        for name, cls in _COMPONENTS:
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"Scenario.{name} must be a {cls.__name__}, got {type(getattr(self, name)).__name__}")
        if self.strides is not None and not isinstance(self.strides, StrideSpec):
            raise ValueError(f"Scenario.strides must be a StrideSpec, got {type(self.strides).__name__}")
        if self.kind == "strides" and self.strides is None:
            raise ValueError("Scenario.strides is required when kind = 'strides'")

    def leg_model(self) -> Leg:
        """The :class:`Leg` of this scenario's parameters."""
        return Leg(
            leg=self.leg,
            passive=self.passive,
            ground=self.ground,
            surface=self.surface,
            actuation=self.actuation,
            settings=self.settings,
        )


def load_scenario(path: str | Path, base: Leg | None = None) -> Scenario:
    """Read a :class:`Scenario` from ``.toml``/``.json``; ``ValueError`` with a one-line reason naming the file.

    ``base`` (e.g. a profile's leg) gives the model components the file does not set (default: sebic's defaults).
    """
    path = Path(path)
    data = read_table(path)  # its errors already name the file
    if base is not None:
        for name in ("leg", "passive", "ground", "surface", "actuation", "settings"):
            data.setdefault(name, to_dict(getattr(base, name)))
    try:
        for name, _ in (*_COMPONENTS, ("strides", StrideSpec)):
            value = data.get(name, {})
            if not isinstance(value, dict) and not (name == "strides" and value is None):
                raise ValueError(f"Scenario.{name}: expected a table, got {value!r}")
        return from_dict(Scenario, data)
    except (ValueError, TypeError) as exc:
        reason = " ".join(str(exc).split())  # one line
        # "X.__init__() missing 1 required positional argument: 'y'" -> "X: missing required field(s) 'y'"
        reason = re.sub(
            r"^(\w+)\.__init__\(\) missing \d+ required (?:positional|keyword-only) arguments?: ",
            r"\1: missing required field(s) ",
            reason,
        )
        raise ValueError(f"{path}: {reason}") from None


@dataclass(frozen=True)
class ScenarioResult:
    """A simulated scenario.

    ``trajectory`` is the whole run in absolute time (s) and world coordinates (a stride's foot
    starts where the previous stride's foot touched down). For strides: ``strides`` holds every
    simulated stride (the last one partial when ``status`` is not ``ok``), ``t0`` (n,) their start
    times, ``offsets`` (n,) the world foot x at their start (m) and ``end_index`` (n,) the index in
    ``trajectory`` of each stride's last sample (its touchdown when ok). For a drop, ``rollout``
    holds the raw rollout and the stride arrays are empty.
    """

    scenario: Scenario
    status: Status
    trajectory: Trajectory
    strides: list[StrideResult] = field(default_factory=list)
    t0: np.ndarray = field(default_factory=lambda: np.zeros(0))
    offsets: np.ndarray = field(default_factory=lambda: np.zeros(0))
    end_index: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    rollout: Rollout | None = None

    @property
    def ok(self) -> bool:
        """A drop that ran its full duration, or every requested stride reached its touchdown."""
        if self.scenario.kind == "drop":
            return self.status == Status.FINISHED
        return self.status == Status.OK and len(self.strides) == self.scenario.strides.count

    @property
    def ok_strides(self) -> list[StrideResult]:
        return [s for s in self.strides if s.ok]

    @property
    def mean_speed(self) -> float:
        """Distance over time (m/s) of the completed strides (NaN if none)."""
        done = self.ok_strides
        time = sum(s.stride_time for s in done)
        return sum(s.stride_length for s in done) / time if time > 0 else float("nan")


def _shift(traj: Trajectory, dx: float, first: int = 0) -> Trajectory:
    """``traj[first:]`` with the hip and foot moved forward by ``dx`` (m)."""
    x = traj.x[first:].copy()
    x[:, 2] += dx
    foot = traj.foot[first:].copy()
    foot[:, 0] += dx
    return Trajectory(
        t=traj.t[first:],
        x=x,
        ground=traj.ground[first:],
        actuation=traj.actuation[first:],
        f_v=traj.f_v[first:],
        disturbance=traj.disturbance[first:],
        contact=traj.contact[first:],
        stick=traj.stick[first:],
        foot=foot,
    )


def _concatenate(parts: list[Trajectory]) -> Trajectory:
    names = ("t", "x", "ground", "actuation", "f_v", "disturbance", "contact", "stick", "foot")
    return Trajectory(**{n: np.concatenate([getattr(p, n) for p in parts]) for n in names})


def run_scenario(scenario: Scenario, progress: bool = False) -> ScenarioResult:
    """Simulate ``scenario``; ``progress`` shows a tqdm bar over the strides (on stderr)."""
    leg = scenario.leg_model()
    if scenario.kind == "drop":
        spec = scenario.drop
        roll = leg.rollout(spec.initial_state(leg), spec.duration, theta=spec.theta, disturbance=scenario.disturbance)
        return ScenarioResult(scenario=scenario, status=roll.status, trajectory=roll.trajectory, rollout=roll)

    spec = scenario.strides
    theta = np.asarray(spec.theta)
    state = np.asarray(spec.impact_state)
    t0, offset = 0.0, 0.0
    results: list[StrideResult] = []
    starts, offsets, ends, parts = [], [], [], []
    n_samples = 0
    bar = None
    if progress:
        bar = tqdm(total=spec.count, desc="strides", unit="stride", leave=False)
    try:
        for k in range(spec.count):
            res = leg.stride(state, theta, disturbance=scenario.disturbance, t0=t0, trajectory=True)
            # A stride's first sample repeats the previous stride's touchdown: keep the touchdown.
            part = _shift(res.trajectory, offset, first=1 if k else 0)
            parts.append(part)
            n_samples += len(part.t)
            results.append(res)
            starts.append(t0)
            offsets.append(offset)
            ends.append(n_samples - 1)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(status=res.status.label)
            if not res.ok:
                break
            state = res.impact_state
            t0 += res.stride_time
            offset += res.stride_length
    finally:
        if bar is not None:
            bar.close()
    status = next((r.status for r in results if not r.ok), Status.OK)
    return ScenarioResult(
        scenario=scenario,
        status=status,
        trajectory=_concatenate(parts),
        strides=results,
        t0=np.array(starts),
        offsets=np.array(offsets),
        end_index=np.array(ends, dtype=int),
    )


def stride_metrics(result: ScenarioResult) -> dict[str, np.ndarray]:
    """Per-stride arrays: the scalars of ``STRIDE_METRICS`` (n,), ``status`` (n,) codes, ``start_impact``
    and ``end_impact`` (n, 6) (the impact states the stride started from and reached), ``end_index`` (n,)."""
    s = result.strides
    out: dict[str, np.ndarray] = {}
    for name, _ in STRIDE_METRICS:
        if name == "t0":
            out[name] = np.asarray(result.t0, dtype=float)
        elif name == "offset":
            out[name] = np.asarray(result.offsets, dtype=float)
        else:
            out[name] = np.array([getattr(r, name) for r in s], dtype=float)
    out["status"] = np.array([int(r.status) for r in s], dtype=int)
    start = [np.asarray(result.scenario.strides.impact_state)] if s else []
    start += [r.impact_state for r in s[:-1]]
    out["start_impact"] = np.array(start, dtype=float).reshape(len(s), 6)
    out["end_impact"] = np.array([r.impact_state for r in s], dtype=float).reshape(len(s), 6)
    out["end_index"] = np.asarray(result.end_index, dtype=int)
    return out


def save_data(result: ScenarioResult, out_dir: str | Path, fmt: str = "npz") -> list[Path]:
    """Write the trajectory and per-stride metrics into ``out_dir`` (created); returns the paths written.

    ``"npz"``: ``trajectory.npz`` with arrays ``t`` (n,), ``x`` (n, 8), ``ground`` (n, 2),
    ``actuation`` (n, 2), ``f_v``, ``disturbance``, ``contact``, ``stick`` (n,), ``foot`` (n, 2), the
    per-stride arrays of :func:`stride_metrics` prefixed ``stride_``, and ``kind``, ``status``
    (label) and ``scenario`` (JSON) strings. ``"csv"``: ``trajectory.csv`` (one row per sample,
    header ``name [unit]``) and, for strides, ``strides.csv`` (one row per stride).
    """
    check.choice("save_data", "fmt", fmt, FORMATS)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tr = result.trajectory
    metrics = stride_metrics(result)
    if fmt == "npz":
        path = out / "trajectory.npz"
        arrays = {
            "t": tr.t,
            "x": tr.x,
            "ground": tr.ground,
            "actuation": tr.actuation,
            "f_v": tr.f_v,
            "disturbance": tr.disturbance,
            "contact": tr.contact,
            "stick": tr.stick,
            "foot": tr.foot,
            **{f"stride_{k}": v for k, v in metrics.items()},
            "kind": np.array(result.scenario.kind),
            "status": np.array(result.status.label),
            "scenario": np.array(json.dumps(to_dict(result.scenario))),
        }
        np.savez(path, **arrays)
        return [path]

    path = out / "trajectory.csv"
    table = np.column_stack(
        [
            tr.t,
            tr.x,
            tr.ground,
            tr.actuation,
            tr.f_v,
            tr.disturbance,
            tr.contact.astype(float),
            tr.stick.astype(float),
            tr.foot,
        ]
    )
    header = ",".join(f"{n} [{u}]" for n, u in TRAJECTORY_COLUMNS)
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.12g")
    paths = [path]
    if result.strides:
        spath = out / "strides.csv"
        with spath.open("w", newline="") as fh:
            writer = csv.writer(fh)
            end_names = [f"end_{n} [{u}]" for n, u in zip(IMPACT_NAMES, IMPACT_UNITS, strict=True)]
            writer.writerow(["stride [1]", "status [-]", *(f"{n} [{u}]" for n, u in STRIDE_METRICS), *end_names])
            for i, r in enumerate(result.strides):
                values = [f"{metrics[n][i]:.12g}" for n, _ in STRIDE_METRICS]
                writer.writerow([i + 1, r.status.label, *values, *(f"{v:.12g}" for v in metrics["end_impact"][i])])
        paths.append(spath)
    return paths
