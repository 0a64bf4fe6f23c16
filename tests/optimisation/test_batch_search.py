"""Population search in batches: SciPy differential evolution with ``vectorized=True``.

The batch objective must be the one-at-a-time objective row by row, the stage's evaluation
budget must hold exactly, and the best point reported must be the best point evaluated.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from lmopt.config import StageConfig, load_config
from lmopt.model.setup import prepare
from lmopt.optimisation.algorithms import SearchProblem, run_stage
from lmopt.optimisation.search import search
from lmopt.optimisation.term_builder import element_plan, make_evaluator

ROOT = Path(__file__).resolve().parents[2]


def _rosenbrock(z: np.ndarray) -> float:
    return float(100.0 * (z[1] - z[0] ** 2) ** 2 + (1.0 - z[0]) ** 2)


@pytest.mark.parametrize("budget", [150, 601])
def test_differential_evolution_passes_generations_in_batches(budget):
    sizes: list[int] = []
    seen: list[float] = []

    def batch(Z: np.ndarray) -> np.ndarray:
        sizes.append(Z.shape[0])
        f = np.array([_rosenbrock(z) for z in Z])
        seen.extend(f)
        return f

    lo, hi = np.array([-2.0, -2.0]), np.array([2.0, 2.0])
    problem = SearchProblem(_rosenbrock, lo, hi, batch)
    stage = StageConfig("scipy.differential_evolution", budget, 60.0, ftol_rel=1e-12, population=10)
    out = run_stage(stage, problem, np.zeros(2), seed=3)
    # one call per generation: popsize 10 x dim 2, rounded up to 32 by the Sobol start
    assert min(sizes[:-1]) == 32 and sum(sizes) == out.n_evaluations
    assert out.n_evaluations == len(seen) <= budget
    if budget == 150:  # the last generation is cut at the budget, as one at a time would be
        assert out.n_evaluations == 150 and out.status == "budget"
    assert out.best_f == min(seen)
    assert _rosenbrock(out.best_z) == out.best_f
    if budget > 500:
        assert out.best_f < 1e-2  # it converges towards (1, 1)


def _vehicle_with_differential_evolution(budget: int):
    """The shipped vehicle config with a differential-evolution global stage only."""
    setup = prepare(load_config(ROOT / "configs" / "vehicle_primary.yaml"))
    opt = setup.config.optimisation
    g = StageConfig("scipy.differential_evolution", budget, 60.0, population=4)
    return replace(setup, config=replace(setup.config, optimisation=replace(
        opt, global_stage=g, local_stage=None)))  # fmt: skip


def test_search_batches_equal_single_evaluations():
    """Through lmopt's search: every batch-evaluated candidate's cost equals a fresh
    one-at-a-time evaluation of the same element values."""
    setup = _vehicle_with_differential_evolution(64)
    net = setup.networks[3]
    ev = make_evaluator(setup, net)
    out = search(setup, ev, element_plan(setup.config, net), seed=1)
    assert 0 < len(out.values) <= 64
    for v, c in list(zip(out.values, out.costs, strict=True))[:: max(1, len(out.values) // 8)]:
        assert ev.evaluate(v).cost == pytest.approx(c, rel=1e-11)
    assert out.stages[0].best_cost == pytest.approx(float(np.min(out.costs)), rel=0)


def test_search_batches_take_the_stability_verdict_and_keep_the_history(monkeypatch):
    """The global stage's generations are evaluated with the shared line's stability
    verdict (evaluate_batch(verdict=True)); the history (every candidate's element values,
    cost and feasibility) is the one a search with every candidate's certified pole makes."""
    from lmopt.dynamics.stability_verdict import StabilityVerdict
    from lmopt.optimisation.evaluator import DesignEvaluator

    setup = _vehicle_with_differential_evolution(96)
    net = setup.networks[4]
    plan = element_plan(setup.config, net)
    certified: list[int] = []
    real = StabilityVerdict.certified_stable

    def counting(self, admittances, margin=0.0):
        out = real(self, admittances, margin)
        certified.append(sum(rep is not None for rep in out))
        return out

    monkeypatch.setattr(StabilityVerdict, "certified_stable", counting)
    with_verdict = search(setup, make_evaluator(setup, net), plan, seed=2)
    assert sum(certified) > 0  # generations went through the shared line
    real_batch = DesignEvaluator.evaluate_batch
    monkeypatch.setattr(
        DesignEvaluator,
        "evaluate_batch",
        lambda self, values, rational=None, verdict=False: real_batch(self, values, rational),
    )
    n_before = len(certified)
    with_poles = search(setup, make_evaluator(setup, net), plan, seed=2)
    assert len(certified) == n_before  # no verdict in the second search
    np.testing.assert_array_equal(np.array(with_verdict.values), np.array(with_poles.values))
    np.testing.assert_allclose(with_verdict.costs, with_poles.costs, rtol=1e-12)
    np.testing.assert_array_equal(with_verdict.feasible, with_poles.feasible)
    assert with_verdict.feasible.any() and not with_verdict.feasible.all()
