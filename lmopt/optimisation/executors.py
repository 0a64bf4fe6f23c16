"""Where the searches of a run execute: in this process, in local worker processes, or on Dask.

A run is a set of independent :class:`Task` objects (one network, with its
Pareto sweep, of one prepared setup) and a :data:`TaskFunction` that runs one of
them on the setup (the run passes :func:`lmopt.optimisation.network_run.network_task`;
this module knows nothing of searches). They go to a :class:`Backend`:

* :class:`InlineBackend`: in this process, one after the other (``jobs = 1``);
* :class:`ProcessBackend`: a pool of local spawn processes (``--jobs N``); the
  prepared setup is sent to each worker once, when it starts;
* :class:`ExecutorBackend`: any :class:`concurrent.futures.Executor` the caller
  gives (``executor=``), among them a Dask client's ``client.get_executor()``,
  for which the setup is scattered to every worker once (``broadcast=True``).

Workers never read the model from a path: the parent's prepared
:class:`~lmopt.model.setup.Setup` (arrays, networks, cost-term and stability
precomputes) is what they run on, so they need not share the parent's file
system and every executor computes on the same bits. Only the parent writes
results.

:func:`run_tasks` submits tasks in order with a bounded window, never before
the tasks named in ``Task.needs`` have finished (a dependency order, e.g. warm
starts of larger networks from smaller ones), and hands each outcome back.

Local worker processes exit when their parent dies, however it dies
(``PR_SET_PDEATHSIG`` on Linux and a watchdog thread comparing
``os.getppid()``, everywhere). Dask worker processes of a ``LocalCluster``
started here exit with it (Dask's nanny pipe), and :func:`dask_executor`
closes the cluster it started on every exit path.
"""

from __future__ import annotations

import contextlib
import logging
import os
import pickle
import signal
import sys
import threading
import time
import traceback
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from lmopt.errors import InputError
from lmopt.model.setup import Setup

__all__ = [
    "DASK_EXTRA",
    "Backend",
    "ExecutorBackend",
    "InlineBackend",
    "ProcessBackend",
    "Task",
    "TaskFailure",
    "TaskFunction",
    "dask_executor",
    "exit_with_parent",
    "make_backend",
    "run_task",
    "run_tasks",
]

LOG = logging.getLogger("lmopt")

DASK_EXTRA = "pip install 'lmopt[dask]'"
"""How to install the optional Dask support."""

TaskFunction = Callable[[Setup, "Task"], Any]
"""What runs one task on a setup and returns its outcome; a module-level function,
so that worker processes and Dask receive it by name."""

WATCHDOG_INTERVAL_S = 0.5
"""How often a local worker checks that its parent is alive, s."""


@dataclass(frozen=True)
class Task:
    """One independent search of a run.

    Attributes
    ----------
    network: the network's name in the setup.
    quick: small budgets.
    pareto: points of a Pareto sweep (0: none); with ``weight < 0`` the network's
        search adds the whole sweep, with ``weight >= 0`` the task is that one weight.
    needs: keys of tasks that must be finished before this task is submitted.
    warm: start points passed to the search (e.g. warm starts from the optima of
        ``needs``), filled in just before submission by ``run_tasks(before_submit=...)``.
    weight: the index of the one Pareto weight this task searches (-1: the network's
        own search).
    """

    network: str
    quick: bool = False
    pareto: int = 0
    needs: tuple[str, ...] = ()
    warm: tuple[Any, ...] = ()
    weight: int = -1

    @property
    def key(self) -> str:
        """The task's name in a run: the network's, or ``"<network> pareto <k>"``."""
        return self.network if self.weight < 0 else f"{self.network} pareto {self.weight}"


@dataclass(frozen=True)
class TaskFailure:
    """A task that raised: the network, the reason (one line) and the traceback text."""

    network: str
    reason: str
    details: str = ""


# ----------------------------------------------------------------------------- in the worker

_SETUPS: dict[str, Setup] = {}


def _setup_of(payload: Setup | tuple[str, bytes] | str) -> Setup:
    """The setup a task runs on: the object itself, pickled bytes (cached), or a cache key."""
    if isinstance(payload, Setup):
        return payload
    if isinstance(payload, str):
        return _SETUPS[payload]
    key, blob = payload
    if key not in _SETUPS:
        _SETUPS.clear()
        _SETUPS[key] = pickle.loads(blob)
    return _SETUPS[key]


def run_task(function: TaskFunction, payload: Setup | tuple[str, bytes] | str, task: Task) -> Any:
    """Run one task where it lands; a raised error comes back as a :class:`TaskFailure`.

    Returns what ``function(setup, task)`` returns or a :class:`TaskFailure`.
    KeyboardInterrupt is not caught.
    """
    setup = _setup_of(payload)
    try:
        return function(setup, task)
    except Exception as exc:
        reason = " ".join(f"{type(exc).__name__}: {exc}".split())[:500]
        return TaskFailure(task.network, reason, traceback.format_exc())


def exit_with_parent(parent_pid: int) -> None:
    """Make this process exit when ``parent_pid`` (its parent) dies, even by SIGKILL.

    On Linux the kernel sends SIGKILL at the parent's death (``prctl(PR_SET_PDEATHSIG)``);
    on every system a daemon thread checks ``os.getppid()`` every
    :data:`WATCHDOG_INTERVAL_S` and ends the process when the parent has changed.
    """
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    if os.getppid() != parent_pid:  # died before the prctl
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(WATCHDOG_INTERVAL_S)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="lmopt-parent-watch", daemon=True).start()


def _init_local_worker(
    parent_pid: int, records: Any, level: int, key: str, blob: bytes | None
) -> None:
    """Local worker start: die with the parent, ignore Ctrl-C, log through the parent, load."""
    from lmopt.optimisation.progress import worker_logging

    exit_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles it and ends us
    worker_logging(records, level)
    if blob is not None:
        _SETUPS.clear()
        _SETUPS[key] = pickle.loads(blob)


# ----------------------------------------------------------------------------- backends


class Backend:
    """Where tasks run. ``submit`` returns a future of ``run_task``'s outcome."""

    workers: int = 1
    description: str = "this process"

    def submit(self, task: Task) -> Future:
        raise NotImplementedError

    def recover(self, exc: BaseException) -> bool:
        """After a lost worker: can tasks be submitted again (True) or is that final?"""
        return False

    def close(self, *, cancel: bool = False) -> None:
        """Release workers; with ``cancel`` stop running tasks at once."""


class InlineBackend(Backend):
    """Tasks run in this process, when submitted (no parallelism)."""

    def __init__(self, setup: Setup, function: TaskFunction) -> None:
        self.setup, self.function = setup, function

    def submit(self, task: Task) -> Future:
        fut: Future = Future()
        LOG.info(f"{self.setup.config.name} {task.key}: running")
        fut.set_result(run_task(self.function, self.setup, task))
        return fut


class ProcessBackend(Backend):
    """A pool of ``jobs`` local spawn processes, each sent the pickled setup once."""

    def __init__(self, setup: Setup, function: TaskFunction, jobs: int) -> None:
        import multiprocessing as mp

        from lmopt.optimisation.progress import forward_worker_records

        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")
        self.function = function
        self.workers = jobs
        self.description = f"{jobs} local processes"
        self._ctx = mp.get_context("spawn")
        self._key = setup.config.sha256
        self._blob = pickle.dumps(setup, protocol=pickle.HIGHEST_PROTOCOL)
        self._records = self._ctx.Queue()
        self._listener = forward_worker_records(self._records)
        self._restarts = 0
        self._pool = self._new_pool()
        # start every worker now: a worker spawned later (when networks wait for the ones
        # they contain) could be hit by a Ctrl-C during its imports, before it ignores SIGINT
        for _ in range(self.workers):
            self._pool.submit(os.getpid)

    def _new_pool(self) -> Any:
        from concurrent.futures import ProcessPoolExecutor

        return ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=self._ctx,
            initializer=_init_local_worker,
            initargs=(
                os.getpid(),
                self._records,
                logging.getLogger("lmopt").getEffectiveLevel(),
                self._key,
                self._blob,
            ),
        )

    def submit(self, task: Task) -> Future:
        return self._pool.submit(run_task, self.function, self._key, task)

    def recover(self, exc: BaseException) -> bool:
        if not isinstance(exc, BrokenProcessPool) or self._restarts >= 3:
            return False
        self._restarts += 1
        LOG.warning("a worker process died; starting a new pool and running its tasks again")
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = self._new_pool()
        return True

    def close(self, *, cancel: bool = False) -> None:
        try:
            if cancel:
                for proc in list((getattr(self._pool, "_processes", None) or {}).values()):
                    with contextlib.suppress(Exception):
                        proc.terminate()  # the results of running networks are not wanted
                self._pool.shutdown(wait=False, cancel_futures=True)
            else:
                self._pool.shutdown(wait=True)
        finally:
            self._listener.stop()


class ExecutorBackend(Backend):
    """Any :class:`concurrent.futures.Executor`; a Dask client's gets the setup scattered once."""

    def __init__(self, setup: Setup, function: TaskFunction, executor: Executor) -> None:
        self.executor, self.function = executor, function
        self._payload: Any = setup
        client = _dask_client_of(executor)
        if client is not None:
            workers = client.scheduler_info().get("workers", {})
            self.workers = max(1, sum(int(w.get("nthreads", 1)) for w in workers.values()))
            self.description = f"Dask scheduler {client.scheduler.address}, {self.workers} threads"
            # sent to every worker once; tasks refer to it by its future
            self._payload = client.scatter(setup, broadcast=True, hash=False)
            self._forward_logging(client)
        self._setup, self._client, self._restarts = setup, client, 0
        if client is None:
            self.workers = int(getattr(executor, "_max_workers", 0) or os.cpu_count() or 1)
            self.description = type(executor).__name__

    @staticmethod
    def _forward_logging(client: Any) -> None:
        """The workers' ``lmopt`` records (progress lines, warnings) to this process's
        ``lmopt`` logger, at its level (:mod:`lmopt.optimisation.dask_plugins`)."""
        from lmopt.optimisation.dask_plugins import forward_records

        try:
            forward_records(client, LOG.getEffectiveLevel())
        except Exception as exc:  # the run goes on without the lines
            LOG.warning(f"the Dask workers' progress lines are not forwarded ({exc})")

    def submit(self, task: Task) -> Future:
        return self.executor.submit(run_task, self.function, self._payload, task)

    def recover(self, exc: BaseException) -> bool:
        """A worker that held the scattered setup died with it: scatter it again.

        Dask reschedules a task whose worker died, but a setup lost with every worker
        that held it (a worker that joined after the scatter has none) cancels the
        tasks that need it. The setup is scattered anew, at most three times.
        """
        cancelled = "CancelledError" in type(exc).__name__  # concurrent, asyncio or Dask's
        if self._client is None or self._restarts >= 3 or not cancelled:
            return False
        self._restarts += 1
        LOG.warning("the Dask workers lost the scattered setup; scattering it again")
        self._payload = self._client.scatter(self._setup, broadcast=True, hash=False)
        return True

    def close(self, *, cancel: bool = False) -> None:
        if cancel:
            with contextlib.suppress(Exception):
                self.executor.shutdown(wait=False, cancel_futures=True)  # type: ignore[call-arg]
        self._payload = None  # releases the scattered setup
        if self._client is not None:  # leave a cluster lmopt did not start as it was
            from lmopt.optimisation.dask_plugins import stop_forwarding

            with contextlib.suppress(Exception):
                stop_forwarding(self._client)


def _dask_client_of(executor: Executor) -> Any:
    try:
        from distributed.cfexecutor import ClientExecutor
    except ImportError:
        return None
    return executor._client if isinstance(executor, ClientExecutor) else None


def make_backend(
    setup: Setup, function: TaskFunction, *, jobs: int = 1, executor: Executor | None = None
) -> Backend:
    """The backend that runs ``function`` on ``setup``'s tasks: ``executor``, else local
    processes (``jobs > 1``), else inline."""
    if executor is not None:
        return ExecutorBackend(setup, function, executor)
    if jobs > 1:
        return ProcessBackend(setup, function, jobs)
    return InlineBackend(setup, function)


# ----------------------------------------------------------------------------- the loop


def run_tasks(
    backend: Backend,
    tasks: Sequence[Task],
    on_done: Callable[[Task, Any], None],
    *,
    done: Sequence[str] = (),
    window: int | None = None,
    before_submit: Callable[[Task], Task] | None = None,
) -> None:
    """Run ``tasks`` on ``backend``; ``on_done(task, outcome)`` in this thread as each ends.

    ``outcome`` is the task's result or a :class:`TaskFailure` (a task that raised,
    or whose worker was lost for good). At most ``window`` tasks (default: twice
    the workers) are submitted ahead; a task waits for its ``needs`` (among
    ``done``, the names already complete, or tasks of this call);
    ``before_submit(task)`` may return it completed (e.g. ``warm`` from the
    results of its ``needs``) at that moment. On any exception
    (Ctrl-C) the backend's running tasks are cancelled and it is re-raised.
    """
    window = window or (1 if isinstance(backend, InlineBackend) else max(2, 2 * backend.workers))
    finished = set(done)
    queue = list(tasks)
    pending: dict[Future, Task] = {}
    names = {t.key for t in tasks} | finished
    order = {t.key: i for i, t in enumerate(tasks)}
    for t in tasks:
        missing = [n for n in t.needs if n not in names]
        if missing:
            raise ValueError(f"task {t.key} needs {missing}, which no task provides")

    def fill() -> None:
        i = 0
        while i < len(queue) and len(pending) < window:
            t = queue[i]
            if all(n in finished for n in t.needs):
                queue.pop(i)
                if before_submit is not None:
                    t = before_submit(t)
                pending[backend.submit(t)] = t
            else:
                i += 1

    fill()
    while pending or queue:
        if not pending:
            raise ValueError(f"tasks {[t.key for t in queue]} wait on each other")
        ready, _ = wait(pending, return_when=FIRST_COMPLETED)
        lost: list[Task] = []
        for fut in ready:
            task = pending.pop(fut)
            try:
                outcome = fut.result()
            except (KeyboardInterrupt, SystemExit):
                raise
            except Exception as exc:
                if lost or backend.recover(exc):  # one recovery for all tasks lost together
                    lost.append(task)
                    continue
                outcome = TaskFailure(task.network, _lost_reason(exc), traceback.format_exc())
            finished.add(task.key)
            on_done(task, outcome)
        if lost:  # the pool was replaced: every task still pending went with it
            lost.extend(pending.values())
            pending.clear()
            queue[:0] = sorted(lost, key=lambda t: order[t.key])
        fill()


def _lost_reason(exc: BaseException) -> str:
    name = type(exc).__name__
    if name == "KilledWorker":
        return f"the Dask workers running it died repeatedly ({exc})"
    if isinstance(exc, BrokenProcessPool):
        return "its worker process died (killed, or out of memory) several times"
    return " ".join(f"{name}: {exc}".split())[:500]


# ----------------------------------------------------------------------------- Dask


@contextlib.contextmanager
def _interrupts_ignored() -> Iterator[None]:
    """SIGINT ignored meanwhile (inherited by processes started now), in the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


@contextlib.contextmanager
def dask_executor(
    *, local_workers: int | None = None, scheduler: str | None = None
) -> Iterator[Executor]:
    """A Dask client's executor: a new ``LocalCluster`` of processes, or a running scheduler.

    Parameters
    ----------
    local_workers:
        Start a ``LocalCluster`` of this many single-threaded worker processes on
        the loopback interface; it is shut down when the block ends, whatever ends it.
    scheduler:
        The address of a running scheduler, e.g. ``tcp://host:8786``.

    Raises
    ------
    InputError
        Dask is not installed (names the extra), or the scheduler cannot be reached.
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise InputError(
            "needs Dask, which is not installed; install the optional extra with "
            f"`{DASK_EXTRA}` (dask[distributed] and dask-jobqueue)",
            key="--scheduler" if scheduler else "--dask-local",
        ) from None
    cluster = None
    if local_workers is not None:
        with _interrupts_ignored():  # the worker processes start with Ctrl-C ignored
            cluster = LocalCluster(
                n_workers=local_workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=logging.ERROR,
                name=f"lmopt-{uuid.uuid4().hex[:8]}",
            )
        client = Client(cluster)
        from lmopt.optimisation.dask_plugins import IgnoreInterrupt

        client.register_plugin(IgnoreInterrupt())  # and so do workers the nannies restart
    else:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise InputError(
                f"cannot reach the Dask scheduler at {scheduler} ({exc}); expected the address "
                "a running `dask scheduler` prints, e.g. tcp://host:8786",
                key="--scheduler",
            ) from None
    try:
        yield client.get_executor()
    finally:
        with contextlib.suppress(Exception):
            client.close(timeout=10)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close(timeout=10)
