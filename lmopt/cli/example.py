"""``lmopt example``: write a ready example (exported matrices and config)."""

from __future__ import annotations

from pathlib import Path

import click

from lmopt.cli.options import EXIT_HELP, handle_errors
from lmopt.errors import InputError


@click.command(epilog=EXIT_HELP)
@click.argument("name", type=click.Choice(["vehicle", "two_mass"]))
@click.argument("directory", type=click.Path(path_type=Path))
@click.option("--overwrite", is_flag=True, help="Replace files that already exist.")
@handle_errors
def example(name: str, directory: Path, overwrite: bool) -> None:
    """Write example NAME (exported matrices and a ready config) into DIRECTORY."""
    from lmopt.examples.writers import write_two_mass, write_vehicle

    writer = write_vehicle if name == "vehicle" else write_two_mass
    try:
        cfg = writer(directory, overwrite=overwrite)
    except FileExistsError as exc:
        raise InputError(
            "already exists; pass --overwrite to replace it", file=str(exc.args[0])
        ) from None
    except OSError as exc:
        raise InputError(f"cannot write the example: {exc.strerror}", file=str(directory)) from None
    click.echo(f"wrote {cfg}; run: lmopt optimise {cfg}")
