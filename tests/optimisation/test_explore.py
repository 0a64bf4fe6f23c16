"""The search across structures: enumerated networks in a config, warm starts, resume,
``compare --top`` with the complexity table, ``networks --enumerate``."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from support import invoke, restamp

from lmopt.config import load_config
from lmopt.errors import InputError
from lmopt.io.results import read_results
from lmopt.model.setup import prepare
from lmopt.optimisation.run import run

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "two_mass.yaml"


def _config(folder: Path, networks, *, evals=(40, 30), warm=True, name="explore") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "two_mass").mkdir(exist_ok=True)
    shutil.copy(ROOT / "configs" / "two_mass" / "model.npz", folder / "two_mass" / "model.npz")
    data = yaml.safe_load(CONFIG.read_text())
    data["name"] = name
    data["networks"] = networks
    opt = data["optimisation"]
    opt["global"] = {"algorithm": "GN_DIRECT_L", "max_evaluations": evals[0], "max_time_s": 30}
    opt["local"] = {"algorithm": "LN_BOBYQA", "max_evaluations": evals[1], "max_time_s": 30}
    opt["warm_start"] = warm
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


ENUM2 = {"enumerate": {"max_elements": 2, "parallel_with": "k_y"}}


def test_a_config_mixes_named_and_enumerated_networks(tmp_path):
    setup = prepare(load_config(_config(tmp_path, ["L1", ENUM2, "L2"])))
    names = [n.name for n in setup.networks]
    assert names == ["L1", "E1-002", "E1-003", "E2-003", "E2-004", "E2-005", "E2-006", "L2"]
    e = {n.name: n for n in setup.networks}
    # the parallel spring takes the value and bounds of L1's k_y; fixed by the config
    assert e["E2-004"].elements[0] == e["L1"].elements[0]
    assert e["E2-004"].expression == "k_y || (k1 -- c1)"
    one = prepare(load_config(_config(tmp_path / "one", {"enumerate": {"max_elements": 1}})))
    assert [n.expression for n in one.networks] == ["k1", "c1", "b1"]


@pytest.mark.parametrize(
    ("networks", "key", "text"),
    [
        ([ENUM2, ENUM2], "networks[1]", "at most one"),
        ([{"enumerate": {"max_elements": 2}, "name": "x"}], "networks[0]", "no other key"),
        ([{"enumerate": {"max_elements": 0}}], "networks[0].enumerate.max_elements", "1..7"),
        ([{"enumerate": {"max_elemnts": 2}}], "networks[0].enumerate.max_elemnts", "did you"),
        (
            [{"enumerate": {"max_elements": 2, "parallel_with": "c_s"}}],
            "networks[0].enumerate.parallel_with",
            "must be a spring",
        ),
    ],
)
def test_a_bad_enumerate_item_names_the_file_and_key(tmp_path, networks, key, text):
    path = _config(tmp_path, networks)
    with pytest.raises(InputError, match=text) as exc:
        prepare(load_config(path))
    assert exc.value.file == str(path) and exc.value.key == key


def _best(res, name):
    return float(res.networks[name].best_cost)


@pytest.mark.slow
def test_the_warm_start_never_loses_the_simpler_optimum(tmp_path):
    nets = [{"enumerate": {"max_elements": 2, "parallel_with": "k_y"}}]
    cfg = _config(tmp_path, nets, evals=(300, 200))
    run(prepare(load_config(cfg)), tmp_path / "out")
    res = read_results(tmp_path / "out" / "explore.h5")
    n_checked = 0
    for nr in res.networks.values():
        if "warm_start_from" not in nr.extra:
            continue
        starts = np.asarray(nr.extra["warm_start_cost"], dtype=float)
        sources = [
            s.decode() if isinstance(s, bytes) else str(s) for s in nr.extra["warm_start_from"]
        ]
        # the reported optimum is the best point seen: never above any warm start
        assert nr.best_cost <= starts.min()
        # each warm start is the source's optimum mapped in: its first evaluations
        np.testing.assert_array_equal(nr.history_cost[: len(starts)], starts)
        for src, c in zip(sources, starts, strict=True):
            assert c >= 0 and np.isfinite(_best(res, src))
        n_checked += 1
    assert n_checked == 4  # every 3-element network contains a 2-element one
    # k_y || c1 || b1 contains k_y || b1 (c1 -> 0 at 10 Ns/m: a close limit): not worse
    assert _best(res, "E2-003") <= _best(res, "E1-003") * (1 + 1e-4)


def test_the_warm_start_rescues_a_starved_search(tmp_path):
    from lmopt.optimisation.network_run import optimise_network
    from lmopt.optimisation.term_builder import element_plan
    from lmopt.optimisation.warmstart import dependencies, warm_starts

    big = prepare(load_config(_config(tmp_path / "big", [ENUM2], evals=(300, 200))))
    starved = prepare(load_config(_config(tmp_path / "few", [ENUM2], evals=(3, 3))))
    nets = {n.name: n for n in big.networks}
    small = optimise_network(big, nets["E1-003"])  # k_y || b1, converged
    larger = nets["E2-003"]  # k_y || c1 || b1 contains it (c1 -> 0)
    plan = element_plan(starved.config, larger)
    fixed = {i: plan.start[i] for i in range(3) if i not in plan.free}
    warm = warm_starts(
        dependencies(list(nets.values()))["E2-003"],
        {"E1-003": (small.best_values, small.best_cost)},
        plan.lower,
        plan.upper,
        fixed,
    )
    assert [(w.source, w.element, w.limit) for w in warm] == [("E1-003", "c1", "zero")]
    cold = optimise_network(starved, larger)
    rescued = optimise_network(starved, larger, warm=warm)
    assert cold.best_cost > small.best_cost * (1 + 1e-3)  # six evaluations are not enough
    # the warm start: the simpler optimum with c1 at its lower bound (10 Ns/m), evaluated
    # first; the reported optimum is the best point seen, so it cannot be worse than that
    assert rescued.history_cost[0] == rescued.extra["warm_start_cost"][0]
    assert rescued.best_cost <= rescued.history_cost[0]
    assert rescued.best_cost <= small.best_cost * (1 + 1e-4)


def test_resume_feeds_finished_networks_to_the_warm_start(tmp_path):
    cfg = _config(tmp_path, [ENUM2], evals=(30, 20))
    out = tmp_path / "out"
    run(prepare(load_config(cfg)), out)
    path = out / "explore.h5"
    full = read_results(path)
    with h5py.File(path, "a") as f:
        del f["networks/E2-004"]  # as if the run had stopped before it
    restamp(path)  # the edit is the test's, not damage
    summary = run(prepare(load_config(cfg)), out, resume=True)
    assert [n["network"] for n in summary.networks] == ["E2-004"]
    again = read_results(path).networks["E2-004"]
    first = full.networks["E2-004"]
    np.testing.assert_array_equal(again.history_cost, first.history_cost)
    assert list(again.extra["warm_start_from"]) == list(first.extra["warm_start_from"])


def test_compare_ranks_the_top_k_and_prints_cost_against_complexity(tmp_path):
    cfg = _config(tmp_path, [ENUM2], evals=(30, 20))
    run(prepare(load_config(cfg)), tmp_path / "out")
    path = tmp_path / "out" / "explore.h5"
    res = read_results(path)
    r = invoke("compare", path, "--top", "2")
    assert r.exit_code == 0, r.output
    # ranks come from compare's own ranking: costs within 0.1 % share a rank (tie), so
    # the top 2 are the networks ranked 1 or 2, ties included
    from lmopt.optimisation.ranking import rank_records

    records = rank_records([res])
    want = {d["network"] for d in records if d["rank"] is not None and d["rank"] <= 2}
    table = r.stdout.split("best cost against complexity")[0].split("\nflags:")[0]
    rows = {line.split()[1] for line in table.splitlines() if line[:6].strip().isdigit()}
    assert rows == want and len(want) < len(records)
    assert f"top 2 of each file shown ({len(want)} of 6)" in r.stderr
    assert "best cost against complexity" in r.stdout
    by_n = {}
    for n in res.networks.values():
        by_n.setdefault(len(n.element_names), []).append(n)
    for n, group in by_n.items():
        best = min(group, key=lambda x: x.best_cost)
        assert any(
            line.split()[:4] == [str(n), "any", str(len(group)), best.name]
            for line in r.stdout.splitlines()
        )
    plain = invoke("compare", path, "--no-complexity")
    assert plain.exit_code == 0 and "best cost against complexity" not in plain.stdout


def test_networks_enumerate_prints_the_count_and_the_list():
    r = invoke("networks", "--enumerate", "--max-elements", "3")
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert lines[0] == "29 networks" and len(lines) == 30  # 3 + 6 + 20
    assert lines[-1].startswith("E3-020: b1 -- (c1 || b2)")
    r = invoke(
        "networks", "--enumerate", "--max-elements", "4", "--max-per-type",
        "spring=1,damper=1,inerter=1", "--parallel-with", "k_y", "--json",
    )  # fmt: skip
    data = json.loads(r.stdout)
    assert data["count"] == len(data["networks"])
    for net in data["networks"]:
        assert net["expression"].startswith("k_y || ")
        kinds = [e["type"] for e in net["elements"][1:]]
        assert all(kinds.count(k) <= 1 for k in ("spring", "damper", "inerter"))
        assert net["elements"][0]["value"] == 2.55e5  # k_y of the shipped L1
    bad = invoke("networks", "--enumerate", "--max-elements", "3", "--max-per-type", "spring")
    assert bad.exit_code == 2 and "--max-per-type" in bad.stderr
    bad = invoke("networks", "--max-elements", "3")
    assert bad.exit_code == 2 and "go with --enumerate" in bad.stderr
