"""The basin study (:func:`compute_basins`): every sample and every ray on every controller, split
into tasks over sebic's one executor (:mod:`sebic.parallel`)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sebic import profiles
from sebic.analysis.basins.results import BasinResults, ControllerBasin, RayRadius
from sebic.analysis.basins.runs import ray_search, return_runs
from sebic.analysis.basins.sampling import RAYS, BasinSampling, RaySearch, ReturnCriterion, ray_label
from sebic.analysis.profile_controllers import profile_controllers
from sebic.analysis.robustness import RobustnessProtocol
from sebic.analysis.robustness.runs import reference_runs, warm_start
from sebic.control.controllers import StrideController
from sebic.model import Leg, scaled_distance
from sebic.model import validation as check
from sebic.optim import Gait, validate_gait
from sebic.parallel import Executor, check_jobs

#: The controllers of the shipped basins (registry names; ``rl``: the profile's own policy).
DEFAULT_CONTROLLERS: tuple[str, ...] = ("open-loop", "lqr", "rl")
#: Samples per task.
DEFAULT_CHUNK = 125


def reference_states(leg: Leg, controller: StrideController, s_star: np.ndarray) -> np.ndarray:
    """The controller's undisturbed gait, as the robustness protocol defines it: the touchdowns (m, 6)
    of its undisturbed run after the protocol's warmup from ``s_star`` (``ValueError`` if it does not
    walk). For the open loop and the LQR, ``s*`` itself (repeated)."""
    protocol = RobustnessProtocol()
    start = warm_start(leg, controller, s_star, protocol)
    return reference_runs(leg, controller, start, [0.0], protocol)[0.0].impact_states


def _task(kind: str, leg: Leg, controller: StrideController, *args: object) -> tuple:
    """One task: ``"samples"`` (states, reference, criterion) or ``"rays"`` (s*, reference, criterion,
    upper, halvings)."""
    if kind == "samples":
        return return_runs(leg, controller, *args)
    return ray_search(leg, controller, *args)


def compute_basins(
    profile: profiles.Profile | str = profiles.DEFAULT_PROFILE,
    controllers: Sequence[str | Path | StrideController] = DEFAULT_CONTROLLERS,
    sampling: BasinSampling | None = None,
    criterion: ReturnCriterion | None = None,
    search: RaySearch | None = None,
    *,
    gait: Gait | None = None,
    chunk: int = DEFAULT_CHUNK,
    n_jobs: int = 2,
    scheduler: str | None = None,
    progress: bool = False,
) -> BasinResults:
    """The basins of ``controllers`` (:func:`profile_controllers`) around the fixed point ``s*`` of
    ``gait`` (default: the profile's baseline): which of ``sampling``'s perturbed touchdowns each
    returns from (``criterion``), and the radius along each ray (``search``). Tasks: one per
    controller for its twelve rays, one per ``chunk`` samples; ``n_jobs``, ``scheduler`` as
    :func:`sebic.parallel.parallel_map`. The result depends on none of ``chunk``, ``n_jobs``,
    ``scheduler``: each sample's run is computed as if alone (:func:`~sebic.analysis.basins.row_actions`).
    """
    t0 = time.perf_counter()
    prof = profiles.load(profile)
    gait = prof.baseline_gait() if gait is None else gait
    validate_gait(gait)
    prof.check(gait.profile, "the gait")
    sampling = BasinSampling() if sampling is None else sampling
    criterion = ReturnCriterion() if criterion is None else criterion
    search = RaySearch() if search is None else search
    for name, value, cls in (
        ("sampling", sampling, BasinSampling),
        ("criterion", criterion, ReturnCriterion),
        ("search", search, RaySearch),
    ):
        if not isinstance(value, cls):
            raise ValueError(f"{name} must be a {cls.__name__}, got {type(value).__name__}")
    chunk = check.integer("compute_basins", "chunk", chunk, 1)
    n_jobs, scheduler = check_jobs(n_jobs, scheduler, owner="compute_basins.n_jobs")
    ctrls = profile_controllers(prof, controllers, gait)
    leg, s_star = gait.leg, gait.impact_state
    states, drawn = sampling.draw(leg, s_star)
    refs = [reference_states(leg, c, s_star) for c in ctrls]
    tasks: list[tuple] = []
    for c, ref in zip(ctrls, refs, strict=True):  # the long sequential ray searches first
        tasks.append(("rays", leg, c, s_star, ref, criterion, search.upper, search.halvings))
    starts = range(0, len(states), chunk)
    for c, ref in zip(ctrls, refs, strict=True):
        tasks += [("samples", leg, c, states[i : i + chunk], ref, criterion) for i in starts]
    with Executor(n_jobs, scheduler, progress=progress) as ex:
        out = ex.map(_task, tasks, desc="basins")
    basins = []
    per = len(starts)
    for j, (c, ref) in enumerate(zip(ctrls, refs, strict=True)):
        lo, hi, failure, ray_strides = out[j]
        rays = tuple(
            RayRadius(ray_label(a, s), float(lo[k]), None if np.isnan(hi[k]) else float(hi[k]), failure[k])
            for k, (a, s) in enumerate(RAYS)
        )
        parts = out[len(ctrls) + j * per : len(ctrls) + (j + 1) * per]
        basins.append(
            ControllerBasin(
                name=c.name,
                reference_offset=float(scaled_distance(s_star[None, :], ref)[0]),
                outcomes=tuple(o for p in parts for o in p[0]),
                return_strides=tuple(w for p in parts for w in p[1]),
                rays=rays,
                strides=int(ray_strides + sum(p[2] for p in parts)),
            )
        )
    return BasinResults(
        profile=prof.name,
        s_star=tuple(s_star),
        sampling=sampling,
        criterion=criterion,
        search=search,
        drawn=drawn,
        controllers=tuple(basins),
        wall_time=time.perf_counter() - t0,
    )
