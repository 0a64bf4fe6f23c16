"""``lmopt export``: an optimum as a network file, or as Y(s) and a realisation."""

from __future__ import annotations

from pathlib import Path

import click

from lmopt.cli.options import EXIT_HELP, handle_errors, output_option, report_damage, salvage_option
from lmopt.errors import InputError
from lmopt.io.export import FORMATS, format_of_suffix


@click.command(name="export", epilog=EXIT_HELP)
@click.argument("file", type=click.Path(path_type=Path))
@click.argument("network")
@click.option(
    "--format",
    "fmt",
    type=click.Choice(FORMATS),
    default=None,
    help="Output format (default: from the output file's suffix).",
)
@output_option(required=True)
@salvage_option
@handle_errors
def export(file: Path, network: str, fmt: str | None, output: Path, salvage: bool = False) -> None:
    """Export the optimum of NETWORK in a results FILE: a network file with the optimised
    values (yaml), or its element values, Y(s) and a minimal state-space realisation
    (mat, json; input relative velocity in m/s, output force in N)."""
    from lmopt.io.export import export_network
    from lmopt.io.results import read_results

    if fmt is None:
        fmt = format_of_suffix(output.suffix)
        if fmt is None:
            raise InputError(
                f"cannot tell the format from the suffix; give --format {'|'.join(FORMATS)}",
                file=str(output),
            )
    loaded = read_results(file, salvage=salvage)
    lost = [line for line in loaded.damage if f"network {network} (networks/" in line]
    if network not in loaded.networks and lost:
        raise InputError(f"network {network} is damaged: {lost[0]}", file=str(file))
    record = export_network(loaded, network, fmt, output)
    if "groups" in record:  # several device groups: one device each
        for dev in record["groups"]:
            click.echo(
                f"wrote {output}: {network}, group {dev['group']} ({dev['network']}), "
                f"{dev['admittance']}, {dev['A'].shape[0]} states"
            )
        return
    click.echo(f"wrote {output}: {network}, {record['admittance']}, {record['A'].shape[0]} states")
    report_damage([loaded])
