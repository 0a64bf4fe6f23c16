"""Dask worker plugins lmopt installs on a cluster it starts (imported only when Dask is used)."""

from __future__ import annotations

import signal
import threading
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["IgnoreInterrupt"]


class IgnoreInterrupt(WorkerPlugin):
    """Workers ignore Ctrl-C: it reaches the whole process group, and the client handles it.

    The client then closes the cluster it started; without this every worker
    process would print a KeyboardInterrupt traceback first.
    """

    name = "lmopt-ignore-interrupt"

    def setup(self, worker: Any) -> None:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
