"""The ``lmopt`` command line: thin commands that parse arguments and call the driver.

Exit status: 0 success; 1 some network failed (results for the others are
written); 2 bad input (one paragraph on stderr, no traceback); 130 interrupted.
"""

from __future__ import annotations

import logging

import click

from lmopt import __version__
from lmopt.cli.ceiling import ceiling
from lmopt.cli.check import check
from lmopt.cli.compare import compare
from lmopt.cli.example import example
from lmopt.cli.export import export
from lmopt.cli.locate import locate
from lmopt.cli.logs import configure_logging
from lmopt.cli.networks import networks
from lmopt.cli.nonlinear import nonlinear
from lmopt.cli.optimise import optimise
from lmopt.cli.plot import plot
from lmopt.cli.report import report
from lmopt.cli.track import track


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="lmopt")
@click.option("-v", "--verbose", count=True, help="More detail on stderr (repeatable).")
@click.option("-q", "--quiet", count=True, help="Only warnings and errors on stderr.")
def main(verbose: int, quiet: int) -> None:
    """Find the best passive suspension network (springs, dampers, inerters) and its
    element values inside a large linear model, by the Location Matrix method.

    \b
    Exit status: 0 success; 1 some network failed or found no stable design (the
    others are written), or writing failed midway (finished networks are kept);
    2 bad input (one paragraph on stderr, nothing written); 130 interrupted
    (finished networks are kept)."""
    handler = configure_logging(verbose - quiet)
    # the library never prints: once the command ends, its log display goes away
    click.get_current_context().call_on_close(
        lambda: logging.getLogger("lmopt").removeHandler(handler)
    )


main.add_command(check)
main.add_command(networks)
main.add_command(optimise)
main.add_command(compare)
main.add_command(ceiling)
main.add_command(example)
main.add_command(locate)
main.add_command(track)
main.add_command(report)
main.add_command(plot)
main.add_command(export)
main.add_command(nonlinear)


if __name__ == "__main__":  # pragma: no cover
    main()
