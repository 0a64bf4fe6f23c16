"""Damage is always named (lmopt.io.integrity): checksums written, verified, refused, salvaged.

The header's CRC-32 is checked against zlib over the file's bytes, the manifests against
values read back independently with h5py; every damaged file is refused (exit 2) or
salvaged (exit 1) with the file, the network and the dataset or attribute named, and a
salvaged network equals the same network read from the undamaged file.
"""

from __future__ import annotations

import csv
import io
import logging
import os
import shutil
import zlib
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from support import ROOT, invoke
from test_results import SHA, VERSIONS, assert_same, make_network

from lmopt.errors import InputError
from lmopt.io import integrity
from lmopt.io.results import parts_folder, read_results
from lmopt.io.results_store import ResultsWriter, create_results_file

NETWORKS = ["L1", "L3", "L4"]


@pytest.fixture(scope="module")
def real(tmp_path_factory) -> Path:
    """A results file written by `lmopt optimise --quick` (two-mass, three networks)."""
    tmp = tmp_path_factory.mktemp("real")
    data = yaml.safe_load((ROOT / "configs" / "two_mass.yaml").read_text())
    data["networks"] = NETWORKS
    shutil.copytree(ROOT / "configs" / "two_mass", tmp / "two_mass")
    cfg = tmp / "two_mass.yaml"
    cfg.write_text(yaml.safe_dump(data, sort_keys=False))
    r = invoke("optimise", cfg, "-o", tmp / "out", "-j", "1", "--quick")
    assert r.exit_code == 0, r.stderr
    return tmp / "out" / "two_mass.h5"


@pytest.fixture
def copy(real, tmp_path) -> Path:
    path = tmp_path / "damaged.h5"
    shutil.copy(real, path)
    return path


def _header(path: Path) -> dict[str, str]:
    head = path.read_bytes()[: integrity.HEADER_SIZE].rstrip(b"\0").decode("ascii")
    lines = head.splitlines()
    assert lines[0] == "lmopt-checksums 1"
    return dict(line.split(" ", 1) for line in lines[1:])


# ----------------------------------------------------------------------------- writing


def test_header_holds_the_crc_of_the_bytes_after_it(real):
    data = real.read_bytes()
    fields = _header(real)
    body = data[integrity.HEADER_SIZE :]
    assert int(fields["crc32"], 16) == zlib.crc32(body)
    assert int(fields["length"]) == len(body)
    assert body[:8] == b"\x89HDF\r\n\x1a\n"  # the superblock right after the user block
    with h5py.File(real, "r") as f:
        assert f.userblock_size == integrity.HEADER_SIZE
    assert integrity.check_file(real).status == "verified"


def test_manifest_covers_every_dataset_and_attribute(real):
    with h5py.File(real, "r") as f:
        g = f["networks/L4"]
        stored = __import__("json").loads(g.attrs[integrity.MANIFEST_ATTR])["crc32"]
        datasets, attributes = [], [f"@{a}" for a in g.attrs if a != integrity.MANIFEST_ATTR]
        g.visititems(
            lambda n, o: (
                datasets.append(n)
                if isinstance(o, h5py.Dataset)
                else attributes.extend(f"{n}@{a}" for a in o.attrs)
            )
        )
        assert set(stored) == set(datasets) | set(attributes)
        assert {"best_values", "history/values", "extra/flags", "@best_cost", "@summary"} <= set(
            stored
        )
        # one entry recomputed by hand: best_cost, a float64 attribute
        value = np.asarray(g.attrs["best_cost"])
        expected = zlib.crc32(b"a" + f"{value.dtype.str}()".encode() + value.tobytes())
        assert stored["@best_cost"] == f"{expected:08x}"
        assert integrity.verify(g) == []
        assert integrity.verify(f, root=True) == []
        assert integrity.verify_dataset(f["summary_index"]) is True


# ----------------------------------------------------------------------------- the issue's cases


def _overwrite_middle(path: Path) -> None:
    size = path.stat().st_size
    with open(path, "r+b") as f:
        f.seek(size // 2)
        f.write(np.random.default_rng(4).bytes(4096))


def _best_cost_string(path: Path) -> None:
    with h5py.File(path, "r+") as f:
        f["networks/L3"].attrs["best_cost"] = "0.1"


def _best_values_deleted(path: Path) -> None:
    with h5py.File(path, "r+") as f:
        del f["networks/L4/best_values"]


@pytest.mark.parametrize(
    ("damage", "network", "item"),
    [
        (_overwrite_middle, None, None),
        (_best_cost_string, "L3", "attribute best_cost does not match its checksum"),
        (_best_values_deleted, "L4", "dataset best_values is missing"),
    ],
)
def test_issue_cases_refused_then_salvaged(real, copy, damage, network, item):
    damage(copy)
    for command in ("compare", "report", "export"):
        args = {
            "compare": ("compare", copy),
            "report": ("report", copy, "-o", copy.with_suffix(".html")),
            "export": ("export", copy, "L1", "-o", copy.with_suffix(".json")),
        }[command]
        refused = invoke(*args)
        assert refused.exit_code == 2, (command, refused.stderr)
        assert "Traceback" not in refused.stderr
        assert str(copy) in refused.stderr and "damaged" in refused.stderr
        if network is not None:
            assert f"network {network} (networks/{network}): {item}" in refused.stderr
        assert not refused.stdout
    with pytest.raises(InputError, match="damaged"):
        read_results(copy)
    salvaged = invoke("compare", copy, "--salvage", "--format", "csv")
    assert salvaged.exit_code == 1, salvaged.stderr
    assert "damaged, left out" in salvaged.stderr
    full, part = read_results(real), read_results(copy, salvage=True)
    assert part.checksums == "damaged" and part.damage
    lost = set(NETWORKS) - set(part.networks)
    if network is not None:
        assert lost == {network}
        assert all(f"network {network}" in line for line in part.damage)
    rows = list(csv.DictReader(io.StringIO(salvaged.stdout)))
    assert {r["network"] for r in rows} == set(part.networks)
    for name, net in part.networks.items():  # what is read is what was written
        assert_same(net, full.networks[name], name)
    html = copy.with_suffix(".html")
    r = invoke("report", copy, "-o", html, "--salvage")
    assert r.exit_code == 1 and html.exists() and "damaged, left out" in r.stderr, r.stderr
    if lost:
        gone = sorted(lost)[0]
        r = invoke("export", copy, gone, "-o", copy.with_suffix(".json"), "--salvage")
        assert r.exit_code == 2 and f"network {gone} is damaged" in r.stderr
        keep = sorted(part.networks)[0]
        r = invoke("export", copy, keep, "-o", copy.with_suffix(".json"), "--salvage")
        assert r.exit_code == 1 and copy.with_suffix(".json").exists(), r.stderr


@pytest.mark.parametrize(
    "count", [12, pytest.param(50, marks=pytest.mark.slow)], ids=["12-offsets", "50-offsets"]
)
def test_random_damage_is_never_read_silently(real, tmp_path, count):
    data = real.read_bytes()
    full = read_results(real)
    rng = np.random.default_rng(26 + count)
    offsets = sorted(rng.integers(0, len(data), count))
    salvaged_some = 0
    for k, offset in enumerate(offsets):
        path = tmp_path / f"d{k}.h5"
        n = int(rng.integers(1, 65))
        bad = bytearray(data)
        noise = rng.bytes(n)
        bad[offset : offset + n] = noise
        if bytes(bad) == data:  # the noise equals what was there: no damage
            continue
        path.write_bytes(bytes(bad))
        for summary in (False, True):
            with pytest.raises(InputError) as err:
                read_results(path, summary=summary)
            assert str(path) in str(err.value), (offset, str(err.value))
        try:
            part = read_results(path, salvage=True)
        except InputError as exc:  # nothing could be salvaged (e.g. the superblock hit)
            assert str(path) in str(exc)
            continue
        assert part.checksums == "damaged" and part.damage, offset
        assert all(str(path) in line for line in part.damage)
        for name, net in part.networks.items():
            assert_same(net, full.networks[name], f"{name} at offset {offset}")
        salvaged_some += 1
    assert salvaged_some >= count // 2  # most damage leaves the other networks readable


def test_resume_refuses_a_damaged_file(real, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    shutil.copy(real, out / "two_mass.h5")
    _best_cost_string(out / "two_mass.h5")
    data = yaml.safe_load((ROOT / "configs" / "two_mass.yaml").read_text())
    data["networks"] = NETWORKS
    shutil.copytree(ROOT / "configs" / "two_mass", tmp_path / "two_mass")
    cfg = tmp_path / "two_mass.yaml"
    cfg.write_text(yaml.safe_dump(data, sort_keys=False))
    before = (out / "two_mass.h5").read_bytes()
    r = invoke("optimise", cfg, "-o", out, "--resume", "--quick")
    assert r.exit_code == 2, r.stderr
    assert "network L3 (networks/L3): attribute best_cost" in r.stderr
    assert (out / "two_mass.h5").read_bytes() == before  # left as it was


# ----------------------------------------------------------------------------- parts, old files


def _new(path: Path) -> None:
    create_results_file(
        path, config_text="x: 1\n", config_sha256=SHA, seed=1, command_line="", versions=VERSIONS
    )


def test_damaged_part_is_named_kept_and_salvaged(tmp_path):
    path = tmp_path / "r.h5"
    _new(path)
    writer = ResultsWriter(path, SHA)
    parts = {name: writer.add(make_network(name, 0.5, seed=i)) for i, name in enumerate("AB")}
    with open(parts["B"], "r+b") as f:
        f.seek(os.path.getsize(parts["B"]) - 100)
        f.write(b"\xff" * 8)
    with pytest.raises(InputError, match=r"network B \(networks/B\)|part file") as err:
        read_results(path)
    assert parts["B"] in str(err.value)
    part = read_results(path, salvage=True)
    assert list(part.networks) == ["A"] and parts["B"] in part.damage[0]
    with pytest.raises(InputError, match="is damaged"):
        writer.merge()  # never copied under a new checksum
    assert os.path.exists(parts["B"])
    # a part file HDF5 cannot open at all is damage too, when lmopt named it
    with open(parts["A"], "wb") as f:
        f.write(b"garbage")
    with pytest.raises(InputError, match="cannot be opened"):
        read_results(path)
    # a file of another name in the folder is not lmopt's: ignored, as before
    os.unlink(parts["A"])
    os.unlink(parts["B"])
    Path(parts_folder(path), "notes.h5").write_bytes(b"not hdf5")
    assert read_results(path).networks == {}


def test_file_of_an_older_lmopt_reads_with_a_warning(tmp_path, caplog):
    path = tmp_path / "old.h5"
    _new(path)
    ResultsWriter(path, SHA).add(make_network("L1", 0.5))
    ResultsWriter(path, SHA).merge()
    expected = read_results(path)
    path.write_bytes(path.read_bytes()[integrity.HEADER_SIZE :])  # as an older lmopt wrote it
    assert integrity.check_file(path).status == "absent"
    with caplog.at_level(logging.WARNING, logger="lmopt"):
        old = read_results(path)
    assert old.checksums == "absent"
    assert "no checksums: written by an older lmopt" in caplog.text
    assert_same(old.networks["L1"], expected.networks["L1"])
    r = invoke("compare", path)
    assert r.exit_code == 0 and "L1" in r.stdout
    # a damaged header is damage, not an old file: the superblock is still at 512
    path.write_bytes(b"\0" * integrity.HEADER_SIZE + path.read_bytes())
    assert integrity.check_file(path).status == "damaged"
    with pytest.raises(InputError, match="checksum header"):
        read_results(path)


def test_truncated_and_extended_files_are_named(real, copy):
    copy.write_bytes(real.read_bytes() + b"\0" * 10)
    assert "extended" in integrity.check_file(copy).problem
    with pytest.raises(InputError, match="truncated or extended"):
        read_results(copy)


# ----------------------------------------------------------------------------- additions


def _with_nonlinear(real: Path, path: Path) -> dict[str, dict[str, float]]:
    """``real`` copied to ``path`` with a made-up ``/nonlinear`` of L1 and L3 at their optima."""
    from support import fake_check

    from lmopt.io.nonlinear_results import write_nonlinear

    shutil.copy(real, path)
    full = read_results(path)
    values = {
        n: dict(
            zip(
                full.networks[n].element_names,
                map(float, full.networks[n].best_values),
                strict=True,
            )
        )
        for n in ("L1", "L3")
    }
    checks = [fake_check("baseline", values["L1"], network="L1", comfort=0.12)]
    checks += [fake_check(n, v, comfort=0.1 + 0.01 * i) for i, (n, v) in enumerate(values.items())]
    ranking = {"linear_order": ["L1", "L3", "baseline"], "order_changes": False}
    write_nonlinear(path, checks, ranking, {"creep_law": "polach", "config_sha256": SHA})
    return values


def test_nonlinear_group_is_checksummed_and_damage_in_it_is_named(real, tmp_path):
    path = tmp_path / "checked.h5"
    _with_nonlinear(real, path)
    assert read_results(path).checksums == "verified"
    with h5py.File(path, "r") as f:
        assert integrity.verify(f["nonlinear"]) == []
        stored = __import__("json").loads(f["nonlinear"].attrs[integrity.MANIFEST_ATTR])
        assert "designs/L3/step/linear" in stored["crc32"]
        ds = f["nonlinear/designs/L3/step/linear"]
        offset, expected = ds.id.get_offset(), ds[()].tobytes()
    data = bytearray(path.read_bytes())
    start = offset  # the dataset's bytes where HDF5 says they are (the header included)
    assert bytes(data[start : start + len(expected)]) == expected
    ok = invoke("compare", path)
    assert ok.exit_code == 0, ok.stderr
    assert "nonlinear crit. [m/s]" in ok.stdout and "nonlinear check:" in ok.stdout
    data[start + 3] ^= 0x40
    path.write_bytes(bytes(data))
    with pytest.raises(InputError) as e:
        read_results(path)
    named = "the nonlinear check (/nonlinear): dataset designs/L3/step/linear does not match"
    assert named in e.value.paragraph()
    refused = invoke("compare", path)
    assert refused.exit_code == 2 and named in refused.stderr, refused.stderr
    salvaged = invoke("compare", path, "--salvage", "--format", "json")
    assert salvaged.exit_code == 1, salvaged.stderr
    rows = __import__("json").loads(salvaged.stdout)["networks"]
    assert {r["network"] for r in rows} == set(NETWORKS)  # the networks are intact
    assert not any("nonlinear_comfort" in r for r in rows)  # the damaged check is not read


def test_ceiling_group_carries_a_manifest(real, tmp_path):
    from lmopt.io.ceiling_results import CeilingRecord, write_ceiling

    path = tmp_path / "ceiling.h5"
    shutil.copy(real, path)
    rec = CeilingRecord(
        degree=0,
        device_order=0,
        total_degree=0,
        family="",
        cost=0.1,
        cost_name="J",
        cost_unit="m",
        feasible=True,
        k_y=1e5,
        k_y_fixed=False,
        passive=True,
        certificate="",
        passivity_reason="",
        n_evaluations=1,
        wall_s=0.1,
        num=np.array([1e5]),
        den=np.array([1.0]),
        expression="k",
        element_names=["k"],
        element_types=["spring"],
        element_values=np.array([1e5]),
        realisation_error=0.0,
    )
    write_ceiling(path, rec)
    with h5py.File(path, "r") as f:
        assert integrity.verify(f["ceiling"]) == []


def test_a_check_at_other_values_is_flagged_stale_not_shown(real, tmp_path):
    from support import fake_check

    from lmopt.io.nonlinear_results import write_nonlinear

    path = tmp_path / "stale.h5"
    values = _with_nonlinear(real, path)
    moved = {k: 1.5 * v for k, v in values["L3"].items()}  # L3 optimised again since
    checks = [fake_check("L1", values["L1"]), fake_check("L3", moved)]
    write_nonlinear(path, checks, {"order_changes": False}, {"creep_law": "polach"})
    r = invoke("compare", path, "--format", "json")
    assert r.exit_code == 0, r.stderr
    rows = {x["network"]: x for x in __import__("json").loads(r.stdout)["networks"]}
    assert rows["L1"]["nonlinear_critical_speed_m_s"] == 60.0
    assert "nonlinear_critical_speed_m_s" not in rows["L3"]
    assert "nonlinear_stale" in [f["flag"] for f in rows["L3"]["flags"]]
    assert "nonlinear_stale" not in [f["flag"] for f in rows["L1"]["flags"]]
