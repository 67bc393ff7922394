"""Neighbouring gaits by the scheduled collocation, warm-started: a branch of gaits in speed.

:func:`~sebic.optim.baseline.optimise_gait` with the scheduled collocation builds its NLPs, moves a
simulated stride onto a schedule and minimises: seconds per gait. A gait at a neighbouring speed
needs none of that when it keeps the schedule. :class:`CollocatedBranch` keeps the cold solve's
final NLP and collocated optimum, and :meth:`CollocatedBranch.at` takes a new speed in four steps:

1. IPOPT on the same NLP at the new ``v_ref``, started at the collocated optimum's primal and dual
   values (:meth:`~sebic.optim.collocation.GaitNLP.resolve`); where it fails, the speed step is
   halved (at most :data:`HALVINGS` times) and walked in warm re-solves, and where those fail too,
   one long re-solve (:data:`LONG_ITER` iterations) goes the rest of the way from the last optimum;
2. the collocated gait simulated: its schedule must be the NLP's, or the gait needs another one;
3. the polish onto the simulator's optimum: the constrained SQP (:mod:`sebic.optim.constrained`)
   from the predictor ``z_sim + (z_col' - z_col)``, the simulator's previous optimum moved as the
   collocated one moved (``z = [s, theta]``). At this resolution the simulator's optimum and the
   collocation's differ (by 1e-2 in ``s`` on the paper profile, where the stride map's kinks at
   integrator steps make several nearby local minima): the predictor keeps the simulator's own
   active set, whose KKT point the SQP's first step solves;
4. where a step fails: the cold path at the new speed from the branch's gait, recorded as
   such (``gait.collocation["warm"]`` is False, ``"warm_failure"`` says why).

The branch then moves to the new gait. Only the scheduled collocation without co-designed passive
parameters has a branch.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from sebic.model import Leg
from sebic.model import validation as check
from sebic.model.results import StrideResult
from sebic.optim.baseline import (
    BaselineOptions,
    Gait,
    collocation_record,
    finish_gait,
    optimise_gait_with_run,
    polish_optimum,
    simulated_mismatch,
)
from sebic.optim.collocation import GaitNLP
from sebic.optim.collocation_options import CollocationResult
from sebic.optim.contact_schedule import contact_schedule, schedule_key
from sebic.optim.scheduled_gait import ScheduledResult


def _check(options: object) -> None:
    if not isinstance(options, BaselineOptions):
        raise ValueError(f"CollocatedBranch.options must be BaselineOptions, got {type(options).__name__}")
    if options.method != "collocation" or options.collocation.contact != "scheduled":
        raise ValueError("CollocatedBranch needs method='collocation' with collocation.contact='scheduled'")
    if options.free_passive:
        raise ValueError("CollocatedBranch: co-designed passive parameters (free_passive) have no branch")


#: Halvings of the speed step the warm re-solve may take before the long re-solve.
HALVINGS = 3
#: IPOPT iterations of the long re-solve, the last warm try before the cold path. On the realisable
#: profile, 1.5 to 1.4 m/s fails in 30 iterations at every halving and converges in 112 (3.8 s) on
#: the gait the cold path finds in 35 s.
LONG_ITER = 200


class CollocatedBranch:
    """Gaits of ``leg`` by the scheduled collocation under ``options`` at one speed after another
    (module docstring), from ``gait`` and the run that found it (``run``, the schedule iteration's:
    :func:`~sebic.optim.baseline.optimise_gait_with_run`; without it, as for a shipped gait, the
    first :meth:`at` is cold). ``collocated`` is the gait's collocated optimum (None without a run);
    ``warm_solves`` and ``cold_solves`` count how :meth:`at` found its gaits."""

    def __init__(self, leg: Leg, options: BaselineOptions, gait: Gait, run: ScheduledResult | None = None) -> None:
        _check(options)
        if not isinstance(gait, Gait):
            raise ValueError(f"CollocatedBranch.gait must be a Gait, got {type(gait).__name__}")
        self.leg, self.options, self.gait = leg, options, gait
        self._take(run if gait.ok and run is not None and run.ok else None)
        self.warm_solves, self.cold_solves = 0, 0

    @classmethod
    def start(
        cls,
        leg: Leg,
        options: BaselineOptions,
        guess: tuple[np.ndarray, np.ndarray] | None = None,
        progress: bool = False,
    ) -> CollocatedBranch:
        """The branch from a cold solve at ``options.v_ref`` (``guess``: the start of
        :func:`~sebic.optim.baseline.optimise_gait`). A failed cold solve gives a branch whose ``gait``
        says why, and whose :meth:`at` refuses."""
        _check(options)
        gait, run = optimise_gait_with_run(leg, options, guess=guess, progress=progress)
        return cls(leg, options, gait, run)

    def _take(self, run: ScheduledResult | None) -> None:
        self.collocated: CollocationResult | None = None if run is None else run.result
        self._nlp: GaitNLP | None = None if run is None else run.nlp

    def at(self, v_ref: float) -> Gait:
        """The gait at ``v_ref`` (m/s), warm from the branch's gait where it keeps the schedule, else
        cold from it; an ok gait becomes the branch's. A failure is a ``Gait`` with ``ok=False``."""
        v_ref = check.positive("CollocatedBranch.at", "v_ref", v_ref)
        if not self.gait.ok:
            raise ValueError(f"CollocatedBranch.at: the branch has no gait to continue from ({self.gait.message})")
        t_start = time.perf_counter()
        options = dataclasses.replace(self.options, v_ref=v_ref)
        col = self._resolve(v_ref) if self.collocated is not None else None
        why, sim = self._schedule_kept(col)
        if why is None:
            theta = self.leg.actuation.bounds.clip(col.theta)
            ds, dth = col.impact_state - self.collocated.impact_state, col.theta - self.collocated.theta
            start = (self.gait.impact_state + ds, self.leg.actuation.bounds.clip(self.gait.theta + dth))
            fp, _, pol_rec = polish_optimum(self.leg, col, theta, options, start=start)
            col_rec = collocation_record(
                col,
                rounds=0,
                schedule=self.gait.collocation.get("schedule", ""),
                warm=True,
                simulated_mismatch=simulated_mismatch(col, sim),
            )
            if fp is None:
                why = f"no gait of the simulator: {pol_rec['message']}"
                gait = Gait(ok=False, message=why, leg=self.leg, options=options, collocation=col_rec, polish=pol_rec)
            else:
                gait = finish_gait(self.leg, options, fp, col_rec, pol_rec, t_start)
            if gait.ok:
                self.gait, self.collocated = gait, col
                self.warm_solves += 1
                return gait
            why = f"the polish failed: {gait.message}"
        gait, run = optimise_gait_with_run(self.leg, options, guess=(self.gait.impact_state, self.gait.theta))
        gait.collocation.update(warm=False, warm_failure=why)
        if gait.ok:
            self.gait = gait
            self._take(run)
            self.cold_solves += 1
        return gait

    def _resolve(self, v_ref: float) -> CollocationResult:
        """The collocated optimum at ``v_ref`` by warm re-solves from the branch's, the speed step
        halved where one fails (at most :data:`HALVINGS` times) and doubled back after a success;
        after the last halving fails, one re-solve of :data:`LONG_ITER` iterations from the last optimum reached."""
        res, v, full = self.collocated, self.gait.options.v_ref, v_ref - self.gait.options.v_ref
        step, halvings = full, 0
        while True:
            target = v_ref if abs(v_ref - v) <= abs(step) * (1 + 1e-9) else v + step
            trial = self._nlp.resolve(target, res.warm)
            if trial.ok:
                if target == v_ref:
                    return trial
                res, v, step = trial, target, min(2 * abs(step), abs(full)) * np.sign(full)
            else:
                halvings += 1
                if halvings > HALVINGS:
                    return self._nlp.resolve(v_ref, res.warm, max_iter=LONG_ITER)
                step /= 2

    def _schedule_kept(self, col: CollocationResult | None) -> tuple[str | None, StrideResult | None]:
        """(None, its stride) when the warm re-solve ``col`` converged on a gait whose simulated
        stride (its action within the bounds) keeps the NLP's schedule, else (why not, None)."""
        if col is None:
            return "no collocated optimum to re-solve", None
        if not col.ok:
            return f"the warm re-solve failed ({col.message})", None
        sim = self.leg.stride(
            col.impact_state, self.leg.actuation.bounds.clip(col.theta), trajectory=True, check_bounds=False
        )
        if not sim.ok:
            return f"the warm re-solve's stride did not end ok ({sim.status.label})", None
        try:
            read = contact_schedule(sim)
        except ValueError as exc:
            return f"the warm re-solve's stride has no schedule ({exc})", None
        if schedule_key(read) != schedule_key(self._nlp.schedule):
            return "the warm re-solve's stride left the schedule", None
        return None, sim


__all__ = ["HALVINGS", "LONG_ITER", "CollocatedBranch"]
