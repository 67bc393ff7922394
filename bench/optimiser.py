"""Baseline-gait solve times of both methods on both profiles, and how far their gaits agree.

Per profile (``paper``, ``realisable``) at its ``v_ref`` (1.5 m/s): the simulator method cold (from
the profile's start) and warm (from the cold gait to a neighbouring speed, :data:`WARM`); the
collocation method on the smoothed contact (from its own default guess) and on the scheduled contact
(the simulator's own law, from the simulator method's start) the same way; each in seconds and in
units of one AD stride Jacobian measured in the same run (the polish's unit of work). Then the
agreement of each collocation with the simulator method (E_t, the polished fixed points), also with
the scheduled collocation started at the simulator method's optimum; both methods' gaits refined on
their active faces (Newton on E_t, with the reduced Hessian's eigenvalues: a kink of the stride map
shows as a negative one), for the paper profile also at half the ground step, where the default
step's kink at the optimum is gone; the simulator method's own
reproducibility (re-run from its gait moved 1 % in scaled units); and each contact model's
fidelity: the shipped baseline's (s*, theta*) (the action moved 2 % inside its bounds) collocated as
a boundary-value problem against the simulator's stride from the same point. The scheduled
collocation's warm solve re-solves the cold one's NLP (:class:`~sebic.optim.collocated_branch.CollocatedBranch`),
on the paper profile also on along its branch (:data:`BRANCH`). Targets: <= 10 s cold, <= 1 s warm
per gait.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from sebic import profiles
from sebic.model.leg import IMPACT_INDEX
from sebic.optim import Gait, optimise_gait
from sebic.optim.action_scaling import interior_action, to_unit
from sebic.optim.baseline import default_start
from sebic.optim.collocated_branch import CollocatedBranch
from sebic.optim.collocation import GaitNLP
from sebic.optim.collocation_options import CollocationOptions
from sebic.optim.constrained import optimise_constrained, refine_optimum
from sebic.optim.contact_schedule import contact_schedule
from sebic.optim.fixed_point import variable_scales
from sebic.optim.shooting import optimise_on_simulator


def _timed(fn: object) -> tuple[object, float]:
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def _line(label: str, gait: Gait | str, seconds: float, jac: float, target: float) -> None:
    if isinstance(gait, str):
        print(f"  {label:<22} {gait}")
        return
    m = gait.metrics
    print(
        f"  {label:<22} {seconds:6.2f} s = {seconds / jac:6.0f} Jacobians (target <= {target:g} s), ok={gait.ok}, "
        f"E_t {m.get('effort', float('nan')):.3f}, stance {m.get('stance_fraction', float('nan')):.3f}, "
        f"ground friction {m.get('ground_friction', float('nan')):.3f}"
        + ("" if gait.ok else f" [{gait.message[:100]}]")
    )


CONTACT = {"collocation": "smoothed", "scheduled": "scheduled"}
#: The warm solve's speed (m/s), from the 1.5 m/s optimum. The realisable optimum's branch ends near
#: 1.55 m/s (its friction demand leaves the limit; the shipped speed family's 1.6 m/s gait is on the
#: 16 BW capped branch), so its neighbouring gait is the one at 1.4 m/s.
WARM = {"paper": 1.6, "realisable": 1.4}
#: The paper profile's scheduled collocation then goes on along its branch to these speeds (m/s).
BRANCH = (1.7, 1.5, 1.4)


def _method(
    name: str, leg: object, spec: profiles.GaitSpec, method: str, guess: object
) -> tuple[Gait | str, Gait | str, float, float, list[str]]:
    """Cold and warm (to :data:`WARM`) solves of ``method``: simulator, collocation (smoothed contact,
    its own default guess) or scheduled (collocation on the simulator's contact law); and the lines
    that report the scheduled collocation's steps on along its branch (:data:`BRANCH`)."""
    extra = {} if method == "simulator" else {"collocation": CollocationOptions(contact=CONTACT[method])}
    base = "simulator" if method == "simulator" else "collocation"
    try:
        options = spec.options(method=base, **extra)
    except ValueError as exc:
        return f"refused: {exc}", "refused", float("nan"), float("nan"), []
    if method == "scheduled":  # the warm solve re-solves the cold one's NLP
        branch, t_cold = _timed(lambda: CollocatedBranch.start(leg, options, guess=guess))
        if not branch.gait.ok:
            return branch.gait, "no cold gait to start from", t_cold, float("nan"), []
        cold = branch.gait
        warm, t_warm = _timed(lambda: branch.at(WARM[name]))
        steps = []
        if name == "paper":  # further along the branch, each from the last
            for v in BRANCH:
                g, t = _timed(lambda v=v: branch.at(v))
                path = "warm" if g.collocation.get("warm") else f"cold ({g.collocation.get('warm_failure')})"
                steps.append(f"{v:g} m/s {t:.2f} s {path}, E_t {g.metrics.get('effort', float('nan')):.4f}")
        lines = [f"    branch on from {WARM[name]:g} m/s: " + "; ".join(steps)] if steps else []
        return cold, warm, t_cold, t_warm, lines
    cold, t_cold = _timed(lambda: optimise_gait(leg, options, guess=guess))
    if not cold.ok:
        return cold, "no cold gait to start from", t_cold, float("nan"), []
    warm, t_warm = _timed(
        lambda: optimise_gait(
            leg, spec.options(method=base, v_ref=WARM[name], **extra), guess=(cold.impact_state, cold.theta)
        )
    )
    return cold, warm, t_cold, t_warm, []


def _fidelity(profile: profiles.Profile, n_stance: int, n_flight: int, contact: str) -> str:
    leg, g = profile.leg, profile.baseline_gait()
    s, th = g.impact_state, interior_action(profile.leg.actuation.bounds, g.theta)
    stride = leg.stride(s, th, trajectory=True)
    schedule = contact_schedule(stride) if contact == "scheduled" else None
    options = CollocationOptions(periodic=False, n_stance=n_stance, n_flight=n_flight, max_iter=300)
    nlp = GaitNLP(leg, options, schedule=schedule)
    nlp.opti.subject_to(nlp.s == s)
    nlp.opti.subject_to(nlp.u == to_unit(th))
    nlp.guess_from_stride(stride, th)
    res = nlp.solve()
    label = f"{contact} contact, mesh {n_stance}+{n_flight}"
    if not res.ok:
        return f"{label}: the boundary-value problem did not solve ({res.message})"
    diff = res.x[-1][IMPACT_INDEX] - stride.impact_state
    return (
        f"{label}: max |collocated - simulated next impact state| {np.max(np.abs(diff)):.1e} "
        f"(omega_hip {diff[2]:+.1e} rad/s, v_x {diff[4]:+.1e} m/s), stride time "
        f"{1e3 * (res.stance_time + res.flight_time):.2f} vs {1e3 * stride.stride_time:.2f} ms"
    )


def _agreement(label: str, col: Gait | str, sim: Gait | str) -> None:
    if not (isinstance(sim, Gait) and isinstance(col, Gait) and sim.ok and col.ok):
        return
    de = col.metrics["effort"] / sim.metrics["effort"] - 1
    ds = np.max(np.abs(col.impact_state - sim.impact_state))
    print(
        f"  agreement, {label} vs simulator: E_t {100 * de:+.3f} % (target within 1 %), max |s_col - s_sim| "
        f"{ds:.1e} (target 1e-6), max |lambda| {col.max_multiplier:.3f} vs {sim.max_multiplier:.3f}"
    )


def _refined(profile: profiles.Profile, sim: Gait, col: Gait, h_ground: float | None = None) -> str:
    """Both methods' gaits refined on their active faces (Newton on E_t, :func:`refine_optimum`); at
    another ground step (``h_ground``, s) each is first re-solved by the SQP on that leg."""
    leg, opts = profile.leg, profile.gait.options()
    if h_ground is not None:
        leg = leg.with_(settings=dataclasses.replace(leg.settings, h_ground=h_ground))
    ends, t = [], time.perf_counter()
    for g in (sim, col):
        s, th = g.impact_state, g.theta
        if h_ground is not None:
            con = optimise_constrained(
                leg, s, th, v_ref=opts.v_ref, constraints=opts.constraints, max_peak_bw=opts.max_peak_bw, tol=1e-10
            )
            if con.gait is None:
                return f"the SQP at h_ground {h_ground:g} s failed: {con.message}"
            s, th = con.gait.impact_state, con.gait.theta
        ends.append(
            refine_optimum(leg, s, th, v_ref=opts.v_ref, constraints=opts.constraints, max_peak_bw=opts.max_peak_bw)
        )
    step = f"h_ground {leg.settings.h_ground:g} s"
    verdicts = "; ".join(
        f"{who}: E_t {r.effort:.7f}, {r.message}, reduced-Hessian eigenvalues "
        f"{np.array2string(r.eigenvalues, precision=3)}"
        for who, r in zip(("simulator", "collocation"), ends, strict=True)
    )
    if any(r.point is None for r in ends):
        return f"refined on the face ({step}): {verdicts}"
    ds = np.max(np.abs(ends[0].point[:6] - ends[1].point[:6]))
    return (
        f"refined on the face ({step}, {time.perf_counter() - t:.1f} s): max |s_sim - s_col| {ds:.1e} "
        f"(target 1e-6); {verdicts}"
    )


def _reproducibility(profile: profiles.Profile) -> str:
    leg, g = profile.leg, profile.baseline_gait()
    scale = variable_scales(leg, g.theta)
    z = np.concatenate([g.impact_state, g.theta]) + scale * np.random.default_rng(0).normal(scale=0.01, size=12)
    res = optimise_on_simulator(leg, z[:6], leg.actuation.bounds.clip(z[6:]), v_ref=g.options.v_ref)
    d = np.concatenate([res.gait.impact_state - g.impact_state, (res.gait.theta - g.theta) / scale[6:]])
    return (
        f"simulator method re-run from its gait moved 1 %: E_t {res.effort:.4f} "
        f"({100 * (res.effort / g.metrics['effort'] - 1):+.3f} %), max |ds| {np.max(np.abs(d[:6])):.1e}, "
        f"max scaled |dtheta| {np.max(np.abs(d[6:])):.1e}"
    )


def main() -> None:
    print("== baseline optimiser: both methods, both profiles ==")
    for name in ("paper", "realisable"):
        p = profiles.load(name)
        leg, spec = p.leg, p.gait
        start = spec.start() or default_start(leg)
        leg.stride_jacobian(*start)  # build and load once
        t = time.perf_counter()
        for _ in range(3):
            leg.stride_jacobian(*start)
        jac = (time.perf_counter() - t) / 3
        print(f"[{name}] AD stride Jacobian (reference unit): {jac * 1e3:.0f} ms")
        gaits = {}
        for method in ("simulator", "collocation", "scheduled"):
            guess = None if method == "collocation" else spec.start()
            cold, warm, t_cold, t_warm, branch_lines = _method(name, leg, spec, method, guess)
            _line(f"{method} cold", cold, t_cold, jac, 10)
            _line(f"{method} warm 1.5->{WARM[name]}", warm, t_warm, jac, 1)
            if method == "scheduled" and isinstance(warm, Gait):
                c = warm.collocation
                how = (
                    f"re-solved warm in {c['iterations']} IPOPT iterations ({c['solve_time']:.2f} s), "
                    f"polished {warm.polish.get('message', '')} ({warm.polish.get('solve_time', float('nan')):.2f} s)"
                    if c.get("warm")
                    else f"the cold path: {c.get('warm_failure')}"
                )
                print(f"    warm: {how}")
                for line in branch_lines:
                    print(line)
            if method == "scheduled" and isinstance(cold, Gait) and cold.ok:
                c, pol = cold.collocation, cold.polish
                print(
                    f"    collocated E_t {c['objective']:.4f} in {c['rounds']} schedule rounds "
                    f"({c['solve_time']:.1f} s); "
                    f"the SQP polish moved s by {pol['moved_state']:.1e} and E_t by {100 * pol['moved_effort']:+.3f} % "
                    f"({pol['solve_time']:.1f} s)"
                )
            gaits[method] = cold
        sim = gaits["simulator"]
        _agreement("collocation (smoothed, its own start)", gaits["collocation"], sim)
        _agreement("scheduled collocation (the simulator's start)", gaits["scheduled"], sim)
        if isinstance(sim, Gait) and sim.ok:  # started at the simulator method's optimum: the same optimum?
            at = spec.options(method="collocation", collocation=CollocationOptions(contact="scheduled"))
            t = time.perf_counter()
            there = optimise_gait(leg, at, guess=(sim.impact_state, sim.theta))
            t_there = time.perf_counter() - t
            _line("scheduled from its gait", there, t_there, jac, 10)
            _agreement("scheduled collocation (from the simulator's optimum)", there, sim)
            col = gaits["scheduled"]
            if isinstance(col, Gait) and col.ok:  # and the simulator method from the collocation's gait
                back = optimise_gait(leg, spec.options(), guess=(col.impact_state, col.theta))
                if back.ok:
                    print(
                        "  the simulator method from the scheduled collocation's gait: "
                        f"E_t {back.metrics['effort']:.5f} "
                        f"({back.polish.get('message', '')}), max |s - s_col| "
                        f"{np.max(np.abs(back.impact_state - col.impact_state)):.1e}"
                    )
        col = gaits["scheduled"]
        if isinstance(sim, Gait) and sim.ok and isinstance(col, Gait) and col.ok:
            print("  " + _refined(p, sim, col))
            if name == "paper":  # the default step's kink at the optimum, and without it
                print("  " + _refined(p, sim, col, h_ground=1e-4))
        if p.baseline:
            if name == "paper":
                print("  " + _reproducibility(p))
            for mesh, contact in (((30, 20), "smoothed"), ((30, 20), "scheduled"), ((30, 40), "scheduled")):
                print("  collocation model fidelity at the shipped baseline, " + _fidelity(p, *mesh, contact))
