"""A network's Pareto sweep runs before its own search, and the sweep's feasible optima
are start points of that search (:func:`lmopt.optimisation.pareto.pareto_starts`): the
reported optimum is no worse than any feasible point of the front.

The two-mass system with L1 (``k_y || c_s``, both free) between the masses; the cost is
the RMS displacement of mass 1 under white-noise forces, checked here against a
Lyapunov solve of the state space assembled by hand (independent of lmopt's engines).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import yaml
from click.testing import CliRunner

import lmopt.optimisation.network_run as run
from lmopt.cli.main import main
from lmopt.config import load_config
from lmopt.io.results import StageResult, read_results
from lmopt.model.setup import prepare
from lmopt.optimisation.pareto import ParetoPoint, pareto_starts
from lmopt.optimisation.search import SearchOutcome
from lmopt.optimisation.term_builder import make_evaluator

ROOT = Path(__file__).resolve().parents[2]


def _h2_x1(k: float, c: float) -> float:
    """RMS x1 (m) of the two-mass system (Table 1) with ``k || c`` between the masses,
    unit two-sided white-noise forces on both masses: sqrt(P[0, 0]) with
    A P + P A^T + B B^T = 0."""
    m1, m2, k1, k2, k3, c1 = 1250.0, 3000.0, 8e5, 9e5, 6.8e5, 6.3e4
    lap = np.array([[1.0, -1.0], [-1.0, 1.0]])
    K = np.array([[k1 + k2, -k2], [-k2, k2 + k3]]) + k * lap
    C = (c1 + c) * lap
    Mi = np.linalg.inv(np.diag([m1, m2]))
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ K, -Mi @ C]])
    B = np.vstack([np.zeros((2, 2)), Mi])
    P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    return float(np.sqrt(P[0, 0]))


def _config(tmp_path: Path, networks: list[str]) -> Path:
    shutil.copytree(ROOT / "configs" / "two_mass", tmp_path / "two_mass")
    data = yaml.safe_load((ROOT / "configs" / "two_mass.yaml").read_text())
    data["name"] = "p"
    data["networks"] = networks
    data["optimisation"]["fixed"] = []
    data["optimisation"]["pareto_points"] = 3
    data["optimisation"]["cost"] = [
        {"type": "h2", "outputs": ["x1"], "inputs": {"Fs1": 1.0, "Fs2": 1.0}},
        {"type": "h2", "outputs": ["deflection"], "inputs": {"Fs1": 1.0, "Fs2": 1.0}, "weight": 0},
    ]
    data["optimisation"]["global"] = {"algorithm": "GN_DIRECT_L", "max_evaluations": 40}
    data["optimisation"]["local"] = {"algorithm": "LN_BOBYQA", "max_evaluations": 40}
    cfg = tmp_path / "p.yaml"
    cfg.write_text(yaml.safe_dump(data))
    return cfg


def _lm(values: np.ndarray, names: list[str]) -> float:
    v = dict(zip(names, values, strict=True))
    return _h2_x1(v["k_y"], v["c_s"])


def test_the_lyapunov_reference_is_lmopts_cost(tmp_path):
    setup = prepare(load_config(_config(tmp_path, ["L1"])))
    net = setup.networks[0]
    ev = make_evaluator(setup, net)
    for k, c in ((3e5, 2e4), (1e6, 1e3), (2.55e5, 5.2e4)):
        got = ev.evaluate(np.array([k, c])).cost
        assert got == pytest.approx(_h2_x1(k, c), rel=1e-10)


def test_the_feasible_points_of_a_sweep_are_start_points():
    pts = [
        ParetoPoint(1, 0.5, np.array([1.0, 2.0]), np.array([3.0, 4.0]), True),
        ParetoPoint(0, 0.0, np.array([1.0, 2.0]), np.array([5.0, 6.0]), True),
        ParetoPoint(2, 1.0, np.array([1.0, 2.0]), np.array([7.0, 8.0]), False),
    ]
    starts = pareto_starts("L1", pts)
    assert [(w.source, w.element, w.limit) for w in starts] == [
        ("L1", "pareto w=0", ""),
        ("L1", "pareto w=0.5", ""),
    ]
    np.testing.assert_array_equal(starts[0].values, [5.0, 6.0])
    assert np.isnan(starts[0].source_cost)


def _cut(monkeypatch) -> None:
    """The network's own search cut to its first global evaluation: a search that
    stops short (the sweep's searches, ``pareto.search``, are not cut)."""
    real = run.search

    def short(setup, evaluator, plan, seed, **kwargs):
        starts = kwargs.pop("starts", ())
        out = real(setup, evaluator, plan, seed, **kwargs)
        first = out.values[:1]
        cut = SearchOutcome(first, out.costs[:1], out.feasible[:1], [], "budget", "cut")
        for v in starts:  # the starts, as search() evaluates them
            ev = evaluator.evaluate(np.asarray(v, dtype=float))
            cut.values.append(np.asarray(v, dtype=float))
            cut.costs = np.append(cut.costs, ev.cost)
            cut.feasible = np.append(cut.feasible, ev.feasible)
            cut.start_costs.append(ev.cost)
        k = cut.best
        cut.stages = [
            StageResult("cut", "none", "budget", "", cut.values[k], cut.costs[k], len(cut.costs), 0)
        ]
        return cut

    monkeypatch.setattr(run, "search", short)


@pytest.mark.slow
def test_the_stored_optimum_is_no_worse_than_any_feasible_sweep_point(tmp_path, monkeypatch):
    """With the network's own search cut short, the run stores the best feasible sweep
    point, by either path (the run's tasks and ``optimise_network(pareto=N)``), checked
    against the independent Lyapunov solve; the network that contains it is
    warm-started from that optimum."""
    _cut(monkeypatch)
    cfg = _config(tmp_path, ["L1", "L2"])
    r = CliRunner().invoke(main, ["optimise", str(cfg), "-o", str(tmp_path / "o"), "-j", "1"])
    assert r.exit_code == 0, r.output
    nets = read_results(tmp_path / "o" / "p.h5").networks
    l1 = nets["L1"]
    names = l1.element_names
    assert [str(e) for e in l1.extra["warm_start_element"]] == [
        "pareto w=0",
        "pareto w=0.5",
        "pareto w=1",
    ]
    # against the independent Lyapunov solve: the stored cost, and every feasible point
    assert l1.best_cost == pytest.approx(_lm(l1.best_values, names), rel=1e-10)
    front, feasible = l1.extra["pareto_values"], l1.extra["pareto_feasible"]
    assert feasible.all()
    for values in front:
        assert l1.best_cost <= _lm(values, names) * (1 + 1e-9)
    assert l1.best_cost < l1.history_cost[0]  # better than the cut search's own
    # L2 contains L1: one of its warm starts is L1's stored optimum, the sweep's point
    l2 = nets["L2"]
    sources = [str(s) for s in l2.extra["warm_start_from"]]
    assert l2.extra["warm_start_source_cost"][sources.index("L1")] == l1.best_cost
    # the one-process path gives the same optimum and front
    setup = prepare(load_config(cfg))
    inline = run.optimise_network(setup, setup.networks[0], pareto=3)
    np.testing.assert_array_equal(inline.best_values, l1.best_values)
    assert inline.best_cost == l1.best_cost
    np.testing.assert_array_equal(inline.extra["pareto_cost"], l1.extra["pareto_cost"])


@pytest.mark.slow
def test_a_run_with_a_sweep_is_the_same_with_one_or_two_processes(tmp_path):
    """The search waits for its sweep and the networks it contains: ``-j 1`` and
    ``-j 2`` store the same optima, bit for bit, and the optimum is no worse than any
    feasible point of its front."""
    cfg = _config(tmp_path, ["L1", "L2"])
    for j in ("1", "2"):
        r = CliRunner().invoke(main, ["optimise", str(cfg), "-o", str(tmp_path / j), "-j", j])
        assert r.exit_code == 0, r.output
    one = read_results(tmp_path / "1" / "p.h5").networks
    two = read_results(tmp_path / "2" / "p.h5").networks
    for name in ("L1", "L2"):
        np.testing.assert_array_equal(one[name].best_values, two[name].best_values)
        np.testing.assert_array_equal(one[name].history_cost, two[name].history_cost)
        np.testing.assert_array_equal(
            one[name].extra["pareto_cost"], two[name].extra["pareto_cost"]
        )
