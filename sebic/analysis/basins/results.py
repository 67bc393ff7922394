"""Result types of a basin study: per controller the fate of every sample and the radius along each
ray (:class:`ControllerBasin`, :class:`RayRadius`), all of it with its settings (:class:`BasinResults`,
JSON), and a terminal summary."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sebic.analysis.basins.runs import RETURNED
from sebic.analysis.basins.sampling import RAYS, BasinSampling, RaySearch, ReturnCriterion, ray_label
from sebic.analysis.robustness.protocol import nan_to_none, none_to_nan
from sebic.model import validation as check
from sebic.profiles import Profile

#: Version of the JSON layout written by :meth:`BasinResults.save`.
FORMAT = 1


@dataclass(frozen=True)
class RayRadius:
    """The largest radius (STATE_SCALE units) along ray ``label`` (``"+v_x"``: ``s*`` plus ``r``
    STATE_SCALE in ``v_x``) from which the controller returned: ``returned``; ``failed`` the
    smallest radius tried that did not (None: even :attr:`RaySearch.upper` returned, so ``returned``
    is a lower bound) and ``failure`` what happened there (an outcome, or ``"inadmissible"``)."""

    label: str
    returned: float
    failed: float | None
    failure: str

    def __post_init__(self) -> None:
        if self.label not in {ray_label(a, s) for a, s in RAYS}:
            raise ValueError(f"RayRadius.label must name a ray such as '+v_x', got {self.label!r}")
        object.__setattr__(self, "returned", check.non_negative("RayRadius", "returned", self.returned))
        if self.failed is not None:
            object.__setattr__(self, "failed", check.positive("RayRadius", "failed", self.failed))

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, "returned": self.returned, "failed": self.failed, "failure": self.failure}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RayRadius:
        return cls(data["label"], float(data["returned"]), data["failed"], str(data["failure"]))


@dataclass(frozen=True)
class ControllerBasin:
    """One controller's basin: ``name``; ``reference_offset`` the distance (STATE_SCALE units) from
    ``s*`` to its undisturbed gait (0 for the open loop and the LQR, which walk ``s*`` itself);
    per sample (the sampling's order) ``outcomes`` (``"returned"``, ``"away"``: all strides ok but
    not back within the horizon, or the failing stride's status) and ``return_strides`` (the stride
    that starts the run of close touchdowns, None if not returned); ``rays`` in :data:`RAYS` order;
    ``strides`` simulated in all."""

    name: str
    reference_offset: float
    outcomes: tuple[str, ...]
    return_strides: tuple[int | None, ...]
    rays: tuple[RayRadius, ...]
    strides: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "outcomes", tuple(str(o) for o in self.outcomes))
        object.__setattr__(self, "return_strides", tuple(None if w is None else int(w) for w in self.return_strides))
        object.__setattr__(self, "rays", tuple(self.rays))
        if len(self.outcomes) != len(self.return_strides):
            raise ValueError("ControllerBasin: outcomes and return_strides differ in length")
        if any((o == RETURNED) != (w is not None) for o, w in zip(self.outcomes, self.return_strides, strict=True)):
            raise ValueError("ControllerBasin: a return stride is given exactly for the returned samples")
        if len(self.rays) != len(RAYS):
            raise ValueError(f"ControllerBasin.rays must hold the {len(RAYS)} rays, got {len(self.rays)}")

    @property
    def returned(self) -> np.ndarray:
        """(samples,) bool."""
        return np.array([o == RETURNED for o in self.outcomes], dtype=bool)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "reference_offset": self.reference_offset,
            "strides": self.strides,
            "outcomes": list(self.outcomes),
            "return_strides": list(self.return_strides),
            "rays": [r.to_dict() for r in self.rays],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ControllerBasin:
        return cls(
            name=str(data["name"]),
            reference_offset=float(data["reference_offset"]),
            outcomes=tuple(data["outcomes"]),
            return_strides=tuple(data["return_strides"]),
            rays=tuple(RayRadius.from_dict(r) for r in data["rays"]),
            strides=int(data.get("strides", 0)),
        )


@dataclass(frozen=True)
class BasinResults:
    """A basin study (``docs/basins.md``): the ``profile`` of the gait, its fixed point ``s_star``
    (6,), the ``sampling``, the return ``criterion``, the ray ``search``, ``drawn`` draws per shell
    (admissible share: ``counts / drawn``), one :class:`ControllerBasin` per controller in order,
    ``wall_time`` (s; not part of equality: two runs of one seed compare equal) and the ``gait``
    file's name when the gait was not the profile's baseline (``sebic basins --gait``; None: the baseline)."""

    profile: str
    s_star: tuple[float, ...]
    sampling: BasinSampling
    criterion: ReturnCriterion
    search: RaySearch
    drawn: tuple[int, ...]
    controllers: tuple[ControllerBasin, ...]
    wall_time: float = field(default=math.nan, compare=False)
    gait: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "s_star", tuple(float(x) for x in check.vector("BasinResults.s_star", self.s_star, 6)))
        object.__setattr__(self, "drawn", tuple(int(d) for d in self.drawn))
        object.__setattr__(self, "controllers", tuple(self.controllers))
        if len(self.drawn) != len(self.sampling.radii):
            raise ValueError("BasinResults.drawn needs one count per radius")
        names = [c.name for c in self.controllers]
        if not names or len(set(names)) != len(names):
            raise ValueError(f"BasinResults.controllers must be a non-empty list of unique names, got {names}")
        for c in self.controllers:
            if len(c.outcomes) != self.sampling.samples:
                raise ValueError(f"BasinResults: {c.name!r} has {len(c.outcomes)} outcomes for {self.sampling.samples}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.controllers)

    def controller(self, name: str) -> ControllerBasin:
        for c in self.controllers:
            if c.name == name:
                return c
        raise ValueError(f"no controller {name!r} in these results; controllers: {list(self.names)}")

    def share(self, name: str) -> float:
        """Share of all samples from which controller ``name`` returned."""
        return float(np.mean(self.controller(name).returned))

    def shares_by_radius(self, name: str) -> np.ndarray:
        """Share returned per shell of ``sampling.radii``, (len(radii),)."""
        ret, idx = self.controller(name).returned, self.sampling.radius_index
        return np.array([float(np.mean(ret[idx == k])) for k in range(len(self.sampling.radii))])

    @property
    def admissible_share(self) -> np.ndarray:
        """Share of the draws per shell that were admissible touchdowns, (len(radii),)."""
        return np.array(self.sampling.counts, dtype=float) / np.array(self.drawn, dtype=float)

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "profile": self.profile,
            "gait": self.gait,
            "s_star": list(self.s_star),
            "sampling": self.sampling.to_dict(),
            "criterion": self.criterion.to_dict(),
            "search": self.search.to_dict(),
            "drawn": list(self.drawn),
            "wall_time": nan_to_none(self.wall_time),
            "summary": {
                c.name: {
                    "share": self.share(c.name),
                    "by_radius": self.shares_by_radius(c.name).tolist(),
                    "rays": {r.label: r.returned for r in c.rays},
                }
                for c in self.controllers
            },
            "controllers": [c.to_dict() for c in self.controllers],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> BasinResults:
        if data.get("format") != FORMAT:
            raise ValueError(f"basin results of format {data.get('format')!r}; this sebic reads format {FORMAT}")
        return cls(
            profile=str(data["profile"]),
            s_star=tuple(data["s_star"]),
            sampling=BasinSampling.from_dict(data["sampling"]),
            criterion=ReturnCriterion.from_dict(data["criterion"]),
            search=RaySearch.from_dict(data["search"]),
            drawn=tuple(data["drawn"]),
            controllers=tuple(ControllerBasin.from_dict(c) for c in data["controllers"]),
            wall_time=none_to_nan(data.get("wall_time")),
            gait=data.get("gait"),
        )

    def save(self, path: str | Path) -> Path:
        """Write the results as JSON; returns ``path``."""
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(), indent=1) + "\n")
        return path

    @classmethod
    def load(cls, path: str | Path, profile: Profile | None = None) -> BasinResults:
        """Results written by :meth:`save`; with ``profile``, refused (``ValueError``) unless they
        belong to it (:meth:`Profile.check`)."""
        path = Path(path)
        results = cls.from_dict(json.loads(path.read_text()))
        if profile is not None:
            profile.check(results.profile, str(path))
        return results


def summary_lines(results: BasinResults) -> list[str]:
    """A few lines for the terminal: share returned overall and per radius, radii along the rays."""
    radii = results.sampling.radii
    lines = [
        f"basins ({results.profile} profile): {results.sampling.samples} samples on radii "
        f"{', '.join(f'{r:g}' for r in radii)} (STATE_SCALE units), seed {results.sampling.seed}; return within "
        f"{results.criterion.horizon} strides to {results.criterion.recovery_tol:g}; "
        f"{results.wall_time:.1f} s"
    ]
    for c in results.controllers:
        by_r = results.shares_by_radius(c.name)
        lines.append(
            f"  {c.name:<10} returned {100 * results.share(c.name):5.1f} %; by radius: "
            + ", ".join(f"{r:g}: {100 * v:.0f} %" for r, v in zip(radii, by_r, strict=True))
        )
        lines.append(
            "             rays: "
            + ", ".join(f"{r.label} {r.returned:.3g}{'+' if r.failed is None else ''}" for r in c.rays)
        )
    return lines


__all__ = ["BasinResults", "ControllerBasin", "RayRadius", "summary_lines"]
