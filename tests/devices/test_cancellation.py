"""Common-factor cancellation: relative to the roots' scale, and a pole at 0 stays at 0."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.devices.polynomials import cancel_common_factors
from lmopt.dynamics.location import from_v
from lmopt.dynamics.statespace import physical_poles
from lmopt.io.network_files import network_catalogue
from lmopt.railway.vehicle import build_vehicle

ROOT = Path(__file__).resolve().parents[2]

# issue 11: the reference vehicle at 45 m/s with L3 = k_y || (c_s -- b_s)
L3_DESIGN = {"k_y": 7.768e6, "c_s": 166.81, "b_s": 14678.0}


def _augmented_poles(speed: float, k: float, c: float, b: float) -> np.ndarray:
    """Poles by hand: one extra state per device, the inerter's relative velocity ``w``.

    The device force is ``F = k delta + c (delta' - w)`` with ``b w' = c (delta' - w)``
    (damper and inerter in series carry the same force), ``delta = V^T x``.
    """
    m = build_vehicle(speed, include_primary_lateral=False)
    M, C, K, V = m.M0, m.C0, m.K0, m.V_primary
    n, r = M.shape[0], V.shape[1]
    Minv = np.linalg.inv(M)
    A = np.zeros((2 * n + r, 2 * n + r))
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n, :n] = -Minv @ (K + k * V @ V.T)
    A[n : 2 * n, n : 2 * n] = -Minv @ (C + c * V @ V.T)
    A[n : 2 * n, 2 * n :] = Minv @ (c * V)
    A[2 * n :, n : 2 * n] = (c / b) * V.T
    A[2 * n :, 2 * n :] = -(c / b) * np.eye(r)
    poles = np.linalg.eigvals(A)
    return poles[np.abs(poles) > 1e-6]


def test_l3_design_near_a_pole_zero_pair_is_stable():
    net = network_catalogue([ROOT / "networks"])["L3"]
    adm = net.rational(L3_DESIGN)
    # the spring's pole stays exactly at s = 0 and the pair 2.8e-9 apart is not cancelled
    assert adm.den[-1] == 0.0
    assert adm.degree == 2
    np.testing.assert_allclose(adm(np.array([0.3j, 2.0j])), net.admittance([0.3j, 2.0j], L3_DESIGN))
    m = build_vehicle(45.0, include_primary_lateral=False)
    p = physical_poles(m.M0, m.C0, m.K0, from_v(m.V_primary), adm)
    ref = _augmented_poles(45.0, *L3_DESIGN.values())
    assert abs(p.real.max() - ref.real.max()) < 1e-9
    assert -0.0115 < p.real.max() < -0.0113  # the -c_s/b_s pole, -0.01136 1/s


def test_true_common_factor_is_cancelled_and_zero_pole_kept():
    # (s + 2)(s + 5) / (s (s + 2)) -> (s + 5) / s, pole at 0 exact
    num = np.poly([-2.0, -5.0])
    den = np.poly([0.0, -2.0 * (1 + 1e-12)])
    adm = Admittance.from_coefficients(num, den)
    np.testing.assert_allclose(adm.num, [1.0, 5.0], rtol=1e-10)
    np.testing.assert_array_equal(adm.den, [1.0, 0.0])


def test_relative_tolerance_is_scale_free():
    # the same pair 1e-6 (relative) apart is kept at every frequency scale
    for scale in (1e-4, 1.0, 1e4):
        num = np.poly([-scale, -3 * scale])
        den = np.poly([-scale * (1 + 1e-6), -7 * scale])
        n2, d2, count = cancel_common_factors(num, den, 1e-8)
        assert count == 0 and n2.size == 3 and d2.size == 3
        n3, d3, count = cancel_common_factors(num, den, 1e-5)
        assert count == 1 and n3.size == 2 and d3.size == 2
