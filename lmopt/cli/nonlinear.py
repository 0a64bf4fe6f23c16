"""``lmopt nonlinear``: check the best designs of a results file with the nonlinear contact."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from lmopt.cli.options import EXIT_FAILED, handle_errors, json_option
from lmopt.formatting import json_safe


@click.command(
    epilog="Exit status: 0 success; 1 a nonlinear simulation left the rail (diverged); 2 bad "
    "input (one paragraph on stderr, nothing written); 130 interrupted (the results file is "
    "left as it was)."
)
@click.argument("results", type=click.Path(path_type=Path))
@click.option(
    "--config",
    "-c",
    "config_path",
    type=click.Path(path_type=Path),
    default=None,
    help="The configuration (default: the one named on the results' command line, if "
    "unchanged). Its 'nonlinear' section gives the contact.",
)
@click.option(
    "--top",
    "-k",
    type=click.IntRange(0, 100),
    default=None,
    help="How many of the best networks, besides the baseline and the recommended one "
    "[default: 3].",
)
@click.option("--network", "-n", default=None, help="Check only this network (and the baseline).")
@json_option
@click.option("--no-write", is_flag=True, help="Do not store /nonlinear in the results file.")
@handle_errors
def nonlinear(
    results: Path,
    config_path: Path | None,
    top: int | None,
    network: str | None,
    as_json: bool,
    no_write: bool,
) -> None:
    """Does the optimum survive the real contact? For the baseline, the best designs of
    RESULTS (written by `lmopt optimise`) and the one `lmopt compare` recommends: comfort
    linear against nonlinear on one seeded track at each operating speed, whether the
    ranking holds, the linear and the nonlinear critical speed (with the limit-cycle
    amplitude against speed), and the seed paper's 10 kN / 100 kN step test. Stored
    under /nonlinear of RESULTS, where compare and report read it (docs/nonlinear.md).
    """
    from lmopt.optimisation.nonlinear_run import format_nonlinear, run_nonlinear_check

    run = run_nonlinear_check(results, config_path, top=top, network=network, write=not no_write)
    if as_json:
        click.echo(json.dumps(json_safe(run.to_dict()), indent=2))
    else:
        click.echo(format_nonlinear(run), nl=False)
    if not run.ok:
        sys.exit(EXIT_FAILED)
