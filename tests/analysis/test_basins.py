"""The basin study: s* returns for every controller, the sampling's radii, norms and seeding, the
admissibility rule, the early-exit runs against their definition, a lower share further out, the
bisection's bracket, determinism across chunking and n_jobs, JSON round trips and profile checks."""

from __future__ import annotations

import dataclasses
import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from sebic import profiles
from sebic.analysis.basins import (
    AWAY,
    DEFAULT_RADII,
    RAYS,
    RETURNED,
    BasinResults,
    BasinSampling,
    RaySearch,
    ReturnCriterion,
    admissible,
    compute_basins,
    profile_controllers,
    reference_states,
    return_runs,
    row_actions,
    summary_lines,
)
from sebic.analysis.basins.runs import ray_search
from sebic.analysis.basins.sampling import perturbed, ray_directions
from sebic.model import STATE_SCALE, scaled_distance

PAPER = profiles.load("paper")
GAIT = PAPER.baseline_gait()
S_STAR = GAIT.impact_state
TINY = BasinSampling(samples=6, radii=(1.0, 12.0), seed=3)
NO_HALVING = RaySearch(upper=2.0, tol=2.0)


@pytest.fixture(scope="module")
def controllers():
    return {c.name: c for c in profile_controllers(PAPER, ("open-loop", "lqr", "rl"), GAIT)}


@pytest.fixture(scope="module")
def references(controllers):
    return {name: reference_states(GAIT.leg, c, S_STAR) for name, c in controllers.items()}


@pytest.fixture(scope="module")
def tiny():
    """A tiny study of the open loop and the (batch-dependent) policy, one job, chunks of 4."""
    return compute_basins(PAPER, ("open-loop", "rl"), TINY, search=NO_HALVING, gait=GAIT, chunk=4, n_jobs=1)


# ---- the sampling ------------------------------------------------------------------------------


def test_the_samples_lie_on_their_shells_with_equal_counts_in_shell_major_order() -> None:
    sampling = BasinSampling(samples=403, radii=(0.0, 0.5, 2.0, 7.0), seed=11)
    assert sampling.counts == (101, 101, 101, 100)
    states, drawn = sampling.draw(GAIT.leg, S_STAR)
    assert states.shape == (403, 6)
    radius = np.linalg.norm((states - S_STAR) / STATE_SCALE, axis=1)
    np.testing.assert_allclose(radius, np.array(sampling.radii)[sampling.radius_index], rtol=1e-12, atol=1e-12)
    assert np.all(states[:101] == S_STAR), "radius 0 is s* itself"
    assert drawn == (101, 101, 101, 100), "every draw this close is an admissible touchdown"
    assert np.all(admissible(GAIT.leg, states))


def test_the_directions_are_uniform_on_the_sphere_and_seeded() -> None:
    sampling = BasinSampling(samples=4000, radii=(1.0,), seed=0)
    states, _ = sampling.draw(GAIT.leg, S_STAR)
    u = (states - S_STAR) / STATE_SCALE
    assert np.max(np.abs(u.mean(axis=0))) < 0.03  # E[u] = 0; sd of a mean of 4000 about 0.007
    np.testing.assert_allclose(np.mean(u**2, axis=0), 1 / 6, atol=0.01)  # E[u_i^2] = 1/6
    again, _ = sampling.draw(GAIT.leg, S_STAR)
    other, _ = dataclasses.replace(sampling, seed=1).draw(GAIT.leg, S_STAR)
    assert np.array_equal(states, again) and not np.array_equal(states, other)


def test_a_shell_does_not_depend_on_the_other_shells() -> None:
    a, _ = BasinSampling(samples=20, radii=(1.0, 3.0), seed=5).draw(GAIT.leg, S_STAR)
    b, _ = BasinSampling(samples=30, radii=(1.0, 3.0, 9.0), seed=5).draw(GAIT.leg, S_STAR)
    assert np.array_equal(a, b[:20])


def test_a_smaller_sampling_is_the_first_of_each_shell_of_a_larger_one() -> None:
    """Same seed and radii, with redraws (radius 40 rejects draws): the smaller sampling's touchdowns are
    the larger's at ``indices_in``, so two studies are paired on them."""
    radii = (1.0, 40.0)
    small, big = BasinSampling(samples=8, radii=radii, seed=2), BasinSampling(samples=30, radii=radii, seed=2)
    a, drawn = small.draw(GAIT.leg, S_STAR)
    b, _ = big.draw(GAIT.leg, S_STAR)
    assert drawn[1] > small.counts[1]  # the far shell redrew
    idx = small.indices_in(big)
    assert idx.tolist() == [0, 1, 2, 3, 15, 16, 17, 18]
    assert np.array_equal(a, b[idx])
    with pytest.raises(ValueError, match="seed and radii"):
        small.indices_in(BasinSampling(samples=30, radii=radii, seed=3))
    with pytest.raises(ValueError, match="exceed"):
        big.indices_in(small)


def test_admissible_touchdowns_have_the_foot_coming_down_and_the_leg_standing() -> None:
    up = S_STAR.copy()
    up[5] = 5.0  # the hip rises faster than the leg can lengthen: the foot leaves the ground
    crouched = S_STAR.copy()
    crouched[1] = -2.8  # knee folded: hip below the fall height
    assert admissible(GAIT.leg, np.array([S_STAR, up, crouched])).tolist() == [True, False, False]


def test_far_out_inadmissible_draws_are_drawn_again() -> None:
    sampling = BasinSampling(samples=40, radii=(40.0,), seed=0)
    states, drawn = sampling.draw(GAIT.leg, S_STAR)
    assert drawn[0] > 40 and np.all(admissible(GAIT.leg, states))
    with pytest.raises(ValueError, match="radius 400"):
        BasinSampling(samples=4, radii=(400.0,), max_draws=2).draw(GAIT.leg, S_STAR)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"radii": (1.0, 1.0)}, "strictly increasing"),
        ({"radii": (-1.0,)}, "radii"),
        ({"radii": ()}, "radii"),
        ({"samples": 3, "radii": (1.0, 2.0, 3.0, 4.0)}, "samples"),
        ({"seed": -1}, "seed"),
    ],
)
def test_bad_sampling_is_refused_naming_the_field(kwargs: dict, needle: str) -> None:
    with pytest.raises(ValueError, match=needle):
        BasinSampling(**kwargs)


def test_the_defaults_are_the_documented_ones() -> None:
    sampling, criterion, search = BasinSampling(), ReturnCriterion(), RaySearch()
    assert sampling.samples == 2000 and sampling.radii == DEFAULT_RADII and sampling.counts == (250,) * 8
    assert (criterion.horizon, criterion.recovery_tol, criterion.recovery_run) == (30, 0.5, 3)
    assert search.upper / 2**search.halvings <= search.tol < search.upper / 2 ** (search.halvings - 1)


# ---- the runs ----------------------------------------------------------------------------------


def test_s_star_returns_for_every_controller(controllers, references) -> None:
    for name, c in controllers.items():
        outcomes, when, _ = return_runs(GAIT.leg, c, S_STAR[None, :], references[name], ReturnCriterion())
        assert outcomes == (RETURNED,), name
        assert when[0] is not None and when[0] <= 5, (name, when)  # 5: the warmup before the reference
    for name in ("open-loop", "LQR"):
        assert np.max(scaled_distance(references[name], S_STAR[None, :])) < 1e-9, "their gait is s* itself"


def test_the_early_exit_outcome_matches_the_full_run(controllers, references) -> None:
    """Against a plain 30-stride run per sample, the return rule applied afterwards."""
    leg, c, ref, crit = GAIT.leg, controllers["RL"], references["RL"], ReturnCriterion()
    states, _ = BasinSampling(samples=6, radii=(2.0, 6.0), seed=2).draw(leg, S_STAR)
    outcomes, when, _ = return_runs(leg, c, states, ref, crit)
    for s0, outcome, w in zip(states, outcomes, when, strict=True):
        s, close, status = s0.copy(), [bool(scaled_distance(s0[None, :], ref)[0] <= 0.5)], "ok"
        for _ in range(crit.horizon):
            r = leg.stride(s, c.actions(s[None, :])[0])
            if not r.ok:
                status = r.status.label
                break
            s = r.impact_state
            close.append(bool(scaled_distance(s[None, :], ref)[0] <= 0.5))
        first = next((j for j in range(len(close) - 2) if all(close[j : j + 3])), None)
        if first is not None:
            assert (outcome, w) == (RETURNED, first)
        else:
            assert w is None and outcome == (AWAY if status == "ok" else status)


def test_the_lqr_returns_less_often_from_further_out(controllers, references) -> None:
    leg, crit = GAIT.leg, ReturnCriterion()
    shares = []
    for radius in (2.0, 24.0):
        states, _ = BasinSampling(samples=16, radii=(radius,), seed=0).draw(leg, S_STAR)
        outcomes, _, _ = return_runs(leg, controllers["LQR"], states, references["LQR"], crit)
        shares.append(np.mean([o == RETURNED for o in outcomes]))
    assert shares[0] == 1.0 and shares[1] < 0.9, shares


def test_row_actions_are_those_of_each_row_alone(controllers) -> None:
    states = perturbed(S_STAR, 3.0, ray_directions())
    rl = controllers["RL"]
    alone = np.vstack([rl.actions(s[None, :]) for s in states])
    assert np.array_equal(row_actions(rl, states), alone)


def test_the_bisection_brackets_the_returning_radius(controllers, references) -> None:
    lo, hi, failure, _ = ray_search(
        GAIT.leg, controllers["LQR"], S_STAR, references["LQR"], ReturnCriterion(), upper=8.0, halvings=3
    )
    minus_theta_hip = RAYS.index((0, -1))
    assert 0 < lo[minus_theta_hip] < hi[minus_theta_hip] == lo[minus_theta_hip] + 1.0  # 8 / 2**3
    assert failure[minus_theta_hip] != RETURNED
    capped = np.isnan(hi)
    assert np.all(lo[capped] == 8.0) and all(failure[k] == RETURNED for k in np.flatnonzero(capped))


# ---- the study and its results ------------------------------------------------------------------


def test_the_study_is_reproducible_across_chunks_and_jobs(tiny) -> None:
    again = compute_basins(PAPER, ("open-loop", "rl"), TINY, search=NO_HALVING, gait=GAIT, chunk=5, n_jobs=2)
    assert again == tiny
    assert again.to_dict() | {"wall_time": None} == tiny.to_dict() | {"wall_time": None}
    assert tiny.names == ("open-loop", "RL")


def test_the_shares_count_the_returned_samples(tiny) -> None:
    for c in tiny.controllers:
        by_radius = tiny.shares_by_radius(c.name)
        ret = c.returned
        assert by_radius.tolist() == [float(np.mean(ret[:3])), float(np.mean(ret[3:]))]
        assert tiny.share(c.name) == float(np.mean(ret))
    assert len(summary_lines(tiny)) == 1 + 2 * len(tiny.controllers)


def test_results_round_trip_through_json(tiny, tmp_path: Path) -> None:
    path = tiny.save(tmp_path / "basins.json")
    back = BasinResults.load(path, PAPER)
    assert back == tiny and back.wall_time == pytest.approx(tiny.wall_time)
    assert BasinResults.from_dict(json.loads(json.dumps(tiny.to_dict()))) == tiny
    with pytest.raises(ValueError, match="belongs to profile 'paper', not to 'realisable'"):
        BasinResults.load(path, profiles.load("realisable"))


def test_a_policy_of_another_profile_is_refused() -> None:
    with pytest.raises(ValueError, match="belongs to profile 'realisable'"):
        profile_controllers(PAPER, [profiles.load("realisable").policy_path()], GAIT)


def test_rl_and_rl_push_name_the_profiles_own_policies() -> None:
    real = profiles.load("realisable")
    rl, push = profile_controllers(real, ["rl", "RL-push"])
    assert (rl.name, push.name) == ("RL", "RL+push")
    assert rl.meta["profile"] == push.meta["profile"] == "realisable"
    assert push.meta["phase"] == 4 and rl.meta["phase"] == 3
    without = dataclasses.replace(profiles.load("paper"), push_policy="")
    with pytest.raises(FileNotFoundError, match="profile 'paper' ships no rl-push policy"):
        profile_controllers(without, ["rl-push"], GAIT)
    with pytest.raises(ValueError, match="policy kind must be one of rl, rl-push"):
        real.policy_path("ppo")


@pytest.mark.parametrize("name", ["paper", "realisable"])
def test_the_shipped_basins_load_for_their_profile(name: str) -> None:
    prof = profiles.load(name)
    with resources.as_file(resources.files("sebic") / "data" / f"basins_{name}.json") as path:
        results = BasinResults.load(path, prof)
    pushed = ("RL+push",) if prof.push_policy else ()  # the push-trained policy, where shipped
    assert results.sampling == BasinSampling() and results.names == ("open-loop", "LQR", "MPC", "RL", *pushed)
    assert results.s_star == tuple(prof.baseline_gait().impact_state)
    unstable = prof.baseline_gait().max_multiplier > 1.0  # the realisable gait's open loop (|lambda| 1.22)
    for c in results.controllers:
        share = results.shares_by_radius(c.name)[0]
        if c.name == "open-loop" and unstable:
            assert share < 0.5, share  # an unstable open loop does not return from a small push
        else:
            assert share >= 0.9, c.name


def _assert_lookahead_ends_reproduce(prof: profiles.Profile, gait, results: BasinResults) -> None:
    """The registry's lookahead around ``gait``, re-run from the first and last touchdowns of
    ``results`` (radius 1 and 24), gives their stored outcomes and return strides."""
    states, _ = results.sampling.draw(gait.leg, gait.impact_state)
    (lookahead,) = profile_controllers(prof, ["lookahead"], gait)
    ref = reference_states(gait.leg, lookahead, gait.impact_state)
    picks = [0, len(states) - 1]
    outcomes, strides, _ = return_runs(gait.leg, lookahead, states[picks], ref, results.criterion)
    stored = results.controller("lookahead")
    assert list(outcomes) == [stored.outcomes[i] for i in picks]
    assert list(strides) == [stored.return_strides[i] for i in picks]


def test_the_shipped_lookahead_basin_is_paired_with_the_shipped_set_and_reproduces() -> None:
    """`basins_realisable_lookahead.json`: the registry's lookahead on 400 touchdowns of the realisable
    baseline, the first 50 of each shell of the shipped 2,000 (same seed and radii); re-run here, its
    first and last touchdowns (radius 1 and 24) give the stored outcomes and return strides."""
    prof = profiles.load("realisable")
    with resources.as_file(resources.files("sebic") / "data" / "basins_realisable_lookahead.json") as path:
        results = BasinResults.load(path, prof)
    with resources.as_file(resources.files("sebic") / "data" / "basins_realisable.json") as path:
        shipped = BasinResults.load(path, prof)
    gait = prof.baseline_gait()
    assert results.names == ("lookahead",) and results.gait is None and results.s_star == shipped.s_star
    assert results.sampling == BasinSampling(samples=400) and results.criterion == shipped.criterion
    results.sampling.indices_in(shipped.sampling)  # paired: raises if not
    _assert_lookahead_ends_reproduce(prof, gait, results)


def test_the_shipped_capped_basin_is_of_the_capped_gait_and_reproduces() -> None:
    """`basins_realisable_capped.json`: open loop, LQR, MPC and the lookahead on 400 touchdowns around
    the realisable gait capped at 23.5 BW (`gait_realisable_capped.json`, its own fixed point and gains);
    re-run here, the lookahead's first and last touchdowns (radius 1 and 24) give the stored outcomes
    and return strides."""
    from sebic.optim import Gait

    prof = profiles.load("realisable")
    with resources.as_file(resources.files("sebic") / "data" / "basins_realisable_capped.json") as path:
        results = BasinResults.load(path, prof)
    with resources.as_file(resources.files("sebic") / "data" / "gait_realisable_capped.json") as path:
        gait = Gait.load(path)
    assert results.gait == "gait_realisable_capped.json" and results.s_star == tuple(gait.impact_state)
    assert results.names == ("open-loop", "LQR", "MPC", "lookahead")
    assert results.sampling == BasinSampling(samples=400)
    _assert_lookahead_ends_reproduce(prof, gait, results)
