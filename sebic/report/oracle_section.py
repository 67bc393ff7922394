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

#: The compared controllers, as the study names them.
BLIND, TOLD = "lookahead", "oracle"


def push_targets(results: RobustnessResults) -> list[TargetScore]:
    """The targets measured on the paper's pushes (the two recoveries, the constant push) of ``results``."""
    names = {t for t, _, _ in RECOVERY_TARGETS} | {CONSTANT_TARGET}
    return [s for s in target_scores(results) if s.target in names]


def limit_of(score: TargetScore) -> str:
    """What limits the lookahead on one target: ``met`` (it meets it), ``information`` (only the oracle
    meets it) or ``not information`` (neither does: the bounds or the search)."""
    if score.met[BLIND]:
        return "met"
    return "information" if score.met[TOLD] else "not information"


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
        "not information": "the bounds or the search",
    }
    lines = [
        "| target | lookahead | oracle (told the push) | what limits the lookahead |",
        "|---|---|---|---|",
    ]
    for s in scores:
        cells = [f"{s.values[n]}{' ✓' if s.met[n] else ''}" for n in (BLIND, TOLD)]
        lines.append(f"| {s.target} | {cells[0]} | {cells[1]} | {label[limit_of(s)]} |")
    kinds = {
        k: [s.target.split(":")[0] for s in scores if limit_of(s) == k] for k in ("information", "not information")
    }
    verdict = []
    if kinds["information"]:
        verdict.append(
            f"told the push, the same search meets {', '.join(kinds['information'])}: there the lookahead is "
            "limited by what a stride controller knows, not by the action bounds"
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
        "targets table above.\n\n" + oracle_markdown(profile, results)
    )


__all__ = ["add_oracle_robustness", "limit_of", "oracle_markdown", "push_targets"]
