"""The executor seam (lmopt.optimisation.executors): the task loop, failures, parent death."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import textwrap
import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import pytest

import lmopt
from lmopt.optimisation import network_run
from lmopt.optimisation import run as run_mod
from lmopt.optimisation.executors import Backend, Task, TaskFailure, run_task, run_tasks

ROOT = Path(__file__).resolve().parents[2]


class RecordingBackend(Backend):
    """Runs nothing: records what was submitted when, completes futures on demand."""

    workers = 2

    def __init__(self) -> None:
        self.submitted: list[str] = []
        self.open: dict[str, Future] = {}

    def submit(self, task: Task) -> Future:
        fut: Future = Future()
        self.submitted.append(task.network)
        self.open[task.network] = fut
        if not task.network.startswith("slow"):
            fut.set_result(task.network.upper())
        return fut


def test_tasks_wait_for_their_needs_and_the_window():
    backend = RecordingBackend()
    seen: list[tuple[str, object]] = []

    def on_done(task: Task, outcome: object) -> None:
        seen.append((task.network, outcome))
        # the slow task finishes once three others have
        if len(seen) == 3:
            backend.open["slow"].set_result("SLOW")

    tasks = [
        Task("slow"),
        Task("a"),
        Task("big", needs=("slow", "a")),
        Task("b"),
        Task("c"),
        Task("d"),
    ]
    run_tasks(backend, tasks, on_done, window=3)
    order = backend.submitted
    assert sorted(order) == sorted(t.network for t in tasks)
    assert order.index("big") > order.index("slow")
    # "big" is submitted only after "slow" has finished, not merely been submitted
    done_names = [n for n, _ in seen]
    assert done_names.index("slow") < done_names.index("big")
    assert dict(seen)["big"] == "BIG"


def test_before_submit_completes_a_task_from_the_results_of_its_needs():
    backend = RecordingBackend()
    results: dict[str, object] = {}
    submitted: list[Task] = []

    def complete(task: Task) -> Task:
        out = Task(task.network, needs=task.needs, warm=tuple(results[n] for n in task.needs))
        submitted.append(out)
        return out

    tasks = [Task("big", needs=("a", "b")), Task("a"), Task("b")]
    run_tasks(
        backend,
        tasks,
        lambda t, o: results.__setitem__(t.network, o),
        before_submit=complete,
    )
    by = {t.network: t for t in submitted}
    assert by["big"].warm == ("A", "B") and by["a"].warm == ()
    assert backend.submitted.index("big") == 2


def test_tasks_with_missing_or_circular_needs_are_refused():
    with pytest.raises(ValueError, match="no task provides"):
        run_tasks(RecordingBackend(), [Task("a", needs=("zz",))], lambda t, o: None)
    with pytest.raises(ValueError, match="wait on each other"):
        run_tasks(
            RecordingBackend(),
            [Task("a", needs=("b",)), Task("b", needs=("a",))],
            lambda t, o: None,
        )
    # needs met by networks complete before (a resumed run)
    seen = []
    run_tasks(
        RecordingBackend(), [Task("a", needs=("old",))], lambda t, o: seen.append(o), done=["old"]
    )
    assert seen == ["A"]


def test_a_task_that_raises_is_recorded_failed_and_the_others_go_on(tmp_path, monkeypatch):
    real = network_run.optimise_network

    def flaky(setup, net, **kw):
        if net.name == "L2":
            raise ZeroDivisionError("simulated bug in L2")
        return real(setup, net, **kw)

    monkeypatch.setattr(network_run, "optimise_network", flaky)
    cfg = lmopt.load_config(ROOT / "configs" / "two_mass.yaml")
    with ThreadPoolExecutor(2) as pool:  # any concurrent.futures executor
        res = lmopt.optimise(cfg, tmp_path, quick=True, executor=pool)
    assert not res.ok
    by = {n["network"]: n for n in res.networks}
    assert by["L2"]["status"] == "failed"
    assert "ZeroDivisionError: simulated bug in L2" in by["L2"]["message"]
    assert all(by[n]["status"] in ("converged", "budget") for n in by if n != "L2")
    stored = res.read().networks
    assert set(stored) == {f"L{i}" for i in range(1, 7)}
    assert stored["L2"].status == "failed" and stored["L2"].n_evaluations == 0
    assert [r["network"] for r in res.ranking() if r["rank"] is not None].count("L2") == 0


def test_run_task_turns_an_exception_into_a_failure():
    cfg = lmopt.load_config(ROOT / "configs" / "two_mass.yaml")
    setup = run_mod.validate([cfg])[0]
    out = run_task(run_mod.network_task, setup, Task("no-such-network"))
    assert isinstance(out, TaskFailure) and out.network == "no-such-network"
    assert "StopIteration" in out.reason


CHILD = textwrap.dedent(
    """
    import ctypes, os, sys, time
    from lmopt.optimisation.executors import exit_with_parent
    exit_with_parent(int(sys.argv[1]))
    if sys.argv[2] == "watchdog-only":  # undo the kernel's parent-death signal
        ctypes.CDLL(None).prctl(1, 0, 0, 0, 0)
    print(os.getpid(), flush=True)
    time.sleep(60)
    """
)

PARENT = textwrap.dedent(
    """
    import os, subprocess, sys, time
    child = subprocess.Popen([sys.executable, "-c", sys.argv[2], str(os.getpid()), sys.argv[1]],
                             stdout=subprocess.PIPE, text=True)
    print(child.stdout.readline().strip(), flush=True)
    time.sleep(60)
    """
)


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("mode", ["prctl", "watchdog-only"])
def test_a_worker_exits_when_its_parent_is_killed(mode):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    parent = subprocess.Popen(
        [sys.executable, "-c", PARENT, mode, CHILD], stdout=subprocess.PIPE, text=True, env=env
    )
    try:
        child = int(parent.stdout.readline())
        assert _alive(child)
        parent.send_signal(signal.SIGKILL)
        parent.wait()
        t0 = time.monotonic()
        while _alive(child) and time.monotonic() - t0 < 5:
            time.sleep(0.05)
        assert not _alive(child), "the worker outlived its parent"
    finally:
        parent.kill()


def _pool_workers() -> list[int]:
    """This process's spawn workers (not the resource tracker), from /proc."""
    me, out = os.getpid(), []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                cmd = f.read()
        except (FileNotFoundError, ProcessLookupError, ValueError, IndexError):
            continue
        if ppid == me and b"spawn_main" in cmd:
            out.append(int(entry))
    return out


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_local_worker_killed_mid_run_is_replaced_and_results_unchanged(tmp_path, caplog):
    import threading

    import yaml

    data = yaml.safe_load((ROOT / "configs" / "two_mass.yaml").read_text())
    data["model"]["file"] = str(ROOT / "configs" / "two_mass" / "model.npz")
    data["networks"] = ["L2", "L3"]
    data["optimisation"]["global"] = {
        "algorithm": "GN_CRS2_LM",
        "max_evaluations": 1500,
        "max_time_s": 600,
    }
    data["optimisation"]["local"] = {"algorithm": "LN_BOBYQA", "max_evaluations": 100}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(data))
    cfg = lmopt.load_config(tmp_path / "c.yaml")
    ref = lmopt.optimise(cfg, tmp_path / "ref", jobs=1).read()
    killed: list[int] = []

    def kill_one() -> None:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 30:
            workers = _pool_workers()
            if len(workers) == 2:
                time.sleep(1.0)  # both are searching (start-up takes longer)
                os.kill(workers[0], signal.SIGKILL)
                killed.append(workers[0])
                return
            time.sleep(0.05)

    t = threading.Thread(target=kill_one)
    t.start()
    with caplog.at_level(logging.WARNING, logger="lmopt"):
        res = lmopt.optimise(cfg, tmp_path / "j2", jobs=2)
    t.join()
    assert killed
    assert "a worker process died" in caplog.text  # killed mid-search, not after
    assert res.ok, res.networks
    got = res.read()
    assert set(got.networks) == set(ref.networks)
    for name, net in ref.networks.items():
        assert (got.networks[name].best_values == net.best_values).all(), name
        assert got.networks[name].n_evaluations == net.n_evaluations, name
