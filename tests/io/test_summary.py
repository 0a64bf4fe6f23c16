"""The summary read of ``lmopt compare`` (lmopt.io.results_summary): index, attribute, datasets.

Every summary source is checked against the full read of the same file (exact
equality, NaN-aware, dtypes equal) and the extras against the arrays written; a
source is proven used by making the others fail. The ranking's tie search is checked
against the pairwise definition.
"""

from __future__ import annotations

import dataclasses
import json
import math
import random
import subprocess
import sys

import h5py
import numpy as np
import pytest
from support import invoke
from test_results import SHA, VERSIONS, _file, assert_same, make_network, restamp

from lmopt.errors import InputError
from lmopt.io import results, results_summary
from lmopt.io.results import read_results
from lmopt.io.results_store import ResultsWriter, create_results_file, write_network
from lmopt.io.results_summary import SUMMARY_ATTR, SUMMARY_INDEX, decode_summary, encode_summary
from lmopt.optimisation.flags import TIE_RTOL
from lmopt.optimisation.ranking import _TIE_NAMES, _tied, rank_records
from lmopt.optimisation.ranking_format import format_ranking

EXTRAS = {
    "f64_2d": np.array([[1.0, np.nan], [np.inf, -np.inf]]),
    "f32": np.array([1.5, np.nan, -0.0], dtype=np.float32),
    "i64_2d": np.arange(6, dtype=np.int64).reshape(2, 3),
    "i32_scalar": np.array(-7, dtype=np.int32),
    "u8": np.array([0, 255], dtype=np.uint8),
    "b": np.array([True, False, True]),
    "c": np.array([1.0 + 2.0j, np.inf - 1j]),
    "empty": np.zeros((0, 3)),
    "text_scalar": np.array("Kalker's creep, ζ = 0.3", dtype=str),
    "text_2d": np.array([["a", "bb"], ["ccc", ""]]),
    "flags": np.array(["tie_free", "at_bound"]),
    "flag_messages": np.array(["x", "c_s at its lower bound"]),
    "critical_speed_m_s": np.array([55.0, np.nan]),
}
"""Extras of several dtypes and shapes, NaN, infinities, -0.0 and non-ASCII text."""


def _network(name: str, cost: float, seed: int):
    net = make_network(name, cost, seed=seed)
    net.extra = {**net.extra, **EXTRAS}
    net.extra_units = {"f32": "m/s^2", "critical_speed_m_s": "m/s"}
    return net


@pytest.fixture
def merged(tmp_path):
    """A merged results file: 4 networks (NaN and infinite numbers among them) + 1 incomplete."""
    path = tmp_path / "r.h5"
    create_results_file(
        path, config_text="x: 1\n", config_sha256=SHA, seed=1, command_line="", versions=VERSIONS
    )
    nets = [_network(f"E4-00{i}", 0.5 + 0.1 * i, i) for i in range(4)]
    nets[1].best_cost = math.nan
    nets[1].status = "failed"
    nets[2].improvement_pct = -math.inf
    nets[3].wall_s = math.nan
    with h5py.File(path, "r+") as f:  # a group left incomplete by an older run
        f["networks"].create_group("E4-009").attrs["expression"] = "k"
    restamp(path)
    writer = ResultsWriter(path, SHA)
    for net in nets:
        writer.add(net)
    writer.merge()
    return path, {n.name: n for n in nets}


def _expected(full: results.ResultsFile) -> dict:
    """What a summary read must return: the full read with the non-summary fields emptied."""
    return {
        name: dataclasses.replace(
            net,
            baseline_values=None,
            baseline_element_names=[],
            stages=[],
            history_values=np.zeros((0, len(net.element_names))),
            history_cost=np.zeros(0),
            history_feasible=np.zeros(0, dtype=bool),
            frequency_hz=None,
            response_baseline=None,
            response_optimum=None,
            poles=None,
            admittance_num=None,
            admittance_den=None,
            baseline_admittance_num=None,
            baseline_admittance_den=None,
            baseline_poles=None,
            spectrum=None,
        )
        for name, net in full.networks.items()
    }


def _dtypes(net) -> dict:
    out = {k: getattr(net, k).dtype for k in ("lower", "upper", "best_values")}
    out.update({f"extra/{k}": v.dtype for k, v in net.extra.items()})
    return out


def _check_summary(path, written=None) -> results.ResultsFile:
    full, summ = read_results(path), read_results(path, summary=True)
    expected = _expected(full)
    assert list(summ.networks) == list(expected)  # the file's order
    assert summ.incomplete == full.incomplete
    for name, net in summ.networks.items():
        assert_same(net, expected[name], name)
        assert _dtypes(net) == _dtypes(expected[name]), name
        source = (written or {}).get(name)
        for key, value in (source.extra if source else EXTRAS).items():
            got = net.extra[key]  # the arrays written, independently of any read
            assert got.shape == value.shape and got.dtype.kind == value.dtype.kind, key
            assert np.array_equal(got, value, equal_nan=got.dtype.kind in "fc"), key
            if got.dtype.kind == "f":
                assert np.array_equal(np.signbit(got), np.signbit(value)), key  # -0.0 kept
    return summ


def _index_rows(f: h5py.File) -> list:
    return json.loads(f[SUMMARY_INDEX][()].tobytes().decode())["rows"]


def _forbid(monkeypatch, *what: str) -> None:
    """Make a summary source fail, to prove another one is used."""

    def boom(*_a, **_k):
        raise AssertionError("this summary source must not be used")

    for name in what:
        if name == "datasets":
            monkeypatch.setattr(results, "read_network", boom)
            monkeypatch.setattr(results_summary, "read_network", boom)
        elif name == "attribute":
            monkeypatch.setattr(results_summary, "group_summary", boom)


def _edit(path, code: str) -> None:
    """Edit the file with h5py as another tool would, in a process of its own.

    In the process of the whole test suite an unlink (``del``) segfaults HDF5 2.0 once
    tests/cli/test_hostile_input.py::test_full_disk_midway_keeps_finished_networks has
    run (a failed write leaves identifiers open; reproducible on main with that test and
    any ``del``): the edits run apart so that these tests check lmopt, not that.
    """
    script = (
        "import json, sys\nimport h5py, numpy as np\n"
        f"f = h5py.File(sys.argv[1], 'r+')\n{code}\nf.close()\n"
    )
    subprocess.run([sys.executable, "-c", script, str(path)], check=True)
    restamp(path)  # the edited contents, read as lmopt's: the fallbacks, not damage


def _drop(path, *, index: bool = False, attrs: bool = False) -> None:
    code = "pass"
    if index:
        code += f"\ndel f[{SUMMARY_INDEX!r}]"
    if attrs:
        code += (
            "\nfor g in f['networks'].values():\n"
            f"    if {SUMMARY_ATTR!r} in g.attrs:\n        del g.attrs[{SUMMARY_ATTR!r}]"
        )
    _edit(path, code)


# ----------------------------------------------------------------------------- three sources


def test_index_attribute_and_datasets_give_the_full_read(merged, monkeypatch):
    path, nets = merged
    with h5py.File(path, "r") as f:
        rows = _index_rows(f)
        assert [n for n, _, _ in rows] == ["E4-009", *nets]  # the groups' order
        assert [t == "" for _, _, t in rows] == [True] + [False] * len(nets)
        assert all(SUMMARY_ATTR in f["networks"][n].attrs for n in nets)
    with monkeypatch.context() as m:  # the index alone: no group attribute, no dataset read
        _forbid(m, "attribute")
        m.setattr(results_summary, "read_summary", _forbid_call)
        summ = read_results(path, summary=True)
    assert summ.incomplete == ["E4-009"] and list(summ.networks) == list(nets)
    _check_summary(path, nets)
    _drop(path, index=True)
    with monkeypatch.context() as m:  # the attributes, no dataset read
        _forbid(m, "datasets")
        summ_attr = read_results(path, summary=True)
    _check_summary(path, nets)
    _drop(path, attrs=True)  # a file written before the summaries: the datasets
    summ_ds = _check_summary(path, nets)
    for name in nets:
        assert_same(summ.networks[name], summ_attr.networks[name], name)
        assert_same(summ.networks[name], summ_ds.networks[name], name)


def test_attribute_written_from_memory_equals_the_group_read_back(merged):
    path, nets = merged
    with h5py.File(path, "r") as f:
        for name, net in nets.items():
            group = f["networks"][name]
            stored = results_summary.to_str(group.attrs[SUMMARY_ATTR])
            assert stored == results_summary.result_summary_text(net)
            assert stored == results_summary.summary_text(name, group)  # the datasets' own


def _forbid_call(*_a, **_k):
    raise AssertionError("the index should have served this read")


def test_part_files_are_read_from_their_summary_attribute(tmp_path, monkeypatch):
    path = tmp_path / "r.h5"
    create_results_file(
        path, config_text="x: 1\n", config_sha256=SHA, seed=1, command_line="", versions=VERSIONS
    )
    writer = ResultsWriter(path, SHA)
    nets = {f"N{i}": _network(f"N{i}", 1.0 / (i + 1), i) for i in range(3)}
    for net in nets.values():
        writer.add(net)
    with monkeypatch.context() as m:
        _forbid(m, "datasets")
        assert list(read_results(path, summary=True).networks) == list(nets)
    _check_summary(path, nets)


def test_text_round_trips_exactly():
    net = _network("L3", 0.25, 3)
    net.best_cost, net.baseline_cost, net.improvement_pct = math.nan, math.inf, -math.inf
    text = encode_summary(net)
    json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON {c}"))
    back = decode_summary("L3", text)
    assert encode_summary(back) == text
    assert math.isnan(back.best_cost) and back.baseline_cost == math.inf
    for key, value in net.extra.items():
        assert back.extra[key].shape == value.shape
        assert np.array_equal(back.extra[key], value, equal_nan=value.dtype.kind in "fc"), key
    assert back.extra_units == net.extra_units


# ----------------------------------------------------------------------------- stale indexes


def test_index_follows_write_network_and_is_ignored_when_stale(merged, monkeypatch):
    path, nets = merged
    extra = _network("E4-005", 0.05, 5)
    write_network(path, extra)  # merges, so the index is rebuilt with it
    with monkeypatch.context() as m:
        m.setattr(results_summary, "read_summary", _forbid_call)
        summ = read_results(path, summary=True)
    assert list(summ.networks) == [*nets, "E4-005"]
    _check_summary(path)
    # a group removed by another tool: the index names a network that is gone
    _edit(path, "del f['networks']['E4-001']")
    assert results_summary.read_index(h5py.File(path, "r")) is None
    summ = _check_summary(path)
    assert "E4-001" not in summ.networks
    # a group replaced under the same name (as an older lmopt's merge does): new data
    with h5py.File(path, "r+") as f:
        results_summary.write_index(f)  # an index that matches again
    restamp(path)
    _edit(
        path,
        "g = f['networks']; f.copy(g['E4-005'], g, name='t'); del g['E4-002']; "
        "g.move('t', 'E4-002')",
    )
    summ = _check_summary(path)
    assert summ.networks["E4-002"].best_cost == 0.05  # the copy's, not the index's 0.7
    with h5py.File(path, "r+") as f:  # the last group replaced: same names in the same order
        results_summary.write_index(f)
        names = list(f["networks"])
    restamp(path)
    _edit(
        path,
        f"g = f['networks']; f.copy(g['E4-000'], g, name='t'); del g[{names[-1]!r}]; "
        f"g.move('t', {names[-1]!r})",
    )
    with h5py.File(path, "r") as f:
        assert list(f["networks"]) == names
    summ = _check_summary(path)
    assert summ.networks[names[-1]].best_cost == 0.5  # E4-000's


def test_added_group_without_index_row_is_read(merged):
    path, _ = merged
    with h5py.File(path, "r+") as f:  # a network added by a tool that keeps the index
        f.copy(f["networks"]["E4-000"], f["networks"], name="E4-007")
    restamp(path)
    summ = _check_summary(path)
    assert "E4-007" in summ.networks


# ----------------------------------------------------------------------------- corruption


@pytest.mark.slow
def test_corrupt_summaries_fall_back_to_the_datasets(merged):
    path, _ = merged
    with h5py.File(path, "r") as f:
        rows = _index_rows(f)
    rows[1][2] = "not json"
    text = json.dumps({"v": 1, "rows": rows})
    _edit(
        path,
        f"g = f['networks']; g['E4-000'].attrs[{SUMMARY_ATTR!r}] = '{{\"v\": 1, \"expr'\n"
        f"g['E4-002'].attrs[{SUMMARY_ATTR!r}] = '{{\"v\": 99}}'\n"  # a later version
        f"del f[{SUMMARY_INDEX!r}]\n"
        f"f.create_dataset({SUMMARY_INDEX!r}, data=np.frombuffer({text.encode()!r}, np.uint8))",
    )
    _check_summary(path)
    others = (
        """np.frombuffer(b'{"v": 1, "rows": [["E4-0', dtype=np.uint8)""",  # truncated
        "np.arange(3)",  # an index of another type altogether
        "np.array([(b'E4-000',)], dtype=[('name', 'S8')])",
    )
    for other in others:
        _edit(path, f"del f[{SUMMARY_INDEX!r}]; f.create_dataset({SUMMARY_INDEX!r}, data={other})")
        _check_summary(path)


def test_corrupt_data_behind_a_corrupt_summary_is_an_input_error(merged):
    path, _ = merged
    _drop(path, index=True)
    _edit(path, f"g = f['networks']['E4-003']; g.attrs[{SUMMARY_ATTR!r}] = 'x'; del g['lower']")
    with pytest.raises(InputError, match="network E4-003: its data is corrupt") as err:
        read_results(path, summary=True)
    assert str(path) in str(err.value)


def test_an_extra_the_summary_cannot_hold_leaves_no_summary(tmp_path):
    path = tmp_path / "r.h5"
    create_results_file(
        path, config_text="x: 1\n", config_sha256=SHA, seed=1, command_line="", versions=VERSIONS
    )
    odd = _network("L1", 0.5, 1)
    odd.extra["pairs"] = np.array([(1, 2.0)], dtype=[("a", "i4"), ("b", "f8")])
    swapped = _network("L3", 0.3, 3)  # not native: summarised from the group read back
    swapped.extra["big_endian"] = np.array([1, -2], dtype=">i4")
    assert results_summary.result_summary_text(swapped) is None
    writer = ResultsWriter(path, SHA)
    for net in (odd, _network("L2", 0.4, 2), swapped):
        writer.add(net)
    writer.merge()
    with h5py.File(path, "r") as f:
        assert SUMMARY_ATTR not in f["networks"]["L1"].attrs
        assert SUMMARY_ATTR in f["networks"]["L2"].attrs
        assert SUMMARY_ATTR in f["networks"]["L3"].attrs
        assert SUMMARY_INDEX not in f  # one group without a summary: no index
    full, summ = read_results(path), read_results(path, summary=True)
    assert np.array_equal(summ.networks["L1"].extra["pairs"], full.networks["L1"].extra["pairs"])
    for name in ("L2", "L3"):
        assert_same(summ.networks[name], _expected(full)[name])
    _drop(path, attrs=True)
    assert_same(read_results(path, summary=True).networks["L3"], summ.networks["L3"])


# ----------------------------------------------------------------------------- compare


@pytest.mark.parametrize("fmt", ["table", "csv", "json"])
def test_compare_prints_the_same_from_every_source(merged, fmt):
    path, _ = merged
    outputs = []
    for drop in ({}, {"index": True}, {"attrs": True}):
        _drop(path, **drop)
        r = invoke("compare", path, "--format", fmt, "--complexity")
        assert r.exit_code == 0, r.output
        outputs.append(r.stdout)
    assert outputs[0] == outputs[1] == outputs[2]
    assert "E4-000" in outputs[0]


# ----------------------------------------------------------------------------- ties


def test_ties_by_bisection_equal_the_pairwise_definition():
    rng = random.Random(1)
    for _trial in range(300):
        n = rng.randint(1, 60)
        base = rng.choice([1.0, -1.0, 0.0, 1e-300, 5e-324, 1e300, 3.7])
        steps = [0, 1e-3, -1e-3, 1.0005e-3, 0.9995e-3, 1e-3 / 0.999 - 1e-3, 2e-3, 1e-16]
        pool = [base * (1 + rng.choice([*steps, rng.uniform(-3e-3, 3e-3)])) for _ in range(8)]
        costs = sorted(rng.choice([*pool, 0.0, -0.0]) for _ in range(n))
        for k, x in enumerate(costs):
            pairwise = [
                i
                for i, c in enumerate(costs)
                if i != k and abs(c - x) <= TIE_RTOL * max(abs(c), abs(x))
            ]
            assert _tied(costs, k) == (pairwise[:_TIE_NAMES], len(pairwise)), (costs, k)


def test_a_large_tie_names_five_and_counts_the_rest():
    nets = [make_network(f"N{i}", 0.5 * (1 + 1e-5 * i), seed=1) for i in range(40)]
    nets.append(make_network("N_far", 0.6, seed=1))
    records = rank_records([_file("t.h5", nets)])
    assert [r["rank"] for r in records] == [1] * 40 + [41]
    first = next(f for f in records[0]["flags"] if f["flag"] == "tie")
    assert first["message"] == (
        "cost within 0.1 % of N1, N2, N3, N4, N5 and 34 more: tied, not ranked on noise"
    )
    assert not any(f["flag"] == "tie" for f in records[-1]["flags"])
    assert "N_far" in format_ranking(records, "table")
