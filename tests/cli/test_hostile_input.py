"""Hostile and broken input through the command line (issue 10), one table per class.

Every case runs ``lmopt check`` and/or ``lmopt optimise`` and asserts: exit status 2 (or
the status stated), one paragraph on stderr naming the key (or file), no traceback, and no
file created or changed outside the output folder (the input files included). Hostile
configurations (names, YAML, limits) are in ``tests/config/test_limits.py``.
"""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from hostilecases import (
    assert_refused,
    base_config,
    check_and_optimise,
    setup_case,
    snapshot,
)
from support import invoke


@pytest.mark.parametrize("entry", [1e308, -1e300, 1e16])
@pytest.mark.parametrize("role", ["M0", "K0", "C0"])
def test_model_entry_overflow_is_named_not_unstable(
    tmp_path: Path, role: str, entry: float
) -> None:
    cfg = base_config()
    path = setup_case(tmp_path, cfg)
    data = dict(np.load(path.parent / "model.npz"))
    arr = data[role].copy()
    arr[0, 1] = arr[1, 0] = entry
    data[role] = arr
    np.savez(path.parent / "model.npz", **data)
    result = invoke("check", path)
    assert_refused(result, "model.npz", f"model.{role[0]}", "1e+15")
    assert "unstable" not in result.stderr and "margin" not in result.stderr


def test_pole_at_zero_is_not_stable_unless_declared() -> None:
    from lmopt.config import StabilityConfig
    from lmopt.optimisation.check import is_stable

    poles = np.array([0.0, -1.0 + 5j, -1.0 - 5j])
    assert not is_stable(poles, StabilityConfig())
    assert is_stable(poles, StabilityConfig(rigid_body_poles=1))
    # a declared rigid-body pole that a device moved away from 0 is still tested
    moved = np.array([0.3, -1.0 + 5j, -1.0 - 5j])
    assert not is_stable(moved, StabilityConfig(rigid_body_poles=1))
    # a double pole at 0 (free undamped body) needs 2
    double = np.array([0.0, 0.0, -2.0])
    assert not is_stable(double, StabilityConfig(rigid_body_poles=1))
    assert is_stable(double, StabilityConfig(rigid_body_poles=2))


def test_free_body_needs_rigid_body_poles(tmp_path: Path) -> None:
    """Mass 2 free (k3 removed, device alone on it): poles at 0 fail unless declared."""
    cfg = base_config()
    path = setup_case(tmp_path, cfg)
    data = dict(np.load(path.parent / "model.npz"))
    M, K, C = data["M0"], data["K0"].copy(), data["C0"].copy()
    # one rigid body: both masses unrestrained (no spring to ground), device between them
    K[:] = 0.0
    C[:] = 0.0
    data["K0"], data["C0"] = K, C
    np.savez(path.parent / "model.npz", **data)
    # the whole system translates freely: a double pole at 0 (M q'' = 0 for the sum)
    w = np.linalg.eigvals(np.linalg.solve(M, K))
    assert np.allclose(w, 0.0)
    # check is the dry run of optimise: both refuse the unstable baseline
    assert_refused(invoke("check", path), "baseline", "unstable")
    out = tmp_path / "work" / "out"
    assert_refused(invoke("optimise", path, "-o", out, "-j", "1"), "baseline", "unstable")
    cfg["stability"] = {"rigid_body_poles": 2}
    # a free body's displacement has no finite variance, and the Lyapunov solve of an h2
    # cost needs A without poles at 0: the cost is the frequency-domain RMS of the device
    # deflection, which the rigid-body translation does not reach
    cfg["outputs"].append({"name": "deflection", "kind": "device_deflection", "device": 1})
    cfg["optimisation"]["cost"] = {
        "type": "psd_rms",
        "outputs": ["deflection"],
        "inputs": {"Fs1": 1.0},
    }
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    result = invoke("check", path)
    assert result.exit_code == 0, result.output + result.stderr
    assert "stable: yes" in result.output


# ---------------------------------------------------------------------------- class 5
@pytest.mark.parametrize(
    "matrix, phrases",
    [
        ([[1250.0, 10.0], [0.0, 3000.0]], ("model.M", "not symmetric", "M[1,2]")),
        ([[1250.0, 0.0], [0.0, -3000.0]], ("model.M", "not positive definite", "-3000")),
        ([[1.0, 2.0], [2.0, 1.0]], ("model.M", "not positive definite", "-1")),
        ([[1250.0, 0.0], [0.0, 0.0]], ("model.M", "singular")),
    ],
)
def test_mass_matrix_must_be_spd(tmp_path: Path, matrix, phrases) -> None:
    cfg = base_config()
    path = setup_case(tmp_path, cfg)
    data = dict(np.load(path.parent / "model.npz"))
    data["M0"] = np.array(matrix)
    np.savez(path.parent / "model.npz", **data)
    check_and_optimise(tmp_path, cfg, *phrases)


def test_general_mass_matrix_is_an_option(tmp_path: Path) -> None:
    cfg = base_config()
    cfg["model"]["mass_matrix"] = "general"
    path = setup_case(tmp_path, cfg)
    data = dict(np.load(path.parent / "model.npz"))
    data["M0"] = np.array([[1250.0, 10.0], [0.0, 3000.0]])
    np.savez(path.parent / "model.npz", **data)
    result = invoke("check", path)
    assert result.exit_code == 0, result.output + result.stderr
    cfg["model"]["mass_matrix"] = "lumped"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    assert_refused(invoke("check", path), "model.mass_matrix", "general")


# ---------------------------------------------------------------------------- class 7
def _mount(target: Path, *options: str) -> bool:
    """Mount a small tmpfs at ``target`` (root only); False when not permitted."""
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    target.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", ",".join(options), "tmpfs", str(target)],
        capture_output=True,
    )
    return done.returncode == 0


def _umount(target: Path) -> None:
    subprocess.run(["umount", str(target)], capture_output=True)


@pytest.fixture
def small_disk(tmp_path: Path):
    """A 320 KiB tmpfs (root only; skipped when mounting is not permitted)."""
    disk = tmp_path / "disk"
    if not _mount(disk, "size=320k"):
        pytest.skip("needs root and tmpfs mounts")
    yield disk
    _umount(disk)


def _fill(disk: Path, keep_bytes: int) -> None:
    """Fill ``disk`` until about ``keep_bytes`` are free."""
    st = os.statvfs(disk)
    free = st.f_bavail * st.f_frsize
    with open(disk / "filler", "wb") as f:
        f.write(b"\0" * max(free - keep_bytes, 0))


@pytest.mark.parametrize("fault", ["read-only", "full"])
def test_output_folder_fault_at_start(tmp_path: Path, small_disk: Path, fault: str) -> None:
    path = setup_case(tmp_path, base_config())
    out = small_disk / "out"
    if fault == "full":
        _fill(small_disk, 0)
    else:
        assert subprocess.run(["mount", "-o", "remount,ro", str(small_disk)]).returncode == 0
    before = snapshot(tmp_path, small_disk)
    result = invoke("optimise", path, "-o", out, "-j", "1", "--quick")
    reason = "read-only" if fault == "read-only" else "disk is full"
    assert_refused(result, str(out), "--output-dir", reason, "Nothing was written")
    assert snapshot(tmp_path, small_disk) == before
    assert not (out / "test.h5").exists()


def test_full_disk_midway_keeps_finished_networks(
    tmp_path: Path, small_disk: Path, monkeypatch
) -> None:
    """Room for the file and one network but not two: exit 1, the first network kept."""
    from lmopt.io import results_store

    cfg = base_config()
    path = setup_case(tmp_path, cfg)
    # the sizes of the empty file (s0) and of each network's part file, measured off the tmpfs
    sizes: list[int] = []
    real = results_store.ResultsWriter.add

    def measure(self, r):
        if not sizes:
            sizes.append(Path(self.path).stat().st_size)
        target = real(self, r)
        sizes.append(Path(target).stat().st_size)
        return target

    monkeypatch.setattr(results_store.ResultsWriter, "add", measure)
    assert invoke("optimise", path, "-o", tmp_path / "ref", "-j", "1", "--quick").exit_code == 0
    monkeypatch.setattr(results_store.ResultsWriter, "add", real)
    s0, p1, p2 = sizes[0], sizes[1], sizes[2]
    # each finished network is one part file beside the results file: room for the
    # file, the first part and half of the second
    out = small_disk / "out"
    out.mkdir()
    _fill(small_disk, max(s0 + p1 + p2 // 2, 2 * 65536))
    result = invoke("optimise", path, "-o", out, "-j", "1", "--quick")
    assert "Traceback" not in result.output + result.stderr, result.stderr
    assert result.exit_code == 1, result.output + result.stderr
    assert "disk is full" in result.stderr and "kept" in result.stderr
    (small_disk / "filler").unlink()
    shown = invoke("compare", out / "test.h5")
    assert shown.exit_code == 0, shown.stderr
    assert "L1" in shown.output and "L2" not in shown.output


@pytest.mark.slow
def test_full_disk_in_a_real_process_at_every_fill_level(tmp_path: Path, small_disk: Path) -> None:
    """``lmopt optimise`` as its own process on a disk that fills up at any point of the
    run: the exit status is 0, 1 or 2 (never a crash: HDF5 handles of a failed write
    crashed the interpreter at exit, status -11, and a failed flush escaped as a
    RuntimeError traceback), one error paragraph, and what was kept still reads."""
    import sys

    path = setup_case(tmp_path, base_config())
    seen = set()
    for keep in range(20_000, 260_000, 30_000):
        (small_disk / "filler").unlink(missing_ok=True)
        out = small_disk / f"out{keep}"
        _fill(small_disk, keep)
        done = subprocess.run(
            [sys.executable, "-c", "from lmopt.cli.main import main; main()", "optimise",
             str(path), "-o", str(out), "-j", "1", "--quick"],
            capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        seen.add(done.returncode)
        assert done.returncode in (0, 1, 2), (keep, done.returncode, done.stderr[-3000:])
        assert "Traceback" not in done.stderr, (keep, done.stderr[-3000:])
        errors = [ln for ln in done.stderr.splitlines() if ln.startswith("lmopt: error:")]
        assert len(errors) == (done.returncode != 0), (keep, done.stderr[-3000:])
        (small_disk / "filler").unlink()
        if (out / "test.h5").exists():
            shown = invoke("compare", out / "test.h5")
            assert shown.exit_code in (0, 1), (keep, shown.stderr)
        shutil.rmtree(out, ignore_errors=True)
    assert {1, 2} <= seen, seen  # the disk filled before the run and in the middle of it


def test_read_only_midway_keeps_finished_networks(tmp_path: Path, monkeypatch) -> None:
    """A write failing after the first network (EROFS): exit 1, one paragraph, L1 kept."""
    from lmopt.io import results, results_store

    real = results_store.ResultsWriter.add
    calls = []

    def flaky(self, result):
        calls.append(result.name)
        if len(calls) > 1:
            raise OSError(errno.EROFS, "Read-only file system", str(self.path))
        return real(self, result)

    monkeypatch.setattr(results_store.ResultsWriter, "add", flaky)
    path = setup_case(tmp_path, base_config())
    out = tmp_path / "out"
    result = invoke("optimise", path, "-o", out, "-j", "1", "--quick")
    assert "Traceback" not in result.output + result.stderr
    assert result.exit_code == 1, result.output + result.stderr
    (err,) = [line for line in result.stderr.splitlines() if line.startswith("lmopt: error:")]
    assert "read-only" in err and "kept" in err and str(out) in err
    monkeypatch.setattr(results_store.ResultsWriter, "add", real)
    kept = results.read_results(out / "test.h5")
    assert list(kept.networks) == ["L1"]


# ---------------------------------------------------------------------------- class 8
@pytest.fixture(scope="module")
def results_file(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("results")
    path = setup_case(tmp, base_config())
    result = invoke("optimise", path, "-o", tmp / "out", "-j", "1", "--quick")
    assert result.exit_code == 0, result.stderr
    return tmp / "out" / "test.h5"


def _address(path: Path, name: str) -> int:
    with h5py.File(path, "r") as f:
        return int(h5py.h5o.get_info(f[name].id).addr)


@pytest.mark.parametrize(
    "target, phrases",
    [
        # damage in L1's large groups takes 5-16 s to locate: run with the slow tests
        pytest.param("networks/L1", ("network L1", "networks/L1"), marks=pytest.mark.slow),
        ("networks/L2", ("network L2", "networks/L2")),
        pytest.param("networks/L1/history", ("network L1",), marks=pytest.mark.slow),
        ("networks/L2/stages", ("network L2",)),
        ("networks", ("corrupt",)),
        ("middle", ("corrupt",)),
    ],
)
def test_corrupt_results_file(tmp_path: Path, results_file: Path, target: str, phrases) -> None:
    bad = tmp_path / "bad.h5"
    shutil.copy(results_file, bad)
    if target == "middle":  # the first 4 KiB block past the middle that h5py detects
        size = bad.stat().st_size
        offsets = [size // 2 + k * 4096 for k in range(-8, 8)]
    else:
        offsets = [_address(results_file, target)]
    found = False
    for offset in offsets:
        shutil.copy(results_file, bad)
        with open(bad, "r+b") as f:
            f.seek(offset)
            f.write(np.random.default_rng(offset).bytes(4096))
        result = invoke("compare", bad)
        assert "Traceback" not in result.output + result.stderr
        assert "(no networks)" not in result.output
        # the file's checksum catches every overwrite, wherever it lands (lmopt.io.integrity)
        assert_refused(result, "bad.h5", *phrases)
        found = True
    assert found


# ---------------------------------------------------------------------------- class 11
def test_track_refuses_to_overwrite(tmp_path: Path) -> None:
    out = tmp_path / "track.csv"
    args = ("track", out, "--length", "200", "--dx", "0.5", "--wavelengths", "2", "50")
    assert invoke(*args).exit_code == 0
    first = out.read_bytes()
    assert_refused(invoke(*args, "--seed", "3"), "track.csv", "--overwrite")
    assert out.read_bytes() == first
    again = invoke(*args, "--seed", "3", "--overwrite")
    assert again.exit_code == 0 and out.read_bytes() != first


@pytest.mark.parametrize("header", ["f_hz,psd\n", "f_hz, psd\n", "# comment\nfreq,S\n", ""])
def test_psd_table_accepts_one_header_line(tmp_path: Path, header: str) -> None:
    cfg = base_config()
    cfg["optimisation"]["cost"] = {
        "type": "psd_rms",
        "outputs": ["x1"],
        "inputs": {"Fs1": {"table": "psd.csv"}},
        "f_min_hz": 0.5,
        "f_max_hz": 20.0,
        "n_frequencies": 64,
    }
    path = setup_case(tmp_path, cfg)
    (path.parent / "psd.csv").write_text(header + "0.1,2.0\n1.0,2.0\n100.0,2.0\n")
    result = invoke("optimise", path, "-o", tmp_path / "out", "-j", "1", "--quick", "--json")
    assert result.exit_code == 0, result.stderr
    # a flat 2 N^2/Hz table and the constant 2 give the same cost
    cfg["optimisation"]["cost"]["inputs"] = {"Fs1": 2.0}
    path2 = setup_case(tmp_path, cfg, "const.yaml")
    cfg2 = yaml.safe_load(path2.read_text())
    cfg2["name"] = "const"
    path2.write_text(yaml.safe_dump(cfg2))
    result2 = invoke("optimise", path2, "-o", tmp_path / "out", "-j", "1", "--quick", "--json")
    assert result2.exit_code == 0, result2.stderr
    import json

    a = json.loads(result.stdout)["runs"][0]["networks"]
    b = json.loads(result2.stdout)["runs"][0]["networks"]
    for x, y in zip(a, b, strict=True):
        assert x["baseline_cost"] == pytest.approx(y["baseline_cost"], rel=1e-9)


def test_two_header_lines_are_refused(tmp_path: Path) -> None:
    cfg = base_config()
    cfg["optimisation"]["cost"] = {
        "type": "psd_rms",
        "outputs": ["x1"],
        "inputs": {"Fs1": {"table": "psd.csv"}},
    }
    path = setup_case(tmp_path, cfg)
    (path.parent / "psd.csv").write_text("f_hz,psd\nHz,N2/Hz\n0.1,2\n200,2\n")
    assert_refused(invoke("check", path), "psd.csv", "line 2")


@pytest.mark.parametrize("fmt", ["table", "csv", "markdown", "json"])
def test_compare_output_ends_in_newline(results_file: Path, fmt: str) -> None:
    result = invoke("compare", results_file, "--format", fmt)
    assert result.exit_code == 0
    assert result.output.endswith("\n") and not result.output.endswith("\n\n")


@pytest.mark.parametrize(
    "command",
    [
        "check",
        "networks",
        "optimise",
        "compare",
        "ceiling",
        "example",
        "locate",
        "track",
        "report",
        "plot",
        "export",
    ],
)
def test_help_lists_exit_codes(command: str) -> None:
    result = invoke(command, "--help")
    assert result.exit_code == 0
    text = " ".join(result.output.split())
    for phrase in ("0 success", "1 some network failed", "2 bad input", "130 interrupted"):
        assert phrase in text, (command, phrase)


def test_locate_help_and_default_rank_tol() -> None:
    from lmopt.config.schema import LocationConfig
    from lmopt.dynamics.location import DEFAULT_RANK_TOL

    text = " ".join(invoke("locate", "--help").output.split())
    assert "--rank-tol FLOAT RANGE Relative tolerance for the rank of Lm" in text
    assert "--decomposition [eig|svd] How Lm is split" in text
    assert f"default: {DEFAULT_RANK_TOL:g}" in text
    assert LocationConfig.rank_tol == DEFAULT_RANK_TOL


@pytest.mark.parametrize(
    "option, value", [("-j", "5000"), ("--pareto", "1000000"), ("--pareto", "1")]
)
def test_command_line_counts_are_limited(tmp_path: Path, option: str, value: str) -> None:
    path = setup_case(tmp_path, base_config())
    out = tmp_path / "out"
    result = invoke("optimise", path, "-o", out, option, value)
    assert result.exit_code == 2 and "Traceback" not in result.output + result.stderr
    assert "is not in the range" in result.stderr
    assert not out.exists()
