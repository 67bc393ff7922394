"""The report's sections over shipped studies: the frontier, the robustness verdict, the basins."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from sebic import profiles
from sebic.optim.frontier import COLUMNS, GaitFrontier
from sebic.report.basin_section import add_basin_section
from sebic.report.document import Document
from sebic.report.frontier_section import add_frontier_section
from sebic.report.robustness_section import controller_scores, robustness_verdict
from sebic.report.shipped import load_basins


def row(branch: int, cap: float, peak: float | None, effort: float = math.nan, message: str = "ok") -> dict:
    if peak is None:
        return {
            **dict.fromkeys(COLUMNS, math.nan),
            "branch": branch,
            "max_peak_bw": cap,
            "ok": False,
            "message": message,
        }
    return {
        "branch": branch,
        "max_peak_bw": cap,
        "ok": True,
        "effort": effort,
        "peak_ground_bw": peak,
        "stance_fraction": 0.5,
        "bearing_fraction": 0.45,
        "ground_friction": 0.8,
        "max_multiplier": 1.1,
        "touchdown_foot_vy": -3.0,
        "message": message,
    }


def test_frontier_section_states_the_front_the_lowest_peak_and_what_stopped_it(tmp_path: Path) -> None:
    rows = (
        row(0, 22.0, 22.0, 18.0),
        row(0, 20.0, 20.0, 18.5),
        row(0, 18.0, None, message="ground friction demand 0.9000 above 0.8"),
        row(1, 22.0, 21.5, 25.0),  # dominated by branch 0's 20 BW gait
        row(1, 18.0, 18.0, 26.0),
    )
    frontier = GaitFrontier("realisable", 1.5, rows, 12.0)
    gait = profiles.load("realisable").baseline_gait()
    doc = Document(tmp_path, "t")
    add_frontier_section(doc, {"paper": (None, gait, ()), "realisable": (frontier, gait, ())})
    md = doc.markdown()
    assert "Not shipped for the paper profile" in md and "### paper profile" not in md
    assert "The lowest peak reached: **18.00 BW** (branch 1, E_t 26.00 N s/m" in md
    assert "Branch 0 stops at the cap 18.00 BW: ground friction demand 0.9000 above 0.8." in md
    assert "Branch 1 solved every cap asked." in md
    front = [ln for ln in md.splitlines() if ln.startswith(("| 0 |", "| 1 |"))]
    assert [ln.split(" | ")[2] for ln in front] == ["18.00", "20.00", "22.00"]  # the Pareto front, by peak
    assert set(doc.figures) == {"frontier_realisable"}


def test_codesigned_frontier_shows_each_design_beside_the_fixed_one(tmp_path: Path) -> None:
    fixed = GaitFrontier("realisable", 1.5, (row(0, 9.0, 9.0, 48.5),), 10.0)
    designs = [{"k_knee": 22.0, "b_knee": 0.0}, {"k_knee": 20.0, "b_knee": 0.0}]
    rows = (
        {**row(0, 8.0, 8.0, 8.4), "passive": designs[0]},
        {**row(0, 6.0, 6.0, 9.1), "passive": designs[1]},
        row(0, 4.0, None, message="stance fraction 0.2990 outside [0.3, 0.6]"),
    )
    codesign = GaitFrontier("realisable", 1.5, rows, 30.0)
    gait = profiles.load("realisable").baseline_gait()
    doc = Document(tmp_path, "t")
    add_frontier_section(doc, {"realisable": (fixed, gait, (codesign,))})
    md = doc.markdown()
    assert "Its lowest peak: **6.00 BW** at E_t 9.10 N s/m" in md
    assert "against 9.00 BW at E_t 48.50 with the fixed design" in md
    assert "Its branch 0 stops at the cap 4.00 BW: stance fraction 0.2990 outside [0.3, 0.6]." in md
    table = [ln for ln in md.splitlines() if ln.startswith("| 6.0 |") or ln.startswith("| fixed design |")]
    # only the parameters that moved, in their units' order, then the stability bound's verdict (the
    # default gait meets it; a row without a gait has none)
    assert table[0].endswith(f"| {gait.leg.passive.k_knee:.3g} | {gait.leg.passive.b_knee:.3g} | yes |")
    assert table[1].endswith("| 20 | 0 | - |")
    bounded = dataclasses.replace(
        codesign, setup={"free_passive": ["k_knee", "b_knee"], "min_damping": 0.5, "recovery": {"radius": 0.5}}
    )
    doc = Document(tmp_path, "t2")
    add_frontier_section(doc, {"realisable": (fixed, gait, (codesign, bounded))})
    md = doc.markdown()
    assert "**Springs and dampers co-designed** (`sebic frontier --codesign ...`" in md
    assert (
        "**Springs and dampers co-designed, dampers >= 0.5 N m s/rad, returning from 0.5 STATE_SCALE pushes** "
        "(`sebic frontier --codesign ... --min-damping 0.5 --recovery 0.5`" in md
    )


def case(name: str, vanishing: bool, survived: bool, recovery: int | None) -> SimpleNamespace:
    return SimpleNamespace(
        controller=name, push=SimpleNamespace(vanishing=vanishing), survived=survived, recovery=recovery
    )


def test_robustness_verdict_names_the_controller_that_recovers_most() -> None:
    cases = [
        case("LQR", True, True, 5),
        case("LQR", True, False, None),
        case("LQR", False, True, None),
        case("RL", True, True, 8),
        case("RL", True, True, 9),
        case("RL", False, False, None),
    ]
    results = SimpleNamespace(cases=cases, sweep=None, controllers=("LQR", "RL"), quick=True)
    scores = {s.controller: s for s in controller_scores(results)}
    assert (scores["LQR"].recovered, scores["LQR"].survived, scores["LQR"].vanishing) == (1, 2, 2)
    assert (scores["RL"].recovered, scores["RL"].survived, scores["RL"].pushes) == (2, 2, 3)
    text = robustness_verdict("x", results, {"LQR": 17.95, "RL": 19.3})
    assert text.startswith("**Verdict, x profile** (quick protocol")
    assert "RL recovers from the most pushes, 2 of 2, and survives 2 of 3, at a nominal E_t of 19.30 N s/m" in text
    assert "LQR recovers from 1 of 2 vanishing pushes and survives 2 of 3 (nominal E_t 17.95 N s/m)" in text
    with_mu = robustness_verdict("x", results, {"LQR": 17.95, "RL": 19.3}, {"LQR": 0.8, "RL": 0.9})
    assert "at a nominal E_t of 19.30 N s/m, ground friction demand 0.90 (its undisturbed run" in with_mu
    assert "(nominal E_t 17.95 N s/m, ground friction demand 0.80)" in with_mu


def test_basin_section_per_profile(tmp_path: Path) -> None:
    shipped = load_basins("paper")
    doc = Document(tmp_path, "t")
    add_basin_section(doc, {"paper": shipped, "realisable": None})
    md = doc.markdown()
    assert "**Not shipped:** `sebic/data/basins_realisable.json`" in md
    lqr = next(ln for ln in md.splitlines() if ln.startswith("| LQR |"))
    assert lqr.split(" | ")[1] == f"{100 * shipped.share('LQR'):.1f} %"
    assert set(doc.figures) == {"basins_shares_paper", "basins_rays_paper"}


def test_speed_tracking_section_runs_the_shipped_speed_policy_beside_the_gain_schedule(tmp_path: Path) -> None:
    from sebic.report.speed_tracking_section import add_speed_tracking_section, seed_results

    doc = Document(out_dir=tmp_path, title="t")
    profile_list = {name: profiles.load(name) for name in profiles.available()}
    add_speed_tracking_section(doc, profile_list)
    text = "\n".join(doc.blocks)
    shipped = [p for p in profile_list.values() if p.speed_policy]
    assert shipped, "a speed-conditioned policy is shipped for the realisable profile"
    for prof in shipped:
        assert f"speed_tracking_{prof.name}" in doc.figures
        rows = [line for line in text.splitlines() if line.startswith("| gain schedule |")]
        assert [line.split("|")[2].strip() for line in rows] == ["1.00", "1.80", "1.20"]
        assert rows[0].split("|")[3].strip() == "0"  # the schedule starts on its own 1.0 m/s gait
        seeds = seed_results(prof.name)
        assert len(seeds) >= 2 and all(run["speeds"] == [1.0, 1.8, 1.2] for run in seeds.values())
        plain = seed_results(prof.name, "plain_")  # the configuration without the residual, beside it
        assert sorted(plain) == sorted(seeds)
        assert "For comparison, the speed-conditioned training with the library's learner, without the residual" in text
        wide = seed_results(prof.name, "residual025_")  # the residual of 0.25, shipped before
        assert sorted(wide) == sorted(seeds) and "For comparison, the residual of 0.25" in text
        assert text.count("| seed | 1 m/s: settle") == 3
    assert "No speed-conditioned policy is shipped for: paper" in text


def test_the_codesigned_leg_is_compared_push_by_push_with_the_fixed_design(tmp_path: Path) -> None:
    """The shipped co-designed gait's study beside the profile's: one row per leg and controller, each
    with as many cells as the header, the outcomes read from the studies."""
    from sebic.report.codesign_robustness import add_codesign_robustness
    from sebic.report.shipped import load_gait_robustness, load_robustness

    gait = profiles.load("realisable").baseline_gait()
    own, other = load_robustness("realisable"), load_gait_robustness("realisable")
    doc = Document(tmp_path, "t")
    add_codesign_robustness(doc, "realisable", (own, gait), other)
    md = doc.markdown()
    table = [ln for ln in md.splitlines() if ln.startswith("|")]
    assert len(table) == 2 + 2 * 2 and len({ln.count("|") for ln in table}) == 1
    lqr = next(ln for ln in table if ln.startswith("| co-designed | LQR |"))
    case = other[0].case("LQR", "pulse_100bw_0.1s", 1)
    assert f"| recovers in {case.recovery} |" in lqr
    assert next(ln for ln in table if ln.startswith("| fixed design (baseline) | LQR |")).split(" | ")[5] == "falls"
    assert "sebic/data/codesign_realisable_robust.json" in md


def test_what_limits_the_lookahead_is_read_per_target() -> None:
    from sebic.analysis.robustness_targets import TargetScore
    from sebic.report.oracle_section import limit_of

    def score(blind: bool, told: bool) -> TargetScore:
        return TargetScore("t", {"lookahead": "", "oracle": ""}, {"lookahead": blind, "oracle": told}, None)

    got = [limit_of(score(b, t)) for b, t in ((True, True), (True, False), (False, True), (False, False))]
    assert got == ["met", "met", "information", "not information"]

    def planned(blind: bool, told: bool, plan: bool) -> TargetScore:
        met = {"lookahead": blind, "oracle": told, "planner": plan}
        return TargetScore("t", dict.fromkeys(met, ""), met, None)

    cases = ((True, False, False), (False, True, False), (False, False, True), (False, False, False))
    assert [limit_of(planned(*c)) for c in cases] == ["met", "information", "search", "bounds"]


def test_a_push_aware_study_without_the_oracle_is_refused() -> None:
    import pytest

    from sebic.report.oracle_section import oracle_markdown
    from sebic.report.shipped import load_robustness

    with pytest.raises(ValueError, match="push-aware study has no oracle"):
        oracle_markdown("realisable", load_robustness("realisable"))  # lookahead, but no oracle


def test_the_shipped_push_aware_study_separates_knowledge_from_bounds(tmp_path: Path) -> None:
    """Realisable: the lookahead falls under the 60 % BW, 0.4 s forward pulse and the same search told the
    push returns within 7 strides, so that row reads "what it knows"; every row's cells are the study's."""
    from sebic.report.oracle_section import add_oracle_robustness, push_targets
    from sebic.report.shipped import load_oracle_robustness

    results = load_oracle_robustness("realisable")
    assert not results.case("lookahead", "pulse_60bw_0.4s", 1).survived
    told = results.case("oracle", "pulse_60bw_0.4s", 1)
    assert told.survived and told.recovery is not None and told.recovery <= 7
    doc = Document(tmp_path, "t")
    add_oracle_robustness(doc, "realisable", results)
    table = [ln for ln in doc.markdown().splitlines() if ln.startswith("|")]
    assert len(table) == 2 + 3 and len({ln.count("|") for ln in table}) == 1
    for line, score in zip(table[2:], push_targets(results), strict=True):
        assert line.startswith(f"| {score.target} | {score.values['lookahead']}")
        assert score.values["oracle"] in line
    row = next(ln for ln in table if ln.startswith("| 60 % BW"))
    assert row.endswith("| what it knows |")


def test_the_capped_gait_is_compared_with_the_baseline_and_scored_on_the_targets(tmp_path: Path) -> None:
    """The shipped study of the realisable gait capped at 23.5 BW beside the baseline's: the lookahead falls
    under the forward 60 % BW pulse on the baseline and recovers on the capped gait, and on it it meets every
    robustness target (the study's own scores)."""
    from sebic.analysis.robustness_targets import target_scores
    from sebic.report.codesign_robustness import add_capped_robustness
    from sebic.report.robustness_section import every_target_sentence
    from sebic.report.shipped import load_gait_robustness, load_robustness

    gait = profiles.load("realisable").baseline_gait()
    own, capped = load_robustness("realisable"), load_gait_robustness("realisable", "capped robustness")
    results, cp_gait = capped
    assert cp_gait.options.max_peak_bw == 23.5 and results.gait == "gait_realisable_capped.json"
    doc = Document(tmp_path, "t")
    add_capped_robustness(doc, "realisable", (own, gait), capped)
    md = doc.markdown()
    table = [ln for ln in md.splitlines() if ln.startswith("|")]
    assert len(table) == 2 + 2 * len(results.controllers) and len({ln.count("|") for ln in table}) == 1
    rows = [ln.split(" | ") for ln in table[2:]]
    cells = {r[0][2:]: r for r in rows if r[1] == "lookahead"}
    assert cells["baseline"][6] == "falls"  # +x 60 % BW, 0.4 s
    assert cells["peak <= 23.5 BW"][6] == f"recovers in {results.case('lookahead', 'pulse_60bw_0.4s', 1).recovery}"
    assert "+0.07 %" in md and "sebic optimise --max-peak-bw 23.5" in md
    scores = target_scores(results)
    assert all(score.met["lookahead"] for score in scores)
    sentence = every_target_sentence(scores, results.controllers, "the capped gait")
    assert sentence == "On the capped gait, lookahead meets every one of the 6 targets."
    assert every_target_sentence(target_scores(own), own.controllers, "the baseline") == (
        "On the baseline, no controller meets every target."
    )


def _lqr_as_lookahead(shipped, sampling, idx, **changes):  # (BasinResults, BasinSampling, indices) -> BasinResults
    """A one-controller study on ``sampling``: the shipped LQR's outcomes at ``idx``, named lookahead."""
    lqr = shipped.controller("LQR")
    picked = dataclasses.replace(
        lqr,
        name="lookahead",
        outcomes=tuple(lqr.outcomes[i] for i in idx),
        return_strides=tuple(lqr.return_strides[i] for i in idx),
    )
    return dataclasses.replace(shipped, sampling=sampling, controllers=(picked,), **changes)


def test_basin_comparison_puts_other_studies_beside_the_shipped_set(tmp_path: Path) -> None:
    from sebic.analysis.basins import BasinSampling
    from sebic.report.basin_section import comparison_table, widest_basin

    shipped = load_basins("realisable")
    keep = [i for i, k in enumerate(shipped.sampling.radius_index) if k < 2]  # one shell of 1 and one of 2
    sampling = BasinSampling(samples=len(keep), radii=shipped.sampling.radii[:2], seed=shipped.sampling.seed)
    smaller = _lqr_as_lookahead(shipped, sampling, keep, drawn=shipped.drawn[:2], gait="gait_realisable_capped.json")
    table = comparison_table({"shipped set": shipped, "capped": smaller}).splitlines()
    assert "r = 1" not in table[0]  # the radii differ: overall shares only
    row = next(ln for ln in table if "| lookahead |" in ln)
    assert row.split(" | ")[1:5] == [
        "`gait_realisable_capped.json`",
        "lookahead",
        str(len(keep)),
        f"{100 * smaller.share('lookahead'):.1f} %",
    ]
    assert len(table) == 2 + len(shipped.names) + 1
    best = max(shipped.names, key=shipped.share)
    assert widest_basin({"shipped set": shipped}).startswith(f"The widest basin here is the {best}'s on the baseline")
    doc = Document(tmp_path, "t")
    add_basin_section(doc, {"realisable": shipped}, {"realisable": {"capped": smaller}})
    assert "#### realisable profile: the lookahead and the capped gait" in doc.markdown()


def test_a_smaller_study_of_the_same_gait_is_paired_with_the_shipped_set() -> None:
    """A study of the first 40 touchdowns of each shell (same seed, radii, gait): the shipped set's share on
    them is the mean of its outcomes there, and the section says so; another gait is not paired."""
    from sebic.analysis.basins import BasinSampling
    from sebic.report.basin_section import _paired_sentence, paired_shares

    shipped = load_basins("realisable")
    sampling = BasinSampling(samples=40 * len(shipped.sampling.radii), radii=shipped.sampling.radii, seed=0)
    idx = sampling.indices_in(shipped.sampling)
    smaller = _lqr_as_lookahead(shipped, sampling, idx)
    paired = paired_shares(shipped, smaller)
    assert paired is not None and set(paired) == set(shipped.names)
    assert paired["LQR"] == smaller.share("lookahead")
    assert paired["RL"] == sum(shipped.controller("RL").returned[i] for i in idx) / len(idx)
    assert f"LQR {100 * paired['LQR']:.1f} %" in _paired_sentence(shipped, "lookahead", smaller)
    moved = dataclasses.replace(smaller, s_star=tuple(np.asarray(smaller.s_star) + 1e-3))
    assert paired_shares(shipped, moved) is None
