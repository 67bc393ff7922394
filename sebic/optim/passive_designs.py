"""Passive-element designs: the baseline gait's cost and stability over a grid of springs and dampers.

A :class:`DesignGrid` spans :class:`~sebic.model.PassiveParams` designs: a product of value axes
over the numeric fields (``k_hip``, ``k_knee``, ``b_hip``, ``b_knee``, ``rest_hip``, ``rest_knee``,
``cubic_hip``, ``cubic_knee``) around a ``base`` design, repeated for each spring family in
``springs`` (``"linear"`` and/or ``"stiffening"``; the stiffening family uses the cubic
coefficients ``cubic`` unless they are axes). :func:`evaluate_designs` runs
:func:`~sebic.optim.baseline.optimise_gait` (simulator method) on every design and returns a
:class:`DesignTable`: per design its parameters, ``ok`` and ``message``, the optimal ``E_t``
(N s/m), ``peak_grf_bw``, ``stance_fraction``, ``peak_friction`` (the friction coefficient the
gait needs, max ``|F_x| / F_y`` over stance), ``max_multiplier`` (max Floquet ``|lambda|``),
``stable`` (``max_multiplier < 1``), ``mean_velocity`` (m/s), ``stride_time`` (s) and the wall time.

Warm start. ``optimise_gait`` follows the fixed-point family from a guess gait; the gait of a
neighbouring design is a better guess than the default (a gait of the paper's design), and the
cold starts cost the most. Per spring family, the *root* is the design nearest the base on every
axis; every other design starts from the gait of its neighbour one step towards the root, along
the last axis on which it differs from the root. The designs are solved in stages: stage ``k``
holds the lines along axis ``k`` with the later axes at the root's values, one *chain* (one joblib
task) per line, running outwards from the line's head (first up, then down); the heads come from
the earlier stages. For two axes: stage 0 is the line through the root along axis 0, stage 1 the
lines along axis 1 (the last, fastest axis) started from stage 0's gaits. Only the roots start
from :data:`~sebic.optim.baseline.DEFAULT_GUESS`, as does a design whose parent failed; a design
whose warm start fails is tried once more from the default guess (``retry``): a failure means
"no gait found near this start", and that depends on the start. The plan (:meth:`DesignGrid.plan`)
is fixed by the grid alone, so a table depends neither on ``n_jobs`` nor on the backend (local
processes, or a Dask cluster through joblib's Dask backend).
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sebic.model import Leg, PassiveParams
from sebic.model import validation as check
from sebic.model.passive import SPRING_FAMILIES
from sebic.model.serialisation import from_dict, read_table, to_dict
from sebic.optim.baseline import DEFAULT_GUESS, BaselineOptions, optimise_gait
from sebic.parallel import Executor, check_jobs

#: PassiveParams fields a grid axis may span.
AXIS_FIELDS = ("k_hip", "k_knee", "b_hip", "b_knee", "rest_hip", "rest_knee", "cubic_hip", "cubic_knee")
#: The design's parameters in each row, in this order.
PARAM_COLUMNS = ("spring", *AXIS_FIELDS)
#: The gait's metrics in each row (NaN for a failed design), in this order.
METRIC_COLUMNS = (
    "E_t",
    "peak_grf_bw",
    "stance_fraction",
    "peak_friction",
    "max_multiplier",
    "mean_velocity",
    "stride_time",
)
#: All CSV columns, in order (the JSON rows add ``impact_state`` and ``theta`` of ok designs).
COLUMNS = (
    "index",
    "stage",
    "chain",
    "guess",
    *PARAM_COLUMNS,
    "ok",
    "stable",
    *METRIC_COLUMNS,
    "message",
    "stop",
    "seconds",
)
#: Row entries that depend on the machine (left out when comparing tables).
TIMING_COLUMNS = ("seconds",)


def _nearest(values: tuple[float, ...], target: float) -> int:
    """Index of the value nearest ``target`` (the first on ties)."""
    return min(range(len(values)), key=lambda j: (abs(values[j] - target), j))


@dataclass(frozen=True)
class DesignGrid:
    """A grid of passive-element designs.

    ``axes``: ``((field, (value, ...)), ...)``, each field one of :data:`AXIS_FIELDS` (at most
    once), each value tuple non-empty, finite and without repeats; the last axis is the fastest
    (chains run along it). ``base``: the design the axes vary (its ``spring``/``cubic_*`` fields
    are replaced per family). ``springs``: families to compare, in order. ``cubic``: the
    stiffening family's ``(cubic_hip, cubic_knee)`` (rad^-2) where those are not axes; cubic
    axes need ``springs == ("stiffening",)``. An empty ``axes`` is the base design alone.
    """

    axes: tuple[tuple[str, tuple[float, ...]], ...] = ()
    base: PassiveParams = PassiveParams()
    springs: tuple[str, ...] = ("linear",)
    cubic: tuple[float, float] = (4.0, 4.0)

    def __post_init__(self) -> None:
        if not isinstance(self.base, PassiveParams):
            raise ValueError(f"DesignGrid.base must be a PassiveParams, got {type(self.base).__name__}")
        if isinstance(self.springs, str) or not isinstance(self.springs, Sequence) or not self.springs:
            raise ValueError(
                f"DesignGrid.springs must be a non-empty list of {list(SPRING_FAMILIES)}, got {self.springs!r}"
            )
        springs = tuple(self.springs)
        for s in springs:
            check.choice("DesignGrid", "springs", s, SPRING_FAMILIES)
        if len(set(springs)) != len(springs):
            raise ValueError(f"DesignGrid.springs has repeats: {list(springs)}")
        if isinstance(self.cubic, str) or not isinstance(self.cubic, Sequence) or len(self.cubic) != 2:
            raise ValueError(f"DesignGrid.cubic must be two numbers (cubic_hip, cubic_knee), got {self.cubic!r}")
        cubic = tuple(check.non_negative("DesignGrid", "cubic", c) for c in self.cubic)
        if isinstance(self.axes, str) or not isinstance(self.axes, Sequence):
            raise ValueError(f"DesignGrid.axes must be a list of (field, values) pairs, got {self.axes!r}")
        axes = []
        for item in self.axes:
            if isinstance(item, str) or not isinstance(item, Sequence) or len(item) != 2:
                raise ValueError(f"DesignGrid.axes: each axis must be a (field, values) pair, got {item!r}")
            name, values = item
            if name not in AXIS_FIELDS:
                raise ValueError(f"DesignGrid.axes: unknown field {name!r}; axes can span {list(AXIS_FIELDS)}")
            if name in (a for a, _ in axes):
                raise ValueError(f"DesignGrid.axes: field {name!r} appears twice")
            where = f"axes[{name!r}]"
            if isinstance(values, str) or not isinstance(values, Sequence) or len(values) == 0:
                raise ValueError(f"DesignGrid.{where} must be a non-empty list of numbers, got {values!r}")
            vals = tuple(check.finite("DesignGrid", where, v) for v in values)
            if len(set(vals)) != len(vals):
                raise ValueError(f"DesignGrid.{where} has repeated values: {list(vals)}")
            if name in ("k_hip", "k_knee", "b_hip", "b_knee", "cubic_hip", "cubic_knee"):
                for v in vals:
                    check.non_negative("DesignGrid", where, v)
            axes.append((name, vals))
        names = [a for a, _ in axes]
        if any(n.startswith("cubic_") for n in names) and springs != ("stiffening",):
            raise ValueError(
                f"DesignGrid.axes: cubic_hip/cubic_knee axes need springs = ['stiffening'], "
                f"got springs = {list(springs)}"
            )
        object.__setattr__(self, "axes", tuple(axes))
        object.__setattr__(self, "springs", springs)
        object.__setattr__(self, "cubic", cubic)

    # ---- the designs ----------------------------------------------------------------------------

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        """``(len(springs), len(values of axis 0), ...)``."""
        return (len(self.springs), *(len(v) for _, v in self.axes))

    def __len__(self) -> int:
        return math.prod(self.shape)

    def design(self, spring: str, point: dict[str, float]) -> PassiveParams:
        """The design of family ``spring`` with the axis values ``point`` (others from ``base``)."""
        fields = dict(self.base.__dict__)
        if spring == "stiffening":
            fields.update(cubic_hip=self.cubic[0], cubic_knee=self.cubic[1])
        else:
            fields.update(cubic_hip=0.0, cubic_knee=0.0)
        fields.update(point, spring=spring)
        return PassiveParams(**fields)

    def designs(self) -> list[PassiveParams]:
        """All designs: family-major, then the axes in order, the last one fastest."""
        out = []
        for spring in self.springs:
            for values in itertools.product(*(v for _, v in self.axes)):
                out.append(self.design(spring, dict(zip(self.names, values, strict=True))))
        return out

    def root(self) -> tuple[int, ...]:
        """Per axis, the index of the value nearest the base design's (the first on ties)."""
        ref = self.design(self.springs[0], {})
        return tuple(_nearest(values, getattr(ref, name)) for name, values in self.axes)

    def plan(self) -> list[list[list[tuple[int, int | None]]]]:
        """The warm-start plan: stages, each a list of chains, each ``[(design index, index of the
        design whose gait is its guess, or None for the default guess), ...]`` in solving order.

        Stage ``k`` holds the lines along axis ``k`` with the axes after ``k`` at the root's values
        (see the module docstring); a chain's guesses come from earlier in the chain or from
        earlier stages; axes of one value add no stage. Every design appears once. Fixed by the grid
        alone.
        """
        shape = tuple(len(v) for _, v in self.axes)
        per_family = math.prod(shape)
        if not shape:
            return [[[(f, None)] for f in range(len(self.springs))]]
        root = self.root()
        stages = []
        for k in range(len(shape)):
            r = root[k]
            order = [(r, None)] if k == 0 else []
            order += [(j, j - 1) for j in range(r + 1, shape[k])] + [(j, j + 1) for j in range(r - 1, -1, -1)]
            chains = []
            for f in range(len(self.springs)):
                for prefix in itertools.product(*(range(n) for n in shape[:k])):
                    index = [
                        f * per_family + int(np.ravel_multi_index((*prefix, j, *root[k + 1 :]), shape))
                        for j in range(shape[k])
                    ]
                    chain = [(index[j], None if parent is None else index[parent]) for j, parent in order]
                    if chain:
                        chains.append(chain)
            if chains:  # an axis of one value adds no stage
                stages.append(chains)
        return stages

    # ---- files ----------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        return {
            "axes": {name: list(values) for name, values in self.axes},
            "base": to_dict(self.base),
            "springs": list(self.springs),
            "cubic": list(self.cubic),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DesignGrid:
        """From ``{"axes": {field: [values]}, "base": {PassiveParams fields}, "springs": [...],
        "cubic": [c_hip, c_knee]}`` (every key optional; axes in the table's order)."""
        if not isinstance(data, dict):
            raise ValueError(f"DesignGrid: expected a table, got {type(data).__name__}")
        known = ("axes", "base", "springs", "cubic")
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise ValueError(f"DesignGrid: unknown key(s) {unknown}; known: {list(known)}")
        kwargs: dict[str, Any] = {}
        if "axes" in data:
            axes = data["axes"]
            if not isinstance(axes, dict):
                raise ValueError(f"DesignGrid.axes must be a table of field = [values], got {axes!r}")
            kwargs["axes"] = tuple(
                (name, values if isinstance(values, list | tuple) else [values]) for name, values in axes.items()
            )
        if "base" in data:
            try:
                kwargs["base"] = from_dict(PassiveParams, data["base"])
            except (ValueError, TypeError) as exc:
                raise ValueError(f"DesignGrid.base: {exc}") from None
        if "springs" in data:
            springs = data["springs"]
            kwargs["springs"] = tuple(springs) if isinstance(springs, list) else springs
        if "cubic" in data:
            kwargs["cubic"] = tuple(data["cubic"]) if isinstance(data["cubic"], list) else data["cubic"]
        return cls(**kwargs)


def load_grid(path: str | Path) -> DesignGrid:
    """A :class:`DesignGrid` from a ``.toml`` or ``.json`` file (format: :meth:`DesignGrid.from_dict`,
    example ``examples/passive_grid.toml``); ``ValueError`` naming the file and the field otherwise."""
    data = read_table(path)
    try:
        return DesignGrid.from_dict(data)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


#: The paper's design (K_hip 100, K_knee 50, b_hip 2, b_knee 5; sebic's rest angles).
PAPER_DESIGN = PassiveParams()

#: The default grid of ``sebic passive``: K_knee x K_hip around the paper's values, linear and
#: stiffening springs (30 designs; stage 0: the K_knee line at K_hip 100 per family, stage 1: six
#: chains along K_hip). About 145 CPU seconds: 75 s of wall time on 2 free cores.
DEFAULT_GRID = DesignGrid(
    axes=(("k_knee", (40.0, 50.0, 60.0)), ("k_hip", (60.0, 80.0, 100.0, 120.0, 140.0))),
    springs=("linear", "stiffening"),
)


# ---- evaluation ---------------------------------------------------------------------------------


def _row(
    index: int,
    stage: int,
    chain: int,
    guess: str,
    design: PassiveParams,
    gait: Any,
    message: str | None,
    seconds: float,
) -> dict[str, Any]:
    """One table row; ``gait`` None (and ``message``) when ``optimise_gait`` raised."""
    row: dict[str, Any] = {"index": index, "stage": stage, "chain": chain, "guess": guess}
    row.update({name: getattr(design, name) for name in PARAM_COLUMNS})
    ok = gait is not None and gait.ok
    m = gait.metrics if ok else {}
    metrics = {
        "E_t": m.get("effort"),
        "peak_grf_bw": m.get("peak_grf_bw"),
        "stance_fraction": m.get("stance_fraction"),
        "peak_friction": m.get("peak_friction"),
        "max_multiplier": gait.max_multiplier if ok else None,
        "mean_velocity": m.get("mean_velocity"),
        "stride_time": m.get("stride_time"),
    }
    row["ok"] = bool(ok)
    row["stable"] = bool(ok and gait.max_multiplier < 1.0)
    row.update({k: float("nan") if v is None else float(v) for k, v in metrics.items()})
    row["message"] = message if gait is None else gait.message
    row["stop"] = str(gait.polish.get("message", "")) if ok else ""
    row["seconds"] = float(seconds)
    row["impact_state"] = gait.impact_state.tolist() if ok else None
    row["theta"] = gait.theta.tolist() if ok else None
    return row


@dataclass(frozen=True)
class SweepSetup:
    """What a sweep varies the passive elements of: ``leg`` (its other components are kept),
    ``options`` of the optimiser (``v_ref`` is the sweep's) and the ``start`` (impact state (6,),
    theta (6,)) of a design without a solved parent."""

    leg: Leg = field(default_factory=Leg)
    options: BaselineOptions = field(default_factory=lambda: BaselineOptions(method="simulator"))
    start: tuple[np.ndarray, np.ndarray] = DEFAULT_GUESS


def _solve(design: PassiveParams, options: BaselineOptions, guess: tuple[np.ndarray, np.ndarray], leg: Leg) -> tuple:
    """``(gait, None)``, or ``(None, message)`` when ``optimise_gait`` raised."""
    try:
        return optimise_gait(leg.with_(passive=design), options, guess=guess), None
    except Exception as exc:  # a design that breaks the solver is a failed row
        return None, f"error: {type(exc).__name__}: {exc}"


def solve_chain(
    chain_index: int,
    stage: int,
    chain: list[tuple[int, int | None]],
    designs: dict[int, PassiveParams],
    guesses: dict[int, tuple[np.ndarray, np.ndarray] | None],
    v_ref: float,
    retry: bool = True,
    setup: SweepSetup | None = None,
) -> list[dict[str, Any]]:
    """Rows of one chain (a joblib task), in the chain's order.

    ``designs`` holds the chain's designs by index, ``guesses`` the gaits ``(impact_state, theta)``
    (None when failed) of the parents solved in earlier stages. Each design starts from its
    parent's gait, or from the default guess when it has no parent or the parent failed. With
    ``retry``, a design whose warm start fails is solved again from the default guess (its row's
    ``guess`` then reads ``"design <parent>, then default"``). ``setup``: the base leg, options and
    default start of a profile (default: sebic's default leg, unconstrained, :data:`DEFAULT_GUESS`).
    """
    setup = setup or SweepSetup()
    options = dataclasses.replace(setup.options, v_ref=v_ref)
    leg, start = setup.leg, setup.start
    gaits = dict(guesses)
    rows = []
    for index, parent in chain:
        warm = gaits.get(parent) if parent is not None else None
        t0 = time.perf_counter()
        gait, error = _solve(designs[index], options, start if warm is None else warm, leg)
        label = "default" if warm is None else f"design {parent}"
        if warm is not None and retry and not (gait is not None and gait.ok):
            gait, error = _solve(designs[index], options, start, leg)
            label += ", then default"
        rows.append(_row(index, stage, chain_index, label, designs[index], gait, error, time.perf_counter() - t0))
        gaits[index] = (gait.impact_state, gait.theta) if gait is not None and gait.ok else None
    return rows


def _run_plan(
    plan: list,
    designs: list[PassiveParams],
    v_ref: float,
    retry: bool,
    n_jobs: int,
    scheduler: str | None,
    progress: bool,
    setup: SweepSetup,
) -> list[dict]:
    """Run the plan's stages one after the other, each stage's chains in parallel; all rows."""
    t0 = time.perf_counter()
    rows: list[dict] = []
    gaits: dict[int, tuple[np.ndarray, np.ndarray] | None] = {}
    first_id = 0
    with Executor(n_jobs, scheduler, progress=progress) as executor:
        for stage, chains in enumerate(plan):
            tasks = []
            for c, chain in enumerate(chains):
                members = {i for i, _ in chain}
                outside = {p: gaits[p] for _, p in chain if p is not None and p not in members}
                chain_designs = {i: designs[i] for i in members}
                tasks.append((first_id + c, stage, chain, chain_designs, outside, v_ref, retry, setup))
            for chain_rows in executor.map(solve_chain, tasks, desc=f"passive stage {stage}"):
                rows.extend(chain_rows)
                for r in chain_rows:
                    gaits[r["index"]] = (np.array(r["impact_state"]), np.array(r["theta"])) if r["ok"] else None
            if progress:
                done = f"{len(rows)}/{len(designs)} designs done, {time.perf_counter() - t0:.1f} s"
                print(f"[passive] stage {stage}: {len(chains)} chain(s) on {executor.workers}; {done}", flush=True)
            first_id += len(chains)
    return rows


@dataclass(frozen=True)
class DesignTable:
    """The evaluated designs: ``rows`` (one dict per design, by design index; keys :data:`COLUMNS`
    plus ``impact_state``/``theta`` (lists, None when failed)), the ``grid``, ``v_ref`` (m/s) and the
    sweep's ``wall_time`` (s), and the ``profile`` whose leg and gait limits it used."""

    grid: DesignGrid
    v_ref: float
    rows: tuple[dict[str, Any], ...]
    wall_time: float = float("nan")
    profile: str = "paper"

    def __len__(self) -> int:
        return len(self.rows)

    def ok_rows(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["ok"]]

    def column(self, name: str) -> np.ndarray:
        return np.array([r[name] for r in self.rows])

    def best(self) -> dict[str, Any] | None:
        """The ok row with the lowest ``E_t`` (the first such on ties), or None when none is ok."""
        ok = self.ok_rows()
        return min(ok, key=lambda r: (r["E_t"], r["index"])) if ok else None

    def find(self, design: PassiveParams) -> dict[str, Any] | None:
        """The row of ``design`` (same family and parameters to 1e-12), or None when it is not on the grid."""
        for r in self.rows:
            if r["spring"] == design.spring and all(
                math.isclose(r[n], getattr(design, n), rel_tol=1e-12, abs_tol=1e-12) for n in AXIS_FIELDS
            ):
                return r
        return None

    def comparable(self) -> list[dict[str, Any]]:
        """The rows without the machine-dependent entries (:data:`TIMING_COLUMNS`), for comparing tables."""
        return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in self.rows]

    def to_csv(self, path: str | Path) -> Path:
        """One line per design, columns :data:`COLUMNS`; a failed design's metrics are empty."""
        path = Path(path)
        with path.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(COLUMNS)
            for r in self.rows:
                writer.writerow(["" if isinstance(r[c], float) and math.isnan(r[c]) else r[c] for c in COLUMNS])
        return path

    def to_dict(self) -> dict[str, Any]:
        def plain(v: Any) -> Any:
            return None if isinstance(v, float) and math.isnan(v) else v

        return {
            "profile": self.profile,
            "v_ref": self.v_ref,
            "wall_time": plain(self.wall_time),
            "n_designs": len(self.rows),
            "n_ok": len(self.ok_rows()),
            "grid": self.grid.to_dict(),
            "rows": [{k: plain(v) for k, v in r.items()} for r in self.rows],
        }

    def to_json(self, path: str | Path) -> Path:
        """The grid, ``v_ref``, wall time and the rows (NaN written as null)."""
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        return path

    @classmethod
    def load(cls, path: str | Path) -> DesignTable:
        """A table written by :meth:`to_json`."""
        data = json.loads(Path(path).read_text())
        rows = tuple(
            {k: (float("nan") if v is None and k in METRIC_COLUMNS else v) for k, v in r.items()} for r in data["rows"]
        )
        wall = data.get("wall_time")
        return cls(
            DesignGrid.from_dict(data["grid"]),
            float(data["v_ref"]),
            rows,
            float("nan") if wall is None else float(wall),
            str(data.get("profile", "paper")),
        )


def evaluate_designs(
    grid: DesignGrid,
    *,
    v_ref: float = 1.5,
    n_jobs: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
    retry: bool = True,
    setup: SweepSetup | None = None,
    profile: str = "paper",
) -> DesignTable:
    """Optimal baseline gaits of every design of ``grid`` at ``v_ref`` (m/s).

    ``setup`` (default: sebic's default leg without gait limits, the paper's) gives the leg whose
    passive elements are replaced, the optimiser's options (a profile's gait limits) and the start
    of a design without a solved parent; ``profile`` names it in the table.

    Chains (see the module docstring) run as joblib tasks on ``n_jobs`` local processes, or, when
    ``scheduler`` (a Dask scheduler address such as ``"tcp://10.0.0.5:8786"``) is given, on that
    cluster's workers through joblib's Dask backend (``n_jobs`` is then ignored: every worker
    thread is used). A design that fails is a row with ``ok=False`` and the reason; with ``retry``
    a design whose warm start fails is tried once more from the default guess. ``progress``
    prints a line per finished chain.
    """
    if not isinstance(grid, DesignGrid):
        raise ValueError(f"grid must be a DesignGrid, got {type(grid).__name__}")
    v_ref = check.positive("evaluate_designs", "v_ref", v_ref)
    n_jobs, scheduler = check_jobs(n_jobs, scheduler, owner="evaluate_designs.n_jobs")
    designs = grid.designs()
    plan = grid.plan()
    if progress:
        where = f"Dask scheduler {scheduler}" if scheduler else f"{n_jobs} local job(s)"
        chains = "+".join(str(len(stage)) for stage in plan)
        print(
            f"[passive] {len(designs)} designs in {chains} chains ({len(plan)} stage(s)) at v_ref = {v_ref:g} m/s "
            f"on {where}",
            flush=True,
        )
    t0 = time.perf_counter()
    rows = _run_plan(plan, designs, v_ref, bool(retry), n_jobs, scheduler, progress, setup or SweepSetup())
    rows.sort(key=lambda r: r["index"])
    return DesignTable(grid, v_ref, tuple(rows), time.perf_counter() - t0, profile)


def summary_lines(table: DesignTable) -> list[str]:
    """A few lines for the terminal: how many designs are feasible and stable, the best design,
    the paper's design (when on the grid) and the wall time."""
    ok = table.ok_rows()
    n = len(table.rows)
    lines = [
        f"passive designs at v_ref = {table.v_ref:g} m/s: {len(ok)}/{n} feasible "
        f"({100 * len(ok) / n:.0f} %), {sum(r['stable'] for r in ok)} of them open-loop stable; "
        f"wall time {table.wall_time:.1f} s"
    ]

    def describe(r: dict[str, Any]) -> str:
        return (
            f"E_t {r['E_t']:.3f} N s/m, max |lambda| {r['max_multiplier']:.3f}, stance "
            f"{100 * r['stance_fraction']:.1f} %, peak GRF {r['peak_grf_bw']:.1f} BW, "
            f"friction demand {r['peak_friction']:.2f}"
        )

    best = table.best()
    if best is None:
        lines.append("no feasible design")
        return lines
    params = ", ".join(f"{name} {best[name]:g}" for name in table.grid.names)
    lines.append(f"best: design {best['index']} ({best['spring']}{', ' + params if params else ''}): {describe(best)}")
    paper = table.find(PAPER_DESIGN)
    if paper is None:
        lines.append("the paper's design is not on this grid")
    elif not paper["ok"]:
        lines.append(f"paper's design (design {paper['index']}): FAILED: {paper['message']}")
    else:
        gain = 100 * (paper["E_t"] - best["E_t"]) / paper["E_t"]
        lines.append(f"paper's design (design {paper['index']}): {describe(paper)}; the best is {gain:.1f} % lower")
    return lines


__all__ = [
    "AXIS_FIELDS",
    "COLUMNS",
    "DEFAULT_GRID",
    "PAPER_DESIGN",
    "DesignGrid",
    "DesignTable",
    "evaluate_designs",
    "load_grid",
    "solve_chain",
    "summary_lines",
]
