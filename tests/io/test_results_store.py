"""The scalable results store (lmopt.io.results_store): part files, merge, lock, safe temp files."""

from __future__ import annotations

import json
import os
import socket
import threading

import h5py
import numpy as np
import pytest
from test_results import SHA, VERSIONS, assert_same, make_network

from lmopt.errors import InputError
from lmopt.io import results_store
from lmopt.io.results import list_parts, parts_folder, read_results
from lmopt.io.results_store import (
    ResultsLock,
    ResultsWriter,
    create_results_file,
    lock_path,
    open_for_resume,
)


def new_file(path, **kw):
    create_results_file(
        path,
        config_text="networks: [L1]\n",
        config_sha256=SHA,
        seed=7,
        command_line="lmopt optimise c.yaml",
        versions=VERSIONS,
        **kw,
    )


@pytest.fixture
def h5(tmp_path):
    path = tmp_path / "run.h5"
    new_file(path)
    return path


def main_file_networks(path):
    """The networks the main file alone holds (what h5py or MATLAB on it would see)."""
    with h5py.File(path, "r") as f:
        return [n for n, g in f["networks"].items() if g.attrs.get("complete", False)]


def test_parts_are_read_before_the_merge_and_merged_after(h5):
    nets = [make_network(f"L{i}", 0.1 * i, seed=i) for i in range(1, 5)]
    writer = ResultsWriter(h5, SHA)
    before = h5.read_bytes()
    for net in nets[:3]:
        writer.add(net)
    assert h5.read_bytes() == before  # adding a network does not touch the main file
    assert main_file_networks(h5) == []
    r = read_results(h5)
    assert list(r.networks) == ["L1", "L2", "L3"]  # in the order written
    for net in nets[:3]:
        assert_same(net, r.networks[net.name])
    assert open_for_resume(h5, SHA) == {"L1", "L2", "L3"}
    assert writer.merge() == 3
    assert main_file_networks(h5) == ["L1", "L2", "L3"]
    assert not os.path.exists(parts_folder(h5))
    assert sorted(os.listdir(h5.parent)) == ["run.h5"]
    # a later writer continues; a part replaces a merged network of the same name
    writer = ResultsWriter(h5, SHA)
    writer.add(nets[3])
    newer_l2 = make_network("L2", 0.05, seed=9)
    writer.add(newer_l2)
    r = read_results(h5)
    assert list(r.networks) == ["L1", "L2", "L3", "L4"]
    assert_same(newer_l2, r.networks["L2"])
    writer.merge()
    r2 = read_results(h5)
    assert_same(newer_l2, r2.networks["L2"])
    assert_same(nets[3], r2.networks["L4"])
    assert set(main_file_networks(h5)) == {"L1", "L2", "L3", "L4"}


def test_part_file_size_does_not_grow_with_the_run(h5):
    writer = ResultsWriter(h5, SHA)
    sizes = [os.path.getsize(writer.add(make_network(f"N{i}", 0.5, seed=1))) for i in range(40)]
    assert max(sizes) == min(sizes)  # one network's bytes, whatever the file holds


def test_kill_between_merge_and_cleanup_loses_nothing(h5, monkeypatch):
    writer = ResultsWriter(h5, SHA)
    a, b = make_network("L1", 0.9, seed=1), make_network("L2", 0.4, seed=2)
    writer.add(a)
    writer.add(b)

    def killed(path):
        raise KeyboardInterrupt  # as if killed after the rename, before deleting parts

    monkeypatch.setattr(results_store, "_drop_parts", killed)
    with pytest.raises(KeyboardInterrupt):
        writer.merge()
    monkeypatch.undo()
    assert main_file_networks(h5) == ["L1", "L2"]
    assert len(list_parts(h5)) == 2  # duplicates of merged networks
    r = read_results(h5)
    assert list(r.networks) == ["L1", "L2"]
    assert_same(a, r.networks["L1"])
    assert_same(b, r.networks["L2"])
    ResultsWriter(h5, SHA).merge()
    assert not os.path.exists(parts_folder(h5))
    assert_same(b, read_results(h5).networks["L2"])


def test_crash_while_writing_a_part_leaves_no_trace(h5, monkeypatch):
    writer = ResultsWriter(h5, SHA)
    writer.add(make_network("L1", 0.9))

    def crash(group, result):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(results_store, "_write_history", crash)
    with pytest.raises(OSError, match="No space"):
        writer.add(make_network("L2", 0.4))
    monkeypatch.undo()
    assert os.listdir(parts_folder(h5)) == [results_store.part_name("L1")]
    assert list(read_results(h5).networks) == ["L1"]


def test_reader_during_writes_and_merges_always_sees_every_finished_network(h5):
    writer = ResultsWriter(h5, SHA)
    stop = threading.Event()
    written: list[str] = []
    errors: list[BaseException] = []

    def write() -> None:
        try:
            for i in range(30):
                writer.add(make_network(f"N{i}", 0.5, seed=i))
                written.append(f"N{i}")
                if i % 4 == 3:
                    writer.merge()
        except BaseException as exc:  # pragma: no cover - reported below
            errors.append(exc)
        finally:
            stop.set()

    t = threading.Thread(target=write)
    t.start()
    reads = 0
    while not stop.is_set() or reads == 0:
        done_before = list(written)
        seen = read_results(h5, summary=reads % 2 == 1).networks  # compare's read too
        assert set(done_before) <= set(seen)  # nothing finished is ever missing
        reads += 1
    t.join()
    assert not errors
    assert reads > 3
    assert list(read_results(h5).networks) == [f"N{i}" for i in range(30)]


def test_overwrite_drops_old_parts_and_foreign_parts_are_ignored(h5, tmp_path):
    ResultsWriter(h5, SHA).add(make_network("L1", 0.9))
    new_file(h5, overwrite=True)
    assert read_results(h5).networks == {}
    # a part of another configuration (a file of that name from another run) is not read
    ResultsWriter(h5, "b" * 64).add(make_network("L7", 0.1))
    assert read_results(h5).networks == {}


def test_temporary_files_never_follow_a_link(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    out = tmp_path / "out"
    out.mkdir()
    path = out / "run.h5"
    (out / "run.h5.tmp").symlink_to(victim)  # the old, predictable temporary name
    new_file(path)
    ResultsWriter(path, SHA).add(make_network("L1", 0.9))
    ResultsWriter(path, SHA).merge()
    assert victim.read_text() == "precious"
    # a link at the results file itself is replaced, not written through
    link = out / "linked.h5"
    link.symlink_to(victim)
    new_file(link, overwrite=True)
    assert victim.read_text() == "precious"
    assert not link.is_symlink() and h5py.is_hdf5(link)
    # a link where the parts folder goes is refused
    os.symlink(tmp_path, parts_folder(path))
    with pytest.raises(InputError, match="not a folder"):
        ResultsWriter(path, SHA).add(make_network("L2", 0.4))
    assert list(read_results(path).networks) == ["L1"]


def test_files_get_the_permissions_of_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        new_file(tmp_path / "a.h5")
    finally:
        os.umask(old)
    assert (os.stat(tmp_path / "a.h5").st_mode & 0o777) == 0o640


def test_lock_names_the_holder_and_is_released(tmp_path):
    path = tmp_path / "run.h5"
    with ResultsLock(path, "lmopt optimise first.yaml"):
        info = json.loads(open(lock_path(path)).read())
        assert info["pid"] == os.getpid() and info["host"] == socket.gethostname()
        with pytest.raises(InputError) as err:
            ResultsLock(path, "lmopt optimise second.yaml")
        msg = str(err.value)
        assert f"pid {os.getpid()} on host {socket.gethostname()}" in msg
        assert "first.yaml" in msg and str(path) in msg
    assert not os.path.exists(lock_path(path))
    # a stale lock file (its run died: the kernel released the lock) is taken over
    open(lock_path(path), "w").write('{"pid": 999999, "host": "gone"}\n')
    with ResultsLock(path, "third"):
        assert json.loads(open(lock_path(path)).read())["command_line"] == "third"


def test_lock_file_that_is_a_link_is_refused(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    path = tmp_path / "run.h5"
    os.symlink(victim, lock_path(path))
    with pytest.raises(InputError, match="symbolic link"):
        ResultsLock(path)
    assert victim.read_text() == "precious"


def test_empty_results_have_no_parts(h5):
    assert ResultsWriter(h5, SHA).merge() == 0
    assert np.asarray(list(read_results(h5).networks)).size == 0


def test_summary_read_has_what_the_ranking_needs(h5):
    from lmopt.optimisation.ranking import rank_records

    writer = ResultsWriter(h5, SHA)
    for i in range(1, 4):
        writer.add(make_network(f"L{i}", 1.0 / i, seed=i))
    for merged in (False, True):
        full, summ = read_results(h5), read_results(h5, summary=True)
        assert rank_records([full]) == rank_records([summ])
        for name, net in summ.networks.items():
            assert net.history_cost.size == 0 and net.stages == []
            assert sorted(net.extra) == sorted(full.networks[name].extra)  # flags, reports
            assert (net.best_values == full.networks[name].best_values).all()
        if not merged:
            writer.merge()
