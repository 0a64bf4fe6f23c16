"""Cost terms and evaluators built from the configuration, per operating point.

Each term is built by its registered cost type (:mod:`lmopt.optimisation.cost_terms`),
once per setup and operating point; the evaluators combine them with the stability
requirements.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from lmopt.config import Config, CostConfig
from lmopt.devices.networks import Network
from lmopt.errors import InputError
from lmopt.model.setup import OperatingPoint, Setup
from lmopt.optimisation.cost_terms import TermSource, cost_type, design_model
from lmopt.optimisation.cost_terms.source import engine_options
from lmopt.optimisation.costs import CostTerm, WeightedCost
from lmopt.optimisation.evaluator import (
    DesignEvaluator,
    OperatingPointsEvaluator,
    StabilityRequirement,
)
from lmopt.optimisation.speed_exports import speed_exports, speed_model

FAST_STABILITY_MIN_DOFS = 50
"""Models with at least this many DOFs get the fast stability precompute (below it dense
eigenvalues per candidate are cheaper than any precompute)."""


def fast_stability(setup: Setup, point: OperatingPoint):
    """The certified fast stability precompute of one export for one candidate at a time
    (None for small models: dense eigenvalues are cheaper there); see
    :func:`stability_precompute`."""
    return stability_precompute(setup, point) if point.model.n >= FAST_STABILITY_MIN_DOFS else None


def stability_precompute(setup: Setup, point: OperatingPoint):
    """The certified stability precompute of one export, any size: one candidate at a time
    above :data:`FAST_STABILITY_MIN_DOFS` (:func:`fast_stability`), and the shared line's
    verdict of a population's batches at every size
    (:meth:`lmopt.dynamics.stability.StabilityPrecompute.verdict_batch`).

    With the baseline as reference and the operating point's shared eigendecomposition
    (:func:`prepare_point`) when that is usable, else with its own default reference.
    """
    key = ("stability", point.name)
    if key not in setup.cache:
        from lmopt.dynamics.stability import StabilityPrecompute

        m = point.model
        sp = None
        basis = setup.cache.get(("basis", point.name))
        modes = basis.modes(setup.location.U) if basis is not None else None
        try:
            if modes is not None:
                sp = StabilityPrecompute(
                    m.M, m.C, m.K, setup.location, engine_options(setup)["Y_ref"], modes=modes
                )
            if sp is None or not sp.available:
                sp = StabilityPrecompute(m.M, m.C, m.K, setup.location)
        except (ValueError, np.linalg.LinAlgError):
            if m.n >= FAST_STABILITY_MIN_DOFS:
                raise
            sp = None  # a small model keeps dense eigenvalues in batches too
        setup.cache[key] = sp
    return setup.cache[key]


def prepare_point(setup: Setup, point: OperatingPoint) -> None:
    """Every precompute of one operating point, once, from one eigendecomposition.

    One :class:`lmopt.dynamics.frequency.ModalBasis` of the point's model and the baseline
    reference (its shift chosen for all the point's frequency grids together) serves the
    frequency precompute of every cost, constraint and report term and the stability
    precompute; it is dropped afterwards (it holds about ``(2n)^2`` complex numbers).
    Networks only change the admittance, so nothing here is repeated per network.
    """
    key = ("prepared", point.name)
    opt = setup.config.optimisation
    if key in setup.cache or opt is None:
        return
    ccs = [*opt.costs, *(k.cost for k in opt.constraints), *opt.report]
    grids = [
        2j * np.pi * np.logspace(np.log10(c.params["f_min_hz"]),
                                 np.log10(c.params["f_max_hz"]), c.params["n_frequencies"])
        for c in ccs
        if cost_type(c.type).on_band(c.params)
    ]  # fmt: skip
    eng = engine_options(setup)
    basis = None
    if grids and eng["method"] in ("auto", "modal"):
        from lmopt.dynamics.frequency import ModalBasis

        m = point.model
        basis = ModalBasis.compute(
            m.M, m.C, m.K, setup.location.U, np.concatenate(grids), eng["Y_ref"]
        )
    setup.cache[("basis", point.name)] = basis
    try:
        for cc in ccs:
            engine = getattr(build_term(setup, point, cc), "engine", None)
            if engine is not None:
                engine.build(basis)
        stability_precompute(setup, point)
    finally:
        del setup.cache[("basis", point.name)]
    setup.cache[key] = True


PARALLEL_PREPARE_MIN_DOFS = 200
"""Models with at least this many DOFs prepare their operating points in parallel threads
(:func:`prepare_points`); below, one after the other (each takes milliseconds)."""


PARALLEL_PREPARE_THREADS = 4
"""Points prepared at once by default, even on fewer cores: three points on two cores
finish in about 1.5 eigendecompositions' time instead of two (each holds about 1 GB at
n = 2000 meanwhile)."""


def prepare_points(setup: Setup, threads: int | None = None) -> None:
    """:func:`prepare_point` of every operating point, up to ``threads`` at once.

    Each point's precompute is one eigendecomposition (LAPACK, which releases the GIL)
    and what is built from it, independent of the other points', so threads overlap
    them: at n = 2000 each takes about 40 s on one core. The results are those of
    one point after the other (``threads`` default: the CPU count, at least
    :data:`PARALLEL_PREPARE_THREADS`).
    """
    todo = [p for p in setup.points if ("prepared", p.name) not in setup.cache]
    n = min(len(todo), threads or max(os.cpu_count() or 1, PARALLEL_PREPARE_THREADS))
    if n <= 1 or setup.model.n < PARALLEL_PREPARE_MIN_DOFS:
        for point in todo:
            prepare_point(setup, point)
        return
    with ThreadPoolExecutor(n, thread_name_prefix="lmopt-prepare") as pool:
        list(pool.map(lambda point: prepare_point(setup, point), todo))


def build_term(setup: Setup, point: OperatingPoint, cc: CostConfig) -> CostTerm:
    """One cost term at one operating point (built once per setup: terms do not depend on
    the network, and their frequency precomputes are reused by every network)."""
    key = ("term", point.name, cc.key, setup.config.optimisation.frequency_method)
    if key not in setup.cache:
        setup.cache[key] = _build_term(setup, point, cc)
    return setup.cache[key]


def _build_term(setup: Setup, point: OperatingPoint, cc: CostConfig) -> CostTerm:
    return cost_type(cc.type).build(TermSource(setup, point, cc))


def build_cost(
    setup: Setup,
    point: OperatingPoint | None = None,
    term_weights: tuple[float, ...] | None = None,
) -> WeightedCost:
    """The weighted cost the configuration describes, at one operating point (default: first)."""
    opt = setup.config.optimisation
    if opt is None:
        raise InputError(
            "the configuration has no 'optimisation' section", file=str(setup.config.path)
        )
    point = point or setup.points[0]
    terms = tuple(build_term(setup, point, cc) for cc in opt.costs)
    weights = term_weights if term_weights is not None else tuple(c.weight for c in opt.costs)
    return WeightedCost(terms, tuple(weights))


def build_all_terms(setup: Setup) -> None:
    """Build every cost, constraint and report term at every operating point (bad input
    such as a missing spectrum table or geometry file is reported now, not mid-run)."""
    opt = setup.config.optimisation
    if opt is None:
        return
    for point in setup.points:
        for cc in [*opt.costs, *(k.cost for k in opt.constraints), *opt.report]:
            build_term(setup, point, cc)


def make_evaluator(
    setup: Setup,
    network: Network,
    *,
    constraints: bool = True,
    term_weights: tuple[float, ...] | None = None,
    cost_terms: list[CostConfig] | None = None,
) -> OperatingPointsEvaluator:
    """Cost, constraints and stability of ``network`` at every operating point.

    ``term_weights`` replaces the configured weights of the cost terms (Pareto
    sweeps); ``cost_terms`` replaces the terms themselves (reported quantities).
    """
    opt = setup.config.optimisation
    if opt is None:
        raise InputError(
            "the configuration has no 'optimisation' section", file=str(setup.config.path)
        )
    points = []
    for point in setup.points:
        prepare_point(setup, point)
        cons = [(build_term(setup, point, k.cost), k.max) for k in opt.constraints]
        if not constraints:
            cons = []
        ev = DesignEvaluator(
            design_model(setup, point),
            network,
            build_cost(setup, point, term_weights)
            if cost_terms is None
            else WeightedCost(
                tuple(build_term(setup, point, cc) for cc in cost_terms),
                tuple(1.0 for _ in cost_terms),
            ),
            setup.config.stability,
            cons,
            fast_stability(setup, point),
            stability_precompute(setup, point),
        )
        points.append((point.name, point.weight, ev))
    reqs = [critical_speed_requirement(setup, network)] if constraints else []
    return OperatingPointsEvaluator(
        points, setup.config.aggregate, [r for r in reqs if r is not None]
    )


def critical_speed_requirement(setup: Setup, network: Network) -> StabilityRequirement | None:
    """Stable at ``stability.critical_speed_min`` on the speed-parametric model (None when
    not configured).

    Raises
    ------
    InputError
        The exports do not give a speed-parametric model (the hold-out check failed or
        fewer than three speeds) and none is at that speed.
    """
    v_min = setup.config.stability.critical_speed_min
    if v_min is None:
        return None
    key = ("critical_speed_model", v_min)
    if key not in setup.cache:
        exact = [p for p in speed_exports(setup) if p.speed_m_s == v_min]
        sm = speed_model(setup)
        if exact:
            m = exact[0].model
            M, C, K = m.M, m.C, m.K
        elif sm is not None and sm.ok:
            M, C, K = sm.matrices(v_min)
        else:
            why = "fewer than two exports give a speed" if sm is None else sm.describe()
            raise InputError(
                f"stability.critical_speed_min = {v_min:g} m/s needs a speed-parametric model "
                f"from the exports or an export at that speed; the exports are: {why}. Add "
                "exports (operating_points or stability.exports) at more speeds, or one at "
                f"{v_min:g} m/s",
                file=str(setup.config.path),
                key="stability.critical_speed_min",
            )
        fast = None
        if M.shape[0] >= FAST_STABILITY_MIN_DOFS:
            from lmopt.dynamics.stability import StabilityPrecompute

            fast = StabilityPrecompute(M, C, K, setup.location)
        setup.cache[key] = (M, C, K, fast)
    M, C, K, fast = setup.cache[key]
    return StabilityRequirement(f"stable at {v_min:g} m/s", M, C, K, setup.location, network, fast)


@dataclass(frozen=True)
class ElementPlan:
    """Which elements are free, their bounds, and where the search starts.

    ``start`` holds the fixed elements' values (given, or the network's defaults) and
    the free elements' start values: the configuration's ``start`` when it gives one
    (inside the bounds), else the geometric mean of the element's bounds, so a search
    never starts outside the bounds it searches.
    """

    start: np.ndarray  # full value vector: fixed values and start values in place
    free: np.ndarray  # indices of free elements
    lower: np.ndarray  # bounds of all elements (SI units)
    upper: np.ndarray


def element_plan(config: Config, network: Network) -> ElementPlan:
    """Free/fixed elements and bounds for one network (network file, then config overrides)."""
    opt = config.optimisation
    names = network.element_names
    start = network.defaults
    lower = np.array([e.lower for e in network.elements])
    upper = np.array([e.upper for e in network.elements])
    fixed = np.zeros(len(names), dtype=bool)
    layers = [("optimisation", opt.common)]
    lenient = {"optimisation"}  # settings that apply to the networks that have the element
    if config.groups:  # each group's own settings, on its elements' qualified names
        from lmopt.model.group_setup import qualified_overrides

        for g in config.groups:
            layers.append((g.key, qualified_overrides(g)))
            lenient.add(g.key)
    if network.name in opt.per_network:
        layers.append((f"optimisation.per_network.{network.name}", opt.per_network[network.name]))
    for key, ov in layers:
        for nm, val in ov.fixed.items():
            if nm not in names:
                if key in lenient:
                    continue  # common settings apply to the networks that have the element
                raise InputError(
                    f"network {network.name} has no element '{nm}'; elements: {names}",
                    file=str(config.path),
                    key=f"{key}.fixed",
                )
            i = names.index(nm)
            fixed[i] = True
            if val is not None:
                start[i] = val
        for nm, (lo, hi) in ov.bounds.items():
            if nm not in names:
                if key in lenient:
                    continue
                raise InputError(
                    f"network {network.name} has no element '{nm}'; elements: {names}",
                    file=str(config.path),
                    key=f"{key}.bounds",
                )
            i = names.index(nm)
            lower[i], upper[i] = lo, hi
    given: dict[str, tuple[str, float]] = {}  # element -> (key, start value)
    for key, ov in layers:
        for nm, val in ov.start.items():
            if nm not in names:
                if key in lenient:
                    continue
                raise InputError(
                    f"network {network.name} has no element '{nm}'; elements: {names}",
                    file=str(config.path),
                    key=f"{key}.start",
                )
            given[nm] = (key, float(val))
    for i in np.flatnonzero(~fixed):
        nm = names[i]
        if nm not in given:
            start[i] = float(np.sqrt(lower[i] * upper[i]))
            continue
        key, val = given[nm]
        if not lower[i] <= val <= upper[i]:
            raise InputError(
                f"the start value {val:.6g} of {nm} ({network.name}) is outside its bounds "
                f"[{lower[i]:.6g}, {upper[i]:.6g}]; give a start inside the bounds",
                file=str(config.path),
                key=f"{key}.start.{nm.split('.', 1)[1] if key.startswith('groups[') else nm}",
            )
        start[i] = val
    return ElementPlan(start, np.flatnonzero(~fixed), lower, upper)
