"""Quantities reported, not optimised, for the baseline and each optimum.

Steady curving, per-operating-point stability and cost, the critical speed and the
stored poles. The baseline's are the same for every network of a run: computed once
per setup (:func:`for_baseline`).

Large models: every physical pole, and every step of the critical speed's bisection,
is a dense eigenvalue problem of the whole state space (O(N^3) in its N states;
benchmarks/README.md has the times), so above :data:`DENSE_POLES_MAX_STATES` the
stored poles are the certified least-damped pair of each operating point, and above
:data:`BISECTION_MAX_STATES` the critical speed is interpolated between the exports'
certified least-damped real parts; both say so in the results.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from lmopt.devices.group_design import is_grouped
from lmopt.devices.networks import Network
from lmopt.dynamics.statespace import physical_poles
from lmopt.model.setup import OperatingPoint, Setup
from lmopt.model.speed_fit import CriticalSpeed, critical_speed
from lmopt.optimisation.speed_exports import speed_exports, speed_model
from lmopt.optimisation.term_builder import fast_stability, make_evaluator

T = TypeVar("T")

DENSE_POLES_MAX_STATES = 1200
"""Most states for which the results store every physical pole (dense eigenvalues)."""

BISECTION_MAX_STATES = 400
"""Most states for which the critical speed is found by bisection on the speed-parametric
model (30 to 90 dense eigenvalue problems per design); above, by interpolation."""


def for_baseline(setup: Setup, key: str, compute: Callable[[], T]) -> T:
    """``compute()`` of the baseline design, once per setup (a copy each call)."""
    k = ("baseline_report", key)
    if k not in setup.cache:
        setup.cache[k] = compute()
    return copy.deepcopy(setup.cache[k])


def n_states(setup: Setup, adm: Any) -> int:
    """States of the physical realisation of the model with admittance ``adm`` at the
    devices (``2 n + r q``, ``q`` the states of one device; with device groups
    ``2 n + sum_g r_g q_g``)."""
    if is_grouped(adm):
        return 2 * setup.model.n + adm.n_states
    return 2 * setup.model.n + setup.location.r * adm.split().n_states


def stored_poles(setup: Setup, network: Network, values: np.ndarray) -> tuple[np.ndarray, str]:
    """The poles stored with a design (rad/s) and a note on what they are.

    Every physical pole of the first operating point by dense eigenvalues, up to
    :data:`DENSE_POLES_MAX_STATES` states (note ``""``); above, the certified
    least-damped pole pair of every operating point (the stability engine's).
    """
    m0 = setup.points[0].model
    adm = network.rational(values)
    n = n_states(setup, adm)
    if n <= DENSE_POLES_MAX_STATES:
        return physical_poles(m0.M, m0.C, m0.K, setup.location, adm), ""
    pairs = []
    for point in setup.points:
        p = _least_damped(setup, point, adm)
        pairs.extend([p, np.conj(p)] if p.imag else [p])
    note = (
        f"the certified least-damped pole of each operating point only: {n} states is "
        f"beyond {DENSE_POLES_MAX_STATES}, where every pole is a dense eigenvalue problem"
    )
    return np.array(pairs, dtype=complex), note


def curving_report(setup: Setup, network: Network, values: np.ndarray) -> dict[str, np.ndarray]:
    """Static equilibrium on the configured curve at every export, with the network's
    static stiffness: ``(K0 + k0 Lm) x = F [1/R, a]``; the outputs and T-gamma there."""
    cc = setup.config.curving
    r = np.array([1.0 / cc.radius_m, cc.unbalanced_acceleration])
    if is_grouped(network):  # sum_g k0_g U_g U_g^T
        loc, adm = setup.location, network.rational(values)
        k_col = np.concatenate(
            [np.full(c, a.static_stiffness) for a, c in zip(adm.parts, adm.columns, strict=True)]
        )
        static = (loc.U * k_col) @ loc.U.T
    else:
        static = network.static_stiffness(values) * setup.location.Lm
    vals, tg = [], []
    for op, data in zip(setup.points, setup.curving, strict=True):
        Ks = op.model.K + static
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
    states = n_states(setup, adm)
    why = None
    if sm.ok and states > BISECTION_MAX_STATES:
        why = (
            f"bisection skipped: {states} states is beyond {BISECTION_MAX_STATES}, where "
            "each step is a dense eigenvalue problem"
        )
    if not sm.ok or why:
        export_max_real = [_max_real(setup, p, adm) for p in speed_exports(setup)]
    hi = 3.0 * float(sm.speeds.max())
    if setup.config.stability.critical_speed_min is not None:
        hi = max(hi, 1.5 * setup.config.stability.critical_speed_min)
    return critical_speed(
        sm,
        setup.location,
        adm,
        v_range=(0.5 * float(sm.speeds.min()), hi),
        export_max_real=export_max_real,
        interpolate=why,
    )


def _least_damped(setup: Setup, point: OperatingPoint, adm: Any) -> complex:
    """The least-damped pole (rad/s) at one export: the certified fast engine's, else from
    dense eigenvalues (an export without the fast engine)."""
    sp = fast_stability(setup, point)
    if sp is not None:
        return complex(sp.least_damped(adm, method="auto")[0])
    m = point.model
    p = physical_poles(m.M, m.C, m.K, setup.location, adm)
    return complex(p[int(np.argmax(p.real))])


def _max_real(setup: Setup, point: OperatingPoint, adm: Any) -> float:
    """Largest real part (1/s) at one export (:func:`_least_damped`)."""
    return _least_damped(setup, point, adm).real
