"""Creepages, T-gamma and steady curving of the reference vehicle.

Steady curving is the static equilibrium on a constant radius with cant deficiency.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import replace
from typing import Any

import numpy as np

from lmopt.railway.vehicle import (
    _IDX,
    _WHEELSETS,
    CREEP_NAMES,
    DOF_NAMES,
    INPUT_NAMES,
    VehicleParameters,
    _check_speed,
    build_vehicle,
    wheelset_positions,
)


def creepage_matrices(
    V: float, params: VehicleParameters | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Creepage output matrices: ``gamma = Gx q + Gv q' + Gu u`` (rows :data:`CREEP_NAMES`).

    Parameters
    ----------
    V:
        Speed, m/s (> 0); only ``Gv`` depends on it (``~ 1/V``).
    params:
        The parameters; the defaults if ``None``.

    Returns
    -------
    Gx, Gv, Gu:
        8 x 17 (1/m on ``*_y`` columns, 1/rad on yaw columns), 8 x 17 (s/m, s/rad) and 8 x 4
        (1/m, per m of track alignment, the columns of ``B``). Rows ``gamma_x1, gamma_y1,
        ..., gamma_x4, gamma_y4``; creepages are dimensionless. Per wheelset ``i``:

        * ``gamma_x,i = -conicity (y_i - y_t,i) / r0 - a0 psi_i' / V`` (LEFT wheel, wheel
          slip relative to the rail / V; the right wheel's is the negative);
        * ``gamma_y,i = y_i' / V - psi_i`` (both wheels; no track term, see
          :func:`build_vehicle`).

        With ``D = diag(tgamma_weights(params))`` the creep terms of :func:`build_vehicle` are
        exactly ``C0 = V Gv^T D Gv``, ``K0 = V Gv^T D Gx`` and ``B = -V Gv^T D Gu``.
    """
    _check_speed(V)
    p = VehicleParameters() if params is None else params
    n = len(DOF_NAMES)
    Gx = np.zeros((len(CREEP_NAMES), n))
    Gv = np.zeros((len(CREEP_NAMES), n))
    Gu = np.zeros((len(CREEP_NAMES), len(INPUT_NAMES)))
    for i, ws in enumerate(_WHEELSETS):
        rx, ry = 2 * i, 2 * i + 1
        iy, ipsi = _IDX[f"{ws}_y"], _IDX[f"{ws}_yaw"]
        Gx[rx, iy] = -p.conicity / p.r0
        Gv[rx, ipsi] = -p.a0 / V
        Gu[rx, i] = p.conicity / p.r0
        Gv[ry, iy] = 1.0 / V
        Gx[ry, ipsi] = -1.0
    return Gx, Gv, Gu


def tgamma_weights(params: VehicleParameters | None = None) -> np.ndarray:
    """Weights of the wheelset wear number: ``T_gamma,i = w_x gamma_x,i^2 + w_y gamma_y,i^2``.

    Returns
    -------
    numpy.ndarray
        Shape (8,), in N (= J/m), aligned with :data:`CREEP_NAMES`:
        ``[2 f11, 2 f22, 2 f11, 2 f22, ...]``. Per wheel ``T = f11 gamma_x^2 + f22 gamma_y^2``;
        the two wheels of a wheelset have opposite ``gamma_x`` and equal ``gamma_y``.
    """
    p = VehicleParameters() if params is None else params
    return np.tile([2.0 * p.f11, 2.0 * p.f22], len(_WHEELSETS))


def _body_masses(p: VehicleParameters) -> dict[int, float]:
    """Mass (kg) carried by each ``*_y`` DOF."""
    masses = {_IDX["carbody_y"]: p.m_c, _IDX["bogie1_y"]: p.m_b, _IDX["bogie2_y"]: p.m_b}
    masses.update({_IDX[f"{ws}_y"]: p.m_w for ws in _WHEELSETS})
    return masses


def curve_matrices(params: VehicleParameters | None = None) -> dict[str, np.ndarray]:
    """Steady-curving terms in the curve frame (module docstring): forces, creepages, aoa.

    All are speed-independent; ``r = [1/R, a]`` (1/m, m/s^2), ``1/R > 0`` for a left-hand curve,
    ``a`` the unbalanced lateral acceleration along ``+y``.

    Returns
    -------
    dict
        ``curve_F`` (17 x 2): ``K_total x = curve_F r`` at equilibrium; column 0 in N m (N m^2
        on yaw rows) per 1/m of curvature, the creep forces of the curvature terms
        ``-(V Gv)^T D curve_Gr[:, 0]``; column 1 in kg (N per m/s^2), ``-m`` on every ``*_y``
        row, zero on roll and yaw rows.
        ``curve_Gr`` (8 x 2): creepage terms, ``gamma = Gx x + curve_Gr r``; column 0 in m:
        ``-a0 + conicity x_i^2 / (2 r0)`` on ``gamma_x,i``, ``x_i`` on ``gamma_y,i``; column 1
        zero (s^2/m).
        ``aoa_G`` (4 x 17, 1 on ``wheelset{i}_yaw``) and ``aoa_r`` (4 x 2, ``[-x_i, 0]``, m):
        angle of attack ``aoa = aoa_G x + aoa_r r`` (rad), nose left positive.
    """
    p = VehicleParameters() if params is None else params
    n = len(DOF_NAMES)
    _, Gv1, _ = creepage_matrices(1.0, p)  # V Gv: the contact slip Jacobian
    x = wheelset_positions(p)
    Gr = np.zeros((len(CREEP_NAMES), 2))
    aoa_G = np.zeros((len(_WHEELSETS), n))
    aoa_r = np.zeros((len(_WHEELSETS), 2))
    for i, ws in enumerate(_WHEELSETS):
        Gr[2 * i, 0] = -p.a0 + p.conicity * x[i] ** 2 / (2.0 * p.r0)
        Gr[2 * i + 1, 0] = x[i]
        aoa_G[i, _IDX[f"{ws}_yaw"]] = 1.0
        aoa_r[i, 0] = -x[i]
    F = np.zeros((n, 2))
    F[:, 0] = -Gv1.T @ (tgamma_weights(p) * Gr[:, 0])
    for idx, m in _body_masses(p).items():
        F[idx, 1] = -m
    return {"curve_F": F, "curve_Gr": Gr, "aoa_G": aoa_G, "aoa_r": aoa_r}


def _curvature(R: float) -> float:
    """``1/R`` of a signed radius (m); ``inf`` is straight track."""
    R = float(R)
    if math.isnan(R) or R == 0.0:
        raise ValueError(f"the curve radius must be a non-zero number of m (or inf), got {R!r}")
    return 0.0 if math.isinf(R) else 1.0 / R


def _curving_equilibrium(
    K_struct: np.ndarray,
    wheelsets: Iterable[tuple[int, int, float]],
    masses: dict[int, float],
    inv_R: float,
    a: float,
    p: VehicleParameters,
) -> dict[str, np.ndarray]:
    """Solve ``K_struct q = Q_creep(q) - m a`` for wheelsets ``(y row, yaw row, x_i)``.

    The creep forces are written from the contact laws (not from the export matrices): in the
    curve frame, at equilibrium, ``gamma_y = -(psi - x_i/R)`` and (left wheel)
    ``gamma_x = -a0/R - conicity (y - x_i^2/(2R)) / r0``; lateral force on the wheelset
    ``Fy = -2 f22 gamma_y`` (both wheels), yaw moment ``Mz = -a0 Fx_left + a0 Fx_right`` with
    ``Fx_left = -f11 gamma_x = -Fx_right``, i.e. ``Mz = 2 a0 f11 gamma_x``.
    """
    K = np.array(K_struct, dtype=float)
    F = np.zeros(K.shape[0])
    for idx, m in masses.items():
        F[idx] -= m * a
    kt = 2.0 * p.f11 * p.a0 * p.conicity / p.r0
    ws = list(wheelsets)
    for iy, ipsi, xi in ws:
        # Fy = 2 f22 (psi - x_i / R): its psi part to the left-hand side
        K[iy, ipsi] -= 2.0 * p.f22
        F[iy] -= 2.0 * p.f22 * xi * inv_R
        # Mz = 2 a0 f11 (-a0/R - conicity y / r0 + conicity x_i^2 / (2 R r0))
        K[ipsi, iy] += kt
        F[ipsi] += 2.0 * p.a0 * p.f11 * (-p.a0 + p.conicity * xi**2 / (2.0 * p.r0)) * inv_R
    if not np.isfinite(np.linalg.cond(K)) or np.linalg.cond(K) > 1e12:
        raise ValueError(
            "the static stiffness is singular: the vehicle has no lateral restraint without "
            "the primary lateral stiffness (k_primary > 0 needed; no gravitational stiffness)"
        )
    q = np.linalg.solve(K, F)
    y = np.array([q[iy] for iy, _, _ in ws])
    psi = np.array([q[ipsi] for _, ipsi, _ in ws])
    xs = np.array([xi for _, _, xi in ws])
    aoa = psi - xs * inv_R
    gx = -p.a0 * inv_R - p.conicity * (y - xs**2 * inv_R / 2.0) / p.r0
    gy = -aoa
    gamma = np.column_stack([gx, gy]).ravel()
    return {
        "x": q,
        "aoa": aoa,
        "gamma": gamma,
        "gamma_x": gx,
        "gamma_y": gy,
        "Fx_left": -p.f11 * gx,
        "Fy": -2.0 * p.f22 * gy,
        "Mz": 2.0 * p.a0 * p.f11 * gx,
        "T_gamma": 2.0 * p.f11 * gx**2 + 2.0 * p.f22 * gy**2,
        "y_rel_track": y - xs**2 * inv_R / 2.0,
        "force": F,
        "K": K,
    }


def steady_curving(
    V: float,
    R: float,
    a: float,
    params: VehicleParameters | None = None,
    k_primary: float | None = None,
) -> dict[str, Any]:
    """Steady curving of the linear vehicle: static equilibrium on a curve (own solve).

    Parameters
    ----------
    V:
        Speed, m/s (> 0). The static equilibrium does not depend on it except through ``a``
        (which the caller supplies, e.g. ``V**2 / R`` on uncanted track).
    R:
        Signed curve radius, m: positive for a curve to the LEFT, ``math.inf`` for straight.
    a:
        Unbalanced lateral acceleration along ``+y``, m/s^2 (module docstring).
    params:
        The parameters; the defaults if ``None``.
    k_primary:
        Static lateral stiffness per wheelset of the primary lateral device, N/m
        (``2 k_py`` if ``None``); it must be positive (no gravitational stiffness).

    Returns
    -------
    dict
        ``x`` (17, DOFs in the curve frame, m / rad), ``aoa`` (4, rad, nose left positive),
        ``gamma`` (8, ordered as :data:`CREEP_NAMES`), ``gamma_x`` and ``gamma_y`` (4 each,
        left wheel's longitudinal and lateral creepage), ``Fx_left`` (4, N, longitudinal
        creep force on the left wheel; the right wheel's is opposite), ``Fy`` (4, N, lateral
        creep force on the wheelset, both wheels), ``Mz`` (4, Nm, creep yaw moment),
        ``T_gamma`` (4, N, wear number per wheelset), ``y_rel_track`` (4, m, wheelset lateral
        displacement relative to the local track centreline), ``force`` (17, the right-hand
        side) and ``K`` (17 x 17, the static stiffness including creep).
    """
    _check_speed(V)
    p = VehicleParameters() if params is None else params
    inv_R = _curvature(R)
    k = p.k_py_total if k_primary is None else float(k_primary)
    if not (math.isfinite(k) and k >= 0.0):
        raise ValueError(f"k_primary must be a finite non-negative stiffness, got {k_primary!r}")
    base = build_vehicle(V, replace(p, f11=0.0, f22=0.0), include_primary_lateral=False)
    K_struct = base.K0 + k * base.V_primary @ base.V_primary.T
    x = wheelset_positions(p)
    wheelsets = [
        (_IDX[f"{ws}_y"], _IDX[f"{ws}_yaw"], float(x[i])) for i, ws in enumerate(_WHEELSETS)
    ]
    return _curving_equilibrium(K_struct, wheelsets, _body_masses(p), inv_R, float(a), p)
