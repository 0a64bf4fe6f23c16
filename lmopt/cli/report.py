"""``lmopt report``: one self-contained HTML page of every figure the results support."""

from __future__ import annotations

from pathlib import Path

import click

from lmopt.cli.options import EXIT_HELP, handle_errors, output_option, report_damage, salvage_option
from lmopt.io.output_folder import check_parent_folder


@click.command(epilog=EXIT_HELP)
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@output_option(default=Path("report.html"))
@click.option(
    "--best",
    "n_best",
    type=click.IntRange(1),
    default=3,
    show_default=True,
    help="How many of the best networks the spectrum and speed figures compare.",
)
@salvage_option
@handle_errors
def report(files: tuple[Path, ...], output: Path, n_best: int, salvage: bool = False) -> None:
    """Write one self-contained HTML page (--output) with every figure the results FILES support.

    Needs Matplotlib: pip install 'lmopt[plot]'."""
    from lmopt.io.results import read_results
    from lmopt.report.figures import require_matplotlib
    from lmopt.report.html import write_report

    require_matplotlib()
    loaded = [read_results(f, salvage=salvage) for f in files]
    check_parent_folder(output)
    write_report(loaded, output, n_best=n_best)
    click.echo(f"wrote {output}")
    report_damage(loaded)
