"""Creep-force laws against their published closed forms, and the contact model's rows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lmopt.railway.contact import ContactModel, RollingRadiusTable
from lmopt.railway.creep import creep_forces, kalker_at_load
from lmopt.railway.vehicle import VehicleParameters, build_vehicle
from lmopt.railway.vehicle_contact import contact_arrays, reference_contact, static_wheel_load

F11, F22, Q, MU = 1.0e7, 0.8e7, 54.5e3, 0.3


def _polach(s: float, f: float, q: float, mu: float) -> float:
    """Polach (1999) eq. 13 without spin, scalar, with eps = pi f s / (4 Q mu)."""
    eps = math.pi * f * s / (4 * q * mu)
    return 2 * q * mu / math.pi * (eps / (1 + eps**2) + math.atan(eps))


def _she(s: float, f: float, q: float, mu: float) -> float:
    """Shen-Hedrick-Elkins (1983), scalar."""
    u = f * s / (mu * q)
    return mu * q * (u - u**2 / 3 + u**3 / 27) if u < 3 else mu * q


@pytest.mark.parametrize("law", ["polach", "shen_hedrick_elkins"])
def test_slope_at_zero_is_the_kalker_coefficient(law: str) -> None:
    s = 1e-10
    fx, _ = creep_forces(law, s, 0.0, F11, F22, Q, MU)
    _, fy = creep_forces(law, 0.0, s, F11, F22, Q, MU)
    assert -fx / s == pytest.approx(F11, rel=1e-6)
    assert -fy / s == pytest.approx(F22, rel=1e-6)


@pytest.mark.parametrize(("law", "ref"), [("polach", _polach), ("shen_hedrick_elkins", _she)])
def test_magnitude_follows_the_closed_form_and_tends_to_mu_q(law: str, ref) -> None:
    for s in (1e-5, 1e-4, 5e-4, 2e-3, 1e-2, 0.2):
        fx, fy = creep_forces(law, s, 0.0, F11, F22, Q, MU)
        assert fy == 0.0
        assert -fx == pytest.approx(ref(s, F11, Q, MU), rel=1e-12)
    fx, _ = creep_forces(law, 1.0, 0.0, F11, F22, Q, MU)
    assert -fx == pytest.approx(MU * Q, rel=1e-6)
    assert -fx <= MU * Q * (1 + 1e-12)


def test_shen_hedrick_elkins_hand_values() -> None:
    # u = 1.5: mu Q (1.5 - 0.75 + 0.125) = 0.875 mu Q; u >= 3: mu Q exactly
    s = 1.5 * MU * Q / F11
    fx, _ = creep_forces("shen_hedrick_elkins", s, 0.0, F11, F22, Q, MU)
    assert -fx == pytest.approx(0.875 * MU * Q, rel=1e-12)
    fx, _ = creep_forces("shen_hedrick_elkins", 3.0 * MU * Q / F11, 0.0, F11, F22, Q, MU)
    assert -fx == pytest.approx(MU * Q, rel=1e-12)


@pytest.mark.parametrize("law", ["polach", "shen_hedrick_elkins"])
def test_combined_creepage_force_is_along_the_linear_force(law: str) -> None:
    sx, sy = 2e-3, -1e-3
    fx, fy = creep_forces(law, sx, sy, F11, F22, Q, MU)
    lx, ly = F11 * sx, F22 * sy
    assert fx * ly - fy * lx == pytest.approx(0.0, abs=1e-9 * abs(lx * ly))
    assert fx * lx + fy * ly < 0
    mag = _polach if law == "polach" else _she
    # the magnitude is the law applied to |F_L| (f = 1, s = |F_L|)
    assert math.hypot(fx, fy) == pytest.approx(mag(math.hypot(lx, ly), 1.0, Q, MU), rel=1e-12)


def test_lifted_wheel_carries_no_force() -> None:
    fx, fy = creep_forces("polach", 1e-3, 1e-3, F11, F22, -100.0, MU)
    assert abs(fx) <= 1e-9 and abs(fy) <= 1e-9


def test_kalker_coefficients_scale_with_hertz_area() -> None:
    assert kalker_at_load(F11, 2 * Q, Q, 2 / 3) == pytest.approx(F11 * 2 ** (2 / 3), rel=1e-14)
    assert kalker_at_load(F11, 2 * Q, Q, 0.0) == F11


def test_static_wheel_load_of_the_reference_vehicle() -> None:
    assert static_wheel_load() == pytest.approx((32000 + 2 * 2615 + 4 * 1813) * 9.81 / 8)


def test_contact_rows_reproduce_the_exported_creep_terms() -> None:
    """W (-D gamma) is the export's creep force: C0 = W D Gv, K0 = W D Gx, B = -W D Gu."""
    V = 30.0
    a = contact_arrays(V)
    W, D = a["contact_W"], np.diag(a["creep_D"])
    c_creep = 2 * (build_vehicle(V, include_primary_lateral=False).C0
                   - build_vehicle(2 * V, include_primary_lateral=False).C0)
    no_creep = VehicleParameters(f11=0.0, f22=0.0)
    veh = build_vehicle(V, include_primary_lateral=False)
    k_creep = veh.K0 - build_vehicle(V, no_creep, include_primary_lateral=False).K0
    scale = np.max(np.abs(veh.C0))
    np.testing.assert_allclose(W @ D @ a["creep_Gv"], c_creep, atol=1e-9 * scale)
    np.testing.assert_allclose(W @ D @ a["creep_Gx"], k_creep, atol=1e-9 * np.max(np.abs(k_creep)))
    np.testing.assert_allclose(-W @ D @ a["creep_Gu"], veh.B, atol=1e-9 * np.max(np.abs(veh.B)))


def _rows(cm: ContactModel, gamma=None, dQ=None, d=None) -> np.ndarray:
    w = cm.n_wheelsets
    r = np.zeros(5 * w)
    if gamma is not None:
        r[: 2 * w] = gamma
    if dQ is not None:
        r[2 * w : 4 * w] = dQ
    if d is not None:
        r[4 * w :] = d
    return r


def test_linear_law_reproduces_the_linear_forces_exactly() -> None:
    """Left and right wheels (gamma_x opposite) combine to -D gamma: the correction is 0."""
    cm = reference_contact(30.0, law="linear", load_exponent=0.0)
    g = np.random.default_rng(1).normal(size=8) * 1e-2
    np.testing.assert_allclose(cm.forces_from_rows(_rows(cm, g))[:8], 0.0, atol=1e-6)


def test_small_creepage_correction_is_second_order() -> None:
    cm = reference_contact(30.0)
    g = np.random.default_rng(2).normal(size=8)
    for amp in (1e-6, 1e-7):
        corr = cm.forces_from_rows(_rows(cm, amp * g))[:8]
        lin = cm.D * amp * g
        assert np.max(np.abs(corr)) / np.max(np.abs(lin)) < 1e-3 * amp / 1e-6


def test_saturated_row_force_is_the_friction_limit() -> None:
    cm = reference_contact(30.0, load_exponent=0.0)
    g = np.zeros(8)
    g[1] = 0.5  # lateral creepage of wheelset 1: both wheels saturate
    out = cm.forces_from_rows(_rows(cm, g))
    # F_nl = -2 mu Q0 (both wheels); F_nl - F_lin = -2 mu Q0 + D gamma
    assert out[1] == pytest.approx(-2 * cm.mu * cm.Q0[0] + cm.D[1] * 0.5, rel=1e-9)


def test_load_rows_bogie_roll_and_load_transfer() -> None:
    a = contact_arrays(30.0)
    p = VehicleParameters()
    x = np.zeros(17)
    x[5] = 0.01  # bogie1 roll
    dq = a["wheel_load_Gx"] @ x
    assert dq[0] == pytest.approx(-p.k_pz * p.d_p * 0.01)
    assert dq[1] == pytest.approx(p.k_pz * p.d_p * 0.01)
    # wheelset 1 yaw 1 mrad: gamma_y = -psi, F_y = -2 f22 gamma_y; dQ_left = -r0 F_y / (2 a0)
    x = np.zeros(17)
    x[10] = 1e-3
    dq = a["wheel_load_Gx"] @ x
    fy = -2 * p.f22 * (-1e-3)
    assert dq[0] == pytest.approx(-p.r0 * fy / (2 * p.a0))
    assert dq[0] + dq[1] == pytest.approx(0.0, abs=1e-9)


def test_flange_dead_band() -> None:
    cm = reference_contact(30.0, clearance_m=0.0075, stiffness=1e7)
    f = cm.forces_from_rows(_rows(cm, d=np.array([0.005, 0.0085, -0.0085, 0.0])))[8:]
    np.testing.assert_allclose(f, [0.0, -1e4, 1e4, 0.0], atol=1e-6)


def test_rolling_radius_table_replaces_the_conicity_term() -> None:
    tab = RollingRadiusTable(np.array([-0.01, 0.0, 0.01]), np.array([-0.004, 0.0, 0.004]),
                             conicity=0.15, r0_m=0.46)
    # table slope 0.4 = 2 x 0.2: gamma_x gains (0.15 d - 0.2 d) / r0
    assert tab.correction(np.array([0.005]))[0] == pytest.approx(-0.05 * 0.005 / 0.46)
    with pytest.raises(ValueError):
        RollingRadiusTable(np.array([0.0, 0.0]), np.array([0.0, 0.0]), 0.15, 0.46)
