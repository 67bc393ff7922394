"""Result types of the robustness studies and their files: Table 3 rows, the pulse sweep, the
constant-push limits, :class:`RobustnessResults` (JSON), CSV tables and a terminal summary."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sebic.analysis.robustness.metrics import CaseResult
from sebic.analysis.robustness.protocol import (
    PAPER_PUSHES,
    PAPER_TABLE3,
    PulseGrid,
    Push,
    RobustnessProtocol,
    nan_to_none,
    none_to_nan,
)
from sebic.model import validation as check


@dataclass(frozen=True)
class Table3Row:
    """One row of the paper's Table 3 layout: the push (``disturbance`` in the paper's words, ``kind``
    vanishing or non-vanishing, ``direction`` "+x"/"-x"), the ``controller``, the % changes
    ``R_t``, ``R_v``, ``R_e``, ``recovery`` strides (None: not recovered, or not applicable),
    ``settled`` strides and ``cycle_period`` (None: not settled, or not applicable), ``final_deviation``
    (:class:`CaseResult`), ``survived`` and ``outcome`` (:attr:`CaseResult.fail_status`), and the paper's values
    (``paper_*``; the paper reports one direction, unstated)."""

    key: str
    disturbance: str
    kind: str
    direction: str
    controller: str
    R_t: float
    R_v: float
    R_e: float
    recovery: int | None
    settled: int | None
    cycle_period: int | None
    final_deviation: float
    survived: bool
    outcome: str
    paper_R_t: float
    paper_R_v: float
    paper_R_e: float
    paper_recovery: int | None

    def to_dict(self) -> dict[str, Any]:
        return {k: nan_to_none(v) if isinstance(v, float) else v for k, v in self.__dict__.items()}


def table3_rows(cases: Iterable[CaseResult], body_weight: float) -> list[Table3Row]:
    """Table 3 rows of the paper's cases among ``cases`` (others are skipped), in the given order."""
    bw = check.positive("table3_rows", "body_weight", body_weight)
    rows = []
    for c in cases:
        paper = PAPER_TABLE3.get(c.push.key)
        if paper is None:
            continue
        label = (
            paper["label"]
            if abs(abs(c.push.amplitude) - bw * PAPER_PUSHES[c.push.key][0]) < 1e-9 * bw
            else Push(abs(c.push.amplitude), c.push.width).describe(bw)
        )
        rows.append(
            Table3Row(
                key=c.push.key,
                disturbance=label,
                kind=paper["kind"],
                direction="+x" if c.push.amplitude >= 0 else "-x",
                controller=c.controller,
                R_t=c.change["R_t"],
                R_v=c.change["R_v"],
                R_e=c.change["R_e"],
                recovery=c.recovery,
                settled=c.settled,
                cycle_period=c.cycle_period,
                final_deviation=c.final_deviation,
                survived=c.survived,
                outcome=c.fail_status,
                paper_R_t=paper["R_t"],
                paper_R_v=paper["R_v"],
                paper_R_e=paper["R_e"],
                paper_recovery=paper["recovery"],
            )
        )
    return rows


@dataclass(frozen=True)
class PulseSweep:
    """A :class:`PulseGrid` run on some controllers: ``cases`` controller-major, then amplitude, width,
    phase (the grid's order; no series kept); ``wall_time`` (s)."""

    grid: PulseGrid
    protocol: RobustnessProtocol
    body_weight: float
    controllers: tuple[str, ...]
    cases: tuple[CaseResult, ...]
    wall_time: float = float("nan")

    def __post_init__(self) -> None:
        if len(self.cases) != len(self.controllers) * len(self.grid):
            raise ValueError(
                f"PulseSweep: {len(self.cases)} cases for {len(self.controllers)} controllers x "
                f"{len(self.grid)} grid points"
            )

    def cube(self, controller: str) -> list[list[list[CaseResult]]]:
        """The controller's cases as ``[amplitude][width][phase]``."""
        if controller not in self.controllers:
            raise ValueError(f"unknown controller {controller!r}; this sweep has {list(self.controllers)}")
        na, nw, nph = self.grid.shape
        first = self.controllers.index(controller) * len(self.grid)
        flat = self.cases[first : first + len(self.grid)]
        return [[list(flat[(a * nw + w) * nph : (a * nw + w + 1) * nph]) for w in range(nw)] for a in range(na)]

    def survival_map(self, controller: str) -> np.ndarray:
        """(n_amplitudes, n_widths): the fraction of onsets survived."""
        return np.array([[np.mean([c.survived for c in cell]) for cell in row] for row in self.cube(controller)])

    def recovery_map(self, controller: str) -> np.ndarray:
        """(n_amplitudes, n_widths): the most strides to recover over the onsets; NaN where any onset
        fell or did not recover within the run."""

        def worst(cell: list[CaseResult]) -> float:
            rec = [c.recovery for c in cell]
            return float("nan") if any(r is None for r in rec) else float(max(rec))

        return np.array([[worst(cell) for cell in row] for row in self.cube(controller)])

    def settled_elsewhere(self, controller: str) -> int:
        """How many of the controller's pulses it survived and settled after (:attr:`CaseResult.settled`)
        without recovering, ending farther than ``recovery_tol`` from its undisturbed gait
        (:attr:`CaseResult.final_deviation`): on another gait, not just slow to come back."""
        tol = self.protocol.recovery_tol
        return sum(
            c.survived and c.settled is not None and c.recovery is None and c.final_deviation > tol
            for row in self.cube(controller)
            for cell in row
            for c in cell
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "grid": self.grid.to_dict(),
            "protocol": self.protocol.to_dict(),
            "body_weight": self.body_weight,
            "controllers": list(self.controllers),
            "wall_time": nan_to_none(self.wall_time),
            "cases": [c.to_dict(series=False) for c in self.cases],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PulseSweep:
        return cls(
            PulseGrid.from_dict(data["grid"]),
            RobustnessProtocol.from_dict(data["protocol"]),
            float(data["body_weight"]),
            tuple(data["controllers"]),
            tuple(CaseResult.from_dict(c) for c in data["cases"]),
            none_to_nan(data["wall_time"]),
        )


@dataclass(frozen=True)
class PushLimit:
    """The largest constant push ``controller`` survives pushing ``direction`` (+1 forward, -1 backward):
    it survives ``survived_at`` and fails at ``failed_at`` (fractions of BW, magnitudes; ``failed_at``
    None: it survived the search's ``upper`` limit), found to ``tol`` in ``evaluations`` runs."""

    controller: str
    direction: int
    survived_at: float
    failed_at: float | None
    tol: float
    upper: float
    evaluations: int

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PushLimit:
        return cls(**data)


# ---- everything, for the report and the command line --------------------------------------------


@dataclass(frozen=True)
class RobustnessResults:
    """The robustness study: the paper's ``cases`` (series kept; :meth:`table3_rows`), the pulse
    ``sweep`` (or None), the constant-push ``limits``, the ``protocol``, ``body_weight`` (N), whether
    it was the ``quick`` variant, ``timings`` (s), the ``profile`` of the gait it was run on (None:
    older results) and the ``gait`` file's name when that gait was not the profile's baseline (for
    example a co-designed leg's, ``sebic robustness --gait``)."""

    protocol: RobustnessProtocol
    body_weight: float
    controllers: tuple[str, ...]
    cases: tuple[CaseResult, ...]
    sweep: PulseSweep | None
    limits: tuple[PushLimit, ...]
    quick: bool = False
    timings: dict[str, float] = field(default_factory=dict)
    profile: str | None = None
    gait: str | None = None

    def table3_rows(self) -> list[Table3Row]:
        order = {k: i for i, k in enumerate(PAPER_PUSHES)}
        cases = sorted(self.cases, key=lambda c: (c.push.amplitude < 0, order.get(c.push.key, len(order))))
        return table3_rows(cases, self.body_weight)

    def case(self, controller: str, key: str, direction: int = 1) -> CaseResult:
        """The paper case ``key`` (:data:`PAPER_PUSHES`) on ``controller`` pushing ``direction``."""
        for c in self.cases:
            if c.controller == controller and c.push.key == key and (c.push.amplitude >= 0) == (direction > 0):
                return c
        raise ValueError(f"no case {key!r} for controller {controller!r}, direction {direction:+d}")

    def to_dict(self) -> dict[str, Any]:
        return {
            "protocol": self.protocol.to_dict(),
            "body_weight": self.body_weight,
            "controllers": list(self.controllers),
            "quick": self.quick,
            "timings": dict(self.timings),
            "profile": self.profile,
            "gait": self.gait,
            "table3": [r.to_dict() for r in self.table3_rows()],
            "paper_table3": PAPER_TABLE3,
            "cases": [c.to_dict() for c in self.cases],
            "sweep": None if self.sweep is None else self.sweep.to_dict(),
            "limits": [lim.to_dict() for lim in self.limits],
        }

    def save(self, path: str | Path) -> Path:
        """Write the results as JSON (NaN as null)."""
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(), indent=1) + "\n")
        return path

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RobustnessResults:
        return cls(
            protocol=RobustnessProtocol.from_dict(data["protocol"]),
            body_weight=float(data["body_weight"]),
            controllers=tuple(data["controllers"]),
            cases=tuple(CaseResult.from_dict(c) for c in data["cases"]),
            sweep=None if data["sweep"] is None else PulseSweep.from_dict(data["sweep"]),
            limits=tuple(PushLimit.from_dict(lim) for lim in data["limits"]),
            quick=bool(data["quick"]),
            timings={k: float(v) for k, v in data["timings"].items()},
            profile=data.get("profile"),
            gait=data.get("gait"),
        )

    @classmethod
    def load(cls, path: str | Path) -> RobustnessResults:
        """Results written by :meth:`save`."""
        return cls.from_dict(json.loads(Path(path).read_text()))


# ---- files --------------------------------------------------------------------------------------


def _fmt(value: object) -> object:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.6g}"
    return value


def write_csv(results: RobustnessResults, out_dir: str | Path) -> list[Path]:
    """``table3.csv`` (the Table 3 rows beside the paper's), ``pulse_sweep.csv`` (one line per case) and
    ``push_limits.csv`` into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    rows = [r.to_dict() for r in results.table3_rows()]
    cols = list(Table3Row.__dataclass_fields__)
    paths.append(_write(out / "table3.csv", cols, [[r[c] for c in cols] for r in rows]))
    if results.sweep is not None:
        bw = results.body_weight
        cols = [
            "controller",
            "amplitude_bw",
            "width",
            "onset",
            "survived",
            "failed_at",
            "fail_status",
            "recovery",
            "settled",
            "cycle_period",
            "final_deviation",
            "dR_t",
            "dR_v",
            "dR_e",
            "peak_deviation",
            "mean_velocity",
        ]
        lines = [
            [
                c.controller,
                c.push.amplitude / bw,
                c.push.width,
                c.push.onset,
                c.survived,
                c.failed_at,
                c.fail_status,
                c.recovery,
                c.settled,
                c.cycle_period,
                c.final_deviation,
                c.change["R_t"],
                c.change["R_v"],
                c.change["R_e"],
                c.peak_deviation,
                c.mean_velocity,
            ]
            for c in results.sweep.cases
        ]
        paths.append(_write(out / "pulse_sweep.csv", cols, lines))
    cols = list(PushLimit.__dataclass_fields__)
    paths.append(_write(out / "push_limits.csv", cols, [[getattr(lim, c) for c in cols] for lim in results.limits]))
    return paths


def _write(path: Path, columns: list[str], lines: list[list[object]]) -> Path:
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        for line in lines:
            writer.writerow([_fmt(v) for v in line])
    return path


def summary_lines(results: RobustnessResults) -> list[str]:
    """A few lines for the terminal: Table 3 beside the paper, the sweep's survival, the push limits."""

    def rec(v: int | None) -> str:
        return "-" if v is None else str(v)

    def settled(r: Table3Row) -> str:
        if r.settled is None:
            return ""
        return f", settled {r.settled} (period {r.cycle_period}), final deviation {r.final_deviation:.2g}"

    lines = [
        f"robustness ({'quick' if results.quick else 'default'} protocol: {results.protocol.n_strides} strides, "
        f"push at the touchdown of stride {results.protocol.warmup}); total "
        f"{results.timings.get('total', float('nan')):.1f} s"
    ]
    for r in results.table3_rows():
        lines.append(
            f"  {r.direction} {r.disturbance:<24} {r.controller:<10} R_t {r.R_t:+7.1f} % (paper "
            f"{r.paper_R_t:+.0f}), R_v {r.R_v:+7.1f} % ({r.paper_R_v:+.0f}), R_e {r.R_e:+7.1f} % "
            f"({r.paper_R_e:+.0f}), recovery {rec(r.recovery)} ({rec(r.paper_recovery)}){settled(r)}, "
            f"{'survived' if r.survived else 'FAILED: ' + r.outcome}"
        )
    if results.sweep is not None:
        for name in results.sweep.controllers:
            surv = results.sweep.survival_map(name)
            elsewhere = results.sweep.settled_elsewhere(name)
            lines.append(
                f"  pulse sweep, {name}: {100 * float(np.mean(surv)):.0f} % of {len(results.sweep.grid)} "
                "pulses survived" + (f", {elsewhere} settled on another gait without recovering" if elsewhere else "")
            )
    for lim in results.limits:
        more = "+" if lim.failed_at is None else ""
        lines.append(
            f"  constant push {'+x' if lim.direction > 0 else '-x'}, {lim.controller}: survives "
            f"{100 * lim.survived_at:.1f}{more} % BW"
        )
    return lines


def save_results(results: RobustnessResults, out_dir: str | Path) -> list[Path]:
    """Write ``robustness.json`` and the CSV tables (:func:`write_csv`) into ``out_dir``; the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [results.save(out / "robustness.json"), *write_csv(results, out)]
