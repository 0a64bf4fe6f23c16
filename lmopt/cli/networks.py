"""``lmopt networks``: list the networks found, with expression, bounds and Y(s)."""

from __future__ import annotations

import json
from pathlib import Path

import click

from lmopt.cli.options import EXIT_HELP, handle_errors, json_option
from lmopt.errors import InputError


@click.command(epilog=EXIT_HELP)
@click.option(
    "--path",
    "paths",
    multiple=True,
    type=click.Path(path_type=Path),
    help="Folder of network files (repeatable); the shipped networks/ folder is always searched.",
)
@click.option(
    "--enumerate",
    "enumerate_",
    is_flag=True,
    help="List every irreducible series-parallel network of up to --max-elements elements "
    "instead of the network files.",
)
@click.option("--max-elements", type=int, default=None, metavar="N", help="With --enumerate: 1..7.")
@click.option(
    "--max-per-type",
    default=None,
    metavar="spring=N,damper=N,inerter=N",
    help="With --enumerate: most elements of each type.",
)
@click.option(
    "--parallel-with",
    default=None,
    metavar="NAME",
    help="With --enumerate: a spring in parallel with every network (value and bounds from "
    "the first network file with an element of that name, e.g. k_y).",
)
@json_option
@handle_errors
def networks(
    paths: tuple[Path, ...],
    enumerate_: bool,
    max_elements: int | None,
    max_per_type: str | None,
    parallel_with: str | None,
    as_json: bool,
) -> None:
    """List every network found, with its expression, elements and Y(s).

    With --enumerate, the enumerated networks instead (also as --json)."""
    from lmopt.config import shipped_networks_dir
    from lmopt.io.network_files import network_catalogue

    for p in paths:
        if not p.is_dir():
            raise InputError("not a folder of network files", file=str(p), key="--path")
    cat = network_catalogue([*paths, shipped_networks_dir()])
    if enumerate_:
        from lmopt.devices.enumeration import enumeration_listing, enumeration_text, parse_per_type
        from lmopt.io.network_files import parallel_element

        if max_elements is None:
            raise InputError("--enumerate needs --max-elements N", key="--max-elements")
        pel = None if parallel_with is None else parallel_element(parallel_with, cat.values())
        listing = enumeration_listing(max_elements, parse_per_type(max_per_type), pel)
        click.echo(json.dumps(listing, indent=2) if as_json else enumeration_text(listing))
        return
    if max_elements is not None or max_per_type or parallel_with or as_json:
        raise InputError(
            "--max-elements, --max-per-type, --parallel-with and --json go with --enumerate",
            key="--enumerate",
        )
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
