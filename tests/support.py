"""Helpers shared by the test modules (imported as ``support``; tests/ is on sys.path)."""

from __future__ import annotations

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
