"""``lmopt compare``: rank the networks of one or more results files."""

from __future__ import annotations

from pathlib import Path

import click

from lmopt.cli.options import handle_errors


@click.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["table", "csv", "markdown", "json"]),
    default="table",
    show_default=True,
)
@handle_errors
def compare(files: tuple[Path, ...], fmt: str) -> None:
    """Rank the networks of one or more results FILES by cost."""
    from lmopt.io.results import read_results
    from lmopt.optimisation.ranking import format_ranking, rank_records

    loaded = [read_results(f, summary=True) for f in files]  # what the ranking needs
    click.echo(format_ranking(rank_records(loaded), fmt), nl=False)
    for r in loaded:
        if r.incomplete:
            click.echo(
                f"note: {r.path}: incomplete networks not ranked: {', '.join(r.incomplete)}",
                err=True,
            )
