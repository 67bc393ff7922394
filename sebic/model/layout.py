"""Index layout of the simulator's packed vectors (one definition for every compiled function).

``z`` (``NZ``,): the hybrid state of one simulation: the continuous state ``x = [q, v]`` (8), three
running integrals, then the discrete state. ``P`` (``NP``,): every model parameter and simulation
setting, so that one compiled function serves all parameter values.
"""

from __future__ import annotations

from enum import IntEnum

from sebic.model.actuation import ACTUATION_VECTOR_SIZE
from sebic.model.disturbance import DISTURBANCE_VECTOR_SIZE
from sebic.model.fields import FieldMap
from sebic.model.ground import GROUND_VECTOR_SIZE
from sebic.model.hip_surface import SURFACE_VECTOR_SIZE
from sebic.model.passive import PASSIVE_VECTOR_SIZE
from sebic.model.symbolic import PARAM_NAMES

#: Continuous state and integrals, then discrete state.
Z_NAMES: tuple[str, ...] = (
    "theta_hip",
    "theta_knee",
    "x",
    "y",
    "omega_hip",
    "omega_knee",
    "v_x",
    "v_y",
    "int_actuation",  # integral of |F_ag| dt (N s)
    "int_hip_surface",  # integral of f_v dt (N s)
    "actuation_work",  # integral of actuator power (J)
    "t",  # time (s)
    "t_touchdown",  # time of the touchdown that started the current actuation clock (s)
    "phase",  # 0 ground phase (ground forces on, small steps), 1 air phase
    "contact",  # 1 while the foot is in contact (located events)
    "stick",  # 1 stick, 0 slide
    "anchor",  # stick anchor x0 (m)
    "direction",  # sliding direction (+1 / -1)
    "armed",  # 1 once sliding faster than v_limit in the sliding direction
    "lifted",  # 1 once the foot has cleared the ground after the stride's stance
    "status",  # Status code; non-zero freezes the simulation
    "t_contact_end",  # time the foot last left the ground (s)
    "peak_friction",  # max |F_x| / F_y of ground + contact pulse, where F_y > grf_floor BW (step ends)
    "peak_grf",  # max vertical force of ground + contact pulse (N) (step ends)
    "peak_actuation",  # max |F_ag| (N)
    "peak_ground_force",  # max vertical ground force F_pg,y (N) (step ends and event left limits)
    "ground_friction",  # max |F_pg,x| / F_pg,y where F_pg,y > grf_floor BW (idem, and its floor crossings)
    "bearing_time",  # time with F_pg,y > grf_floor BW (s), crossings interpolated within a step
    "slip_load",  # max F_pg,y at a stick -> slide event in contact (N; 0 if none)
    "stick_friction",  # ground_friction over the sticking steps only (1)
    "events",  # number of located events (diagnostic)
)
Z = FieldMap(Z_NAMES)
NZ = len(Z_NAMES)
NX = 8
N_CONTINUOUS = 11  # x plus the three integrals, integrated together

SETTING_NAMES: tuple[str, ...] = (
    "h_ground",
    "h_air",
    "clearance",
    "t_stance_max",
    "t_max",
    "fall_height",
    "stride_mode",
    "t_stop",
    "ground_on",
    "grf_floor",
    "stiff_factor",
)

P_BLOCKS: tuple[tuple[str, int], ...] = (
    ("leg", len(PARAM_NAMES)),
    ("passive", PASSIVE_VECTOR_SIZE),
    ("ground", GROUND_VECTOR_SIZE),
    ("surface", SURFACE_VECTOR_SIZE),
    ("actuation", ACTUATION_VECTOR_SIZE),
    ("disturbance", DISTURBANCE_VECTOR_SIZE),
    ("settings", len(SETTING_NAMES)),
)


def _blocks() -> dict[str, slice]:
    out, start = {}, 0
    for name, size in P_BLOCKS:
        out[name] = slice(start, start + size)
        start += size
    return out


P = _blocks()
NP = sum(size for _, size in P_BLOCKS)
#: Settings by name: ``SETTINGS`` indexes the settings block, ``S`` the whole of ``P``.
SETTINGS = FieldMap(SETTING_NAMES)
S = {n: P["settings"].start + i for n, i in SETTINGS.items()}


class Status(IntEnum):
    """Outcome of a stride or rollout (the ``status`` entry of ``z``)."""

    RUNNING = 0
    OK = 1  # stride: reached the next touchdown
    FELL = 2  # hip below the fall height, or knee below the ground
    NO_LIFTOFF = 3  # stance longer than t_stance_max
    TIMEOUT = 4  # no touchdown before t_max
    DIVERGED = 5  # non-finite or unbounded state, or out of step budget
    FINISHED = 6  # rollout: reached its duration

    @property
    def label(self) -> str:
        return self.name.lower()
