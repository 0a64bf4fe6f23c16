"""Pareto sweep between two cost terms (--pareto N)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from scipy.optimize import minimize_scalar

from lmopt.cli.main import main
from lmopt.config import load_config
from lmopt.io.results import read_results
from lmopt.model.setup import prepare
from lmopt.optimisation.term_builder import make_evaluator

ROOT = Path(__file__).resolve().parents[2]


def _config(tmp_path: Path) -> Path:
    shutil.copytree(ROOT / "configs" / "two_mass", tmp_path / "two_mass")
    data = yaml.safe_load((ROOT / "configs" / "two_mass.yaml").read_text())
    data["name"] = "p"
    data["networks"] = ["L1", "L3"]
    data["optimisation"]["cost"] = [
        {"type": "h2", "outputs": ["x1"], "inputs": {"Fs1": 1.0, "Fs2": 1.0}},
        {"type": "h2", "outputs": ["deflection"], "inputs": {"Fs1": 1.0, "Fs2": 1.0}},
    ]
    data["optimisation"]["global"] = {"algorithm": "GN_DIRECT_L", "max_evaluations": 60}
    data["optimisation"]["local"] = {
        "algorithm": "LN_BOBYQA",
        "max_evaluations": 80,
        "xtol_rel": 1e-8,
    }
    cfg = tmp_path / "p.yaml"
    cfg.write_text(yaml.safe_dump(data))
    return cfg


@pytest.mark.slow
def test_pareto_front_of_two_terms(tmp_path):
    cfg = _config(tmp_path)
    r = CliRunner().invoke(
        main,
        [
            "optimise",
            str(cfg),
            "-o",
            str(tmp_path / "o"),
            "-j",
            "1",
            "--pareto",
            "5",
            "--pareto-network",
            "L1",
        ],
    )
    assert r.exit_code == 0, r.output
    nr = read_results(tmp_path / "o" / "p.h5").networks["L1"]
    assert "pareto_cost" not in read_results(tmp_path / "o" / "p.h5").networks["L3"].extra
    J = nr.extra["pareto_cost"]
    assert J.shape == (5, 2) and nr.extra["pareto_feasible"].all()
    # a weighted-sum front: comfort term non-decreasing, deflection term non-increasing
    assert np.all(np.diff(J[:, 0]) >= -1e-6 * J[:, 0].max())
    assert np.all(np.diff(J[:, 1]) <= 1e-6 * J[:, 1].max())
    assert J[-1, 1] < J[0, 1] and J[-1, 0] > J[0, 0]  # a real trade-off
    # end points: the single-objective optima, found here by a bounded scalar search on c_s
    setup = prepare(load_config(cfg))
    net = next(n for n in setup.networks if n.name == "L1")
    ic = net.element_names.index("c_s")
    for j, w in ((0, (1.0, 0.0)), (1, (0.0, 1.0))):
        ev = make_evaluator(setup, net, term_weights=w, constraints=False)

        def f(z, ev=ev):
            v = net.defaults.copy()
            v[ic] = 10**z
            return ev.evaluate(v).cost

        ref = minimize_scalar(f, bounds=(2.0, 6.0), method="bounded", options={"xatol": 1e-10}).fun
        end = J[0, 0] if j == 0 else J[-1, 1]
        # (the deflection optimum sits at the c_s bound, which Brent approaches only)
        assert abs(end - ref) <= 1e-6 * ref


def test_pareto_needs_two_terms(tmp_path):
    cfg = _config(tmp_path)
    data = yaml.safe_load(cfg.read_text())
    data["optimisation"]["cost"] = data["optimisation"]["cost"][:1]
    cfg.write_text(yaml.safe_dump(data))
    r = CliRunner().invoke(main, ["optimise", str(cfg), "-o", str(tmp_path / "o"), "--pareto", "3"])
    assert r.exit_code == 2 and "exactly two cost terms" in r.stderr
    r = CliRunner().invoke(
        main,
        [
            "optimise",
            str(cfg),
            "-o",
            str(tmp_path / "o"),
            "--pareto",
            "3",
            "--pareto-network",
            "L9",
        ],
    )
    assert r.exit_code == 2


@pytest.mark.slow
def test_each_weight_is_a_task_with_the_sequential_sweeps_results(tmp_path):
    """A run sends each weight as a task of its own; ``-j 2`` (worker processes) gives the
    front of the one-after-the-other ``pareto_sweep`` bit for bit."""
    from lmopt.optimisation.pareto import pareto_sweep

    cfg = _config(tmp_path)
    r = CliRunner().invoke(
        main,
        ["optimise", str(cfg), "-o", str(tmp_path / "o"), "-j", "2", "--pareto", "3",
         "--pareto-network", "all"],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    got = read_results(tmp_path / "o" / "p.h5").networks
    setup = prepare(load_config(cfg))
    for net in setup.networks:
        ref = pareto_sweep(setup, net, 3)
        for key, value in ref.items():
            np.testing.assert_array_equal(got[net.name].extra[key], value, err_msg=key)
        assert got[net.name].extra_units["pareto_values"] == "per element, see units"


def test_a_failed_weight_fails_its_network_only(tmp_path, monkeypatch):
    import lmopt.optimisation.network_run as run  # its task function runs each weight

    real = run.pareto_point

    def failing(setup, network, index, n_points, **kw):
        if network.name == "L3" and index == 1:
            raise RuntimeError("the search broke")
        return real(setup, network, index, n_points, **kw)

    monkeypatch.setattr(run, "pareto_point", failing)
    cfg = _config(tmp_path)
    r = CliRunner().invoke(
        main,
        ["optimise", str(cfg), "-o", str(tmp_path / "o"), "-j", "1", "--pareto", "3",
         "--pareto-network", "all"],
    )  # fmt: skip
    assert r.exit_code == 1, r.output
    assert "L3: failed: Pareto weight 2 of 3: RuntimeError: the search broke" in r.stderr
    nets = read_results(tmp_path / "o" / "p.h5").networks
    assert nets["L3"].status == "failed" and nets["L1"].status != "failed"
    assert nets["L1"].extra["pareto_cost"].shape == (3, 2)
