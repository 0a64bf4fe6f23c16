"""Helpers shared by the test modules (imported as ``support``; tests/ is on sys.path)."""

from __future__ import annotations

import os
from pathlib import Path

from click.testing import CliRunner, Result

from lmopt.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
"""The checkout: configs/, networks/ and lmopt/ below it."""


def cli_runner() -> CliRunner:
    """A runner that keeps stderr apart from stdout (click >= 8.2 always does)."""
    try:
        return CliRunner(mix_stderr=False)  # click < 8.2
    except TypeError:
        return CliRunner()


def invoke(*args: object) -> Result:
    """Run ``lmopt ARGS...`` in-process, stdout and stderr apart."""
    return cli_runner().invoke(main, [str(a) for a in args])


def restamp(path: str | os.PathLike[str]) -> None:
    """Write a file's checksum header again after an in-place edit, as if lmopt had written
    the edited file: for tests of what readers do with such contents, not of damage
    (tests/io/test_integrity.py)."""
    from lmopt.io.integrity import HDF5_SIGNATURE, HEADER_SIZE, file_header

    with open(path, "rb") as f:
        data = f.read()
    if data[:8] == HDF5_SIGNATURE:
        return  # no header: an older lmopt's file
    body = data[HEADER_SIZE:]
    with open(path, "wb") as f:
        f.write(file_header(body) + body)
