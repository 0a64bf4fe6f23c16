"""``lmopt example``: write a ready example (exported matrices and config)."""

from __future__ import annotations

from pathlib import Path

import click

from lmopt.cli.options import EXIT_HELP, handle_errors, overwrite_option
from lmopt.errors import InputError
from lmopt.examples.writers import EXAMPLES


@click.command(epilog=EXIT_HELP)
@click.argument("name", type=click.Choice(list(EXAMPLES)))
@click.argument("directory", type=click.Path(path_type=Path))
@overwrite_option
@handle_errors
def example(name: str, directory: Path, overwrite: bool) -> None:
    """Write example NAME (exported matrices and a ready config) into DIRECTORY."""
    try:
        cfg = EXAMPLES[name](directory, overwrite=overwrite)
    except FileExistsError as exc:
        raise InputError(
            "already exists; pass --overwrite to replace it", file=str(exc.args[0])
        ) from None
    except OSError as exc:
        raise InputError(f"cannot write the example: {exc.strerror}", file=str(directory)) from None
    click.echo(f"wrote {cfg}; run: lmopt optimise {cfg}")
