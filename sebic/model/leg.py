"""``Leg``: the public numerical model, its kinematics, and the stride and rollout simulators."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache

import casadi as ca
import numpy as np

from sebic.model import validation as check
from sebic.model.actuation import ACTION_NAMES, ActuationParams
from sebic.model.body import LegParams
from sebic.model.compiled import BACKENDS, Simulator, chunk_functions, evaluate
from sebic.model.disturbance import HipDisturbance
from sebic.model.dynamics import energy as energy_expr
from sebic.model.ground import GroundParams
from sebic.model.hip_surface import HipSurfaceParams
from sebic.model.kinematics import kinematics as _kinematics
from sebic.model.kinematics import mapped as _mapped
from sebic.model.layout import NP, NX, P, Status, Z
from sebic.model.passive import PassiveParams
from sebic.model.results import Rollout, StrideResult, Trajectory
from sebic.model.sensitivity import StrideJacobian, stride_jacobian
from sebic.model.settings import SimulationSettings
from sebic.model.stride_state import IMPACT_INDEX, initial_z, stride_result
from sebic.model.trajectory import Samples, assemble, estimated_bytes

__all__ = ["DEFAULT_MAX_BYTES", "IMPACT_INDEX", "Leg"]

#: Default memory cap (bytes) of a rollout's trajectory: 2 GiB.
DEFAULT_MAX_BYTES = 2 * 2**30


@lru_cache(maxsize=16)
def _shared_map(fn: ca.Function, n: int) -> ca.Function:
    """``fn(z, theta, P)`` over ``n`` columns of ``z`` with one ``theta`` and ``P`` shared by all."""
    return fn.map(n, [False, True, True], [False])


@lru_cache(maxsize=1)
def _energy_function() -> ca.Function:
    """``energy(x (8,), P (NP,)) -> (kinetic, potential)`` (J)."""
    x, params = ca.SX.sym("x", NX), ca.SX.sym("P", NP)
    kinetic, potential = energy_expr(x, params)
    return ca.Function("energy", [x, params], [ca.vertcat(kinetic, potential)])


@dataclass(frozen=True)
class Leg:
    """The planar leg: parameters, kinematics and simulators (paper defaults).

    ``backend`` selects the simulator's compiled functions: ``"auto"`` (C via the system compiler,
    falling back to CasADi's VM), ``"compiled"`` or ``"vm"``.
    """

    leg: LegParams = field(default_factory=LegParams)
    passive: PassiveParams = field(default_factory=PassiveParams)
    ground: GroundParams = field(default_factory=GroundParams)
    surface: HipSurfaceParams = field(default_factory=HipSurfaceParams)
    actuation: ActuationParams = field(default_factory=ActuationParams)
    settings: SimulationSettings = field(default_factory=SimulationSettings)
    backend: str = "auto"

    def __post_init__(self) -> None:
        for name, cls in (
            ("leg", LegParams),
            ("passive", PassiveParams),
            ("ground", GroundParams),
            ("surface", HipSurfaceParams),
            ("actuation", ActuationParams),
            ("settings", SimulationSettings),
        ):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"Leg.{name} must be a {cls.__name__}, got {type(getattr(self, name)).__name__}")
        check.choice("Leg", "backend", self.backend, BACKENDS)

    def with_(self, **changes: object) -> Leg:
        """A copy with some components replaced, e.g. ``leg.with_(passive=PassiveParams(k_hip=80))``."""
        return replace(self, **changes)

    @property
    def body_weight(self) -> float:
        return self.leg.body_weight

    # ---- packed parameters ---------------------------------------------------------------------

    def param_vector(
        self,
        *,
        stride_mode: bool,
        disturbance: HipDisturbance | None = None,
        t_stop: float = 0.0,
        ground: bool = True,
        passive: bool = True,
    ) -> np.ndarray:
        """All parameters and settings packed as the compiled functions expect, shape (NP,)."""
        if disturbance is not None and not isinstance(disturbance, HipDisturbance):
            raise ValueError(f"disturbance must be a HipDisturbance, got {type(disturbance).__name__}")
        out = np.zeros(NP)
        out[P["leg"]] = self.leg.vector()
        out[P["passive"]] = self.passive.vector() if passive else 0.0
        out[P["ground"]] = self.ground.vector(self.body_weight)
        out[P["surface"]] = self.surface.vector()
        out[P["actuation"]] = self.actuation.vector()
        out[P["disturbance"]] = (disturbance or HipDisturbance()).vector()
        out[P["settings"]] = self.settings.vector(stride_mode=stride_mode, t_stop=t_stop, ground=ground)
        return out

    # ---- kinematics and dynamics terms ---------------------------------------------------------

    def _q(self, q: object) -> np.ndarray:
        return check.vector("q", q, 4)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``D(q)``, shape (4, 4), kg and kg m^2."""
        return np.asarray(_kinematics()["mass_matrix"](self._q(q), self.leg.vector()))

    def coriolis(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The vector ``C(q, v)``, shape (4,)."""
        return np.asarray(_kinematics()["coriolis"](self._q(q), check.vector("v", v, 4), self.leg.vector())).ravel()

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Christoffel form ``Cmat(q, v)`` with ``C = Cmat v``, shape (4, 4)."""
        return np.asarray(_kinematics()["coriolis_matrix"](self._q(q), check.vector("v", v, 4), self.leg.vector()))

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """``G(q)``, shape (4,), N and N m."""
        return np.asarray(_kinematics()["gravity"](self._q(q), self.leg.vector())).ravel()

    def contact_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Foot Jacobian ``B = E``, shape (2, 4)."""
        return np.asarray(_kinematics()["contact_jacobian"](self._q(q), self.leg.vector()))

    def foot_position(self, q: np.ndarray) -> np.ndarray:
        """Foot point ``(x, y)`` (m), shape (2,)."""
        return np.asarray(_kinematics()["foot_position"](self._q(q), self.leg.vector())).ravel()

    def foot_velocity(self, x: np.ndarray) -> np.ndarray:
        """Foot point velocity ``(v_x, v_y)`` (m/s) of full state ``x`` (8,: ``q``, ``v``), shape (2,)."""
        x = check.vector("x", x, 8)
        return np.asarray(_kinematics()["foot_velocity"](x[:4], x[4:], self.leg.vector())).ravel()

    def knee_position(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(_kinematics()["knee_position"](self._q(q), self.leg.vector())).ravel()

    def com_position(self, q: np.ndarray) -> np.ndarray:
        """Centre of mass of the two links (m), shape (2,)."""
        return np.asarray(_kinematics()["com_position"](self._q(q), self.leg.vector())).ravel()

    def energy(self, x: np.ndarray, *, passive: bool = True) -> tuple[float, float]:
        """``(kinetic, potential)`` (J) of full state ``x`` (8,); potential is gravity plus springs."""
        params = self.param_vector(stride_mode=False, passive=passive)
        e = np.asarray(_energy_function()(check.vector("x", x, 8), params)).ravel()
        return float(e[0]), float(e[1])

    # ---- states ------------------------------------------------------------------------------

    def full_state(self, impact_state: np.ndarray) -> np.ndarray:
        """Full state (8,) of an impact state (6,) with the foot placed at the origin."""
        return self.full_states(check.vector("impact_state", impact_state, 6)[None, :])[0]

    # ---- simulation ------------------------------------------------------------------------------

    def _initial_z(self, x0: np.ndarray, t0: np.ndarray, *, in_stride: bool, ground: bool) -> np.ndarray:
        """Packed hybrid states (NZ, n) for full states ``x0`` (n, 8) starting at times ``t0`` (n,)."""
        return initial_z(
            x0,
            t0,
            self.leg.vector(),
            clearance=self.settings.clearance,
            v_limit=self.ground.v_limit,
            in_stride=in_stride,
            ground=ground,
        )

    def full_states(self, impact_states: np.ndarray) -> np.ndarray:
        """Full states (n, 8) of impact states (n, 6), each with its foot at the origin."""
        s = np.asarray(impact_states, dtype=float)
        n = s.shape[0]
        q = np.vstack([s[:, 0], s[:, 1], np.zeros(n), np.zeros(n)])
        p = np.repeat(self.leg.vector()[:, None], n, axis=1)
        foot = np.asarray(_mapped(_kinematics()["foot_position"], n)(q, p))
        return np.column_stack([s[:, 0], s[:, 1], -foot[0], -foot[1], s[:, 2:]])

    def _advance(
        self,
        sim: Simulator,
        z: np.ndarray,
        theta: np.ndarray,
        params: np.ndarray,
        max_steps: int,
        samples: Samples | None = None,
    ) -> np.ndarray:
        """Run chunks until every column's status is non-zero; ``z`` (NZ, n), returns the final (NZ, n).

        With ``samples`` (one column only) every chunk's steps are fed to it. Columns still running
        after ``max_steps`` steps or ``settings.max_wall_time`` seconds end ``diverged``.
        """
        k = self.settings.chunk
        n = z.shape[1]
        fn = _mapped(sim.fold if samples is None else sim.accum, n)
        deadline = time.monotonic() + self.settings.max_wall_time
        for _ in range(max(1, max_steps // k + 2)):
            if samples is not None:
                (out,) = evaluate(fn, z, theta, params)
                samples.add(out)
                z = out[:, -1:]
            else:
                running = z[Z["status"]] == Status.RUNNING
                if np.all(running):
                    (z,) = evaluate(fn, z, theta, params)
                else:  # finished columns are frozen: advance only the others (same numbers, less work)
                    idx = np.flatnonzero(running)
                    z = z.copy()
                    z[:, idx] = evaluate(_mapped(sim.fold, len(idx)), z[:, idx], theta[:, idx], params[:, idx])[0]
            if np.all(z[Z["status"]] != Status.RUNNING) or time.monotonic() > deadline:
                break
        # Out of budget (steps shrink without bound only when the stiffness cap keeps cutting them).
        z[Z["status"], z[Z["status"]] == Status.RUNNING] = Status.DIVERGED
        return z

    @staticmethod
    def _trajectory(sim: Simulator, samples: Samples, theta: np.ndarray, params: np.ndarray) -> Trajectory:
        """The trajectory of the kept samples, outputs evaluated by ``sim.outputs`` in one call."""
        zs = samples.array()
        n = zs.shape[1]
        (out,) = evaluate(_shared_map(sim.outputs, n), zs, theta, params)
        return assemble(zs, out)

    def rollout(
        self,
        x0: np.ndarray,
        duration: float,
        theta: np.ndarray | None = None,
        ground: bool = True,
        passive: bool = True,
        disturbance: HipDisturbance | None = None,
        *,
        sample_every: int = 1,
        max_bytes: int = DEFAULT_MAX_BYTES,
    ) -> Rollout:
        """Simulate from full state ``x0`` (8,) for ``duration`` (s).

        ``theta`` (6,) fires the Gaussian pulses at every touchdown (clock from that touchdown;
        pulses start at t = 0 if the foot starts in contact). ``ground=False`` removes the ground,
        ``passive=False`` the springs and dampers.

        The trajectory holds every ``sample_every``-th step's end, and always the start, the end,
        every located event and its left limit (see :class:`sebic.model.trajectory.Samples`).
        Memory cap: a trajectory whose worst-case size (``duration / h`` steps, ``h`` the ground
        step, or the air step without ground, times ``trajectory.BYTES_PER_SAMPLE`` = 346 bytes,
        divided by ``sample_every``) exceeds ``max_bytes`` (default 2 GiB: about 20 simulated
        minutes at the default 0.2 ms ground step) is refused with ``ValueError`` before simulating.
        """
        x0 = check.vector("x0", x0, 8)
        duration = check.positive("rollout", "duration", duration)
        sample_every = check.integer("rollout", "sample_every", sample_every)
        max_bytes = check.integer("rollout", "max_bytes", max_bytes)
        h_min = self.settings.h_ground if ground else self.settings.h_air
        estimate = estimated_bytes(duration, h_min, sample_every)
        if estimate > max_bytes:
            raise ValueError(
                f"rollout: the trajectory may need up to {estimate / 2**20:.0f} MiB ({duration:g} s at steps of "
                f"{h_min:g} s, one step in {sample_every} kept), above max_bytes = {max_bytes / 2**20:.0f} MiB; "
                "raise sample_every, shorten the duration, or raise max_bytes"
            )
        th = np.zeros(6) if theta is None else check.vector("theta", theta, 6)
        params = self.param_vector(
            stride_mode=False, disturbance=disturbance, t_stop=duration, ground=ground, passive=passive
        )
        z0 = self._initial_z(x0[None, :], np.zeros(1), in_stride=False, ground=ground)
        sim = chunk_functions(self.settings.chunk, self.backend)
        samples = Samples(z0[:, 0], sample_every)
        z = self._advance(sim, z0, th[:, None], params[:, None], self.settings.step_budget(duration), samples)
        traj = self._trajectory(sim, samples, th[:, None], params[:, None])
        zf = z[:, 0]
        status = Status(int(zf[Z["status"]]))
        return Rollout(
            status, traj, float(zf[Z["int_actuation"]]), float(zf[Z["int_hip_surface"]]), float(zf[Z["actuation_work"]])
        )

    def strides(
        self,
        impact_states: np.ndarray,
        thetas: np.ndarray,
        *,
        disturbance: HipDisturbance | Sequence[HipDisturbance | None] | None = None,
        t0: float | np.ndarray = 0.0,
        trajectory: bool = False,
        check_bounds: bool = True,
        passive: Sequence[PassiveParams] | None = None,
    ) -> list[StrideResult]:
        """Batched strides: ``impact_states`` and ``thetas`` of shape (n, 6) (or (6,)) in one compiled call.

        Each stride starts at a touchdown with its foot at the origin and ends at the next
        touchdown. ``t0`` is the start time (s) used by ``disturbance``: one for every stride, or a
        sequence of ``n`` (one per stride, ``None`` for none). An empty batch (``n = 0``) returns ``[]``.

        Actions are checked before simulating (:meth:`check_actions`): a ``sigma <= 0`` of a pulse
        with non-zero amplitude (a force that grows instead of decaying) is always refused, and with
        ``check_bounds=True`` (default) so is any entry outside ``actuation.bounds`` (a pulse of
        amplitude 0 is off: its ``sigma`` and ``mu`` are not checked). ``check_bounds=False`` admits actions outside
        the box (finite-difference probes, exploration): amplitudes of any sign and size and
        ``mu < 0`` (a pulse whose peak lies before touchdown, of which only the tail acts) are then
        the caller's responsibility. ``passive``: one :class:`PassiveParams` per stride in place of
        ``self.passive`` (co-design searches probe several designs in one call).
        """
        s = check.batch("impact_states", impact_states, 6)
        th = check.batch("thetas", thetas, 6)
        if th.shape[0] == 1 and s.shape[0] > 1:
            th = np.repeat(th, s.shape[0], axis=0)
        if th.shape[0] != s.shape[0]:
            raise ValueError(f"thetas has {th.shape[0]} rows but impact_states has {s.shape[0]}")
        n = s.shape[0]
        t0_arr = np.asarray(t0, dtype=float)
        if t0_arr.shape not in ((), (n,)) or not np.all(np.isfinite(t0_arr)):
            raise ValueError(f"t0 must be a finite number or an array of shape ({n},), got {t0!r}")
        self.check_actions(th, check_bounds=check_bounds)
        if n == 0:
            return []
        t0s = np.broadcast_to(t0_arr, (n,))
        rows = None if disturbance is None or isinstance(disturbance, HipDisturbance) else list(disturbance)
        if rows is not None and len(rows) != n:
            raise ValueError(f"disturbance has {len(rows)} entries but impact_states has {n} rows")
        params = self.param_vector(stride_mode=True, disturbance=None if rows is not None else disturbance)
        z0 = self._initial_z(self.full_states(s), t0s, in_stride=True, ground=True)
        max_steps = self.settings.step_budget(self.settings.t_max)
        pm = np.repeat(params[:, None], n, axis=1)
        for i, d in enumerate(rows or ()):  # one push per stride: its own parameter column
            if d is not None and not isinstance(d, HipDisturbance):
                raise ValueError(f"disturbance[{i}] must be a HipDisturbance or None, got {type(d).__name__}")
            pm[P["disturbance"], i] = (d or HipDisturbance()).vector()
        if passive is not None:
            designs = list(passive)
            if len(designs) != n or not all(isinstance(p, PassiveParams) for p in designs):
                raise ValueError(f"passive must be {n} PassiveParams, one per stride, got {passive!r}")
            pm[P["passive"]] = np.array([p.vector() for p in designs]).T
        sim = chunk_functions(self.settings.chunk, self.backend)
        if trajectory:
            results = []
            for i in range(n):
                samples = Samples(z0[:, i])
                z = self._advance(sim, z0[:, i : i + 1], th[i][:, None], pm[:, i : i + 1], max_steps, samples)
                traj = self._trajectory(sim, samples, th[i][:, None], pm[:, i : i + 1])
                results.append(stride_result(z0[:, i], z[:, 0], self.foot_position(z[0:4, 0])[0], traj))
            return results
        z = self._advance(sim, z0, th.T.copy(), pm, max_steps)
        p = np.repeat(self.leg.vector()[:, None], n, axis=1)
        feet = np.asarray(_mapped(_kinematics()["foot_position"], n)(z[0:4], p))
        return [stride_result(z0[:, i], z[:, i], feet[0, i], None) for i in range(n)]

    def stride(
        self,
        impact_state: np.ndarray,
        theta: np.ndarray,
        *,
        disturbance: HipDisturbance | None = None,
        t0: float = 0.0,
        trajectory: bool = False,
        check_bounds: bool = True,
    ) -> StrideResult:
        """One stride from ``impact_state`` (6,) with action ``theta`` (6,); the action is checked as
        in :meth:`strides` (``sigma > 0`` always, inside ``actuation.bounds`` unless ``check_bounds=False``)."""
        s = check.vector("impact_state", impact_state, 6)
        th = check.vector("theta", theta, 6)
        t0 = check.finite("stride", "t0", t0)
        return self.strides(s, th, disturbance=disturbance, t0=t0, trajectory=trajectory, check_bounds=check_bounds)[0]

    def check_actions(self, thetas: np.ndarray, *, check_bounds: bool = True) -> None:
        """Refuse non-physical actions ``thetas`` (n, 6) with a ``ValueError`` naming the row and entry.

        A pulse whose amplitude is exactly 0 is switched off: its ``sigma`` and ``mu`` are not
        checked (``theta = 0`` is the passive leg). For every other pulse, always: its ``sigma``
        must be positive (``A exp(-sigma t^2)`` with ``sigma <= 0`` is a constant or growing force,
        not a pulse). With ``check_bounds``: every checked entry inside ``actuation.bounds``, up to a
        tolerance of ``1e-6`` of the bound's scale (``max(1, |bound|, span)``), which admits
        round-off of the affine maps and solvers' bound relaxations.
        """
        th = np.asarray(thetas, dtype=float).reshape(-1, 6)
        on = th[:, 0:2] != 0.0  # (n, 2): pulse x, pulse y switched on
        checked = np.column_stack([np.ones_like(on), on, on])  # A_x, A_y, sigma_x, sigma_y, mu_x, mu_y
        sig = th[:, 2:4]
        bad = np.argwhere(on & ~(sig > 0))
        if bad.size:
            i, j = (int(v) for v in bad[0])
            raise ValueError(
                f"thetas row {i}: {ACTION_NAMES[2 + j]} = {sig[i, j]!r} must be positive (a Gaussian pulse "
                f"A exp(-sigma t^2) with A != 0 needs sigma > 0); {len(bad)} entr{'y' if len(bad) == 1 else 'ies'} "
                "refused"
            )
        if not check_bounds:
            return
        b = self.actuation.bounds
        tol = 1e-6 * np.maximum.reduce([np.ones(6), np.abs(b.low), np.abs(b.high), b.high - b.low])
        outside = np.argwhere(checked & ((th < b.low - tol) | (th > b.high + tol)))
        if outside.size:
            i, j = (int(v) for v in outside[0])
            raise ValueError(
                f"thetas row {i}: {ACTION_NAMES[j]} = {th[i, j]!r} is outside the action bounds "
                f"[{b.low[j]:g}, {b.high[j]:g}] ({len(outside)} entries outside); clip it "
                "(ActionBounds.clip) or pass check_bounds=False to simulate outside the box"
            )

    def stride_jacobian(
        self,
        impact_state: np.ndarray,
        theta: np.ndarray,
        *,
        method: str = "ad",
        rel_step: float = 1e-4,
        passive: bool = False,
    ) -> StrideJacobian:
        """Jacobians of the stride map (see :func:`sebic.model.sensitivity.stride_jacobian`)."""
        return stride_jacobian(self, impact_state, theta, method=method, rel_step=rel_step, passive=passive)
