"""``python -m sebic.cli``."""

from sebic.cli import app

app()
