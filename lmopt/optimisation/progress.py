"""Progress of a run as logging records, the same in the parent and in worker processes.

The library never prints. Everything it has to say goes to the ``lmopt``
logger: run events (a network queued, running, finished) at INFO on ``lmopt``,
and live search progress on ``lmopt.progress``. A progress record carries a
:class:`ProgressEvent` as its ``progress`` attribute, so a handler can draw a
live line per network (the CLI does on a terminal) or print plain lines.

Search stages report through :func:`stage_reporter`, which throttles at the
source (at most one record per network every :data:`SOURCE_INTERVAL_S`, plus
the first and last evaluation of every stage). Worker processes forward their
records to the parent through a queue (:func:`worker_logging`,
:func:`forward_worker_records`): the standard ``QueueHandler`` /
``QueueListener`` pattern, so the parent's handlers see one stream.
"""

from __future__ import annotations

import logging
import logging.handlers
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = [
    "SOURCE_INTERVAL_S",
    "ProgressEvent",
    "forward_worker_records",
    "stage_reporter",
    "worker_logging",
]

LOG = logging.getLogger("lmopt")
PROGRESS_LOG = logging.getLogger("lmopt.progress")

SOURCE_INTERVAL_S = 0.5
"""Minimum time between two progress records of one network from its search."""


@dataclass(frozen=True)
class ProgressEvent:
    """Where one network's search stands.

    Attributes
    ----------
    config: the configuration's name.
    network: the network's name.
    stage: e.g. ``"global GN_DIRECT_L"`` or ``"local LN_BOBYQA"``.
    n_evaluations: evaluations done in this stage.
    budget: the stage's evaluation budget.
    best_cost: the best cost seen in this stage so far (the cost's unit; a
        penalty above 1e11 means no feasible design yet).
    elapsed_s: wall time since the network started, s.
    final: the stage's last record.
    """

    config: str
    network: str
    stage: str
    n_evaluations: int
    budget: int
    best_cost: float
    elapsed_s: float
    final: bool = False

    def text(self) -> str:
        """``L4 global GN_DIRECT_L 340/600 best 0.1133 12.3 s``."""
        best = "none feasible" if not self.best_cost < 1e11 else f"{self.best_cost:.6g}"
        return (
            f"{self.config} {self.network}: {self.stage} {self.n_evaluations}/{self.budget} "
            f"evaluations, best {best}, {self.elapsed_s:.1f} s"
        )


def stage_reporter(
    config: str, network: str, stage: str, budget: int, started: float
) -> Callable[[int, float, bool], None]:
    """A callback ``report(n_evaluations, best_cost, final)`` for one search stage.

    ``started`` is the network's start (``time.perf_counter()``). Records go to
    ``lmopt.progress`` at INFO, throttled to one every :data:`SOURCE_INTERVAL_S`
    apart from the first and the final one.
    """
    last = [-1.0]

    def report(n: int, best: float, final: bool = False) -> None:
        if not PROGRESS_LOG.isEnabledFor(logging.INFO):
            return
        now = time.perf_counter()
        if not final and n > 1 and now - last[0] < SOURCE_INTERVAL_S:
            return
        last[0] = now
        ev = ProgressEvent(config, network, stage, n, budget, best, now - started, final)
        PROGRESS_LOG.info("%s", ev.text(), extra={"progress": ev})

    return report


def worker_logging(queue: Any, level: int) -> None:
    """Initialise logging in a worker process: every ``lmopt`` record goes to ``queue``."""
    root = logging.getLogger("lmopt")
    root.handlers[:] = [logging.handlers.QueueHandler(queue)]
    root.setLevel(level)
    root.propagate = False


def forward_worker_records(queue: Any) -> logging.handlers.QueueListener:
    """Start a listener that hands worker records to the parent's ``lmopt`` handlers.

    Call ``.stop()`` on the result when the workers are done.
    """

    class _ToLogger:
        def handle(self, record: logging.LogRecord) -> None:
            logger = logging.getLogger(record.name)
            if logger.isEnabledFor(record.levelno):
                logger.handle(record)

    listener = logging.handlers.QueueListener(queue, _ToLogger())  # type: ignore[arg-type]
    listener.start()
    return listener
