"""Profiles: named, complete configurations of the leg that every result belongs to.

A profile fixes the model (:class:`~sebic.model.Leg`: body, passive elements, ground, hip surface,
actuation model and action bounds, simulation settings), the gait it is meant to walk
(:class:`GaitSpec`: speed and the gait constraints) and the shipped artefacts made for it (its
baseline gait and policy, package resources of ``sebic/data``). Two ship with sebic:

==============  ==============================================================================
``paper``       the paper's literal actuation: the pulses are an external force at the contact
                point (its ``B^T F_ag``), with sebic's default, wide action bounds
``realisable``  the same foot force made by joint torques (a leg pushing against the ground),
                hardware bounds (|A| <= 1.5 kN, pulses at least 10 ms wide) and the paper's
                kind of gait (stance 30-60 % of the stride, friction demand at most 0.8)
==============  ==============================================================================

>>> from sebic import profiles
>>> p = profiles.load("realisable")
>>> p.leg.actuation.model, p.gait.stance_fraction
('joint_torque', (0.3, 0.6))

A profile file (``.toml`` or ``.json``) has the fields of :class:`Profile`; ``leg`` holds the
:class:`~sebic.model.Leg` components to change from their defaults (see
``sebic/data/profiles/*.toml``). Artefacts (gaits, policies, training logs, robustness results,
the report) record the name of the profile they were made with; :meth:`Profile.check` refuses one
of another profile.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from sebic.model import Leg
from sebic.model import validation as check
from sebic.model.serialisation import from_dict, read_table
from sebic.optim import BaselineOptions, Gait
from sebic.optim.gait_search import GaitConstraints

#: The profile commands use when none is given.
DEFAULT_PROFILE = "paper"
_RESOURCES = ("data", "profiles")
#: The shipped policies a profile may name: registry-style name -> :class:`Profile` field.
SHIPPED_POLICIES: dict[str, str] = {"rl": "policy", "rl-push": "push_policy", "rl-speed": "speed_policy"}
#: The ``sebic train`` options that make each kind of shipped policy.
_TRAIN_OPTIONS: dict[str, str] = {"rl": "", "rl-push": " --push", "rl-speed": " --vref-range 0.8,2.0"}


@dataclass(frozen=True)
class GaitSpec:
    """The gait a profile walks: speed ``v_ref`` (m/s), ``stance_fraction`` bounds (share of the
    stride), ``max_friction`` (friction demand ``|F_x| / F_y`` at most; ``inf``: no limit),
    ``min_stick_fraction`` (share of the contact time the foot must stick; 0 admits skating),
    ``max_peak_bw`` (peak vertical force in body weights; ``inf``: no limit), ``friction`` (which
    friction demand is limited: ``"contact"`` or ``"ground"``, see
    :class:`~sebic.optim.gait_search.GaitConstraints`), and the optimiser's
    cold start ``start_impact_state`` / ``start_theta`` (6 numbers each; empty: sebic's default).
    """

    v_ref: float = 1.5
    stance_fraction: tuple[float, float] = (0.0, 1.0)
    max_friction: float = math.inf
    min_stick_fraction: float = 0.0
    max_peak_bw: float = math.inf
    friction: str = "contact"
    start_impact_state: tuple[float, ...] = ()
    start_theta: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "v_ref", check.positive("GaitSpec", "v_ref", self.v_ref))
        check.real("GaitSpec", "max_peak_bw", self.max_peak_bw, low=0.0, high=math.inf, high_open=False)
        self.constraints()  # validates the rest
        if len(self.start_impact_state) != len(self.start_theta):
            raise ValueError("GaitSpec: give both start_impact_state and start_theta, or neither")
        if self.start_theta:
            object.__setattr__(
                self,
                "start_impact_state",
                tuple(check.vector("GaitSpec.start_impact_state", self.start_impact_state, 6)),
            )
            object.__setattr__(self, "start_theta", tuple(check.vector("GaitSpec.start_theta", self.start_theta, 6)))

    @property
    def limited(self) -> bool:
        """Whether any gait limit restricts anything."""
        c = self.constraints()
        return c.limits_shape or c.min_stick_fraction > 0 or math.isfinite(self.max_peak_bw)

    def start(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The optimiser's cold start ``(impact_state (6,), theta (6,))``, or ``None`` for sebic's default."""
        return (np.array(self.start_impact_state), np.array(self.start_theta)) if self.start_theta else None

    def options(self, **changes: object) -> BaselineOptions:
        """:class:`~sebic.optim.BaselineOptions` for this gait (``changes`` override fields)."""
        limits: dict[str, object] = {}
        if self.limited:
            limits = {
                "constraints": self.constraints(),
                "max_peak_bw": self.max_peak_bw if math.isfinite(self.max_peak_bw) else None,
            }
        return BaselineOptions(**{"v_ref": self.v_ref, **limits, **changes})

    def constraints(self) -> GaitConstraints:
        """These limits as the optimiser's :class:`~sebic.optim.gait_search.GaitConstraints`."""
        return GaitConstraints(
            stance_fraction=tuple(self.stance_fraction),
            max_friction=self.max_friction,
            min_stick_fraction=self.min_stick_fraction,
            friction=self.friction,
        )


@dataclass(frozen=True)
class Profile:
    """A named configuration: ``name``, ``description``, the model ``leg``, the ``gait`` it walks,
    and the package resources (file names in ``sebic/data``; empty: none shipped yet) of its
    ``baseline`` gait, its ``policy``, its ``push_policy`` (trained on with the push stage), its
    ``speed_policy`` (one policy for many speeds, ``v_ref`` in its observation) and its state
    ``encoder`` (the 6-3-6 autoencoder of :mod:`sebic.rl.encoder`, trained on states around one of
    its gaits), and its default ``training`` (a :class:`~sebic.rl.TrainingConfig` file,
    ``.toml``, that ``sebic train --profile NAME`` uses when given no ``--config``; empty: the library's
    defaults)."""

    name: str
    description: str = ""
    leg: Leg = field(default_factory=Leg)
    gait: GaitSpec = field(default_factory=GaitSpec)
    baseline: str = ""
    policy: str = ""
    push_policy: str = ""
    speed_policy: str = ""
    encoder: str = ""
    training: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip() or self.name != self.name.strip():
            raise ValueError(f"Profile.name must be a non-empty name without surrounding spaces, got {self.name!r}")
        for key in ("description", "baseline", "policy", "push_policy", "speed_policy", "encoder", "training"):
            if not isinstance(getattr(self, key), str):
                raise ValueError(f"Profile.{key} must be a string, got {getattr(self, key)!r}")
        if not isinstance(self.leg, Leg):
            raise ValueError(f"Profile.leg must be a Leg, got {type(self.leg).__name__}")
        if not isinstance(self.gait, GaitSpec):
            raise ValueError(f"Profile.gait must be a GaitSpec, got {type(self.gait).__name__}")

    def check(self, recorded: str | None, what: str) -> None:
        """Refuse an artefact (``what``, e.g. a file name) recorded with profile ``recorded``
        unless it is this one; ``None`` (an artefact older than profiles) counts as ``paper``."""
        recorded = DEFAULT_PROFILE if recorded is None else recorded
        if recorded != self.name:
            raise ValueError(f"{what} belongs to profile {recorded!r}, not to {self.name!r}")

    def policy_path(self, kind: str = "rl") -> Path:
        """The shipped policy file of this profile: ``kind`` ``"rl"`` the paper-faithful one (phases
        1-3), ``"rl-push"`` the one trained on with the push stage, ``"rl-speed"`` the speed-conditioned
        one (``FileNotFoundError`` if none is shipped, ``ValueError`` for another kind)."""
        if kind not in SHIPPED_POLICIES:
            raise ValueError(f"policy kind must be one of {', '.join(SHIPPED_POLICIES)}, got {kind!r}")
        name = getattr(self, SHIPPED_POLICIES[kind])
        if not name:
            raise FileNotFoundError(
                f"profile {self.name!r} ships no {kind} policy yet "
                f"(train one: sebic train --profile {self.name}{_TRAIN_OPTIONS[kind]})"
            )
        return Path(str(resources.files("sebic").joinpath("data", name)))

    def encoder_path(self) -> Path:
        """The shipped state encoder file of this profile (``FileNotFoundError`` if none is shipped)."""
        if not self.encoder:
            raise FileNotFoundError(
                f"profile {self.name!r} ships no state encoder (train one: sebic encoder --profile {self.name})"
            )
        return Path(str(resources.files("sebic").joinpath("data", self.encoder)))

    def training_path(self) -> Path | None:
        """The shipped file of this profile's default training config, or None (the library's defaults).
        A name that is not a ``.toml`` file shipped in ``sebic/data`` raises ``ValueError`` naming it."""
        if not self.training:
            return None
        path = Path(str(resources.files("sebic").joinpath("data", self.training)))
        if not self.training.endswith(".toml") or not path.is_file():
            raise ValueError(
                f"profile {self.name!r}: training {self.training!r} is not a .toml file shipped in sebic/data"
            )
        return path

    def baseline_gait(self) -> Gait:
        """The shipped baseline gait of this profile (``ValueError`` if none is shipped)."""
        if not self.baseline:
            raise ValueError(f"profile {self.name!r} ships no baseline gait yet")
        gait = Gait.load(resources.files("sebic").joinpath("data", self.baseline))
        self.check(gait.profile, f"sebic/data/{self.baseline}")
        return gait if gait.profile is not None else dataclasses.replace(gait, profile=self.name)


def available() -> tuple[str, ...]:
    """Names of the profiles shipped with sebic."""
    folder = resources.files("sebic").joinpath(*_RESOURCES)
    return tuple(sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml")))


def load(spec: str | Path | Profile = DEFAULT_PROFILE) -> Profile:
    """A profile by name (:func:`available`) or from a ``.toml``/``.json`` file.

    An unknown name, an unreadable file or a file with a wrong field raises ``ValueError`` naming it.
    """
    if isinstance(spec, Profile):
        return spec
    text = str(spec)
    if isinstance(spec, str) and not text.endswith((".toml", ".json")):
        names = available()
        if text not in names:
            raise ValueError(f"unknown profile {text!r}; shipped: {', '.join(names)} (or give a .toml/.json file)")
        with resources.as_file(resources.files("sebic").joinpath(*_RESOURCES, f"{text}.toml")) as path:
            return _read(path)
    return _read(Path(spec))


def _read(path: Path) -> Profile:
    try:
        return from_dict(Profile, read_table(path))
    except (ValueError, TypeError) as exc:
        raise ValueError(f"profile {path}: {exc}") from None
