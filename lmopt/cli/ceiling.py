"""``lmopt ceiling``: the best cost any passive device of each order can reach."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from lmopt.cli.options import (
    EXIT_FAILED,
    EXIT_HELP,
    handle_errors,
    json_option,
    output_dir_option,
    quick_option,
)
from lmopt.errors import InputError
from lmopt.formatting import json_safe

MAX_DEGREE = 4
"""Highest order accepted by ``--degree`` (the search and the synthesis are tested to 3)."""


def parse_degrees(text: str) -> list[int]:
    """``"0,1,3"`` -> ``[0, 1, 3]``; InputError naming ``--degree`` otherwise."""
    try:
        out = sorted({int(t) for t in text.split(",") if t.strip()})
    except ValueError:
        out = []
    if not out or out[0] < 0 or out[-1] > MAX_DEGREE:
        raise InputError(
            f"expected comma-separated orders between 0 and {MAX_DEGREE} (e.g. 0,1,2,3), "
            f"got {text!r}",
            key="--degree",
        )
    return out


@click.command(epilog=EXIT_HELP)
@click.argument("config", type=click.Path(path_type=Path))
@click.option(
    "--degree",
    "-d",
    default="0,1,2,3",
    show_default=True,
    help="Orders d: the McMillan degree bound of the positive-real part beside k_y.",
)
@click.option(
    "--group",
    "-g",
    "groups",
    multiple=True,
    metavar="NAME",
    help="With device groups: the group whose ceiling is computed (repeatable; default "
    "every group), the other groups held at the recommended design's optimum.",
)
@output_dir_option
@quick_option
@json_option
@handle_errors
def ceiling(
    config: Path,
    degree: str,
    groups: tuple[str, ...],
    output_dir: Path,
    quick: bool,
    as_json: bool,
) -> None:
    """The best cost of any passive device of each order for CONFIG, its realisation as a
    spring/damper/inerter network, and how close each optimised network gets to it.

    Stored under /ceiling/d<k> of the results file written by `lmopt optimise`
    (created if absent), whose networks are compared. With device groups (`groups:`)
    the ceiling is one group's, on its devices, with every other group held at the
    optimised values of the design `lmopt compare` recommends; it needs the results
    file and is stored under /ceiling/<group>/d<k>. Exit status: 0 success; 1 some
    order found no feasible device or its optimum failed the KYP check; 2 bad input.
    """
    from lmopt.optimisation.ceiling_run import format_summary, run_config

    summary = run_config(config, output_dir, parse_degrees(degree), quick=quick, groups=groups)
    if as_json:
        click.echo(json.dumps(json_safe(summary), indent=2))
    else:
        click.echo(format_summary(summary), nl=False)
    if not all(c["feasible"] and c["passive"] for c in summary["ceilings"]):
        sys.exit(EXIT_FAILED)
