"""Creep-force laws: the force of the rail on a wheel as a function of its creepages.

Each law takes the creepages ``s_x``, ``s_y`` of one wheel (slip velocity of the wheel
relative to the rail over the speed, dimensionless), the linear (Kalker) coefficients
``f11``, ``f22`` (N) at this wheel's load, the normal load ``Q`` (N) and the friction
coefficient ``mu``, and returns the creep forces ON THE WHEEL ``(F_x, F_y)`` (N). Every law
reduces to Kalker's linear theory ``F = -(f11 s_x, f22 s_y)`` for small creepage and tends
to the Coulomb limit ``|F| = mu Q`` for large creepage; the force acts along the linear
force ``(f11 s_x, f22 s_y)`` (the creepage direction for ``f11 = f22``). Spin is
neglected. All functions are vectorised over arrays of wheels.

Laws
----
``polach``
    Polach, "A simple fast method for calculation of wheel-rail creep forces",
    Vehicle System Dynamics Suppl. 33 (1999) 728-739, eq. (13) without spin:
    ``F = (2 Q mu / pi) (eps / (1 + eps^2) + arctan eps)``, with the gradient of the
    tangential stress ``eps = pi |F_L| / (4 Q mu)`` written through the linear force
    ``F_L = (f11 s_x, f22 s_y)`` (Polach's ``eps = (2/3) C pi a^2 b s / (Q mu)`` with
    ``C pi a^2 b (2/3) = 4 f / pi`` the coefficient that makes ``dF/ds = f`` at ``s = 0``).
    Polach (Wear 258, 2005) adds the reduction factors ``k_A``, ``k_S`` of the falling
    friction at large creepage; they are not used here.
``shen_hedrick_elkins``
    Shen, Hedrick and Elkins, "A comparison of alternative creep force models for rail
    vehicle dynamic analysis", Proc. 8th IAVSD Symposium (1983) 591-605 (after Johnson
    and Vermeulen's cubic): with ``u = |F_L| / (mu Q)``,
    ``F = mu Q (u - u^2/3 + u^3/27)`` for ``u < 3`` and ``F = mu Q`` beyond, both
    components scaled by ``F / |F_L|``.
``linear``
    Kalker's linear theory, ``F = -F_L``, unbounded (for checks).

Load dependence of the coefficients: in Hertz contact the area ``a b`` grows as
``Q^(2/3)`` and Kalker's coefficients ``f_ij = G a b C_ij`` with it, so
:func:`kalker_at_load` scales the export's coefficients by ``(Q / Q0)^n`` (``n = 2/3``
for Hertz, 0 to keep them constant).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "CREEP_LAWS",
    "creep_forces",
    "kalker_at_load",
    "polach_magnitude",
    "shen_hedrick_elkins_magnitude",
]

CREEP_LAWS: tuple[str, ...] = ("polach", "shen_hedrick_elkins", "linear")
"""The creep-force laws :func:`creep_forces` knows."""


_LIFTED_N = 1e-9
"""The friction limit ``mu Q`` (N) used for a wheel whose load is not positive (lifted):
its force is at most this."""


def _limit(Q: np.ndarray, mu: float) -> np.ndarray:
    return np.maximum(mu * np.asarray(Q, dtype=float), _LIFTED_N)


def polach_magnitude(F_L: np.ndarray, Q: np.ndarray, mu: float) -> np.ndarray:
    """Polach's creep-force magnitude (N) for a linear-theory force ``F_L >= 0`` (N).

    ``(2 Q mu / pi) (eps / (1 + eps^2) + arctan eps)``, ``eps = pi F_L / (4 Q mu)``; the
    slope at ``F_L = 0`` is 1 and the limit is ``mu Q``. A lifted wheel (``Q <= 0``)
    carries at most 1e-9 N.
    """
    muQ = _limit(Q, mu)
    eps = (0.25 * math.pi) * np.asarray(F_L, dtype=float) / muQ
    return (2.0 / math.pi) * muQ * (eps / (1.0 + eps * eps) + np.arctan(eps))


def shen_hedrick_elkins_magnitude(F_L: np.ndarray, Q: np.ndarray, mu: float) -> np.ndarray:
    """Shen-Hedrick-Elkins creep-force magnitude (N) for a linear-theory force ``F_L >= 0``.

    ``mu Q (u - u^2/3 + u^3/27)`` with ``u = F_L / (mu Q)`` for ``u < 3``, else ``mu Q``.
    A lifted wheel (``Q <= 0``) carries at most 1e-9 N.
    """
    muQ = _limit(Q, mu)
    u = np.minimum(np.asarray(F_L, dtype=float) / muQ, 3.0)
    return muQ * (u * (1.0 - u * (1.0 / 3.0 - u / 27.0)))


def kalker_at_load(f0: np.ndarray, Q: np.ndarray, Q0: np.ndarray, exponent: float) -> np.ndarray:
    """Kalker coefficients (N) at load ``Q`` from ``f0`` at the static load ``Q0``: ``f0 (Q/Q0)^n``.

    ``n = 2/3`` for Hertz contact (``a b ~ Q^(2/3)``); loads below zero give zero.
    """
    if exponent == 0.0:
        return np.asarray(f0, dtype=float) * np.ones_like(np.asarray(Q, dtype=float))
    ratio = np.maximum(np.asarray(Q, dtype=float), 0.0) / np.asarray(Q0, dtype=float)
    return np.asarray(f0, dtype=float) * ratio**exponent


def creep_forces(
    law: str,
    s_x: np.ndarray,
    s_y: np.ndarray,
    f11: np.ndarray,
    f22: np.ndarray,
    Q: np.ndarray,
    mu: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Creep forces ON the wheel ``(F_x, F_y)`` (N) of one of :data:`CREEP_LAWS`.

    Parameters
    ----------
    law:
        ``"polach"``, ``"shen_hedrick_elkins"`` or ``"linear"``.
    s_x, s_y:
        Longitudinal and lateral creepage of each wheel (dimensionless).
    f11, f22:
        Kalker's longitudinal and lateral coefficients of each wheel at its load (N).
    Q:
        Normal load of each wheel (N); no force where ``Q <= 0``.
    mu:
        Friction coefficient.

    Returns
    -------
    F_x, F_y:
        ``-(f11 s_x, f22 s_y) F / |F_L|`` with ``F`` the law's magnitude.
    """
    Lx = np.asarray(f11, dtype=float) * np.asarray(s_x, dtype=float)
    Ly = np.asarray(f22, dtype=float) * np.asarray(s_y, dtype=float)
    if law == "linear":
        return -Lx, -Ly
    F_L = np.hypot(Lx, Ly)
    if law == "polach":
        F = polach_magnitude(F_L, Q, mu)
    elif law == "shen_hedrick_elkins":
        F = shen_hedrick_elkins_magnitude(F_L, Q, mu)
    else:
        raise ValueError(f"creep law '{law}' is not one of {', '.join(CREEP_LAWS)}")
    # F / F_L -> 1 as F_L -> 0 for both laws (slope 1 at zero); at F_L = 0 the force is 0
    scale = F / np.maximum(F_L, 1e-300)
    return -Lx * scale, -Ly * scale
