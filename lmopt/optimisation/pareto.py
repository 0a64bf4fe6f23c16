"""The Pareto sweep: weights between a config's two cost terms for one network."""

from __future__ import annotations

import numpy as np

from lmopt.devices.networks import Network
from lmopt.errors import InputError
from lmopt.model.setup import Setup
from lmopt.optimisation.search import network_seed, search
from lmopt.optimisation.terms import (
    build_cost,
    element_plan,
    make_evaluator,
)


def pareto_sweep(
    setup: Setup, network: Network, n_points: int, *, quick: bool = False
) -> dict[str, np.ndarray]:
    """Optimise ``(1 - w) J1 / J1_base + w J2 / J2_base`` for ``n_points`` weights w in [0, 1].

    ``J1``, ``J2`` are the config's two cost terms (e.g. comfort and wear),
    each aggregated over the operating points and normalised by its value for
    the baseline design. Returns the front: weights, the two term values (in
    their units) and the element values of each optimum, and feasibility.
    """
    opt = setup.config.optimisation
    pareto_request(setup, network.name, n_points)
    term_evals = [
        make_evaluator(setup, network, term_weights=w, constraints=False)
        for w in ((1.0, 0.0), (0.0, 1.0))
    ]
    base_terms = [
        make_evaluator(setup, setup.baseline, term_weights=w, constraints=False)
        .evaluate(setup.baseline_values)
        .cost
        for w in ((1.0, 0.0), (0.0, 1.0))
    ]
    plan = element_plan(setup.config, network)
    seed = network_seed(opt.seed, network.name)
    weights = np.linspace(0.0, 1.0, n_points)
    front, vals, feas = [], [], []
    for w in weights:
        ev = make_evaluator(
            setup, network, term_weights=((1 - w) / base_terms[0], w / base_terms[1])
        )
        out = search(setup, ev, plan, seed, quick=quick, name=f"{network.name} pareto w={w:.3g}")
        best = out.values[out.best]
        front.append([te.evaluate(best).cost for te in term_evals])
        vals.append(best)
        feas.append(bool(out.feasible[out.best]))
    return {
        "pareto_weight": weights,
        "pareto_terms": np.array([t.name for t in build_cost(setup).terms]),
        "pareto_cost": np.array(front),
        "pareto_baseline_cost": np.array(base_terms),
        "pareto_values": np.array(vals),
        "pareto_feasible": np.array(feas),
    }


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
