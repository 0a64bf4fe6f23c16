"""One network of a run: its search, its Pareto sweep, its flags and its stored result.

:func:`optimise_network` runs the global then local search over one network's free element
values (in log10), warm-started from the optima of the networks it contains and from its
own sweep's feasible points, and assembles the :class:`~lmopt.io.results.NetworkResult`
that :mod:`lmopt.optimisation.run` writes: the optimum's reported quantities at every
operating point, the baseline's, the flags (:func:`optimum_flags`) and the history.
:func:`network_task` is the task function of a run's executor; :func:`failed_result` the
record of a network whose search raised.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence

import numpy as np

from lmopt.devices.group_design import is_grouped
from lmopt.devices.networks import Network
from lmopt.io import results as res
from lmopt.io.group_results import group_extra
from lmopt.model.setup import Setup
from lmopt.optimisation.executors import (
    Task,
)
from lmopt.optimisation.flags import (
    Flag,
    at_bound_flags,
    device_mass,
    device_mode_flags,
    negligible_flags,
    reduces_to_flag,
    worse_than_baseline_flag,
)
from lmopt.optimisation.pareto import (
    pareto_front,
    pareto_point,
    pareto_request,
    pareto_starts,
    pareto_units,
)
from lmopt.optimisation.reported import (
    curving_report,
    for_baseline,
    network_critical_speed,
    point_report,
    stored_poles,
)
from lmopt.optimisation.search import baseline_cost, network_seed, response_of, search
from lmopt.optimisation.spectrum import spectrum_of
from lmopt.optimisation.speed_curve import speed_curve
from lmopt.optimisation.term_builder import (
    build_cost,
    build_term,
    element_plan,
    make_evaluator,
)
from lmopt.optimisation.warmstart import WarmStart

LOG = logging.getLogger("lmopt")


def failed_result(setup: Setup, network: Network, reason: str) -> res.NetworkResult:
    """The record of a network whose search raised or whose worker was lost: status ``failed``."""
    n = len(network.elements)
    plan = element_plan(setup.config, network)
    cost = build_cost(setup)
    try:
        base = float(baseline_cost(setup))
    except Exception:
        base = float("nan")
    return res.NetworkResult.without_history(
        name=network.name,
        expression=network.expression,
        cost_name=cost.name,
        cost_unit=cost.unit,
        status="failed",
        message=reason,
        element_names=network.element_names,
        units=[e.unit for e in network.elements],
        lower=plan.lower,
        upper=plan.upper,
        best_values=np.full(n, np.nan),
        best_cost=float("nan"),
        baseline_values=setup.baseline_values,
        baseline_element_names=setup.baseline.element_names,
        baseline_network=setup.baseline.name,
        baseline_cost=base,
        improvement_pct=float("nan"),
        n_evaluations=0,
        wall_s=float("nan"),
        seed=network_seed(setup.config.optimisation.seed, network.name),
    )


def baseline_start(setup: Setup, network: Network, plan) -> np.ndarray | None:
    """The baseline's values as a start for its own network (None for the others, or when
    the baseline lies outside the bounds or differs in a fixed element)."""
    if network.name != setup.baseline.name or network.element_names != (
        setup.baseline.element_names
    ):
        return None
    v = np.asarray(setup.baseline_values, dtype=float)
    fixed = np.setdiff1d(np.arange(v.size), plan.free)
    inside = np.all(v[plan.free] >= plan.lower[plan.free]) and np.all(
        v[plan.free] <= plan.upper[plan.free]
    )
    if not inside or not np.allclose(v[fixed], plan.start[fixed], rtol=1e-12, atol=0.0):
        return None
    return v


def optimum_flags(
    setup: Setup, network: Network, plan, values: np.ndarray, cost: float, base_cost: float
) -> list[Flag]:
    """``at_bound``, ``reduces_to`` and ``worse_than_baseline`` at one optimum
    (:mod:`lmopt.optimisation.flags`)."""
    if not np.isfinite(cost):
        return []

    def cost_of(net: Network, v: np.ndarray) -> float:
        out = make_evaluator(setup, net).evaluate(v)
        return out.cost if out.feasible else float("nan")

    flags = at_bound_flags(network, values, plan.lower, plan.upper, plan.free)
    if is_grouped(network):  # one group's network at a time
        from lmopt.optimisation.group_flags import group_reduces_to_flags

        flags += group_reduces_to_flags(
            network, values, plan.lower, plan.upper, plan.free, cost, cost_of, setup.networks
        )
        red = None
    else:
        red = reduces_to_flag(
            network, values, plan.lower, plan.upper, plan.free, cost, cost_of, setup.networks
        )
    worse = worse_than_baseline_flag(cost, base_cost, network.name == setup.baseline.name)
    realism: list[Flag] = []
    band, label = cost_band(setup)
    if band is not None and is_grouped(network):  # each group's network as one device
        from lmopt.optimisation.group_flags import group_realism_flags

        realism = group_realism_flags(network, values, band, setup.model.M, setup.location, label)
    elif band is not None and network.tree is not None:
        mass = device_mass(setup.model.M, setup.location.U)
        realism = negligible_flags(network, values, band, mass, label)
        realism += device_mode_flags(network, values, band, label)
    return flags + [f for f in (red, worse) if f is not None] + realism


def cost_band(setup: Setup) -> tuple[tuple[float, float] | None, str]:
    """The frequency band (Hz) the realism flags judge a device in, and its name: the
    weighted cost terms' ``f_min_hz .. f_max_hz``; for a cost without one (h2, time)
    a decade either side of the baseline's modes."""
    terms = [c for c in setup.config.optimisation.costs if c.weight > 0]
    lims = [(c.params.get("f_min_hz"), c.params.get("f_max_hz")) for c in terms]
    if lims and all(lo is not None and hi is not None for lo, hi in lims):
        return (min(float(lo) for lo, _ in lims), max(float(hi) for _, hi in lims)), (
            "the cost's band"
        )
    from lmopt.dynamics.statespace import physical_poles

    m = setup.model
    adm = setup.baseline.rational(setup.baseline_values)
    f = np.abs(physical_poles(m.M, m.C, m.K, setup.location, adm)) / (2.0 * np.pi)
    f = f[f > 1e-9 * max(float(np.max(f, initial=0.0)), 1e-300)]
    if f.size == 0:
        return None, ""
    return (float(f.min()) / 10.0, float(f.max()) * 10.0), "the band of the baseline's modes"


def network_task(setup: Setup, task: Task) -> res.NetworkResult:
    """The task function of a run (:mod:`lmopt.optimisation.executors`): one network's
    search with its Pareto sweep, or one weight of the sweep."""
    net = next(n for n in setup.networks if n.name == task.network)
    if task.weight >= 0:
        return pareto_point(setup, net, task.weight, task.pareto, quick=task.quick)
    kw = {"warm": task.warm} if task.warm else {}
    return optimise_network(setup, net, quick=task.quick, pareto=task.pareto, **kw)


def optimise_network(
    setup: Setup,
    network: Network,
    *,
    quick: bool = False,
    pareto: int = 0,
    warm: Sequence[WarmStart] = (),
) -> res.NetworkResult:
    """Global then local search over one network's free element values (in log10).

    With ``pareto > 1`` a sweep of that many weights between the config's two
    cost terms is run first and stored under ``extra/pareto_*``; its feasible optima
    join the warm starts (:func:`lmopt.optimisation.pareto.pareto_starts`), as in a
    run, where each weight is a task of its own. ``warm`` are start points from
    contained networks' optima (:func:`lmopt.optimisation.warmstart.warm_starts`) and
    from the network's sweep, evaluated first and stored under ``extra/warm_start_*``
    (source network, element at its limit or the sweep's weight, cost here, the
    source's cost).
    """
    config = setup.config
    opt = config.optimisation
    cost = build_cost(setup)
    base_cost = baseline_cost(setup)
    plan = element_plan(config, network)
    evaluator = make_evaluator(setup, network)
    evaluator.check(plan.start)
    seed = network_seed(opt.seed, network.name)
    t0 = time.perf_counter()
    pareto_extra: dict[str, np.ndarray] = {}
    if pareto > 1:
        pareto_request(setup, network.name, pareto)
        points = [pareto_point(setup, network, k, pareto, quick=quick) for k in range(pareto)]
        pareto_extra = pareto_front(setup, points)
        warm = [*warm, *pareto_starts(network.name, points)]
    starts = [w.values for w in warm]
    found = search(
        setup,
        evaluator,
        plan,
        seed,
        quick=quick,
        name=network.name,
        starts=starts,
        baseline_start=baseline_start(setup, network, plan),
    )
    hist_v, costs, feas = found.values, found.costs, found.feasible
    stages, status, message = found.stages, found.status, found.message
    best = found.best
    best_values = hist_v[best]
    base, base_values = setup.baseline, setup.baseline_values
    f, r_base = for_baseline(setup, "response", lambda: response_of(setup, cost, base, base_values))
    _, r_opt = response_of(setup, cost, network, best_values)
    # every physical pole at the optimum (first export), by dense eigenvalues once (the
    # evaluator of a large model only certifies the least damped one); for a large model
    # the certified least-damped pair of each export (reported.stored_poles)
    best_poles, poles_note = stored_poles(setup, network, best_values)
    base_poles, _ = for_baseline(setup, "poles", lambda: stored_poles(setup, base, base_values))
    base_adm = setup.baseline.rational(setup.baseline_values)
    best_adm = network.rational(best_values)
    term0 = cost.terms[0]
    extra_units = {"response": term0.response_unit(setup.input_names)}
    # an infeasible network has no cost: its penalty stays in the history only
    best_cost = float(costs[best]) if feas[best] else float("nan")
    extra = {"free": np.isin(np.arange(len(network.elements)), plan.free)}
    if warm and plan.free.size:
        extra["warm_start_from"] = np.array([w.source for w in warm])
        extra["warm_start_element"] = np.array(
            [f"{w.element}->{w.limit}" if w.limit else w.element for w in warm]
        )
        extra["warm_start_cost"] = np.array(found.start_costs, dtype=float)
        extra["warm_start_source_cost"] = np.array([w.source_cost for w in warm])
    if opt.report:

        def report_values(who: Network, v: np.ndarray) -> list[float]:
            outs = [
                make_evaluator(setup, who, constraints=False, cost_terms=[cc]).evaluate(v)
                for cc in opt.report
            ]
            return [out.cost if out.feasible else np.nan for out in outs]

        names = [build_term(setup, setup.points[0], cc).name for cc in opt.report]
        base_r = for_baseline(setup, "report", lambda: report_values(base, base_values))
        opt_r = report_values(network, best_values)
        extra["report_names"] = np.array(names)
        extra["report_baseline"] = np.array(base_r)
        extra["report_optimum"] = np.array(opt_r)
        units = [build_term(setup, setup.points[0], cc).unit for cc in opt.report]
        extra["report_units"] = np.array(units)
        if len(set(units)) == 1:
            extra_units["report_baseline"] = extra_units["report_optimum"] = units[0]
    if setup.curving:
        cb = for_baseline(setup, "curving", lambda: curving_report(setup, base, base_values))
        co = curving_report(setup, network, best_values)
        extra["curving_names"] = np.array([o.name for o in setup.curving[0].outputs])
        extra["curving_baseline"] = cb["values"]  # (n_points, n_outputs)
        extra["curving_optimum"] = co["values"]
        extra["curving_tgamma"] = np.array([cb["tgamma"], co["tgamma"]])  # N, (2, n_points)
        extra_units["curving_tgamma"] = "N"
        extra["curving_units"] = np.array([o.unit for o in setup.curving[0].outputs])
        extra_units["curving_baseline"] = extra_units["curving_optimum"] = (
            "per output, see curving_units"
        )
    if len(setup.points) > 1:
        rep_opt = point_report(setup, network, best_values)
        rep_base = for_baseline(setup, "points", lambda: point_report(setup, base, base_values))
        extra.update(rep_opt)
        extra["baseline_point_max_real_per_s"] = rep_base["point_max_real_per_s"]
        extra["baseline_point_cost"] = rep_base["point_cost"]
        extra["point_names"] = np.array([p.name for p in setup.points])
    cs_base = for_baseline(
        setup, "critical_speed", lambda: network_critical_speed(setup, base, base_values)
    )
    if cs_base is not None:
        cs_opt = network_critical_speed(setup, network, best_values)
        extra["critical_speed_m_s"] = np.array([cs_base.speed_m_s, cs_opt.speed_m_s])
        extra["critical_speed_error_m_s"] = np.array([cs_base.error_m_s, cs_opt.error_m_s])
        extra["critical_speed_method"] = np.array(cs_opt.method, dtype=str)
        extra["critical_speed_note"] = np.array(cs_opt.note, dtype=str)
        curve = speed_curve(  # the critical-speed figure's curves: baseline, optimum
            setup,
            [(base, base_values), (network, best_values)],
            [cs_base.speed_m_s, cs_opt.speed_m_s],
        )
        if curve is not None:
            extra.update(curve)
            extra_units["speed_curve_m_s"] = "m/s"
            extra_units["speed_curve_max_real_per_s"] = "1/s"
            extra_units["speed_curve_frequency_hz"] = "Hz"
    if pareto_extra:
        extra_units.update(pareto_units(setup))
    if opt.constraints:  # each constraint's value at the optimum, at its worst export
        at_opt = evaluator.evaluate(best_values).constraint_values
        cnames, cvals = [], []
        for k in opt.constraints:
            label = build_term(setup, setup.points[0], k.cost).name
            vals = [v for key, v in at_opt.items() if key.partition(":")[2] == label]
            cnames.append(label)
            cvals.append(max(vals) if vals else np.nan)
        extra["constraint_names"] = np.array(cnames, dtype=str)
        extra["constraint_values"] = np.array(cvals, dtype=float)
        extra["constraint_limits"] = np.array([k.max for k in opt.constraints], dtype=float)
    # -max Re p over the operating points at the optimum, 1/s (what limits a design)
    extra["stability_margin_per_s"] = np.array(float(evaluator.evaluate(best_values).margin))
    improvement = 100.0 * (base_cost - best_cost) / base_cost if feas[best] else float("nan")
    flags = optimum_flags(setup, network, plan, best_values, best_cost, base_cost)
    if poles_note:
        extra["poles_note"] = np.array(poles_note, dtype=str)
    for fl in flags:  # the simpler network the optimum is, for the recommendation
        if fl.kind == "reduces_to" and "group" not in fl.data:  # a group's: message only
            extra["reduced_expression"] = np.array(fl.data["expression"], dtype=str)
            extra["reduced_network"] = np.array(fl.data["network"], dtype=str)
            extra["reduced_cost"] = np.array(fl.data["cost"], dtype=float)
    extra["flags"] = np.array([f.kind for f in flags], dtype=str)
    extra["flag_messages"] = np.array([f.message for f in flags], dtype=str)
    if is_grouped(network):  # one Y_g(s) per group (no single admittance)
        extra.update(group_extra(network, best_adm, base, base_adm))
        best_adm = base_adm = None
    return res.NetworkResult(
        name=network.name,
        expression=network.expression,
        cost_name=cost.name,
        cost_unit=cost.unit,
        status=status,
        message=message,
        element_names=network.element_names,
        units=[e.unit for e in network.elements],
        lower=plan.lower,
        upper=plan.upper,
        best_values=best_values,
        best_cost=best_cost,
        baseline_values=setup.baseline_values,
        baseline_element_names=setup.baseline.element_names,
        baseline_network=setup.baseline.name,
        baseline_cost=base_cost,
        improvement_pct=improvement,
        n_evaluations=len(costs),
        wall_s=time.perf_counter() - t0,
        seed=seed,
        stages=stages,
        history_values=np.array(hist_v).reshape(len(hist_v), len(network.elements)),
        history_cost=costs,
        history_feasible=feas,
        frequency_hz=f,
        response_baseline=r_base,
        response_optimum=r_opt,
        poles=best_poles,
        extra={**extra, **pareto_extra},
        extra_units=extra_units,
        admittance_num=None if best_adm is None else best_adm.num,
        admittance_den=None if best_adm is None else best_adm.den,
        baseline_admittance_num=None if base_adm is None else base_adm.num,
        baseline_admittance_den=None if base_adm is None else base_adm.den,
        baseline_poles=base_poles,
        spectrum=spectrum_of(setup, network, best_values, extra.get("point_cost")),
    )
