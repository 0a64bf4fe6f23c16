"""Tests of the reference vehicle (railway.vehicle): Manchester Benchmark Vehicle 1, lateral."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.io

from lmopt.examples.vehicle_exports import export_filename, write_exports
from lmopt.railway import curving, vehicle
from lmopt.railway.critical_speed import least_damped_real_part, state_matrix
from lmopt.railway.critical_speed import vehicle_critical_speed as critical_speed
from lmopt.railway.vehicle import (
    DOF_NAMES,
    INPUT_NAMES,
    VehicleParameters,
    build_vehicle,
    free_wheelset,
    kinematic_wavelength,
    wheelset_delays,
)

P = VehicleParameters()
IDX = {name: i for i, name in enumerate(DOF_NAMES)}
N = 17


def _poles_and_modes(model: vehicle.VehicleModel) -> tuple[np.ndarray, np.ndarray]:
    w, X = np.linalg.eig(state_matrix(model.M0, model.C0, model.K0))
    return w, X[:N, :]  # displacement part of the eigenvectors


def _energy_fraction(model: vehicle.VehicleModel, q: np.ndarray) -> np.ndarray:
    """Share of each DOF in the modal kinetic energy (M0 is diagonal)."""
    e = np.diag(model.M0) * np.abs(q) ** 2
    return e / e.sum()


def _dominant_mode(model: vehicle.VehicleModel, dof: str, f_max: float = 3.0) -> complex:
    """The oscillatory pole below f_max (Hz) with the largest kinetic-energy share of ``dof``."""
    w, Q = _poles_and_modes(model)
    best, best_share = None, -1.0
    for k in range(w.size):
        if w[k].imag <= 0 or abs(w[k]) / (2 * math.pi) > f_max:
            continue
        share = _energy_fraction(model, Q[:, k])[IDX[dof]]
        if share > best_share:
            best, best_share = w[k], share
    assert best is not None and best_share > 0.5, (dof, best_share)
    return best


# --------------------------------------------------------------------------------------------
# parameters, names, delays
# --------------------------------------------------------------------------------------------


def test_names_and_shapes() -> None:
    assert len(DOF_NAMES) == N and len(set(DOF_NAMES)) == N
    assert DOF_NAMES[:4] == ("carbody_y", "carbody_yaw", "carbody_roll", "bogie1_y")
    assert DOF_NAMES[-2:] == ("wheelset4_y", "wheelset4_yaw")
    assert INPUT_NAMES == ("track_y1", "track_y2", "track_y3", "track_y4")
    m = build_vehicle(30.0, include_primary_lateral=False)
    for a in (m.M0, m.C0, m.K0):
        assert a.shape == (N, N)
    assert m.B.shape == (N, 4) and m.V_primary.shape == (N, 4)
    assert m.dof_names == DOF_NAMES and m.input_names == INPUT_NAMES


def test_every_parameter_documents_unit_and_source() -> None:
    for f in dataclasses.fields(VehicleParameters):
        assert f.metadata["unit"] and f.metadata["source"], f.name
    table = vehicle.parameter_table()
    assert "conicity = 0.15" in table and "k_py = 3.884e+06 N/m" in table
    assert P.k_py_total == 2 * 3.884e6


def test_parameters_are_checked() -> None:
    with pytest.raises(ValueError):
        VehicleParameters(m_c=0.0)
    with pytest.raises(ValueError):
        VehicleParameters(k_sy=-1.0)
    with pytest.raises(ValueError):
        VehicleParameters(f11=math.nan)
    with pytest.raises(ValueError):
        build_vehicle(0.0, include_primary_lateral=True)


def test_wheelset_delays() -> None:
    V = 30.0
    tau = wheelset_delays(V)
    b, half = 1.28, 9.5
    expected = np.array([0.0, 2 * b, 2 * half, 2 * half + 2 * b]) / V
    np.testing.assert_allclose(tau, expected, rtol=1e-15)


def test_input_matrix() -> None:
    m = build_vehicle(25.0, include_primary_lateral=False)
    gain = 2 * P.f11 * P.a0 * P.conicity / P.r0
    expected = np.zeros((N, 4))
    for i in range(4):
        expected[IDX[f"wheelset{i + 1}_yaw"], i] = gain
    np.testing.assert_array_equal(m.B, expected)


# --------------------------------------------------------------------------------------------
# the free wheelset and the kinematic oscillation
# --------------------------------------------------------------------------------------------


def test_kinematic_wavelength_value() -> None:
    assert kinematic_wavelength(P) == pytest.approx(9.53, abs=0.005)


@pytest.mark.parametrize("V", [10.0, 30.0])
def test_free_wheelset_kinematic_mode(V: float) -> None:
    """The free wheelset's oscillatory pole against a perturbation expansion (derived here).

    With ``c1 = 2 f22/V``, ``c2 = 2 f11 a0^2/V``, ``kt = 2 f11 a0 lambda/r0`` the characteristic
    equation ``(m s^2 + c1 s)(I s^2 + c2 s) + 2 f22 kt = 0``, divided by ``c1 c2``, is

        s^2 (1 + e1 s)(1 + e2 s) + wk^2 = 0,   e1 = m/c1, e2 = I/c2,
        wk^2 = 2 f22 kt / (c1 c2) = V^2 lambda / (r0 a0)            (Klingel).

    With ``s = j wk (1 + eta)``, ``E = (e1 + e2) wk``, ``Q = e1 e2 wk^2`` (both small when the
    creep forces dominate inertia), order by order:
    ``eta = -j E/2 + (Q/2 - 5 E^2/8) + O(E^3)``. So the pole is
    ``Re s = E wk / 2 (1 + O(E))`` (> 0: the unsuspended wheelset is always unstable) and
    ``Im s = wk (1 + Q/2 - 5 E^2/8 + O(E^3))``. At 10 m/s E = 0.0125; at 30 m/s E = 0.113.
    """
    M, C, K = free_wheelset(V, P)
    assert M.shape == C.shape == K.shape == (2, 2)
    wk = V * math.sqrt(P.conicity / (P.r0 * P.a0))
    e1, e2 = M[0, 0] / C[0, 0], M[1, 1] / C[1, 1]
    E, Q = (e1 + e2) * wk, e1 * e2 * wk**2
    poles = np.linalg.eigvals(state_matrix(M, C, K))
    s = poles[np.argmin(np.abs(poles - 1j * wk))]
    # the brief's check: Klingel's frequency within 2 %, wavelength 2 pi V / w ~ 9.53 m
    assert s.imag == pytest.approx(wk, rel=0.02)
    assert 2 * math.pi * V / s.imag == pytest.approx(kinematic_wavelength(P), rel=0.02)
    # the sharper, derived check
    assert abs(s.imag / wk - (1 + Q / 2 - 5 * E**2 / 8)) < E**3
    assert s.real > 0
    assert s.real == pytest.approx(E * wk / 2, rel=E)
    # the finite-creep frequency is below Klingel's by about 5 E^2 / 8 (non-trivial at 30 m/s)
    assert s.imag < wk


def test_free_wheelset_tends_to_klingel_for_large_creep_coefficients() -> None:
    V = 30.0
    stiff = dataclasses.replace(P, f11=P.f11 * 1e3, f22=P.f22 * 1e3)
    M, C, K = free_wheelset(V, stiff)
    wk = V * math.sqrt(P.conicity / (P.r0 * P.a0))
    poles = np.linalg.eigvals(state_matrix(M, C, K))
    s = poles[np.argmin(np.abs(poles - 1j * wk))]
    assert s.imag == pytest.approx(wk, rel=1e-6)
    assert abs(s.real) < 1e-2


def test_creep_terms_in_vehicle_match_free_wheelset() -> None:
    V = 30.0
    m = build_vehicle(V, VehicleParameters(), include_primary_lateral=False)
    Mw, Cw, _ = free_wheelset(V, P)
    for i in range(1, 5):
        r = [IDX[f"wheelset{i}_y"], IDX[f"wheelset{i}_yaw"]]
        np.testing.assert_array_equal(m.M0[np.ix_(r, r)], Mw)
        np.testing.assert_array_equal(m.C0[np.ix_(r, r)], Cw)
    # creep damping scales as 1/V
    m2 = build_vehicle(2 * V, include_primary_lateral=False)
    r = IDX["wheelset1_y"]
    assert m2.C0[r, r] == pytest.approx(m.C0[r, r] / 2, rel=1e-14)


# --------------------------------------------------------------------------------------------
# structure of the matrices
# --------------------------------------------------------------------------------------------


def test_location_matrix_columns() -> None:
    """Each column written out from the documented kinematics, independently of the code."""
    m = build_vehicle(30.0, include_primary_lateral=False)
    h = 0.46 - 0.6  # primary spring height above the bogie CoG
    for i in range(4):
        bogie = "bogie1" if i < 2 else "bogie2"
        x_i = 1.28 if i % 2 == 0 else -1.28
        expected = np.zeros(N)
        expected[IDX[f"wheelset{i + 1}_y"]] = 1.0
        expected[IDX[f"{bogie}_y"]] = -1.0
        expected[IDX[f"{bogie}_yaw"]] = -x_i
        expected[IDX[f"{bogie}_roll"]] = h
        np.testing.assert_allclose(m.V_primary[:, i], expected, rtol=0, atol=1e-15)


def test_primary_lateral_identity() -> None:
    for V in (10.0, 30.0, 70.0):
        base = build_vehicle(V, include_primary_lateral=False)
        conv = build_vehicle(V, include_primary_lateral=True)
        np.testing.assert_array_equal(base.M0, conv.M0)
        np.testing.assert_array_equal(base.C0, conv.C0)
        np.testing.assert_array_equal(base.B, conv.B)
        np.testing.assert_array_equal(base.V_primary, conv.V_primary)
        k = 2 * 3.884e6
        expected = base.K0 + k * base.V_primary @ base.V_primary.T
        scale = np.abs(conv.K0).max()
        np.testing.assert_allclose(conv.K0, expected, rtol=0, atol=1e-14 * scale)
        # and the difference is exactly the Location Matrix of the device (differencing)
        Lm = (conv.K0 - base.K0) / k
        np.testing.assert_allclose(Lm, base.V_primary @ base.V_primary.T, atol=1e-12)


def _rigid_translation() -> np.ndarray:
    q = np.zeros(N)
    for name in DOF_NAMES:
        if name.endswith("_y"):
            q[IDX[name]] = 1.0
    return q


def _rigid_yaw() -> np.ndarray:
    q = np.zeros(N)
    x = {"carbody": 0.0, "bogie1": 9.5, "bogie2": -9.5}
    x.update({f"wheelset{i + 1}": xi for i, xi in enumerate(vehicle.wheelset_positions())})
    for body, xb in x.items():
        q[IDX[f"{body}_y"]] = xb
        q[IDX[f"{body}_yaw"]] = 1.0
    return q


def test_suspension_is_free_for_rigid_body_motion() -> None:
    """With the creep forces switched off, a rigid lateral shift or yaw of the whole vehicle
    strains no suspension element: checks every lever arm against the others."""
    no_creep = dataclasses.replace(P, f11=0.0, f22=0.0)
    m = build_vehicle(30.0, no_creep, include_primary_lateral=True)
    for q in (_rigid_translation(), _rigid_yaw()):
        np.testing.assert_allclose(m.K0 @ q, 0.0, atol=1e-6)
        np.testing.assert_allclose(m.C0 @ q, 0.0, atol=1e-9)
        np.testing.assert_allclose(m.V_primary.T @ q, 0.0, atol=1e-12)
    # and without creep the suspension matrices are symmetric positive semi-definite
    np.testing.assert_array_equal(m.K0, m.K0.T)
    np.testing.assert_array_equal(m.C0, m.C0.T)
    assert np.linalg.eigvalsh(m.K0).min() > -1e-6 * np.abs(m.K0).max()


def test_creep_makes_k0_non_symmetric_only_at_wheelsets() -> None:
    m = build_vehicle(30.0, include_primary_lateral=True)
    asym = m.K0 - m.K0.T
    expected = np.zeros((N, N))
    kt = 2 * P.f11 * P.a0 * P.conicity / P.r0
    for i in range(1, 5):
        y, psi = IDX[f"wheelset{i}_y"], IDX[f"wheelset{i}_yaw"]
        expected[y, psi] = -2 * P.f22 - kt
        expected[psi, y] = kt + 2 * P.f22
    np.testing.assert_allclose(asym, expected, rtol=1e-12, atol=1e-6)
    np.testing.assert_array_equal(m.C0, m.C0.T)  # creep damping is diagonal
    np.testing.assert_array_equal(m.M0, np.diag(np.diag(m.M0)))


def test_base_vehicle_rigid_body_mode() -> None:
    """Without primary lateral springs the carbody and bogies float laterally: K0 singular."""
    m = build_vehicle(30.0, include_primary_lateral=False)
    q = np.zeros(N)
    for name in ("carbody_y", "bogie1_y", "bogie2_y"):
        q[IDX[name]] = 1.0
    np.testing.assert_allclose(m.K0 @ q, 0.0, atol=1e-6)
    np.testing.assert_allclose(m.C0 @ q, 0.0, atol=1e-9)
    conv = build_vehicle(30.0, include_primary_lateral=True)
    assert np.linalg.cond(conv.K0) < 1e6


# --------------------------------------------------------------------------------------------
# modes and stability
# --------------------------------------------------------------------------------------------


def test_carbody_modes_near_1_hz() -> None:
    m = build_vehicle(30.0, include_primary_lateral=True)
    for dof in ("carbody_y", "carbody_yaw"):
        s = _dominant_mode(m, dof)
        f_undamped = abs(s) / (2 * math.pi)
        f_damped = s.imag / (2 * math.pi)
        assert 0.5 < f_undamped < 1.5, (dof, f_undamped)
        assert 0.5 < f_damped < 1.5, (dof, f_damped)


@pytest.mark.parametrize("V", [20.0, 30.0, 40.0])
def test_conventional_vehicle_is_stable(V: float) -> None:
    m = build_vehicle(V, include_primary_lateral=True)
    poles = np.linalg.eigvals(state_matrix(m.M0, m.C0, m.K0))
    assert poles.real.max() < 0
    assert least_damped_real_part(V, include_primary_lateral=True) < 0


def test_base_vehicle_is_unstable() -> None:
    # the wheelsets are restrained in yaw only: the kinematic mode is unstable at all speeds
    for V in (10.0, 30.0):
        assert least_damped_real_part(V, include_primary_lateral=False) > 0
    assert critical_speed(include_primary_lateral=False) == 10.0


def test_critical_speed_of_conventional_vehicle() -> None:
    vc = critical_speed(include_primary_lateral=True, v_min=40.0, v_max=200.0, step=5.0)
    assert vc is not None and 40.0 < vc < 200.0
    assert least_damped_real_part(vc - 0.01, include_primary_lateral=True) < 0
    assert least_damped_real_part(vc + 0.01, include_primary_lateral=True) > 0
    # stable over the whole scan if the range ends below it
    assert critical_speed(include_primary_lateral=True, v_min=20.0, v_max=40.0) is None


# --------------------------------------------------------------------------------------------
# exports
# --------------------------------------------------------------------------------------------


def test_export_filename() -> None:
    assert export_filename(30) == "vehicle_V30.mat"
    assert export_filename(30.0, conventional=True) == "vehicle_V30_conventional.mat"
    assert export_filename(27.5) == "vehicle_V27p5.mat"


def _names(value: np.ndarray) -> list[str]:
    return [str(np.asarray(x).item()) for x in np.asarray(value).ravel()]


def test_write_exports_round_trip(tmp_path) -> None:
    paths = write_exports(tmp_path / "out", [30, 45.5])
    assert [p.name for p in paths] == [
        "vehicle_V30.mat",
        "vehicle_V30_conventional.mat",
        "vehicle_V45p5.mat",
        "vehicle_V45p5_conventional.mat",
    ]
    keys = {"M0", "C0", "K0", "B", "dof_names", "input_names", "V", "speed_m_s", "README"}
    for path, (speed, conv) in zip(
        paths, [(30.0, False), (30.0, True), (45.5, False), (45.5, True)], strict=True
    ):
        data = scipy.io.loadmat(path)
        assert keys <= set(data)
        model = build_vehicle(speed, include_primary_lateral=conv)
        for key, ref in (
            ("M0", model.M0),
            ("C0", model.C0),
            ("K0", model.K0),
            ("B", model.B),
            ("V", model.V_primary),
        ):
            np.testing.assert_array_equal(data[key], ref)
        assert data["speed_m_s"].item() == speed
        assert data["primary_lateral_included"].item() == float(conv)
        assert data["k_primary_lateral"].item() == 2 * 3.884e6
        np.testing.assert_array_equal(data["delays_s"].ravel(), wheelset_delays(speed))
        assert _names(data["dof_names"]) == list(DOF_NAMES)
        assert _names(data["input_names"]) == list(INPUT_NAMES)
        readme = str(data["README"].item()) if data["README"].size == 1 else ""
        assert "Units" in readme and ("INCLUDES" in readme) == conv
    # the two files of one speed satisfy the differencing identity
    a, b = scipy.io.loadmat(paths[0]), scipy.io.loadmat(paths[1])
    Lm = (b["K0"] - a["K0"]) / a["k_primary_lateral"].item()
    np.testing.assert_allclose(Lm, a["V"] @ a["V"].T, atol=1e-12)


def test_exports_read_by_lmopt_models(tmp_path) -> None:
    from lmopt.io.matrices import read_matrix, read_names

    path = write_exports(tmp_path, [30])[0]
    np.testing.assert_array_equal(
        read_matrix(path, "K0", key="model.K"),
        build_vehicle(30.0, include_primary_lateral=False).K0,
    )
    assert read_names(path, "dof_names", key="model.dof_names") == list(DOF_NAMES)
    assert read_names(path, "input_names", key="model.input_names") == list(INPUT_NAMES)


# --------------------------------------------------------------------------------------------
# creepages, wear number and steady curving (track-friendliness exports)
# --------------------------------------------------------------------------------------------


def _without_creep(V: float, conv: bool) -> vehicle.VehicleModel:
    no_creep = dataclasses.replace(P, f11=0.0, f22=0.0)
    return build_vehicle(V, no_creep, include_primary_lateral=conv)


def _ws_rows(i: int) -> tuple[int, int]:
    return IDX[f"wheelset{i + 1}_y"], IDX[f"wheelset{i + 1}_yaw"]


def test_creepage_matrix_entries() -> None:
    """Entries written out from the documented creepages, independently of the code."""
    assert vehicle.CREEP_NAMES[:3] == ("gamma_x1", "gamma_y1", "gamma_x2")
    assert vehicle.CREEP_NAMES[-1] == "gamma_y4" and len(vehicle.CREEP_NAMES) == 8
    V = 30.0
    Gx, Gv, Gu = curving.creepage_matrices(V)
    assert Gx.shape == Gv.shape == (8, N) and Gu.shape == (8, 4)
    ex, ev, eu = np.zeros((8, N)), np.zeros((8, N)), np.zeros((8, 4))
    for i in range(4):
        y, psi = _ws_rows(i)
        # gamma_x (left wheel) = -(a0 psi'/V + conicity (y - y_t) / r0)
        ex[2 * i, y], ev[2 * i, psi], eu[2 * i, i] = -0.15 / 0.46, -0.75 / V, 0.15 / 0.46
        # gamma_y = y'/V - psi
        ev[2 * i + 1, y], ex[2 * i + 1, psi] = 1 / V, -1.0
    np.testing.assert_allclose(Gx, ex, rtol=1e-15, atol=0)
    np.testing.assert_allclose(Gv, ev, rtol=1e-15, atol=0)
    np.testing.assert_allclose(Gu, eu, rtol=1e-15, atol=0)
    np.testing.assert_array_equal(curving.tgamma_weights(), [2e7] * 8)
    # only the velocity terms depend on the speed, as 1/V
    Gx2, Gv2, Gu2 = curving.creepage_matrices(2 * V)
    np.testing.assert_array_equal(Gx2, Gx)
    np.testing.assert_array_equal(Gu2, Gu)
    np.testing.assert_allclose(Gv2, Gv / 2, rtol=1e-15)


@pytest.mark.parametrize("V", [10.0, 30.0, 70.0])
def test_creep_forces_from_creepages_reproduce_c0_k0_b(V: float) -> None:
    """Per wheel F = -f gamma, assembled by virtual work, equals the creep terms of the model.

    Wheelset i, left wheel at y = +a0 with creepages (gamma_x, gamma_y), right wheel at
    y = -a0 with (-gamma_x, gamma_y). Forces on the wheels Fx = -f11 gamma_x, Fy = -f22 gamma_y.
    A force (Fx, Fy) at lateral offset y_c from the wheelset centre has the yaw moment
    -y_c Fx, so Q_y = FyL + FyR and Q_psi = -a0 FxL + a0 FxR. The equation of motion
    M q'' + C0 q' + K0 q = B u holds the creep forces on the left: their part of
    -C0 q' - K0 q + B u must equal Q for any q, q', u. Random q, q', u check every entry; the
    matrix identity below is the same statement and fails for a wrong sign of any creepage
    term relative to its velocity (Jacobian) term, for a missing factor 2, or for Gx^T in
    place of V Gv^T. (The overall sign of gamma is fixed by the kinematics test below.)
    """
    Gx, Gv, Gu = curving.creepage_matrices(V)
    rng = np.random.default_rng(7)
    for conv in (False, True):
        m, m0 = build_vehicle(V, include_primary_lateral=conv), _without_creep(V, conv)
        Cc, Kc = m.C0 - m0.C0, m.K0 - m0.K0
        np.testing.assert_array_equal(m0.B, 0.0)
        for _ in range(5):
            q, qd, u = rng.normal(size=N), rng.normal(size=N), rng.normal(size=4)
            g = Gx @ q + Gv @ qd + Gu @ u
            Q = np.zeros(N)
            for i in range(4):
                y, psi = _ws_rows(i)
                gx, gy = g[2 * i], g[2 * i + 1]
                FxL, FxR = -P.f11 * gx, -P.f11 * (-gx)
                FyL = FyR = -P.f22 * gy
                Q[y] = FyL + FyR
                Q[psi] = -P.a0 * FxL + P.a0 * FxR
            lhs = -Cc @ qd - Kc @ q + m.B @ u
            np.testing.assert_allclose(lhs, Q, rtol=1e-12, atol=1e-9 * np.abs(Q).max())
        D = np.diag(curving.tgamma_weights())
        scale = np.abs(Kc).max()
        np.testing.assert_allclose(Cc, V * Gv.T @ D @ Gv, rtol=1e-13, atol=1e-13 * scale)
        np.testing.assert_allclose(Kc, V * Gv.T @ D @ Gx, rtol=1e-13, atol=1e-13 * scale)
        np.testing.assert_allclose(m.B, -V * Gv.T @ D @ Gu, rtol=1e-13, atol=1e-13 * scale)
    # the check discriminates: Gx^T in place of V Gv^T, or D/2, do not reproduce K0
    assert not np.allclose(Kc, Gx.T @ D @ Gx, atol=1e-3 * scale)
    assert not np.allclose(Kc, V * Gv.T @ (D / 2) @ Gx, atol=1e-3 * scale)


def _contact_creepages(V, inv_R, x_i, y, psi, yd, psid, y_t, psi_t):
    """Creepages of both wheels from rigid-body kinematics, exact geometry (no linearisation).

    The wheelset is at (x_i, y) in the curve frame (origin at the carbody centre, yawing at
    V/R about the centre of curvature (0, R)), yaw psi, velocities (yd, psid) relative to the
    frame; the rails there are displaced by the alignment y_t and yawed by psi_t. Each wheel
    contact point is at +/- a0 along the axle and its rolling radius below; the spin about the
    axle is set by no net longitudinal force (no traction). Creepage = slip velocity of the
    wheel material point (the rails are at rest) along the local rail tangent / normal, / V.
    """
    a0, r0, lam = P.a0, P.r0, P.conicity
    om = V * inv_R
    ez = np.array([0.0, 0.0, 1.0])
    ea = np.array([-math.sin(psi), math.cos(psi), 0.0])  # axle direction (to the left)
    vc = np.array([V - om * y, om * x_i + yd, 0.0])  # wheelset centre, absolute, frame axes
    if inv_R == 0.0:
        d, theta = y, 0.0
    else:
        R = 1.0 / inv_R
        d = R - math.copysign(math.hypot(x_i, R - y), R)  # lateral offset from the centreline
        theta = math.atan(x_i / (R - y))  # local track tangent
    d_rel = d - y_t
    heading = theta + psi_t
    t = np.array([math.cos(heading), math.sin(heading), 0.0])
    nrm = np.array([-math.sin(heading), math.cos(heading), 0.0])
    radii = {"L": r0 + lam * d_rel, "R": r0 - lam * d_rel}
    arms = {s: side * a0 * ea - radii[s] * ez for s, side in (("L", 1.0), ("R", -1.0))}
    v0 = {s: vc + np.cross((om + psid) * ez, arms[s]) for s in arms}
    spin_dir = {s: np.cross(ea, arms[s]) for s in arms}  # velocity per unit spin rate
    spin = -(v0["L"] @ t + v0["R"] @ t) / (spin_dir["L"] @ t + spin_dir["R"] @ t)
    v = {s: v0[s] + spin * spin_dir[s] for s in arms}
    return {s: (v[s] @ t / V, v[s] @ nrm / V) for s in v}


@pytest.mark.parametrize("R", [math.inf, 2.0e5, -1.5e5])
def test_creepages_match_contact_kinematics(R: float) -> None:
    """gamma = Gx q + Gv q' + Gu u + curve_Gr [1/R, 0] against the exact kinematics.

    Fixes the sign of the creepages (wheel slip relative to the rail, left wheel = y > 0), the
    right wheel's opposite gamma_x, the -a0/R term, the track offset x_i^2/(2R) and the
    track tangent x_i/R under each wheelset. Small amplitudes: the exact values differ from
    the linear ones by second-order terms only.
    """
    V = 30.0
    inv_R = 0.0 if math.isinf(R) else 1.0 / R
    Gx, Gv, Gu = curving.creepage_matrices(V)
    Gr = curving.curve_matrices()["curve_Gr"]
    xs = vehicle.wheelset_positions()
    rng = np.random.default_rng(3)
    eps = 1e-6
    q, qd = np.zeros(N), np.zeros(N)
    u = eps * rng.normal(size=4)
    psi_t = eps * rng.normal(size=4)  # the rail's own yaw: no first-order effect
    for i in range(4):
        y, psi = _ws_rows(i)
        q[y] = xs[i] ** 2 * inv_R / 2 + eps * rng.normal()
        q[psi] = xs[i] * inv_R + eps * rng.normal()
        qd[y], qd[psi] = eps * V * rng.normal(), eps * V * rng.normal()
    lin = Gx @ q + Gv @ qd + Gu @ u + Gr @ np.array([inv_R, 0.0])
    for i in range(4):
        y, psi = _ws_rows(i)
        c = _contact_creepages(V, inv_R, xs[i], q[y], q[psi], qd[y], qd[psi], u[i], psi_t[i])
        gx, gy = lin[2 * i], lin[2 * i + 1]
        assert abs(gx) > 1e-7 and abs(gy) > 1e-7  # non-trivial values
        np.testing.assert_allclose(c["L"], [gx, gy], rtol=0, atol=1e-4 * eps)
        np.testing.assert_allclose(c["R"], [-gx, gy], rtol=0, atol=1e-4 * eps)


def test_tgamma_weights_are_the_creep_work_per_metre() -> None:
    """T_gamma = sum over both wheels of F . gamma (F = f gamma) = dissipated power / V."""
    V = 30.0
    w = curving.tgamma_weights()
    rng = np.random.default_rng(11)
    g = rng.normal(size=8) * 1e-3
    for i in range(4):
        gx, gy = g[2 * i], g[2 * i + 1]
        wheels = [(gx, gy), (-gx, gy)]
        T = sum(P.f11 * cx * cx + P.f22 * cy * cy for cx, cy in wheels)
        # power of the creep forces on the wheels' slip velocities V gamma, per metre
        power = sum((-P.f11 * cx) * (V * cx) + (-P.f22 * cy) * (V * cy) for cx, cy in wheels)
        assert w[2 * i] * gx**2 + w[2 * i + 1] * gy**2 == pytest.approx(T, rel=1e-14)
        assert -power / V == pytest.approx(T, rel=1e-14)


def test_curve_matrix_entries() -> None:
    c = curving.curve_matrices()
    F, Gr, aG, ar = c["curve_F"], c["curve_Gr"], c["aoa_G"], c["aoa_r"]
    assert F.shape == (N, 2) and Gr.shape == (8, 2) and aG.shape == (4, N) and ar.shape == (4, 2)
    xs = np.array([9.5 + 1.28, 9.5 - 1.28, -9.5 + 1.28, -9.5 - 1.28])
    np.testing.assert_allclose(Gr[0::2, 0], -0.75 + 0.15 * xs**2 / (2 * 0.46), rtol=1e-14)
    np.testing.assert_allclose(Gr[1::2, 0], xs, rtol=1e-15)
    np.testing.assert_array_equal(Gr[:, 1], 0.0)
    np.testing.assert_allclose(ar[:, 0], -xs, rtol=1e-15)
    np.testing.assert_array_equal(ar[:, 1], 0.0)
    expected_F = np.zeros((N, 2))
    for i in range(4):
        y, psi = _ws_rows(i)
        assert aG[i, psi] == 1.0 and np.count_nonzero(aG[i]) == 1
        # creep forces of the curvature terms: Fy = -2 f22 x_i, Mz = 2 a0 f11 gamma_x-term
        expected_F[y, 0] = -2 * P.f22 * xs[i]
        expected_F[psi, 0] = 2 * P.a0 * P.f11 * (-0.75 + 0.15 * xs[i] ** 2 / (2 * 0.46))
        expected_F[y, 1] = -P.m_w
    for body, m in (("carbody", P.m_c), ("bogie1", P.m_b), ("bogie2", P.m_b)):
        expected_F[IDX[f"{body}_y"], 1] = -m
    np.testing.assert_allclose(F, expected_F, rtol=1e-14, atol=1e-6)


def _closed_form_single_wheelset(k_lat, k_yaw, inv_R, a):
    """Hand solution of one wheelset on springs to a radially steered frame (x_i = 0).

    Steady state, DOFs relative to the frame = relative to the local track:
    gamma_y = -psi, gamma_x (left) = -a0/R - lambda y / r0. Lateral: the spring -k_lat y,
    the creep force Fy = -2 f22 gamma_y = 2 f22 psi and the pseudo-force -m a balance;
    yaw: -k_yaw psi + Mz = 0 with Mz = 2 a0 f11 gamma_x. So

        [ k_lat        -2 f22 ] [y  ]   [ -m a        ]
        [ kt            k_yaw ] [psi] = [ -c / R      ],  kt = 2 f11 a0 lambda / r0,
                                                          c = 2 f11 a0^2,
    y = -(m a k_yaw + 2 f22 c / R) / det, psi = (kt m a - k_lat c / R) / det,
    det = k_lat k_yaw + 2 f22 kt. For a = 0: y = -(c/R) / (kt + k_lat k_yaw / (2 f22)),
    psi = k_lat y / (2 f22).
    """
    kt = 2 * P.f11 * P.a0 * P.conicity / P.r0
    c = 2 * P.f11 * P.a0**2
    det = k_lat * k_yaw + 2 * P.f22 * kt
    y = -(P.m_w * a * k_yaw + 2 * P.f22 * c * inv_R) / det
    psi = (kt * P.m_w * a - k_lat * c * inv_R) / det
    return y, psi


@pytest.mark.parametrize(
    ("k_lat", "k_yaw", "R", "a"),
    [
        (2 * 3.884e6, 2 * 31.391e6, 1000.0, 0.0),
        (1.0e6, 5.0e6, -400.0, 0.0),
        (2 * 3.884e6, 2 * 31.391e6, 600.0, 0.7),
    ],
)
def test_single_wheelset_steady_curving_by_hand(k_lat, k_yaw, R, a) -> None:
    inv_R = 1.0 / R
    y, psi = _closed_form_single_wheelset(k_lat, k_yaw, inv_R, a)
    if a == 0.0:
        assert y == pytest.approx(
            -(2 * P.f11 * P.a0**2 * inv_R)
            / (2 * P.f11 * P.a0 * P.conicity / P.r0 + k_lat * k_yaw / (2 * P.f22)),
            rel=1e-14,
        )
        assert psi == pytest.approx(k_lat * y / (2 * P.f22), rel=1e-14)
    K = np.diag([k_lat, k_yaw])
    out = curving._curving_equilibrium(K, [(0, 1, 0.0)], {0: P.m_w}, inv_R, a, P)
    np.testing.assert_allclose(out["x"], [y, psi], rtol=1e-12)
    assert out["aoa"][0] == pytest.approx(psi, rel=1e-12)
    gx = -P.a0 * inv_R - P.conicity * y / P.r0
    assert out["gamma_x"][0] == pytest.approx(gx, rel=1e-10)
    assert out["gamma_y"][0] == pytest.approx(-psi, rel=1e-12)
    # the forces balance the springs and the pseudo-force
    assert out["Fy"][0] - P.m_w * a == pytest.approx(k_lat * y, rel=1e-10)
    assert out["Mz"][0] == pytest.approx(k_yaw * psi, rel=1e-10)
    # the same reduced system through the EXPORTED matrices (a vehicle with x_i = 0)
    p0 = dataclasses.replace(P, b=0.0, l_c=0.0)
    V = 30.0
    Gx, Gv, _ = curving.creepage_matrices(V, p0)
    c = curving.curve_matrices(p0)
    r, cols = [0, 1], list(_ws_rows(0))
    D = np.diag(curving.tgamma_weights(p0)[r])
    Kr = K + V * Gv[np.ix_(r, cols)].T @ D @ Gx[np.ix_(r, cols)]
    Fr = c["curve_F"][cols] @ np.array([inv_R, a])
    xr = np.linalg.solve(Kr, Fr)
    np.testing.assert_allclose(xr, [y, psi], rtol=1e-12)
    g = Gx[np.ix_(r, cols)] @ xr + c["curve_Gr"][r] @ [inv_R, a]
    np.testing.assert_allclose(g, [gx, -psi], rtol=1e-10)
    aoa = c["aoa_G"][0, cols] @ xr + c["aoa_r"][0] @ [inv_R, a]
    assert aoa == pytest.approx(psi, rel=1e-12)


def test_single_wheelset_limits() -> None:
    """Soft yaw: the wheelset finds the pure-rolling line; stiff yaw to a radial frame: no aoa."""
    R = 800.0
    y_pure = -P.r0 * P.a0 / (P.conicity * R)  # outward (towards -y on a left-hand curve)
    y, _ = _closed_form_single_wheelset(2 * 3.884e6, 1e-3, 1 / R, 0.0)
    out = curving._curving_equilibrium(
        np.diag([2 * 3.884e6, 1e-3]), [(0, 1, 0.0)], {}, 1 / R, 0.0, P
    )
    assert out["x"][0] == pytest.approx(y_pure, rel=1e-6) and y == pytest.approx(y_pure, rel=1e-6)
    assert abs(out["gamma_x"][0]) < 1e-9
    stiff = curving._curving_equilibrium(
        np.diag([2 * 3.884e6, 1e12]), [(0, 1, 0.0)], {}, 1 / R, 0.0, P
    )
    # psi -> -(2 f11 a0^2 / R) / k_yaw: vanishes as the yaw spring stiffens
    assert abs(stiff["aoa"][0]) < 1e-4 * (1.28 / R)
    assert stiff["aoa"][0] == pytest.approx(-2 * P.f11 * P.a0**2 / R / 1e12, rel=1e-3)


@pytest.mark.parametrize(("R", "a"), [(800.0, 0.0), (-600.0, -0.5), (1500.0, 0.65)])
def test_steady_curving_satisfies_the_exported_equilibrium(tmp_path, R, a) -> None:
    V = 30.0
    sc = curving.steady_curving(V, R, a)
    rvec = np.array([1 / R, a])
    for path in write_exports(tmp_path, [V]):
        d = scipy.io.loadmat(path)
        K_total = (
            d["K0"]
            + (1 - d["primary_lateral_included"].item())
            * d["k_primary_lateral"].item()
            * d["V"]
            @ d["V"].T
        )
        F = d["curve_F"] @ rvec
        np.testing.assert_allclose(K_total @ sc["x"], F, rtol=0, atol=1e-9 * np.abs(F).max())
        x = np.linalg.solve(K_total, F)
        np.testing.assert_allclose(x, sc["x"], rtol=1e-8, atol=1e-12)
        g = d["creep_Gx"] @ x + d["curve_Gr"] @ rvec
        np.testing.assert_allclose(g, sc["gamma"], rtol=1e-7, atol=1e-12)
        aoa = d["aoa_G"] @ x + d["aoa_r"] @ rvec
        np.testing.assert_allclose(aoa, sc["aoa"], rtol=1e-7, atol=1e-12)
        w = d["tgamma_weights"].ravel()
        T = (w * g**2).reshape(4, 2).sum(axis=1)
        np.testing.assert_allclose(T, sc["T_gamma"], rtol=1e-6)
    # at equilibrium the lateral creepage is minus the angle of attack
    np.testing.assert_allclose(sc["gamma_y"], -sc["aoa"], rtol=1e-12)
    # plausible magnitudes for a conventional bogie: aoa of order b/R, leading nose outward
    assert np.abs(sc["aoa"]).max() < 3 * 1.28 / abs(R)


@pytest.mark.parametrize(("R", "a"), [(800.0, 0.0), (-600.0, 0.9)])
def test_steady_curving_whole_vehicle_balance(R, a) -> None:
    """Suspension forces are internal: creep forces balance the pseudo-forces as a whole."""
    sc = curving.steady_curving(30.0, R, a)
    xs = vehicle.wheelset_positions()
    m_total = P.m_c + 2 * P.m_b + 4 * P.m_w
    assert sc["Fy"].sum() == pytest.approx(m_total * a, abs=1e-9 * np.abs(sc["Fy"]).sum())
    # yaw moments about the carbody centre: the pseudo-forces' cancel by symmetry
    moment = sc["Mz"] + xs * sc["Fy"]
    assert abs(moment.sum()) < 1e-9 * np.abs(moment).sum()
    # and the solution is that of the dict's own system
    np.testing.assert_allclose(
        sc["K"] @ sc["x"], sc["force"], atol=1e-9 * np.abs(sc["force"]).max()
    )


@pytest.mark.parametrize(("R", "a"), [(800.0, 0.0), (-600.0, 0.5)])
def test_yaw_free_wheelsets_run_on_the_pure_rolling_line(R, a) -> None:
    """Without primary yaw stiffness (k_px = 0) nothing but creep acts on a wheelset's yaw, so
    its longitudinal creepage vanishes exactly: it sits -r0 a0 / (conicity R) off the local
    centreline, whatever the lateral load."""
    soft = dataclasses.replace(P, k_px=0.0)
    sc = curving.steady_curving(30.0, R, a, soft)
    np.testing.assert_allclose(sc["gamma_x"], 0.0, atol=1e-12)
    y_pure = -P.r0 * P.a0 / (P.conicity * R)
    np.testing.assert_allclose(sc["y_rel_track"], y_pure, rtol=1e-9)
    if a == 0.0:  # and they steer almost radially
        assert np.abs(sc["aoa"]).max() < 0.01 * 1.28 / R


def test_stiffer_primary_yaw_increases_angle_of_attack() -> None:
    """Verified in this model at zero cant deficiency: |aoa| and T_gamma of every wheelset rise
    monotonically with the primary longitudinal (yaw) stiffness, from ~0 (radial) towards the
    rigid-bogie limit -/+ b/R (leading nose outward, trailing nose inward)."""
    R = 1000.0
    aoa, T = [], []
    for s in (0.1, 0.3, 1.0, 3.0, 10.0, 100.0, 1e4):
        sc = curving.steady_curving(30.0, R, 0.0, dataclasses.replace(P, k_px=P.k_px * s))
        aoa.append(sc["aoa"])
        T.append(sc["T_gamma"])
    aoa, T = np.array(aoa), np.array(T)
    assert np.all(np.diff(np.abs(aoa), axis=0) > 0)
    assert np.all(np.diff(T, axis=0) > 0)
    np.testing.assert_allclose(aoa[-1], 1.28 / R * np.array([-1, 1, -1, 1]), rtol=0.01)
    assert np.all(aoa[2, [0, 2]] < 0) and np.all(aoa[2, [1, 3]] > 0)


def test_steady_curving_checks_and_straight_track() -> None:
    sc = curving.steady_curving(30.0, math.inf, 0.0)
    np.testing.assert_array_equal(sc["x"], 0.0)
    with pytest.raises(ValueError):
        curving.steady_curving(30.0, 0.0, 0.0)
    with pytest.raises(ValueError):
        curving.steady_curving(30.0, 800.0, 0.0, k_primary=0.0)  # no lateral restraint
    # the steady state does not depend on the speed (only a does, supplied by the caller)
    a, b = curving.steady_curving(20.0, 700.0, 0.3), curving.steady_curving(40.0, 700.0, 0.3)
    np.testing.assert_allclose(a["x"], b["x"], rtol=1e-12)


def test_exports_hold_the_track_friendliness_variables(tmp_path) -> None:
    paths = write_exports(tmp_path, [30, 45.5])
    data = [scipy.io.loadmat(p) for p in paths]
    shapes = {
        "creep_Gx": (8, N),
        "creep_Gv": (8, N),
        "creep_Gu": (8, 4),
        "tgamma_weights": (1, 8),
        "curve_F": (N, 2),
        "curve_Gr": (8, 2),
        "aoa_G": (4, N),
        "aoa_r": (4, 2),
    }
    c = curving.curve_matrices()
    for d, speed in zip(data, [30.0, 30.0, 45.5, 45.5], strict=True):
        for key, shape in shapes.items():
            assert d[key].shape == shape, key
        Gx, Gv, Gu = curving.creepage_matrices(speed)
        np.testing.assert_array_equal(d["creep_Gx"], Gx)
        np.testing.assert_array_equal(d["creep_Gv"], Gv)
        np.testing.assert_array_equal(d["creep_Gu"], Gu)
        np.testing.assert_array_equal(d["tgamma_weights"].ravel(), curving.tgamma_weights())
        for key in ("curve_F", "curve_Gr", "aoa_G", "aoa_r"):
            np.testing.assert_array_equal(d[key], c[key])
        assert _names(d["creep_names"]) == list(vehicle.CREEP_NAMES)
        readme = str(d["README"].item())
        for word in (
            "creep_Gx",
            "creep_Gv",
            "tgamma_weights",
            "curve_F",
            "curve_Gr",
            "aoa_G",
            "LEFT",
            "1/R",
        ):
            assert word in readme, word
        # the creepage matrices reproduce this file's creep terms: B = -V Gv' D Gu
        D = np.diag(d["tgamma_weights"].ravel())
        np.testing.assert_allclose(
            d["B"], -speed * d["creep_Gv"].T @ D @ d["creep_Gu"], rtol=1e-13, atol=1e-6
        )
    # base and conventional files carry the same curving forces (device-independent frame)
    np.testing.assert_array_equal(data[0]["curve_F"], data[1]["curve_F"])
    np.testing.assert_allclose(data[2]["creep_Gv"], data[0]["creep_Gv"] * 30 / 45.5, rtol=1e-14)
