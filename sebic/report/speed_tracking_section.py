"""One policy for many speeds: the speed-conditioned policy against the gain-scheduled baseline,
tracking the schedule 1.0 -> 1.8 -> 1.2 m/s (:mod:`sebic.control.speed_tracking`), run at build time
from the shipped policy and speed family (about a second per profile)."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from importlib.resources import files
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from sebic import profiles
from sebic.analysis.profile_controllers import profile_controllers
from sebic.control.speed_tracking import (
    DEFAULT_SCHEDULE,
    ScheduledFeedback,
    SpeedTracking,
    segment_cells,
    track_speeds,
)
from sebic.optim.gain_schedule import GainSchedule, load_speed_family
from sebic.report.document import Document


def speed_tracking_figure(runs: list[SpeedTracking], max_friction: float, title: str) -> Figure:
    """Three panels against the stride: mean forward velocity with ``v_ref`` and its 5 % band, E_t
    with the family's optimum at each stride's speed, and the ground friction demand with its limit."""
    fig = Figure(figsize=(10, 7.5))
    ax_v, ax_e, ax_f = fig.subplots(3, 1, sharex=True)
    ref = runs[0]
    k = np.arange(1, len(ref.v_ref) + 1)
    ax_v.step(k, ref.v_ref, where="mid", color="0.3", lw=1, label="v_ref")
    ax_v.fill_between(k, ref.v_ref * (1 - ref.tolerance), ref.v_ref * (1 + ref.tolerance), step="mid", color="0.85")
    optimum = np.repeat(ref.optimum, ref.strides_per_speed)[: len(k)]
    ax_e.step(k, optimum, where="mid", color="0.3", lw=1, ls="--", label="family optimum")
    for i, run in enumerate(runs):
        n = np.arange(1, len(run.velocity) + 1)
        ax_v.plot(n, run.velocity, marker="o", ms=3, color=f"C{i}", label=run.controller)
        ax_e.plot(n, run.effort, marker="o", ms=3, color=f"C{i}", label=run.controller)
        ax_f.plot(n, run.ground_friction, marker="o", ms=3, color=f"C{i}", label=run.controller)
    if math.isfinite(max_friction):
        ax_f.axhline(max_friction, color="C3", lw=0.8, ls="--", label=f"limit {max_friction:g}")
    ax_v.set_ylabel("mean forward velocity [m/s]")
    ax_e.set_ylabel("E_t [N s/m]")
    ax_f.set_ylabel("ground friction demand [-]")
    ax_f.set_xlabel("stride")
    for ax in (ax_v, ax_e, ax_f):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def tracking_rows(runs: list[SpeedTracking]) -> list[str]:
    """Markdown rows: per controller and segment, the settle strides, final speed, E_t against the optimum."""
    rows = [
        "| controller | v_ref (m/s) | strides to settle (within 5 %) | final v (m/s) | E_t settled (N s/m) "
        "| family optimum | ratio | max ground friction |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for run in runs:
        for seg in run.segments():
            rows.append(f"| {run.controller} | " + " | ".join(segment_cells(seg)) + " |")
    return rows


#: Per-seed tracking results shipped beside the policy (``make speed-policy``: ``sebic evaluate --out``);
#: ``kind`` is ``""`` for the shipped configuration's seeds, else one of :data:`SEED_KINDS`.
SEED_FILES = "speed_tracking_{profile}_{kind}seed"
#: The other configurations whose seeds are shipped (``make speed-policy``): file kind -> what it is.
SEED_KINDS: dict[str, str] = {
    "residual025_": "the residual of 0.25 shipped before, with the library's learner and 20,000 demonstrations "
    "(`examples/train_speed_residual.toml`)",
    "plain_": "the speed-conditioned training with the library's learner, without the residual and with the "
    "paper's speed term: the networks choose the pulses themselves (`examples/train_speed_conditioned.toml`)",
}


def seed_results(profile: str, kind: str = "") -> dict[int, dict[str, Any]]:
    """The shipped per-seed tracking files of ``profile`` and configuration ``kind`` (seed -> the
    policy's run, as ``sebic evaluate --vref-schedule --out`` writes it), by seed."""
    out = {}
    prefix = SEED_FILES.format(profile=profile, kind=kind)
    for entry in files("sebic.data").iterdir():
        if entry.name.startswith(prefix) and entry.name.endswith(".json"):
            seed = int(entry.name[len(prefix) : -len(".json")])
            out[seed] = json.loads(entry.read_text())["runs"][0]
    return dict(sorted(out.items()))


def seed_rows(results: Mapping[int, Mapping[str, Any]]) -> list[str]:
    """Markdown rows: per seed, strides to settle, the final speed and the E_t ratio at each speed, and
    whether every stride ran."""
    speeds = next(iter(results.values()))["speeds"]
    head = " | ".join(f"{v:g} m/s: settle / final v / E_t ratio" for v in speeds)
    rows = [f"| seed | {head} | max ground friction | every stride ran |", "|---" * (len(speeds) + 3) + "|"]
    for seed, run in results.items():
        cells = []
        for seg in run["segments"]:
            settle = "never" if seg["settle"] is None else str(seg["settle"])
            ratio = seg["effort_ratio"]
            cells.append(f"{settle} / {_f(seg['final_velocity'], 2)} / {_f(ratio, 3)}")
        friction = max(seg["peak_ground_friction"] for seg in run["segments"])
        rows.append(f"| {seed} | {' | '.join(cells)} | {_f(friction, 3)} | {_ran(run)} |")
    return rows


def _ran(run: Mapping[str, Any]) -> str:
    if not run["termination"]:
        return "yes"
    return f"no: {run['termination']} after {len(run['velocity'])} ok strides"


def _f(value: float, digits: int) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def _profile_runs(prof: profiles.Profile) -> tuple[list[SpeedTracking], tuple[float, float]]:
    gait = prof.baseline_gait()
    policy = profile_controllers(prof, ["rl-speed"], gait)[0]
    low, high = (float(v) for v in policy.meta["v_ref_range"])
    schedule = GainSchedule.from_family(load_speed_family(prof.name), prof.leg, low, high)
    runs = [
        track_speeds(c, DEFAULT_SCHEDULE, schedule=schedule, leg=prof.leg)
        for c in (policy, ScheduledFeedback(schedule))
    ]
    return runs, (low, high)


def add_speed_tracking_section(doc: Document, profile_list: Mapping[str, profiles.Profile]) -> dict[str, Any]:
    """The speed-tracking section: for each profile that ships a speed-conditioned policy, its run and
    the gain schedule's over :data:`~sebic.control.speed_tracking.DEFAULT_SCHEDULE` (figure, table)."""
    t = time.perf_counter()
    doc.add(
        "## One policy for many speeds\n\n"
        "A speed-conditioned policy sees the reference speed v_ref beside the impact state; it is trained over a "
        "range of speeds, each episode's v_ref drawn uniformly (`sebic train --vref-range 0.8,2.0`), warm-started "
        "and anchored (TD3+BC) by the *gain-scheduled baseline*: the speed family's optimal gait nearest v_ref "
        "with its LQR stride feedback. The shipped one is a *residual* policy (`--residual 0.1`, "
        "`examples/train_speed_residual_small.toml`, the realisable default's learner and warm start): its "
        "action corrects the gain schedule's scaled action by at most 0.1 instead of replacing it, and its "
        "speed term R_v has a unit of 0.25 m/s instead of the paper's 1 m/s. Both track 1.0 -> 1.8 -> 1.2 m/s, "
        "20 strides each, from the family's gait at 1.0 m/s "
        "(`sebic evaluate --profile PROFILE --vref-schedule 1.0,1.8,1.2`). *Strides to settle*: "
        "strides after the change until the stride's mean forward velocity is within 5 % of v_ref for the rest "
        "of the segment; *E_t settled*: its mean over those strides, against the family's optimum at that speed."
    )
    shipped = [p for p in profile_list.values() if p.speed_policy]
    for prof in shipped:
        try:
            runs, (low, high) = _profile_runs(prof)
        except Exception as exc:  # noqa: BLE001 - a missing family or an unreadable policy is reported
            doc.add(f"Profile `{prof.name}`: the speed tracking could not run ({type(exc).__name__}: {exc}).")
            continue
        ended = [f"{r.controller} ended by {r.termination}" for r in runs if not r.completed]
        doc.figure(
            speed_tracking_figure(runs, prof.gait.max_friction, f"{prof.name}: tracking 1.0 -> 1.8 -> 1.2 m/s"),
            f"speed_tracking_{prof.name}",
            f"Profile `{prof.name}`: the speed-conditioned policy (`sebic/data/{prof.speed_policy}`, trained over "
            f"{low:g}-{high:g} m/s) and the gain-scheduled baseline tracking 1.0 -> 1.8 -> 1.2 m/s; grey band: "
            "within 5 % of v_ref; dashed: the speed family's optimal E_t.",
        )
        doc.add(
            f"Profile `{prof.name}` ({'; '.join(ended) if ended else 'both ran every stride'}):\n\n"
            + "\n".join(tracking_rows(runs))
        )
        seeds = seed_results(prof.name)
        if seeds:
            doc.add(
                "Every trained seed of the same configuration "
                f"(`sebic/data/{SEED_FILES.format(profile=prof.name, kind='')}N.json`, `make speed-policy`), the "
                "same schedule:\n\n" + "\n".join(seed_rows(seeds))
            )
        for kind, what in SEED_KINDS.items():
            other = seed_results(prof.name, kind)
            if other:
                doc.add(
                    f"For comparison, {what}; tracking in "
                    f"`sebic/data/{SEED_FILES.format(profile=prof.name, kind=kind)}N.json`:\n\n"
                    + "\n".join(seed_rows(other))
                )
    others = [p.name for p in profile_list.values() if not p.speed_policy]
    if others:
        doc.add(f"No speed-conditioned policy is shipped for: {', '.join(others)}.")
    return {"speed tracking": time.perf_counter() - t}
