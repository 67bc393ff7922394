"""The model-based baseline gait: collocation, then polish on the simulator, stability, feedback.

:func:`optimise_gait` runs the whole pipeline for one leg and one speed:

1. simulate one stride from an initial impact state and action (:data:`DEFAULT_GUESS`, a short
   vertical kick from a fast touchdown, unless given);
2. collocate it and continue to a periodic gait at ``v_ref``, then minimise the objective
   (:mod:`sebic.optim.collocation`);
3. polish the optimum into a fixed point of the simulator's own stride map
   (:mod:`sebic.optim.fixed_point`), and record how far the collocated stride was from it;
4. Floquet multipliers of the stride map there, and the discrete-LQR stride feedback gain.

A failure at any step returns a :class:`Gait` with ``ok=False`` and the reason; it is never saved as
a gait (:meth:`Gait.save` refuses).
"""

from __future__ import annotations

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
from sebic.optim.stride_feedback import StrideFeedback

#: Initial impact state and action: a 3 ms, 3 kN vertical kick from a 1.5 m/s touchdown.
DEFAULT_GUESS = (
    np.array([-np.pi / 2 + 0.2, -0.4, -1.0, 0.5, 1.5, -0.8]),
    np.array([-200.0, 3000.0, sigma_for_width(0.003), sigma_for_width(0.003), 0.004, 0.005]),
)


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
    options: CollocationOptions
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
            ok=data["ok"], message=data["message"], leg=leg, options=from_dict(CollocationOptions, data["options"]),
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
        "peak_actuation": r.peak_actuation, "actuation_work": r.actuation_work,
    }  # fmt: skip


def optimise_gait(
    leg: Leg | None = None,
    options: CollocationOptions | None = None,
    *,
    guess: tuple[np.ndarray, np.ndarray] | None = None,
    progress: bool = False,
) -> Gait:
    """The baseline gait of ``leg`` at ``options.v_ref`` (see the module docstring)."""
    leg = leg or Leg()
    options = options or CollocationOptions()
    s0, th0 = guess if guess is not None else DEFAULT_GUESS
    s0, th0 = check.vector("guess impact state", s0, 6), leg.actuation.bounds.clip(check.vector("guess theta", th0, 6))
    t_start = time.perf_counter()

    def failed(message: str, **records: dict) -> Gait:
        return Gait(ok=False, message=message, leg=leg, options=options, **records)

    first = leg.stride(s0, th0, trajectory=True)
    if not first.ok:
        return failed(f"the initial stride did not end ok ({first.status.label}); choose another guess")
    nlp = GaitNLP(leg, options)
    col = solve_from_stride(nlp, first, th0, progress=progress)
    col_rec = {"ok": col.ok, "message": col.message, "iterations": col.iterations, "solve_time": col.solve_time,
               "objective": col.objective, "stance_time": col.stance_time, "flight_time": col.flight_time}  # fmt: skip
    if not col.ok:
        return failed(f"collocation failed: {col.message}", collocation=col_rec)
    if progress:
        print(f"[optimise] collocated E_t {col.objective:.3f} in {col.iterations} IPOPT iterations", flush=True)
    sim = leg.stride(col.impact_state, col.theta)
    mismatch = np.max(np.abs(sim.impact_state - col.impact_state)) if sim.ok else np.inf
    col_rec["simulated_mismatch"] = float(mismatch)
    pol_leg = leg.with_(passive=col.passive)
    fp = polish_fixed_point(pol_leg, col.impact_state, col.theta, v_ref=options.v_ref)
    pol_rec = {"ok": fp.ok, "message": fp.message, "iterations": fp.iterations, "residual": fp.residual,
               "speed_error": fp.speed_error,
               "change_impact_state": float(np.max(np.abs(fp.impact_state - col.impact_state))),
               "change_theta_relative": float(np.max(np.abs(fp.theta - col.theta) / np.abs(col.theta)))}  # fmt: skip
    if not fp.ok:
        return failed(f"polish on the simulator failed: {fp.message}", collocation=col_rec, polish=pol_rec)
    mult = multipliers_of(fp.jacobian.A)
    try:
        K = StrideFeedback.from_lqr(pol_leg, fp.impact_state, fp.theta, jacobian=fp.jacobian).K
    except ValueError as exc:
        return failed(f"LQR failed: {exc}", collocation=col_rec, polish=pol_rec)
    pol_rec["total_time"] = time.perf_counter() - t_start
    return Gait(
        ok=True, message="ok", leg=pol_leg, options=options, impact_state=fp.impact_state, theta=fp.theta,
        metrics=stride_metrics(pol_leg, fp.impact_state, fp.theta), collocation=col_rec, polish=pol_rec,
        multipliers=mult, lqr_gain=K,
    )  # fmt: skip
