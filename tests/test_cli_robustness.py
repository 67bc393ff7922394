"""``sebic robustness``: the files written, the printed summary against robustness.json, the policy
option (a path, the shipped default, its absence, ``none``) and clean failures on bad options.

The studies run in quick mode on one job. The RL policies here are real saved policy files whose actor
outputs a constant action (last layer's weights zero, its bias the action): one the baseline's own
action (it walks like the open loop), one the lowest corner of the action box (it does not walk).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import torch as th
from typer.testing import CliRunner

import sebic.analysis.robustness as robustness_module
import sebic.report.robustness_figures as figures_module
import sebic.rl.policy as policy_module
from sebic.analysis.robustness import PAPER_PUSHES, RobustnessProtocol, RobustnessResults, summary_lines
from sebic.cli import app
from sebic.optim import load_baseline
from sebic.outputs import MANIFEST
from sebic.rl.config import TrainingConfig
from sebic.rl.policy import PolicyController
from sebic.rl.training import make_model
from sebic.rl.vec_env import SebicVecEnv

BASE = ["robustness", "--quick", "--jobs", "1"]
TABLES = ("robustness.json", "table3.csv", "pulse_sweep.csv", "push_limits.csv")
FIGURES = (
    *(f"case_{key}_{way}.png" for key in PAPER_PUSHES for way in ("fwd", "bwd")),
    "pulse_sweep.png",
    "push_limits.png",
)


def invoke(*args: str | Path):
    return CliRunner().invoke(app, [*BASE, *map(str, args)])


def constant_policy(path: Path, unit: np.ndarray) -> Path:
    """Save a :class:`PolicyController` whose action is ``unit`` (6,) (scaled, in (-1, 1)) whatever the state."""
    gait = load_baseline()
    model = make_model(TrainingConfig(n_envs=1, buffer_size=100, net_arch=(8,)), SebicVecEnv(1, seed=0, gait=gait))
    last = model.policy.actor.mu[-2]
    with th.no_grad():
        last.weight.zero_()
        last.bias.copy_(th.atanh(th.as_tensor(np.clip(unit, -1 + 1e-6, 1 - 1e-6), dtype=th.float32)))
    return PolicyController(model.policy, gait.leg.actuation.bounds, meta={"note": "constant test policy"}).save(path)


@pytest.fixture(scope="module")
def walking_policy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The baseline's action as a constant policy: the open loop, up to float32 rounding."""
    gait = load_baseline()
    unit = gait.leg.actuation.bounds.to_unit(gait.theta)
    path = constant_policy(tmp_path_factory.mktemp("policy") / "walks.pt", unit)
    theta = PolicyController.load(path).actions(gait.impact_state[None, :])[0]
    np.testing.assert_allclose(theta, gait.theta, rtol=1e-5)
    return path


def written(out: Path) -> list[str]:
    """The files under ``out`` but the manifest (which lists exactly them)."""
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file() and p.name != MANIFEST)
    assert json.loads((out / MANIFEST).read_text())["files"] == files
    return files


def expected_files() -> list[str]:
    return sorted([*TABLES, *(f"figures/{name}" for name in FIGURES)])


def test_quick_baselines_write_the_files_and_print_the_saved_summary(tmp_path: Path) -> None:
    out = tmp_path / "rob"
    res = invoke("--out", out, "--policy", "none", "--quiet")
    assert res.exit_code == 0, res.output
    assert written(out) == expected_files()
    results = RobustnessResults.load(out / "robustness.json")
    assert results.quick and results.controllers == ("open-loop", "LQR")
    lines = res.stdout.splitlines()
    assert lines[:-1] == summary_lines(results)
    assert lines[-1].startswith(f"wrote {len(expected_files())} files to {out}: robustness.json, table3.csv")
    assert "note" not in res.stderr and "error" not in res.stderr
    # the summary is the saved study: one Table 3 line per controller, push and direction, in its order
    data = json.loads((out / "robustness.json").read_text())
    assert len(data["table3"]) == 2 * len(PAPER_PUSHES) * 2
    for row, line in zip(data["table3"], lines[1:], strict=False):
        assert f"{row['direction']} {row['disturbance']:<24} {row['controller']:<10} R_t {row['R_t']:+7.1f} %" in line
        assert ("survived" if row["survived"] else "FAILED") in line
    with (out / "table3.csv").open() as fh:
        table = list(csv.DictReader(fh))
    assert [(r["controller"], r["key"], r["direction"]) for r in table] == [
        (r["controller"], r["key"], r["direction"]) for r in data["table3"]
    ]
    sweep = [line for line in lines if "pulse sweep" in line]
    limits = [line for line in lines if "constant push" in line]
    assert len(sweep) == 2 and len(limits) == 4 == len(data["limits"])


def test_a_policy_file_joins_the_baselines_and_progress_prints_the_summary_once(
    tmp_path: Path, walking_policy: Path
) -> None:
    out = tmp_path / "rob"
    res = invoke("--out", out, "--policy", walking_policy)
    assert res.exit_code == 0, res.output
    assert written(out) == expected_files()
    results = RobustnessResults.load(out / "robustness.json")
    assert results.controllers == ("open-loop", "LQR", "RL")
    summary = summary_lines(results)
    lines = res.stdout.splitlines()
    assert lines[-1].startswith("wrote ")
    assert lines[:-1] == summary, "the summary is printed once, and it is the saved study's"
    # the constant policy is the open loop up to float32 rounding: the same outcomes
    for key in PAPER_PUSHES:
        for direction in (1, -1):
            rl, ol = results.case("RL", key, direction), results.case("open-loop", key, direction)
            assert rl.survived == ol.survived and rl.recovery == ol.recovery
            assert rl.change["R_t"] == pytest.approx(ol.change["R_t"], abs=0.5)


class Recorder:
    """Stands in for ``compute_robustness``: records its arguments, returns an empty study."""

    def __init__(self) -> None:
        self.calls: list[dict] = []

    def __call__(
        self, controllers, quick=False, *, gait=None, cases_only=False, n_jobs=2, scheduler=None, progress=True
    ):
        self.calls.append(
            {
                "quick": quick,
                "cases_only": cases_only,
                "n_jobs": n_jobs,
                "scheduler": scheduler,
                "names": [c.name for c in controllers],
                "progress": progress,
            }
        )
        names = tuple(c.name for c in controllers)
        return RobustnessResults(RobustnessProtocol(), 68.67, names, (), None, (), quick)


def test_the_shipped_policy_is_the_default_and_its_absence_a_note(
    tmp_path: Path, walking_policy: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    rec = Recorder()
    monkeypatch.setattr(robustness_module, "compute_robustness", rec)
    monkeypatch.setattr(figures_module, "write_figures", lambda results, out: [])
    asked: list[object] = []

    def shipped(path: object = None) -> PolicyController:
        asked.append(path)
        return PolicyController.load(walking_policy)

    monkeypatch.setattr(policy_module, "read_policy", shipped)
    res = CliRunner().invoke(
        app, ["robustness", "--out", str(tmp_path / "a"), "--jobs", "3", "--scheduler", "tcp://example:8786"]
    )
    assert res.exit_code == 0, res.output
    assert [Path(p).name for p in asked] == ["policy.pt"]  # the paper profile's shipped policy
    assert rec.calls[-1] == {
        "quick": False,
        "cases_only": False,
        "n_jobs": 3,
        "scheduler": "tcp://example:8786",
        "names": ["open-loop", "LQR", "RL"],
        "progress": True,
    }

    def missing(path: object = None) -> PolicyController:
        raise FileNotFoundError("no policy file at sebic/data/policy.pt")

    monkeypatch.setattr(policy_module, "read_policy", missing)
    res = CliRunner().invoke(app, ["robustness", "--out", str(tmp_path / "b"), "--quick"])
    assert res.exit_code == 0, res.output
    assert "note: no shipped RL policy" in res.stderr and "make policy" in res.stderr
    assert "baselines only" in res.stderr
    assert rec.calls[-1]["names"] == ["open-loop", "LQR"] and rec.calls[-1]["quick"] is True
    res = CliRunner().invoke(app, ["robustness", "--out", str(tmp_path / "c"), "--policy", "None"])
    assert res.exit_code == 0 and "note" not in res.stderr  # 'none' (any case) asks for no policy at all
    assert rec.calls[-1]["names"] == ["open-loop", "LQR"]
    res = CliRunner().invoke(
        app, ["robustness", "--out", str(tmp_path / "d"), "--policy", "none", "--controllers", " lqr, MPC "]
    )
    assert res.exit_code == 0, res.output
    assert rec.calls[-1]["names"] == ["LQR", "MPC"]
    res = CliRunner().invoke(
        app, ["robustness", "--out", str(tmp_path / "e"), "--policy", "none", "--controllers", "oracle", "--cases-only"]
    )
    assert res.exit_code == 0, res.output
    assert rec.calls[-1]["names"] == ["oracle"] and rec.calls[-1]["cases_only"] is True


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--jobs", "0"], "--jobs must be a non-zero integer"),
        (["--jobs", "two"], "Invalid value"),
        (["--scheduler", " "], "--scheduler must be an address"),
        (["--policy", "missing.pt"], "--policy missing.pt: controller file missing.pt does not exist"),
        (["--policy", "lone.pt"], "has no metadata file"),
        (["--policy", "junk.pt"], "not a readable policy file"),
        (["--frobnicate"], "No such option"),
        (["--controllers", "lqr,nope"], "--controllers: unknown controller 'nope'"),
        (["--controllers", " , "], "--controllers: no controllers given"),
        (["--controllers", "lqr,LQR"], "repeated: ['LQR']"),
    ],
)
def test_bad_options_fail_with_exit_2_and_write_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: list[str], message: str
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "lone.pt").write_bytes(b"not a policy")
    (tmp_path / "junk.pt").write_bytes(b"not a policy")
    bounds = load_baseline().leg.actuation.bounds
    meta = {"bounds": {"low": bounds.low.tolist(), "high": bounds.high.tolist()}}
    (tmp_path / "junk.json").write_text(json.dumps(meta))
    res = invoke("--out", tmp_path / "out", "--policy", "none", *args)
    assert res.exit_code == 2, res.output
    assert message in res.output
    if not message[0].isupper():  # ours, not click's usage errors
        assert res.stderr.startswith("error: ")
    assert not (tmp_path / "out").exists()


def test_a_policy_that_does_not_walk_and_an_unusable_out_fail_with_exit_2(tmp_path: Path) -> None:
    falls = constant_policy(tmp_path / "falls.pt", -np.ones(6))
    res = invoke("--out", tmp_path / "out", "--policy", falls, "--quiet")
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith("error: controller 'RL'"), res.stderr  # it stalls (or falls) undisturbed
    assert "does not walk" in res.stderr or "does not sustain locomotion" in res.stderr
    assert not (tmp_path / "out" / "robustness.json").exists()
    (tmp_path / "file").write_text("in the way")
    res = invoke("--out", tmp_path / "file", "--policy", "none", "--quiet")
    assert res.exit_code == 2 and res.stderr.startswith("error: "), res.output
