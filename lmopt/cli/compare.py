"""``lmopt compare``: rank the networks of one or more results files."""

from __future__ import annotations

import json
from pathlib import Path

import click

from lmopt.cli.options import EXIT_HELP, handle_errors, report_damage, salvage_option
from lmopt.optimisation.ranking_format import FORMATS


@click.command(epilog=EXIT_HELP)
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "--format",
    "fmt",
    type=click.Choice(FORMATS),
    default="table",
    show_default=True,
)
@click.option(
    "--top",
    type=click.IntRange(min=0),
    default=0,
    metavar="K",
    help="Show only the K best networks of each file (0: all).",
)
@click.option(
    "--complexity/--no-complexity",
    default=None,
    help="After the ranking (table and markdown formats): the best cost against complexity, "
    "the under-converged searches and the networks that reduce to the same simpler one "
    "[default: for files that hold enumerated networks].",
)
@click.option(
    "--columns",
    default=None,
    help="Comma-separated columns to show [default: all]: rank, network, cost, baseline, "
    "improvement, status, evaluations, report:<term>, curving:<output>, tgamma_curve, "
    "critical_speed, baseline_critical_speed, constraint:<term>, nonlinear_critical_speed, "
    "nonlinear_comfort_ratio, flags, expression, values "
    "(an unknown name lists those the files hold).",
)
@click.option(
    "--fronts",
    is_flag=True,
    help="Print every network's Pareto front (comfort against wear) on one table instead.",
)
@salvage_option
@handle_errors
def compare(
    files: tuple[Path, ...],
    fmt: str,
    top: int,
    complexity: bool | None,
    columns: str | None,
    fronts: bool,
    salvage: bool = False,
) -> None:
    """Rank the networks of one or more results FILES by cost.

    Shows everything computed: the cost, every report term (e.g. T-gamma on random
    track), steady curving (T-gamma and angle of attack, the worst export), critical
    speeds, constraint values, the nonlinear check when `lmopt nonlinear` stored one
    (the nonlinear critical speed and the nonlinear/linear comfort ratio), flags (with
    their advice under the table) and the evaluations. Costs within 0.1 % share a rank
    and carry a ``tie`` flag; within a tie the simplest network comes first. It leads
    with the recommended design (a line ``recommended:``): the simplest network within
    the tie tolerance of the best, what limits it, what more complex networks and the
    ceiling would add, and whether the nonlinear check holds it (``--format json``:
    ``{"recommendations": [...], "networks": [...]}``; csv: on stderr).
    """
    from lmopt.formatting import json_safe
    from lmopt.io.results import read_results
    from lmopt.optimisation.complexity import complexity_report
    from lmopt.optimisation.ranking import rank_records, top_records
    from lmopt.optimisation.ranking_format import format_fronts, format_ranking, split_columns
    from lmopt.optimisation.recommendation import recommendation_text, recommendations

    loaded = [read_results(f, summary=True, salvage=salvage) for f in files]
    records = rank_records(loaded)
    if fronts:
        text = format_fronts(records, fmt)
        click.echo(text if text.endswith("\n") else text + "\n", nl=False)
        report_damage(loaded)
        return
    chosen = None if columns is None else split_columns(columns)
    shown = top_records(records, top)
    recs = recommendations(loaded, records)
    if fmt == "json":  # the recommendation leads, then the ranked records
        payload = {"recommendations": [r.as_dict() for r in recs], "networks": shown}
        text = json.dumps(json_safe(payload), indent=2, allow_nan=False)
    else:
        text = format_ranking(shown, fmt, chosen)
        lead = recommendation_text(recs, fmt, several=len(loaded) > 1)
        if fmt == "csv":  # the table stays machine-readable: the answer goes to stderr
            for line in lead.splitlines():
                click.echo(line, err=True)
        elif lead:
            text = f"{lead}\n\n{text}"
    click.echo(text if text.endswith("\n") else text + "\n", nl=False)
    extra = complexity_report(loaded, fmt, complexity)
    if extra:
        click.echo(f"\n{extra}")
    if len(shown) < len(records):
        click.echo(f"note: top {top} of each file shown ({len(shown)} of {len(records)})", err=True)
    for r in loaded:
        if r.incomplete:
            click.echo(
                f"note: {r.path}: incomplete networks not ranked: {', '.join(r.incomplete)}",
                err=True,
            )
    report_damage(loaded)
