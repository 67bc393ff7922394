"""The learned-policy part of the report: how the TD3 policy was trained (the paper's Fig. 6, cold start
against warm start), how it walks over 100 strides against the baseline's open loop and LQR (the
shipped policy's targets), and its gait beside the LQR's (the paper's Fig. 7).

Inputs, each overridable: the policy (default :func:`sebic.rl.policy.load_policy`, the shipped
``sebic/data/policy.pt``), the training logs (default :func:`~sebic.report.rl_figures.load_training_logs`,
the shipped ``sebic/data/training_warm.json`` and ``training_cold.json``) and the gait (default the
shipped baseline). Whatever is missing, the section says so in the document and goes on with the rest.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from sebic.control import baseline_controllers
from sebic.control.evaluation import evaluate_controller
from sebic.optim import Gait, load_baseline
from sebic.report.comparison_figures import comparison_figures, comparison_table
from sebic.report.document import Document
from sebic.report.rl_figures import (
    DEFAULT_WINDOW,
    LOG_NAMES,
    demonstration_strides,
    episode_length,
    evaluations_figure,
    load_training_logs,
    strides_to_reach,
    training_curves_figure,
)
from sebic.rl.config import PAPER_PARAMETERS
from sebic.rl.policy import DEFAULT_POLICY, PolicyController, load_policy
from sebic.rl.training import mlp_parameter_count, parameter_count

#: Strides of the evaluation against the baselines (the targets are stated for 100).
EVAL_STRIDES = 100
#: Strides of the gait comparison (the paper's Fig. 7 uses 21): the last ones of the evaluation.
CYCLE_STRIDES = 21
#: Fraction of the maximum phase-1 episode return that :func:`strides_to_reach` is asked for.
REACH_FRACTION = 0.9


def resolve_policy(policy: PolicyController | str | Path | None) -> tuple[PolicyController | None, str]:
    """``(controller, where it came from)``; ``(None, why not)`` if no policy could be loaded.

    ``policy``: a loaded controller, a path to a ``.pt`` saved by :meth:`PolicyController.save`, or
    None for the shipped default.
    """
    if isinstance(policy, PolicyController):
        return policy, "given to the report"
    where = f"`{policy}`" if policy is not None else f"the shipped `sebic/data/{DEFAULT_POLICY}`"
    try:
        return load_policy(policy), where
    except Exception as exc:  # a missing file, or torch/SB3's many errors on one that is not a policy
        return None, f"{where} could not be loaded ({type(exc).__name__}: {exc})"


def network_size(policy: PolicyController | None, logs: Mapping[str, Mapping[str, Any]]) -> int | None:
    """Trainable parameters of the actor and twin critics: of ``policy`` if given, else from a log."""
    if policy is not None:
        return parameter_count(SimpleNamespace(policy=policy.policy))
    for log in logs.values():
        if log.get("parameters") is not None:
            return int(log["parameters"])
    return None


def _fmt(v: Any, fmt: str = ".3g") -> str:
    if v is None:
        return "-"
    if isinstance(v, float) and not math.isfinite(v):
        return "n/a"
    return f"{v:{fmt}}" if isinstance(v, int | float) and not isinstance(v, bool) else str(v)


def _network_text(policy: PolicyController | None, logs: Mapping[str, Mapping[str, Any]]) -> str:
    n = network_size(policy, logs)
    arch = None
    for log in logs.values():
        arch = log.get("config", {}).get("net_arch")
        if arch:
            break
    if policy is not None:
        net = getattr(policy.policy, "net_args", {}).get("net_arch", arch)
        arch = net.get("pi", arch) if isinstance(net, dict) else net
    if n is None:
        return "Network size: unknown (no policy and no training log)."
    text = f"Network: {n:,} trainable parameters in the actor and the twin critics"
    if arch:
        actor = mlp_parameter_count(6, arch, 6)
        critic = mlp_parameter_count(12, arch, 1)
        text += (
            f" (hidden layers {list(arch)}; actor {actor:,}, each critic {critic:,}; actor plus one critic "
            f"{actor + critic:,})"
        )
    return (
        text + f", against the paper's about {PAPER_PARAMETERS:,}, which does not say what it counted; "
        "the input normalisation has no trainable parameters."
    )


def _warm_start_text(log: Mapping[str, Any]) -> str:
    ws = log.get("warm_start")
    if not ws:
        return "The warm-start run has no warm-start report."
    d, c, k = ws.get("demonstrations", {}), ws.get("clone", {}), ws.get("critic", {})
    return (
        "Warm start (from the baseline's LQR stride feedback, `sebic.rl.warm_start`): "
        f"{_fmt(d.get('strides'), ',d')} demonstration strides with exploration noise "
        f"({_fmt(d.get('episodes'), 'd')} episodes, {_fmt(d.get('terminations'), 'd')} of them terminated early, "
        f"{_fmt(d.get('seconds'), '.0f')} s) into the replay buffer; the actor cloned on them in "
        f"{_fmt(c.get('steps'), ',d')} steps (validation MSE {_fmt(c.get('val_mse'), '.2e')} on the scaled action, "
        f"target {'reached' if c.get('reached') else 'not reached'}); the critics fitted for "
        f"{_fmt(k.get('steps'), ',d')} steps (loss {_fmt(k.get('first_loss'), '.3g')} → "
        f"{_fmt(k.get('last_loss'), '.3g')}, {_fmt(k.get('seconds'), '.0f')} s)." + _bc_text(log)
    )


def _bc_text(log: Mapping[str, Any]) -> str:
    alpha = log.get("config", {}).get("bc_alpha")
    if alpha is None:
        return " After it, plain TD3."
    return (
        f" During the phases the actor's loss also pulls it towards the LQR's action (TD3+BC, alpha = "
        f"{float(alpha):g}, `sebic.rl.td3_bc`)."
    )


def _phases_table(logs: Mapping[str, Mapping[str, Any]]) -> str:
    lines = [
        "| run | phase | weights (w_s, w_f, w_v, w_e) | strides | stopped by | episodes | mean return, last "
        f"{DEFAULT_WINDOW} episodes | last evaluation: v [m/s], return/stride | time [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, log in logs.items():
        for p in log["phases"]:
            eps = p.get("episodes", [])
            last = float(np.mean([ep["return"] for ep in eps[-DEFAULT_WINDOW:]])) if eps else math.nan
            evs = p.get("evaluations", [])
            ev = (
                f"{_fmt(evs[-1].get('mean_velocity'), '.3f')}, {_fmt(evs[-1].get('mean_return'), '.3f')}"
                if evs
                else "-"
            )
            w = ", ".join(f"{x:g}" for x in p["weights"])
            lines.append(
                f"| {LOG_NAMES.get(name, name)} | {p['phase']} | ({w}) | {p['strides']:,} | "
                f"{'plateau' if p['plateau'] else 'cap'} | {len(eps)} | {_fmt(last, '.2f')} | {ev} | "
                f"{_fmt(p.get('seconds'), '.0f')} |"
            )
    return "\n".join(lines)


def reach_table(
    logs: Mapping[str, Mapping[str, Any]], window: int = DEFAULT_WINDOW, fraction: float = REACH_FRACTION
) -> str:
    """Markdown: cold against warm start (one column per log): strides to reach ``fraction`` of the maximum
    phase-1 return (moving mean over ``window`` episodes), demonstrations, totals and timings."""
    cols = {name: strides_to_reach(log, None, window, fraction=fraction) for name, log in logs.items()}
    head = "| | " + " | ".join(LOG_NAMES.get(n, n) for n in logs) + " |"
    lines = [head, "|---|" + "---|" * len(logs)]

    def row(label: str, cells: list[str]) -> None:
        lines.append(f"| {label} | " + " | ".join(cells) + " |")

    row("threshold (phase-1 episode return)", [f"{r.threshold:g} of {r.max_return:g}" for r in cols.values()])
    row(
        "agent strides to reach it",
        ["not reached" if r.agent_strides is None else f"{r.agent_strides:,}" for r in cols.values()],
    )
    row("demonstration strides before them", [f"{r.demo_strides:,}" for r in cols.values()])
    row("total strides to reach it", ["not reached" if r.total is None else f"{r.total:,}" for r in cols.values()])
    row("agent strides, all phases", [f"{sum(int(p['strides']) for p in log['phases']):,}" for log in logs.values()])
    row("wall time [s]", [_fmt(log.get("seconds"), ".0f") for log in logs.values()])
    share = [log.get("sim_share") for log in logs.values()]
    row("share of time simulating", ["-" if v is None else _fmt(100 * float(v), ".0f") + " %" for v in share])
    return "\n".join(lines)


def add_training_part(
    doc: Document,
    logs: Mapping[str, Mapping[str, Any]],
    policy: PolicyController | None,
    expected: tuple[str, ...] = tuple(LOG_NAMES),
    tag: str = "",
) -> None:
    """The training subsection: network size, warm start, phases, Fig. 6, cold against warm (``expected``:
    the shipped logs looked for; ``tag``: suffix of the figure names)."""
    doc.add("### Training")
    doc.add(_network_text(policy, logs))
    missing = [f"`sebic/data/training_{n}.json` ({LOG_NAMES.get(n, n)})" for n in expected if n not in logs]
    if missing:
        doc.add(
            f"**Missing training log{'s' if len(missing) > 1 else ''}:** {', '.join(missing)} "
            f"{'are' if len(missing) > 1 else 'is'} not shipped, so "
            f"{'the training is not shown.' if not logs else 'only the other run is shown.'}"
        )
    if not logs:
        return
    if "warm" in logs:
        doc.add(_warm_start_text(logs["warm"]))
    first = next(iter(logs.values()))
    doc.add(
        "Three phases with the paper's Table 2 weights, one agent and one replay buffer (re-weighted at each "
        f"change); episodes of at most {episode_length(first)} strides; a phase stops on a plateau of the mean "
        "return or at its cap. Strides are the agent's (one env step of one sub-env); a warm start's "
        "demonstration strides come before its stride 0.\n\n" + _phases_table(logs)
    )
    demo = {n: demonstration_strides(log) for n, log in logs.items()}
    note = "; ".join(
        f"the {LOG_NAMES.get(n, n)} also used {d:,} demonstration strides before stride 0" for n, d in demo.items() if d
    )
    doc.figure(
        training_curves_figure(logs),
        f"rl_training_curves{tag}",
        "Training (cf. the paper's Fig. 6): episode return, R_v and R_e per stride (unweighted terms; phase 1 "
        f"weighs R_v and R_e by 0) against agent strides; dashed: phase changes{'; ' + note if note else ''}.",
    )
    doc.figure(
        evaluations_figure(logs),
        f"rl_evaluations{tag}",
        "Periodic evaluations of the deterministic policy during training: mean return per stride under "
        "the phase's weights, and mean velocity (dotted: v_ref).",
    )
    if len(logs) < 2:
        return
    doc.add(
        f"#### Cold against warm start\n\nStrides until the mean return of {DEFAULT_WINDOW} consecutive phase-1 "
        f"episodes first reaches {REACH_FRACTION:.0%} of the maximum (3 per stride: R_s = 2 and R_f = 1).\n\n"
        + reach_table(logs)
    )


def _targets_table(evaluations: Mapping[str, Any]) -> str:
    names = list(evaluations)
    targets = {n: ev.targets() for n, ev in evaluations.items()}
    keys = list(next(iter(targets.values())))
    lines = ["| target | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for key in keys:
        lines.append(f"| {key} | " + " | ".join("yes" if targets[n][key] else "**no**" for n in names) + " |")
    return "\n".join(lines)


def add_rl_section(
    doc: Document,
    policy: PolicyController | str | Path | None = None,
    logs: Mapping[str, Mapping[str, Any]] | None = None,
    gait: Gait | None = None,
    *,
    eval_strides: int = EVAL_STRIDES,
    cycle_strides: int = CYCLE_STRIDES,
    profile: str | None = None,
    evaluations: Mapping[str, Any] | None = None,
    expected_logs: tuple[str, ...] = tuple(LOG_NAMES),
    where: str | None = None,
) -> dict[str, float]:
    """Append the learned-policy section; returns timings (s): ``training``, ``evaluation``, ``comparison``.

    ``policy``: a controller, a path to one, or None (the shipped policy); ``logs``: name (``warm``,
    ``cold``) -> training log, or None (the shipped logs); ``gait``: the baseline (default the shipped
    one), the start of every evaluation and the source of the open loop and LQR. ``eval_strides``
    strides are run per controller; the gait comparison uses the last ``cycle_strides`` of them.
    ``profile``: the section is that profile's (its name in the heading and the figure names);
    ``evaluations``: precomputed evaluations by controller name (open loop, LQR, the policy) to use
    instead of running them; ``expected_logs``: the shipped training logs looked for; ``where``: where
    the policy came from, for the text.
    """
    timings: dict[str, float] = {}
    t = time.perf_counter()
    gait = gait or load_baseline()
    controller, found = resolve_policy(policy)
    where = where or found
    logs = load_training_logs() if logs is None else dict(logs)
    tag = "" if profile is None else f"_{profile}"
    doc.add(
        f"## The learned policy (TD3){'' if profile is None else ': ' + profile + ' profile'}\n\n"
        "One decision per stride: at each touchdown the policy maps the impact state to the six pulse "
        "parameters, as the paper's event-based controller does (`sebic.rl`: a Gymnasium env whose step is one "
        "stride, three-phase TD3 with stable-baselines3)."
    )
    if controller is None:
        doc.add(
            f"**No trained policy:** {where}. The evaluation against the baselines and the gait comparison "
            "are left out; train one with `sebic train` (or build the report with `--retrain`)."
        )
    else:
        meta = controller.meta
        picked = ""
        if "phase" in meta and "end" in meta:
            picked = f" It is the best-evaluated policy of phase {meta['phase']}, at agent stride {meta['end']:,}."
        doc.add(f"Policy: {where}.{picked}")
    add_training_part(doc, logs, controller, expected_logs, tag)
    timings["training"] = time.perf_counter() - t
    if controller is None:
        return timings

    t = time.perf_counter()
    if evaluations is None or controller.name not in evaluations:
        evaluations = {
            name: evaluate_controller(c, eval_strides, gait=gait, v_ref=gait.options.v_ref)
            for name, c in {**baseline_controllers(gait), controller.name: controller}.items()
        }
    eval_strides = evaluations[controller.name].requested
    ev = evaluations[controller.name]
    v_ref = gait.options.v_ref
    verdict = "meets all of them" if all(ev.targets().values()) else "**does not meet all of them**"
    end = "" if ev.survived else f" The policy's run ended after {ev.strides} strides ({ev.termination})."
    doc.add(
        f"### Evaluation over {eval_strides} strides\n\n"
        f"Each controller from the baseline's fixed point, without noise, for {eval_strides} strides "
        "(`sebic.control.evaluation.evaluate_controller`, the training env's metrics and reward terms; R_t under the "
        f"phase-3 weights; mean velocity is hip travel over time; v_ref = {v_ref:g} m/s). The targets: no "
        f"termination, mean velocity within 5 % of v_ref, R_s = 2 on every stride. The policy {verdict}.{end}\n\n"
        + _targets_table(evaluations)
        + "\n\n"
        + comparison_table(evaluations)
    )
    timings["evaluation"] = time.perf_counter() - t

    t = time.perf_counter()
    runs = {name: evaluations[name].trajectories(gait, last=cycle_strides) for name in ("LQR", controller.name)}
    runs = {name: strides for name, strides in runs.items() if strides}
    if len(runs) < 2:
        doc.add("### Gait: baseline against the policy\n\nNo comparison: the policy took no stride.")
        timings["comparison"] = time.perf_counter() - t
        return timings
    n = min(len(s) for s in runs.values())
    doc.add(
        "### Gait: baseline against the policy\n\n"
        f"The last {n} strides of each evaluation above (cf. the paper's Fig. 7, 21 strides of its policy), "
        f"re-simulated with trajectories; the gait cycle runs from a touchdown (0 %) to the next (100 %)."
    )
    captions = {
        "limit_cycles": "Hip and knee limit cycles (angle against angular velocity; ▼ touchdown).",
        "foot_path": "The foot relative to the hip, touchdown and toe-off marked.",
        "joint_cycle": "Hip and knee angles over the gait cycle, mean ± std (grey: stance, dashed: mean toe-off).",
        "grf_cycle": "Ground reaction force / BW over the gait cycle, mean ± std (grey: stance)"
        + (
            f"; with the {gait.leg.actuation.model} actuation the pulses act at the contact as a force from the "
            "ground, so this is ground force plus pulses, the force the peak GRF and friction demand above are "
            "taken from."
            if gait.leg.actuation.pulse_on_contact
            else "."
        ),
    }
    on_contact = gait.leg.actuation.pulse_on_contact
    for name, fig in comparison_figures(runs, gait.leg.body_weight, pulse_on_contact=on_contact).items():
        prefix = "" if profile is None else f"{profile} profile, "
        doc.figure(
            fig,
            f"rl_{name}{tag}",
            f"{prefix}{' against '.join(runs)}: {captions[name][0].lower()}{captions[name][1:]}",
        )
    timings["comparison"] = time.perf_counter() - t
    return timings
