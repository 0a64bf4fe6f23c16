"""``lmopt networks``: list the networks found, with expression, bounds and Y(s)."""

from __future__ import annotations

from pathlib import Path

import click

from lmopt.cli.options import EXIT_HELP, handle_errors
from lmopt.errors import InputError


@click.command(epilog=EXIT_HELP)
@click.option(
    "--path",
    "paths",
    multiple=True,
    type=click.Path(path_type=Path),
    help="Folder of network files (repeatable); the shipped networks/ folder is always searched.",
)
@handle_errors
def networks(paths: tuple[Path, ...]) -> None:
    """List every network found, with its expression, elements and Y(s)."""
    from lmopt.config import shipped_networks_dir
    from lmopt.io.network_files import network_catalogue

    for p in paths:
        if not p.is_dir():
            raise InputError("not a folder of network files", file=str(p), key="--path")
    cat = network_catalogue([*paths, shipped_networks_dir()])
    if not cat:
        raise InputError("no network files (*.yaml) found", key="--path")
    for net in cat.values():
        click.echo(f"{net.name}: {net.expression}")
        if net.description:
            click.echo(f"  {net.description}")
        for e in net.elements:
            click.echo(
                f"  {e.name:<6} {e.kind:<8} {e.value:10.4g} {e.unit:<5} "
                f"bounds [{e.lower:.4g}, {e.upper:.4g}]"
            )
        adm = net.rational()
        click.echo(f"  Y(s) = {adm}   (static stiffness {adm.static_stiffness:.4g} N/m)")
        click.echo(f"  source {net.source}")
