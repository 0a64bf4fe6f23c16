"""The dry run behind ``lmopt check``: stability of the baseline and a summary of the setup.

:func:`evaluate_design` evaluates one design exactly as the optimiser does (it is
:func:`lmopt.evaluate` on a prepared setup); :func:`check_summary` prints the
baseline's cost terms through it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from lmopt.config import (
    StabilityConfig,
)
from lmopt.devices.group_design import is_grouped
from lmopt.devices.networks import Network
from lmopt.dynamics.statespace import (
    at_origin,
    least_damped,
    physical_poles,
    stability_margin,
    without_rigid_body,
)
from lmopt.model.setup import Setup
from lmopt.optimisation.term_builder import build_term, element_plan, make_evaluator

__all__ = ["DesignEvaluation", "check_summary", "evaluate_design", "is_stable"]


def is_stable(poles: np.ndarray, stability: StabilityConfig) -> bool:
    """Every pole is in the open left half-plane, decays at least at ``min_decay_rate`` and
    has damping >= ``min_damping_ratio`` (declared rigid-body poles at 0 left out)."""
    poles = without_rigid_body(poles, stability.rigid_body_poles)
    if poles.size == 0:
        return True
    _, zeta = least_damped(poles)
    margin = stability_margin(poles)
    return (
        not at_origin(poles).any()
        and margin > 0.0
        and margin >= stability.min_decay_rate
        and (zeta >= stability.min_damping_ratio)
    )


@dataclass(frozen=True)
class DesignEvaluation:
    """One design evaluated exactly as the optimiser evaluates it.

    Attributes
    ----------
    network: the network's name.
    values: element values by name, in their units (N/m, Ns/m, kg), with the
        configuration's fixed values applied where ``values`` was silent.
    cost: the aggregated weighted cost over the operating points, in
        ``cost_unit``: the true value whether the design is feasible or not (the
        optimiser's penalty for an infeasible design is its own detail); NaN when
        the design is not stable (no steady response, no cost).
    cost_unit: the cost's unit (e.g. ``m`` or ``m/s^2``).
    feasible: stable by the configured margin and within every constraint.
    message: why not, when infeasible.
    violated: each requirement the design breaks, one sentence each (empty when
        feasible): a constraint above its limit, a stability margin or damping
        ratio below the required one, unstable at ``critical_speed_min``.
    terms: each configured cost term's true value (unweighted, aggregated over
        the points), by term label; NaN only when the design is not stable.
    reports: each ``optimisation.report`` term's value likewise (e.g. T-gamma on
        random track, N), by term label.
    point_costs: the weighted cost at each operating point.
    constraint_values: each constraint's value (worst point).
    least_damped_pole: the pole with the largest real part at the worst
        operating point, rad/s.
    stability_margin: ``-max Re(pole)`` over the operating points, 1/s.
    poles: every physical pole at each operating point, rad/s.
    """

    network: str
    values: dict[str, float]
    cost: float
    cost_unit: str
    feasible: bool
    message: str
    terms: dict[str, float]
    reports: dict[str, float]
    point_costs: dict[str, float]
    constraint_values: dict[str, float]
    least_damped_pole: complex
    stability_margin: float
    poles: dict[str, np.ndarray] = field(repr=False)
    violated: list[str] = field(default_factory=list)


def _relaxed(setup: Setup) -> Setup:
    """The setup with only "stable" required (no decay rate or damping ratio): the true
    cost of a design that misses the margin but is stable."""
    st = setup.config.stability
    relaxed = replace(st, min_decay_rate=0.0, min_damping_ratio=0.0)
    return replace(setup, config=replace(setup.config, stability=relaxed))


def _violations(setup: Setup, ev, poles: dict[str, np.ndarray]) -> list[str]:
    """The requirements an evaluation breaks, one sentence each."""
    st = setup.config.stability
    out = []
    for name, p in poles.items():
        kept = without_rigid_body(p, st.rigid_body_poles)
        if kept.size == 0:
            continue
        margin = stability_margin(kept)
        _, zeta = least_damped(kept)
        if margin <= 0.0:
            out.append(f"{name}: not stable (max Re p = {-margin:.4g} 1/s)")
        elif margin < st.min_decay_rate:
            out.append(
                f"{name}: stability margin {margin:.4g} 1/s below the required "
                f"{st.min_decay_rate:g} 1/s"
            )
        if margin > 0.0 and zeta < st.min_damping_ratio:
            out.append(
                f"{name}: damping ratio {zeta:.4g} below the required {st.min_damping_ratio:g}"
            )
    limits = {}
    for k in setup.config.optimisation.constraints:
        limits[build_term(setup, setup.points[0], k.cost).name] = k.max
    for key, value in ev.constraint_values.items():
        point, _, label = key.partition(":")
        if label in limits and value > limits[label]:
            out.append(f"{point}: {label} = {value:.4g} above its limit {limits[label]:.4g}")
        elif not label and key.startswith("stable at") and value >= 0.0:
            out.append(f"{key}: not stable there (max Re p = {value:.4g} 1/s)")
    if not ev.feasible and not out:
        out.append(ev.message)
    return out


def _term_values(setup: Setup, net: Network, vec: np.ndarray, terms) -> dict[str, float]:
    out: dict[str, float] = {}
    for cc in terms:
        term_ev = make_evaluator(setup, net, constraints=False, cost_terms=[cc])
        term = term_ev.evaluate(vec)
        out[term_ev.points[0][2].cost.name] = term.cost if term.feasible else math.nan
    return out


def evaluate_design(setup: Setup, net: Network, vec: np.ndarray) -> DesignEvaluation:
    """Cost terms, report terms, constraints and stability of one design.

    Parameters
    ----------
    setup:
        The prepared configuration.
    net:
        The network; ``vec`` its element values in element order (N/m, Ns/m, kg).
    """
    evaluator = make_evaluator(setup, net)
    evaluator.check(vec)
    ev = evaluator.evaluate(vec)
    opt = setup.config.optimisation
    if ev.feasible:
        cost, true = float(ev.cost), setup
    else:  # the true cost: no constraints, stable only (the penalty is the optimiser's)
        true = _relaxed(setup)
        out = make_evaluator(true, net, constraints=False).evaluate(vec)
        cost = float(out.cost) if out.feasible else math.nan
    terms = _term_values(true, net, vec, opt.costs)
    reports = _term_values(true, net, vec, opt.report)
    poles: dict[str, np.ndarray] = {}
    worst_pole, worst_re = complex(math.nan, math.nan), -math.inf
    adm = net.rational(vec)
    for point in setup.points:
        m = point.model
        p = physical_poles(m.M, m.C, m.K, setup.location, adm)
        poles[point.name] = p
        pole, _zeta = least_damped(p)
        if pole.real > worst_re:
            worst_pole, worst_re = pole, pole.real
    unit = evaluator.points[0][2].cost.unit
    return DesignEvaluation(
        network=net.name,
        values=dict(zip(net.element_names, map(float, vec), strict=True)),
        cost=cost,
        cost_unit=unit,
        feasible=bool(ev.feasible),
        message=ev.message,
        violated=[] if ev.feasible else _violations(setup, ev, poles),
        terms=terms,
        reports=reports,
        point_costs=dict(ev.point_costs),
        constraint_values=dict(ev.constraint_values),
        least_damped_pole=complex(worst_pole),
        stability_margin=float(-worst_re),
        poles=poles,
    )


def check_summary(setup: Setup) -> dict:
    """What ``lmopt check`` reports, as plain data."""
    m, loc = setup.model, setup.location
    nets = []
    for net in setup.networks:
        if setup.config.optimisation is not None:
            plan = element_plan(setup.config, net)
            start, free = plan.start, [net.element_names[i] for i in plan.free]
        else:
            start, free = net.defaults, list(net.element_names)
        adm = net.rational(start)
        if is_grouped(adm):  # per group: states of one device, static stiffness
            per_device = {g: a.split().n_states for g, a in zip(net.groups, adm.parts, strict=True)}
            total = 2 * m.n + adm.n_states
            static = {g: a.static_stiffness for g, a in zip(net.groups, adm.parts, strict=True)}
            text = "; ".join(f"{g}: {a}" for g, a in zip(net.groups, adm.parts, strict=True))
        else:
            per_device = adm.split().n_states
            total = 2 * m.n + loc.r * adm.split().n_states
            static = adm.static_stiffness
            text = str(adm)
        nets.append(
            {
                "name": net.name,
                "expression": net.expression,
                "elements": net.element_names,
                "states_per_device": per_device,
                "total_states": total,
                "static_stiffness_N_per_m": static,
                "admittance": text,
                "values": dict(zip(net.element_names, map(float, start), strict=True)),
                "free": free,
            }
        )
    adm = setup.baseline.rational(setup.baseline_values)
    poles = physical_poles(m.M, m.C, m.K, loc, adm)
    p, zeta = least_damped(poles)
    points = []
    for op in setup.points:
        pp = physical_poles(op.model.M, op.model.C, op.model.K, loc, adm)
        lp, lz = least_damped(pp)
        points.append(
            {
                "name": op.name,
                "speed_m_s": op.speed_m_s,
                "stable": is_stable(pp, setup.config.stability),
                "stability_margin_per_s": stability_margin(
                    without_rigid_body(pp, setup.config.stability.rigid_body_poles)
                ),
                "least_damped_pole": lp,
                "min_damping_ratio": lz,
            }
        )
    base = (
        evaluate_design(setup, setup.baseline, setup.baseline_values)
        if setup.config.optimisation is not None
        else None
    )
    return {
        "config": str(setup.config.path),
        "n_dofs": m.n,
        "r_devices": loc.r,
        "location": loc.method,
        "devices": list(loc.device_names),
        "inputs": setup.input_names,
        "outputs": [{"name": o.name, "kind": o.kind, "unit": o.unit} for o in setup.outputs],
        "networks": nets,
        "baseline": {
            "network": setup.baseline.name,
            "values": dict(
                zip(setup.baseline.element_names, setup.baseline_values.tolist(), strict=True)
            ),
            "poles": poles,
            "least_damped_pole": p,
            "stability_margin_per_s": stability_margin(
                without_rigid_body(poles, setup.config.stability.rigid_body_poles)
            ),
            "min_damping_ratio": zeta,
            "stable": all(pt["stable"] for pt in points),
            "operating_points": points,
            "cost": None if base is None else base.cost,
            "cost_unit": None if base is None else base.cost_unit,
            "cost_terms": {} if base is None else base.terms,
            "report_terms": {} if base is None else base.reports,
            "constraint_values": {} if base is None else base.constraint_values,
            "point_costs": {} if base is None else base.point_costs,
        },
    }
