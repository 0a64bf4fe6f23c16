"""``lmopt plot KIND``: one figure of a results file as SVG, PNG or PDF."""

from __future__ import annotations

from pathlib import Path

import click

from lmopt.cli.options import EXIT_HELP, handle_errors, output_option
from lmopt.errors import InputError
from lmopt.io.output_folder import check_parent_folder
from lmopt.report import KINDS


@click.command(epilog=EXIT_HELP)
@click.argument("kind", type=click.Choice(KINDS))
@click.argument("file", type=click.Path(path_type=Path))
@click.option("--network", default=None, help="The network (default: the best ranked).")
@output_option(required=True)
@handle_errors
def plot(kind: str, file: Path, network: str | None, output: Path) -> None:
    """Draw one figure KIND of a results FILE into --output, a .svg, .png or .pdf file
    (`lmopt report` draws all of them).

    Needs Matplotlib: pip install 'lmopt[plot]'."""
    from lmopt.io.results import read_results
    from lmopt.report.figures import require_matplotlib, save_figure
    from lmopt.report.kinds import draw_kind

    require_matplotlib()
    if output.suffix.lower() not in (".svg", ".png", ".pdf"):
        raise InputError(
            "expected a figure file name ending in .svg, .png or .pdf",
            file=str(output),
            key="--output",
        )
    check_parent_folder(output)
    save_figure(draw_kind(kind, read_results(file), network), output)
    click.echo(f"wrote {output}")
