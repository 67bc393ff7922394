"""Merging seed studies: two halves of a shipped study give back the study itself."""

from __future__ import annotations

import copy
import json
from importlib.resources import files

import pytest
from typer.testing import CliRunner

from sebic.analysis.seed_merge import merge_studies
from sebic.cli import app
from sebic.report.seed_section import _remeasured

runner = CliRunner()


def _shipped(name: str) -> dict:
    return json.loads(files("sebic.data").joinpath(name).read_text())


def _part(study: dict, seeds: list[int]) -> dict:
    out = copy.deepcopy(study)
    out["seeds"] = seeds
    out["summaries"] = [s for s in study["summaries"] if s["seed"] in seeds]
    out["survival"] = {k: v for k, v in study["survival"].items() if int(k) in seeds}
    if "robustness" in study:
        out["robustness"] = {k: v for k, v in study["robustness"].items() if int(k) in seeds}
    return out


@pytest.mark.parametrize("name", ["seeds_realisable_plain.json", "seeds_paper_cold.json"])
def test_two_halves_merge_into_the_whole_study(name: str) -> None:
    """With every seed's robustness record (the realisable plain study) and with the survival rate alone (the older
    paper cold-start study), the merged statistics equal those train_seeds and with_survival wrote."""
    whole = _shipped(name)
    seeds = whole["seeds"]
    first, second = _part(whole, seeds[2:]), _part(whole, seeds[:2])  # out of order on purpose
    merged = merge_studies(first, second)
    assert merged["seeds"] == seeds and merged["summaries"] == whole["summaries"]
    assert merged["statistics"] == whole["statistics"]
    assert merged["survival"] == whole["survival"]
    assert ("robustness" in merged) == ("robustness" in whole)
    assert merged["merged"] == [seeds[2:], seeds[:2]]
    if "remeasured" in whole:  # the merge names the same re-measured seeds as the whole
        assert merged["remeasured_seeds"] == whole.get("remeasured_seeds", seeds)
        assert _remeasured(merged) == _remeasured(whole)
    # a field added since a study was trained reads as its default: the same configuration
    older = {**second, "config": {k: v for k, v in second["config"].items() if k != "updates_per_step"}}
    assert merge_studies(first, older)["statistics"] == whole["statistics"]


def test_studies_of_other_configurations_or_shared_seeds_are_refused(tmp_path) -> None:
    whole = _shipped("seeds_paper_cold.json")
    a, b = _part(whole, [0, 1]), _part(whole, [2, 3])
    with pytest.raises(ValueError, match=r"both studies hold seed\(s\) \[1\]"):
        merge_studies(a, _part(whole, [1, 2]))
    for key, value in (("profile", "realisable"), ("phases", [1, 2]), ("survival_protocol", "quick")):
        with pytest.raises(ValueError, match=f"the studies differ in {key}"):
            merge_studies(a, {**b, key: value})
    with pytest.raises(ValueError, match=r"the studies differ in config: fields \['batch_size'\]"):
        merge_studies(a, {**b, "config": {**b["config"], "batch_size": 512}})  # reads as another config
    with pytest.raises(ValueError, match="the studies differ in baseline_return"):
        merge_studies(a, {**b, "baseline_return": b["baseline_return"] + 1e-6})
    incomplete = r"the second study is not a seed study with survival: missing \['survival_protocol'\]"
    with pytest.raises(ValueError, match=incomplete):
        merge_studies(a, {k: v for k, v in b.items() if k != "survival_protocol"})
    # a re-measured study merged with one trained after the correction: the report names its seeds
    fresh = {k: v for k, v in b.items() if k != "remeasured"}
    mixed = merge_studies(a, fresh)
    assert mixed["remeasured_seeds"] == [0, 1] and "seeds 0, 1 trained while" in _remeasured(mixed)
    assert "remeasured" not in merge_studies({k: v for k, v in a.items() if k != "remeasured"}, fresh)
    # the command: the merged file, or exit 2 naming the problem and nothing written
    (tmp_path / "a.json").write_text(json.dumps(a))
    (tmp_path / "b.json").write_text(json.dumps(b))
    (tmp_path / "c.json").write_text(json.dumps(_part(whole, [1, 2])))
    out = tmp_path / "merged.json"
    bad = runner.invoke(app, ["merge-seeds", str(tmp_path / "a.json"), str(tmp_path / "c.json"), "--out", str(out)])
    assert bad.exit_code == 2 and "both studies hold seed(s) [1]" in bad.output and not out.exists()
    ok = runner.invoke(app, ["merge-seeds", str(tmp_path / "a.json"), str(tmp_path / "b.json"), "--out", str(out)])
    assert ok.exit_code == 0, ok.output
    assert json.loads(out.read_text()) == json.loads(json.dumps(merge_studies(a, b)))
