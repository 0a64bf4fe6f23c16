"""The exports that give a speed, and the speed-parametric model fitted to them.

Used by the critical-speed requirement of the evaluator and by the reported critical
speed of each design.
"""

from __future__ import annotations

from lmopt.model.setup import OperatingPoint, Setup
from lmopt.model.speed_fit import SpeedModel, fit_speed_model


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
