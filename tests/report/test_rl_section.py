"""The report's learned-policy part: training-log arithmetic, cycle averaging, figures, the section.

The section is built from tiny warm and cold runs trained here (about 10 s each); the shipped
policy and logs are made to look missing by pointing package-data lookups at an empty folder.
"""

from __future__ import annotations

import contextlib
import math
import re
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from sebic.control import baseline_controllers
from sebic.control.evaluation import evaluate_controller
from sebic.optim import load_baseline
from sebic.report import comparison_figures as cf
from sebic.report import rl_figures as rf
from sebic.report.document import Document
from sebic.report.rl_section import add_rl_section, reach_table
from tests.rl.conftest import tiny_config

FIGURES = {"rl_training_curves", "rl_evaluations", "rl_limit_cycles", "rl_foot_path", "rl_joint_cycle", "rl_grf_cycle"}


def synthetic_log(
    returns: list[float], *, episode: int = 10, demos: int | None = 500, phase2: list[float] = ()
) -> dict[str, Any]:
    """A training log whose phase-1 episode ``i`` ends at agent stride ``100 + 10 i``."""

    def eps(phase: int, values: list[float], first: int) -> list[dict[str, float]]:
        return [
            {
                "phase": phase,
                "end": first + 10 * i,
                "return": r,
                "length": episode,
                "R_s": 0.0,
                "R_f": 0.0,
                "R_v": 0.0,
                "R_e": 0.0,
            }
            for i, r in enumerate(values)
        ]

    p1 = eps(1, returns, 100)
    end1 = 100 + 10 * len(returns)
    phases = [
        {
            "phase": 1,
            "weights": [1, 1, 0, 0],
            "strides": end1,
            "plateau": False,
            "episodes": p1,
            "checkpoints": [],
            "evaluations": [],
            "seconds": 1.0,
        }
    ]
    if phase2:
        phases.append(
            {
                "phase": 2,
                "weights": [1, 0, 1, 1],
                "strides": 10 * len(phase2),
                "plateau": True,
                "episodes": eps(2, list(phase2), end1 + 10),
                "checkpoints": [],
                "evaluations": [],
                "seconds": 1.0,
            }
        )
    warm = None if demos is None else {"demonstrations": {"strides": demos}}
    return {
        "phases": phases,
        "warm_start": warm,
        "config": {"env": {"max_strides": episode}},
        "seconds": 2.0,
        "sim_share": 0.5,
        "parameters": 1000,
    }


# ---- training-log arithmetic ---------------------------------------------------------------------------


def test_strides_to_reach_finds_the_first_full_window() -> None:
    # max return 3 x 10 = 30, threshold 27; windows of 3: 20, 26.7, 26.7, 26.7, 29.3 -> episodes 4..6
    log = synthetic_log([0, 30, 30, 20, 30, 30, 28, 30], phase2=[30] * 5)
    r = rf.strides_to_reach(log, window=3)
    assert (r.threshold, r.max_return, r.window) == (27.0, 30.0, 3)
    assert r.agent_strides == 160  # the end of episode 6
    assert r.demo_strides == 500 and r.total == 660
    assert r.reached == pytest.approx(88 / 3)


def test_strides_to_reach_counts_equality_only_full_windows_and_never() -> None:
    log = synthetic_log([30, 0, 27, 27, 27], demos=None)
    assert rf.strides_to_reach(log, window=3).agent_strides == 140  # mean exactly 27 at episodes 2..4
    assert rf.strides_to_reach(log, window=1).agent_strides == 100  # a single episode is a full window of 1
    never = rf.strides_to_reach(log, threshold=29.0, window=3)
    assert never.agent_strides is None and never.total is None and math.isnan(never.reached)
    assert never.demo_strides == 0
    short = rf.strides_to_reach(synthetic_log([30, 30]), window=3)  # fewer episodes than the window
    assert short.agent_strides is None
    with pytest.raises(ValueError, match="window"):
        rf.strides_to_reach(log, window=0)


def test_moving_average_is_trailing_with_partial_start() -> None:
    np.testing.assert_allclose(rf.moving_average([1, 2, 3, 4, 5], 2), [1, 1.5, 2.5, 3.5, 4.5])
    np.testing.assert_allclose(rf.moving_average([4, 0, 2], 10), [4, 2, 2])


def test_reach_table_reports_both_runs() -> None:
    text = reach_table({"warm": synthetic_log([30] * 5), "cold": synthetic_log([0] * 5, demos=None)}, window=3)
    lines = {line.split(" | ")[0].strip("| "): line for line in text.splitlines()}
    assert "warm start" in text.splitlines()[0] and "cold start" in text.splitlines()[0]
    assert lines["agent strides to reach it"].endswith("| 120 | not reached |")
    assert lines["total strides to reach it"].endswith("| 620 | not reached |")


def test_load_training_logs_reads_package_data(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    data = tmp_path / "data"
    data.mkdir()
    (data / "training_cold.json").write_text('{"phases": [], "warm_start": null}')
    fake = SimpleNamespace(files=lambda _: tmp_path, as_file=contextlib.nullcontext)
    monkeypatch.setattr(rf, "resources", fake)
    assert list(rf.load_training_logs()) == ["cold"]
    (data / "training_warm.json").write_text('{"no": "phases"}')
    with pytest.raises(ValueError, match="not a training log"):
        rf.load_training_logs()


# ---- normalised gait cycle ------------------------------------------------------------------------------


def test_cycle_mean_std_recovers_a_periodic_signal() -> None:
    rng = np.random.default_rng(1)
    times, values, amps = [], [], [1.0, 2.0, 3.0]
    t0 = 5.0
    for a in amps:
        period = rng.uniform(0.3, 0.5)
        t = np.sort(np.concatenate([[0.0, period], rng.uniform(0, period, 3000)]))
        t = np.insert(t, 1500, t[1500])  # a repeated sample time, as at an event
        phase = t / period
        times.append(t0 + t)
        values.append(np.column_stack([a * np.sin(2 * np.pi * phase), np.full_like(t, 7.0)]))
        t0 += period
    grid, mean, std = cf.cycle_mean_std(times, values, n_points=201)
    assert grid[0] == 0.0 and grid[-1] == 100.0 and mean.shape == std.shape == (201, 2)
    s = np.sin(2 * np.pi * grid / 100)
    np.testing.assert_allclose(mean[:, 0], 2.0 * s, atol=2e-3)
    np.testing.assert_allclose(std[:, 0], np.std(amps) * np.abs(s), atol=2e-3)
    np.testing.assert_allclose(mean[:, 1], 7.0)
    np.testing.assert_allclose(std[:, 1], 0.0, atol=1e-12)
    _, m1, s1 = cf.cycle_mean_std(times, [v[:, 0] for v in values], n_points=201)  # 1-D values
    assert m1.shape == s1.shape == (201,)


def test_cycle_mean_std_rejects_bad_cycles() -> None:
    with pytest.raises(ValueError, match="same positive number"):
        cf.cycle_mean_std([np.array([0.0, 1.0])], [])
    with pytest.raises(ValueError, match="non-decreasing"):
        cf.cycle_mean_std([np.array([0.0, 2.0, 1.0])], [np.zeros(3)])


# ---- figures --------------------------------------------------------------------------------------------


def labels(fig) -> list[tuple[str, str]]:
    return [(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes]


def test_training_figures_label_axes_and_mark_phases() -> None:
    logs = {"warm": synthetic_log([30] * 5, phase2=[10] * 4), "cold": synthetic_log([0, 10, 20], demos=None)}
    fig = rf.training_curves_figure(logs, window=2)
    assert [y for _, y in labels(fig)] == ["episode return", "$R_v$ per stride", "$R_e$ per stride"]
    assert labels(fig)[-1][0] == "agent strides"
    changes = sorted(line.get_xdata()[0] for line in fig.axes[0].get_lines() if line.get_linestyle() == "--")
    assert changes == [150]  # the warm run's phase 2 starts at stride 150; the cold run has one phase
    assert {t.get_text() for t in fig.axes[0].texts} == {"phase 1", "phase 2"}
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert legend == ["warm start", "cold start"]
    ev = rf.evaluations_figure(logs)
    assert [y for _, y in labels(ev)] == ["mean return per stride", "mean velocity [m/s]"]
    # a run whose phase 1 was skipped (no episodes) is labelled at its first phase with episodes
    skipped = rf.training_curves_figure({"skip": synthetic_log([], phase2=[10] * 4)}, window=2)
    assert [t.get_text() for t in skipped.axes[0].get_legend().get_texts()] == ["skip"]


@pytest.fixture(scope="module")
def lqr_strides() -> dict[str, list]:
    gait = load_baseline()
    ev = evaluate_controller(baseline_controllers(gait)["LQR"], 4, gait=gait)
    return {"LQR": ev.trajectories(gait, last=3), "again": ev.trajectories(gait, last=2)}


def test_comparison_figures_label_axes(lqr_strides: dict[str, list]) -> None:
    figs = cf.comparison_figures(lqr_strides, load_baseline().leg.body_weight)
    assert set(figs) == {"limit_cycles", "foot_path", "joint_cycle", "grf_cycle"}
    lc = labels(figs["limit_cycles"])
    assert lc[0] == (r"$\theta_{hip}$ [rad]", r"$\omega_{hip}$ [rad/s]") and len(lc) == 4
    assert (r"$\theta_{knee}$ [rad]", r"$\omega_{knee}$ [rad/s]") in lc
    assert labels(figs["foot_path"]) == [("foot x - hip x [m]", "foot y - hip y [m]")] * 2
    assert {y for _, y in labels(figs["joint_cycle"])} == {r"$\theta_{hip}$ [rad]", r"$\theta_{knee}$ [rad]"}
    assert labels(figs["grf_cycle"]) == [("gait cycle [%]", "GRF / BW")] * 2
    titles = [ax.get_title() for ax in figs["foot_path"].axes]
    assert titles[0].startswith("LQR") and titles[1].startswith("again")


def test_grf_cycle_keeps_the_peak(lqr_strides: dict[str, list]) -> None:
    """The normalised cycle is fine enough that the stance's short force peak survives the averaging."""
    bw = load_baseline().leg.body_weight
    fig = cf.grf_cycle_figure({"LQR": lqr_strides["LQR"]}, bw)
    fy = next(line for line in fig.axes[0].get_lines() if line.get_label().startswith("$F_y$"))
    peak = np.mean([cf.foot_force(s)[:, 1].max() for s in lqr_strides["LQR"]]) / bw  # a fixed point: equal strides
    assert np.max(fy.get_ydata()) == pytest.approx(peak, rel=0.05)
    # ground force plus pulses: the simulator's peak GRF (its samples hold the peak to 5 %)
    assert peak == pytest.approx(max(s.peak_grf for s in lqr_strides["LQR"]) / bw, rel=0.05)


# ---- the section ----------------------------------------------------------------------------------------


def headings(doc: Document) -> list[str]:
    return re.findall(r"^#+ .+$", doc.markdown(), flags=re.MULTILINE)


def test_section_says_what_is_missing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import sebic.rl.policy as policy_module

    (tmp_path / "data").mkdir()
    fake = SimpleNamespace(files=lambda _: tmp_path, as_file=contextlib.nullcontext)
    monkeypatch.setattr(rf, "resources", fake)
    monkeypatch.setattr(policy_module, "resources", fake)
    doc = Document(tmp_path / "out", "t")
    timings = add_rl_section(doc)
    text = doc.markdown()
    assert "**No trained policy:** the shipped `sebic/data/policy.pt` could not be loaded" in text
    assert "**Missing training logs:** `sebic/data/training_warm.json` (warm start), " in text
    assert "the training is not shown" in text
    assert headings(doc) == ["# t", "## The learned policy (TD3)", "### Training"]
    assert doc.figures == {} and set(timings) == {"training"}


@pytest.fixture(scope="module")
def tiny_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    from sebic.rl.training import train_phases

    out = {}
    for name, warm in (("warm", True), ("cold", False)):
        folder = tmp_path_factory.mktemp(f"tiny_{name}")
        train_phases(tiny_config(warm=warm), out_dir=folder)
        out[name] = folder
    return out


def test_section_from_tiny_runs(tiny_runs: dict[str, Path], tmp_path: Path) -> None:
    logs = {name: rf.read_training_log(folder / "training.json") for name, folder in tiny_runs.items()}
    doc = Document(tmp_path, "t")
    timings = add_rl_section(doc, tiny_runs["warm"] / "policy.pt", logs, eval_strides=12, cycle_strides=4)
    assert set(timings) == {"training", "evaluation", "comparison"}
    text = doc.markdown()
    expected = [
        "## The learned policy (TD3)",
        "### Training",
        "#### Cold against warm start",
        "### Evaluation over 12 strides",
    ]
    assert headings(doc)[1:5] == expected
    assert headings(doc)[5] == "### Gait: baseline against the policy"
    assert set(doc.figures) == FIGURES
    for name in FIGURES:
        assert text.count(f"(figures/{name}.png)") == 1
    assert "Missing training log" not in text and "No trained policy" not in text
    assert "| warm start | cold start |" in text
    assert "demonstration strides" in text and "against the paper's about 136,500" in text
    assert "| no termination over 12 strides |" in text
    assert re.search(r"\| mean R_t \(phase 3\) \| [-\d.]+ \| [-\d.]+ \| [-\d.]+ \|", text)
    phases = re.findall(r"^\| (warm|cold) start \| (\d) \|", text, flags=re.MULTILINE)
    assert phases == [("warm", "1"), ("warm", "2"), ("warm", "3"), ("cold", "1"), ("cold", "2"), ("cold", "3")]
