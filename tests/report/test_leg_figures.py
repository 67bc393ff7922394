"""Figures of a trajectory: expected axes and lines, and the drawn legs are the model's kinematics."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from PIL import Image

from sebic.model import Leg
from sebic.model.scenario import Scenario, StrideSpec, run_scenario
from sebic.report import leg_figures as lf

IMPACT = (-1.3208, -0.35, 0.0, 0.0, 1.0, -0.5)
THETA = (180.0, 1400.0, 2000.0, 3000.0, 0.05, 0.1)


@pytest.fixture(scope="module")
def leg() -> Leg:
    return Leg()


@pytest.fixture(scope="module")
def traj():
    """Two strides in world coordinates: flight and contact, the foot moving forward."""
    result = run_scenario(Scenario(kind="strides", strides=StrideSpec(IMPACT, THETA, count=2)))
    assert result.ok
    return result.trajectory


def lines_by_label(ax) -> dict[str, list]:
    out: dict[str, list] = {}
    for line in ax.get_lines():
        out.setdefault(line.get_label(), []).append(line)
    return out


def n_contact_runs(contact: np.ndarray) -> int:
    c = np.asarray(contact, dtype=int)
    return int(c[0] + np.sum(np.diff(c) == 1))


def test_contact_intervals() -> None:
    t = np.arange(8.0)
    c = np.array([1, 1, 0, 0, 1, 1, 1, 0], dtype=bool)
    assert lf.contact_intervals(t, c) == [(0.0, 2.0), (4.0, 7.0)]
    assert lf.contact_intervals(t, ~c) == [(2.0, 4.0), (7.0, 7.0)]
    assert lf.contact_intervals(t, np.zeros(8, bool)) == []


@pytest.mark.parametrize("n_frames", [5, 12])
def test_frame_strip_draws_the_model_kinematics(leg: Leg, traj, n_frames: int) -> None:
    fig = lf.frame_strip(leg, traj, n_frames=n_frames)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == n_frames
    times = np.linspace(traj.t[0], traj.t[-1], n_frames)
    seen_contact = set()
    for ax, t in zip(fig.axes, times, strict=True):
        lines = lines_by_label(ax)
        assert {"thigh", "shank", "hip", "foot", "ground"} <= set(lines)
        q = np.array([np.interp(t, traj.t, traj.x[:, j]) for j in range(4)])
        hip, knee, foot = q[2:4], leg.knee_position(q), leg.foot_position(q)
        (foot_line,) = lines["foot"]
        np.testing.assert_allclose(np.ravel(foot_line.get_xydata()), foot, atol=1e-12)
        np.testing.assert_allclose(np.ravel(lines["hip"][0].get_xydata()), hip, atol=1e-12)
        np.testing.assert_allclose(lines["thigh"][0].get_xydata(), [hip, knee], atol=1e-12)
        np.testing.assert_allclose(lines["shank"][0].get_xydata(), [knee, foot], atol=1e-12)
        assert lines["ground"][0].get_ydata()[0] == 0.0
        # World coordinates: the panel is centred on the hip and shows the foot.
        lo, hi = ax.get_xlim()
        assert lo < foot[0] < hi and (lo + hi) / 2 == pytest.approx(hip[0])
        # Contact is marked by a filled foot.
        idx = max(np.searchsorted(traj.t, t, side="right") - 1, 0)
        filled = to_rgba(foot_line.get_markerfacecolor()) != to_rgba("white")
        assert filled == bool(traj.contact[idx])
        seen_contact.add(filled)
    assert seen_contact == {True, False}
    # The strip moves forward in world x.
    hips = [np.ravel(lines_by_label(ax)["hip"][0].get_xydata())[0] for ax in fig.axes]
    assert hips[-1] - hips[0] > 0.2


def test_states_figure(traj) -> None:
    fig = lf.states_figure(traj)
    assert isinstance(fig, Figure) and len(fig.axes) == 4
    counts = [len(ax.get_lines()) for ax in fig.axes]
    assert counts == [2, 2, 1, 1]
    np.testing.assert_array_equal(fig.axes[0].get_lines()[0].get_ydata(), traj.x[:, 0])
    np.testing.assert_array_equal(fig.axes[0].get_lines()[1].get_ydata(), traj.x[:, 1])
    np.testing.assert_array_equal(fig.axes[1].get_lines()[1].get_ydata(), traj.x[:, 5])
    np.testing.assert_array_equal(fig.axes[2].get_lines()[0].get_ydata(), traj.x[:, 3])
    np.testing.assert_array_equal(fig.axes[3].get_lines()[0].get_ydata(), traj.x[:, 6])
    runs = n_contact_runs(traj.contact)
    assert runs >= 2
    for ax in fig.axes:
        assert len(ax.patches) == runs  # one shaded span per contact
    assert fig.axes[-1].get_xlabel() == "t [s]"


def test_grf_figure(leg: Leg, traj) -> None:
    bw = leg.body_weight
    fig = lf.grf_figure(traj, bw)
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    ground = [ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith("$F")]
    act = [ln for ln in fig.axes[1].get_lines() if ln.get_label().startswith("$F")]
    assert len(ground) == 2 and len(act) == 2
    np.testing.assert_allclose(ground[0].get_ydata(), traj.ground[:, 0] / bw)
    np.testing.assert_allclose(ground[1].get_ydata(), traj.ground[:, 1] / bw)
    np.testing.assert_allclose(act[1].get_ydata(), traj.actuation[:, 1] / bw)
    assert max(ground[1].get_ydata()) > 1.0  # a stance carries more than body weight
    assert len(fig.axes[0].patches) == n_contact_runs(traj.contact)
    with pytest.raises(ValueError, match="body_weight"):
        lf.grf_figure(traj, 0.0)


def test_animation_writes_gif(leg: Leg, traj, tmp_path: Path) -> None:
    path = tmp_path / "leg.gif"
    fps = 20
    fig = lf.animation(leg, traj, path, fps=fps)
    assert isinstance(fig, Figure)
    with Image.open(path) as im:
        assert im.format == "GIF"
        assert im.n_frames == len(traj.resample(1.0 / fps).t)


def test_no_pyplot_figures_left(leg: Leg, traj) -> None:
    before = plt.get_fignums()
    lf.frame_strip(leg, traj, 3)
    lf.states_figure(traj)
    lf.grf_figure(traj, leg.body_weight)
    assert plt.get_fignums() == before
