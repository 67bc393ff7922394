"""Stride controllers: one decision per stride, batched.

A stride controller (:class:`StrideController`) is any object with

- ``name: str``, how tables and figures call it;
- ``actions(states) -> thetas``: impact states ``states`` (n, 6) (``[theta_hip, theta_knee,
  omega_hip, omega_knee, v_x, v_y]``, rad, rad/s, m/s) to the **physical** action parameters
  ``thetas`` (n, 6) of each row's next stride, ``[A_x, A_y, sigma_x, sigma_y, mu_x, mu_y]``
  (N, N, 1/s^2, 1/s^2, s, s; the units of :attr:`sebic.optim.Gait.theta`), within the leg's
  action bounds.

The protocol is structural (:class:`typing.Protocol`): a learned policy joins by having those two
members, without importing anything from here. Two controllers of the model-based baseline live here:

- :class:`OpenLoop`: the gait's own action ``theta*`` at every stride, whatever the state;
- :class:`Feedback`: the LQR stride feedback ``clip(theta* + K (s - s*))``
  (:class:`sebic.optim.stride_feedback.StrideFeedback`).

Batch invariance. The robustness study runs many cases as the rows of one batched simulation and
promises that a row's result does not depend on its batch-mates. Both controllers here compute
each row by itself (no matrix product whose rounding depends on the batch size), so
``actions(S)[i]`` equals ``actions(S[i:i+1])[0]`` bit for bit. A controller without that property
still works; its batched and per-case results then agree only to rounding.

Controllers must pickle to run in joblib worker processes or on a Dask cluster (``n_jobs != 1``
or ``scheduler``); both here do.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from sebic.model import validation as check
from sebic.optim.stride_feedback import StrideFeedback


@runtime_checkable
class StrideController(Protocol):
    """A stride controller: ``name`` and ``actions(states (n, 6)) -> thetas (n, 6)`` (physical units)."""

    name: str

    def actions(self, states: np.ndarray) -> np.ndarray:
        """Actions (n, 6) for impact states (n, 6)."""
        ...


def _states(owner: str, states: object) -> np.ndarray:
    """``states`` as a finite (n, 6) float array (``ValueError`` naming ``owner`` otherwise)."""
    return check.batch(f"{owner}.actions: states", states, 6)


def _name(owner: str, name: object) -> str:
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"{owner}.name must be a non-empty string, got {name!r}")
    return name


@dataclass(frozen=True)
class OpenLoop:
    """The same action ``theta`` (6,) (physical units) at every stride, whatever the state."""

    theta: np.ndarray
    name: str = "open-loop"

    def __post_init__(self) -> None:
        theta = check.vector("OpenLoop.theta", self.theta, 6).copy()
        theta.setflags(write=False)
        object.__setattr__(self, "theta", theta)
        _name("OpenLoop", self.name)

    def actions(self, states: np.ndarray) -> np.ndarray:
        """``theta`` repeated for each of the ``n`` rows of ``states`` (n, 6): shape (n, 6)."""
        s = _states("OpenLoop", states)
        return np.repeat(self.theta[None, :], s.shape[0], axis=0)


@dataclass(frozen=True)
class Feedback:
    """LQR stride feedback: ``clip(theta* + K (s - s*), bounds)`` of a :class:`StrideFeedback`.

    Equal to :meth:`StrideFeedback.action` up to rounding; computed row by row (see the module
    docstring, "Batch invariance").
    """

    feedback: StrideFeedback
    name: str = "LQR"

    def __post_init__(self) -> None:
        if not isinstance(self.feedback, StrideFeedback):
            raise ValueError(f"Feedback.feedback must be a StrideFeedback, got {type(self.feedback).__name__}")
        _name("Feedback", self.name)

    def actions(self, states: np.ndarray) -> np.ndarray:
        """Actions (n, 6) for impact states (n, 6), clipped to the feedback's bounds."""
        s = _states("Feedback", states)
        fb = self.feedback
        ds = s - fb.s_star
        # Row-wise products summed along the last axis: the same operations for every row, whatever n.
        du = np.sum(fb.K[None, :, :] * ds[:, None, :], axis=2)
        return fb.bounds.clip(fb.theta_star + du)


def validate_controller(controller: object) -> StrideController:
    """``controller`` itself if it has a non-empty ``name`` string and a callable ``actions``; else ``ValueError``."""
    name = getattr(controller, "name", None)
    if not isinstance(name, str) or not name.strip():
        raise ValueError(
            f"a stride controller needs a non-empty name string, got {type(controller).__name__} with name {name!r}"
        )
    if not callable(getattr(controller, "actions", None)):
        raise ValueError(f"stride controller {name!r} ({type(controller).__name__}) has no callable actions(states)")
    return controller


__all__ = ["Feedback", "OpenLoop", "StrideController", "validate_controller"]
