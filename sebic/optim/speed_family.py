"""Speed families: the optimal gait of a leg at each speed, by continuation from a known gait.

:func:`speed_family` starts from a gait at ``v0`` and walks up and down the requested speeds
(:func:`~sebic.optim.continuation.continue_gaits` on ``v_ref``: each speed warm-started from its
neighbour, smaller steps towards a speed that fails, the remaining speeds on that side reported as
failed, with the reason, when even those fail). With ``peak_caps``, more branches walk the same
speeds: the start re-solved under each cap on the peak ground force (walked down to it, as the
frontier does, or taken from a frontier's gait at that cap) and continued in speed under that cap.
Every walk (a branch, up or down in speed) is one task of :mod:`sebic.parallel`. Lower-impact
gaits leave more friction in hand, so on the realisable leg they reach speeds the least-effort
branch cannot. Each speed's row is the least-``E_t`` ok gait over the branches, with its
``peak_cap`` (None: uncapped). Each row holds the gait's ``E_t``, stance fraction, friction demand
and peak vertical force (of the contact force, and of the ground's own with the force-bearing
stance), largest Floquet multiplier and the cost of transport.

Cost of transport: the actuators' net work per stride over body weight times distance,
``actuation_work / (BW * stride_length)`` (dimensionless; it can be below zero where the pulses
take energy out).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sebic.model import validation as check
from sebic.optim.baseline import BaselineOptions, Gait, optimise_gait
from sebic.optim.continuation import continue_gaits
from sebic.optim.frontier import GaitFrontier
from sebic.parallel import check_jobs, parallel_map

#: Columns of :attr:`SpeedFamily.rows`, in order.
COLUMNS = (
    "v_ref",
    "ok",
    "effort",
    "stance_fraction",
    "peak_friction",
    "peak_grf_bw",
    "ground_friction",
    "peak_ground_bw",
    "bearing_fraction",
    "max_multiplier",
    "cost_of_transport",
    "peak_cap",
    "message",
)


@dataclass(frozen=True)
class SpeedFamily:
    """The gaits of one leg over ``speeds`` (m/s): ``rows`` (one dict per speed, :data:`COLUMNS`
    plus ``impact_state``/``theta`` lists, None when failed), ``profile`` and ``wall_time`` (s)."""

    profile: str | None
    rows: tuple[dict, ...]
    wall_time: float

    def column(self, name: str) -> np.ndarray:
        return np.array([r[name] for r in self.rows])

    def ok_rows(self) -> list[dict]:
        return [r for r in self.rows if r["ok"]]

    def to_dict(self) -> dict:
        return {"profile": self.profile, "wall_time": self.wall_time, "columns": list(COLUMNS), "rows": list(self.rows)}

    @classmethod
    def from_dict(cls, data: dict) -> SpeedFamily:
        return cls(data.get("profile"), tuple(data["rows"]), float(data["wall_time"]))


def _row(v: float, gait: Gait, cap: float | None = None) -> dict:
    if not gait.ok:
        out = dict.fromkeys(COLUMNS, math.nan)
        return {
            **out,
            "v_ref": v,
            "ok": False,
            "peak_cap": None,
            "message": gait.message,
            "impact_state": None,
            "theta": None,
        }
    m = gait.metrics
    cot = m["actuation_work"] / (gait.leg.body_weight * m["stride_length"]) if m["stride_length"] else math.nan
    return {
        "v_ref": v,
        "ok": True,
        "effort": m["effort"],
        "stance_fraction": m["stance_fraction"],
        "peak_friction": m["peak_friction"],
        "peak_grf_bw": m["peak_grf_bw"],
        "ground_friction": m.get("ground_friction", math.nan),
        "peak_ground_bw": m.get("peak_ground_bw", math.nan),
        "bearing_fraction": m.get("bearing_fraction", math.nan),
        "max_multiplier": gait.max_multiplier,
        "cost_of_transport": cot,
        "peak_cap": cap,
        "message": gait.polish.get("message", "ok"),
        "impact_state": gait.impact_state.tolist(),
        "theta": gait.theta.tolist(),
    }


def speed_family(
    start: Gait,
    speeds: Sequence[float],
    *,
    options: BaselineOptions | None = None,
    min_step: float = 0.025,
    peak_caps: Sequence[float] = (),
    cap_starts: Sequence[Gait] = (),
    frontier: GaitFrontier | None = None,
    progress: bool = False,
    n_jobs: int = 1,
) -> SpeedFamily:
    """The optimal gait of ``start.leg`` at each of ``speeds`` (m/s), continued from ``start``.

    ``options`` (default: ``start.options``) set the method, limits and iterations; their ``v_ref``
    is replaced per speed. The start is first re-solved at its own speed with the larger of its own
    and ``options``' iteration budgets, so every walk leaves from an optimum (a warm step from one
    keeps its active set and is a fraction of a cold solve). ``peak_caps`` (BW) add capped branches
    (see the module docstring), each walked down to its cap from the first of ``cap_starts``
    (default: ``start``; ok gaits of the same leg at ``start``'s speed) that reaches it; a
    ``frontier`` of the same leg at that speed (:class:`~sebic.optim.frontier.GaitFrontier`, fixed
    design) offers its own solved rows at a cap first, which saves walking down to it. Rows come in
    the order of ``speeds``; a speed no branch solves names each branch's reason. ``n_jobs``: local
    processes for the walks, two per branch (up and down in speed); the same result for any value.
    """
    if not isinstance(start, Gait) or not start.ok:
        raise ValueError("speed_family needs an ok Gait to start from")
    values = [check.positive("speed_family", "speeds", v) for v in speeds]
    if not values:
        raise ValueError("speed_family: no speeds given")
    caps = [check.positive("speed_family", "peak_caps", c) for c in peak_caps]
    n_jobs, _ = check_jobs(n_jobs, owner="speed_family.n_jobs")
    options = options or start.options
    sources = list(cap_starts) or [start]
    if not all(isinstance(g, Gait) and g.ok and g.leg == start.leg for g in sources):
        raise ValueError("speed_family: cap_starts must be ok Gaits of the start's leg")
    v0 = float(start.options.v_ref)
    _check_frontier(frontier, start, v0)
    t0 = time.perf_counter()
    budget = dataclasses.replace(options, v_ref=v0, max_iter=max(options.max_iter, start.options.max_iter))
    here = optimise_gait(start.leg, budget, guess=(start.impact_state, start.theta))
    start = dataclasses.replace(here, profile=start.profile) if here.ok else start
    if progress:
        print(f"[speed family] {v0:.2f} m/s (the start): {'ok' if here.ok else here.message}", flush=True)

    starts: list[tuple[float | None, Gait | str]] = [(None, start)]
    for cap in caps:
        capped = dataclasses.replace(options, max_peak_bw=cap, v_ref=v0)
        reasons = []
        for source in _frontier_starts(frontier, start, cap, capped) + sources:
            top = source.metrics.get("peak_ground_bw", math.inf)
            down = continue_gaits(source, "max_peak_bw", [cap], start_value=top, options=capped, min_step=0.05)[cap]
            if down.ok:
                starts.append((cap, down))
                break
            reasons.append(down.message)
        else:
            why = f"no gait under the cap at {v0} m/s: {'; '.join(reasons)}"
            starts.append((cap, why))
            if progress:
                print(f"[speed family, peak <= {cap:g} BW] {why}", flush=True)
    sides = [[v for v in values if v > v0], [v for v in values if v < v0]]
    tasks, owners = [], []  # one walk per solved branch and side; owners: the branch index of each
    for i, (cap, gait) in enumerate(starts):
        if isinstance(gait, Gait):
            opts = options if cap is None else dataclasses.replace(options, max_peak_bw=cap)
            label = "" if cap is None else f", peak <= {cap:g} BW"
            for ahead in filter(None, sides):
                tasks.append((gait, ahead, v0, opts, min_step, label, progress))
                owners.append(i)
    walked = parallel_map(_walk, tasks, n_jobs=min(n_jobs, max(len(tasks), 1)))
    branches: list[tuple[float | None, dict[float, Gait]]] = []
    for i, (cap, gait) in enumerate(starts):
        if isinstance(gait, str):
            branches.append((cap, dict.fromkeys(values, dataclasses.replace(start, ok=False, message=gait))))
            continue
        gaits = dict.fromkeys([v for v in values if v == v0], gait)
        for owner, result in zip(owners, walked, strict=True):
            if owner == i:
                gaits.update(result)
        branches.append((cap, gaits))
    rows = []
    for v in values:
        solved = [(gaits[v].metrics["effort"], i) for i, (_, gaits) in enumerate(branches) if gaits[v].ok]
        if solved:
            cap, gaits = branches[min(solved)[1]]
            rows.append(_row(v, gaits[v], cap))
        else:
            why = "; ".join(
                f"{'uncapped' if cap is None else f'peak <= {cap:g} BW'}: {gaits[v].message}" for cap, gaits in branches
            )
            rows.append(_row(v, dataclasses.replace(start, ok=False, message=why)))
    return SpeedFamily(start.profile, tuple(rows), time.perf_counter() - t0)


def _walk(
    gait: Gait, ahead: list[float], v0: float, options: BaselineOptions, min_step: float, label: str, progress: bool
) -> dict[float, Gait]:
    """One branch's walk in speed to ``ahead`` (all on one side of ``v0``), in one process."""

    def report(v: float, g: Gait) -> None:
        if progress:
            state = f"ok, E_t {g.metrics['effort']:.2f}" if g.ok else g.message
            print(f"[speed family{label}] {v:.2f} m/s: {state}", flush=True)

    return continue_gaits(gait, "v_ref", ahead, start_value=v0, options=options, min_step=min_step, report=report)


def _check_frontier(frontier: GaitFrontier | None, start: Gait, v0: float) -> None:
    if frontier is None:
        return
    if not isinstance(frontier, GaitFrontier):
        raise ValueError(f"speed_family.frontier must be a GaitFrontier, got {type(frontier).__name__}")
    if frontier.profile != start.profile or abs(frontier.v_ref - v0) > 1e-12:
        raise ValueError(
            f"speed_family.frontier is of profile {frontier.profile!r} at {frontier.v_ref} m/s; the start is of "
            f"{start.profile!r} at {v0} m/s"
        )
    if frontier.setup.get("free_passive"):
        raise ValueError("speed_family.frontier co-designs the passive elements: its rows are other legs")


def _frontier_starts(frontier: GaitFrontier | None, start: Gait, cap: float, options: BaselineOptions) -> list[Gait]:
    """The frontier's solved rows at exactly ``cap``, least ``E_t`` first, as gaits of the start's leg."""
    if frontier is None:
        return []
    rows = sorted((r for r in frontier.ok_rows() if r["max_peak_bw"] == cap), key=lambda r: r["effort"])
    return [
        Gait(
            True,
            f"the frontier's row at {cap:g} BW",
            start.leg,
            options,
            np.array(r["impact_state"], dtype=float),
            np.array(r["theta"], dtype=float),
            metrics={"peak_ground_bw": r["peak_ground_bw"], "effort": r["effort"]},
            profile=start.profile,
        )
        for r in rows
    ]
