"""``sebic simulate``: files written, saved data consistent with the model, clean failures on bad configs."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from sebic.cli import app
from sebic.model import Leg, Status
from sebic.model.scenario import STRIDE_METRICS, load_scenario, run_scenario

REPO = Path(__file__).resolve().parents[1]
IMPACT = [-1.3208, -0.35, 0.0, 0.0, 1.0, -0.5]
THETA = [180.0, 1400.0, 2000.0, 3000.0, 0.05, 0.1]
FIGURES = ("frames.png", "states.png", "grf.png")
MANIFEST = ".sebic-outputs.json"  # sebic.outputs.MANIFEST: the command, its options and files

DROP_TOML = """
kind = "drop"
[drop]
height = 0.04
theta_knee = -0.3
duration = 0.3
"""

STRIDES_TOML = f"""
kind = "strides"
[strides]
impact_state = {IMPACT}
theta = {THETA}
count = 3
"""


def write(tmp_path: Path, text: str, name: str = "scenario.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def invoke(*args: str | Path):
    return CliRunner().invoke(app, ["simulate", *map(str, args)])


def test_drop_writes_data_and_figures(tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = invoke(write(tmp_path, DROP_TOML), "--out", out, "--quiet")
    assert res.exit_code == 0, res.output
    assert "finished" in res.stdout and "final state" in res.stdout
    assert sorted(p.name for p in out.iterdir()) == sorted([MANIFEST, "trajectory.npz", *FIGURES])
    d = np.load(out / "trajectory.npz")
    t, x, foot = d["t"], d["x"], d["foot"]
    assert str(d["kind"]) == "drop" and str(d["status"]) == "finished"
    assert t[0] == 0.0 and t[-1] == pytest.approx(0.3)
    assert np.all(np.diff(t) >= 0) and np.all(np.diff(t)[:5] > 0)
    assert x.shape == (len(t), 8) and foot.shape == (len(t), 2) and d["ground"].shape == (len(t), 2)
    assert d["contact"].dtype == bool and d["contact"].any() and not d["contact"][0]
    leg = Leg()
    # Released at rest, foot at (0, height), pose from the file.
    np.testing.assert_allclose(x[0, [0, 1]], [-np.pi / 2, -0.3], atol=1e-7)
    np.testing.assert_allclose(x[0, 4:], 0.0)
    np.testing.assert_allclose(leg.foot_position(x[0, :4]), [0.0, 0.04], atol=1e-12)
    for i in np.linspace(0, len(t) - 1, 7).astype(int):
        np.testing.assert_allclose(foot[i], leg.foot_position(x[i, :4]), atol=1e-12)
    assert d["stride_stride_length"].shape == (0,) and d["stride_start_impact"].shape == (0, 6)


def test_strides_npz_matches_model(tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = invoke(write(tmp_path, STRIDES_TOML), "--out", out, "--quiet", "--animate")
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == sorted([MANIFEST, "trajectory.npz", "animation.gif", *FIGURES])
    assert "3/3 strides" in res.stdout and "mean speed" in res.stdout
    d = np.load(out / "trajectory.npz")
    t, x, foot = d["t"], d["x"], d["foot"]
    assert str(d["status"]) == "ok"
    assert np.all(np.diff(t) >= 0) and t[-1] > t[0] == 0.0
    assert np.all(d["stride_status"] == int(Status.OK))

    # Each saved stride equals a direct Leg.stride from the previous touchdown, in absolute time.
    leg = Leg()
    state, t0 = np.array(IMPACT), 0.0
    for k in range(3):
        ref = leg.stride(state, np.array(THETA), t0=t0)
        assert ref.ok
        np.testing.assert_allclose(d["stride_start_impact"][k], state)
        np.testing.assert_allclose(d["stride_end_impact"][k], ref.impact_state, rtol=1e-9, atol=1e-12)
        assert d["stride_t0"][k] == pytest.approx(t0)
        for name, _ in STRIDE_METRICS:
            if name not in ("t0", "offset"):
                assert d[f"stride_{name}"][k] == pytest.approx(getattr(ref, name), rel=1e-9, abs=1e-12), name
        state, t0 = ref.impact_state, t0 + ref.stride_time

    # World coordinates: the foot touches down at the cumulative stride length, at the cumulative time.
    ends = d["stride_end_index"]
    lengths = d["stride_stride_length"]
    assert np.all(lengths > 0)
    np.testing.assert_allclose(foot[ends, 0], np.cumsum(lengths), atol=1e-9)
    np.testing.assert_allclose(foot[ends, 1], 0.0, atol=1e-4)
    np.testing.assert_allclose(t[ends], np.cumsum(d["stride_stride_time"]), atol=1e-12)
    np.testing.assert_allclose(d["stride_offset"], np.concatenate([[0.0], np.cumsum(lengths)[:-1]]), atol=1e-12)
    # The stored foot is the kinematics of the stored (shifted) state everywhere, and x is continuous.
    for i in np.linspace(0, len(t) - 1, 25).astype(int):
        np.testing.assert_allclose(foot[i], leg.foot_position(x[i, :4]), atol=1e-9)
    assert np.max(np.abs(np.diff(x[:, 2]))) < 0.01


def test_csv_format(tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = invoke(
        write(tmp_path, STRIDES_TOML.replace("count = 3", "count = 2")), "--out", out, "--format", "csv", "--quiet"
    )
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == sorted([MANIFEST, "trajectory.csv", "strides.csv", *FIGURES])
    with (out / "trajectory.csv").open() as fh:
        header = fh.readline().strip().split(",")
    assert header[:4] == ["t [s]", "theta_hip [rad]", "theta_knee [rad]", "x [m]"] and "F_y [N]" in header
    table = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert table.shape[1] == len(header) and np.all(np.diff(table[:, 0]) >= 0)
    rows = list(csv.DictReader((out / "strides.csv").open()))
    assert [r["status [-]"] for r in rows] == ["ok", "ok"]
    ref = Leg().stride(np.array(IMPACT), np.array(THETA))
    assert float(rows[0]["stride_length [m]"]) == pytest.approx(ref.stride_length, rel=1e-8)
    # The trajectory's foot x at the end of the first stride is the first stride length.
    i = np.flatnonzero(np.isclose(table[:, 0], ref.stride_time, rtol=0, atol=1e-10))[-1]
    assert table[i, header.index("foot_x [m]")] == pytest.approx(ref.stride_length, abs=1e-8)


def test_failed_stride_writes_partial_data_and_exits_1(tmp_path: Path) -> None:
    out = tmp_path / "out"
    text = STRIDES_TOML + "[settings]\nt_stance_max = 0.02\n"  # every stance is longer: no liftoff
    res = invoke(write(tmp_path, text), "--out", out, "--quiet")
    assert res.exit_code == 1, res.output
    assert "no_liftoff" in res.stdout and "STOPPED" in res.stdout
    d = np.load(out / "trajectory.npz")
    assert str(d["status"]) == "no_liftoff"
    assert d["stride_status"].tolist() == [int(Status.NO_LIFTOFF)]
    assert d["t"][-1] == pytest.approx(0.02, abs=1e-3)
    assert all((out / f).exists() for f in FIGURES)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (STRIDES_TOML + "speed = 3\n", "speed"),  # unknown top-level key
        (DROP_TOML + "[leg]\nmass = 7.0\n", "mass"),  # unknown nested key
        (DROP_TOML + "[leg]\nm1 = -5.0\n", "LegParams.m1 must be positive"),  # negative mass
        (DROP_TOML + '[leg]\nm1 = "5"\n', "LegParams.m1 must be a number"),  # quoted number
        ('kind = "drop"\n[drop\nheight = 0.1\n', "cannot parse"),  # unparsable TOML
        ('kind = "walk"\n', "Scenario.kind"),
        ('kind = "strides"\n', "Scenario.strides is required"),
        (STRIDES_TOML.replace("count = 3", "count = 0"), "StrideSpec.count"),
        (STRIDES_TOML.replace(f"theta = {THETA}", "theta = [1.0, 2.0]"), "StrideSpec.theta"),
        (DROP_TOML.replace("height = 0.04", 'height = "high"'), "DropSpec.height"),
        ('kind = "drop"\nleg = 3\n', "Scenario.leg"),
    ],
)
def test_bad_config_exits_2_with_one_line(tmp_path: Path, text: str, needle: str) -> None:
    config = write(tmp_path, text)
    out = tmp_path / "out"
    res = invoke(config, "--out", out)
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("error: ") and needle in lines[0] and str(config) in lines[0]
    assert res.stdout == ""
    assert not out.exists()


def test_missing_file_and_bad_format_exit_2(tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = invoke(tmp_path / "nope.toml", "--out", out)
    assert res.exit_code == 2 and res.stderr.startswith("error: ") and "no such file" in res.stderr
    res = invoke(write(tmp_path, DROP_TOML), "--out", out, "--format", "xlsx")
    assert res.exit_code == 2 and "--format" in res.stderr
    assert not out.exists()


@pytest.mark.parametrize("name", ["drop.toml", "hop.toml"])
def test_examples_load(name: str) -> None:
    scenario = load_scenario(REPO / "examples" / name)
    assert scenario.kind == ("drop" if name == "drop.toml" else "strides")
    if scenario.kind == "strides":
        assert scenario.strides.count == 5
        assert scenario.actuation.bounds.contains(np.array(scenario.strides.theta))
        result = run_scenario(scenario)  # the shipped example must hop all its strides
        assert result.ok and len(result.strides) == 5 and result.mean_speed > 0.5
