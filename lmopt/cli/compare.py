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
@click.option(
    "--columns",
    default=None,
    help="Comma-separated columns to show [default: all]: rank, network, cost, baseline, "
    "improvement, status, evaluations, report:<term>, curving:<output>, tgamma_curve, "
    "critical_speed, baseline_critical_speed, constraint:<term>, flags, expression, values "
    "(an unknown name lists those the files hold).",
)
@click.option(
    "--fronts",
    is_flag=True,
    help="Print every network's Pareto front (comfort against wear) on one table instead.",
)
@handle_errors
def compare(files: tuple[Path, ...], fmt: str, columns: str | None, fronts: bool) -> None:
    """Rank the networks of one or more results FILES by cost.

    Shows everything computed: the cost, every report term (e.g. T-gamma on random
    track), steady curving (T-gamma and angle of attack, the worst export), critical
    speeds, constraint values, flags (with their advice under the table) and the
    evaluations. Costs within 0.1 % share a rank and carry a ``tie`` flag.
    """
    from lmopt.io.results import read_results
    from lmopt.optimisation.ranking import (
        format_fronts,
        format_ranking,
        rank_records,
        split_columns,
    )

    loaded = [read_results(f) for f in files]
    if fronts:
        click.echo(format_fronts(rank_records(loaded), fmt))
        return
    chosen = None if columns is None else split_columns(columns)
    click.echo(format_ranking(rank_records(loaded), fmt, chosen), nl=False)
    for r in loaded:
        if r.incomplete:
            click.echo(
                f"note: {r.path}: incomplete networks not ranked: {', '.join(r.incomplete)}",
                err=True,
            )
