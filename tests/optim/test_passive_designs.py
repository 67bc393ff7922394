"""Passive-element design sweeps: rows equal direct ``optimise_gait`` calls along the warm-start plan,
tables depend neither on ``n_jobs`` nor on the backend (joblib processes, a Dask cluster), failures
are rows, grids are validated naming the field, ``sebic passive`` writes its files."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from sebic.cli import app
from sebic.model import Leg, PassiveParams
from sebic.optim import optimise_gait
from sebic.optim.passive_designs import (
    COLUMNS,
    DEFAULT_GRID,
    PAPER_DESIGN,
    DesignGrid,
    DesignTable,
    evaluate_designs,
    load_grid,
)
from sebic.report.passive_figures import heatmap_slice

REPO = Path(__file__).resolve().parents[2]
# 2 x 2 designs. k_hip = 1 cannot hop (the leg falls or never lifts off: fails in about a second);
# k_hip = 100, k_knee = 50 is the paper's design (the root, from the default guess), k_knee = 52 a
# close neighbour. Plan: stage 0 = [paper, (1, 50)], stage 1 = [(100, 52)] and [(1, 52)].
GRID = DesignGrid(axes=(("k_hip", (1.0, 100.0)), ("k_knee", (50.0, 52.0))))
METRICS = {
    "E_t": "effort",
    "peak_grf_bw": "peak_grf_bw",
    "stance_fraction": "stance_fraction",
    "peak_friction": "peak_friction",
    "mean_velocity": "mean_velocity",
    "stride_time": "stride_time",
}


def leg_of(**changes: float) -> Leg:
    return Leg().with_(passive=PassiveParams(**changes))


def same_tables(a: DesignTable, b: DesignTable) -> bool:
    """Equal rows bit for bit (NaN equal to NaN), timings aside."""
    return json.dumps(a.comparable(), sort_keys=True) == json.dumps(b.comparable(), sort_keys=True)


@pytest.fixture(scope="module")
def table() -> DesignTable:
    return evaluate_designs(GRID, n_jobs=2, progress=False)


@pytest.fixture(scope="module")
def paper_gait():
    return optimise_gait(Leg())


def rows_by_design(table: DesignTable) -> dict[tuple[float, float], dict]:
    return {(r["k_hip"], r["k_knee"]): r for r in table.rows}


def test_plan_follows_the_grid() -> None:
    assert GRID.plan() == [[[(2, None), (0, 2)]], [[(1, 0)], [(3, 2)]]]
    grid = DesignGrid(
        axes=(("k_hip", (60.0, 100.0, 140.0)), ("rest_knee", (-0.5, -0.35))), springs=("linear", "stiffening")
    )
    designs = grid.designs()
    assert len(designs) == len(grid) == 12
    assert [d.spring for d in designs] == ["linear"] * 6 + ["stiffening"] * 6
    assert [(d.k_hip, d.rest_knee) for d in designs[:3]] == [(60.0, -0.5), (60.0, -0.35), (100.0, -0.5)]
    assert designs[6].cubic_hip == 4.0 and designs[0].cubic_hip == 0.0
    plan = grid.plan()
    solved: set[int] = set()
    for stage in plan:
        before = set(solved)
        for chain in stage:
            for index, parent in chain:
                assert index not in solved
                if parent is None:  # only the family roots start cold: (100, -0.35)
                    assert designs[index].k_hip == 100.0 and designs[index].rest_knee == -0.35
                else:  # a grid neighbour solved in an earlier stage or earlier in this chain
                    assert parent in before or parent in {i for i, _ in chain[: chain.index((index, parent))]}
                    a, b = designs[index], designs[parent]
                    assert a.spring == b.spring
                    assert (a.k_hip != b.k_hip) + (a.rest_knee != b.rest_knee) == 1
                solved.add(index)
    assert solved == set(range(12))


def test_rows_equal_direct_optimise_gait_along_the_plan(table: DesignTable, paper_gait) -> None:
    assert paper_gait.ok, paper_gait.message
    warm = (paper_gait.impact_state, paper_gait.theta)
    first = optimise_gait(leg_of(k_hip=1.0), guess=warm)
    assert not first.ok
    direct = {
        (100.0, 50.0): (paper_gait, "default"),
        (1.0, 50.0): (optimise_gait(leg_of(k_hip=1.0)), "design 2, then default"),
        (100.0, 52.0): (optimise_gait(leg_of(k_knee=52.0), guess=warm), "design 2"),
        (1.0, 52.0): (optimise_gait(leg_of(k_hip=1.0, k_knee=52.0)), "default"),  # its parent failed
    }
    rows = rows_by_design(table)
    for key, (gait, guess) in direct.items():
        row = rows[key]
        assert row["guess"] == guess, key
        assert row["ok"] == gait.ok and row["message"] == gait.message, key
        if gait.ok:
            for column, metric in METRICS.items():
                assert row[column] == gait.metrics[metric], (key, column)
            assert row["max_multiplier"] == gait.max_multiplier
            assert row["stable"] == (gait.max_multiplier < 1.0)
            assert np.array_equal(row["theta"], gait.theta) and np.array_equal(row["impact_state"], gait.impact_state)


def test_paper_design_row_is_the_default_baseline(table: DesignTable, paper_gait) -> None:
    row = table.find(PAPER_DESIGN)
    assert row is not None and row["ok"] and row["index"] == 2
    assert row["E_t"] == pytest.approx(paper_gait.metrics["effort"], abs=1e-6)
    assert table.best()["index"] in (2, 3)


def test_failed_design_is_a_row(table: DesignTable) -> None:
    for key in ((1.0, 50.0), (1.0, 52.0)):
        row = rows_by_design(table)[key]
        assert row["ok"] is False and row["stable"] is False
        assert "no gait" in row["message"]
        assert all(math.isnan(row[c]) for c in METRICS) and math.isnan(row["max_multiplier"])
        assert row["theta"] is None
    assert len(table.ok_rows()) == 2


def test_table_does_not_depend_on_n_jobs(table: DesignTable) -> None:
    assert same_tables(evaluate_designs(GRID, n_jobs=1, progress=False), table)


def test_dask_cluster_gives_the_joblib_table(table: DesignTable) -> None:
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    try:
        on_dask = evaluate_designs(GRID, scheduler=cluster.scheduler_address, progress=False)
        with Client(cluster.scheduler_address) as client:  # the chains ran on the cluster's workers
            prefixes = client.run_on_scheduler(lambda dask_scheduler: list(dask_scheduler.task_prefixes))
    finally:
        cluster.close()
    assert any("_indexed" in p for p in prefixes), prefixes  # the executor's tasks
    assert same_tables(on_dask, table)


def test_files_and_heatmap(table: DesignTable, tmp_path: Path) -> None:
    with open(table.to_csv(tmp_path / "d.csv"), newline="") as fh:
        lines = list(csv.DictReader(fh))
    assert list(lines[0]) == list(COLUMNS) and len(lines) == 4
    assert lines[0]["ok"] == "False" and lines[0]["E_t"] == "" and float(lines[2]["E_t"]) == table.rows[2]["E_t"]
    back = DesignTable.load(table.to_json(tmp_path / "d.json"))
    assert same_tables(back, table) and back.grid == GRID
    data = heatmap_slice(table, "k_hip", "k_knee")
    assert data["effort"].shape == (2, 2) and data["ok"].tolist() == [[False, True], [False, True]]
    assert np.isnan(data["effort"][:, 0]).all() and data["effort"][0, 1] == table.rows[2]["E_t"]
    with pytest.raises(ValueError, match="b_hip"):
        heatmap_slice(table, "k_hip", "b_hip")


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"axes": (("k_hipp", (1.0,)),)}, "k_hipp"),
        ({"axes": (("k_knee", (-5.0, 10.0)),)}, "k_knee"),
        ({"axes": (("rest_knee", ()),)}, "rest_knee"),
        ({"axes": (("b_knee", (1.0, 1.0)),)}, "b_knee"),
        ({"axes": (("b_hip", (1.0, "x")),)}, "b_hip"),
        ({"axes": (("k_hip", (1.0,)), ("k_hip", (2.0,)))}, "k_hip"),
        ({"axes": (("cubic_hip", (1.0, 2.0)),)}, "cubic_hip"),
        ({"springs": ("cubic",)}, "springs"),
        ({"springs": ()}, "springs"),
        ({"cubic": (1.0,)}, "cubic"),
        ({"base": {"k_hip": 1.0}}, "base"),
    ],
)
def test_grid_validation_names_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        DesignGrid(**kwargs)


def test_grid_files(tmp_path: Path) -> None:
    example = load_grid(REPO / "examples" / "passive_grid.toml")
    assert example.names == ("rest_knee", "b_knee") and len(example) == 18
    assert example.springs == ("linear", "stiffening")
    assert len(DEFAULT_GRID) >= 25
    path = tmp_path / "g.json"
    path.write_text(json.dumps(GRID.to_dict()))
    assert load_grid(path) == GRID
    bad = {
        '[axes]\nk_hip = [1.0, "a"]\n': "k_hip",
        "[base]\nk_hipp = 1.0\n": "k_hipp",
        'springs = ["linear"]\nv_ref = 2.0\n': "v_ref",
        "[axes]\nk_hip = [1.0\n": "cannot parse",
    }
    for text, field in bad.items():
        (tmp_path / "bad.toml").write_text(text)
        with pytest.raises(ValueError, match=field):
            load_grid(tmp_path / "bad.toml")


def test_cli_writes_table_and_figures(tmp_path: Path) -> None:
    grid = tmp_path / "tiny.toml"
    grid.write_text("[axes]\nk_hip = [1.0, 100.0]\nk_knee = [50.0]\n")
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["passive", "--grid", str(grid), "--out", str(out), "--jobs", "1", "--quiet"])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == [
        ".sebic-outputs.json",
        "designs.csv",
        "designs.json",
        "effort_vs_stability.png",
        "heatmap_linear.png",
    ]
    data = json.loads((out / "designs.json").read_text())
    assert data["n_designs"] == 2 and data["n_ok"] == 1 and data["rows"][0]["E_t"] is None
    assert "1/2 feasible" in res.stdout and "best: design 1" in res.stdout and "paper's design" in res.stdout


@pytest.mark.parametrize(
    ("text", "extra"),
    [
        ("[axes]\nk_hipp = [1.0]\n", []),
        ("[axes]\nk_hip = [-1.0]\n", []),
        (None, []),
        ("[axes]\nk_hip = [100.0]\n", ["--vref", "-1"]),
    ],
)
def test_cli_bad_grid_exits_2(tmp_path: Path, text: str | None, extra: list[str]) -> None:
    grid = tmp_path / "bad.toml"
    if text is not None:
        grid.write_text(text)
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["passive", "--grid", str(grid), "--out", str(out), "--quiet", *extra])
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert not out.exists()
