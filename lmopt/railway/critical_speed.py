"""Critical speed: where the least-damped pole crosses the imaginary axis as speed rises.

:func:`vehicle_critical_speed` scans and bisects the reference vehicle's own
speed-dependent model; :func:`interpolated_critical_speed` interpolates the
least-damped real part between exports at several speeds.
"""

from __future__ import annotations

import numpy as np

from lmopt.railway.vehicle import VehicleParameters, build_vehicle


def state_matrix(M: np.ndarray, C: np.ndarray, K: np.ndarray) -> np.ndarray:
    """First-order state matrix for the state ``[q, q']``: ``[[0, I], [-M^-1 K, -M^-1 C]]``.

    Parameters
    ----------
    M, C, K:
        ``n x n`` mass, damping and stiffness matrices (``M`` non-singular).

    Returns
    -------
    numpy.ndarray
        ``2n x 2n``, in 1/s and 1/s^2 blocks; its eigenvalues are the poles (rad/s).
    """
    n = M.shape[0]
    MinvK = np.linalg.solve(M, K)
    MinvC = np.linalg.solve(M, C)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-MinvK, -MinvC]])


def least_damped_real_part(
    V: float,
    params: VehicleParameters | None = None,
    *,
    include_primary_lateral: bool,
    zero_tol: float = 1e-4,
) -> float:
    """Largest real part (1/s) of the poles of the vehicle at speed ``V`` (m/s).

    Positive means unstable. Poles with ``|s| < zero_tol`` (rad/s) are taken as rigid-body
    poles at ``s = 0`` and ignored: the base vehicle (``include_primary_lateral=False``) has a
    double pole at 0, the carbody and both bogies translating laterally together, free on the
    wheelsets. The other arguments are those of :func:`build_vehicle`.
    """
    m = build_vehicle(V, params, include_primary_lateral=include_primary_lateral)
    poles = np.linalg.eigvals(state_matrix(m.M0, m.C0, m.K0))
    poles = poles[np.abs(poles) >= zero_tol]
    return float(np.max(poles.real))


def vehicle_critical_speed(
    params: VehicleParameters | None = None,
    *,
    include_primary_lateral: bool,
    v_min: float = 10.0,
    v_max: float = 200.0,
    step: float = 1.0,
    tol: float = 1e-3,
    zero_tol: float = 1e-4,
) -> float | None:
    """Lowest speed at which the least damped pole crosses into the right half-plane.

    The speeds ``v_min, v_min + step, ..., v_max`` are scanned for the first one with an
    unstable pole; the crossing is then refined by bisection within that step (so a crossing
    and re-crossing within one ``step`` is not seen).

    Parameters
    ----------
    params, include_primary_lateral:
        As for :func:`build_vehicle`.
    v_min, v_max, step, tol:
        Scan range, scan step and bisection tolerance, all in m/s.
    zero_tol:
        Poles smaller than this (rad/s) are rigid-body poles, see
        :func:`least_damped_real_part`.

    Returns
    -------
    float or None
        The critical speed in m/s; ``v_min`` if already unstable at ``v_min``; ``None`` if
        stable over the whole range.
    """

    def unstable(v: float) -> bool:
        re_max = least_damped_real_part(
            v, params, include_primary_lateral=include_primary_lateral, zero_tol=zero_tol
        )
        return re_max > 0.0

    if unstable(v_min):
        return float(v_min)
    grid = np.arange(v_min, v_max + 0.5 * step, step)
    grid[-1] = min(grid[-1], v_max)
    lo = float(grid[0])
    for v in grid[1:]:
        if unstable(float(v)):
            hi = float(v)
            while hi - lo > tol:
                mid = 0.5 * (lo + hi)
                if unstable(mid):
                    hi = mid
                else:
                    lo = mid
            return 0.5 * (lo + hi)
        lo = float(v)
    return None


def interpolated_critical_speed(speeds: np.ndarray, max_real: np.ndarray) -> float:
    """Speed (m/s) where the least damped pole's real part crosses 0, between exports.

    Linear interpolation of ``max Re(pole)`` (1/s) against speed between the two
    adjacent exports (sorted by speed) where it changes sign from negative to
    non-negative. NaN when it does not cross within the exports' speed range
    (stable at every export, or unstable already at the slowest).
    """
    order = np.argsort(speeds)
    v, r = np.asarray(speeds, float)[order], np.asarray(max_real, float)[order]
    for i in range(v.size - 1):
        if r[i] < 0.0 <= r[i + 1]:
            return float(v[i] + (0.0 - r[i]) * (v[i + 1] - v[i]) / (r[i + 1] - r[i]))
    return float("nan")
