"""How the command line shows the library's log: ``-v``/``-q`` levels, live lines or plain lines.

On a terminal every running network has a live line (stage, evaluations done
out of the budget, best cost so far, elapsed time) redrawn in place below the
ordinary messages. Elsewhere (CI, a pipe, a file) records are plain lines
stamped with UTC time, and a network's progress lines come at most one every
:data:`PLAIN_INTERVAL_S`.
"""

from __future__ import annotations

import logging
import sys
import time

import click

from lmopt.optimisation.progress import ProgressEvent

__all__ = ["PLAIN_INTERVAL_S", "configure_logging"]

PLAIN_INTERVAL_S = 5.0
"""Minimum time between two plain progress lines of one network."""


class _PlainHandler(logging.Handler):
    """``2026-12-15T01:02:03 lmopt: message`` lines on stderr; progress throttled."""

    def __init__(self) -> None:
        super().__init__()
        self._last: dict[str, float] = {}

    def emit(self, record: logging.LogRecord) -> None:
        ev: ProgressEvent | None = getattr(record, "progress", None)
        if ev is not None:
            key = f"{ev.config}/{ev.network}"
            now = time.monotonic()
            if now - self._last.get(key, -1e9) < PLAIN_INTERVAL_S:
                return
            self._last[key] = now
        stamp = time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(record.created))
        level = "" if record.levelno == logging.INFO else f"{record.levelname.lower()}: "
        click.echo(f"{stamp} lmopt: {level}{record.getMessage()}", err=True)


class _LiveHandler(logging.Handler):
    """Ordinary messages scroll; one live line per running network stays at the bottom."""

    def __init__(self) -> None:
        super().__init__()
        self._lines: dict[str, str] = {}
        self._drawn = 0

    def _erase(self) -> None:
        if self._drawn:
            click.echo(f"\x1b[{self._drawn}F\x1b[J", err=True, nl=False)
            self._drawn = 0

    def _draw(self) -> None:
        for line in self._lines.values():
            click.echo(click.style(f"  {line}", dim=True), err=True)
        self._drawn = len(self._lines)

    def emit(self, record: logging.LogRecord) -> None:
        ev: ProgressEvent | None = getattr(record, "progress", None)
        self._erase()
        if ev is not None:
            key = f"{ev.config}/{ev.network}"
            self._lines[key] = ev.text()
        else:
            msg = record.getMessage()
            level = "" if record.levelno == logging.INFO else f"{record.levelname.lower()}: "
            click.echo(f"  {level}{msg}", err=True)
            # a finished network ends its live line
            self._lines.pop(getattr(record, "finished", ""), None)
        self._draw()


def configure_logging(verbosity: int, *, tty: bool | None = None) -> logging.Handler:
    """Route the ``lmopt`` logger to stderr for one command.

    ``verbosity``: -1 and below warnings only (``-q``), 0 information and
    progress, 1 and above debug (``-v``). ``tty`` defaults to whether stderr is a
    terminal. Calling it again replaces the handler (one per process). Returns
    the handler, for the caller to remove when the command ends.
    """
    logger = logging.getLogger("lmopt")
    for h in list(logger.handlers):
        if getattr(h, "_lmopt_cli", False):
            logger.removeHandler(h)
    tty = sys.stderr.isatty() if tty is None else tty
    handler: logging.Handler = _LiveHandler() if tty else _PlainHandler()
    handler._lmopt_cli = True  # type: ignore[attr-defined]
    logger.addHandler(handler)
    if verbosity <= -1:
        logger.setLevel(logging.WARNING)
    elif verbosity == 0:
        logger.setLevel(logging.INFO)
    else:
        logger.setLevel(logging.DEBUG)
    return handler
