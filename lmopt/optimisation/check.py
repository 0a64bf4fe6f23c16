"""The dry run behind ``lmopt check``: stability of the baseline and a summary of the setup."""

from __future__ import annotations

import numpy as np

from lmopt.config import (
    StabilityConfig,
)
from lmopt.dynamics.statespace import (
    at_origin,
    least_damped,
    physical_poles,
    stability_margin,
    without_rigid_body,
)
from lmopt.model.setup import Setup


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


def check_summary(setup: Setup) -> dict:
    """What ``lmopt check`` reports, as plain data."""
    m, loc = setup.model, setup.location
    nets = []
    for net in setup.networks:
        adm = net.rational()
        nets.append(
            {
                "name": net.name,
                "expression": net.expression,
                "elements": net.element_names,
                "states_per_device": adm.split().n_states,
                "total_states": 2 * m.n + loc.r * adm.split().n_states,
                "static_stiffness_N_per_m": adm.static_stiffness,
                "admittance": str(adm),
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
        },
    }
