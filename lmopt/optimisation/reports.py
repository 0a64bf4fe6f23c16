"""Quantities reported, not optimised, for the baseline and each optimum.

Steady curving, per-operating-point stability and cost, and the critical speed.
"""

from __future__ import annotations

import numpy as np

from lmopt.devices.networks import Network
from lmopt.model.setup import OperatingPoint, Setup
from lmopt.model.speed_fit import (
    CriticalSpeed,
    SpeedModel,
    critical_speed,
    fit_speed_model,
    max_real_part,
)
from lmopt.optimisation.terms import make_evaluator


def curving_report(setup: Setup, network: Network, values: np.ndarray) -> dict[str, np.ndarray]:
    """Static equilibrium on the configured curve at every export, with the network's
    static stiffness: ``(K0 + k0 Lm) x = F [1/R, a]``; the outputs and T-gamma there."""
    cc = setup.config.curving
    r = np.array([1.0 / cc.radius_m, cc.unbalanced_acceleration])
    k0 = network.static_stiffness(values)
    Lm = setup.location.Lm
    vals, tg = [], []
    for op, data in zip(setup.points, setup.curving, strict=True):
        Ks = op.model.K + k0 * Lm
        try:
            x = np.linalg.solve(Ks, data.forces @ r)
        except np.linalg.LinAlgError:
            vals.append(np.full(len(data.outputs), np.nan))
            tg.append(np.nan)
            continue
        y = (
            np.array([(o.weights if o.weights is not None else 0.0) @ x for o in data.outputs])
            + data.curve_terms @ r
        )
        vals.append(y)
        names = [o.name for o in data.outputs]
        tg.append(
            sum(
                c * y[names.index(o)] ** 2
                for o, c in zip(cc.tgamma_outputs, cc.tgamma_coefficients, strict=True)
            )
        )
    return {"values": np.array(vals), "tgamma": np.array(tg)}


def point_report(setup: Setup, network: Network, values: np.ndarray) -> dict[str, np.ndarray]:
    """Per operating point: speed, least damped real part (1/s) and cost, for the results."""
    ev = make_evaluator(setup, network)
    speeds, max_real, costs = [], [], []
    for point, (_, _, pev) in zip(setup.points, ev.points, strict=True):
        out = pev.evaluate(values)
        speeds.append(np.nan if point.speed_m_s is None else point.speed_m_s)
        max_real.append(-out.margin)
        costs.append(out.cost if out.feasible else np.nan)
    return {
        "point_speed_m_s": np.array(speeds),
        "point_max_real_per_s": np.array(max_real),
        "point_cost": np.array(costs),
    }


def speed_exports(setup: Setup) -> list[OperatingPoint]:
    """The operating points and stability exports that give a speed, slowest first."""
    pts = [p for p in (*setup.points, *setup.stability_points) if p.speed_m_s is not None]
    return sorted(pts, key=lambda p: p.speed_m_s)


def speed_model(setup: Setup) -> SpeedModel | None:
    """The speed-parametric fit of every export with a speed (None: fewer than two
    distinct speeds)."""
    key = ("speed_model", "exports")
    if key not in setup.cache:
        pts = speed_exports(setup)
        speeds = [p.speed_m_s for p in pts]
        model = None
        if len(set(speeds)) == len(speeds) >= 2:
            model = fit_speed_model(speeds, [(p.model.M, p.model.C, p.model.K) for p in pts])
        setup.cache[key] = model
    return setup.cache[key]


def network_critical_speed(
    setup: Setup, network: Network, values: np.ndarray
) -> CriticalSpeed | None:
    """Critical speed (m/s) of one design: bisection on the speed-parametric model, or
    interpolation between the exports when they are not speed-parametric."""
    sm = speed_model(setup)
    if sm is None:
        return None
    adm = network.rational(values)
    export_max_real = None
    if not sm.ok:
        export_max_real = [
            max_real_part(p.model.M, p.model.C, p.model.K, setup.location, adm)
            for p in speed_exports(setup)
        ]
    hi = 3.0 * float(sm.speeds.max())
    if setup.config.stability.critical_speed_min is not None:
        hi = max(hi, 1.5 * setup.config.stability.critical_speed_min)
    return critical_speed(
        sm,
        setup.location,
        adm,
        v_range=(0.5 * float(sm.speeds.min()), hi),
        export_max_real=export_max_real,
    )
