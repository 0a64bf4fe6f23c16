"""``lmopt optimise`` and ``lmopt compare`` through the command line.

Process-level behaviour (``--jobs``, a crash, Ctrl-C, exit codes) runs ``python -m lmopt.cli``
in a subprocess; the rest uses click's CliRunner in-process. Every run works on a copy of
``configs/two_mass.yaml`` (and ``two_mass/model.npz`` next to it) in ``tmp_path`` with small
budgets, so the whole file stays well under a minute and a half on two cores.

Exit status: 0 every network converged or spent its budget; 1 some network failed or is
infeasible (the others are written); 2 bad input (one paragraph, no traceback); 130
interrupted.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from support import cli_runner

from lmopt.cli.main import main
from lmopt.errors import InputError
from lmopt.io.results import read_results

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "two_mass.yaml"
MODEL = ROOT / "configs" / "two_mass" / "model.npz"
ALL = ["L1", "L2", "L3", "L4", "L5", "L6"]
FINISHED = ("converged", "budget")


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------


def write_config(
    folder: Path,
    *,
    filename: str = "two_mass.yaml",
    name: str | None = None,
    networks: list | None = None,
    global_: dict | str | None = None,
    local: dict | str | None = None,
    seed: int | None = None,
    edit=None,
) -> Path:
    """A copy of the two-mass config in ``folder`` (model at ``two_mass/model.npz``).

    With no changes the file is copied verbatim; otherwise it is loaded, changed and dumped.
    """
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "two_mass").mkdir(exist_ok=True)
    if not (folder / "two_mass" / "model.npz").exists():
        shutil.copy(MODEL, folder / "two_mass" / "model.npz")
    path = folder / filename
    changes = (name, networks, global_, local, seed, edit)
    if all(c is None for c in changes):
        shutil.copy(CONFIG, path)
        return path
    data = yaml.safe_load(CONFIG.read_text())
    if name is not None:
        data["name"] = name
    if networks is not None:
        data["networks"] = networks
    if global_ is not None:
        data["optimisation"]["global"] = global_
    if local is not None:
        data["optimisation"]["local"] = local
    if seed is not None:
        data["optimisation"]["seed"] = seed
    if edit is not None:
        edit(data)
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def stage(algorithm: str, evals: int, time_s: float = 60.0) -> dict:
    return {"algorithm": algorithm, "max_evaluations": evals, "max_time_s": time_s}


def cli(*args):
    """Run lmopt in-process."""
    return cli_runner().invoke(main, [str(a) for a in args])


def lmopt_proc(*args, cwd: Path, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """Run lmopt in a subprocess."""
    return subprocess.run(
        [sys.executable, "-m", "lmopt.cli", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def _default_sigint() -> None:
    # a background job may inherit SIGINT ignored; Python then installs no Ctrl-C handler
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_proc(*args, cwd: Path) -> subprocess.Popen:
    """Start lmopt in a subprocess of its own process group (as a shell job would be)."""
    return subprocess.Popen(
        [sys.executable, "-m", "lmopt.cli", *map(str, args)],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=_default_sigint,
    )


def try_read(path: Path):
    try:
        return read_results(path)
    except (InputError, OSError):
        return None


def wait_for_networks(proc: subprocess.Popen, path: Path, n: int, timeout: float = 40.0):
    """Poll the results file until at least ``n`` networks are complete."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if path.exists():
            r = try_read(path)
            if r is not None and len(r.networks) >= n:
                return r
        if proc.poll() is not None:
            _out, err = proc.communicate()
            pytest.fail(f"lmopt ended (status {proc.returncode}) before the kill:\n{err}")
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate()
    pytest.fail(f"no complete network in {path} after {timeout} s")


def assert_intact(net) -> None:
    """A network read back has arrays of consistent shapes and a finished status."""
    n_el = len(net.element_names)
    assert net.status in FINISHED
    assert len(net.units) == n_el
    assert net.best_values.shape == (n_el,)
    assert net.lower.shape == net.upper.shape == (n_el,)
    assert net.history_values.shape == (net.n_evaluations, n_el)
    assert net.history_cost.shape == (net.n_evaluations,)
    assert net.history_feasible.shape == (net.n_evaluations,)
    assert net.n_evaluations > 0
    assert np.isfinite(net.best_cost)
    assert net.best_cost == pytest.approx(float(np.min(net.history_cost)), rel=0, abs=0)


def assert_input_error(result, *fragments: str) -> None:
    """Exit 2, one paragraph on stderr containing the fragments, no traceback."""
    stderr = result.stderr
    assert result.exit_code == 2, (result.output, result.exception)
    assert isinstance(result.exception, SystemExit)
    assert "Traceback" not in stderr
    assert stderr.startswith("lmopt: error: ")
    assert len(stderr.strip().splitlines()) == 1, stderr
    for frag in fragments:
        assert frag in stderr, (frag, stderr)


def slow_config(
    folder: Path, networks=("L1", "L2", "L3"), population: int = 0, warm_start: bool = True
) -> Path:
    """Budgets large enough that each network takes one to two seconds.

    With ``warm_start=False`` every network is queued at once (L2 and L3 contain L1:
    with warm starts they wait for it, then run side by side and finish together).
    """

    def edit(data):
        data["optimisation"]["warm_start"] = warm_start

    return write_config(
        folder,
        networks=list(networks),
        global_={**stage("GN_CRS2_LM", 3000, 5.0), "population": population},
        local=stage("LN_BOBYQA", 400, 5.0),
        edit=edit,
    )


# ---------------------------------------------------------------------------------------------
# a quick run shared by the summary and compare tests
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("quick")
    config = write_config(folder)
    out = folder / "results"
    result = cli("optimise", config, "-o", out, "-j", "1", "--quick", "--json")
    assert result.exit_code == 0, (result.output, result.exception)
    return json.loads(result.stdout), out / "two_mass.h5", folder


# ---------------------------------------------------------------------------------------------
# 1. reproducibility
# ---------------------------------------------------------------------------------------------


def _assert_same_results(a, b) -> None:
    assert set(a.networks) == set(b.networks)
    for name, x in a.networks.items():
        y = b.networks[name]
        np.testing.assert_array_equal(x.best_values, y.best_values, err_msg=name)
        assert x.best_cost == y.best_cost, name
        assert x.n_evaluations == y.n_evaluations, name
        assert x.status == y.status, name
        assert x.seed == y.seed, name
        np.testing.assert_array_equal(x.history_values, y.history_values, err_msg=name)
        np.testing.assert_array_equal(x.history_cost, y.history_cost, err_msg=name)
        np.testing.assert_array_equal(x.history_feasible, y.history_feasible, err_msg=name)
        assert [s.n_evaluations for s in x.stages] == [s.n_evaluations for s in y.stages]


@pytest.mark.slow
def test_results_do_not_depend_on_jobs(tmp_path):
    config = write_config(tmp_path, global_=stage("GN_CRS2_LM", 150), local=stage("LN_BOBYQA", 60))
    p1 = lmopt_proc("optimise", config.name, "-o", "serial", "-j", "1", cwd=tmp_path)
    p2 = lmopt_proc("optimise", config.name, "-o", "parallel", "-j", "2", cwd=tmp_path)
    assert p1.returncode == 0, p1.stderr
    assert p2.returncode == 0, p2.stderr
    a = read_results(tmp_path / "serial" / "two_mass.h5")
    b = read_results(tmp_path / "parallel" / "two_mass.h5")
    assert set(a.networks) == set(b.networks) == set(ALL)
    _assert_same_results(a, b)
    # the parallel file keeps the networks in an order of completion; the summary is in
    # config order either way
    assert "Traceback" not in p2.stderr


@pytest.mark.slow
def test_seed_changes_stochastic_search_and_reproduces(tmp_path):
    kw = {
        "networks": ["L2", "L3"],
        "global_": stage("GN_CRS2_LM", 200),
        "local": stage("LN_BOBYQA", 30),
    }
    c1 = write_config(tmp_path / "s1", seed=1, **kw)
    c1b = write_config(tmp_path / "s1b", seed=1, **kw)
    c2 = write_config(tmp_path / "s2", seed=2, **kw)
    for c in (c1, c1b, c2):
        r = cli("optimise", c, "-o", c.parent / "out", "-j", "1")
        assert r.exit_code == 0, (r.output, r.exception)
    a, b, c = (read_results(p.parent / "out" / "two_mass.h5") for p in (c1, c1b, c2))
    _assert_same_results(a, b)
    assert a.seed == 1 and c.seed == 2
    for name in ("L2", "L3"):
        x, z = a.networks[name], c.networks[name]
        assert x.seed != z.seed
        n = min(len(x.history_cost), len(z.history_cost))
        # the first point is the start (the defaults) for both; the random population differs
        assert not np.array_equal(x.history_values[:n], z.history_values[:n]), name


# ---------------------------------------------------------------------------------------------
# 2. interruption: a crash (SIGKILL) then --resume; Ctrl-C
# ---------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_sigkill_keeps_finished_networks_and_resume_completes(tmp_path):
    config = slow_config(tmp_path)
    path = tmp_path / "out" / "two_mass.h5"
    proc = start_proc("optimise", config.name, "-o", "out", "-j", "1", cwd=tmp_path)
    try:
        wait_for_networks(proc, path, 1)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
    assert proc.returncode == -signal.SIGKILL

    before = read_results(path)  # still opens after the crash
    assert 1 <= len(before.networks) < 3
    assert before.incomplete == []
    for net in before.networks.values():
        assert_intact(net)
    kept = {n: (r.best_values.copy(), r.history_cost.copy()) for n, r in before.networks.items()}

    tmp = path.with_name(path.name + ".tmp")
    if not tmp.exists():  # as if the crash had hit during a write
        tmp.write_bytes(b"half a copy of the results file")

    done = lmopt_proc(
        "optimise", config.name, "-o", "out", "-j", "1", "--resume", "--json", cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["ok"] is True
    (run,) = summary["runs"]
    assert sorted(run["skipped"]) == sorted(kept)
    assert {n["network"] for n in run["networks"]} == {"L1", "L2", "L3"} - set(kept)
    for name in kept:
        assert "skipped" in done.stderr and name in done.stderr

    after = read_results(path)
    assert set(after.networks) == {"L1", "L2", "L3"}
    for net in after.networks.values():
        assert_intact(net)
    for name, (values, cost) in kept.items():
        np.testing.assert_array_equal(after.networks[name].best_values, values)
        np.testing.assert_array_equal(after.networks[name].history_cost, cost)
    assert not tmp.exists()


def _interrupt(
    tmp_path: Path,
    jobs: int,
    *,
    group: bool,
    after: int = 1,
    population: int = 0,
    warm_start: bool = True,
):
    config = slow_config(tmp_path, population=population, warm_start=warm_start)
    path = tmp_path / "out" / "two_mass.h5"
    proc = start_proc("optimise", config.name, "-o", "out", "-j", str(jobs), cwd=tmp_path)
    try:
        wait_for_networks(proc, path, after)
        t0 = time.monotonic()
        if group:  # Ctrl-C in a terminal signals the whole foreground process group
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=20)
        elapsed = time.monotonic() - t0
    except BaseException:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise
    return proc.returncode, err, elapsed, path


@pytest.mark.slow
def test_ctrl_c_exits_130_and_keeps_the_file(tmp_path):
    # a large CRS2 population: the signal lands while the next network's population is
    # evaluated, where NLopt calls the objective again after the KeyboardInterrupt and it
    # surfaces wrapped in SystemError
    rc, err, _elapsed, path = _interrupt(tmp_path, 1, group=False, population=2000)
    assert rc == 130, err
    assert "interrupted" in err
    assert "Traceback" not in err
    r = read_results(path)
    assert 1 <= len(r.networks) < 3
    assert r.incomplete == []
    for net in r.networks.values():
        assert_intact(net)
    assert not path.with_name(path.name + ".tmp").exists()


@pytest.mark.slow
def test_ctrl_c_with_worker_processes(tmp_path):
    """Ctrl-C reaches the parent and its workers: a prompt exit 130, one message."""
    # after two of three networks one worker is busy and the other idle (all three queued at
    # once: with warm starts L2 and L3 would wait for L1 and finish together, and the signal
    # would land while the parent writes the last one)
    rc, err, elapsed, path = _interrupt(tmp_path, 2, group=True, after=2, warm_start=False)
    assert rc == 130, err
    assert "interrupted" in err
    assert "Traceback" not in err, err
    assert elapsed < 1.5, f"took {elapsed:.1f} s to stop"
    r = read_results(path)
    assert r.networks and r.incomplete == []
    for net in r.networks.values():
        assert_intact(net)


@pytest.mark.slow
def test_config_edited_during_a_parallel_run_is_not_mixed_in(tmp_path):
    """Workers get the config text validated at the start: an edit during the run is not used."""
    config = slow_config(tmp_path)
    path = tmp_path / "out" / "two_mass.h5"
    proc = start_proc("optimise", config.name, "-o", "out", "-j", "2", cwd=tmp_path)
    try:
        t0 = time.monotonic()
        while not path.exists() and proc.poll() is None and time.monotonic() - t0 < 30:
            time.sleep(0.01)
        data = yaml.safe_load(config.read_text())  # the user edits the config meanwhile
        data["optimisation"]["global"]["max_evaluations"] = 50
        config.write_text(yaml.safe_dump(data, sort_keys=False))
        _out, err = proc.communicate(timeout=60)
    except BaseException:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    r = read_results(path)
    assert sorted(r.networks) == ["L1", "L2", "L3"]
    for net in r.networks.values():  # everything written came from the original config
        assert net.n_evaluations > 50


# ---------------------------------------------------------------------------------------------
# 3. existing results files
# ---------------------------------------------------------------------------------------------


def test_existing_results_file_needs_resume_or_overwrite(tmp_path):
    config = write_config(tmp_path, networks=["L1"])
    out = tmp_path / "out"
    r = cli("optimise", config, "-o", out, "-j", "1", "--quick")
    assert r.exit_code == 0, (r.output, r.exception)
    path = out / "two_mass.h5"
    stamp = path.stat().st_mtime_ns

    # unchanged: up to date, nothing touched (as make would); without --quick the run's
    # options differ: the existing file needs --resume or --overwrite
    r = cli("optimise", config, "-o", out, "-j", "1", "--quick")
    assert r.exit_code == 0 and "up to date" in r.stdout
    r = cli("optimise", config, "-o", out, "-j", "1")
    assert_input_error(r, str(path), "--resume", "--overwrite")
    r = cli("optimise", config, "-o", out, "-j", "1", "--quick", "--resume", "--overwrite")
    assert_input_error(r, "--resume", "--overwrite")
    assert path.stat().st_mtime_ns == stamp

    # a changed configuration (a comment is enough: the text's sha256 changes)
    config.write_text(config.read_text() + "\n# changed\n")
    r = cli("optimise", config, "-o", out, "-j", "1", "--quick", "--resume")
    assert_input_error(r, str(path), "different configuration")
    assert path.stat().st_mtime_ns == stamp

    # --overwrite replaces it
    r = cli("optimise", config, "-o", out, "-j", "1", "--quick", "--overwrite")
    assert r.exit_code == 0, (r.output, r.exception)
    assert set(read_results(path).networks) == {"L1"}


def test_existing_file_of_a_later_config_stops_before_anything_runs(tmp_path):
    """Bad input in the second config: the first config's results are not written either."""
    a = write_config(tmp_path, filename="a.yaml", name="a", networks=["L1"])
    b = write_config(tmp_path, filename="b.yaml", name="b", networks=["L1"])
    out = tmp_path / "out"
    r = cli("optimise", b, "-o", out, "-j", "1", "--quick")
    assert r.exit_code == 0, (r.output, r.exception)
    b.write_text(b.read_text() + "\n# changed\n")  # b.h5 is no longer up to date
    r = cli("optimise", a, b, "-o", out, "-j", "1", "--quick")
    assert_input_error(r, str(out / "b.h5"))
    assert not (out / "a.h5").exists()

    r = cli("optimise", a, b, "-o", out, "-j", "1", "--quick", "--resume")
    assert_input_error(r, str(out / "b.h5"), "different configuration")
    assert not (out / "a.h5").exists()


# ---------------------------------------------------------------------------------------------
# 4. the --json summary
# ---------------------------------------------------------------------------------------------


def test_json_summary(quick_run):
    summary, path, _ = quick_run
    assert summary["ok"] is True
    (run,) = summary["runs"]
    assert Path(run["results_file"]).resolve() == path.resolve()
    assert run["skipped"] == []
    assert [n["network"] for n in run["networks"]] == ALL
    stored = read_results(path)
    for rec in run["networks"]:
        for key in (
            "network",
            "status",
            "cost",
            "baseline_cost",
            "improvement_pct",
            "values",
            "units",
        ):
            assert key in rec, key
        net = stored.networks[rec["network"]]
        assert rec["status"] in FINISHED
        assert rec["cost"] == net.best_cost
        assert rec["baseline_cost"] == net.baseline_cost
        assert rec["improvement_pct"] == pytest.approx(
            100 * (rec["baseline_cost"] - rec["cost"]) / rec["baseline_cost"]
        )
        assert list(rec["values"]) == list(rec["units"]) == net.element_names
        assert list(rec["values"].values()) == net.best_values.tolist()
        assert rec["units"]["k_y"] == "N/m"
    assert_intact(stored.networks["L1"])


# ---------------------------------------------------------------------------------------------
# 5. a network without a stable design: exit 1, the others written
# ---------------------------------------------------------------------------------------------


def _infeasible_l2(data: dict) -> None:
    # the baseline's least damped mode has zeta 0.01586; an inerter of 50-100 t between the
    # masses lowers it below 0.0158 whatever the damper, so L2 has no admissible design
    data["stability"] = {"min_damping_ratio": 0.0158}
    data["optimisation"]["per_network"] = {"L2": {"bounds": {"b_s": [5.0e4, 1.0e5]}}}


def test_infeasible_network_exit_1_others_written(tmp_path):
    config = write_config(tmp_path, networks=["L1", "L2", "L3"], edit=_infeasible_l2)
    out = tmp_path / "out"
    r = cli("optimise", config, "-o", out, "-j", "1", "--quick", "--json")
    assert r.exit_code == 1, (r.output, r.exception)
    summary = json.loads(r.stdout)
    assert summary["ok"] is False
    status = {n["network"]: n["status"] for n in summary["runs"][0]["networks"]}
    assert status["L2"] == "infeasible"
    assert status["L1"] in FINISHED and status["L3"] in FINISHED
    l2 = next(n for n in summary["runs"][0]["networks"] if n["network"] == "L2")
    assert l2["improvement_pct"] is None

    stored = read_results(out / "two_mass.h5")
    assert set(stored.networks) == {"L1", "L2", "L3"}
    assert stored.networks["L2"].status == "infeasible"
    assert not stored.networks["L2"].history_feasible.any()
    for name in ("L1", "L3"):
        assert_intact(stored.networks[name])

    # compare ranks the feasible networks and lists the infeasible one last, unranked
    r = cli("compare", out / "two_mass.h5", "--format", "json")
    assert r.exit_code == 0, (r.output, r.exception)
    records = json.loads(r.stdout)["networks"]
    assert [rec["network"] for rec in records][-1] == "L2"
    assert records[-1]["rank"] is None
    assert [rec["rank"] for rec in records[:-1]] == [1, 2]


# ---------------------------------------------------------------------------------------------
# 6. bad input: exit 2, nothing written
# ---------------------------------------------------------------------------------------------


def _no_optimisation(data):
    del data["optimisation"]


def _h2_on_acceleration(data):
    data["optimisation"]["cost"]["outputs"] = ["a1"]


def _unknown_input(data):
    data["optimisation"]["cost"]["inputs"] = {"Fs1": 1.0, "Fs9": 1.0}


BAD = {
    "no optimisation section": (_no_optimisation, ["optimisation"]),
    "h2 on an acceleration": (_h2_on_acceleration, ["feedthrough", "psd_rms", "a1"]),
    "unknown cost input": (_unknown_input, ["Fs9", "inputs"]),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_exit_2_nothing_written(tmp_path, case):
    edit, fragments = BAD[case]
    config = write_config(tmp_path, edit=edit)
    out = tmp_path / "out"
    r = cli("optimise", config, "-o", out, "-j", "1", "--quick")
    assert_input_error(r, str(config), *fragments)
    assert not out.exists() or not any(out.iterdir())


def test_unstable_baseline_exit_2(tmp_path):
    config = write_config(tmp_path)
    model = dict(np.load(MODEL))
    model["C0"] = -model["C0"]  # negative damping between the masses: -6.3e4 + 5.2e4 < 0
    np.savez(tmp_path / "two_mass" / "model.npz", **model)
    out = tmp_path / "out"
    r = cli("optimise", config, "-o", out, "-j", "1", "--quick")
    assert_input_error(r, str(config), "baseline")
    assert not out.exists() or not any(out.iterdir())


def test_output_dir_that_is_a_file_exit_2(tmp_path):
    config = write_config(tmp_path, networks=["L1"])
    out = tmp_path / "out"
    out.write_text("not a folder\n")
    r = cli("optimise", config, "-o", out, "-j", "1", "--quick")
    assert_input_error(r, str(out))
    assert out.read_text() == "not a folder\n"


def test_two_configs_with_the_same_name_exit_2(tmp_path):
    a = write_config(tmp_path, filename="a.yaml", networks=["L1"])
    b = write_config(tmp_path, filename="b.yaml", networks=["L2"])
    out = tmp_path / "out"
    r = cli("optimise", a, b, "-o", out, "-j", "1", "--quick")
    assert_input_error(r, "two_mass", "name", str(a), str(b))
    assert not out.exists() or not any(out.iterdir())


def test_bad_input_from_the_console_script_has_no_traceback(tmp_path):
    config = write_config(tmp_path, edit=_h2_on_acceleration)
    p = lmopt_proc("optimise", config.name, "-o", "out", "--quick", cwd=tmp_path)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    assert "feedthrough" in p.stderr
    assert not (tmp_path / "out" / "two_mass.h5").exists()


# ---------------------------------------------------------------------------------------------
# 7. compare
# ---------------------------------------------------------------------------------------------


def _assert_competition_ranks(ranks: list[int], flags: list[str]) -> None:
    """1, 2, ... by cost, except that networks tied within 0.1 % share a rank (1, 1, 3)."""
    assert ranks[0] == 1
    for i in range(1, len(ranks)):
        if ranks[i] == ranks[i - 1]:
            assert "tie" in flags[i] and "tie" in flags[i - 1]
        else:
            assert ranks[i] == i + 1


def test_compare_table(quick_run):
    _, path, _ = quick_run
    r = cli("compare", path)
    assert r.exit_code == 0, (r.output, r.exception)
    lines = r.stdout.splitlines()
    header = next(line for line in lines if line.lstrip().startswith("rank"))
    for word in ("rank", "network", "cost"):
        assert word in header
    for name in ALL:
        assert any(line.split()[1:2] == [name] for line in lines if line.strip()), name


def test_compare_csv_ranks_by_cost(quick_run):
    _, path, _ = quick_run
    r = cli("compare", path, "--format", "csv")
    assert r.exit_code == 0, (r.output, r.exception)
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    assert sorted(row["network"] for row in rows) == ALL
    _assert_competition_ranks([int(row["rank"]) for row in rows], [row["flags"] for row in rows])
    costs = [float(row["cost"]) for row in rows]
    assert costs == sorted(costs)
    stored = read_results(path)
    for row in rows:
        assert float(row["cost"]) == stored.networks[row["network"]].best_cost
        assert row["file"] == str(path)


def test_compare_markdown(quick_run):
    _, path, _ = quick_run
    r = cli("compare", path, "--format", "markdown")
    assert r.exit_code == 0, (r.output, r.exception)
    assert "|---" in r.stdout or "|:---" in r.stdout
    assert any(line.startswith("| rank") for line in r.stdout.splitlines())
    for name in ALL:
        assert f"| {name} |" in r.stdout


def test_compare_json(quick_run):
    _, path, _ = quick_run
    r = cli("compare", path, "--format", "json")
    assert r.exit_code == 0, (r.output, r.exception)
    records = json.loads(r.stdout)["networks"]
    assert len(records) == 6
    keys = (
        "network",
        "expression",
        "cost",
        "baseline_cost",
        "improvement_pct",
        "values",
        "units",
        "status",
        "file",
    )
    for rec in records:
        for key in keys:
            assert key in rec, key
        expected = 100 * (rec["baseline_cost"] - rec["cost"]) / rec["baseline_cost"]
        assert rec["improvement_pct"] == pytest.approx(expected, rel=1e-12)
        assert rec["status"] in FINISHED
        assert rec["file"] == str(path)
        assert set(rec["values"]) == set(rec["units"])
    _assert_competition_ranks(
        [rec["rank"] for rec in records],
        [";".join(f["flag"] for f in rec["flags"]) for rec in records],
    )
    # by cost, but within a tie (one rank) the simplest network comes first
    ranks = [rec["rank"] for rec in records]
    for a, b in itertools.pairwise(records):
        if a["rank"] == b["rank"]:
            assert len(a["values"]) <= len(b["values"]) or "reduced" in a
        else:
            assert a["cost"] < b["cost"]
    assert ranks == sorted(ranks)


def test_compare_two_files(quick_run, tmp_path):
    _, first, _ = quick_run
    config = write_config(tmp_path, name="second", networks=["L1", "L3"])
    r = cli("optimise", config, "-o", tmp_path, "-j", "1", "--quick")
    assert r.exit_code == 0, (r.output, r.exception)
    second = tmp_path / "second.h5"
    r = cli("compare", first, second, "--format", "json")
    assert r.exit_code == 0, (r.output, r.exception)
    payload = json.loads(r.stdout)
    records = payload["networks"]
    assert [rec["file"] for rec in records] == [str(first)] * 6 + [str(second)] * 2
    assert [rec["file"] for rec in payload["recommendations"]] == [str(first), str(second)]
    assert [rec["rank"] for rec in records[6:]] == [1, 2]
    r = cli("compare", first, second)
    assert r.exit_code == 0
    assert str(first) in r.stdout and str(second) in r.stdout


def _truncated(tmp_path, source):
    p = tmp_path / "truncated.h5"
    data = source.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    return p


def _foreign(tmp_path, source):
    p = tmp_path / "foreign.h5"
    with h5py.File(p, "w") as f:
        f.create_dataset("x", data=np.arange(3.0))
    return p


def _text(tmp_path, source):
    p = tmp_path / "notes.h5"
    p.write_text("this is not HDF5\n")
    return p


def _missing(tmp_path, source):
    return tmp_path / "missing.h5"


@pytest.mark.parametrize("make", [_truncated, _foreign, _text, _missing])
@pytest.mark.parametrize("fmt", ["table", "json"])
def test_compare_bad_files_exit_2(quick_run, tmp_path, make, fmt):
    _, good, _ = quick_run
    bad = make(tmp_path, good)
    r = cli("compare", good, bad, "--format", fmt)
    assert_input_error(r, str(bad))
    assert r.stdout == ""
