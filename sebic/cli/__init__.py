"""The ``sebic`` command line (``sebic --help``).

Each command imports the layers it needs when it runs, so that ``sebic --help`` and the light
commands never load torch, CasADi or matplotlib: the function-level imports below are deliberate.

Exit codes, the same for every command: 0 success; 1 a reported domain failure (a fall, no gait,
no feasible design, a policy that misses its targets); 2 bad input or environment (a missing,
unreadable, corrupt or wrong-kind file, an unusable output path, a bad option), with exactly one
``error:`` line on stderr naming the file or option; 130 interrupted (Ctrl-C or SIGTERM), outputs left as
they were. Outputs go through :mod:`sebic.outputs`: complete or absent.
"""

from sebic.cli import model_commands  # noqa: I001  (registration order = the order of `sebic --help`)
from sebic.cli import gait_commands, learning_commands, encoder_commands, study_commands
from sebic.cli import basin_commands
from sebic.cli.app import app

__all__ = [
    "app",
    "basin_commands",
    "encoder_commands",
    "gait_commands",
    "learning_commands",
    "model_commands",
    "study_commands",
]
