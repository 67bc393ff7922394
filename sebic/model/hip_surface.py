"""The virtual surface under the hip: it pushes the hip up (``f_v >= 0``) when it sinks below a height.

``f_v = k (h - y_hip) - b v_y`` while ``y_hip < h``, clipped at zero (it never pulls). Its integral
over a stride is the stability reward's penalty, ``R_s = 2 / (integral f_v dt + 1)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from casadi import fmax, if_else

from sebic.model import validation as check
from sebic.model.fields import FieldMap

#: Order of the packed surface vector (:meth:`HipSurfaceParams.vector`): m, N/m, N s/m.
SURFACE_FIELDS: tuple[str, ...] = ("height", "stiffness", "damping")
SURFACE = FieldMap(SURFACE_FIELDS)
SURFACE_VECTOR_SIZE = len(SURFACE_FIELDS)


@dataclass(frozen=True)
class HipSurfaceParams:
    """Height (m), stiffness (N/m) and damping (N s/m) of the virtual hip surface.

    Not given by the paper. Default height 0.55 m: 60 % of the leg length ``l1 + l2`` (a hip lower
    than that is a collapsed leg, knee bent by well over 90 deg). Default stiffness 3500 N/m: body
    weight holds the hip 2 cm into the surface. Damping 0 keeps the surface conservative.
    """

    height: float = 0.55
    stiffness: float = 3500.0
    damping: float = 0.0

    def __post_init__(self) -> None:
        check.positive("HipSurfaceParams", "height", self.height)
        check.non_negative("HipSurfaceParams", "stiffness", self.stiffness)
        check.non_negative("HipSurfaceParams", "damping", self.damping)

    def vector(self) -> np.ndarray:
        """The packed constants in ``SURFACE_FIELDS`` order, shape (``SURFACE_VECTOR_SIZE``,)."""
        return np.array(SURFACE.pack({n: getattr(self, n) for n in SURFACE_FIELDS}), dtype=float)


def hip_surface_force(y_hip, v_y, sp):
    """``f_v >= 0`` (N), the vertical push of the virtual surface on the hip."""
    height, stiffness, damping = SURFACE.of(sp).get("height", "stiffness", "damping")
    depth = height - y_hip
    return if_else(depth > 0, fmax(stiffness * depth - damping * v_y, 0), 0)
