"""Trajectories of a simulation: which steps are kept, and the outputs evaluated on them.

:class:`Samples` collects the simulator's per-step states chunk by chunk, keeping every
``every``-th distinct step, every located event, the final state, and at each event its left
limit (the event's state with the pre-event discrete state), so that forces that switch at an
event (ground, gated actuation) show their jump at one time. :func:`output_function` gives the
per-sample outputs of a packed state; :func:`assemble` builds the :class:`Trajectory`.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from sebic.model.dynamics import forces
from sebic.model.layout import N_CONTINUOUS, NP, NX, NZ, Z
from sebic.model.results import Trajectory

#: Per-sample outputs, in the order of :func:`output_function`'s result.
OUTPUT_NAMES = ("F_pg_x", "F_pg_y", "F_ag_x", "F_ag_y", "f_v", "disturbance", "foot_x", "foot_y")
N_OUTPUTS = len(OUTPUT_NAMES)
#: Bytes held per kept sample while a trajectory is built: the packed state, its outputs, and the
#: :class:`Trajectory`'s own copies of ``t`` and ``x`` and its two flags.
BYTES_PER_SAMPLE = 8 * (NZ + N_OUTPUTS + 1 + NX) + 2

_T, _EVENTS = Z["t"], Z["events"]


@lru_cache(maxsize=1)
def output_function() -> ca.Function:
    """``outputs(z (NZ,), theta (6,), P (NP,)) -> (N_OUTPUTS,)`` (SX): ground force F_pg (2) N,
    gated actuation F_ag (2) N, hip-surface force f_v N, disturbance N, foot position (2) m."""
    z, theta, params = ca.SX.sym("z", NZ), ca.SX.sym("theta", 6), ca.SX.sym("P", NP)
    f = forces(z[0:NX], z, theta, params, z[_T], z[_T])
    out = ca.vertcat(f["ground"], f["actuation"], f["f_v"], f["disturbance"], f["foot"])
    return ca.Function("outputs", [z, theta, params], [out], ["z", "theta", "P"], ["outputs"])


class Samples:
    """Kept states of one simulation, fed chunk by chunk (memory grows with the kept samples only).

    A step is *distinct* when time advanced or an event happened (frozen steps after the end are
    not). Distinct step ``i`` (``z0`` is 0) is kept when ``i % every == 0``, when it is a located
    event (kept with its left limit just before it), or when it is the last.
    """

    def __init__(self, z0: np.ndarray, every: int = 1) -> None:
        self.every = int(every)
        self._blocks: list[np.ndarray] = [np.asarray(z0, dtype=float).reshape(NZ, 1).copy()]
        self._prev = self._blocks[0][:, 0]  # last state fed, distinct or not
        self._last = self._prev  # last distinct state
        self._count = 1  # distinct states seen
        self._last_kept = True

    def add(self, block: np.ndarray) -> None:
        """Feed the states of consecutive steps, shape (NZ, m)."""
        raw = np.concatenate([self._prev[:, None], block], axis=1)
        changed = (np.diff(raw[_T]) > 0) | (raw[_EVENTS, 1:] != raw[_EVENTS, :-1])
        self._prev = block[:, -1].copy()
        new = block[:, changed]
        m = new.shape[1]
        if m == 0:
            return
        before = np.concatenate([self._last[:, None], new[:, :-1]], axis=1)
        event = new[_EVENTS] != before[_EVENTS]
        keep = event | ((self._count + np.arange(m)) % self.every == 0)
        self._count += m
        self._last = new[:, -1].copy()
        self._last_kept = bool(keep[-1])
        left = new[:, event].copy()
        left[N_CONTINUOUS:] = before[N_CONTINUOUS:, event]
        left[_T] = new[_T, event]
        kept = new[:, keep]
        self._blocks.append(np.insert(kept, np.flatnonzero(event[keep]), left, axis=1) if left.size else kept)

    def array(self) -> np.ndarray:
        """The kept states in time order, left limits included, shape (NZ, n)."""
        tail = [] if self._last_kept else [self._last[:, None]]
        return np.hstack(self._blocks + tail)


def assemble(zs: np.ndarray, outputs: np.ndarray) -> Trajectory:
    """The :class:`Trajectory` of kept states ``zs`` (NZ, n) and their outputs (N_OUTPUTS, n)."""
    return Trajectory(
        t=zs[_T].copy(),
        x=zs[0:NX].T.copy(),
        ground=outputs[0:2].T,
        actuation=outputs[2:4].T,
        f_v=outputs[4],
        disturbance=outputs[5],
        contact=zs[Z["contact"]] > 0.5,
        stick=zs[Z["stick"]] > 0.5,
        foot=outputs[6:8].T,
    )


def estimated_bytes(duration: float, h_min: float, every: int) -> int:
    """Worst-case bytes of a trajectory of ``duration`` (s) at steps of ``h_min`` (s), every ``every``-th kept."""
    return int(BYTES_PER_SAMPLE * (duration / h_min / every + 1))
