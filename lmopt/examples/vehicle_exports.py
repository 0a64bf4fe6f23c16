"""The reference vehicle's exports, as an industrial tool would hand them over.

``.mat`` files at several speeds (with and without the primary lateral springs),
the README that documents them, and the ready config.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import scipy.io

from lmopt.railway.curving import creepage_matrices, curve_matrices, tgamma_weights
from lmopt.railway.vehicle import (
    CREEP_NAMES,
    VehicleModel,
    VehicleParameters,
    build_vehicle,
    wheelset_delays,
)
from lmopt.railway.vehicle_contact import contact_arrays


def export_filename(
    speed: float, *, conventional: bool = False, secondary: bool = False, codesign: bool = False
) -> str:
    """File name of one export: ``vehicle_V30.mat``, ``vehicle_V27p5_conventional.mat``,
    ``vehicle_V40_secondary.mat``, ``vehicle_V40_codesign.mat``.

    Parameters
    ----------
    speed:
        Speed in m/s; written without a trailing ``.0``, a decimal point as ``p``.
    conventional:
        Whether the file holds the vehicle WITH the primary lateral springs in ``K0``.
    secondary:
        Whether the file holds the secondary-lateral base: the primary lateral springs in
        ``K0``, the secondary lateral springs and dampers removed (``V`` places the
        secondary lateral devices).
    codesign:
        Whether the file holds the co-design base: the primary lateral springs AND the
        secondary lateral springs and dampers removed (``V`` places the secondary lateral
        devices, ``V_primary`` the primary lateral ones).
    """
    text = f"{float(speed):g}"
    if not re.fullmatch(r"[0-9.]+", text):
        raise ValueError(f"cannot name an export for speed {speed!r}")
    if conventional + secondary + codesign > 1:
        raise ValueError("an export is conventional, the secondary-lateral base or the co-design")
    suffix = (
        "_conventional"
        if conventional
        else "_secondary"
        if secondary
        else "_codesign"
        if codesign
        else ""
    )
    return f"vehicle_V{text.replace('.', 'p')}{suffix}.mat"


def _readme(model: VehicleModel) -> str:
    p = model.params
    if not model.include_secondary_lateral and not model.include_primary_lateral:
        which = (
            "CO-DESIGN BASE vehicle: the primary lateral springs AND the secondary lateral "
            "springs and dampers are REMOVED from K0 and C0; add the primary lateral device "
            "through V_primary (17x4, one per wheelset) and the secondary lateral device "
            "through V (17x2: one per bogie, both sides lumped, at the secondary's height): "
            "(s^2 M0 + s C0 + K0 + s Yp(s) V_primary V_primary' + s Ys(s) V V') X = B U. "
            "k_primary_lateral (N/m per wheelset), k_secondary_lateral and "
            "c_secondary_lateral (N/m, Ns/m per bogie) are the benchmark's elements removed."
        )
    elif not model.include_secondary_lateral:
        which = (
            "SECONDARY-LATERAL BASE vehicle: K0 INCLUDES the primary lateral springs; the "
            "secondary lateral springs and dampers are REMOVED from K0 and C0; add the "
            "secondary lateral device Y(s) through V (17x2: one device per bogie, both sides "
            "lumped, at the secondary's height; Lm = V * V'). k_secondary_lateral and "
            "c_secondary_lateral (N/m, Ns/m per bogie) are the benchmark's elements removed; "
            "V_primary is the primary lateral location (17x4)."
        )
    elif model.include_primary_lateral:
        which = (
            "CONVENTIONAL vehicle: K0 INCLUDES the primary lateral springs (K0 = K0_base + "
            "k_primary_lateral * V * V')."
        )
    else:
        which = (
            "BASE vehicle: the primary lateral springs are REMOVED from K0; add the device "
            "Y(s) through V (Lm = V * V')."
        )
    return "\n".join(
        [
            "lmopt reference vehicle: Manchester Benchmark Vehicle 1, linear LATERAL model "
            f"at {model.speed:g} m/s (lmopt.railway.vehicle).",
            which,
            "Equation: (s^2 M0 + s C0 + K0 + s Y(s) V V') X = B U, Y = force/relative "
            "velocity (Ns/m).",
            "Units: SI. DOFs *_y in m, *_yaw and *_roll in rad. M0 kg / kg m^2; C0 Ns/m / "
            "Nms/rad; K0 N/m / Nm/rad (mixed N/rad, Nm/m off-diagonal); B N/m or Nm/m per m of "
            "track alignment; V (17x4, primary lateral of wheelsets 1..4) dimensionless / "
            "m/rad; speed_m_s m/s; delays_s s; k_primary_lateral N/m per wheelset.",
            "Axes: x forward, y left, z up; yaw about +z, roll about +x. Bogie 1 and "
            "wheelset 1 lead.",
            "C0 and K0 depend on speed (creep forces) and K0 is NOT symmetric.",
            "Inputs track_y1..4: the same lateral alignment delayed by delays_s "
            "(0, 2b, 2l, 2l+2b)/V.",
            f"Parameters: conicity {p.conicity:g}, f11 {p.f11:g} N, f22 {p.f22:g} N, "
            f"r0 {p.r0:g} m, a0 {p.a0:g} m; spin creep and gravitational stiffness neglected.",
            "Creepages (dimensionless; rows creep_names = gamma_x1, gamma_y1, ..., gamma_x4, "
            "gamma_y4): gamma = creep_Gx * x + creep_Gv * xdot + creep_Gu * u, with x, xdot "
            "the 17 DOFs (m, rad) and their velocities, u the 4 alignment inputs (m, columns "
            "of B). creep_Gx 8x17 in 1/m (on *_y) and 1/rad (on yaw); creep_Gv 8x17 in s/m, "
            "s/rad (~1/V, this speed only); creep_Gu 8x4 in 1/m. Creepage = slip velocity "
            "of the WHEEL relative to the rail / V; gamma_x,i is that of wheelset i's LEFT "
            "wheel (y = +a0; the right wheel's is -gamma_x,i): gamma_x = -(a0 psidot/V + "
            "conicity (y - y_t)/r0); gamma_y = ydot/V - psi (both wheels).",
            "Creep force ON the wheel F = -f gamma per wheel; the creep terms of the model "
            "are exactly C0 = V Gv' D Gv, K0 = V Gv' D Gx, B = -V Gv' D Gu with "
            "D = diag(tgamma_weights) (generalised creep force -V Gv' D gamma).",
            "tgamma_weights 1x8 in N (= J/m): wear number of wheelset i (both wheels) "
            "T_gamma,i = w(2i-1) gamma_x,i^2 + w(2i) gamma_y,i^2, w = [2 f11, 2 f22, ...].",
            "Steady curving: r = [1/R; a], 1/R in 1/m SIGNED (> 0: curve to the LEFT, "
            "+y), a = unbalanced lateral acceleration in m/s^2 along +y (V^2/R minus the "
            "cant's g h_t/(2 a0); > 0 = cant deficiency on a left-hand curve). DOFs relative "
            "to ONE curve frame (origin on the track centreline at the carbody centre, x "
            "along the tangent there, yawing with the curve), so K0 and V hold unchanged; "
            "under wheelset i (at x_i) the track is at y = x_i^2/(2R), its tangent at yaw "
            "x_i/R. Equilibrium: K_total x = curve_F * r with K_total = K0 + "
            "(static device stiffness) V V' (this file's K0 plus k_primary_lateral V V' "
            "when primary_lateral_included = 0; K0 itself when it is 1).",
            "curve_F 17x2: column 1 N m (N m^2 on yaw rows) per 1/m of curvature (creep "
            "forces of the curvature terms), column 2 kg (N per m/s^2): -m on every *_y row "
            "(pseudo-force at each CoG; roll DOFs are about the CoG, so no roll term: the "
            "m a h moments come from the suspension lever arms in K0). curve_Gr 8x2 (m; "
            "s^2/m): gamma = creep_Gx * x + curve_Gr * r, i.e. gamma_x,i gains "
            "-a0/R + conicity x_i^2/(2 r0 R), gamma_y,i gains x_i/R.",
            "Angle of attack aoa_i = wheelset i yaw relative to the LOCAL track tangent "
            "(rad, nose to the left positive) = aoa_G * x + aoa_r * r; aoa_G 4x17 "
            "(dimensionless), aoa_r 4x2 (m; s^2/m): psi_i - x_i/R. At equilibrium "
            "gamma_y,i = -aoa_i.",
        ]
    )


def _mat_dict(model: VehicleModel) -> dict[str, Any]:
    out = {
        "M0": model.M0,
        "C0": model.C0,
        "K0": model.K0,
        "B": model.B,
        "dof_names": np.array(model.dof_names, dtype=object),
        "input_names": np.array(model.input_names, dtype=object),
        "V": model.V_primary if model.include_secondary_lateral else model.V_secondary,
        "speed_m_s": float(model.speed),
        "delays_s": wheelset_delays(model.speed, model.params).reshape(1, -1),
        "k_primary_lateral": float(model.params.k_py_total),
        "primary_lateral_included": float(model.include_primary_lateral),
        "README": _readme(model),
    }
    if not model.include_secondary_lateral:
        out.update(
            {
                "V_primary": model.V_primary,
                "k_secondary_lateral": 2.0 * model.params.k_sy,
                "c_secondary_lateral": 2.0 * model.params.c_sy,
                "secondary_lateral_included": 0.0,
            }
        )
    Gx, Gv, Gu = creepage_matrices(model.speed, model.params)
    out.update(
        {
            "creep_Gx": Gx,
            "creep_Gv": Gv,
            "creep_Gu": Gu,
            "creep_names": np.array(CREEP_NAMES, dtype=object),
            "tgamma_weights": tgamma_weights(model.params).reshape(1, -1),
            **curve_matrices(model.params),
        }
    )
    # nonlinear contact rows and maps (lmopt.railway.vehicle_contact), for `lmopt nonlinear`
    out.update({k: v for k, v in contact_arrays(model.speed, model.params).items() if k not in out})
    return out


def write_exports(
    directory: str | Path,
    speeds: Iterable[float],
    params: VehicleParameters | None = None,
) -> list[Path]:
    """Write MATLAB v5 ``.mat`` exports of the vehicle, two per speed.

    For each speed ``V``: ``vehicle_V{V}.mat`` (base vehicle, primary lateral REMOVED) and
    ``vehicle_V{V}_conventional.mat`` (primary lateral INCLUDED), with the same variables:
    ``M0``, ``C0``, ``K0``, ``B``, ``dof_names`` and ``input_names`` (cell arrays of char),
    ``V`` (the primary lateral location matrix, 17 x 4), ``speed_m_s``, ``delays_s`` (1 x 4, s),
    ``k_primary_lateral`` (``2 k_py``, N/m), ``primary_lateral_included`` (0 or 1), the
    track-friendliness outputs ``creep_Gx``, ``creep_Gv``, ``creep_Gu`` (8 x 17, 8 x 17,
    8 x 4: :func:`creepage_matrices`), ``creep_names`` (8 names), ``tgamma_weights`` (1 x 8,
    N: :func:`tgamma_weights`), the steady-curving terms ``curve_F`` (17 x 2), ``curve_Gr``
    (8 x 2), ``aoa_G`` (4 x 17), ``aoa_r`` (4 x 2) (:func:`curve_matrices`), and ``README``
    (a char string describing units and conventions).

    Parameters
    ----------
    directory:
        Output folder; created if missing.
    speeds:
        Speeds in m/s.
    params:
        The parameters; the defaults if ``None``.

    Returns
    -------
    list of pathlib.Path
        The files written, base then conventional for each speed in order.
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for v in speeds:
        for conventional in (False, True):
            model = build_vehicle(float(v), params, include_primary_lateral=conventional)
            path = out / export_filename(v, conventional=conventional)
            scipy.io.savemat(path, _mat_dict(model), format="5", do_compression=False)
            written.append(path)
    return written


def write_secondary_exports(
    directory: str | Path,
    speeds: Iterable[float],
    params: VehicleParameters | None = None,
) -> list[Path]:
    """Write the secondary-lateral base exports ``vehicle_V{V}_secondary.mat``, one per speed.

    Each holds the variables of :func:`write_exports`, with the primary lateral springs in
    ``K0`` (``primary_lateral_included = 1``) and the secondary lateral springs and dampers
    removed from ``K0`` and ``C0`` (``secondary_lateral_included = 0``). ``V`` is the
    secondary lateral location matrix (17 x 2, one device per bogie, both sides lumped);
    ``V_primary`` (17 x 4) the primary lateral one; ``k_secondary_lateral`` and
    ``c_secondary_lateral`` (``2 k_sy``, ``2 c_sy`` per bogie: N/m, Ns/m) the benchmark's
    elements that were removed.

    Parameters
    ----------
    directory:
        Output folder; created if missing.
    speeds:
        Speeds in m/s.
    params:
        The parameters; the defaults if ``None``.

    Returns
    -------
    list of pathlib.Path
        The files written, in the order of ``speeds``.
    """
    return _write_lateral_exports(directory, speeds, params, primary=True, kind="secondary")


def write_codesign_exports(
    directory: str | Path,
    speeds: Iterable[float],
    params: VehicleParameters | None = None,
) -> list[Path]:
    """Write the co-design base exports ``vehicle_V{V}_codesign.mat``, one per speed.

    Each holds the variables of :func:`write_secondary_exports`, with BOTH lateral
    suspensions removed: the primary lateral springs (``primary_lateral_included = 0``)
    and the secondary lateral springs and dampers (``secondary_lateral_included = 0``).
    ``V`` (17 x 2) places the secondary lateral devices, ``V_primary`` (17 x 4) the
    primary lateral ones.

    Parameters
    ----------
    directory:
        Output folder; created if missing.
    speeds:
        Speeds in m/s.
    params:
        The parameters; the defaults if ``None``.

    Returns
    -------
    list of pathlib.Path
        The files written, in the order of ``speeds``.
    """
    return _write_lateral_exports(directory, speeds, params, primary=False, kind="codesign")


def _write_lateral_exports(
    directory: str | Path,
    speeds: Iterable[float],
    params: VehicleParameters | None,
    *,
    primary: bool,
    kind: str,
) -> list[Path]:
    """The exports without the secondary lateral suspension (and without the primary's
    when ``primary`` is false), named by :func:`export_filename` with ``kind=True``."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for v in speeds:
        model = build_vehicle(
            float(v), params, include_primary_lateral=primary, include_secondary_lateral=False
        )
        path = out / export_filename(v, **{kind: True})
        scipy.io.savemat(path, _mat_dict(model), format="5", do_compression=False)
        written.append(path)
    return written
