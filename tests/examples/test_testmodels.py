"""Scalable test models (lmopt.examples.testmodels): small sizes only."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lmopt.examples.testmodels import (
    CARBODY_LENGTH_M,
    FIRST_BENDING_HZ,
    INTERCAR_C_NS_M,
    INTERCAR_K_N_M,
    MODAL_DAMPING,
    VEHICLE_PITCH_M,
    beam_roots,
    beam_shapes,
    flexible_vehicle,
    train,
)
from lmopt.railway.critical_speed import state_matrix
from lmopt.railway.vehicle import DOF_NAMES, build_vehicle, wheelset_delays

V = 30.0


def max_real_part(M, C, K, zero_tol: float = 1e-6) -> float:
    lam = np.linalg.eigvals(state_matrix(M, C, K))
    lam = lam[np.abs(lam) >= zero_tol]
    return float(np.max(lam.real))


def translation(model) -> np.ndarray:
    """All carbodies and bogies translating laterally together (unit lateral motion)."""
    t = np.zeros(model.n)
    for j, name in enumerate(model.dof_names):
        base = name.split("_", 1)[1] if model.n_vehicles > 1 else name
        if base in ("carbody_y", "bogie1_y", "bogie2_y"):
            t[j] = 1.0
    return t


# --------------------------------------------------------------------------- beam
def test_beam_roots_match_the_free_free_values():
    a = beam_roots(5)
    np.testing.assert_allclose(a[:3], [4.730040745, 7.853204624, 10.995607838], rtol=1e-9)
    assert np.all(np.abs(np.cos(a) * np.cosh(a) - 1.0) < 1e-6 * np.cosh(a))
    a_many = beam_roots(60)
    np.testing.assert_allclose(a_many[-1], (60 + 0.5) * math.pi, rtol=1e-12)


def test_beam_shapes_are_normalised_and_orthogonal_to_rigid_motions():
    L = CARBODY_LENGTH_M
    a = beam_roots(6)
    xi = np.linspace(0.0, L, 40001)
    phi = beam_shapes(a, L, xi)
    gram = np.trapezoid(phi[:, :, None] * phi[:, None, :], xi, axis=0) / L
    np.testing.assert_allclose(gram, np.eye(6), atol=1e-6)
    np.testing.assert_allclose(np.trapezoid(phi, xi, axis=0) / L, 0.0, atol=1e-6)
    np.testing.assert_allclose(np.trapezoid(phi * (xi - L / 2)[:, None], xi, axis=0), 0, atol=1e-5)
    np.testing.assert_allclose(np.abs(phi[0]), 2.0, rtol=1e-9)  # free ends
    np.testing.assert_allclose(np.abs(phi[-1]), 2.0, rtol=1e-9)
    # no overflow for very high modes (n = 2000 needs a_k up to ~6300)
    high = beam_shapes(np.array([(1983 + 0.5) * math.pi]), L, np.array([0.0, 2.5, 12.0, L]))
    assert np.all(np.isfinite(high)) and np.max(np.abs(high)) <= 2.0 + 1e-9


# --------------------------------------------------------------------------- flexible vehicle
def test_flexible_vehicle_without_modes_is_the_reference_vehicle():
    m = flexible_vehicle(0, V)
    veh = build_vehicle(V, include_primary_lateral=False)
    for a, b in ((m.M0, veh.M0), (m.C0, veh.C0), (m.K0, veh.K0), (m.B, veh.B)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(m.V, veh.V_primary)
    np.testing.assert_allclose(m.delays, wheelset_delays(V))
    assert m.dof_names == DOF_NAMES and m.r == 4 and m.k_primary == 2 * veh.params.k_py


@pytest.mark.parametrize("n_flex", [3, 12])
def test_flexible_vehicle_structure(n_flex):
    m = flexible_vehicle(n_flex, V)
    p = m.params
    n = 17 + n_flex
    assert m.n == n and m.r == 4 and m.B.shape == (n, 4) and len(m.dof_names) == n
    assert m.dof_names[17:] == tuple(f"carbody_bend{k + 1}" for k in range(n_flex))
    assert m.flex_hz[0] == pytest.approx(FIRST_BENDING_HZ)
    assert m.flex_hz[1] == pytest.approx(FIRST_BENDING_HZ * (7.853204624 / 4.730040745) ** 2)
    f = slice(17, n)
    w = 2 * np.pi * m.flex_hz
    np.testing.assert_allclose(np.diag(m.M0[f, f]), p.m_c)
    # modal stiffness and damping plus the secondary lateral springs at x = +/- l
    phi = beam_shapes(beam_roots(n_flex), CARBODY_LENGTH_M, CARBODY_LENGTH_M / 2 + np.array(
        [p.l_c, -p.l_c]))  # fmt: skip
    coupling = 2 * p.k_sy * (phi.T @ phi)
    Kf = np.diag(p.m_c * w**2) + coupling
    np.testing.assert_allclose(m.K0[f, f], Kf, rtol=1e-12, atol=1e-12 * coupling.max())
    np.testing.assert_allclose(
        m.C0[f, f], np.diag(2 * MODAL_DAMPING * w * p.m_c) + 2 * p.c_sy * (phi.T @ phi),
        rtol=1e-12, atol=1e-12 * p.c_sy,
    )  # fmt: skip
    # the rigid 17 x 17 block is the reference vehicle's; no B or V rows on the modes
    veh = build_vehicle(V, include_primary_lateral=False)
    np.testing.assert_array_equal(m.K0[:17, :17], veh.K0)
    assert not np.any(m.B[f]) and not np.any(m.V[f])
    # relative lateral displacement at the secondary of bogie 1: carbody side has -phi
    i_y = DOF_NAMES.index("bogie1_y")
    np.testing.assert_allclose(m.K0[i_y, f], -2 * p.k_sy * phi[0], rtol=1e-12)
    # stiffness non-symmetric (creep), like the exports
    assert not np.allclose(m.K0, m.K0.T)


@pytest.mark.parametrize("n_flex", [0, 3, 10])
def test_flexible_vehicle_base_properties(n_flex):
    m = flexible_vehicle(n_flex, V)
    t = translation(m)
    # one undamped rigid-body mode: K0 and C0 annihilate the lateral translation
    np.testing.assert_allclose(m.K0 @ t, 0.0, atol=1e-6)
    np.testing.assert_allclose(m.C0 @ t, 0.0, atol=1e-9)
    assert np.linalg.matrix_rank(m.K0) == m.n - 1
    # the base is unstable at 30 m/s, and the conventional primary lateral makes it stable
    assert max_real_part(m.M0, m.C0, m.K0) > 0.5
    assert max_real_part(m.M0, m.C0, m.conventional_stiffness()) < -0.5


def test_carbody_floor_weights():
    m0 = flexible_vehicle(0, V)
    w = m0.carbody_lateral(9.5, 1.0)
    expect = np.zeros(17)
    expect[[0, 1, 2]] = [1.0, 9.5, 0.8]  # floor 1.0 m above rail: 0.8 m below the CoG
    np.testing.assert_allclose(w, expect)
    m = flexible_vehicle(4, V)
    w = m.carbody_lateral(-12.0, 1.0)
    np.testing.assert_allclose(np.abs(w[17:]), 2.0, rtol=1e-9)  # free end of the beam
    with pytest.raises(ValueError):
        m.carbody_lateral(0.0, 1.0, vehicle=1)


# --------------------------------------------------------------------------- trains
def test_train_of_one_is_the_vehicle():
    t = train(1, V, n_flex=2)
    m = flexible_vehicle(2, V)
    for a, b in ((t.M0, m.M0), (t.C0, m.C0), (t.K0, m.K0), (t.B, m.B), (t.V, m.V)):
        np.testing.assert_array_equal(a, b)
    assert t.dof_names[0] == "v1_carbody_y"


@pytest.mark.parametrize(("N", "n_flex"), [(2, 0), (3, 0), (2, 2)])
def test_train_structure_and_base_properties(N, n_flex):
    t = train(N, V, n_flex=n_flex)
    nv = 17 + n_flex
    assert t.n == N * nv and t.r == 4 * N and t.B.shape == (t.n, 4 * N)
    assert len(t.input_names) == 4 * N and t.input_names[4] == "v2_track_y1"
    # delays along the train: wheelset 1 of vehicle 2 is one vehicle pitch behind
    assert t.delays[4] == pytest.approx(VEHICLE_PITCH_M / V)
    assert np.all(np.diff(t.delays) >= 0)
    # inter-car elements: the coupling off-diagonal blocks are rank one, k_ic v_rear v_front^T
    m = flexible_vehicle(n_flex, V)
    rear = m.carbody_lateral(-CARBODY_LENGTH_M / 2, 1.0)
    front = m.carbody_lateral(CARBODY_LENGTH_M / 2, 1.0)
    np.testing.assert_allclose(
        t.K0[:nv, nv : 2 * nv], -INTERCAR_K_N_M * np.outer(rear, front), atol=1e-9
    )
    np.testing.assert_allclose(
        t.C0[:nv, nv : 2 * nv], -INTERCAR_C_NS_M * np.outer(rear, front), atol=1e-9
    )
    # devices act on one wheelset each; rigid-body translation of the whole train is free
    assert np.all(np.count_nonzero(t.V, axis=0) == np.count_nonzero(m.V[:, 0]))
    tr = translation(t)
    np.testing.assert_allclose(t.K0 @ tr, 0.0, atol=1e-6)
    np.testing.assert_allclose(t.C0 @ tr, 0.0, atol=1e-9)
    assert np.linalg.matrix_rank(t.K0) == t.n - 1
    assert max_real_part(t.M0, t.C0, t.conventional_stiffness()) < -0.5


def test_bad_sizes():
    with pytest.raises(ValueError):
        flexible_vehicle(-1, V)
    with pytest.raises(ValueError):
        train(0, V)


def test_flexible_vehicle_with_an_export_spread_of_frequencies():
    """``f_max_hz``: bending frequencies geometric from f1 to f_max, modal stiffness
    ``(2 pi f)^2 m_c`` on the diagonal, the same beam shapes."""
    from lmopt.examples.testmodels import FIRST_BENDING_HZ, flexible_vehicle

    free = flexible_vehicle(6, 30.0)
    spread = flexible_vehicle(6, 30.0, f_max_hz=2000.0)
    f = np.geomspace(FIRST_BENDING_HZ, 2000.0, 6)
    np.testing.assert_allclose(spread.flex_hz, f, rtol=1e-15)
    m_c = spread.params.m_c
    k = np.diag(spread.K0)[17:]
    coupling = np.diag(free.K0)[17:] - (2 * np.pi * free.flex_hz) ** 2 * m_c
    np.testing.assert_allclose(k, (2 * np.pi * f) ** 2 * m_c + coupling, rtol=1e-12)
    np.testing.assert_array_equal(spread.M0, free.M0)
    assert np.abs(spread.K0).max() < 1e15  # what lmopt accepts from an export
