"""The shipped artefacts the report reads, per profile: the baseline gait, the policy and its 100-stride
evaluation beside the baseline's controllers, and the studies shipped as JSON in ``sebic/data``
(speed family, gait frontier, robustness, basins). Nothing here trains, optimises or runs a study:
a study that is not shipped is None, and the report says so.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib.resources import as_file, files
from pathlib import Path
from typing import Any

import numpy as np

from sebic import profiles
from sebic.analysis.basins import BasinResults
from sebic.analysis.profile_controllers import profile_controllers
from sebic.analysis.robustness import RobustnessResults, merge_studies
from sebic.control import PolicyEvaluation, baseline_controllers, evaluate_controller, resolve
from sebic.optim import Gait
from sebic.optim.frontier import GaitFrontier
from sebic.optim.speed_family import SpeedFamily
from sebic.report.claims import ProfileEvidence

#: Strides of every controller's evaluation from its baseline's fixed point.
EVAL_STRIDES = 100
#: Sampling step (s) of the stance force handed to the two-Gaussian fit.
FIT_DT = 2.0e-4
#: Shipped study files (``sebic/data``), by study; ``{profile}`` is the profile's name.
STUDY_FILES = {
    "speed family": "speed_family_{profile}.json",
    "frontier": "frontier_{profile}.json",
    "co-designed frontier": "frontier_{profile}_codesign.json",
    "bounded co-designed frontier": "frontier_{profile}_robust.json",
    "robustness": "robustness_{profile}.json",
    "observer robustness": "robustness_{profile}_observer.json",
    "guarded robustness": "robustness_{profile}_guarded.json",
    "co-designed robustness": "robustness_{profile}_codesign.json",
    "push-aware robustness": "robustness_{profile}_oracle.json",
    "capped robustness": "robustness_{profile}_capped.json",
    "basins": "basins_{profile}.json",
    "lookahead basins": "basins_{profile}_lookahead.json",
    "capped basins": "basins_{profile}_capped.json",
    "seeds": "seeds_{profile}.json",
}
#: Basin studies beside the shipped set (``make basins``): the lookahead's on the baseline, and the
#: gait capped at the profile's ``--max-peak-bw``'s (every model-based controller).
MORE_BASINS = ("lookahead basins", "capped basins")
#: Seed studies of other configurations than the default (``make seeds-variants``), beside
#: ``seeds_PROFILE.json``: label -> file name.
SEED_VARIANTS = {
    "plain TD3, survey gait": "seeds_{profile}_plain.json",
    "cold start": "seeds_{profile}_cold.json",
    "failed R_s partial": "seeds_{profile}_partial.json",
    "short warm start": "seeds_{profile}_short.json",
    "phase 1 skipped": "seeds_{profile}_skip.json",
    "1,000 demonstrations": "seeds_{profile}_demos.json",
    "fast learner": "seeds_{profile}_fast.json",
    "encoded state": "seeds_{profile}_encoded.json",
    "push stage": "seeds_{profile}_push.json",
    "slips simulated": "seeds_{profile}_slips.json",
    "static friction 0.8": "seeds_{profile}_mu08.json",
    "static friction 0.8, fast learner": "seeds_{profile}_mu08_fast.json",
    "static friction 0.8, residual on the LQR": "seeds_{profile}_mu08_residual.json",
    "static friction 0.8, the default": "seeds_{profile}_mu08_residual_short.json",
    "the default, cold start": "seeds_{profile}_residual_cold.json",
    "the default, encoded state": "seeds_{profile}_encoded_residual.json",
}
#: Seed studies trained on another profile than the one they sit beside: label -> that profile's name
#: (a profile file, not shipped: ``examples/realisable_mu08.toml``, the realisable leg on a ground of
#: static friction 0.8).
VARIANT_PROFILES = {
    "static friction 0.8": "{profile}-mu08",
    "static friction 0.8, fast learner": "{profile}-mu08",
    "static friction 0.8, residual on the LQR": "{profile}-mu08",
    "static friction 0.8, the default": "{profile}-mu08",
}


def data_file(name: str) -> Path | None:
    """``sebic/data/<name>`` if it is shipped, else None."""
    entry = files("sebic.data").joinpath(name)
    if not entry.is_file():
        return None
    with as_file(entry) as path:
        return Path(path)


def _read(name: str) -> dict[str, Any] | None:
    path = data_file(name)
    return None if path is None else json.loads(path.read_text())


def study_file(study: str, profile: str) -> str:
    """The file name of ``study`` (:data:`STUDY_FILES`) for ``profile``."""
    return STUDY_FILES[study].format(profile=profile)


def load_family(profile: str) -> SpeedFamily | None:
    data = _read(study_file("speed family", profile))
    return None if data is None else SpeedFamily.from_dict(data)


def load_frontier(profile: str, study: str = "frontier") -> GaitFrontier | None:
    """The shipped ``study`` (``"frontier"``, ``"co-designed frontier"`` or ``"bounded co-designed
    frontier"``) of ``profile``; ``ValueError``
    if it belongs to another profile."""
    data = _read_for(study_file(study, profile), profile)
    return None if data is None else GaitFrontier.from_dict(data)


def load_gait_robustness(profile: str, study: str = "co-designed robustness") -> tuple[RobustnessResults, Gait] | None:
    """A shipped robustness study of another gait of ``profile`` than its baseline (``sebic robustness
    --gait``; ``study``: ``co-designed robustness`` or ``capped robustness``) and that gait (the file the
    study records, in ``sebic/data``); None if not shipped."""
    data = _read_for(study_file(study, profile), profile)
    if data is None:
        return None
    results = RobustnessResults.from_dict(data)
    path = data_file(results.gait or "")
    if path is None:
        raise ValueError(f"{study_file(study, profile)}: its gait {results.gait!r} is not shipped")
    return results, Gait.load(path)


#: Studies of one controller each, run apart and joined to the profile's robustness study where shipped.
JOINED_STUDIES = ("observer robustness", "guarded robustness")


def load_robustness(profile: str) -> RobustnessResults | None:
    """The shipped robustness study of ``profile``, joined by each of :data:`JOINED_STUDIES` that is
    shipped (the push observer's, ``sebic robustness --controllers observer``, and the guarded
    observer's, each run apart; :func:`~sebic.analysis.robustness.merge.merge_studies`).
    ``ValueError`` if a file belongs to another profile or the studies differ in what they measured."""
    data = _read(study_file("robustness", profile))
    if data is None:
        return None
    results = RobustnessResults.from_dict(data)
    profiles.load(profile).check(results.profile, f"sebic/data/{study_file('robustness', profile)}")
    for study in JOINED_STUDIES:
        more = _read_for(study_file(study, profile), profile)
        if more is not None:
            results = merge_studies(results, RobustnessResults.from_dict(more))
    return results


def load_seeds(profile: str) -> dict[str, Any] | None:
    """The shipped multi-seed training of ``profile`` (``seeds.json`` of ``sebic train --seeds``;
    ``ValueError`` if it belongs to another profile)."""
    return _read_for(study_file("seeds", profile), profile)


def load_oracle_robustness(profile: str) -> RobustnessResults | None:
    """The shipped cases-only study of the lookahead and the oracle (the lookahead told the push) of
    ``profile`` (``sebic robustness --controllers lookahead,oracle --cases-only``); None if not shipped."""
    data = _read_for(study_file("push-aware robustness", profile), profile)
    return None if data is None else RobustnessResults.from_dict(data)


def _read_for(name: str, profile: str) -> dict[str, Any] | None:
    """``sebic/data/<name>`` as JSON (None if not shipped), refused if it records another profile."""
    data = _read(name)
    if data is not None:
        profiles.load(profile).check(data.get("profile"), f"sebic/data/{name}")
    return data


def load_seed_variants(profile: str) -> dict[str, dict[str, Any]]:
    """The shipped seed studies of ``profile``'s other configurations (:data:`SEED_VARIANTS`), by label;
    each must record ``profile``, or for a variant of :data:`VARIANT_PROFILES` that profile
    (``ValueError`` otherwise)."""
    studies = {}
    for label, pattern in SEED_VARIANTS.items():
        name, own = pattern.format(profile=profile), VARIANT_PROFILES.get(label, "{profile}").format(profile=profile)
        data = _read_for(name, profile) if own == profile else _read(name)
        if data is not None and data.get("profile") != own:
            raise ValueError(f"sebic/data/{name} belongs to profile {data.get('profile')!r}, not to {own!r}")
        studies[label] = data
    return {label: data for label, data in studies.items() if data is not None}


def load_basins(profile: str, study: str = "basins") -> BasinResults | None:
    """A shipped basin study of ``profile`` (``study``: ``basins``, ``lookahead basins`` or ``capped
    basins``); None if not shipped. A study of another gait must name a gait shipped beside it."""
    path = data_file(study_file(study, profile))
    if path is None:
        return None
    results = BasinResults.load(path, profiles.load(profile))
    if results.gait is not None and data_file(results.gait) is None:
        raise ValueError(f"{path.name}: its gait {results.gait!r} is not shipped")
    return results


@dataclass
class ProfileArtefacts:
    """One profile's shipped artefacts: the ``profile``, its baseline ``gait``, its ``policy`` (None:
    none could be loaded, ``policy_note`` says why; otherwise where it came from), the ``evaluations``
    by controller name (open loop, LQR, the policy) over :data:`EVAL_STRIDES` strides from the gait, and
    the shipped studies (None when not shipped)."""

    profile: profiles.Profile
    gait: Gait
    policy: Any
    policy_note: str
    evaluations: dict[str, PolicyEvaluation] = field(default_factory=dict)
    family: SpeedFamily | None = None
    frontier: GaitFrontier | None = None
    frontier_codesign: GaitFrontier | None = None
    frontier_robust: GaitFrontier | None = None
    robustness: RobustnessResults | None = None
    robustness_codesign: tuple[RobustnessResults, Gait] | None = None
    robustness_oracle: RobustnessResults | None = None
    robustness_capped: tuple[RobustnessResults, Gait] | None = None
    basins: BasinResults | None = None
    more_basins: dict[str, BasinResults] = field(default_factory=dict)
    seeds: dict[str, Any] | None = None
    seed_variants: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.profile.name

    @property
    def codesigned_frontiers(self) -> tuple[GaitFrontier, ...]:
        """The shipped co-designed frontiers: free, then bounded."""
        return tuple(f for f in (self.frontier_codesign, self.frontier_robust) if f is not None)


def gather(name: str, policy: Any = None, eval_strides: int = EVAL_STRIDES) -> ProfileArtefacts:
    """Load profile ``name``'s artefacts and evaluate its controllers (seconds).

    ``policy``: a controller to use instead of the shipped one (e.g. one retrained for the report)."""
    prof = profiles.load(name)
    gait = prof.baseline_gait()
    note = f"the shipped `sebic/data/{prof.policy}`" if prof.policy else "none shipped"
    if policy is None:
        try:
            policy = resolve(prof.policy_path(), gait=gait)
        except Exception as exc:  # a missing file, or torch/SB3's many errors on one that is not a policy
            policy, note = None, f"{note} could not be loaded ({type(exc).__name__}: {exc})"
    else:
        note = "given to the report"
    controllers = dict(baseline_controllers(gait))
    if policy is not None:
        controllers[policy.name] = policy
    if prof.push_policy:  # the policy trained on with the push stage: its nominal cost beside the others
        try:
            push = profile_controllers(prof, ["rl-push"], gait)[0]
            controllers[push.name] = push
        except Exception as exc:  # noqa: BLE001 - reported in the note, as for the policy
            note += f"; the push-trained `sebic/data/{prof.push_policy}` could not be loaded ({exc})"
    evaluations = {
        n: evaluate_controller(c, eval_strides, gait=gait, v_ref=gait.options.v_ref) for n, c in controllers.items()
    }
    return ProfileArtefacts(
        prof,
        gait,
        policy,
        note,
        evaluations,
        family=load_family(name),
        frontier=load_frontier(name),
        frontier_codesign=load_frontier(name, "co-designed frontier"),
        frontier_robust=load_frontier(name, "bounded co-designed frontier"),
        robustness=load_robustness(name),
        robustness_codesign=load_gait_robustness(name),
        robustness_capped=load_gait_robustness(name, "capped robustness"),
        robustness_oracle=load_oracle_robustness(name),
        basins=load_basins(name),
        more_basins={label: r for label, r in ((k, load_basins(name, k)) for k in MORE_BASINS) if r is not None},
        seeds=load_seeds(name),
        seed_variants=load_seed_variants(name),
    )


def closed_loop_radius(gait: Gait) -> float | None:
    """Spectral radius of the LQR closed loop ``A + B K`` on the stride map linearised at the gait."""
    if gait.lqr_gain is None:
        return None
    jac = gait.leg.stride_jacobian(gait.impact_state, gait.theta)
    return float(np.max(np.abs(np.linalg.eigvals(jac.A + jac.B @ gait.lqr_gain))))


def stance_force(gait: Gait, dt: float = FIT_DT) -> tuple[np.ndarray, np.ndarray]:
    """``(t, F_y / BW)``: the baseline stride's vertical ground force (ground only), uniformly resampled
    every ``dt`` s over the contact stance; shapes (n,), (n,)."""
    r = gait.leg.stride(gait.impact_state, gait.theta, trajectory=True)
    tr = r.trajectory.resample(dt)
    stance = tr.t <= r.stance_time + 1e-12
    return tr.t[stance], tr.ground[stance, 1] / gait.leg.body_weight


def evidence(art: ProfileArtefacts) -> ProfileEvidence:
    """The claims' evidence (:class:`~sebic.report.claims.ProfileEvidence`) from a profile's artefacts."""
    g = art.gait
    r = g.leg.stride(g.impact_state, g.theta)
    t, f = stance_force(g)
    pol = art.evaluations.get(art.policy.name) if art.policy is not None else None
    return ProfileEvidence(
        profile=art.name,
        stance_fraction=r.stance_fraction,
        bearing_fraction=r.bearing_fraction,
        ground_friction=r.ground_friction,
        policy_ground_friction=None if pol is None else pol.summary()["ground_friction_demand"],
        policy_strides=0 if pol is None else pol.strides,
        stance_t=t,
        stance_grf=f,
        speed=r.mean_velocity,
        max_multiplier=g.max_multiplier,
        closed_loop_radius=closed_loop_radius(g),
        robustness=art.robustness,
        controller_friction={n: ev.summary()["ground_friction_demand"] for n, ev in art.evaluations.items()},
        friction_limit=art.profile.gait.max_friction,
    )
