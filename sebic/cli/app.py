"""The typer application every command registers with."""

from __future__ import annotations

import typer

from sebic.cli.contract import Group

app = typer.Typer(cls=Group, help="sebic: event-based impulsive control of a planar hopping leg.", no_args_is_help=True)


@app.callback()
def main() -> None:
    """sebic: event-based impulsive control of a planar hopping leg."""
