"""Shared pieces of the commands: exit codes, the error guard and the options several take.

Each shared option is defined here once, with one help text; a command adds what is
particular to it (which file, which format) to its own help."""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from pathlib import Path

import click

from lmopt.errors import InputError

EXIT_FAILED = 1


EXIT_INPUT = 2


EXIT_INTERRUPTED = 130

EXIT_HELP = (
    "Exit status: 0 success; 1 some network failed or found no stable design, or writing "
    "failed midway (the finished networks are kept); 2 bad input (one paragraph on stderr, "
    "nothing written); 130 interrupted (finished networks are kept)."
)
"""The exit codes, shown at the end of every command's --help."""


def handle_errors(fn):
    """Turn InputError into a one-paragraph message and exit 2; Ctrl-C into exit 130."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except InputError as exc:
            click.echo(f"lmopt: error: {exc.paragraph()}", err=True)
            sys.exit(EXIT_INPUT)
        except Exception as exc:
            # NLopt's Python wrapper calls the objective again after a Ctrl-C inside it,
            # so the KeyboardInterrupt can surface wrapped in SystemError (as its cause)
            chain: list[BaseException] = []
            cause: BaseException | None = exc
            while cause is not None and cause not in chain:
                chain.append(cause)
                cause = cause.__cause__ or cause.__context__
            if not any(isinstance(c, KeyboardInterrupt) for c in chain):
                raise
            click.echo(
                "lmopt: interrupted; finished networks are kept in the results file", err=True
            )
            sys.exit(EXIT_INTERRUPTED)
        except KeyboardInterrupt:
            click.echo(
                "lmopt: interrupted; finished networks are kept in the results file", err=True
            )
            sys.exit(EXIT_INTERRUPTED)

    return wrapper


json_option = click.option(
    "--json", "as_json", is_flag=True, help="Print machine-readable JSON on stdout instead of text."
)
"""``--json``."""

salvage_option = click.option(
    "--salvage",
    is_flag=True,
    help="Read what is intact of a damaged results file: the damaged networks are named on "
    "stderr and left out, and the exit status is 1 (without it: refused, exit 2).",
)
"""``--salvage``, for the commands that read results files."""


def report_damage(loaded) -> None:
    """After a ``--salvage`` read: name each damaged network left out (stderr) and exit 1."""
    lines = [line for r in loaded for line in r.damage]
    for line in lines:
        click.echo(f"lmopt: damaged, left out: {line}", err=True)
    if lines:
        sys.exit(EXIT_FAILED)


quick_option = click.option("--quick", is_flag=True, help="Small budgets, for smoke runs.")
"""``--quick``."""

overwrite_option = click.option(
    "--overwrite", is_flag=True, help="Replace what already exists at the output."
)
"""``--overwrite``."""

output_dir_option = click.option(
    "--output-dir",
    "-o",
    type=click.Path(path_type=Path),
    default=Path("results"),
    show_default=True,
    help="Folder of the results files (<config name>.h5); created if missing.",
)
"""``-o/--output-dir`` (default ``results``), for the commands that write results files."""


def output_option(
    *, default: Path | None = None, required: bool = False
) -> Callable[[Callable], Callable]:
    """``-o/--output``: the file a command writes (the command's help says which kind)."""
    return click.option(
        "-o",
        "--output",
        type=click.Path(path_type=Path),
        default=default,
        required=required,
        show_default=default is not None,
        help="The file to write.",
    )
