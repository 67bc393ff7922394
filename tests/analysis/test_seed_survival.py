"""A seed's robustness record against hand counts of made-up cases, the statistics over seeds it feeds,
and the report's per-seed Table 3."""

from __future__ import annotations

import math

import pytest

from sebic.analysis.robustness import CaseResult, PulseGrid, PulseSweep, Push, RobustnessProtocol, RobustnessResults
from sebic.analysis.seed_survival import ROBUSTNESS_SHARES, fallen_record, robustness_record, with_survival
from sebic.report.seed_section import table3_by_seed

BW = 68.67
ZERO = {"R_t": 0.0, "R_v": 0.0, "R_e": 0.0}


def made_case(controller: str, push: Push, survived: bool, recovery: int | None, v: float, settled=None) -> CaseResult:
    return CaseResult(
        controller, push, survived, None if survived else 3, "ok" if survived else "fell", ZERO, ZERO, ZERO,
        (0, 10), recovery, 1.0, v, v if survived else math.nan, settled,
    )  # fmt: skip


def made_results() -> RobustnessResults:
    protocol = RobustnessProtocol()
    paper = [
        made_case("RL", Push.of_bw(1.0, BW, 0.1, key="pulse_100bw_0.1s"), True, 6, 1.50),
        made_case("RL", Push.of_bw(-1.0, BW, 0.1, key="pulse_100bw_0.1s"), True, None, 1.89, settled=12),
        made_case("RL", Push.of_bw(0.14, BW, None, key="constant_14bw"), True, None, 1.80),
        made_case("RL", Push.of_bw(-0.14, BW, None, key="constant_14bw"), False, None, 0.3),
        made_case("LQR", Push.of_bw(1.0, BW, 0.1, key="pulse_100bw_0.1s"), False, None, 0.0),
    ]
    grid = PulseGrid((0.3, 0.6), (0.1,), (0.0, 0.5))
    sweep_cases = [
        made_case("RL", Push.of_bw(0.3, BW, 0.1), True, 4, 1.52),  # kept: 1.52 within 5 % of 1.5
        made_case("RL", Push.of_bw(0.3, BW, 0.1, 0.5), True, None, 1.60),  # not kept: 6.7 % off
        made_case("RL", Push.of_bw(0.6, BW, 0.1), True, 5, 1.46),
        made_case("RL", Push.of_bw(0.6, BW, 0.1, 0.5), False, None, 0.0),
    ]
    sweep = PulseSweep(grid, protocol, BW, ("RL",), tuple(sweep_cases))
    return RobustnessResults(protocol, BW, ("RL", "LQR"), tuple(paper), sweep, ())


def test_record_counts_survival_recovery_and_the_speed_band_by_hand() -> None:
    r = robustness_record(made_results(), "RL")
    # 8 RL pushes, 6 survived; 6 vanishing (2 paper, 4 sweep), 3 recovered (6, 4, 5 strides)
    assert r["survival"] == 6 / 8 and r["recovery"] == 3 / 6
    assert r["sweep_survival"] == 3 / 4 and r["sweep_recovery"] == 2 / 4
    # within 5 % of 1.5 m/s after a vanishing push: 1.50, 1.52, 1.46 (not 1.89, 1.60, nor the fall)
    assert r["speed_kept"] == 3 / 6
    rows = {(c["key"], c["direction"]): c for c in r["table3"]}
    assert set(rows) == {("pulse_100bw_0.1s", "+x"), ("pulse_100bw_0.1s", "-x"), ("constant_14bw", "+x"),
                         ("constant_14bw", "-x")}  # fmt: skip
    assert rows[("pulse_100bw_0.1s", "-x")]["settled"] == 12 and rows[("pulse_100bw_0.1s", "-x")]["recovery"] is None
    assert rows[("constant_14bw", "-x")]["final_velocity"] is None and not rows[("constant_14bw", "-x")]["survived"]
    lqr = robustness_record(made_results(), "LQR")
    assert lqr["survival"] == 0.0 and lqr["sweep_survival"] is None  # the sweep did not run the LQR
    with pytest.raises(ValueError, match="no case of controller 'MPC'"):
        robustness_record(made_results(), "MPC")


def test_with_survival_gives_each_share_its_iqm_over_seeds_and_the_report_its_table3() -> None:
    summaries = [{"seed": s, "final": {"mean_return": 5.0 + s}, "curve": []} for s in (0, 1, 2, 3)]
    good = robustness_record(made_results(), "RL")
    records = {0: good, 1: good, 2: fallen_record(), 3: {**good, "recovery": 1.0}}
    out = with_survival({"seeds": [0, 1, 2, 3], "summaries": summaries}, records, "full")
    assert out["survival"] == {"0": 0.75, "1": 0.75, "2": 0.0, "3": 0.75}
    # IQM of 4 values drops the lowest and the highest: recovery (0.5, 0.5, 0, 1) -> 0.5
    assert out["statistics"]["recovery"]["iqm"] == 0.5 and out["statistics"]["survival"]["iqm"] == 0.75
    assert set(ROBUSTNESS_SHARES) <= set(out["statistics"])
    table = table3_by_seed(out).splitlines()
    # Table 3's order: the forward pushes, then the backward ones
    assert table[0] == "| seed | pulse_100bw_0.1s +x | constant_14bw +x | pulse_100bw_0.1s -x | constant_14bw -x |"
    assert table[2] == "| 0 | 6, 1.50 m/s | walks, 1.80 m/s | elsewhere after 12, 1.89 m/s | falls |"
    assert table[4] == "| 2 | does not walk | does not walk | does not walk | does not walk |"
    assert table3_by_seed({"summaries": summaries}) is None
