"""Dask worker plugins lmopt installs on a cluster it starts (imported only when Dask is used)."""

from __future__ import annotations

import logging
import signal
import threading
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = [
    "TOPIC",
    "ForwardRecords",
    "IgnoreInterrupt",
    "forward_records",
    "handle_message",
    "record_message",
    "stop_forwarding",
]


class IgnoreInterrupt(WorkerPlugin):
    """Workers ignore Ctrl-C: it reaches the whole process group, and the client handles it.

    The client then closes the cluster it started; without this every worker
    process would print a KeyboardInterrupt traceback first.
    """

    name = "lmopt-ignore-interrupt"

    def setup(self, worker: Any) -> None:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


TOPIC = "lmopt-log-records"
"""The Dask event topic the workers' ``lmopt`` records travel on."""

_PROGRESS_TYPES = {
    "config": str,
    "network": str,
    "stage": str,
    "n_evaluations": int,
    "budget": int,
    "best_cost": float,
    "elapsed_s": float,
    "final": bool,
}


def record_message(record: logging.LogRecord) -> dict[str, Any]:
    """A log record as plain data Dask can send (msgpack): the formatted message, the
    level, the time, and a progress record's :class:`ProgressEvent` fields."""
    out: dict[str, Any] = {
        "name": str(record.name),
        "levelno": int(record.levelno),
        "levelname": str(record.levelname),
        "msg": str(record.getMessage()),
        "created": float(record.created),
    }
    ev = getattr(record, "progress", None)
    if ev is not None:
        out["progress"] = {k: t(getattr(ev, k)) for k, t in _PROGRESS_TYPES.items()}
    return out


def handle_message(message: dict[str, Any], worker: str = "") -> None:
    """Hand a forwarded record to this process's logger of the same name."""
    from lmopt.optimisation.progress import ProgressEvent

    attrs = {k: v for k, v in message.items() if k not in ("progress", "worker")}
    record = logging.makeLogRecord({**attrs, "args": None, "worker": worker})
    if "progress" in message:
        record.progress = ProgressEvent(**message["progress"])
    logger = logging.getLogger(record.name)
    if logger.isEnabledFor(record.levelno):
        logger.handle(record)


class _ForwardingHandler(logging.Handler):
    def __init__(self, worker: Any) -> None:
        super().__init__()
        self.worker = worker

    def emit(self, record: logging.LogRecord) -> None:
        try:  # a record that cannot be sent must not fail the task that logged it
            message = record_message(record)
            message["worker"] = str(getattr(self.worker, "address", ""))
            self.worker.log_event(TOPIC, message)
        except Exception:
            self.handleError(record)


class ForwardRecords(WorkerPlugin):
    """Workers send their ``lmopt`` records (progress lines, warnings) to the client.

    The workers' ``lmopt`` logger is set to the client's level and stops propagating
    (so nothing is printed twice on the worker's own stderr); its records go, as plain
    data (:func:`record_message`), to the Dask event topic :data:`TOPIC`, which the
    client hands to its own logger (:func:`forward_records`). Dask's own
    ``Client.forward_logging`` sends a record's whole ``__dict__`` and fails the task
    when an attribute (a progress record's :class:`ProgressEvent`) is not msgpack data.
    """

    name = "lmopt-forward-records"

    def __init__(self, level: int) -> None:
        self.level = level
        self.handler: logging.Handler | None = None
        self._before: tuple[int, bool] | None = None

    def setup(self, worker: Any) -> None:
        logger = logging.getLogger("lmopt")
        self._before = (logger.level, logger.propagate)
        self.handler = _ForwardingHandler(worker)
        logger.addHandler(self.handler)
        logger.setLevel(self.level)
        logger.propagate = False

    def teardown(self, worker: Any) -> None:
        logger = logging.getLogger("lmopt")
        if self.handler is not None:
            logger.removeHandler(self.handler)
        if self._before is not None:
            logger.setLevel(self._before[0])
            logger.propagate = self._before[1]


def forward_records(client: Any, level: int) -> None:
    """Start forwarding the workers' ``lmopt`` records at ``level`` to this process."""

    def on_event(event: Any) -> None:
        _time, message = event
        handle_message(dict(message), str(message.get("worker", "")))

    client.subscribe_topic(TOPIC, on_event)
    client.register_plugin(ForwardRecords(level))


def stop_forwarding(client: Any) -> None:
    """Undo :func:`forward_records` (a cluster lmopt did not start is left as it was)."""
    client.unsubscribe_topic(TOPIC)
    client.unregister_worker_plugin(ForwardRecords.name)
