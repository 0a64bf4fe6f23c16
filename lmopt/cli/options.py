"""Shared pieces of the commands: exit codes and the error guard."""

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


def report_damage(loaded) -> None:
    """After a ``--salvage`` read: name each damaged network left out (stderr) and exit 1."""
    lines = [line for r in loaded for line in r.damage]
    for line in lines:
        click.echo(f"lmopt: damaged, left out: {line}", err=True)
    if lines:
        sys.exit(EXIT_FAILED)


def check_output_folder(output) -> None:
    """Raise InputError when the folder of an output file does not exist."""
    from pathlib import Path

    folder = Path(output).resolve().parent
    if not folder.is_dir():
        raise InputError(f"cannot write: no folder {folder}", file=str(output))


def output_dir_option(help_text: str) -> Callable[[Callable], Callable]:
    """``-o/--output-dir`` (default ``results``), shared by the commands that write results."""
    return click.option(
        "--output-dir",
        "-o",
        type=click.Path(path_type=Path),
        default=Path("results"),
        show_default=True,
        help=help_text,
    )
