"""The stability curve against speed that the critical-speed figure draws.

The critical speed is found by bisection on the speed-parametric model ``M(V),
C(V), K(V)`` fitted to the exports (:mod:`lmopt.model.speed_fit`). This module
samples the same model across speed, from half the slowest export to beyond the
zero crossing, and stores the largest real part of the **vehicle's** poles at
each speed: the poles of the whole system that sit near a pole of the device's
own admittance ``Y(s)`` (its internal modes with the terminals held, such as the
slow ``k_s / c_s`` relaxation of a spring in series with a damper) are left out,
so the curve is the mode that goes unstable, not a device mode that barely moves
with speed. Every export's speed is one of the samples (marked in the figure).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lmopt.devices.group_design import is_grouped
from lmopt.dynamics.statespace import physical_poles

__all__ = ["DEVICE_POLE_RTOL", "MAX_CURVE_DOFS", "N_SPEEDS", "speed_curve", "vehicle_max_real"]

N_SPEEDS = 60
"""Samples of the curve between its ends (the exports' speeds are added)."""

MAX_CURVE_DOFS = 300
"""Largest model whose curve is sampled (each sample is a dense eigenvalue problem)."""

DEVICE_POLE_RTOL = 0.05
"""A system pole within 5 % (of the device pole's modulus) of a pole of ``Y(s)`` is the
device's own mode."""


def _device_poles(adm: Any) -> np.ndarray:
    """The poles of ``Y(s)`` other than 0 (with device groups, of every group's)."""
    if is_grouped(adm):
        parts = [_device_poles(a) for a in adm.parts]
        return np.concatenate(parts) if parts else np.zeros(0, dtype=complex)
    den = np.asarray(adm.den, dtype=float)
    q = np.roots(den) if den.size > 1 else np.zeros(0, dtype=complex)
    scale = max(float(np.max(np.abs(q))), 1e-300) if q.size else 1.0
    return q[np.abs(q) > 1e-9 * scale]  # not the spring's pole at 0


def vehicle_max_real(
    M: np.ndarray, C: np.ndarray, K: np.ndarray, location: Any, adm: Any
) -> tuple[float, int, float]:
    """Largest real part (1/s) of the system's poles other than the device's own modes,
    how many poles were left out as device modes, and that pole's frequency
    ``|Im p| / 2 pi`` (Hz): which mode the curve follows."""
    p = physical_poles(M, C, K, location, adm)
    q = _device_poles(adm)
    if q.size and p.size:
        d = np.abs(p[:, None] - q[None, :]) <= DEVICE_POLE_RTOL * np.abs(q)[None, :]
        device = d.any(axis=1)
    else:
        device = np.zeros(p.shape, dtype=bool)
    kept = p[~device]
    if kept.size == 0:
        return float("nan"), int(device.sum()), float("nan")
    lead = kept[int(np.argmax(kept.real))]
    return float(lead.real), int(device.sum()), float(abs(lead.imag) / (2.0 * np.pi))


def speed_curve(
    setup: Any, designs: list[tuple[Any, np.ndarray]], critical: list[float]
) -> dict[str, np.ndarray] | None:
    """The curve of each design (``(network, values)``) on the speed-parametric model.

    ``critical``: the designs' critical speeds (m/s, NaN when none), which the range
    reaches beyond by a quarter. Returns the ``extra`` datasets ``speed_curve_m_s``
    (n,), ``speed_curve_max_real_per_s`` (len(designs), n), ``speed_curve_export``
    (n, True at an export's speed) and ``speed_curve_device_modes`` (len(designs),
    the most poles left out at any speed), or None when the model is not
    speed-parametric or too large.
    """
    from lmopt.optimisation.speed_exports import speed_exports, speed_model

    sm = speed_model(setup)
    if sm is None or not sm.ok or setup.model.M.shape[0] > MAX_CURVE_DOFS:
        return None
    exports = sorted({float(p.speed_m_s) for p in speed_exports(setup)})
    known = [c for c in critical if np.isfinite(c)]
    v_min = setup.config.stability.critical_speed_min
    top = max([1.25 * c for c in known] + [1.1 * exports[-1]] + ([1.1 * v_min] if v_min else []))
    v = np.union1d(np.linspace(0.5 * exports[0], top, N_SPEEDS), exports)
    mats = [sm.matrices(float(x)) for x in v]
    curves, hidden, freqs = [], [], []
    for network, values in designs:
        adm = network.rational(values)
        got = [vehicle_max_real(M, C, K, setup.location, adm) for M, C, K in mats]
        curves.append([g[0] for g in got])
        hidden.append(max(g[1] for g in got))
        freqs.append([g[2] for g in got])
    return {
        "speed_curve_m_s": v,
        "speed_curve_max_real_per_s": np.array(curves, dtype=float),
        "speed_curve_export": np.isin(v, exports),
        "speed_curve_device_modes": np.array(hidden, dtype=np.int64),
        "speed_curve_frequency_hz": np.array(freqs, dtype=float),
    }
