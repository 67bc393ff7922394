"""The ``sebic`` command line."""

from __future__ import annotations

import typer

app = typer.Typer(help="sebic: event-based impulsive control of a planar hopping leg.", no_args_is_help=True)


@app.callback()
def main() -> None:
    """sebic: event-based impulsive control of a planar hopping leg."""


@app.command()
def derive(check: bool = typer.Option(False, "--check", help="Exit non-zero if generated files are stale.")) -> None:
    """Regenerate the CasADi functions and the equations document from the symbolic source."""
    from sebic.model import codegen

    if check:
        stale = codegen.check()
        if stale:
            typer.echo(f"stale generated files (run `sebic derive`): {', '.join(stale)}", err=True)
            raise typer.Exit(1)
        typer.echo("generated files are up to date")
        return
    for path in codegen.write():
        typer.echo(f"wrote {path}")


if __name__ == "__main__":
    app()
