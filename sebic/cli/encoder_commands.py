"""The state encoder: ``encoder``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from sebic.cli.app import app
from sebic.cli.contract import InputError, command_contract, load_profile, read_gait, reading, writing
from sebic.cli.options import PROFILE_HELP
from sebic.outputs import atomic_write, check_file


@app.command()
@command_contract
def encoder(
    out: Annotated[Path, typer.Option("--out", help="The encoder file to write (.pt).")] = Path("runs/encoder.pt"),
    profile: Annotated[str, typer.Option("--profile", help=PROFILE_HELP)] = "paper",
    gait: Annotated[
        Path | None,
        typer.Option(
            "--gait",
            help="Gait JSON of the profile the states are grown around (default: the profile's baseline); give "
            "the gait a policy trains on (its --warm-start) so the encoder covers what that policy sees.",
        ),
    ] = None,
    states: Annotated[
        int, typer.Option("--states", help="Feasible impact states to simulate (70 % train, 30 % held out).")
    ] = 15_000,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the states and of the training (non-negative).")] = 0,
    epochs: Annotated[int, typer.Option("--epochs", help="Training epochs (Adam, cosine decay).")] = 1000,
) -> None:
    """Train the paper's 6-3-6 state encoder on feasible impact states around the profile's gait; write
    OUT (a sebic.rl.encoder.StateEncoder file recording its profile) for sebic train --encoder.

    Exit codes: 0 written, 2 a bad option, gait or --out (nothing written).
    """
    from sebic.rl.encoder import train_encoder
    from sebic.rl.impact_states import generate_impact_states

    if out.suffix != ".pt":
        raise InputError(f"--out must be a .pt file, got {out}")
    check_file(out, "--out")
    for option, value, low in (("--states", states, 10), ("--seed", seed, 0), ("--epochs", epochs, 1)):
        if value < low:
            raise InputError(f"{option} must be an integer >= {low}, got {value}")
    prof = load_profile(profile)
    if gait is None:
        with reading("--profile"):
            centre = prof.baseline_gait()
    else:
        centre = read_gait(gait, "--gait")
        with reading("--gait"):
            prof.check(centre.profile, f"gait {gait}")
    typer.echo(f"encoder ({prof.name}): simulating {states} feasible impact states ...", err=True)
    with reading(kinds=(ValueError, RuntimeError)):  # a gait too unstable to grow the set from
        found = generate_impact_states(states, seed, gait=centre)
    typer.echo(f"training on {found.states.shape[0]} states ({100 * found.ok_share:.1f} % of strides ok) ...", err=True)
    model, report = train_encoder(found.states, seed=seed, epochs=epochs)
    model.profile = prof.name
    with writing(out):
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(out, model.to_bytes())
    typer.echo(report.summary())
    typer.echo(f"wrote {out}")
