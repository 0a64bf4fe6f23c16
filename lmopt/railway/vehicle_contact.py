"""The reference vehicle's nonlinear contact data: the rows and maps of its export.

For :mod:`lmopt.railway.vehicle` (creepage rows from
:func:`lmopt.railway.curving.creepage_matrices`), per wheelset ``i`` (left wheel at
``y = +a0``):

* ``creep_D`` (8,), N: the linear coefficients of both wheels, ``[2 f11, 2 f22, ...]``;
* ``contact_W`` (17, 8): ``V Gv^T``, the generalised force of a unit row force (the
  export's creep terms are ``C0 = V Gv^T D Gv``, so ``W (-D gamma)`` is exactly them);
* ``wheel_load_static`` (8,), N: the vehicle's weight shared equally over the 8 wheels;
* ``wheel_load_Gx``, ``wheel_load_Gv`` (8, 17): the load change of the left and right
  wheel. With no vertical wheelset DOFs it comes from (a) the primary vertical springs
  under bogie roll, ``dQ_left = -k_pz d_p phi_b`` (the spring at ``y = +d_p`` rises by
  ``d_p phi_b``), and (b) the roll balance of the wheelset under its lateral contact
  force ``F_y`` at rail level, ``r0`` below the axle: ``dQ_left = -r0 F_y / (2 a0)``, with
  ``F_y = -2 f22 gamma_y`` the linear lateral creep force (a row of ``x`` and ``x'``;
  where the creep force saturates, this overstates the load transfer). The right wheel's
  change is the opposite;
* ``flange_Gx`` (4, 17), ``flange_Gu`` (4, 4): ``d_i = y_i - y_t,i``, m;
* ``flange_W`` (17, 4): a unit lateral force on wheelset ``i``'s lateral DOF.

The values that are not in the linear model (friction, flange) are assumptions, listed
with their sources in :data:`CONTACT_DEFAULTS`.
"""

from __future__ import annotations

import numpy as np

from lmopt.railway.contact import ContactModel
from lmopt.railway.curving import creepage_matrices, tgamma_weights
from lmopt.railway.vehicle import _IDX, _WHEELSETS, DOF_NAMES, INPUT_NAMES, VehicleParameters

__all__ = ["CONTACT_DEFAULTS", "contact_arrays", "reference_contact", "static_wheel_load"]

G = 9.81
"""Gravity, m/s^2."""

CONTACT_DEFAULTS: dict[str, tuple[float | str, str]] = {
    "friction_coefficient": (
        0.3,
        "assumed: dry rail is 0.3-0.4 and wet rail 0.1-0.2 (domain notes); 0.3 the low end "
        "of dry rail",
    ),
    "creep_law": ("polach", "Polach, Vehicle System Dynamics Suppl. 33 (1999), without spin"),
    "kalker_load_exponent": (
        2.0 / 3.0,
        "Hertz contact: the contact area a b grows as Q^(2/3), and Kalker's f_ij = G a b C_ij",
    ),
    "flange_clearance_m": (
        0.0075,
        "assumed: 7-9 mm for new profiles (Iwnicki (ed.), Handbook of Railway Vehicle "
        "Dynamics); 7.5 mm taken",
    ),
    "flange_stiffness_n_m": (
        1.0e7,
        "assumed: order 1e7 N/m for the lateral contact stiffness of the flange and rail "
        "(textbook dead-band models, Handbook of Railway Vehicle Dynamics)",
    ),
}
"""Default contact values of the reference vehicle: ``name: (value, source)``."""


def static_wheel_load(params: VehicleParameters | None = None) -> float:
    """The static load of one wheel, N: the vehicle's weight over 8 wheels (about 54.5 kN)."""
    p = VehicleParameters() if params is None else params
    return (p.m_c + 2 * p.m_b + 4 * p.m_w) * G / 8.0


def contact_arrays(V: float, params: VehicleParameters | None = None) -> dict[str, np.ndarray]:
    """The contact rows and maps of the export at speed ``V`` (m/s); see the module docstring."""
    p = VehicleParameters() if params is None else params
    Gx, Gv, Gu = creepage_matrices(V, p)
    n, m = len(DOF_NAMES), len(INPUT_NAMES)
    D = tgamma_weights(p)
    W = V * Gv.T
    Q0 = np.full(8, static_wheel_load(p))
    Gq = np.zeros((8, n))
    Gqv = np.zeros((8, n))
    Gd = np.zeros((4, n))
    Gdu = np.zeros((4, m))
    Wf = np.zeros((n, 4))
    lt = p.r0 * p.f22 / p.a0  # dQ_left per unit lateral creepage: -r0 (-2 f22 g_y) / (2 a0)
    for i, ws in enumerate(_WHEELSETS):
        bogie = "bogie1" if i < 2 else "bogie2"
        left, right, ry = 2 * i, 2 * i + 1, 2 * i + 1
        Gq[left, _IDX[f"{bogie}_roll"]] = -p.k_pz * p.d_p
        Gq[left] += lt * Gx[ry]
        Gqv[left] = lt * Gv[ry]
        Gq[right] = -Gq[left]
        Gqv[right] = -Gqv[left]
        Gd[i, _IDX[f"{ws}_y"]] = 1.0
        Gdu[i, i] = -1.0
        Wf[_IDX[f"{ws}_y"], i] = 1.0
    return {
        "creep_D": D,
        "contact_W": W,
        "wheel_load_static": Q0,
        "wheel_load_Gx": Gq,
        "wheel_load_Gv": Gqv,
        "flange_Gx": Gd,
        "flange_Gu": Gdu,
        "flange_W": Wf,
        "creep_Gx": Gx,
        "creep_Gv": Gv,
        "creep_Gu": Gu,
    }


def reference_contact(
    V: float,
    params: VehicleParameters | None = None,
    *,
    law: str | None = None,
    mu: float | None = None,
    clearance_m: float | None = None,
    stiffness: float | None = None,
    load_exponent: float | None = None,
) -> ContactModel:
    """The reference vehicle's :class:`ContactModel` at speed ``V`` (m/s), defaults from
    :data:`CONTACT_DEFAULTS`."""
    a = contact_arrays(V, params)
    d = {k: v[0] for k, v in CONTACT_DEFAULTS.items()}
    return ContactModel(
        Gx=a["creep_Gx"],
        Gv=a["creep_Gv"],
        Gu=a["creep_Gu"],
        D=a["creep_D"],
        W=a["contact_W"],
        Q0=a["wheel_load_static"],
        Gq=a["wheel_load_Gx"],
        Gqv=a["wheel_load_Gv"],
        mu=float(d["friction_coefficient"] if mu is None else mu),
        law=str(d["creep_law"] if law is None else law),
        load_exponent=float(d["kalker_load_exponent"] if load_exponent is None else load_exponent),
        Gd=a["flange_Gx"],
        Gdu=a["flange_Gu"],
        Wf=a["flange_W"],
        clearance_m=float(d["flange_clearance_m"] if clearance_m is None else clearance_m),
        flange_stiffness=float(d["flange_stiffness_n_m"] if stiffness is None else stiffness),
    )
