"""The impact-aware gait frontier: the least effort of a gait against the peak ground force it needs.

:func:`gait_frontier` caps the ground's own peak vertical force (``BaselineOptions.max_peak_bw``,
body weights, at step ends and located events) at each requested value below the start gait's
peak and solves the constrained minimum-``E_t`` gait there, walking down from the start by
continuation (:func:`~sebic.optim.continuation.continue_gaits`; each cap warm-started from the
last solved one, smaller steps towards a cap that fails). Caps at or above the start's own peak
leave it optimal: their row is the start gait. Every row is a fixed point of the simulator's stride
map polished to its tolerance and re-simulated for its metrics: ``E_t``, the peak ground force
reached, stance and force-bearing stance, ground friction demand, the largest Floquet multiplier
and the foot's vertical velocity at touchdown (what the touchdown spike of the ground force grows
with). The lowest cap that solves is the frontier's answer to "how gently can this leg land"; a
cap that fails says which constraint stopped the walk.

Co-design (``BaselineOptions.free_passive``): the springs and dampers named move with the gait at
every cap (:func:`~sebic.optim.constrained.optimise_constrained`), each cap starting from the last
one's design; each row then records its design (``passive``: name to value). ``min_damping`` and
``recovery`` (the stability bound of :mod:`sebic.optim.recovery`) hold at every cap too; the
frontier's ``setup`` records all three.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from sebic.model import validation as check
from sebic.optim.baseline import BaselineOptions, Gait
from sebic.optim.continuation import continue_gaits
from sebic.parallel import check_jobs, parallel_map

#: Columns of :attr:`GaitFrontier.rows`, in order (besides ``impact_state`` and ``theta``).
COLUMNS = (
    "branch",
    "max_peak_bw",
    "ok",
    "effort",
    "peak_ground_bw",
    "stance_fraction",
    "bearing_fraction",
    "ground_friction",
    "max_multiplier",
    "touchdown_foot_vy",
    "message",
)


@dataclass(frozen=True)
class GaitFrontier:
    """Gaits of one leg under caps on the peak ground force: ``rows`` (one dict per start gait
    (``branch``, its index) and cap, :data:`COLUMNS` plus ``impact_state``/``theta`` lists, None
    when failed), the ``profile``, the speed ``v_ref`` (m/s), ``wall_time`` (s) and the ``setup``
    of the search (:func:`search_setup`; empty in files written before it was recorded)."""

    profile: str | None
    v_ref: float
    rows: tuple[dict, ...]
    wall_time: float
    setup: dict = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        return np.array([r[name] for r in self.rows], dtype=float if name != "message" else object)

    def ok_rows(self) -> list[dict]:
        return [r for r in self.rows if r["ok"]]

    def lowest(self) -> dict | None:
        """The solved row with the lowest peak ground force (None if none solved)."""
        ok = self.ok_rows()
        return min(ok, key=lambda r: r["peak_ground_bw"]) if ok else None

    def pareto(self) -> list[dict]:
        """The solved rows no other solved row beats on both ``E_t`` and peak ground force, by peak."""
        ok = sorted(self.ok_rows(), key=lambda r: (r["peak_ground_bw"], r["effort"]))
        front: list[dict] = []
        for r in ok:
            if not front or r["effort"] < front[-1]["effort"]:
                front.append(r)
        return front

    def first_failure(self, branch: int = 0) -> dict | None:
        """The failed row of ``branch`` with the largest cap: where its walk down stopped, and why."""
        bad = [r for r in self.rows if not r["ok"] and r["branch"] == branch]
        return max(bad, key=lambda r: r["max_peak_bw"]) if bad else None

    def to_dict(self) -> dict:
        return {
            "profile": self.profile,
            "v_ref": self.v_ref,
            "wall_time": self.wall_time,
            "setup": self.setup,
            "columns": list(COLUMNS),
            "rows": list(self.rows),
        }

    @classmethod
    def from_dict(cls, data: dict) -> GaitFrontier:
        missing = [k for k in ("profile", "v_ref", "wall_time", "rows") if k not in data]
        if missing:
            raise ValueError(f"not a gait frontier: missing {missing}")
        setup = data.get("setup", {})
        return cls(data["profile"], float(data["v_ref"]), tuple(data["rows"]), float(data["wall_time"]), setup)


def search_setup(options: BaselineOptions) -> dict:
    """What a frontier's rows were searched under besides the caps: the co-designed parameters
    (``free_passive``), the dampers' floor (``min_damping``, N m s/rad) and the stability bound
    (``recovery``: its fields, or None)."""
    rec = options.recovery
    return {
        "free_passive": list(options.free_passive),
        "min_damping": options.min_damping,
        "recovery": {f.name: getattr(rec, f.name) for f in fields(rec)} if rec is not None else None,
    }


def touchdown_foot_vy(gait: Gait) -> float:
    """The foot's vertical velocity (m/s, negative: down) at the gait's touchdown."""
    return float(gait.leg.foot_velocity(gait.leg.full_state(gait.impact_state))[1])


def _row(branch: int, cap: float, gait: Gait) -> dict:
    if not gait.ok:
        out = dict.fromkeys(COLUMNS, math.nan)
        failed = {"branch": branch, "max_peak_bw": cap, "ok": False, "message": gait.message}
        return {**out, **failed, "impact_state": None, "theta": None}
    r = gait.leg.stride(gait.impact_state, gait.theta)
    return {
        "branch": branch,
        "max_peak_bw": cap,
        "ok": True,
        "effort": r.effort,
        "peak_ground_bw": r.peak_ground_force / gait.leg.body_weight,
        "stance_fraction": r.stance_fraction,
        "bearing_fraction": r.bearing_fraction,
        "ground_friction": r.ground_friction,
        "max_multiplier": gait.max_multiplier,
        "touchdown_foot_vy": touchdown_foot_vy(gait),
        "message": gait.polish.get("message", "ok"),
        "impact_state": gait.impact_state.tolist(),
        "theta": gait.theta.tolist(),
        **(
            {"passive": {n: getattr(gait.leg.passive, n) for n in gait.options.free_passive}}
            if gait.options.free_passive
            else {}
        ),
    }


def _branch(
    branch: int, start: Gait, values: list[float], options: BaselineOptions, min_step: float, progress: bool
) -> list[dict]:
    """The rows of one branch of :func:`gait_frontier`: ``start`` walked down ``values``, in their order."""
    top = _row(branch, math.inf, start)["peak_ground_bw"]

    def report(cap: float, gait: Gait) -> None:
        if progress:
            state = f"ok, E_t {gait.metrics['effort']:.2f}" if gait.ok else gait.message
            print(f"[frontier {branch}] peak <= {cap:.2f} BW: {state}", flush=True)

    below = [c for c in values if c < top]
    gaits = continue_gaits(
        start, "max_peak_bw", below, start_value=top, options=options, min_step=min_step, report=report
    )
    return [_row(branch, c, gaits.get(c, start)) for c in values]


def gait_frontier(
    starts: Gait | Sequence[Gait],
    caps: Sequence[float],
    *,
    options: BaselineOptions | None = None,
    min_step: float = 0.05,
    progress: bool = False,
    n_jobs: int = 1,
) -> GaitFrontier:
    """The minimum-``E_t`` gait of the leg under each cap in ``caps`` (BW) on the peak ground force,
    walked down from each start gait (one *branch* per start: local optima of different basins).

    ``options`` (default: the first start's options) set the speed and the other constraints;
    ``max_peak_bw`` is replaced per cap. Rows come by branch, then in the order of ``caps``;
    :meth:`GaitFrontier.pareto` merges the branches. ``n_jobs``: local processes, one branch each
    (:func:`sebic.parallel.parallel_map`; the same rows for any value).
    """
    starts = [starts] if isinstance(starts, Gait) else list(starts)
    if not starts or not all(isinstance(g, Gait) and g.ok for g in starts):
        raise ValueError("gait_frontier needs ok Gaits to start from")
    if any(g.profile != starts[0].profile or g.leg != starts[0].leg for g in starts):
        raise ValueError("gait_frontier: the start gaits must share one leg and profile")
    values = [check.positive("gait_frontier", "caps", c) for c in caps]
    if not values:
        raise ValueError("gait_frontier: no caps given")
    n_jobs, _ = check_jobs(n_jobs, owner="gait_frontier.n_jobs")
    options = options or starts[0].options
    if options.method != "simulator":
        raise ValueError(f"gait_frontier needs the simulator method (force caps), got method={options.method!r}")
    t0 = time.perf_counter()
    tasks = [(branch, start, values, options, min_step, progress) for branch, start in enumerate(starts)]
    rows = [row for branch in parallel_map(_branch, tasks, n_jobs=min(n_jobs, len(tasks))) for row in branch]
    wall = time.perf_counter() - t0
    return GaitFrontier(starts[0].profile, float(options.v_ref), tuple(rows), wall, search_setup(options))
