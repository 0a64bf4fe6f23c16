"""The HDF5 results file (lmopt.io.results) and the ranking (lmopt.optimisation.ranking)."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os

import h5py
import numpy as np
import pytest
from support import restamp

from lmopt.errors import InputError
from lmopt.io import results, results_store
from lmopt.io.results import NetworkResult, ResultsFile, StageResult, read_results
from lmopt.io.results_store import create_results_file, open_for_resume, write_network
from lmopt.optimisation import ranking_format as ranking
from lmopt.optimisation.ranking import rank_records
from lmopt.optimisation.ranking_format import format_ranking

SHA = "a" * 64
VERSIONS = {"numpy": "2.0.0", "scipy": "1.14.0", "nlopt": "2.7.1", "h5py": "3.16.0"}


def make_network(name: str = "L3", cost: float = 0.5, status: str = "converged", seed: int = 7):
    rng = np.random.default_rng(seed)
    names = ["ky", "cy", "by"]
    n_eval = 37
    freq = np.linspace(0.1, 20.0, 11)
    return NetworkResult(
        name=name,
        expression="ky | (cy + by)",
        cost_name="rms_accel",
        cost_unit="m/s^2",
        status=status,
        message=f"{status}: xtol reached",
        element_names=names,
        units=["N/m", "N s/m", "kg"],
        lower=np.array([1e4, 1e2, 0.0]),
        upper=np.array([1e6, 1e5, 500.0]),
        best_values=np.array([2.55e5, 1234.5, 77.125]),
        best_cost=cost,
        baseline_values=np.array([1.2e5, 3000.0]),
        baseline_element_names=["k", "c"],
        baseline_network="L1",
        baseline_cost=1.0,
        improvement_pct=100.0 * (1.0 - cost),
        n_evaluations=n_eval,
        wall_s=12.5,
        seed=seed,
        stages=[
            StageResult(
                "global", "GN_DIRECT_L", "budget", "max evals", rng.random(3), 0.6, 30, 10.0
            ),
            StageResult(
                "local",
                "LN_BOBYQA",
                "converged",
                "xtol",
                np.array([2.55e5, 1234.5, 77.125]),
                cost,
                7,
                2.5,
            ),
        ],
        history_values=rng.random((n_eval, 3)) * 1e5,
        history_cost=np.where(np.arange(n_eval) % 5 == 0, 1e30, rng.random(n_eval)),
        history_feasible=np.arange(n_eval) % 5 != 0,
        frequency_hz=freq,
        response_baseline=(rng.random((11, 2)) + 1j * rng.random((11, 2))),
        response_optimum=(rng.random(11) - 1j * rng.random(11)),
        poles=np.array([-1.0 + 10.0j, -1.0 - 10.0j, -3.5 + 0.0j]),
        extra={"sensitivity": rng.random((3, 4)), "labels": np.array(["a", "bb"])},
    )


def assert_same(a: object, b: object, where: str = "") -> None:
    """Exact equality of results, arrays by dtype kind, shape and value (NaN == NaN)."""
    if dataclasses.is_dataclass(a):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            assert_same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), where
        assert a.shape == b.shape, where
        assert a.dtype.kind == b.dtype.kind, where
        if a.dtype.kind in "fc":
            assert np.array_equal(a, b, equal_nan=True), where
        else:
            assert np.array_equal(a, b), where
    elif isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), where
        for key in a:
            assert_same(a[key], b[key], f"{where}[{key}]")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and math.isnan(a):
        assert isinstance(b, float) and math.isnan(b), where
    else:
        assert type(a) is type(b), f"{where}: {type(a)} vs {type(b)}"
        assert a == b, where


@pytest.fixture
def h5(tmp_path):
    path = tmp_path / "results.h5"
    create_results_file(
        path,
        config_text="networks: [L1, L3]\n",
        config_sha256=SHA,
        seed=42,
        command_line="lmopt optimise config.yaml",
        versions=VERSIONS,
    )
    return path


# ----------------------------------------------------------------------------- files


def test_create_root_attributes(h5):
    with h5py.File(h5, "r") as f:
        assert f.attrs["format"] == "lmopt-results"
        assert int(f.attrs["format_version"]) == 1
        assert f.attrs["config_sha256"] == SHA
        assert f.attrs["nlopt_version"] == "2.7.1"
        assert isinstance(f["config"], h5py.Dataset)
    r = read_results(h5)
    assert r.config_text == "networks: [L1, L3]\n"
    assert r.seed == 42
    assert r.command_line == "lmopt optimise config.yaml"
    assert r.versions == VERSIONS
    assert r.lmopt_version
    assert "T" in r.created_utc and r.created_utc.endswith("+00:00")
    assert r.networks == {} and r.incomplete == []
    assert os.listdir(h5.parent) == ["results.h5"]


def test_round_trip_exact(h5):
    net = make_network()
    net.message = "ünïcode ✓"
    net.baseline_cost = float("nan")
    write_network(h5, net)
    back = read_results(h5).networks["L3"]
    assert_same(net, back)
    assert all(type(s) is str for s in back.element_names + back.units)
    assert all(type(s) is str for s in back.baseline_element_names)
    assert back.response_baseline.dtype == np.complex128
    assert back.history_feasible.dtype == bool
    assert back.extra["labels"].tolist() == ["a", "bb"]


def test_optional_fields_none(h5):
    net = make_network()
    net.baseline_values = None
    net.baseline_element_names = []
    net.frequency_hz = net.response_baseline = net.response_optimum = net.poles = None
    net.extra = {}
    write_network(h5, net)
    assert_same(net, read_results(h5).networks["L3"])


def test_history_layout(h5):
    write_network(h5, make_network())
    with h5py.File(h5, "r") as f:
        for name in ("values", "cost", "feasible"):
            ds = f[f"networks/L3/history/{name}"]
            assert ds.chunks is not None
            assert ds.compression == "gzip"
            assert all(m is None for m in ds.maxshape)
        assert list(f["networks/L3/stages"]) == ["0_global", "1_local"]
        assert f["networks/L3/stages/0_global"].attrs["algorithm"] == "GN_DIRECT_L"
        assert bool(f["networks/L3"].attrs["complete"])


def test_two_networks_and_replace(h5):
    a, b = make_network("L1", 0.9, seed=1), make_network("L2", 0.4, seed=2)
    write_network(h5, a)
    write_network(h5, b)
    r = read_results(h5)
    assert list(r.networks) == ["L1", "L2"]
    assert_same(a, r.networks["L1"])
    assert_same(b, r.networks["L2"])
    a2 = make_network("L1", 0.3, seed=3)
    a2.element_names, a2.units = ["k", "c", "b"], ["N/m", "N s/m", "kg"]
    write_network(h5, a2)
    r = read_results(h5)
    assert set(r.networks) == {"L1", "L2"}
    assert_same(a2, r.networks["L1"])
    assert_same(b, r.networks["L2"])
    assert os.listdir(h5.parent) == ["results.h5"]


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_crash_midway_keeps_old_file(h5, monkeypatch, error):
    first = make_network("L1", 0.9)
    write_network(h5, first)
    before = h5.read_bytes()
    real = results_store._write_history

    def crash(group, result):
        real(group, result)  # the group is partly written in the temporary copy
        group.create_dataset("half", data=np.zeros(3))
        raise error("simulated crash")

    monkeypatch.setattr(results_store, "_write_history", crash)
    with pytest.raises(error):
        write_network(h5, make_network("L2", 0.4))
    with pytest.raises(error):
        write_network(h5, make_network("L1", 0.1))  # replacing must not lose L1 either
    assert h5.read_bytes() == before
    assert os.listdir(h5.parent) == ["results.h5"]
    r = read_results(h5)
    assert list(r.networks) == ["L1"] and r.incomplete == []
    assert_same(first, r.networks["L1"])


def test_crash_at_rename_keeps_old_file(h5, monkeypatch):
    write_network(h5, make_network("L1", 0.9))

    def fail(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(results.os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        write_network(h5, make_network("L2", 0.4))
    monkeypatch.undo()
    assert os.listdir(h5.parent) == ["results.h5"]
    assert list(read_results(h5).networks) == ["L1"]


def test_incomplete_group_is_skipped(h5):
    write_network(h5, make_network("L1", 0.9))
    with h5py.File(h5, "r+") as f:
        f["networks"].create_group("L9").attrs["status"] = "converged"
    restamp(h5)
    r = read_results(h5)
    assert list(r.networks) == ["L1"]
    assert r.incomplete == ["L9"]
    assert open_for_resume(h5, SHA) == {"L1"}


def test_large_config(tmp_path):
    text = "# comment ✓\n" + "x: 1234567890\n" * 20000
    assert len(text.encode()) > 200 * 1024
    path = tmp_path / "big.h5"
    create_results_file(
        path, config_text=text, config_sha256=SHA, seed=1, command_line="", versions={}
    )
    r = read_results(path)
    assert r.config_text == text
    assert set(r.versions) >= {"numpy", "scipy", "nlopt", "h5py"}


def test_create_existing_resume_and_overwrite(h5):
    write_network(h5, make_network("L1"))
    # same config: left alone (resume)
    create_results_file(
        h5, config_text="other", config_sha256=SHA, seed=1, command_line="", versions=VERSIONS
    )
    assert open_for_resume(h5, SHA) == {"L1"}
    # different config: refused, file unchanged
    with pytest.raises(InputError, match="different configuration") as info:
        create_results_file(
            h5, config_text="x", config_sha256="b" * 64, seed=1, command_line="", versions={}
        )
    assert info.value.file == str(h5)
    with pytest.raises(InputError, match="different configuration"):
        open_for_resume(h5, "b" * 64)
    assert open_for_resume(h5, SHA) == {"L1"}
    # overwrite: fresh file
    create_results_file(
        h5,
        config_text="new",
        config_sha256="b" * 64,
        seed=1,
        command_line="",
        versions={},
        overwrite=True,
    )
    r = read_results(h5)
    assert r.networks == {} and r.config_text == "new"
    assert open_for_resume(h5, "b" * 64) == set()


def test_create_existing_non_results_file_refused(tmp_path):
    path = tmp_path / "notes.h5"
    path.write_text("hello")
    with pytest.raises(InputError, match="not an HDF5 file"):
        create_results_file(
            path, config_text="", config_sha256=SHA, seed=1, command_line="", versions={}
        )
    assert path.read_text() == "hello"


def _truncated(tmp_path):
    path = tmp_path / "truncated.h5"
    create_results_file(
        path, config_text="c" * 5000, config_sha256=SHA, seed=1, command_line="", versions={}
    )
    write_network(path, make_network())
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return path


def _text(tmp_path):
    path = tmp_path / "text.h5"
    path.write_text("this is not HDF5\n")
    return path


def _no_format(tmp_path):
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("x", data=np.arange(3))
    return path


def _wrong_format(tmp_path):
    path = tmp_path / "wrong.h5"
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "something-else"
    return path


def _future_version(tmp_path):
    path = tmp_path / "future.h5"
    create_results_file(
        path, config_text="", config_sha256=SHA, seed=1, command_line="", versions={}
    )
    with h5py.File(path, "r+") as f:
        f.attrs["format_version"] = 99
    return path


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda p: p / "missing.h5", "no such file"),
        (_text, "not an HDF5 file"),
        (_truncated, "corrupt"),
        (_no_format, "not an lmopt results file"),
        (_wrong_format, "not an lmopt results file"),
        (_future_version, "format_version 99"),
    ],
)
def test_read_bad_files(tmp_path, make, words):
    path = make(tmp_path)
    with pytest.raises(InputError) as info:
        read_results(path)
    assert words in str(info.value)
    assert str(path) in str(info.value)
    assert info.value.file == str(path)


def test_write_network_rejects_bad_input(h5, tmp_path):
    bad = make_network()
    bad.units = ["N/m"]
    with pytest.raises(ValueError, match="units"):
        write_network(h5, bad)
    with pytest.raises(InputError, match="no such file"):
        write_network(tmp_path / "nope.h5", make_network())
    assert os.listdir(h5.parent) == ["results.h5"]


# ----------------------------------------------------------------------------- ranking


def _file(path: str, nets: list[NetworkResult]) -> ResultsFile:
    return ResultsFile(
        path=path,
        format_version=1,
        lmopt_version="0.1.0",
        created_utc="2024-01-01T00:00:00+00:00",
        command_line="",
        config_sha256=SHA,
        seed=0,
        versions={},
        config_text="",
        networks={n.name: n for n in nets},
    )


@pytest.fixture
def records():
    bad = make_network("L2", 1e30, status="infeasible")
    bad.improvement_pct = float("nan")
    failed = make_network("L10", float("nan"), status="failed")
    one = _file("a.h5", [bad, make_network("L1", 0.8), failed, make_network("L4", 0.25)])
    two = _file("b.h5", [make_network("L5", 0.7), make_network("L6", 0.6)])
    return rank_records([one, two])


def test_rank_order(records):
    assert [(r["file"], r["network"], r["rank"]) for r in records] == [
        ("a.h5", "L4", 1),
        ("a.h5", "L1", 2),
        ("a.h5", "L2", None),
        ("a.h5", "L10", None),
        ("b.h5", "L6", 1),
        ("b.h5", "L5", 2),
    ]
    first = records[0]
    assert set(first) >= {
        "rank",
        "network",
        "expression",
        "cost",
        "cost_unit",
        "baseline_cost",
        "improvement_pct",
        "values",
        "units",
        "status",
        "n_evaluations",
        "file",
    }
    assert first["values"] == {"ky": 2.55e5, "cy": 1234.5, "by": 77.125}
    assert first["units"] == {"ky": "N/m", "cy": "N s/m", "by": "kg"}
    assert first["cost"] == 0.25 and first["improvement_pct"] == 75.0
    assert first["n_evaluations"] == 37 and first["status"] == "converged"


def test_json(records):
    text = format_ranking(records, "json")
    assert "NaN" not in text and "Infinity" not in text
    data = json.loads(text)
    assert data[0]["network"] == "L4" and data[0]["values"]["ky"] == 2.55e5
    assert data[2]["improvement_pct"] is None and data[2]["rank"] is None
    assert data[3]["cost"] is None
    assert len(data) == 6


def test_csv(records):
    rows = list(csv.DictReader(io.StringIO(format_ranking(records, "csv"))))
    assert len(rows) == 6
    assert list(rows[0]) == list(ranking.CSV_COLUMNS)
    assert rows[0]["file"] == "a.h5" and rows[0]["network"] == "L4" and rows[0]["rank"] == "1"
    assert float(rows[0]["cost"]) == 0.25
    values = dict(p.split("=") for p in rows[0]["values"].split(";"))
    assert {k: float(v) for k, v in values.items()} == {"ky": 2.55e5, "cy": 1234.5, "by": 77.125}
    assert rows[0]["units"] == "ky=N/m;cy=N s/m;by=kg"
    assert rows[0]["expression"] == "ky | (cy + by)"
    assert rows[2]["rank"] == "" and rows[2]["improvement_pct"] == ""
    assert rows[3]["cost"] == "" and rows[3]["status"] == "failed"
    assert rows[4]["file"] == "b.h5"


def test_markdown(records):
    text = format_ranking(records, "markdown")
    blocks = text.split("\n\n")
    assert blocks[0].startswith("### a.h5")
    assert blocks[2].startswith("### b.h5")
    table = blocks[1].splitlines()
    assert table[0].startswith("| rank | network | cost [m/s^2] |")
    cells = table[1].strip("|").split("|")
    assert cells[0] == "---:" and cells[1] == ":---"
    assert all(set(c) <= set(":-") for c in cells)
    assert len(cells) == table[0].count(" | ") + 1
    assert "| 1 | L4 | 0.25 |" in table[2]
    assert "ky \\| (cy + by)" in table[2]  # the pipe is escaped
    assert "ky=2.55e+05 N/m, cy=1234 N s/m, by=77.12 kg" in table[2]
    assert len(table) == 2 + 4


def test_table(records):
    text = format_ranking(records, "table")
    groups = text.split("\n\n")
    assert len(groups) == 2
    lines = groups[0].splitlines()
    assert lines[0] == "a.h5 (4 networks, cost: rms_accel)"
    header, rule, *rows = lines[1:]
    assert len(rows) == 4
    assert set(rule) <= {"-", " "}
    # left-aligned columns start, right-aligned ones end, where their header does
    net = header.index("network")
    cost_end = header.index("cost [m/s^2]") + len("cost [m/s^2]")
    values = header.index("values")
    for row, name, cost in zip(
        rows, ["L4", "L1", "L2", "L10"], ["0.25", "0.8", "1e+30", "-"], strict=True
    ):
        assert row[net : net + len(name)] == name
        assert row[:cost_end].endswith(" " + cost)
        assert row[values:].startswith("ky=2.55e+05 N/m, cy=1234 N s/m, by=77.12 kg")
    assert rows[0].lstrip().startswith("1 ")
    assert rows[2].lstrip().startswith("- ")
    assert groups[1].splitlines()[0].startswith("b.h5")


def test_format_unknown_and_empty():
    with pytest.raises(InputError, match="table, csv, markdown, json"):
        format_ranking([], "xml")
    assert json.loads(format_ranking([], "json")) == []
    assert format_ranking([], "csv").strip() == ",".join(ranking.CSV_COLUMNS)


def test_rank_from_file(h5):
    write_network(h5, make_network("L1", 0.9))
    write_network(h5, make_network("L3", 0.2))
    recs = rank_records([read_results(h5)])
    assert [r["network"] for r in recs] == ["L3", "L1"]
    assert recs[0]["file"] == str(h5)
    json.loads(format_ranking(recs, "json"))
