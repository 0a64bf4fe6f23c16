"""Speed-parametric fit and critical speed, against a dense bisection on the reference vehicle.

The reference: :func:`lmopt.railway.vehicle.build_vehicle` builds the vehicle's matrices at
any speed; the primary lateral spring k and damper c are added as ``k V V^T`` and
``c V V^T`` by hand and the crossing found by scanning and bisecting ``max Re(eig)`` of the
state matrix built afresh at every speed (no fit, no admittance code).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lmopt.devices.admittance import Admittance
from lmopt.dynamics.location import from_v
from lmopt.model.speed_fit import critical_speed, fit_speed_model
from lmopt.railway.critical_speed import state_matrix
from lmopt.railway.vehicle import VehicleParameters, build_vehicle

ROOT = Path(__file__).resolve().parents[2]
K_Y, C_S = 7.768e6, 1.0e4  # the shipped baseline: conventional primary lateral + bush damping


def _dense_max_real(v: float, k: float, c: float, params=None) -> float:
    m = build_vehicle(v, params, include_primary_lateral=False)
    L = m.V_primary @ m.V_primary.T
    return float(np.max(np.linalg.eigvals(state_matrix(m.M0, m.C0 + c * L, m.K0 + k * L)).real))


def _dense_critical_speed(k: float, c: float, lo=20.0, hi=200.0, step=1.0, tol=1e-3) -> float:
    a = lo
    for b in np.arange(lo + step, hi + step, step):
        if _dense_max_real(b, k, c) >= 0:
            while b - a > tol:
                mid = 0.5 * (a + b)
                a, b = (a, mid) if _dense_max_real(mid, k, c) >= 0 else (mid, b)
            return 0.5 * (a + b)
        a = b
    raise AssertionError("no crossing")


def _exports(speeds, params=None):
    return [build_vehicle(v, params, include_primary_lateral=False) for v in speeds]


def _spring_damper(k: float, c: float) -> Admittance:
    return Admittance.from_coefficients([c, k], [1.0, 0.0])


@pytest.fixture(scope="module")
def dense():
    return {(K_Y, C_S): _dense_critical_speed(K_Y, C_S), (K_Y / 4, C_S): None}


def test_fit_finds_creep_damping_over_speed():
    ms = _exports([20.0, 30.0, 40.0])
    fit = fit_speed_model([20.0, 30.0, 40.0], [(m.M0, m.C0, m.K0) for m in ms])
    assert fit.ok
    assert fit.bases == {"M": ("1",), "C": ("1", "1/V"), "K": ("1",)}
    assert max(fit.holdout_error.values()) < 1e-12
    # extrapolated far outside the exports, still the vehicle's own matrices to rounding
    ref = build_vehicle(120.0, include_primary_lateral=False)
    M, C, K = fit.matrices(120.0)
    np.testing.assert_allclose(M, ref.M0, rtol=0, atol=1e-12 * np.abs(ref.M0).max())
    np.testing.assert_allclose(C, ref.C0, rtol=0, atol=1e-12 * np.abs(ref.C0).max())
    np.testing.assert_allclose(K, ref.K0, rtol=0, atol=1e-12 * np.abs(ref.K0).max())


def test_critical_speed_matches_dense_bisection(dense):
    ms = _exports([20.0, 30.0, 40.0])
    fit = fit_speed_model([20.0, 30.0, 40.0], [(m.M0, m.C0, m.K0) for m in ms])
    loc = from_v(ms[0].V_primary)
    cs = critical_speed(fit, loc, _spring_damper(K_Y, C_S), v_range=(10.0, 200.0))
    assert cs.method == "bisection"
    ref = dense[(K_Y, C_S)]
    assert 80.0 < ref < 90.0  # the conventional primary: about 85 m/s with the bush damping
    assert abs(cs.speed_m_s - ref) < 0.1
    # a softer primary lateral spring lowers the critical speed steeply
    soft = critical_speed(fit, loc, _spring_damper(K_Y / 4, C_S), v_range=(10.0, 200.0))
    ref_soft = _dense_critical_speed(K_Y / 4, C_S, lo=10.0)
    assert abs(soft.speed_m_s - ref_soft) < 0.1
    assert soft.speed_m_s < 0.8 * cs.speed_m_s


def test_holdout_fails_on_an_export_that_is_not_speed_parametric():
    speeds = [40.0, 70.0, 100.0, 130.0]
    ms = _exports(speeds)
    # the export at 100 m/s comes from another wheel-rail state (conicity 0.2, not 0.15):
    # no affine law in V reproduces it
    worn = build_vehicle(100.0, VehicleParameters(conicity=0.2), include_primary_lateral=False)
    mats = [(m.M0, m.C0, m.K0) for m in ms]
    mats[2] = (worn.M0, worn.C0, worn.K0)
    fit = fit_speed_model(speeds, mats)
    assert not fit.ok
    assert "not speed-parametric" in fit.describe()
    loc = from_v(ms[0].V_primary)
    adm = _spring_damper(K_Y, C_S)
    rs = []
    for M, C, K in mats:
        L = loc.Lm
        rs.append(float(np.max(np.linalg.eigvals(state_matrix(M, C + C_S * L, K + K_Y * L)).real)))
    cs = critical_speed(fit, loc, adm, export_max_real=rs)
    assert cs.method == "interpolation"
    assert np.isfinite(cs.speed_m_s) and cs.error_m_s == 30.0  # the bracket 70 .. 100 m/s
    assert 70.0 <= cs.speed_m_s <= 100.0
    assert "between the exports at 70 and 100 m/s" in cs.note
