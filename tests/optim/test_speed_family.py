"""Speed families: every row a fixed point at its speed; a failed speed stops the continuation, reported."""

from __future__ import annotations

import dataclasses
import importlib

import numpy as np
import pytest

import sebic.optim.continuation as continuation
from sebic.optim import load_baseline
from sebic.optim.frontier import GaitFrontier
from sebic.optim.speed_family import COLUMNS, SpeedFamily, speed_family

speed_family_module = importlib.import_module("sebic.optim.speed_family")  # the package exports the function


def test_rows_are_fixed_points_at_their_speeds() -> None:
    gait = load_baseline()
    fam = speed_family(gait, [1.4, 1.5, 1.6])
    assert [r["v_ref"] for r in fam.rows] == [1.4, 1.5, 1.6] and all(r["ok"] for r in fam.rows)
    for row in fam.rows:
        s, th = np.array(row["impact_state"]), np.array(row["theta"])
        r = gait.leg.stride(s, th)
        assert r.ok and np.max(np.abs(r.impact_state - s)) <= 1e-8
        assert r.mean_velocity == pytest.approx(row["v_ref"], rel=1e-4)
        assert row["effort"] == pytest.approx(r.effort, rel=1e-9)
        assert row["cost_of_transport"] == pytest.approx(r.actuation_work / (gait.leg.body_weight * r.stride_length))
    assert fam.rows[1]["effort"] <= gait.metrics["effort"] + 1e-9  # re-solved from the shipped gait: no worse
    back = SpeedFamily.from_dict(fam.to_dict())
    assert back.rows == fam.rows and set(COLUMNS) <= set(back.rows[0])
    # the walks up and down from 1.5 m/s in two processes: the same rows, bit for bit
    assert speed_family(gait, [1.4, 1.5, 1.6], n_jobs=2).rows == fam.rows


def test_a_failing_speed_stops_that_direction(monkeypatch: pytest.MonkeyPatch) -> None:
    gait = load_baseline()
    calls: list[float] = []

    def fake(leg: object, options: object, guess: object) -> object:
        calls.append(options.v_ref)
        if options.v_ref > 1.62:
            return dataclasses.replace(gait, ok=False, message="no gait near the start")
        return dataclasses.replace(gait, options=options)

    monkeypatch.setattr(continuation, "optimise_gait", fake)
    monkeypatch.setattr(speed_family_module, "optimise_gait", fake)
    fam = speed_family(gait, [1.5, 1.6, 1.7, 1.8], min_step=0.02)
    oks = [r["ok"] for r in fam.rows]
    assert oks == [True, True, False, False]
    assert (
        "continuation stopped at v_ref = 1.6" in fam.rows[2]["message"]
        and fam.rows[3]["message"] == fam.rows[2]["message"]
    )
    assert 1.65 in calls  # the failed step was halved before giving up
    with pytest.raises(ValueError, match="speeds must be positive"):
        speed_family(gait, [0.0])


def test_the_shipped_family_is_what_it_says() -> None:
    """sebic/data/speed_family_paper.json: 0.5 to 2.5 m/s, every speed solved, rows re-simulated at random."""
    import json
    from importlib.resources import files

    fam = SpeedFamily.from_dict(json.loads(files("sebic.data").joinpath("speed_family_paper.json").read_text()))
    gait = load_baseline()
    assert fam.profile == "paper" and [r["v_ref"] for r in fam.rows] == [round(0.5 + 0.1 * i, 1) for i in range(21)]
    assert all(r["ok"] for r in fam.rows)
    for row in (fam.rows[0], fam.rows[10], fam.rows[-1]):
        s, th = np.array(row["impact_state"]), np.array(row["theta"])
        r = gait.leg.stride(s, th)
        assert r.ok and np.max(np.abs(r.impact_state - s)) <= 1e-8
        assert r.mean_velocity == pytest.approx(row["v_ref"], rel=1e-4) and r.effort == pytest.approx(row["effort"])


def test_the_shipped_realisable_family_holds_its_limits_and_says_where_it_stops() -> None:
    """sebic/data/speed_family_realisable.json: each solved speed a fixed point inside the realisable
    limits (ground-only metrics); each unsolved one names the constraint that stopped the continuation."""
    import json
    from importlib.resources import files

    from sebic import profiles

    prof = profiles.load("realisable")
    fam = SpeedFamily.from_dict(json.loads(files("sebic.data").joinpath("speed_family_realisable.json").read_text()))
    assert fam.profile == "realisable" and len(fam.rows) == 21
    ok = fam.ok_rows()
    assert any(r["v_ref"] == 1.5 for r in ok)
    for row in ok:
        s, th = np.array(row["impact_state"]), np.array(row["theta"])
        r = prof.leg.stride(s, th)
        assert r.ok and np.max(np.abs(r.impact_state - s)) <= 1e-8
        assert r.mean_velocity == pytest.approx(row["v_ref"], rel=1e-4)
        assert not prof.gait.constraints().violations(prof.leg, s, th)
    for row in fam.rows:
        if not row["ok"]:
            assert "continuation stopped at v_ref" in row["message"] and "violated" in row["message"]


def test_capped_branches_fill_the_speeds_the_uncapped_one_cannot(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each speed takes the least-E_t ok branch; a speed no branch solves names every branch's reason."""
    gait = load_baseline()

    def fake(leg: object, options: object, guess: object) -> object:
        capped = options.max_peak_bw is not None
        if options.v_ref > (1.92 if capped else 1.62):
            return dataclasses.replace(gait, ok=False, message=f"no gait (cap {options.max_peak_bw})")
        effort = (20.0 if capped else 10.0) + options.v_ref
        return dataclasses.replace(gait, options=options, metrics={**gait.metrics, "effort": effort})

    monkeypatch.setattr(continuation, "optimise_gait", fake)
    monkeypatch.setattr(speed_family_module, "optimise_gait", fake)
    fam = speed_family(gait, [1.5, 1.6, 1.7, 1.8, 2.0], min_step=0.02, peak_caps=[12.0])
    assert [r["ok"] for r in fam.rows] == [True, True, True, True, False]
    assert [r["peak_cap"] for r in fam.rows[:4]] == [None, None, 12.0, 12.0]
    assert fam.rows[2]["effort"] == pytest.approx(21.7) and fam.rows[1]["effort"] == pytest.approx(11.6)
    assert "uncapped: continuation stopped at v_ref = 1.6" in fam.rows[4]["message"]
    assert "peak <= 12 BW: continuation stopped at v_ref = 1.9" in fam.rows[4]["message"]
    with pytest.raises(ValueError, match="peak_caps must be positive"):
        speed_family(gait, [1.5], peak_caps=[0.0])


def test_a_capped_branch_starts_from_the_frontiers_row_at_its_cap(monkeypatch: pytest.MonkeyPatch) -> None:
    """The frontier's solved row at exactly the cap is the capped branch's first guess; without it the
    branch walks down from the start; a frontier of another profile, speed or leg is refused."""
    gait = load_baseline()
    guesses: list[tuple[float | None, float, np.ndarray]] = []

    def fake(leg: object, options: object, guess: object) -> object:
        guesses.append((options.max_peak_bw, options.v_ref, np.array(guess[0])))
        return dataclasses.replace(gait, options=options)

    monkeypatch.setattr(continuation, "optimise_gait", fake)
    monkeypatch.setattr(speed_family_module, "optimise_gait", fake)
    marked = gait.impact_state + 1e-3
    row = {"branch": 1, "max_peak_bw": 12.0, "ok": True, "effort": 30.0, "peak_ground_bw": 12.0}
    row |= {"impact_state": marked.tolist(), "theta": gait.theta.tolist()}
    other = {**row, "max_peak_bw": 11.0, "impact_state": (gait.impact_state - 1e-3).tolist()}
    front = GaitFrontier("paper", 1.5, (other, row), 1.0, {"free_passive": []})
    speed_family(gait, [1.5], peak_caps=[12.0], frontier=front)
    capped = [g for cap, v, g in guesses if cap == 12.0]
    np.testing.assert_array_equal(capped[0], marked)  # the row at 12 BW, not the 11 BW one nor the start
    guesses.clear()
    speed_family(gait, [1.5], peak_caps=[12.0])
    np.testing.assert_array_equal([g for cap, v, g in guesses if cap == 12.0][0], gait.impact_state)
    for bad, match in (
        (dataclasses.replace(front, profile="realisable"), "of profile 'realisable' at 1.5 m/s"),
        (dataclasses.replace(front, v_ref=1.4), "at 1.4 m/s; the start is of 'paper' at 1.5 m/s"),
        (dataclasses.replace(front, setup={"free_passive": ["k_hip"]}), "co-designs the passive elements"),
    ):
        with pytest.raises(ValueError, match=match):
            speed_family(gait, [1.5], peak_caps=[12.0], frontier=bad)


def test_constrained_walks_start_each_speed_from_the_secant(monkeypatch: pytest.MonkeyPatch) -> None:
    """Under gait limits every speed after the first starts from the line through the last two gaits, the
    start included (theta clipped to its bounds); without limits every speed starts from the last gait."""
    gait = load_baseline()
    bounds = gait.leg.actuation.bounds
    theta0 = bounds.clip(gait.theta)

    def fake_gait(options: object) -> object:  # a gait linear in v_ref; A_x grows past its bound
        v = options.v_ref
        s = gait.impact_state + (v - 1.5) * np.arange(1.0, 7.0)
        theta = theta0.copy()
        theta[0] = bounds.high[0] - 0.5 * (1.7 - v) * (bounds.high[0] - bounds.low[0])
        return dataclasses.replace(gait, options=options, impact_state=s, theta=bounds.clip(theta))

    for constrained in (True, False):
        guesses: dict[float, tuple[np.ndarray, np.ndarray]] = {}

        def fake(leg: object, options: object, guess: tuple[np.ndarray, np.ndarray], seen: dict = guesses) -> object:
            seen[options.v_ref] = guess
            return fake_gait(options)

        monkeypatch.setattr(continuation, "optimise_gait", fake)
        opts = dataclasses.replace(gait.options, max_peak_bw=100.0 if constrained else None)
        start = fake_gait(dataclasses.replace(opts, v_ref=1.5))
        continuation.continue_gaits(start, "v_ref", [1.6, 1.7, 1.8], start_value=1.5, options=opts, min_step=0.01)
        s17, th17 = guesses[1.7]
        s18, th18 = guesses[1.8]
        if constrained:
            np.testing.assert_allclose(s17, fake_gait(dataclasses.replace(opts, v_ref=1.7)).impact_state, atol=1e-12)
            np.testing.assert_allclose(s18, fake_gait(dataclasses.replace(opts, v_ref=1.8)).impact_state, atol=1e-12)
            assert th18[0] == bounds.high[0]  # the line leaves the bound: clipped back onto it
        else:
            np.testing.assert_array_equal(s17, fake_gait(dataclasses.replace(opts, v_ref=1.6)).impact_state)
            np.testing.assert_array_equal(s18, fake_gait(dataclasses.replace(opts, v_ref=1.7)).impact_state)
        np.testing.assert_array_equal(guesses[1.6][0], start.impact_state)  # one gait only: itself
