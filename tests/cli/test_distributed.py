"""Runs beyond one process: no orphans, one writer per results file, and a real Dask cluster.

Process-level: ``python -m lmopt.cli`` in subprocesses (SIGKILL of the parent, simultaneous
starts, a second ``--resume`` during a run) and a Dask ``LocalCluster`` of worker processes
on the loopback interface (identical results, a worker killed mid-run, the client killed and
the run resumed on the cluster). Each test bounds its own time.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import pytest
from support import cli_runner
from test_optimise import (
    _assert_same_results,
    assert_intact,
    lmopt_proc,
    slow_config,
    stage,
    start_proc,
    wait_for_networks,
    write_config,
)

import lmopt
from lmopt.cli.main import main
from lmopt.io.results import read_results

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc"),
]


def steady_config(folder: Path, networks=("L1", "L2", "L3")) -> Path:
    """About a second per network, cut by evaluation budgets only (never by time)."""
    return write_config(
        folder,
        networks=list(networks),
        global_=stage("GN_CRS2_LM", 1500, 600.0),
        local=stage("LN_BOBYQA", 200, 600.0),
    )


def descendants(pid: int) -> set[int]:
    """Every live process below ``pid`` (from /proc; psutil is not needed)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except (FileNotFoundError, ProcessLookupError, IndexError):
            continue
        if fields[0] != "Z":
            children.setdefault(int(fields[1]), []).append(int(entry))
    out, todo = set(), [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.add(c)
            todo.append(c)
    return out


def group_members(pgid: int) -> set[int]:
    """Live processes of a process group (a zombie is not alive)."""
    out = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    state, _ppid, pgrp = f.read().rsplit(")", 1)[1].split()[:3]
            except (FileNotFoundError, ProcessLookupError, ValueError):
                continue
            if state != "Z" and int(pgrp) == pgid:
                out.add(int(entry))
    return out


def alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def wait_gone(pids: set[int], timeout: float = 10.0) -> set[int]:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        left = {p for p in pids if alive(p)}
        if not left:
            return set()
        time.sleep(0.1)
    return {p for p in pids if alive(p)}


def kill_parent_only(proc: subprocess.Popen, expect_children: int) -> set[int]:
    """SIGKILL the lmopt process alone (not its group); returns the children it had."""
    t0 = time.monotonic()
    kids: set[int] = set()
    while time.monotonic() - t0 < 30:
        kids = descendants(proc.pid)
        if len(kids) >= expect_children:
            break
        time.sleep(0.1)
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    return kids


def test_sigkill_of_the_parent_leaves_no_worker_processes(tmp_path):
    config = slow_config(tmp_path)
    path = tmp_path / "out" / "two_mass.h5"
    proc = start_proc("optimise", config.name, "-o", "out", "-j", "2", cwd=tmp_path)
    try:
        kids = kill_parent_only(proc, 3)  # two workers and the resource tracker, searching
        assert len(kids) >= 3, kids
        left = wait_gone(kids)
        assert not left, f"orphans after SIGKILL of the parent: {sorted(left)}"
        assert not wait_gone(group_members(proc.pid), timeout=5)  # nothing of its group is left
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert read_results(path).incomplete == []


def test_simultaneous_starts_one_writer_the_others_exit_2(tmp_path):
    config = write_config(
        tmp_path,
        networks=["L1", "L2", "L3"],
        global_=stage("GN_DIRECT_L", 80),
        local=stage("LN_BOBYQA", 30),
    )
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "lmopt.cli", "optimise", config.name, "-o", "out", "-j", "1"],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(3)
    ]
    outcomes = [(p.wait(timeout=120), p.stderr.read()) for p in procs]
    codes = sorted(c for c, _ in outcomes)
    assert codes[0] == 0 and set(codes) <= {0, 2}, outcomes
    for code, err in outcomes:
        assert "Traceback" not in err, err
        if code == 2:  # the other run holds the lock, or its finished file is there
            assert "another lmopt run (pid" in err or "already exists" in err, err
    r = read_results(tmp_path / "out" / "two_mass.h5")
    assert set(r.networks) == {"L1", "L2", "L3"} and r.incomplete == []
    for net in r.networks.values():
        assert_intact(net)
    assert sorted(os.listdir(tmp_path / "out")) == ["two_mass.h5"]


def test_second_resume_while_the_first_runs_exits_2_naming_it(tmp_path):
    config = slow_config(tmp_path, networks=("L1", "L2"))
    path = tmp_path / "out" / "two_mass.h5"
    proc = start_proc("optimise", config.name, "-o", "out", "-j", "1", cwd=tmp_path)
    try:
        wait_for_networks(proc, path, 1)
        second = lmopt_proc("optimise", config.name, "-o", "out", "--resume", cwd=tmp_path)
        assert second.returncode == 2, second.stderr
        assert f"another lmopt run (pid {proc.pid} on host" in second.stderr
        assert "Traceback" not in second.stderr
        # readers are not locked out
        assert cli_runner().invoke(main, ["compare", str(path)]).exit_code == 0
        _out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 0, err
    assert set(read_results(path).networks) == {"L1", "L2"}


def test_a_link_at_the_old_temporary_name_is_not_written_through(tmp_path):
    config = write_config(tmp_path, networks=["L1", "L2"])
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "two_mass.h5.tmp").symlink_to(victim)
    r = cli_runner().invoke(
        main, ["optimise", str(config), "-o", str(tmp_path / "out"), "--quick", "-j", "1"]
    )
    assert r.exit_code == 0, r.output
    assert victim.read_text() == "precious"
    assert set(read_results(tmp_path / "out" / "two_mass.h5").networks) == {"L1", "L2"}


def test_dask_flags_without_dask_name_the_extra(tmp_path, monkeypatch):
    config = write_config(tmp_path, networks=["L1"])
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails as if not installed
    for flags in (["--dask-local", "2"], ["--scheduler", "tcp://127.0.0.1:1"]):
        r = cli_runner().invoke(main, ["optimise", str(config), "-o", str(tmp_path / "o"), *flags])
        assert r.exit_code == 2, r.output
        assert "pip install 'lmopt[dask]'" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "o" / "two_mass.h5").exists()


# ---------------------------------------------------------------------------------------------
# a real Dask cluster: worker processes on the loopback interface
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=4,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as lc,
        distributed.Client(lc) as client,
    ):
        yield client


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The steady three-network config run in this process (``-j 1``), the reference."""
    folder = tmp_path_factory.mktemp("ref")
    config = steady_config(folder)
    lmopt.optimise(lmopt.load_config(config), folder / "inline", jobs=1)
    return config, read_results(folder / "inline" / "two_mass.h5")


def test_dask_cluster_gives_the_same_results_as_local_processes(reference, cluster, tmp_path):
    """Four Dask worker processes against ``-j 1`` (``-j 2``: test_optimise; a
    ``--dask-local 2`` run from the command line: the client-killed test below)."""
    config, ref = reference
    res = lmopt.optimise(
        lmopt.load_config(config), tmp_path / "dask", executor=cluster.get_executor()
    )
    assert res.ok
    _assert_same_results(ref, res.read())


def test_a_worker_killed_mid_run_changes_nothing(reference, cluster, tmp_path):
    import threading

    config, ref = reference
    pids = cluster.run(os.getpid)  # worker address -> pid
    killed: list[int] = []

    def kill_a_busy_worker() -> None:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 30:
            busy = [w for w, tasks in cluster.processing().items() if tasks]
            if busy:
                time.sleep(0.3)  # into the search
                os.kill(pids[busy[0]], signal.SIGKILL)
                killed.append(pids[busy[0]])
                return
            time.sleep(0.05)

    t = threading.Thread(target=kill_a_busy_worker)
    t.start()
    res = lmopt.optimise(lmopt.load_config(config), tmp_path / "k", executor=cluster.get_executor())
    t.join()
    assert killed, "no worker was busy"
    assert res.ok
    _assert_same_results(ref, res.read())
    cluster.wait_for_workers(4, timeout=30)  # the nanny replaced it


def test_client_killed_then_resumed_on_the_cluster(reference, cluster, tmp_path):
    config, ref = reference
    path = tmp_path / "out" / "two_mass.h5"
    proc = start_proc("optimise", config, "-o", "out", "--dask-local", "2", cwd=tmp_path)
    try:
        wait_for_networks(proc, path, 1, timeout=60)
        kids = kill_parent_only(proc, 2)
        assert len(kids) >= 2, kids  # the LocalCluster's worker processes
        left = wait_gone(kids, timeout=15)
        assert not left, f"Dask workers outlived the killed client: {sorted(left)}"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    before = read_results(path)
    assert 1 <= len(before.networks) and before.incomplete == []
    res = lmopt.optimise(
        lmopt.load_config(config), tmp_path / "out", resume=True, executor=cluster.get_executor()
    )
    assert res.ok and sorted(res.skipped) == sorted(before.networks)
    _assert_same_results(ref, res.read())
    with h5py.File(path, "r") as f:  # merged: the main file alone holds the run
        assert set(f["networks"]) == {"L1", "L2", "L3"}
    assert sorted(os.listdir(path.parent)) == ["two_mass.h5"]


def test_ctrl_c_with_a_local_dask_cluster_exits_130_and_stops_it(tmp_path):
    pytest.importorskip("distributed")
    config = slow_config(tmp_path)
    path = tmp_path / "out" / "two_mass.h5"
    proc = start_proc("optimise", config.name, "-o", "out", "--dask-local", "2", cwd=tmp_path)
    try:
        wait_for_networks(proc, path, 1, timeout=60)
        kids = descendants(proc.pid)
        os.killpg(proc.pid, signal.SIGINT)
        _out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err, err
    assert not wait_gone(kids, timeout=10)
    assert read_results(path).networks


def test_worker_progress_lines_reach_the_client_once(reference, cluster, tmp_path, caplog):
    """The search's progress lines, logged in the Dask workers, are forwarded to the
    client's ``lmopt`` logger (each once), and not at a level the client did not ask for."""
    import logging

    config, _ref = reference
    cfg = lmopt.load_config(config)
    with caplog.at_level(logging.INFO, logger="lmopt"):
        res = lmopt.optimise(cfg, tmp_path / "a", executor=cluster.get_executor())
        t0 = time.monotonic()  # forwarded records arrive on the client's event loop
        while time.monotonic() - t0 < 10 and not any(
            "L3: local" in r.getMessage() for r in caplog.records
        ):
            time.sleep(0.1)
    assert res.ok
    lines = [r.getMessage() for r in caplog.records if r.name.startswith("lmopt")]
    for net in ("L1", "L2", "L3"):
        done = [m for m in lines if f"two_mass {net}: local" in m and "evaluations" in m]
        assert done, (net, lines)
        assert len(done) == len(set(done)), done  # each line once
    workers = {getattr(r, "worker", None) for r in caplog.records if "local" in r.getMessage()}
    assert workers - {None}, "no record came from a worker"
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="lmopt"):
        lmopt.optimise(cfg, tmp_path / "b", executor=cluster.get_executor())
        time.sleep(1.0)
    assert not [r for r in caplog.records if r.levelno < logging.WARNING]
