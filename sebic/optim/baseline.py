"""The model-based baseline gait: an optimal periodic gait of the simulator, its stability and
its stride feedback.

:func:`optimise_gait` runs the pipeline for one leg and one speed (``BaselineOptions``):

- ``method="simulator"`` (default): polish the guess into a fixed point of the simulator's stride
  map at ``v_ref`` (:mod:`sebic.optim.fixed_point`), then lower ``E_t`` along the family of fixed
  points (:mod:`sebic.optim.shooting`). Every iterate is a gait of the simulator itself.
- ``method="collocation"``: simulate one stride from the guess, collocate it and continue to a
  periodic optimal gait at ``v_ref`` (:mod:`sebic.optim.collocation`, IPOPT, exact Hessian), then
  polish that into a fixed point of the simulator, recording how far the collocated stride was.

Then the Floquet multipliers of the stride map at the gait and the discrete-LQR stride feedback gain.
A failure at any step returns a :class:`Gait` with ``ok=False`` and the reason; it is never saved
as a gait (:meth:`Gait.save` refuses).
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sebic.model import ActuationParams, GroundParams, HipSurfaceParams, Leg, LegParams, PassiveParams
from sebic.model import validation as check
from sebic.model.actuation import sigma_for_width
from sebic.model.serialisation import from_dict, to_dict
from sebic.model.settings import SimulationSettings
from sebic.optim.collocation import CollocationOptions, GaitNLP, solve_from_stride
from sebic.optim.fixed_point import polish_fixed_point
from sebic.optim.floquet import multipliers_of
from sebic.optim.shooting import optimise_on_simulator
from sebic.optim.stride_feedback import StrideFeedback

#: Default start: a 1.5 m/s gait of the default leg whose foot sticks for most of the stance, found
#: by a random search over one-stride starts polished with :func:`polish_fixed_point` (from
#: s = [-1.442, -0.284, 0.494, -0.641, 0.773, -1.808], theta = [-45.3, 2238.9, 125170, 163260, 0.052,
#: 0.063]); 4.7 and 4.2 ms pulses, E_t 28.8 N s/m, open-loop unstable (max |lambda| 1.77).
DEFAULT_GUESS = (
    np.array([-1.5075822580576077, -0.42953027703348434, 2.540521166323234, 1.6808506197584543,
              0.4801061596388417, -1.0402675169529934]),
    np.array([613.9716712459714, 3657.3990315851743, 124835.64990886195, 157181.3931968578,
              0.051893112666226454, 0.0625088913063251]),
)  # fmt: skip
#: A short vertical kick from a fast touchdown, the collocation method's default simulated stride.
KICK_GUESS = (
    np.array([-np.pi / 2 + 0.2, -0.4, -1.0, 0.5, 1.5, -0.8]),
    np.array([-200.0, 3000.0, sigma_for_width(0.003), sigma_for_width(0.003), 0.004, 0.005]),
)
METHODS = ("simulator", "collocation")


@dataclass(frozen=True)
class BaselineOptions:
    """What :func:`optimise_gait` solves: speed ``v_ref`` (m/s), ``method``, the collocation NLP's
    options (its ``v_ref`` is replaced by this one) and the simulator method's iteration limit."""

    v_ref: float = 1.5
    method: str = "simulator"
    collocation: CollocationOptions = CollocationOptions()
    max_iter: int = 40

    def __post_init__(self) -> None:
        check.positive("BaselineOptions", "v_ref", self.v_ref)
        check.choice("BaselineOptions", "method", self.method, METHODS)
        if not isinstance(self.collocation, CollocationOptions):
            raise ValueError("BaselineOptions.collocation must be a CollocationOptions")
        if isinstance(self.max_iter, bool) or not isinstance(self.max_iter, int) or self.max_iter < 0:
            raise ValueError(f"BaselineOptions.max_iter must be a non-negative integer, got {self.max_iter!r}")


@dataclass(frozen=True)
class Gait:
    """A periodic gait of the simulator and how it was found.

    ``impact_state`` (6,) and ``theta`` (6,) are the fixed point (``leg.stride(s, theta)`` returns
    ``s``); ``metrics`` the simulated stride's (speed m/s, times s, ``effort`` E_t N s/m,
    ``peak_grf_bw``, ``peak_friction``); ``collocation`` and ``polish`` the solver records;
    ``multipliers`` (6,) complex; ``lqr_gain`` (6, 6) the stride-feedback gain.
    """

    ok: bool
    message: str
    leg: Leg
    options: BaselineOptions
    impact_state: np.ndarray | None = None
    theta: np.ndarray | None = None
    metrics: dict[str, float] = field(default_factory=dict)
    collocation: dict[str, float] = field(default_factory=dict)
    polish: dict[str, float] = field(default_factory=dict)
    multipliers: np.ndarray | None = None
    lqr_gain: np.ndarray | None = None

    @property
    def max_multiplier(self) -> float:
        return float(np.max(np.abs(self.multipliers))) if self.multipliers is not None else float("nan")

    @property
    def stable(self) -> bool:
        return self.max_multiplier < 1.0

    def controller(self) -> StrideFeedback:
        """The stride-feedback controller ``theta = theta* + K (s - s*)`` (clipped to the bounds)."""
        if not self.ok:
            raise ValueError(f"no controller for a failed gait: {self.message}")
        return StrideFeedback(self.impact_state, self.theta, self.lqr_gain, self.leg.actuation.bounds)

    def to_dict(self) -> dict:
        out = {
            "ok": self.ok, "message": self.message,
            "leg": {name: to_dict(getattr(self.leg, name))
                    for name in ("leg", "passive", "ground", "surface", "actuation", "settings")},
            "options": to_dict(self.options), "metrics": self.metrics, "collocation": self.collocation,
            "polish": self.polish,
        }  # fmt: skip
        if self.ok:
            out["impact_state"] = self.impact_state.tolist()
            out["theta"] = self.theta.tolist()
            out["multipliers"] = {"real": self.multipliers.real.tolist(), "imag": self.multipliers.imag.tolist()}
            out["max_multiplier"] = self.max_multiplier
            out["lqr_gain"] = self.lqr_gain.tolist()
        return out

    def save(self, path: str | Path) -> Path:
        """Write the gait as JSON. A failed gait is not written (``ValueError``)."""
        if not self.ok:
            raise ValueError(f"refusing to save a failed gait: {self.message}")
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        return path

    @classmethod
    def load(cls, path: str | Path) -> Gait:
        data = json.loads(Path(path).read_text())
        parts = data["leg"]
        leg = Leg(
            leg=from_dict(LegParams, parts["leg"]), passive=from_dict(PassiveParams, parts["passive"]),
            ground=from_dict(GroundParams, parts["ground"]), surface=from_dict(HipSurfaceParams, parts["surface"]),
            actuation=from_dict(ActuationParams, parts["actuation"]),
            settings=from_dict(SimulationSettings, parts["settings"]),
        )  # fmt: skip
        mult = data.get("multipliers")
        return cls(
            ok=data["ok"], message=data["message"], leg=leg, options=from_dict(BaselineOptions, data["options"]),
            impact_state=np.array(data["impact_state"]) if "impact_state" in data else None,
            theta=np.array(data["theta"]) if "theta" in data else None, metrics=data["metrics"],
            collocation=data["collocation"], polish=data["polish"],
            multipliers=np.array(mult["real"]) + 1j * np.array(mult["imag"]) if mult else None,
            lqr_gain=np.array(data["lqr_gain"]) if "lqr_gain" in data else None,
        )  # fmt: skip


def stride_metrics(leg: Leg, impact_state: np.ndarray, theta: np.ndarray) -> dict[str, float]:
    """The simulated stride's metrics as plain floats."""
    r = leg.stride(impact_state, theta)
    return {
        "status": r.status.label, "mean_velocity": r.mean_velocity, "stride_time": r.stride_time,
        "stance_time": r.stance_time, "stance_fraction": r.stance_fraction, "stride_length": r.stride_length,
        "effort": r.effort, "int_actuation": r.int_actuation, "int_hip_surface": r.int_hip_surface,
        "peak_grf_bw": r.peak_grf / leg.body_weight, "peak_friction": r.peak_friction,
        "peak_actuation": r.peak_actuation, "actuation_work": r.actuation_work, "events": r.events,
    }  # fmt: skip


def optimise_gait(
    leg: Leg | None = None,
    options: BaselineOptions | None = None,
    *,
    guess: tuple[np.ndarray, np.ndarray] | None = None,
    progress: bool = False,
) -> Gait:
    """The baseline gait of ``leg`` at ``options.v_ref`` (see the module docstring)."""
    leg = leg or Leg()
    options = options or BaselineOptions()
    default = DEFAULT_GUESS if options.method == "simulator" else KICK_GUESS
    s0, th0 = guess if guess is not None else default
    s0 = check.vector("guess impact state", s0, 6)
    th0 = leg.actuation.bounds.clip(check.vector("guess theta", th0, 6))
    t_start = time.perf_counter()

    def failed(message: str, **records: dict) -> Gait:
        return Gait(ok=False, message=message, leg=leg, options=options, **records)

    col_rec: dict = {}
    if options.method == "collocation":
        first = leg.stride(s0, th0, trajectory=True)
        if not first.ok:
            return failed(f"the initial stride did not end ok ({first.status.label}); choose another guess")
        nlp = GaitNLP(leg, dataclasses.replace(options.collocation, v_ref=options.v_ref))
        col = solve_from_stride(nlp, first, th0, progress=progress)
        col_rec = {"ok": col.ok, "message": col.message, "iterations": col.iterations,
                   "solve_time": col.solve_time, "objective": col.objective}  # fmt: skip
        if not col.ok:
            return failed(f"collocation failed: {col.message}", collocation=col_rec)
        sim = leg.stride(col.impact_state, col.theta)
        col_rec["simulated_mismatch"] = float(np.max(np.abs(sim.impact_state - col.impact_state))) if sim.ok else 1e9
        leg = leg.with_(passive=col.passive)
        fp = polish_fixed_point(leg, col.impact_state, col.theta, v_ref=options.v_ref)
        pol_rec = {"method": "polish", "ok": fp.ok, "message": fp.message, "iterations": fp.iterations}
    else:
        res = optimise_on_simulator(leg, s0, th0, v_ref=options.v_ref, max_iter=options.max_iter)
        fp = res.gait
        pol_rec = {"method": "projected gradient on the fixed-point family", "ok": res.ok, "message": res.message,
                   "iterations": res.iterations, "solve_time": res.solve_time,
                   "effort_history": list(res.history)}  # fmt: skip
        if progress:
            print(f"[optimise] E_t {' -> '.join(f'{e:.2f}' for e in res.history)} ({res.message})", flush=True)
    pol_rec.update({"residual": fp.residual, "speed_error": fp.speed_error})
    if not fp.ok or not pol_rec["ok"]:
        return failed(f"no gait of the simulator: {pol_rec['message']}", collocation=col_rec, polish=pol_rec)
    mult = multipliers_of(fp.jacobian.A)
    try:
        K = StrideFeedback.from_lqr(leg, fp.impact_state, fp.theta, jacobian=fp.jacobian).K
    except ValueError as exc:
        return failed(f"LQR failed: {exc}", collocation=col_rec, polish=pol_rec)
    pol_rec["total_time"] = time.perf_counter() - t_start
    return Gait(
        ok=True, message="ok", leg=leg, options=options, impact_state=fp.impact_state, theta=fp.theta,
        metrics=stride_metrics(leg, fp.impact_state, fp.theta), collocation=col_rec, polish=pol_rec,
        multipliers=mult, lqr_gain=K,
    )  # fmt: skip
