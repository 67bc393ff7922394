"""The paper's claims against each profile's shipped artefacts: per claim and profile a measured value
and a verdict (``yes``, ``partly``, ``no``; ``n/a`` when the artefact is not shipped), each by a
stated definition (:data:`DEFINITIONS`).

Torch-free: the report build gathers a :class:`ProfileEvidence` per profile (the baseline stride, its
Floquet multipliers and LQR closed loop, the policy's 100-stride friction demand, the shipped
robustness results) and :func:`claim_rows` judges it. The two-Gaussian test of the vertical ground
force is :func:`fit_gaussians`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.signal

from sebic.analysis.robustness import PAPER_PUSHES, PAPER_TABLE3, CaseResult, RobustnessResults

#: The paper's stance, as a fraction of the stride.
PAPER_STANCE = 0.40
#: Stance within this of the paper's (fraction of the stride): ``yes``; within twice it: ``partly``.
STANCE_TOL = 0.05
#: The paper's static friction coefficient that suffices.
PAPER_MU = 0.8
#: The paper's speed (m/s) and how near a gait must be to count as "near" it.
PAPER_SPEED = 1.5
SPEED_TOL = 0.05
#: R^2 a Gaussian-sum fit must reach to describe the force.
R2_GOOD = 0.95
#: A fitted peak counts when its prominence is at least this share of the fitted maximum.
PEAK_PROMINENCE = 0.05

#: Claim keys in the table's order, with (claim, paper value).
CLAIMS: dict[str, tuple[str, str]] = {
    "stance": ("stance is about 40 % of the stride", "≈ 40 %"),
    "friction": ("static friction mu_s = 0.8 suffices (the foot does not slip)", "mu_s >= 0.8"),
    "grf": ("the vertical GRF looks like a sum of two Gaussians", "two humps"),
    "stable": ("a stable periodic gait near 1.5 m/s", "stable at 1.5 m/s"),
    **{
        key: (
            f"{PAPER_TABLE3[key]['label']}: "
            + (
                f"recovered in {PAPER_TABLE3[key]['recovery']} strides"
                if PAPER_TABLE3[key]["recovery"] is not None
                else "survived"
            ),
            f"{PAPER_TABLE3[key]['recovery']} strides" if PAPER_TABLE3[key]["recovery"] is not None else "survived",
        )
        for key in PAPER_PUSHES
    },
}

#: How each claim is measured and judged.
DEFINITIONS: dict[str, str] = {
    "stance": (
        "the baseline's contact stance (foot at or below the surface) and force-bearing stance (ground force "
        f"above 10 % BW), each over the stride: yes if both are within {100 * PAPER_STANCE:.0f} ± "
        f"{100 * STANCE_TOL:.0f} %, partly if one is within ± {200 * STANCE_TOL:.0f} %, else no"
    ),
    "friction": (
        "the ground's own friction demand |F_x| / F_y while loaded (ground force only, located slips "
        f"included), of the baseline stride and the maximum over the policy's 100 strides: yes if both are at "
        f"most {PAPER_MU:g}, partly if one is, else no"
    ),
    "grf": (
        "the baseline stride's vertical ground force (ground only) over the contact stance, resampled "
        "uniformly, fitted by one and by a sum of two Gaussians (least squares, `scipy.optimize.curve_fit`): "
        f"yes if the two-Gaussian R^2 >= {R2_GOOD:g} and the fit has two peaks (prominence >= "
        f"{100 * PEAK_PROMINENCE:.0f} % of its maximum), partly if R^2 >= {R2_GOOD:g} with one peak, else no"
    ),
    "stable": (
        "the baseline's largest Floquet multiplier |lambda| (open loop) and the spectral radius of the LQR "
        f"closed loop A + B K, at its speed: yes if the open loop is stable within {SPEED_TOL:g} m/s of "
        f"{PAPER_SPEED:g} m/s, partly if only the LQR closed loop is, else no"
    ),
    "vanishing": (
        "the shipped robustness study (`robustness_PROFILE.json`): per push direction the controller that "
        "recovers in the fewest strides; yes if one recovers within the paper's count both ways, partly if one "
        "recovers at all in at least one direction (the paper does not say which way it pushed), else no; a "
        "winner whose own undisturbed gait needs more ground friction than the profile's limit is marked so"
    ),
    "constant": (
        "the shipped robustness study: per push direction whether any controller survives the constant push "
        "(with the largest constant push it survives); yes if one survives both ways, partly one way, else no"
    ),
}


@dataclass(frozen=True)
class ClaimResult:
    """One claim on one profile: the ``measured`` value (text, with its units) and ``verdict``."""

    key: str
    profile: str
    measured: str
    verdict: str

    def __post_init__(self) -> None:
        if self.verdict not in ("yes", "partly", "no", "n/a"):
            raise ValueError(f"ClaimResult.verdict must be yes, partly, no or n/a, got {self.verdict!r}")


# ---- the two-Gaussian fit ----------------------------------------------------------------------------


def gaussian(t: np.ndarray, a: float, mu: float, width: float) -> np.ndarray:
    """``a exp(-(t - mu)^2 / (2 width^2))``."""
    return a * np.exp(-0.5 * ((t - mu) / width) ** 2)


def two_gaussians(t: np.ndarray, a1: float, mu1: float, w1: float, a2: float, mu2: float, w2: float) -> np.ndarray:
    """The sum of two :func:`gaussian`."""
    return gaussian(t, a1, mu1, w1) + gaussian(t, a2, mu2, w2)


@dataclass(frozen=True)
class GaussianFit:
    """Least-squares fits of a signal by one Gaussian (``one``: a, mu, width) and by two (``two``: a1,
    mu1, w1, a2, mu2, w2; ordered by mu), in the signal's units and seconds; ``r2_one``/``r2_two`` their
    coefficients of determination and ``peaks`` the peaks of the two-Gaussian fit over the samples' span."""

    one: tuple[float, float, float]
    two: tuple[float, float, float, float, float, float]
    r2_one: float
    r2_two: float
    peaks: int


def _r2(y: np.ndarray, fit: np.ndarray) -> float:
    ss_tot = float(np.sum((y - np.mean(y)) ** 2))
    return 1.0 - float(np.sum((y - fit) ** 2)) / ss_tot if ss_tot > 0 else math.nan


def _best_fit(model, t: np.ndarray, y: np.ndarray, starts: list[list[float]], lower, upper) -> np.ndarray:
    best, best_cost = None, math.inf
    for p0 in starts:
        p0 = np.clip(p0, lower, upper)
        try:
            p, _ = scipy.optimize.curve_fit(model, t, y, p0=p0, bounds=(lower, upper), maxfev=20000)
        except (RuntimeError, ValueError):
            continue
        cost = float(np.sum((model(t, *p) - y) ** 2))
        if cost < best_cost:
            best, best_cost = p, cost
    if best is None:
        raise ValueError("fit_gaussians: no fit converged")
    return best


def fit_gaussians(t: np.ndarray, y: np.ndarray) -> GaussianFit:
    """Fit ``y`` (n,) sampled at ``t`` (n,, increasing, s) by one and by two Gaussians (non-negative
    amplitudes, centres within the span widened by half of it, widths 0.1 % to 200 % of the span);
    several starts, the best kept. ``ValueError`` for fewer than 8 samples or a flat signal."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or t.shape != y.shape or len(t) < 8 or not np.all(np.isfinite(t)) or not np.all(np.isfinite(y)):
        raise ValueError("fit_gaussians: t and y must be finite 1-D arrays of one length, at least 8 samples")
    if np.any(np.diff(t) <= 0):
        raise ValueError("fit_gaussians: t must be increasing")
    span = float(t[-1] - t[0])
    ymax = float(np.max(y))
    if not ymax > 0 or np.ptp(y) == 0:
        raise ValueError("fit_gaussians: y has no positive peak")
    t0, t1 = float(t[0]), float(t[-1])
    lo1 = [0.0, t0 - 0.5 * span, 1e-3 * span]
    hi1 = [10 * ymax, t1 + 0.5 * span, 2 * span]
    one = _best_fit(gaussian, t, y, [[ymax, float(t[np.argmax(y)]), 0.2 * span]], lo1, hi1)
    starts = [
        [ymax, t0 + f1 * span, w * span, ymax, t0 + f2 * span, w * span]
        for f1, f2 in ((0.25, 0.75), (0.15, 0.6), (0.4, 0.85), (0.1, 0.4))
        for w in (0.08, 0.2)
    ]
    i_max = float(t[np.argmax(y)])
    starts.append([ymax, i_max, 0.05 * span, 0.3 * ymax, t0 + 0.5 * span, 0.3 * span])
    two = _best_fit(two_gaussians, t, y, starts, lo1 * 2, hi1 * 2)
    if two[4] < two[1]:
        two = np.concatenate([two[3:], two[:3]])
    fine = np.linspace(t0, t1, 2001)
    curve = two_gaussians(fine, *two)
    peaks, _ = scipy.signal.find_peaks(
        np.concatenate([[-np.inf], curve, [-np.inf]]), prominence=PEAK_PROMINENCE * float(np.max(curve))
    )
    return GaussianFit(
        one=tuple(float(v) for v in one),
        two=tuple(float(v) for v in two),
        r2_one=_r2(y, gaussian(t, *one)),
        r2_two=_r2(y, two_gaussians(t, *two)),
        peaks=len(peaks),
    )


# ---- the evidence and the verdicts --------------------------------------------------------------------


@dataclass(frozen=True)
class ProfileEvidence:
    """What a profile's shipped artefacts say about the claims.

    ``stance_fraction`` and ``bearing_fraction`` (1) of the baseline stride; ``ground_friction`` (1) its
    ground friction demand and ``policy_ground_friction`` the maximum over the policy's 100 strides (None:
    no policy shipped; ``policy_strides`` how many it walked); ``stance_t`` (n,) s and ``stance_grf`` (n,) BW
    the baseline's vertical ground force over the stance, uniformly sampled; ``speed`` (m/s),
    ``max_multiplier`` the open loop's largest |lambda| and ``closed_loop_radius`` the LQR closed loop's (None:
    no LQR); ``robustness`` the shipped study (None: not shipped); ``controller_friction`` each evaluated
    controller's largest undisturbed ground friction demand and ``friction_limit`` the profile's limit
    (a push row names a winner whose own gait needs more)."""

    profile: str
    stance_fraction: float
    bearing_fraction: float
    ground_friction: float
    policy_ground_friction: float | None
    policy_strides: int
    stance_t: np.ndarray
    stance_grf: np.ndarray
    speed: float
    max_multiplier: float
    closed_loop_radius: float | None
    robustness: RobustnessResults | None
    controller_friction: dict[str, float] | None = None
    friction_limit: float = math.inf


def _within(value: float, target: float, tol: float) -> bool:
    return bool(abs(value - target) <= tol + 1e-12)


def stance_verdict(stance: float, bearing: float) -> str:
    """:data:`DEFINITIONS` ``stance``: fractions of the stride."""
    if _within(stance, PAPER_STANCE, STANCE_TOL) and _within(bearing, PAPER_STANCE, STANCE_TOL):
        return "yes"
    if _within(stance, PAPER_STANCE, 2 * STANCE_TOL) or _within(bearing, PAPER_STANCE, 2 * STANCE_TOL):
        return "partly"
    return "no"


def friction_verdict(baseline: float, policy: float | None) -> str:
    """:data:`DEFINITIONS` ``friction``; without a policy, the baseline alone decides yes or no."""
    ok = [v <= PAPER_MU + 1e-9 for v in (baseline, policy) if v is not None]
    return "yes" if all(ok) else "partly" if any(ok) else "no"


def grf_verdict(fit: GaussianFit) -> str:
    """:data:`DEFINITIONS` ``grf``."""
    if fit.r2_two >= R2_GOOD:
        return "yes" if fit.peaks >= 2 else "partly"
    return "no"


def stable_verdict(speed: float, max_multiplier: float, closed_loop_radius: float | None) -> str:
    """:data:`DEFINITIONS` ``stable``."""
    if not _within(speed, PAPER_SPEED, SPEED_TOL):
        return "no"
    if max_multiplier < 1.0:
        return "yes"
    return "partly" if closed_loop_radius is not None and closed_loop_radius < 1.0 else "no"


def _cases(results: RobustnessResults, key: str, direction: int) -> list[CaseResult]:
    return [c for c in results.cases if c.push.key == key and (c.push.amplitude >= 0) == (direction > 0)]


def _limit(results: RobustnessResults, controller: str, direction: int) -> float | None:
    for lim in results.limits:
        if lim.controller == controller and lim.direction == direction:
            return lim.survived_at
    return None


def push_verdict(
    results: RobustnessResults,
    key: str,
    friction: dict[str, float] | None = None,
    limit: float = math.inf,
) -> tuple[str, str]:
    """``(measured, verdict)`` of Table-3 row ``key`` (:data:`DEFINITIONS` ``vanishing``/``constant``);
    a winner whose undisturbed ground friction demand (``friction``) exceeds ``limit`` is marked."""
    paper = PAPER_TABLE3[key]["recovery"]
    parts, good, some = [], 0, 0
    friction = friction or {}

    def slips(name: str) -> str:
        mu = friction.get(name)
        return "" if mu is None or mu <= limit + 1e-6 else f" (whose own gait needs ground friction {mu:.2f})"

    for direction, way in ((1, "+x"), (-1, "-x")):
        cases = _cases(results, key, direction)
        if not cases:
            parts.append(f"{way}: not run")
            continue
        if paper is not None:
            recovered = sorted((c for c in cases if c.recovery is not None), key=lambda c: c.recovery)
            if recovered:
                best = recovered[0]
                parts.append(f"{way}: {best.controller} in {best.recovery}{slips(best.controller)}")
                some += 1
                good += best.recovery <= paper
            else:
                alive = [c.controller for c in cases if c.survived]
                parts.append(f"{way}: none recovers ({'all fall' if not alive else ', '.join(alive) + ' survive'})")
        else:
            alive = [c.controller for c in cases if c.survived]
            if alive:
                limits = {n: _limit(results, n, direction) for n in alive}
                best = max(alive, key=lambda n: -1.0 if limits[n] is None else limits[n])
                lim = limits[best]
                parts.append(f"{way}: {best}" + ("" if lim is None else f" (to {100 * lim:.1f} % BW)") + slips(best))
                some += 1
                good += 1
            else:
                parts.append(f"{way}: all fall")
    verdict = "yes" if good == 2 else "partly" if some else "no"
    return "; ".join(parts) + (" (quick protocol)" if results.quick else ""), verdict


def claim_rows(evidence: ProfileEvidence) -> list[ClaimResult]:
    """Every claim of :data:`CLAIMS` on one profile."""
    e, p = evidence, evidence.profile
    out = [
        ClaimResult(
            "stance",
            p,
            f"{100 * e.stance_fraction:.1f} % contact, {100 * e.bearing_fraction:.1f} % force-bearing",
            stance_verdict(e.stance_fraction, e.bearing_fraction),
        )
    ]
    pol = "no policy" if e.policy_ground_friction is None else f"policy {e.policy_ground_friction:.3f}"
    if e.policy_ground_friction is not None and e.policy_strides < 100:
        pol += f" (fell after {e.policy_strides} strides)"
    out.append(
        ClaimResult(
            "friction",
            p,
            f"ground: baseline {e.ground_friction:.3f}, {pol}",
            friction_verdict(e.ground_friction, e.policy_ground_friction),
        )
    )
    try:
        fit = fit_gaussians(e.stance_t, e.stance_grf)
        out.append(
            ClaimResult(
                "grf",
                p,
                f"ground: R^2 {fit.r2_two:.3f} (two) vs {fit.r2_one:.3f} (one), {fit.peaks} peak"
                + ("s" if fit.peaks != 1 else ""),
                grf_verdict(fit),
            )
        )
    except ValueError as exc:
        out.append(ClaimResult("grf", p, f"no fit ({exc})", "no"))
    loop = "no LQR" if e.closed_loop_radius is None else f"LQR closed loop {e.closed_loop_radius:.3f}"
    out.append(
        ClaimResult(
            "stable",
            p,
            f"{e.speed:.3f} m/s; open loop max abs lambda {e.max_multiplier:.3f}, {loop}",
            stable_verdict(e.speed, e.max_multiplier, e.closed_loop_radius),
        )
    )
    for key in PAPER_PUSHES:
        if e.robustness is None:
            out.append(ClaimResult(key, p, f"not shipped (`robustness_{p}.json`)", "n/a"))
        else:
            out.append(ClaimResult(key, p, *push_verdict(e.robustness, key, e.controller_friction, e.friction_limit)))
    return out


def claims_markdown(evidence: Sequence[ProfileEvidence]) -> str:
    """The claims table: claim, paper value, then per profile the measured value and the verdict; then
    the definition of each row."""
    rows = {e.profile: {r.key: r for r in claim_rows(e)} for e in evidence}
    head = "| claim | paper | " + " | ".join(f"{p}: measured | {p}: reproduced?" for p in rows) + " |"
    lines = [head, "|---|---|" + "---|---|" * len(rows)]
    for key, (claim, paper) in CLAIMS.items():
        cells = " | ".join(f"{rows[p][key].measured} | **{rows[p][key].verdict}**" for p in rows)
        lines.append(f"| {claim} | {paper} | {cells} |")
    defs = [f"- *{CLAIMS[k][0]}*: {DEFINITIONS[k]}." for k in ("stance", "friction", "grf", "stable")]
    defs.append(f"- *Table 3, the two vanishing pulses*: {DEFINITIONS['vanishing']}.")
    defs.append(f"- *Table 3, the constant push*: {DEFINITIONS['constant']}.")
    return "\n".join(lines) + "\n\nHow each row is measured:\n\n" + "\n".join(defs)
