"""Option types and texts shared by the commands."""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated

import typer

OVERWRITE_HELP = (
    "Write into an --out folder that holds another command's outputs or files sebic did not write "
    "(the old outputs its manifest lists are replaced; other files are left)."
)


class DataFormat(StrEnum):
    """``sebic simulate --format``: :data:`sebic.model.scenario.FORMATS`."""

    npz = "npz"
    csv = "csv"


class Method(StrEnum):
    """``sebic optimise --method``: :data:`sebic.optim.baseline.METHODS`."""

    simulator = "simulator"
    collocation = "collocation"


class Contact(StrEnum):
    """``sebic optimise --contact``: :data:`sebic.optim.collocation_options.CONTACTS`."""

    smoothed = "smoothed"
    scheduled = "scheduled"


class Actuation(StrEnum):
    """``sebic optimise --actuation``: :data:`sebic.model.actuation.ACTUATION_MODELS`."""

    external = "external"
    joint_torque = "joint_torque"


class BoundSet(StrEnum):
    """``sebic optimise --bounds``: :class:`~sebic.model.ActionBounds` or :meth:`~sebic.model.ActionBounds.hardware`."""

    default = "default"
    hardware = "hardware"


# ---- the error contract -------------------------------------------------------------------------


PROFILE_HELP = (
    "Profile: a shipped name (paper: the paper's external force; realisable: joint torques, hardware bounds, "
    "gait limits) or a .toml/.json profile file."
)


#: ``--jobs`` of the commands that run through the shared executor (sebic.parallel).
JobsOption = Annotated[int, typer.Option("--jobs", help="Local parallel jobs (unused with --scheduler).")]
#: ``--scheduler`` of the same commands.
SchedulerOption = Annotated[
    str | None,
    typer.Option("--scheduler", help="Dask scheduler address (e.g. tcp://host:8786): run the work on that cluster."),
]

MIN_DAMPING_HELP = (
    "Floor of the co-designed dampers b_hip, b_knee (N m s/rad; with --codesign naming one). Without it a "
    "co-design drives them to zero."
)
RECOVERY_HELP = (
    "Stability bound: admit only gaits whose own LQR loop returns from pushes of this radius (STATE_SCALE "
    "units) along every impact-state direction, both signs, within 30 strides to a tenth of it."
)
