"""The robustness protocol: exact zero push, bit-identical before the onset, batched = per-case, the
recovery and settling rules on made-up runs, what the physics gives for open loop against LQR, monotonic
survival on a small grid, a bisection that brackets survival, file round trips, determinism, and clear errors."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from sebic.analysis.robustness import (
    PAPER_PUSHES,
    PAPER_TABLE3,
    QUICK_PROTOCOL,
    CaseResult,
    PulseGrid,
    PulseSweep,
    Push,
    PushLimit,
    RobustnessProtocol,
    RobustnessResults,
    RunSeries,
    compute_robustness,
    constant_push_limits,
    paper_cases,
    run_paper_cases,
    run_pushes,
    save_results,
    sweep_pulses,
    table3,
)
from sebic.analysis.robustness.metrics import case_metrics, period_distance
from sebic.analysis.robustness.protocol import PHASE3_WEIGHTS, PUSH_CLOCK, STEADY_DISTANCE
from sebic.analysis.robustness.results import table3_rows, write_csv
from sebic.analysis.robustness.runs import warm_start
from sebic.control import OpenLoop, baseline_controllers
from sebic.control.rewards import PHASES, reward_terms, total
from sebic.model import Leg
from sebic.optim import Gait, load_baseline
from sebic.parallel import parallel_map

#: A short protocol for the tests: 2 warmup strides, 20 after the push's onset.
SHORT = RobustnessProtocol(warmup=2, n_strides=22, window=10, steady_window=5)


@pytest.fixture(scope="module")
def gait() -> Gait:
    return load_baseline()


@pytest.fixture(scope="module")
def bw(gait: Gait) -> float:
    return gait.leg.body_weight


def as_json(cases: tuple[CaseResult, ...] | list[CaseResult]) -> str:
    return json.dumps([c.to_dict() for c in cases], sort_keys=True)


# ---- definitions ----------------------------------------------------------------------------------


def test_paper_cases_and_constants(bw: float) -> None:
    assert PHASES[3] == PHASE3_WEIGHTS
    assert set(PAPER_TABLE3) == set(PAPER_PUSHES)
    a, b, c = paper_cases(bw)
    assert (a.amplitude, a.width, b.amplitude, b.width, c.amplitude, c.width) == (
        bw,
        0.1,
        0.6 * bw,
        0.4,
        0.14 * bw,
        None,
    )
    assert a.vanishing and not c.vanishing and c.end == math.inf and a.end == pytest.approx(0.1)
    assert [p.amplitude for p in paper_cases(bw, -1)] == [-bw, -0.6 * bw, -0.14 * bw]
    assert a.describe(bw) == "A = 100% BW, W = 0.1 s" and c.describe(bw) == "B = 14% BW"
    pulse = a.disturbance().pulses[0]
    assert (pulse.amplitude, pulse.width, pulse.onset) == (bw, 0.1, PUSH_CLOCK)
    assert Push(0.0, 0.1).disturbance() is None and Push(0.0, 0.1).end == 0.0


def test_bad_input_names_what_is_wrong(gait: Gait, bw: float) -> None:
    with pytest.raises(ValueError, match="width"):
        Push(10.0, -0.1)
    with pytest.raises(ValueError, match="amplitude"):
        Push(float("nan"), 0.1)
    with pytest.raises(ValueError, match="onset"):
        Push(10.0, 0.1, onset=-0.01)
    with pytest.raises(ValueError, match="onset"):
        Push(10.0, 0.1, onset=PUSH_CLOCK)
    with pytest.raises(ValueError, match="window"):
        RobustnessProtocol(warmup=5, n_strides=10, window=10)
    with pytest.raises(ValueError, match="n_strides"):
        RobustnessProtocol(warmup=5, n_strides=5)
    with pytest.raises(ValueError, match="recovery_tol"):
        RobustnessProtocol(recovery_tol=float("nan"))
    with pytest.raises(ValueError, match="widths"):
        PulseGrid((0.5,), (0.1, -0.2))
    with pytest.raises(ValueError, match="phases"):
        PulseGrid((0.5,), (0.1,), phases=(0.0, 1.0))
    with pytest.raises(ValueError, match="repeated"):
        PulseGrid((0.5, 0.5), (0.1,))
    with pytest.raises(ValueError, match="unknown controller 'PPO'"):
        run_pushes(["PPO"], [Push(1.0, 0.1)], protocol=SHORT)
    with pytest.raises(ValueError, match="n_jobs"):
        run_pushes(None, [Push(1.0, 0.1)], protocol=SHORT, n_jobs=0)
    with pytest.raises(ValueError, match="scheduler"):
        sweep_pulses(None, PulseGrid((0.5,), (0.1,)), protocol=SHORT, scheduler=" ")
    with pytest.raises(ValueError, match="direction"):
        paper_cases(bw, 2)
    with pytest.raises(ValueError, match="pushes must hold Push"):
        run_pushes(None, [object()], protocol=SHORT)


def test_a_controller_that_cannot_walk_or_misbehaves_is_an_error(gait: Gait) -> None:
    no_thrust = OpenLoop(np.array([0.0, 0.0, 1e5, 1e5, 0.06, 0.06]), name="no thrust")
    with pytest.raises(ValueError, match="'no thrust' does not walk undisturbed.*no_liftoff"):
        warm_start(gait.leg, no_thrust, gait.impact_state, SHORT)

    class Broken:
        name = "broken"

        def actions(self, states: np.ndarray) -> np.ndarray:
            return np.zeros((len(states), 5))

    with pytest.raises(ValueError, match="controller 'broken': actions must return.*shape"):
        run_pushes([Broken()], [Push(1.0, 0.1)], gait=gait, protocol=SHORT)


# ---- exactness ------------------------------------------------------------------------------------


def test_zero_push_changes_nothing_exactly(gait: Gait) -> None:
    cases = run_pushes(None, [Push(0.0, 0.1, onset=0.05), Push(0.0, None)], gait=gait, protocol=SHORT, keep_series=True)
    for c in cases:
        assert c.survived and c.fail_status == "ok"
        assert c.change == {"R_t": 0.0, "R_v": 0.0, "R_e": 0.0}
        assert c.peak_deviation == 0.0
        assert np.array_equal(c.series.impact_states, c.reference_series.impact_states)
        assert np.array_equal(c.series.R_t, c.reference_series.R_t)
    assert [c.recovery for c in cases] == [0, None, 0, None]  # a constant push has no recovery
    # Started at the fixed point, both gaits are periodic from the onset touchdown (against the warmup's).
    assert [(c.settled, c.cycle_period) for c in cases] == [(0, 1), (None, None), (0, 1), (None, None)]
    assert all(c.final_deviation == 0.0 for c in cases)


def test_disturbed_run_is_bit_identical_before_the_onset(gait: Gait, bw: float) -> None:
    lqr = baseline_controllers(gait)["LQR"]
    start = warm_start(gait.leg, lqr, gait.impact_state, SHORT)
    late = 1.5 * start.stride_time  # the push starts half-way through the second stride after the onset touchdown
    c = run_pushes([lqr], [Push.of_bw(-1.0, bw, 0.1, late)], gait=gait, protocol=SHORT, keep_series=True)[0]
    run, ref = c.series, c.reference_series
    assert np.array_equal(run.impact_states[:2], ref.impact_states[:2])
    assert np.array_equal(run.thetas[:2], ref.thetas[:2]) and run.R_t[0] == ref.R_t[0]
    assert run.stride_time[0] == ref.stride_time[0] and np.array_equal(run.terms[0], ref.terms[0])
    assert np.max(np.abs(run.impact_states[2] - ref.impact_states[2])) > 1e-3  # the push acts in stride 1


def test_batched_onsets_equal_per_case_runs_and_share_one_call(
    gait: Gait, bw: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    pushes = [Push.of_bw(0.6, bw, 0.1, onset) for onset in (0.0, 0.07, 0.21)]
    calls: list[tuple[int, bool]] = []
    original = Leg.strides

    def counting(self: Leg, impact_states: np.ndarray, thetas: np.ndarray, **kwargs: object) -> list:
        calls.append((len(np.atleast_2d(impact_states)), kwargs.get("disturbance") is not None))
        return original(self, impact_states, thetas, **kwargs)

    monkeypatch.setattr(Leg, "strides", counting)
    batched = run_pushes(["LQR"], pushes, gait=gait, protocol=SHORT, keep_series=True)
    disturbed = [n for n, d in calls if d]
    assert disturbed and set(disturbed) <= {1, 2, 3} and disturbed[0] == 3  # one call per stride for all onsets
    assert len(disturbed) == SHORT.n_after
    monkeypatch.setattr(Leg, "strides", original)
    single = [run_pushes(["LQR"], [p], gait=gait, protocol=SHORT, keep_series=True)[0] for p in pushes]
    assert as_json(batched) == as_json(single)
    assert len({c.change["R_t"] for c in batched}) == 3  # the onsets do differ


def test_rewards_are_the_papers_phase_3_terms(gait: Gait, bw: float) -> None:
    c = run_pushes(["open-loop"], [Push.of_bw(0.3, bw, 0.1)], gait=gait, protocol=SHORT, keep_series=True)[0]
    s = c.series
    # Re-simulate stride 1 after the onset touchdown without the push (it started after the pulse ended).
    assert s.stride_time[0] > 0.1
    r = gait.leg.stride(s.impact_states[1], s.thetas[1])
    terms = reward_terms(r, STEADY_DISTANCE, SHORT.v_ref)
    assert s.R_t[1] == pytest.approx(total(terms, 3), rel=1e-9)
    assert np.allclose(s.terms[1], [terms[k] for k in ("R_s", "R_f", "R_v", "R_e")], rtol=1e-9)
    ref = c.reference_series
    assert c.reference["R_t"] == pytest.approx(float(np.mean(ref.R_t[:10])), rel=1e-12)
    assert c.change["R_t"] == pytest.approx(
        100 * (np.mean(s.R_t[:10]) - np.mean(ref.R_t[:10])) / abs(np.mean(ref.R_t[:10])), rel=1e-12
    )


def test_recovery_rule_on_a_made_up_run() -> None:
    """Recovery counts touchdowns after the push ended, needs ``recovery_run`` in a row within the tolerance."""
    protocol = RobustnessProtocol(warmup=0, n_strides=8, window=2, steady_window=2, recovery_tol=0.5, recovery_run=3)
    s_star = np.zeros(6)
    # Distances (STATE_SCALE units) at touchdowns 0..8: 0 | 4 0.2 0.8 0.3 0.2 0.1 0.1 0.1
    dist = np.array([0.0, 4.0, 0.2, 0.8, 0.3, 0.2, 0.1, 0.1, 0.1])
    states = np.outer(dist, np.array([0.05, 0, 0, 0, 0, 0]))

    def series(impact: np.ndarray) -> RunSeries:
        return RunSeries(
            ("ok",) * 8,
            impact,
            np.zeros((8, 6)),
            np.full(8, 0.4),
            np.full(8, 0.6),
            np.full(8, 1.5),
            np.ones((8, 4)),
            np.ones(8),
        )

    ref = series(np.tile(s_star, (9, 1)))
    c = case_metrics("x", Push(10.0, 0.1), series(states), ref, protocol)
    assert c.recovery == 4 and c.survived and c.peak_deviation == pytest.approx(4.0)
    # The push lasting until 1.7 s (touchdown 5 at 2.0 s is the first after it): recovery at 5.
    assert case_metrics("x", Push(10.0, 1.7), series(states), ref, protocol).recovery == 5
    # A push that never ends has no recovery; a run that ends backwards is "stalled".
    assert case_metrics("x", Push(10.0, None), series(states), ref, protocol).recovery is None
    back = RunSeries(
        ("ok",) * 8,
        states,
        np.zeros((8, 6)),
        np.full(8, 0.4),
        np.full(8, -0.6),
        np.full(8, -0.5),
        np.ones((8, 4)),
        np.ones(8),
    )
    stalled = case_metrics("x", Push(10.0, 0.1), back, ref, protocol)
    assert not stalled.survived and stalled.fail_status == "stalled" and stalled.recovery is None


def made_up_series(impact: np.ndarray, last: str = "ok") -> RunSeries:
    """A run of ``len(impact) - 1`` strides of 0.4 s at 1.5 m/s through the touchdowns ``impact``, all ok but
    the last, which ends ``last``."""
    m = len(impact) - 1
    return RunSeries(
        ("ok",) * (m - 1) + (last,),
        impact,
        np.zeros((m, 6)),
        np.full(m, 0.4),
        np.full(m, 0.6),
        np.full(m, 1.5),
        np.ones((m, 4)),
        np.ones(m),
    )


@pytest.mark.parametrize(("offset", "settled", "period", "recovery"), [(2.0, 5, 2, None), (0.3, 3, 1, 3)])
def test_settling_on_a_made_up_cycle_offset_from_the_gait(
    offset: float, settled: int, period: int, recovery: int | None
) -> None:
    """A transient decaying onto a 2-cycle ``offset`` (STATE_SCALE units) away from the undisturbed fixed point.

    The cycle alternates between ``s*`` plus ``offset`` in the first angle and in the second, so its two
    touchdowns are ``offset`` apart and both ``offset`` from ``s*``; the transient ``e_m = 3 / 2^m`` is in the
    first speed. Period 2: ``d_2(m) = e_{m-2} - e_m = 9 / 2^m``, within 0.5 from m = 5 on (0.56 at 4). Offset
    2: never period 1, never recovered. Offset 0.3: period 1 within the tolerance, ``d_1(m) = max(0.3, 3 /
    2^m)`` within 0.5 from m = 3 on, and recovered there too (the distance to ``s*`` is the same).
    """
    protocol = RobustnessProtocol(warmup=0, n_strides=20, window=2, steady_window=4, recovery_tol=0.5, recovery_run=3)
    scale = np.array([0.05, 0.05, 0.5, 0.5, 0.1, 0.1])
    s_star = np.array([0.3, -0.2, 1.0, -2.0, 1.4, -0.1])
    m = np.arange(21)
    states = np.tile(s_star, (21, 1))
    states[m % 2 == 0, 0] += offset * scale[0]
    states[m % 2 == 1, 1] += offset * scale[1]
    states[:, 4] += 3.0 * 0.5**m * scale[4]
    d2 = period_distance(states, 2)
    assert np.isnan(d2[:2]).all() and np.allclose(d2[2:], 9.0 * 0.5 ** m[2:], rtol=1e-9)
    ref = made_up_series(np.tile(s_star, (21, 1)))
    c = case_metrics("x", Push(10.0, 0.1), made_up_series(states), ref, protocol)
    assert c.survived and (c.settled, c.cycle_period, c.recovery) == (settled, period, recovery)
    assert c.final_deviation == pytest.approx(offset, rel=1e-9)
    sweep = PulseSweep(PulseGrid((0.1,), (0.1,)), protocol, 100.0, ("x",), (c,))
    assert sweep.settled_elsewhere("x") == (recovery is None)  # offset 2 is another gait; 0.3 recovered
    # Settling counts touchdowns after the push ended: lasting to 2.5 s, the first is 7 (at 2.8 s).
    late = case_metrics("x", Push(10.0, 2.5), made_up_series(states), ref, protocol)
    assert (late.settled, late.cycle_period) == (7, period)
    # No settling under a push that never ends (its final deviation is still the cycle's offset) ...
    never = case_metrics("x", Push(10.0, None), made_up_series(states), ref, protocol)
    assert (never.settled, never.cycle_period) == (None, None) and never.final_deviation == pytest.approx(offset)
    # ... nor in a run that fell (no final deviation either).
    fell = case_metrics("x", Push(10.0, 0.1), made_up_series(states[:10], "fell"), ref, protocol)
    assert not fell.survived and fell.settled is None and math.isnan(fell.final_deviation)


# ---- what the physics gives -----------------------------------------------------------------------


def test_lqr_recovers_sooner_from_a_backward_pulse_but_falls_forward(gait: Gait, bw: float) -> None:
    """The paper's 100 % BW x 0.1 s pulse on the shipped baseline (measured, quick protocol).

    Backward (-x), both recover and the LQR feedback is much faster (4 strides against 13) and loses
    less reward. Forward (+x), the open loop survives (recovering in about 25 strides, its gait being
    open-loop stable, max |lambda| 0.67) but the LQR falls (no lift-off after 5 strides): the linear
    law asks for more vertical thrust than the 4 kN bound (A_y* = 3996 N is already at it) and drives
    both pulse centres to mu = 0, where the clipped loop is not stabilising.
    """
    cases = run_pushes(None, [Push.of_bw(-1.0, bw, 0.1), Push.of_bw(1.0, bw, 0.1)], gait=gait, protocol=QUICK_PROTOCOL)
    ol_back, ol_fwd, lqr_back, lqr_fwd = cases
    assert ol_back.survived and lqr_back.survived
    assert lqr_back.recovery is not None and ol_back.recovery is not None
    assert lqr_back.recovery < ol_back.recovery
    assert lqr_back.change["R_t"] > ol_back.change["R_t"]
    assert ol_fwd.survived and ol_fwd.recovery is not None
    assert not lqr_fwd.survived and lqr_fwd.fail_status == "no_liftoff" and lqr_fwd.recovery is None
    # Fixed-point gaits that recover have settled by then, on their own fixed point (period 1).
    for c in (ol_back, ol_fwd, lqr_back):
        assert c.settled is not None and c.settled <= c.recovery and c.cycle_period == 1
        assert c.final_deviation < QUICK_PROTOCOL.recovery_tol
    assert lqr_fwd.settled is None and math.isnan(lqr_fwd.final_deviation)


def test_larger_pulses_never_survive_where_smaller_ones_fail(gait: Gait) -> None:
    """On this small grid (LQR, forward pulses from the touchdown) survival falls with the amplitude at
    each width. It is not a law: the default sweep has a backward 0.8 s pulse that fails at 1.0 BW
    and is survived at 1.5 BW from the same onset."""
    grid = PulseGrid((0.3, 0.6, 1.0), (0.1, 0.2))
    sweep = sweep_pulses(["LQR"], grid, gait=gait, protocol=SHORT, n_jobs=1, progress=False)
    surv = sweep.survival_map("LQR")
    assert surv.shape == (3, 2)
    assert np.all(np.diff(surv, axis=0) <= 0)
    assert surv[0].all() and not surv[-1].any()  # the grid spans the boundary
    rec = sweep.recovery_map("LQR")
    assert np.isfinite(rec[0]).all() and np.isnan(rec[-1]).all()
    cell = sweep.cube("LQR")[2][1]
    assert len(cell) == 1 and cell[0].push.width == 0.2
    assert cell[0].push.amplitude == pytest.approx(gait.leg.body_weight)


def test_bisection_brackets_survival(gait: Gait, bw: float) -> None:
    (lim,) = constant_push_limits(
        ["LQR"], gait=gait, protocol=SHORT, directions=(-1,), tol=0.02, n_jobs=1, progress=False
    )
    assert lim.controller == "LQR" and lim.direction == -1 and lim.failed_at is not None
    assert 0 < lim.failed_at - lim.survived_at <= lim.tol and lim.evaluations >= 2
    at = run_pushes(
        ["LQR"],
        [
            Push.of_bw(-lim.survived_at, bw),
            Push.of_bw(-lim.failed_at, bw),
            Push.of_bw(-(lim.survived_at + lim.tol), bw),
        ],
        gait=gait,
        protocol=SHORT,
    )
    assert at[0].survived and not at[1].survived and not at[2].survived


# ---- results, files, parallel ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_results(gait: Gait) -> RobustnessResults:
    cases = run_paper_cases(None, gait=gait, protocol=SHORT)
    sweep = sweep_pulses(
        None, PulseGrid((-0.5, 0.5), (0.1,), phases=(0.0, 0.5)), gait=gait, protocol=SHORT, n_jobs=1, progress=False
    )
    limits = constant_push_limits(None, gait=gait, protocol=SHORT, tol=0.1, n_jobs=1, progress=False)
    return RobustnessResults(
        SHORT, gait.leg.body_weight, ("open-loop", "LQR"), cases, sweep, limits, True, {"total": 1.0}
    )


def test_table3_layout(small_results: RobustnessResults, gait: Gait) -> None:
    rows = small_results.table3_rows()
    assert len(rows) == 12
    assert [(r.direction, r.key, r.controller) for r in rows[:2]] == [
        ("+x", "pulse_100bw_0.1s", "open-loop"),
        ("+x", "pulse_100bw_0.1s", "LQR"),
    ]
    assert [r.key for r in rows[::2]] == list(PAPER_PUSHES) * 2 and rows[6].direction == "-x"
    first = rows[0]
    assert (first.disturbance, first.paper_R_t, first.paper_recovery) == ("A = 100% BW, W = 0.1 s", -50.0, 10)
    assert rows[4].kind == "non-vanishing" and rows[4].recovery is None and rows[4].paper_recovery is None
    direct = table3(["LQR"], gait=gait, protocol=SHORT, directions=(1,))
    assert [r.to_dict() for r in direct] == [r.to_dict() for r in rows[:6] if r.controller == "LQR"]
    assert table3_rows([], gait.leg.body_weight) == []


def test_json_round_trip(small_results: RobustnessResults, tmp_path: Path) -> None:
    path = small_results.save(tmp_path / "r.json")
    back = RobustnessResults.load(path)
    assert json.dumps(back.to_dict(), sort_keys=True) == json.dumps(small_results.to_dict(), sort_keys=True)
    assert back.protocol == SHORT and back.sweep.grid == small_results.sweep.grid
    c, b = small_results.cases[0], back.cases[0]
    assert np.array_equal(c.series.impact_states, b.series.impact_states) and c.series.status == b.series.status
    assert isinstance(back.limits[0], PushLimit) and isinstance(back.sweep, PulseSweep)
    assert np.array_equal(back.sweep.survival_map("LQR"), small_results.sweep.survival_map("LQR"))
    # A case that failed early has NaN final speed; it survives the trip as NaN.
    failed = [x for x in back.cases if not x.survived and x.failed_at is not None]
    assert failed and all(math.isnan(x.final_velocity) for x in failed)
    # Results written before settled / cycle_period / final_deviation existed still load, without them.
    settled = next(x for x in small_results.cases if x.settled is not None)
    old = settled.to_dict()
    assert old["cycle_period"] == 1 and old["final_deviation"] is not None
    for key in ("settled", "cycle_period", "final_deviation"):
        del old[key]
    older = CaseResult.from_dict(old)
    assert older.settled is None and older.cycle_period is None and math.isnan(older.final_deviation)
    assert older.recovery == settled.recovery and older.change == settled.change


def test_determinism_and_n_jobs(gait: Gait, bw: float) -> None:
    pushes = [Push.of_bw(0.6, bw, 0.4), Push.of_bw(-0.14, bw)]
    one = run_pushes(None, pushes, gait=gait, protocol=SHORT)
    again = run_pushes(None, pushes, gait=gait, protocol=SHORT)
    two = run_pushes(None, pushes, gait=gait, protocol=SHORT, n_jobs=2)
    assert as_json(one) == as_json(again) == as_json(two)
    assert parallel_map(divmod, [(7, 2), (9, 4)], n_jobs=1) == [(3, 1), (2, 1)]


def test_section_and_files(small_results: RobustnessResults, tmp_path: Path) -> None:
    from sebic.report.document import Document
    from sebic.report.robustness_figures import write_figures
    from sebic.report.robustness_section import add_robustness_section

    doc = Document(out_dir=tmp_path / "report", title="t")
    add_robustness_section(doc, small_results)
    md = doc.markdown()
    assert "## Robustness to pushes at the hip" in md and "A = 60% BW, W = 0.4 s" in md and "(-95 %)" in md
    assert "| settled in (period) | final deviation |" in md and "settle on a different cycle" in md
    assert len(doc.figures) == 8 and "robustness_pulse_sweep" in doc.figures
    with pytest.raises(ValueError, match="RobustnessResults"):
        add_robustness_section(doc, {})
    paths = write_csv(small_results, tmp_path / "csv") + write_figures(small_results, tmp_path / "fig")
    assert {p.name for p in paths} >= {
        "table3.csv",
        "pulse_sweep.csv",
        "push_limits.csv",
        "pulse_sweep.png",
        "push_limits.png",
        "case_constant_14bw_bwd.png",
    }
    with open(tmp_path / "csv" / "table3.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 12 and rows[0]["paper_R_t"] == "-50" and rows[4]["recovery"] == ""
    assert rows[4]["settled"] == "" and float(rows[4]["final_deviation"]) > 0
    assert (rows[7]["controller"], rows[7]["cycle_period"]) == ("LQR", "1")
    with open(tmp_path / "csv" / "pulse_sweep.csv", newline="") as fh:
        sweep = list(csv.DictReader(fh))
    assert {"settled", "cycle_period", "final_deviation"} <= set(sweep[0])


def test_save_results_writes_its_files(tmp_path: Path) -> None:
    """Quick study on the baseline's open loop only (2 jobs), saved as JSON and CSV."""
    results = compute_robustness(["open-loop"], quick=True, n_jobs=2, progress=False)
    paths = save_results(results, tmp_path)
    names = {p.name for p in paths}
    assert {"robustness.json", "table3.csv", "pulse_sweep.csv", "push_limits.csv"} <= names
    back = RobustnessResults.load(tmp_path / "robustness.json")
    assert back.quick and back.controllers == ("open-loop",) and len(back.cases) == 6
    assert all(p.exists() for p in paths)


def test_cases_only_study_holds_the_paper_cases_and_nothing_else(tmp_path: Path) -> None:
    """Quick protocol, open loop: the paper's cases both ways as in the whole study, no sweep, no limits."""
    whole = compute_robustness(["open-loop"], quick=True, progress=False)
    cases = compute_robustness(["open-loop"], quick=True, cases_only=True, progress=False)
    assert cases.sweep is None and cases.limits == () and set(cases.timings) == {"paper cases", "total"}
    assert [c.to_dict() for c in cases.cases] == [c.to_dict() for c in whole.cases]
    names = {p.name for p in save_results(cases, tmp_path)}
    assert "pulse_sweep.csv" not in names and RobustnessResults.load(tmp_path / "robustness.json").sweep is None


def test_dask_cluster_gives_the_joblib_results(gait: Gait, bw: float) -> None:
    from dask.distributed import Client, LocalCluster

    pushes = [Push.of_bw(-0.6, bw, 0.2), Push.of_bw(0.3, bw, 0.1, 0.1)]
    local = run_pushes(["LQR"], pushes, gait=gait, protocol=SHORT)
    # Two worker threads: with one, joblib's effective n_jobs is 1 and it runs the tasks in this process.
    cluster = LocalCluster(n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None)
    try:
        on_dask = run_pushes(["LQR"], pushes, gait=gait, protocol=SHORT, scheduler=cluster.scheduler_address)
        with Client(cluster.scheduler_address) as client:  # the tasks ran on the cluster's worker
            prefixes = client.run_on_scheduler(lambda dask_scheduler: list(dask_scheduler.task_prefixes))
    finally:
        cluster.close()
    assert any("_indexed" in p for p in prefixes), prefixes
    assert as_json(on_dask) == as_json(local)
