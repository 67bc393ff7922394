"""The basins part of the report: from which perturbed touchdowns each controller returns, per profile,
read from the shipped studies (``sebic/data/basins_PROFILE.json``, ``make basins``)."""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np

from sebic.analysis.basins import BasinResults
from sebic.report.basin_figures import ray_figure, share_figure
from sebic.report.document import Document


def share_table(results: BasinResults) -> str:
    """Markdown: share returned (%) per controller, overall and per radius, with the admissible share."""
    radii = results.sampling.radii
    lines = [
        "| controller | overall | " + " | ".join(f"r = {r:g}" for r in radii) + " |",
        "|---|---|" + "---|" * len(radii),
        "| (admissible draws) | | " + " | ".join(f"{100 * a:.0f} %" for a in results.admissible_share) + " |",
    ]
    for name in results.names:
        by_r = results.shares_by_radius(name)
        lines.append(
            f"| {name} | {100 * results.share(name):.1f} % | " + " | ".join(f"{100 * v:.0f} %" for v in by_r) + " |"
        )
    return "\n".join(lines)


def comparison_table(studies: Mapping[str, BasinResults]) -> str:
    """Markdown: every controller of ``studies`` (label -> results, at least one) on one table, with
    its gait, its touchdowns and its share returned overall and per radius (per radius only when all
    the studies share their radii)."""
    if not studies:
        raise ValueError("comparison_table needs at least one study")
    radii = {r.sampling.radii for r in studies.values()}
    shells = next(iter(radii)) if len(radii) == 1 else ()
    lines = [
        "| study | gait | controller | touchdowns | overall | " + " | ".join(f"r = {r:g}" for r in shells) + " |",
        "|---|---|---|---|---|" + "---|" * len(shells),
    ]
    for label, results in studies.items():
        gait = f"`{results.gait}`" if results.gait else "baseline"
        for name in results.names:
            by_r = results.shares_by_radius(name) if shells else []
            lines.append(
                f"| {label} | {gait} | {name} | {results.sampling.samples} | {100 * results.share(name):.1f} % | "
                + " | ".join(f"{100 * v:.0f} %" for v in by_r)
                + " |"
            )
    return "\n".join(lines)


def paired_shares(results: BasinResults, smaller: BasinResults) -> dict[str, float] | None:
    """The share each controller of ``results`` returned from on ``smaller``'s touchdowns, the first of
    each of its shells (:meth:`~sebic.analysis.basins.BasinSampling.indices_in`), when both studies are of
    one gait with the same seed and radii; None when they are not paired."""
    if results.s_star != smaller.s_star:
        return None
    try:
        idx = smaller.sampling.indices_in(results.sampling)
    except ValueError:
        return None
    return {name: float(np.mean(results.controller(name).returned[idx])) for name in results.names}


def widest_basin(studies: Mapping[str, BasinResults]) -> str:
    """One sentence: the controller (and gait) of ``studies`` that returns from the largest share."""
    rows = [(r.share(n), n, r) for r in studies.values() for n in r.names]
    share, name, results = max(rows, key=lambda row: row[0])
    gait = f"the gait `{results.gait}`" if results.gait else "the baseline"
    return (
        f"The widest basin here is the {name}'s on {gait}: it returns from {100 * share:.1f} % of "
        f"{results.sampling.samples} perturbed touchdowns."
    )


def _paired_sentence(results: BasinResults, label: str, smaller: BasinResults) -> str:
    paired = paired_shares(results, smaller)
    if paired is None or smaller.sampling.samples == results.sampling.samples:
        return ""
    shares = ", ".join(f"{name} {100 * v:.1f} %" for name, v in paired.items())
    return (
        f" On the same {smaller.sampling.samples} touchdowns as the {label} study (the first of each shell), "
        f"the shipped set's controllers return from: {shares}."
    )


def add_basin_section(
    doc: Document,
    studies: Mapping[str, BasinResults | None],
    more: Mapping[str, Mapping[str, BasinResults]] | None = None,
) -> dict[str, float]:
    """Append the basins section: per profile (``studies``; None: not shipped) the share-returned table,
    the share-by-radius figure and the radii along the impact-state axes; then, where ``more``
    (profile -> label -> results) holds studies beside the shipped set, all of them on one table."""
    t = time.perf_counter()
    first = next((r for r in studies.values() if r is not None), None)
    intro = (
        "## Basins of attraction\n\n"
        "From which perturbed touchdowns around each profile's fixed point each controller returns to its "
        "undisturbed gait (`sebic.analysis.basins`, read from the shipped `sebic/data/basins_PROFILE.json`; "
        "`make basins` regenerates them). Perturbations are drawn on shells of a radius in STATE_SCALE units "
        "(0.05 rad, 0.5 rad/s, 0.1 m/s), only admissible touchdowns (the foot reaching the ground) kept."
    )
    if first is not None:
        c = first.criterion
        intro += (
            f" Returned: within {c.horizon} strides, {c.recovery_run} touchdowns in a row within {c.recovery_tol:g} "
            "of the undisturbed gait."
        )
    doc.add(intro)
    for profile, results in studies.items():
        if results is None:
            doc.add(f"### {profile} profile\n\n**Not shipped:** `sebic/data/basins_{profile}.json`; `make basins`.")
            continue
        doc.add(
            f"### {profile} profile\n\n{results.sampling.samples} perturbed touchdowns (seed {results.sampling.seed}); "
            "share of them each controller returned from:\n\n" + share_table(results)
        )
        doc.figure(
            share_figure(results), f"basins_shares_{profile}", f"Basins, {profile} profile: share returned by radius."
        )
        doc.figure(
            ray_figure(results),
            f"basins_rays_{profile}",
            f"Basins, {profile} profile: the largest returning radius along each impact-state axis.",
        )
        extra = dict((more or {}).get(profile, {}))
        if extra:
            together = {"shipped set": results, **extra}
            doc.add(
                f"#### {profile} profile: the lookahead and the capped gait\n\n"
                "The sampled lookahead searches its stride map at every touchdown away from the gait, so its "
                "study is costlier and uses fewer touchdowns (same seed and radii; a share of n touchdowns per "
                "shell has a standard error up to 50/sqrt(n) %). The capped gait is the profile's gait with the "
                "ground's peak force capped (`sebic optimise --max-peak-bw`).\n\n"
                + comparison_table(together)
                + "\n\n"
                + widest_basin(together)
                + "".join(_paired_sentence(results, label, r) for label, r in extra.items())
            )
    return {"basins section": time.perf_counter() - t}
