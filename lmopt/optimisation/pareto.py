"""The Pareto sweep: weights between a config's two cost terms for one network."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lmopt.devices.networks import Network
from lmopt.errors import InputError
from lmopt.model.setup import Setup
from lmopt.optimisation.reported import for_baseline
from lmopt.optimisation.search import network_seed, search
from lmopt.optimisation.term_builder import (
    build_cost,
    element_plan,
    make_evaluator,
)
from lmopt.optimisation.warmstart import WarmStart

__all__ = [
    "ParetoPoint",
    "pareto_baseline",
    "pareto_front",
    "pareto_point",
    "pareto_request",
    "pareto_starts",
    "pareto_sweep",
    "pareto_units",
    "pareto_weights",
]


@dataclass(frozen=True)
class ParetoPoint:
    """One weight of a sweep: its search's optimum.

    Attributes
    ----------
    index: the weight's position in the sweep.
    weight: w in [0, 1], the second term's share.
    costs: the two terms at the optimum, in their units, shape (2,).
    values: the optimum's element values, shape (p,).
    feasible: whether the optimum is feasible.
    """

    index: int
    weight: float
    costs: np.ndarray
    values: np.ndarray
    feasible: bool


def pareto_weights(n_points: int) -> np.ndarray:
    """The sweep's weights w: ``n_points`` evenly from 0 to 1."""
    return np.linspace(0.0, 1.0, n_points)


def _term_evaluators(setup: Setup, network: Network) -> list:
    return [
        make_evaluator(setup, network, term_weights=w, constraints=False)
        for w in ((1.0, 0.0), (0.0, 1.0))
    ]


def pareto_baseline(setup: Setup) -> list[float]:
    """The two cost terms of the baseline design (the sweep's normalisation; once per
    setup, not per weight)."""
    return for_baseline(
        setup,
        "pareto terms",
        lambda: [
            te.evaluate(setup.baseline_values).cost
            for te in _term_evaluators(setup, setup.baseline)
        ],
    )


def pareto_point(
    setup: Setup, network: Network, index: int, n_points: int, *, quick: bool = False
) -> ParetoPoint:
    """The search of one weight of an ``n_points`` sweep (an independent task of a run)."""
    opt = setup.config.optimisation
    base_terms = pareto_baseline(setup)
    w = float(pareto_weights(n_points)[index])
    plan = element_plan(setup.config, network)
    seed = network_seed(opt.seed, network.name)
    ev = make_evaluator(setup, network, term_weights=((1 - w) / base_terms[0], w / base_terms[1]))
    out = search(setup, ev, plan, seed, quick=quick, name=f"{network.name} pareto w={w:.3g}")
    best = out.values[out.best]
    costs = np.array([te.evaluate(best).cost for te in _term_evaluators(setup, network)])
    return ParetoPoint(index, w, costs, np.asarray(best), bool(out.feasible[out.best]))


def pareto_starts(network: str, points: Sequence[ParetoPoint]) -> list[WarmStart]:
    """The feasible optima of a network's sweep as start points of its own search.

    The sweep's searches run on other objectives, from other starts; at the weight that
    matches the run's cost, or near it, their optimum may lie in a basin the network's
    own search did not reach. Its search evaluates these first and refines the best
    from there when it beats its own result (:func:`lmopt.optimisation.search.search`),
    so the reported optimum is no worse than any feasible point of the front.
    ``element`` names the weight (``"pareto w=0"``), ``limit`` is empty and
    ``source_cost`` NaN (the point's cost on the run's cost is the search's
    ``warm_start_cost``).
    """
    return [
        WarmStart(network, f"pareto w={p.weight:.3g}", "", np.asarray(p.values, float), np.nan)
        for p in sorted(points, key=lambda p: p.index)
        if p.feasible
    ]


def pareto_front(setup: Setup, points: Sequence[ParetoPoint]) -> dict[str, np.ndarray]:
    """The ``extra/pareto_*`` datasets of a sweep from its points (in any order)."""
    pts = sorted(points, key=lambda p: p.index)
    return {
        "pareto_weight": np.array([p.weight for p in pts]),
        "pareto_terms": np.array([t.name for t in build_cost(setup).terms]),
        "pareto_term_units": np.array([t.unit for t in build_cost(setup).terms]),
        "pareto_cost": np.array([p.costs for p in pts]),
        "pareto_baseline_cost": np.array(pareto_baseline(setup)),
        "pareto_values": np.array([p.values for p in pts]),
        "pareto_feasible": np.array([p.feasible for p in pts]),
    }


def pareto_units(setup: Setup) -> dict[str, str]:
    """The units of the ``extra/pareto_*`` datasets the results file cannot derive."""
    units = {"pareto_values": "per element, see units"}
    pu = {t.unit for t in build_cost(setup).terms}
    if len(pu) == 1:
        units["pareto_cost"] = units["pareto_baseline_cost"] = pu.pop()
    return units


def pareto_sweep(
    setup: Setup, network: Network, n_points: int, *, quick: bool = False
) -> dict[str, np.ndarray]:
    """Optimise ``(1 - w) J1 / J1_base + w J2 / J2_base`` for ``n_points`` weights w in [0, 1].

    ``J1``, ``J2`` are the config's two cost terms (e.g. comfort and wear),
    each aggregated over the operating points and normalised by its value for
    the baseline design. Returns the front: weights, the two term values (in
    their units) and the element values of each optimum, and feasibility. One
    weight after the other; a run sends each weight as a task of its own
    (:func:`pareto_point`), with the same results.
    """
    pareto_request(setup, network.name, n_points)
    return pareto_front(
        setup, [pareto_point(setup, network, k, n_points, quick=quick) for k in range(n_points)]
    )


def pareto_request(setup: Setup, network: str | None, n_points: int) -> tuple[str, int]:
    """Check a Pareto sweep request against a setup; returns ``(network name, N)``.

    The network defaults to the configuration's first (``"all"``: every network); the
    configuration must
    have exactly two cost terms (e.g. comfort and wear).
    """
    names = [n.name for n in setup.networks]
    target = network or names[0]
    if target not in [*names, "all"]:
        raise InputError(
            f"network '{target}' is not among the config's networks {names}",
            file=str(setup.config.path),
            key="--pareto-network",
        )
    n_costs = len(setup.config.optimisation.costs)
    if n_costs != 2:
        raise InputError(
            "--pareto needs exactly two cost terms (e.g. comfort and wear) under "
            f"'optimisation.cost'; the config has {n_costs}",
            file=str(setup.config.path),
            key="optimisation.cost",
        )
    return target, n_points
