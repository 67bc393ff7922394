"""What limits the lookahead: the same search told the push, in the report's robustness section.

Reads the shipped cases-only study ``sebic/data/robustness_PROFILE_oracle.json`` (``sebic robustness
--controllers lookahead,oracle --cases-only``): the paper's three pushes both ways on the sampled
lookahead and on :class:`~sebic.control.lookahead.PushAwareLookahead`, the same candidates and
cost-to-go with the push in its predictions. The oracle is not a controller a robot could run; it
separates two limits. A target the oracle meets and the lookahead misses is limited by what the
lookahead knows (a stride controller sees the touchdown state, not the push); a target both miss is
not limited by knowledge: by the actions the bounds admit or by the search itself (it samples
candidates and looks two strides ahead, so missing is not a proof that no action sequence exists).
"""

from __future__ import annotations

from sebic.analysis.robustness import RobustnessResults
from sebic.analysis.robustness_targets import CONSTANT_TARGET, RECOVERY_TARGETS, TargetScore, target_scores
from sebic.report.document import Document

#: The compared controllers, as the study names them; the planner is optional.
BLIND, TOLD, PLANNER = "lookahead", "oracle", "planner"


def push_targets(results: RobustnessResults) -> list[TargetScore]:
    """The targets measured on the paper's pushes (the two recoveries, the constant push) of ``results``."""
    names = {t for t, _, _ in RECOVERY_TARGETS} | {CONSTANT_TARGET}
    return [s for s in target_scores(results) if s.target in names]


def limit_of(score: TargetScore) -> str:
    """What limits the lookahead on one target: ``met`` (it meets it), ``information`` (the oracle
    meets it), ``search`` (only the planner, which plans the whole recovery, meets it: the oracle's
    sampled two-stride search limits it), ``bounds`` (the planner was run and misses too: as far as a
    local plan shows, the bounds) or ``not information`` (no planner: the bounds or the search)."""
    if score.met[BLIND]:
        return "met"
    if score.met[TOLD]:
        return "information"
    if PLANNER not in score.met:
        return "not information"
    return "search" if score.met[PLANNER] else "bounds"


def oracle_markdown(profile: str, results: RobustnessResults) -> str:
    """Markdown: per target, the lookahead's and the oracle's measures (``+x / -x``) and what limits the
    lookahead; then a sentence naming the targets of each kind."""
    missing = [n for n in (BLIND, TOLD) if n not in results.controllers]
    if missing:
        raise ValueError(
            f"the {profile} profile's push-aware study has no {', '.join(missing)} (it holds "
            f"{', '.join(results.controllers)})"
        )
    scores = push_targets(results)
    label = {
        "met": "met by the lookahead",
        "information": "what it knows",
        "search": "its search",
        "bounds": "the bounds (a local plan misses too)",
        "not information": "the bounds or the search",
    }
    shown = (BLIND, TOLD, PLANNER) if PLANNER in results.controllers else (BLIND, TOLD)
    heads = ["lookahead", "oracle (told the push)", "planner (told the push, plans the recovery)"][: len(shown)]
    lines = [
        "| target | " + " | ".join(heads) + " | what limits the lookahead |",
        "|---|" + "---|" * (len(shown) + 1),
    ]
    for s in scores:
        cells = [f"{s.values[n]}{' ✓' if s.met[n] else ''}" for n in shown]
        lines.append(f"| {s.target} | " + " | ".join(cells) + f" | {label[limit_of(s)]} |")
    kinds = {
        k: [s.target.split(":")[0] for s in scores if limit_of(s) == k]
        for k in ("information", "search", "bounds", "not information")
    }
    verdict = []
    if kinds["information"]:
        verdict.append(
            f"told the push, the same search meets {', '.join(kinds['information'])}: there the lookahead is "
            "limited by what a stride controller knows, not by the action bounds"
        )
    if kinds["search"]:
        verdict.append(
            f"only the planner meets {', '.join(kinds['search'])}: an action sequence within the bounds "
            "exists, and the oracle's sampled two-stride search does not find it"
        )
    if kinds["bounds"]:
        verdict.append(
            f"nothing meets {', '.join(kinds['bounds'])}, not even a plan of the whole recovery: as far as "
            "a local plan from a few starts shows, the action bounds limit it (evidence, not a proof)"
        )
    if kinds["not information"]:
        verdict.append(
            f"neither meets {', '.join(kinds['not information'])}: knowing the push is not enough there, so the "
            "action bounds or the search (its sampled candidates, its two-stride prediction) limit it"
        )
    if not verdict:
        verdict.append("the lookahead meets every one of these targets itself")
    return "\n".join(lines) + f"\n\nOn the {profile} profile, " + "; ".join(verdict) + "."


def add_oracle_robustness(doc: Document, profile: str, results: RobustnessResults) -> None:
    """A subsection: the lookahead against the same search told the push (module docstring)."""
    doc.add(
        f"#### What limits the lookahead ({profile} profile)\n\n"
        f"`sebic/data/robustness_{profile}_oracle.json` (`sebic robustness --controllers lookahead,oracle "
        "--cases-only`, the same protocol): the lookahead beside the oracle, the same candidates and cost-to-go "
        "with the push and the run's clock in its predictions (at every touchdown before the push ends it "
        "searches; afterwards it is the lookahead). No robot controller knows the push; the oracle only "
        "separates what the lookahead lacks in knowledge from what the bounds deny. Measures as in the "
        "targets table above."
        + (
            " The planner (`planner`, `sebic.control.recovery_planner`) is the oracle that, at the first "
            "touchdown of a vanishing push, plans the actions of the whole recovery at once (back on the gait "
            "by the 7th touchdown for three touchdowns, by beam search and bounded least squares under the push) "
            "and then replays them; under the constant push it plans again each time a plan runs out."
            if PLANNER in results.controllers
            else ""
        )
        + "\n\n"
        + oracle_markdown(profile, results)
    )


__all__ = ["add_oracle_robustness", "limit_of", "oracle_markdown", "push_targets"]
