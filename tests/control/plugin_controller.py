"""A controller plugin for the registry test: resolved from its "module:attribute" string."""

from sebic.control import OpenLoop
from sebic.optim import Gait


def half_open_loop(gait: Gait) -> OpenLoop:
    return OpenLoop(gait.theta / 2, name="half")
