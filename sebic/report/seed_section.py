"""The multi-seed part of the report: each profile's default training over seeds, read from the
shipped ``sebic/data/seeds_PROFILE.json`` (``make seeds``): IQM and 95 % stratified-bootstrap
intervals of the final policies' metrics (:mod:`sebic.rl.seed_statistics`), the training curves
over seeds and the final metrics per seed."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

from sebic.analysis.robustness import PAPER_PUSHES
from sebic.analysis.seed_survival import ROBUSTNESS_SHARES, SPEED_TOLERANCE, shares_by_seed
from sebic.report.document import Document
from sebic.report.seed_figures import final_metrics_figure, iqm_curves_figure
from sebic.rl.seed_statistics import FINAL_METRICS, seed_statistics

#: Bootstrap resamples of the report's intervals (rliable's default).
REPORT_REPS = 50_000
#: The table's metric names (plain text: a Markdown table cell holds no ``|``).
TABLE_LABELS: dict[str, str] = {
    "mean_return": "return per stride (phase 3's weights)",
    "velocity_error": "speed error (v - v_ref) / v_ref",
    "effort": "E_t (N s/m)",
    "ground_friction_demand": "ground friction demand (ground force only)",
    "strides_to_95": "strides to 95 % of the baseline's return",
    "survival": "robustness survival rate",
    "recovery": "recovered: back on its own gait after a vanishing push",
    "sweep_survival": "pulse sweep survived",
    "sweep_recovery": "pulse sweep recovered",
    "speed_kept": f"ends within {100 * SPEED_TOLERANCE:.0f} % of v_ref after a vanishing push",
}
#: The rows of the tables, in order.
TABLE_METRICS = (*FINAL_METRICS, *ROBUSTNESS_SHARES)


def _fmt(metric: str, v: float | None) -> str:
    if v is None or not math.isfinite(v):
        return "-"
    if metric == "velocity_error":
        return f"{100 * v:+.1f} %"
    if metric in ROBUSTNESS_SHARES:
        return f"{100 * v:.0f} %"
    if metric == "strides_to_95":
        return f"{v:,.0f}"
    return f"{v:.3f}"


def survival(aggregate: Mapping[str, Any]) -> dict[int, float] | None:
    """The per-seed robustness survival rates an aggregate may hold (``survival``: seed -> rate)."""
    rates = aggregate.get("survival")
    return {int(k): float(v) for k, v in rates.items()} if rates else None


def robustness_shares(aggregate: Mapping[str, Any]) -> dict[str, dict[int, float]] | None:
    """``{share: {seed: value}}`` of the per-seed robustness records an aggregate may hold
    (``robustness``); None for a study without them (an older one has ``survival`` alone)."""
    records = aggregate.get("robustness")
    return shares_by_seed({int(k): v for k, v in records.items()}) if records else None


def _stats(aggregate: Mapping[str, Any]) -> dict[str, Any]:
    return seed_statistics(
        aggregate["summaries"], survival(aggregate), extra=robustness_shares(aggregate), reps=REPORT_REPS
    )


def seed_table(aggregate: Mapping[str, Any]) -> str:
    """Markdown: per final metric its IQM, 95 % interval and the seeds' values."""
    stats = _stats(aggregate)
    rows = ["| metric | IQM | 95 % interval | per seed |", "|---|---|---|---|"]
    for metric in TABLE_METRICS:
        e = stats.get(metric)
        if e is None:
            continue
        values = ", ".join(_fmt(metric, v) for v in e.values)
        rows.append(
            f"| {TABLE_LABELS.get(metric, metric)} | {_fmt(metric, e.iqm)} | "
            f"[{_fmt(metric, e.low)}, {_fmt(metric, e.high)}] | {values} |"
        )
    return "\n".join(rows)


#: What each seed-study variant (:data:`sebic.report.shipped.SEED_VARIANTS`) changes, and its command.
VARIANT_NOTES: dict[str, str] = {
    "plain TD3, survey gait": "the realisable profile's earlier default, which the variants from *cold start* "
    "to *slips simulated* but *push stage* change (the plain training; on the paper profile it is the "
    "default): TD3 with the library's settings (`--config examples/train_plain.toml`: 20,000 "
    "demonstration strides of the LQR, the actor cloned, phases 1-3 on 4 sub-envs with one gradient step "
    "per stride, an episode ended by a stride needing more than 0.8 of the ground's friction), "
    "warm-started from the survey gait (`--warm-start sebic/data/gait_realisable_survey.json`, E_t 25.34) "
    "instead of the baseline",
    "cold start": "the plain training from random weights (`--warm-start none`; on the realisable profile "
    "with `--config examples/train_plain.toml`): no demonstrations, no cloning, 1,000 random strides first, "
    "episodes around the profile's baseline",
    "short warm start": "the plain training from 1,000 demonstrations instead of 20,000, with phase 1 "
    "skipped when the cloned actor already scores its maximum, R_s = 2 and R_f = 1 on every stride "
    "(`--config examples/train_short_warm_start.toml`, `WarmStartConfig.skip_held_phase1`)",
    "phase 1 skipped": "the short warm start's first change alone: 20,000 demonstrations as in the plain "
    "training, "
    "phase 1 skipped when the clone holds its maximum (`--config examples/train_skip_phase1.toml`)",
    "1,000 demonstrations": "the short warm start's other change alone: 1,000 demonstrations, phase 1 "
    "trained as in the plain training (`--config examples/train_few_demonstrations.toml`)",
    "fast learner": "the plain training with 16 sub-envs and 4 gradient steps per batched step (0.25 "
    "per stride instead of 1) on batches of 512 (`--config examples/train_fast.toml`): the same strides "
    "and phases with a quarter of the updates",
    "encoded state": "the fast learner's training with the networks fed the paper's 3-D encoded impact "
    "state (`--encoder shipped`: the profile's 6-3-6 autoencoder, `sebic/data/encoder_PROFILE.pt`) instead "
    "of the 6-D normalised one; its column reads against the fast learner's",
    "push stage": "each seed of the default study above trained on by the push stage (phase 4: random hip "
    "pushes, both directions, vanishing and constant, and the recovery reward R_r towards the policy's own "
    "cycle; `sebic train --push`, `make seeds-push`); its robustness rows read against the default's, its "
    "return per stride is under phase 4's weights (R_r included) and does not compare with the others'",
    "slips simulated": "the plain training with episodes that do not end on a slip (`--config "
    "examples/train_slips_simulated.toml`: friction limit 1.0, above mu_stick = 0.9): a slip under load is "
    "simulated, the foot slides on mu_slide = 0.8, and it is reported, not punished",
    "static friction 0.8": "the slips-simulated training on a ground of static friction 0.8 (profile "
    "`realisable-mu08`, `examples/realisable_mu08.toml`: mu_stick = mu_slide = 0.8, the paper's claimed mu_s), "
    "warm-started from its baseline (`gait_realisable_mu08.json`, the realisable baseline moved by under 1e-4) "
    "instead of the survey gait: the ground cannot supply more than 0.8, so the friction limit holds by physics",
    "static friction 0.8, fast learner": "the static-friction training with the fast learner's settings (16 "
    "sub-envs, 4 gradient steps per batched step, batches of 512; `--config "
    "examples/train_fast_slips_simulated.toml`); its column reads against the static-friction one",
    "static friction 0.8, residual on the LQR": "the static-friction fast learner acting as a residual: its "
    "action corrects the baseline's LQR stride feedback by at most 0.25 in scaled units instead of replacing "
    "it (`--config examples/train_fast_residual.toml`, `sebic.rl.residual`); its column reads against the "
    "fast learner's on the same ground",
    "static friction 0.8, the default": "the realisable profile's default training (the residual on the LQR "
    "with the short warm start: 1,000 demonstrations, their targets zero corrections, and phase 1 skipped when "
    "the clone holds its maximum) on the static-friction ground (`--profile examples/realisable_mu08.toml`, "
    "which names `sebic/data/train_realisable.toml` as its training); its column reads against the residual's "
    "with 20,000 demonstrations",
    "the default, cold start": "the default trained from random weights (`--warm-start none`): the "
    "baseline's LQR is still its base, but the actor starts random, with no demonstrations and no cloning; "
    "its column reads against the default's",
    "the default, encoded state": "the default with the networks fed the paper's 3-D encoded impact state "
    "(`--encoder shipped`, the realisable encoder grown around the survey gait); the LQR base still acts on "
    "the measured 6-D state; its column reads against the default's",
    "failed R_s partial": "the default training with a failed stride scored on its partial "
    "R_s = 2 / (int f_v dt + 1) (`--config examples/train_partial_survival.toml`), the rule the shipped "
    "paper-profile policy was trained under; the default gives a failed stride R_s = 0",
}


def _cell(metric: str, e: Any, seeds: int) -> str:
    if e is None or e.n == 0:
        return "never reached" if metric == "strides_to_95" else "-"
    cell = f"{_fmt(metric, e.iqm)} [{_fmt(metric, e.low)}, {_fmt(metric, e.high)}]"
    return cell + (f" ({e.n} of {seeds} seeds reach it)" if metric == "strides_to_95" and e.n < seeds else "")


def variant_table(configurations: Mapping[str, Mapping[str, Any]]) -> str:
    """Markdown: per final metric, each configuration's IQM and 95 % interval over its seeds
    (``configurations``: label -> seeds aggregate). A seed that never reaches 95 % of the baseline's
    return is left out of that row's IQM, and the cell says how many did."""
    stats = {label: _stats(a) for label, a in configurations.items()}
    labels = list(configurations)
    rows = ["| metric | " + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]
    for metric in TABLE_METRICS:
        if all(stats[label].get(metric) is None for label in labels):
            continue
        cells = [_cell(metric, stats[label].get(metric), len(configurations[label]["summaries"])) for label in labels]
        rows.append(f"| {TABLE_LABELS.get(metric, metric)} | " + " | ".join(cells) + " |")
    if all(all("seconds" in s for s in configurations[label]["summaries"]) for label in labels):
        cells = [_minutes([s["seconds"] for s in configurations[label]["summaries"]]) for label in labels]
        rows.append("| training time per seed (min, range) | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def _table3_cell(case: Mapping[str, Any]) -> str:
    if not case["survived"]:
        return "falls"
    v = case.get("final_velocity")
    speed = "" if v is None else f", {v:.2f} m/s"
    if case.get("recovery") is not None:
        return f"{case['recovery']}{speed}"
    if PAPER_PUSHES[case["key"]][1] is None:  # no width: the non-vanishing push
        return f"walks{speed}"
    return f"not back{speed}" if case.get("settled") is None else f"elsewhere after {case['settled']}{speed}"


def table3_by_seed(aggregate: Mapping[str, Any]) -> str | None:
    """Markdown: each seed's outcome of the paper's cases (Table 3 layout, both directions):
    strides to recover (back on its own gait), *elsewhere after N* (settled on another cycle),
    *not back*, *walks* (a constant push survived) or *falls*, with the last strides' speed.
    None for a study without per-seed records."""
    records = aggregate.get("robustness")
    if not records:
        return None
    columns: list[tuple[str, str]] = []
    for r in records.values():
        for c in r["table3"]:
            if (c["key"], c["direction"]) not in columns:
                columns.append((c["key"], c["direction"]))
    if not columns:
        return None
    head = " | ".join(f"{k} {d}" for k, d in columns)
    rows = [f"| seed | {head} |", "|---" * (len(columns) + 1) + "|"]
    for seed in sorted(records, key=int):
        cases = {(c["key"], c["direction"]): c for c in records[seed]["table3"]}
        cells = [_table3_cell(cases[col]) if col in cases else "does not walk" for col in columns]
        rows.append(f"| {seed} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def _remeasured(aggregate: Mapping[str, Any]) -> str:
    """A note for a study trained before the ground friction demand counted the unloading foot's slip."""
    if not aggregate.get("remeasured"):
        return ""
    seeds = aggregate.get("remeasured_seeds")
    if seeds and sorted(seeds) != sorted(aggregate.get("seeds", [])):  # a merged study (sebic merge-seeds)
        return (
            f" (seeds {', '.join(str(s) for s in seeds)} trained while the friction termination missed the "
            "unloading foot's slip, their final policies re-measured with the corrected demand, not retrained; "
            "the other seeds trained after the correction)"
        )
    return (
        " (trained while the friction termination missed the unloading foot's slip; its final policies "
        "re-measured with the corrected demand, not retrained)"
    )


def _add_table3(doc: Document, label: str, aggregate: Mapping[str, Any]) -> None:
    table = table3_by_seed(aggregate)
    if table is not None:
        doc.add(
            f"*{label}*, the paper's pushes per seed (strides to recover; *elsewhere after N*: settled on "
            "another cycle after N strides; *not back*: neither; *walks*: a constant push survived; each "
            "with the last strides' mean speed):\n\n" + table
        )


def _seeds_label(label: str, aggregate: Mapping[str, Any]) -> str:
    """``label (seeds 0-4)`` for a study of seeds 0..4, else ``label (seeds 0, 2, 5)``."""
    seeds = sorted(int(s["seed"]) for s in aggregate["summaries"])
    contiguous = len(seeds) > 2 and seeds == list(range(seeds[0], seeds[-1] + 1))
    return f"{label} (seeds {seeds[0]}-{seeds[-1]})" if contiguous else f"{label} (seeds {', '.join(map(str, seeds))})"


def _minutes(seconds: Sequence[float]) -> str:
    low, high = min(seconds) / 60, max(seconds) / 60
    return f"{low:.1f}" if round(low, 1) == round(high, 1) else f"{low:.1f}-{high:.1f}"


def add_seed_section(
    doc: Document,
    studies: Mapping[str, Mapping[str, Any] | None],
    variants: Mapping[str, Mapping[str, Mapping[str, Any]]] | None = None,
) -> dict[str, float]:
    """Append the section: per profile (``studies``; None: not shipped) the statistics table, the
    curves over seeds and the final metrics per seed, then the default configuration against each of
    the profile's shipped ``variants`` (label -> aggregate, e.g. the cold start)."""
    t = time.perf_counter()
    doc.add(
        "## Training over seeds\n\n"
        "Each profile's default training repeated on several seeds (the realisable profile's, "
        "`sebic/data/train_realisable.toml`, is TD3 as a residual on the baseline's LQR with a short warm "
        "start and the fast learner, and its seed 0 is the shipped `policy_realisable.pt`; the paper "
        "profile's is plain TD3, and its shipped `policy.pt` is seed 0 of its *failed R_s partial* study) "
        "(`sebic train --seeds 0-4`, read from the shipped `sebic/data/seeds_PROFILE.json`; `make seeds` "
        "regenerates them; nothing is trained for the report). Per seed, the final policy is the run's "
        "`policy.pt` (phase 3's best evaluated policy), evaluated over 100 strides from the training gait's "
        "fixed point. The interquartile mean (IQM: the mean of the middle half; with 5 seeds the lowest and "
        "the highest are dropped) and its 95 % stratified-bootstrap interval are those of rliable "
        f"(Agarwal et al. 2021; {REPORT_REPS} resamples, seed 0). *Strides to 95 %* is the warm start's "
        "measure: demonstration plus agent strides until a periodic evaluation's return per stride, under "
        "phase 3's weights, reaches 95 % of the baseline LQR's (a seed that never reaches it is left out). "
        "*Survival*: the share of the robustness study's pushes (the paper's cases both ways and the pulse "
        "sweep) the seed's policy survives, around the profile's baseline. *Recovered*: the share of its "
        "vanishing pushes after which the policy returns to its own undisturbed gait (impact state within "
        "0.5 of it in the state scale's units for 3 strides); a policy that walks on at another cycle or "
        "speed has not recovered. The *pulse sweep* rows count the sweep alone (issue targets: survive "
        f">= 95 %, recover >= 90 %). *Ends within {100 * SPEED_TOLERANCE:.0f} % of v_ref*: the share of "
        "vanishing pushes after whose run the last 10 strides' mean speed is within that band of v_ref = 1.5 m/s."
    )
    for profile, aggregate in studies.items():
        if aggregate is None:
            doc.add(
                f"### {profile} profile\n\n**Not shipped:** `sebic/data/seeds_{profile}.json`; `make seeds` trains "
                "and writes it."
            )
            continue
        rows = aggregate["summaries"]
        minutes = [r["seconds"] / 60 for r in rows]
        doc.add(
            f"### {profile} profile\n\n{len(rows)} seeds ({', '.join(str(r['seed']) for r in rows)}), "
            f"{min(minutes):.0f} to {max(minutes):.0f} min of training each on this machine. Final policies:\n\n"
            + seed_table(aggregate)
        )
        _add_table3(doc, "default", aggregate)
        doc.figure(
            iqm_curves_figure({profile: aggregate}),
            f"seed_curves_{profile}",
            f"Training over seeds, {profile} profile: the periodic evaluations' IQM and 95 % band (Fig. 6 layout).",
        )
        doc.figure(
            final_metrics_figure(
                {profile: aggregate}, None if survival(aggregate) is None else {profile: survival(aggregate)}
            ),
            f"seed_finals_{profile}",
            f"Final policies over seeds, {profile} profile: IQM, 95 % interval and each seed.",
        )
        others = dict((variants or {}).get(profile) or {})
        if others:
            notes = "; ".join(
                f"*{label}*: {VARIANT_NOTES.get(label, label)}{_remeasured(a)}" for label, a in others.items()
            )
            doc.add(
                f"**{profile} profile, other configurations** ({notes}). Each column names its seeds. The "
                "training time is wall time on this 2-core machine while 3 to 6 trainings shared it, so it "
                "compares configurations only roughly. The default is "
                "the study above; the baseline return of *strides to 95 %* is each study's own "
                f"(the default's: {_fmt('mean_return', aggregate.get('baseline_return'))}"
                + "".join(
                    f", {label}'s: {_fmt('mean_return', a.get('baseline_return'))}" for label, a in others.items()
                )
                + " per stride).\n\n"
                + variant_table({_seeds_label(label, a): a for label, a in {"default": aggregate, **others}.items()})
            )
            for label, a in others.items():
                _add_table3(doc, label, a)
    return {"seed section": time.perf_counter() - t}
