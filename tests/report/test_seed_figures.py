"""The multi-seed figures draw the statistics of sebic.rl.seed_statistics."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sebic.report.seed_figures import final_metrics_figure, iqm_curves_figure, read_seeds
from sebic.rl.seed_statistics import CURVE_METRICS, FINAL_METRICS, iqm_curve, seed_statistics


def _aggregate(offset: float) -> dict:
    metrics = dict.fromkeys(CURVE_METRICS, 0.0)
    summaries = [
        {
            "seed": s,
            "final": {**metrics, "mean_return": offset + s},
            "curve": [{"end": e, **metrics, "mean_return": offset + s + e / 10} for e in (0, 10, 20)],
        }
        for s in range(4)
    ]
    return {"profile": "paper", "seeds": list(range(4)), "summaries": summaries}


def test_the_curve_panels_draw_each_configurations_iqm(tmp_path):
    aggs = {"a": _aggregate(0.0), "b": _aggregate(5.0)}
    fig = iqm_curves_figure(aggs, metrics=("mean_return", "effort"), reps=200)
    assert len(fig.axes) == 2
    lines = [ln for ln in fig.axes[0].get_lines() if "IQM" in str(ln.get_label())]
    for line, agg in zip(lines, aggs.values(), strict=True):
        np.testing.assert_allclose(line.get_ydata(), iqm_curve(agg["summaries"], reps=200).iqm)
    path = tmp_path / "seeds.json"
    path.write_text(json.dumps(aggs["a"]))
    assert read_seeds(path)["seeds"] == [0, 1, 2, 3]
    path.write_text("[]")
    with pytest.raises(ValueError, match="summaries"):
        read_seeds(path)


def test_the_final_panels_show_the_interval_and_survival_when_given():
    aggs = {"a": _aggregate(0.0)}
    fig = final_metrics_figure(aggs, survival={"a": {s: 1.0 for s in range(4)}})
    assert len(fig.axes) == len(FINAL_METRICS) + 1
    iqm = seed_statistics(aggs["a"]["summaries"])["mean_return"].iqm
    assert fig.axes[0].get_lines()[0].get_ydata()[0] == pytest.approx(iqm) == 1.5


def test_the_seed_section_tabulates_the_iqm_and_says_what_is_missing(tmp_path):
    from sebic.report.document import Document
    from sebic.report.seed_section import add_seed_section

    agg = _aggregate(0.0)
    agg["summaries"].append(
        {**agg["summaries"][0], "seed": 4, "final": {**agg["summaries"][0]["final"], "mean_return": 100.0}}
    )
    for s in agg["summaries"]:
        s["seconds"] = 600.0 * (1 + s["seed"])
    agg["survival"] = {str(s): 0.2 * s for s in range(5)}  # as JSON keeps it
    doc = Document(out_dir=tmp_path, title="t")
    add_seed_section(doc, {"paper": agg, "realisable": None})
    text = "\n".join(b for b in doc.blocks if isinstance(b, str))
    # five seeds: the IQM drops the lowest (0) and the highest (100) return: mean of 1, 2, 3
    assert "| return per stride (phase 3's weights) | 2.000 |" in text
    assert "| robustness survival rate | 40 % |" in text and "0 %, 20 %, 40 %, 60 %, 80 %" in text
    assert "10 to 50 min of training each" in text
    assert "**Not shipped:** `sebic/data/seeds_realisable.json`" in text


def test_the_variant_table_sets_each_configuration_beside_the_default():
    from sebic.report.seed_section import variant_table

    warm, cold = _aggregate(0.0), _aggregate(10.0)
    for s in warm["summaries"]:
        s["final"]["strides_to_95"] = 20_000.0 + 1000 * s["seed"]
    for s in cold["summaries"]:  # seeds 0 and 1 never reach the target
        s["final"]["strides_to_95"] = None if s["seed"] < 2 else 50_000.0 * s["seed"]
    text = variant_table({"default (warm start)": warm, "cold start": cold})
    lines = text.splitlines()
    assert lines[0] == "| metric | default (warm start) | cold start |"
    # four seeds: the IQM is the mean of the middle two (returns 1, 2 and 11, 12)
    row = next(ln for ln in lines if ln.startswith("| return per stride"))
    assert "| 1.500 [" in row and "| 11.500 [" in row
    # strides: warm's middle two 21,000 and 22,000; cold's two finite values 100,000 and 150,000
    row = next(ln for ln in lines if ln.startswith("| strides to 95 %"))
    assert "21,500 [" in row and "125,000 [" in row and "(2 of 4 seeds reach it)" in row
    assert row.count("seeds reach it") == 1
    assert not any(ln.startswith("| training time") for ln in lines)  # no seed records its time
    for agg, minutes in ((warm, (10, 12.04, 20, 31)), (cold, (18, 18, 18, 18))):
        for s, m in zip(agg["summaries"], minutes, strict=True):
            s["seconds"] = 60.0 * m
    lines = variant_table({"default (warm start)": warm, "cold start": cold}).splitlines()
    assert lines[-1] == "| training time per seed (min, range) | 10.0-31.0 | 18.0 |"


def test_the_shipped_seed_variants_load_by_label_and_refuse_another_profile(monkeypatch):
    from sebic.report import shipped

    cold = shipped.load_seed_variants("realisable")["cold start"]
    assert cold["profile"] == "realisable" and [s["seed"] for s in cold["summaries"]] == [0, 1, 2, 3, 4]
    assert all(s["demo_strides"] == 0 for s in cold["summaries"])  # a cold start has no demonstrations
    default, plain = (
        shipped.load_seeds("realisable"),
        shipped.load_seed_variants("realisable")["plain TD3, survey gait"],
    )
    assert all(s["demo_strides"] == 1008 for s in default["summaries"])  # 1,000 on 16 sub-envs
    assert all(s["demo_strides"] == 20_000 for s in plain["summaries"])
    monkeypatch.setattr(shipped, "_read", lambda name: {"profile": "paper", "summaries": []})
    with pytest.raises(ValueError, match="seeds_realisable_plain.json belongs to profile 'paper'"):
        shipped.load_seed_variants("realisable")


def test_a_seed_variant_of_another_profile_must_record_that_profile(monkeypatch):
    """The static-friction study sits beside the realisable ones but is trained on its own profile
    (examples/realisable_mu08.toml): one recorded as the realisable profile's is refused."""
    from sebic.report import shipped

    def read(recorded: str) -> object:
        return lambda name: {"profile": recorded, "summaries": []} if name.endswith("_mu08.json") else None

    monkeypatch.setattr(shipped, "_read", read("realisable-mu08"))
    assert list(shipped.load_seed_variants("realisable")) == ["static friction 0.8"]
    monkeypatch.setattr(shipped, "_read", read("realisable"))
    refused = "seeds_realisable_mu08.json belongs to profile 'realisable', not to 'realisable-mu08'"
    with pytest.raises(ValueError, match=refused):
        shipped.load_seed_variants("realisable")


def test_seed_0_of_the_partial_rule_study_is_the_shipped_paper_policy():
    """policy.pt was trained under the partial failed-stride R_s: that study's seed 0 ends on it."""
    from sebic.report import shipped

    partial = shipped.load_seed_variants("paper")["failed R_s partial"]
    assert partial["config"]["env"]["failed_survival"] == "partial"
    seed0 = next(s for s in partial["summaries"] if s["seed"] == 0)["final"]
    policy = json.loads(shipped.data_file("policy.json").read_text())
    assert (seed0["phase"], seed0["end"]) == (policy["phase"], policy["end"])
    for key in ("mean_velocity", "effort", "friction_demand", "mean_return"):
        assert seed0[key] == policy["evaluation"][key]


def test_the_shipped_realisable_recipes_are_the_configurations_they_are_labelled():
    """short: 1,000 demonstrations, phase 1 skipped on every seed and the measure at the demonstrations;
    fast: 16 sub-envs, 4 updates per batched step, batch 512; encoded: the fast learner fed the shipped encoder."""
    from sebic.report import shipped

    variants = shipped.load_seed_variants("realisable")
    short, fast = variants["short warm start"], variants["fast learner"]
    assert short["config"]["warm_start"]["demo_strides"] == 1000 and short["config"]["warm_start"]["skip_held_phase1"]
    for s in short["summaries"]:
        assert s["demo_strides"] == 1000 and s["phases"][0] == {"phase": 1, "strides": 0, "plateau": False}
        first = s["curve"][0]  # the clone's evaluation, the one of the skipped phase 1
        assert first["phase"] == 1 and first["end"] == 0 and first["mean_return"] == pytest.approx(3.0, abs=1e-9)
        reached = next(e for e in s["curve"] if e["phase3_return"] >= 0.95 * short["baseline_return"])
        assert s["final"]["strides_to_95"] == 1000 + reached["end"]
    assert (fast["config"]["n_envs"], fast["config"]["updates_per_step"], fast["config"]["batch_size"]) == (16, 4, 512)
    if "encoded state" in variants:
        encoded = variants["encoded state"]
        assert encoded["config"]["encoder"].endswith("encoder_realisable.pt")
        assert {k: encoded["config"][k] for k in ("n_envs", "updates_per_step", "batch_size")} == {
            "n_envs": 16,
            "updates_per_step": 4,
            "batch_size": 512,
        }


def test_the_realisable_residual_reaches_the_measure_at_once_and_only_its_warm_start_keeps_the_gait():
    """``seeds_realisable.json`` and ``seeds_realisable_residual_cold.json``: the realisable profile's
    default training, a residual on the LQR, warm (1,008 demonstrations) and from random weights. The
    LQR base earns 95 % of the baseline's return before any learning, so the measure (recomputed from
    each curve) is the demonstrations warm and 0 cold, and the plain cold start
    (``seeds_realisable_cold.json``, same baseline) needs more than the warm residual on every seed, or
    never gets there. What the warm start buys is the end: more seeds meet the training targets, at a
    lower E_t."""
    from sebic import profiles
    from sebic.report import shipped
    from sebic.rl.config import TrainingConfig
    from sebic.rl.seed_statistics import strides_to_return

    variants = shipped.load_seed_variants("realisable")
    warm, cold = shipped.load_seeds("realisable"), variants["the default, cold start"]
    plain = variants["cold start"]
    assert TrainingConfig.from_dict(warm["config"]) == TrainingConfig.default_for(profiles.load("realisable"))
    assert warm["config"]["env"]["residual"] == 0.25 and cold["config"]["warm_start"] is None
    assert {k: v for k, v in warm["config"].items() if k != "warm_start"} == {
        k: v for k, v in cold["config"].items() if k != "warm_start"
    }
    assert warm["baseline_return"] == cold["baseline_return"] == plain["baseline_return"]
    target = 0.95 * warm["baseline_return"]
    measure = {}
    for name, study in (("warm", warm), ("cold", cold), ("plain", plain)):
        measure[name] = [strides_to_return(s, target) for s in study["summaries"]]
        assert [s["final"]["strides_to_95"] for s in study["summaries"]] == [
            None if np.isinf(n) else n for n in measure[name]
        ]
    assert measure["warm"] == [s["demo_strides"] for s in warm["summaries"]] == [1008] * 5
    assert measure["cold"] == [0.0] * 5
    assert min(measure["plain"]) > max(measure["warm"])
    met = {
        n: sum(all(s["final"]["targets"].values()) for s in v["summaries"]) for n, v in (("warm", warm), ("cold", cold))
    }
    assert met["warm"] == 5 > met["cold"]
    effort = {n: np.median([s["final"]["effort"] for s in v["summaries"]]) for n, v in (("warm", warm), ("cold", cold))}
    assert effort["warm"] < effort["cold"]


def test_the_encoded_default_is_the_default_fed_the_shipped_encoder_and_keeps_the_training_targets():
    """``seeds_realisable_encoded_residual.json``: the default's config but for the encoder (the shipped
    realisable one). As a residual the 3-D code costs nothing measurable: every seed meets the three
    training targets, within 2 % of v_ref, and its E_t is within 1 % of the 6-D default's median."""
    from sebic.report import shipped

    default = shipped.load_seeds("realisable")
    encoded = shipped.load_seed_variants("realisable")["the default, encoded state"]
    assert encoded["config"]["encoder"].endswith("encoder_realisable.pt") and default["config"]["encoder"] is None
    assert {k: v for k, v in encoded["config"].items() if k != "encoder"} == {
        k: v for k, v in default["config"].items() if k != "encoder"
    }
    finals = [s["final"] for s in encoded["summaries"]]
    assert [s["seed"] for s in encoded["summaries"]] == [0, 1, 2, 3, 4]
    assert all(all(f["targets"].values()) and abs(f["velocity_error"]) < 0.02 for f in finals)
    median = np.median([s["final"]["effort"] for s in default["summaries"]])
    assert all(abs(f["effort"] / median - 1) < 0.01 for f in finals)
