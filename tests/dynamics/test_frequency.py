"""The fast rank-r evaluation engine (lmopt.dynamics.frequency) against the direct Laplace solve.

Every comparison is with :func:`lmopt.dynamics.laplace.transfer` (one n x n solve of the full
``D(s)`` per frequency), relative to the largest magnitude of each output/input transfer
function over the grid, and must be <= 1e-9.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from twomass import C0, K0, M0, NETWORKS, V1, B, Y_hand, Y_hand_poly

from lmopt.devices.admittance import Admittance
from lmopt.dynamics.frequency import (
    DiagonalForm,
    FrequencyPrecompute,
    delay_mix,
    delayed_input,
    reference_polynomial,
)
from lmopt.dynamics.laplace import transfer
from lmopt.dynamics.statespace import Output
from lmopt.io.network_files import network_catalogue
from lmopt.railway.vehicle import DOF_NAMES, build_vehicle, wheelset_delays

ROOT = Path(__file__).resolve().parents[2]
TOL = 1e-9
METHODS = ("auto", "modal", "schur", "direct")


def rel_err(H: np.ndarray, ref: np.ndarray) -> float:
    """Max error relative to the largest |ref| of each output/input over the grid."""
    scale = np.max(np.abs(ref), axis=0, keepdims=True)
    scale = np.where(scale > 0, scale, 1.0)
    return float(np.max(np.abs(H - ref) / scale))


def dof_outputs(n: int, r: int, rng: np.random.Generator) -> list[Output]:
    outs = [
        Output("x", "displacement", weights=rng.standard_normal(n)),
        Output("v", "velocity", weights=rng.standard_normal(n)),
        Output("a", "acceleration", weights=rng.standard_normal(n)),
    ]
    outs += [Output(f"d{i}", "device_deflection", device=i) for i in range(r)]
    outs += [Output(f"f{i}", "device_force", device=i) for i in range(r)]
    return outs


@pytest.fixture(scope="module")
def nets():
    return network_catalogue([ROOT / "networks"])


# --------------------------------------------------------------------------- two-mass
TM_S = 2j * np.pi * np.logspace(-2, 2, 300)
TM_OUTS = [
    Output("x1", "displacement", weights=np.array([1.0, 0.0])),
    Output("v2", "velocity", weights=np.array([0.0, 1.0])),
    Output("a1", "acceleration", weights=np.array([1.0, 0.0])),
    Output("rel", "displacement", weights=np.array([1.0, -1.0])),
    Output("f", "device_force", device=0),
    Output("d", "device_deflection", device=0),
]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("ref", [None, "L1", "L4", "L6"])
def test_two_mass_all_networks(method, ref):
    Y_ref = None if ref is None else Admittance.from_coefficients(*Y_hand_poly(ref))
    fp = FrequencyPrecompute(M0, C0, K0, V1, TM_OUTS, TM_S, B=B, Y_ref=Y_ref, method=method)
    if method != "auto":
        assert fp.method == method
    for name in NETWORKS:
        Y = Y_hand(name, TM_S)
        H = fp.transfer(Y)
        ref_H = transfer(M0, C0, K0, B, V1, Y, TM_S, TM_OUTS)
        assert rel_err(H, ref_H) <= TOL, (name, fp.method)


def test_two_mass_reference_split():
    """Only the polynomial part of Y_ref enters D_ref; the rest stays in delta."""
    adm = Admittance.from_coefficients(*Y_hand_poly("L6"))
    b_inf, d, k0 = reference_polynomial(adm)
    sp = adm.split()
    assert (b_inf, d, k0) == (sp.b_inf, sp.d, sp.k0)
    assert b_inf > 0 and k0 > 0  # L6: an inerter in parallel and a spring path
    fp = FrequencyPrecompute(M0, C0, K0, V1, TM_OUTS, TM_S, B=B, Y_ref=adm)
    np.testing.assert_allclose(fp.M_ref, M0 + b_inf * V1 @ V1.T)
    np.testing.assert_allclose(fp.C_ref, C0 + d * V1 @ V1.T)
    np.testing.assert_allclose(fp.K_ref, K0 + k0 * V1 @ V1.T)
    # a candidate equal to the polynomial part: delta = 0, the reference system itself
    H = fp.transfer(fp.Y_ref_poly)
    np.testing.assert_array_equal(H[:, :4], fp.G_EB)
    Y = adm(TM_S)
    np.testing.assert_allclose(fp.delta(Y), TM_S * (Y - (b_inf * TM_S + d + k0 / TM_S)))


def test_mean_square_matches_explicit_sum():
    rng = np.random.default_rng(3)
    fp = FrequencyPrecompute(M0, C0, K0, V1, TM_OUTS, TM_S, B=B)
    Y = Y_hand("L4", TM_S)
    S = rng.uniform(0.5, 2.0, (TM_S.size, 2))
    w = rng.uniform(0.0, 1.0, TM_S.size)
    ow = rng.uniform(0.0, 1.0, (TM_S.size, len(TM_OUTS)))
    H = transfer(M0, C0, K0, B, V1, Y, TM_S, TM_OUTS)
    expect = float(np.sum(np.abs(H) ** 2 * S[:, None, :] * ow[:, :, None], axis=(1, 2)) @ w)
    got = fp.mean_square(Y, S, w, ow)
    assert got == pytest.approx(expect, rel=1e-10)
    assert fp.rms(Y, S, w, ow) == pytest.approx(np.sqrt(expect), rel=1e-10)
    # constant spectra and no output weights
    expect1 = float(np.sum(np.abs(H) ** 2 * np.array([1.0, 3.0]), axis=(1, 2)) @ w)
    assert fp.mean_square(Y, np.array([1.0, 3.0]), w) == pytest.approx(expect1, rel=1e-10)


# --------------------------------------------------------------------------- vehicle
V_SPEED = 30.0
VEH_S = 2j * np.pi * np.logspace(-1, np.log10(30.0), 400)


def vehicle_outputs() -> list[Output]:
    idx = {d: i for i, d in enumerate(DOF_NAMES)}
    w = np.zeros(len(DOF_NAMES))
    w[idx["carbody_y"]], w[idx["carbody_yaw"]], w[idx["carbody_roll"]] = 1.0, 9.5, 0.8
    wy = np.zeros(len(DOF_NAMES))
    wy[idx["wheelset1_yaw"]] = 1.0
    return [
        Output("floor_front", "acceleration", weights=w),
        Output("ws1_yaw", "displacement", weights=wy),
        Output("floor_v", "velocity", weights=w),
        Output("d1", "device_deflection", device=0),
        Output("f3", "device_force", device=2),
    ]


VEH_VALUES = {
    "L1": {"k_y": 7.768e6, "c_s": 1e4},
    "L2": {"k_y": 7.768e6, "c_s": 3e4, "b_s": 200.0},
    "L3": {"k_y": 7.768e6, "c_s": 2e5, "b_s": 500.0},
    "L4": {"k_y": 7.768e6, "k_s": 2e6, "c_s": 5e4, "b_s": 100.0},
    "L5": {"k_y": 7.768e6, "c_s": 1e5, "k_s": 1e6, "b_s": 300.0},
    "L6": {"k_y": 7.768e6, "b_s2": 50.0, "c_s": 1e5, "k_s": 1e6, "b_s": 300.0},
}


@pytest.mark.parametrize("ref", [None, "L1", "L4"])
@pytest.mark.parametrize("inputs", ["B_of_s", "input_mix", "constant"])
def test_vehicle_base_with_delayed_track_inputs(nets, ref, inputs):
    veh = build_vehicle(V_SPEED, include_primary_lateral=False)
    outs = vehicle_outputs()
    tau = wheelset_delays(V_SPEED)
    if inputs == "B_of_s":  # one alignment reaching the four wheelsets with delays
        kw = {"B_of_s": delayed_input(veh.B, tau, VEH_S)}
        Bref = kw["B_of_s"]
    elif inputs == "input_mix":  # the same, as B @ exp(-s tau)
        kw = {"B": veh.B, "input_mix": delay_mix(tau, VEH_S)}
        Bref = delayed_input(veh.B, tau, VEH_S)
    else:  # four separate inputs
        kw = {"B": veh.B}
        Bref = veh.B
    Y_ref = None if ref is None else nets[ref].rational(VEH_VALUES[ref])
    fp = FrequencyPrecompute(veh.M0, veh.C0, veh.K0, veh.V_primary, outs, VEH_S, Y_ref=Y_ref, **kw)
    if ref is None:
        # undamped rigid-body translation: defective double pole at 0 -> Schur fallback
        assert fp.method == "schur"
        assert "condition" in fp.fallback_reason
    else:
        assert fp.method == "modal"
        assert fp.cond_modal < 1e6
    assert fp.check_error < (1e-10 if ref else 1e-8)  # Schur vs LU: the LU's own error
    for name, values in VEH_VALUES.items():
        Y = nets[name].admittance(VEH_S, values)
        H = fp.transfer(Y)
        ref_H = transfer(veh.M0, veh.C0, veh.K0, Bref, veh.V_primary, Y, VEH_S, outs)
        assert rel_err(H, ref_H) <= TOL, (name, fp.method)


def test_vehicle_modal_refuses_defective_base():
    veh = build_vehicle(V_SPEED, include_primary_lateral=False)
    with pytest.raises(np.linalg.LinAlgError, match="condition"):
        FrequencyPrecompute(
            veh.M0, veh.C0, veh.K0, veh.V_primary, vehicle_outputs(), VEH_S, B=veh.B,
            method="modal",
        )  # fmt: skip


def test_delayed_input_is_the_sum_of_delayed_columns():
    rng = np.random.default_rng(0)
    Bm = rng.standard_normal((5, 3))
    tau = np.array([0.0, 0.1, 0.25])
    s = 2j * np.pi * np.array([0.5, 3.0])
    b = delayed_input(Bm, tau, s)
    assert b.shape == (2, 5, 1)
    for k in range(2):
        np.testing.assert_allclose(b[k, :, 0], Bm @ np.exp(-s[k] * tau))


# --------------------------------------------------------------------------- random systems
def random_network_admittance(rng: np.random.Generator, nets, scale: float):
    """A random L1..L6 network with positive values around ``scale`` (log-uniform)."""
    name = f"L{rng.integers(1, 7)}"
    net = nets[name]
    values = {}
    for e in net.elements:
        base = {"spring": scale, "damper": 0.3 * scale**0.5, "inerter": 0.2}[e.kind]
        values[e.name] = base * 10 ** rng.uniform(-1.0, 1.0)
    return net, values


def generic_system(rng: np.random.Generator, n: int, rigid: bool):
    """Random non-symmetric M, C, K; with ``rigid``, K0 has a null vector (rigid-body mode)."""
    A = rng.standard_normal((n, n))
    M = A @ A.T / n + np.eye(n) + 0.1 * rng.standard_normal((n, n))
    Cb = rng.standard_normal((n, n))
    C = 0.3 * (Cb @ Cb.T / n + 0.5 * np.eye(n)) + 0.05 * rng.standard_normal((n, n))
    Kb = rng.standard_normal((n, n))
    K = Kb @ Kb.T / n + np.eye(n) + 0.2 * rng.standard_normal((n, n))
    if rigid:
        t = rng.standard_normal(n)
        t /= np.linalg.norm(t)
        K = K - np.outer(K @ t, t)  # K t = 0: a rigid-body motion along t
    return M, C, K


def structured_system(rng: np.random.Generator, n: int, rigid: bool):
    """``D0(s) = P^-1 diag(s^2 + 2 z w s + w^2) Q``: known poles, non-symmetric matrices.

    Mode 0 is lightly damped (zeta = 1e-8); with ``rigid`` mode 1 is an undamped rigid-body
    mode (w = 0, no damping: a defective double pole at 0).
    """
    P = np.eye(n) + 0.3 * rng.standard_normal((n, n))
    Q = np.eye(n) + 0.3 * rng.standard_normal((n, n))
    w = rng.uniform(0.5, 5.0, n)
    z = rng.uniform(0.02, 0.3, n)
    z[0] = 1e-8
    if rigid and n > 1:
        w[1], z[1] = 0.0, 0.0
    Pi = np.linalg.inv(P)
    M = Pi @ Q
    C = Pi @ np.diag(2 * z * w) @ Q
    K = Pi @ np.diag(w**2) @ Q
    lam0 = -z[0] * w[0] + 1j * w[0] * np.sqrt(1 - z[0] ** 2)
    return M, C, K, lam0


def grid_near_pole(lam: complex | None) -> np.ndarray:
    w = np.logspace(-1.3, 1.5, 70)
    if lam is not None:
        wd = lam.imag
        w = np.sort(np.concatenate([w, wd * np.array([1 - 1e-6, 1 + 1e-6, 1 + 3e-6])]))
    return 1j * w


def check_random(nets, seed: int, n: int, r: int, m: int, kind: str, rigid: bool, ref: bool):
    rng = np.random.default_rng(seed)
    if kind == "generic":
        M, C, K = generic_system(rng, n, rigid)
        lam0 = None
        Ai = np.block(
            [[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]]
        )
        re = np.linalg.eigvals(Ai).real
        assume(np.max(re) < 1e-9 if rigid else np.max(re) < 0)  # stable (rigid mode: at 0)
    else:
        M, C, K, lam0 = structured_system(rng, n, rigid)
        # P = I + 0.3 N is nearly singular for about one draw in 180 (cond(M) > 1e3;
        # seed 2433454, n = 5: cond(P) 1.1e4, cond(M) 2.6e4); the direct solve itself
        # then misses a 40-digit solve by 8e-10 at the zeta = 1e-8 resonance and the
        # engines by 2e-9, so such a draw measures rounding against TOL, not the engines
        assume(np.linalg.cond(M) < 1e3)
    s = grid_near_pole(lam0)
    U = rng.standard_normal((n, r))
    Bm = rng.standard_normal((n, m))
    outs = dof_outputs(n, r, rng)
    Y_ref = None
    if ref:
        net, values = random_network_admittance(rng, nets, 1.0)
        Y_ref = net.rational(values)
    # "direct" is the plain Woodbury about D_ref (no bordering of near-resonant poles):
    # near a pole of a base without Y_ref it loses ~eps |G| / |H|, so it is only held to
    # the tolerance on the generic systems
    methods = ("auto", "schur", "direct") if kind == "generic" or ref else ("auto", "schur")
    fps = {
        meth: FrequencyPrecompute(M, C, K, U, outs, s, B=Bm, Y_ref=Y_ref, method=meth)
        for meth in methods
    }
    Ys, refs = [], []
    for _ in range(3):
        net, values = random_network_admittance(rng, nets, 1.0)
        Y = net.admittance(s, values)
        ref_H = transfer(M, C, K, Bm, U, Y, s, outs)
        Ys.append(Y)
        refs.append(ref_H)
        for meth, fp in fps.items():
            err = rel_err(fp.transfer(Y), ref_H)
            assert err <= TOL, (meth, fp.method, fp.fallback_reason, net.name, err)
    # the batch (diagonal form of G_UU per frequency): the direct solve to TOL, the
    # one-at-a-time path to rounding
    for meth, fp in fps.items():
        Hb = fp.transfer_batch(np.array(Ys))
        for q, ref_H in enumerate(refs):
            assert rel_err(Hb[q], ref_H) <= TOL, (meth, fp.method, "batch", q)
            assert rel_err(Hb[q], fp.transfer(Ys[q])) <= 1e-10, (meth, "batch vs single", q)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(2, 7),
    r=st.integers(1, 3),
    m=st.integers(1, 2),
    rigid=st.booleans(),
    ref=st.booleans(),
)
def test_random_generic_systems(nets, seed, n, r, m, rigid, ref):
    check_random(nets, seed, n, r, m, "generic", rigid, ref)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(2, 7),
    r=st.integers(1, 3),
    m=st.integers(1, 2),
    rigid=st.booleans(),
    ref=st.booleans(),
)
def test_random_structured_near_pole_and_rigid(nets, seed, n, r, m, rigid, ref):
    check_random(nets, seed, n, r, m, "structured", rigid, ref)


def test_rigid_undamped_base_falls_back_and_stays_accurate(nets):
    rng = np.random.default_rng(11)
    M, C, K, lam0 = structured_system(rng, 5, rigid=True)
    s = grid_near_pole(lam0)
    U = rng.standard_normal((5, 2))
    outs = dof_outputs(5, 2, rng)
    fp = FrequencyPrecompute(M, C, K, U, outs, s, B=np.eye(5)[:, :2])
    assert fp.method == "schur" and fp.fallback_reason
    assert fp.n_border >= 1  # the lightly damped mode, bordered in the reordered Schur form
    net, values = random_network_admittance(rng, nets, 1.0)
    Y = net.admittance(s, values)
    assert rel_err(fp.transfer(Y), transfer(M, C, K, np.eye(5)[:, :2], U, Y, s, outs)) <= TOL


def test_singular_mass_matrix(nets):
    """A massless DOF: no M^-1 state space, but the shift-invert pencil handles it."""
    rng = np.random.default_rng(5)
    n = 5
    M, C, K = generic_system(rng, n, rigid=False)
    M[:, -1] = 0.0
    M[-1, :] = 0.0
    s = grid_near_pole(None)
    U = rng.standard_normal((n, 2))
    Bm = rng.standard_normal((n, 2))
    outs = dof_outputs(n, 2, rng)
    net, values = random_network_admittance(rng, nets, 1.0)
    Y = net.admittance(s, values)
    ref_H = transfer(M, C, K, Bm, U, Y, s, outs)
    for meth in ("auto", "schur"):
        fp = FrequencyPrecompute(M, C, K, U, outs, s, B=Bm, method=meth)
        assert rel_err(fp.transfer(Y), ref_H) <= TOL, (meth, fp.method)


def test_bad_arguments():
    with pytest.raises(ValueError, match="exactly one"):
        FrequencyPrecompute(M0, C0, K0, V1, TM_OUTS, TM_S)
    with pytest.raises(ValueError, match="method"):
        FrequencyPrecompute(M0, C0, K0, V1, TM_OUTS, TM_S, B=B, method="fast")
    with pytest.raises(ValueError, match="device"):
        FrequencyPrecompute(M0, C0, K0, V1, [Output("f", "device_force", device=3)], TM_S, B=B)
    with pytest.raises(TypeError, match="Admittance"):
        FrequencyPrecompute(M0, C0, K0, V1, TM_OUTS, TM_S, B=B, Y_ref=Y_hand("L1", TM_S))
    with pytest.raises(ValueError, match="B_of_s"):
        FrequencyPrecompute(M0, C0, K0, V1, TM_OUTS, TM_S, B_of_s=np.zeros((3, 2, 2)))
    with pytest.raises(ValueError, match="input_mix"):
        FrequencyPrecompute(M0, C0, K0, V1, TM_OUTS, TM_S, B=B, input_mix=np.ones((3, 2, 1)))


def test_input_mix_matches_b_of_s_with_bordered_poles(nets):
    """input_mix also mixes the bordered part (a lightly damped pole on the grid)."""
    rng = np.random.default_rng(21)
    M, C, K, lam0 = structured_system(rng, 6, rigid=False)
    s = grid_near_pole(lam0)
    U = rng.standard_normal((6, 2))
    Bk = rng.standard_normal((6, 3))
    tau = np.array([0.0, 0.2, 0.7])
    outs = dof_outputs(6, 2, rng)
    fa = FrequencyPrecompute(M, C, K, U, outs, s, B=Bk, input_mix=delay_mix(tau, s))
    fb = FrequencyPrecompute(M, C, K, U, outs, s, B_of_s=delayed_input(Bk, tau, s))
    assert fa.n_border >= 1 and fa.m == 1
    net, values = random_network_admittance(rng, nets, 1.0)
    Y = net.admittance(s, values)
    ref_H = transfer(M, C, K, delayed_input(Bk, tau, s), U, Y, s, outs)
    assert rel_err(fa.transfer(Y), ref_H) <= TOL
    assert rel_err(fb.transfer(Y), ref_H) <= TOL


def test_failed_modal_check_falls_back_to_schur(nets):
    """A modal form that fails its a-posteriori check is replaced by the Schur form."""
    rng = np.random.default_rng(8)
    M, C, K, lam0 = structured_system(rng, 5, rigid=False)
    s = grid_near_pole(lam0)
    U = rng.standard_normal((5, 2))
    Bm = rng.standard_normal((5, 1))
    outs = dof_outputs(5, 2, rng)
    fp = FrequencyPrecompute(M, C, K, U, outs, s, B=Bm, check_tol=0.0)  # nothing passes
    assert fp.method == "schur" and "check error" in fp.fallback_reason
    assert fp.n_border >= 1 and fp.check_error < 1e-10
    net, values = random_network_admittance(rng, nets, 1.0)
    Y = net.admittance(s, values)
    assert rel_err(fp.transfer(Y), transfer(M, C, K, Bm, U, Y, s, outs)) <= TOL
    # the blocks with the bordered poles added back agree with a direct solve
    full = fp.full_blocks(np.array([0, 35, 71]))
    direct = FrequencyPrecompute(M, C, K, U, outs, s[[0, 35, 71]], B=Bm, method="direct")
    for g, d in zip(full, (direct.G_EB, direct.G_EU, direct.G_UU, direct.G_UB), strict=True):
        assert np.max(np.abs(g - d)) <= 1e-8 * np.max(np.abs(d))


def test_batch_mean_square_equals_single(nets):
    """mean_square_batch: each row equal to mean_square of that candidate (vehicle, delays)."""
    veh = build_vehicle(30.0, include_primary_lateral=False)
    s = 2j * np.pi * np.logspace(-1, np.log10(30.0), 300)
    outs = vehicle_outputs()
    Y_ref = nets["L1"].rational()
    fp = FrequencyPrecompute(
        veh.M0, veh.C0, veh.K0, veh.V_primary, outs, s, B=veh.B,
        input_mix=delay_mix(wheelset_delays(30.0), s), Y_ref=Y_ref,
    )  # fmt: skip
    rng = np.random.default_rng(3)
    Ys = np.array([random_network_admittance(rng, nets, 1.0)[0].admittance(s) for _ in range(5)])
    S = np.exp(-np.abs(s) / 50.0)[:, None]
    w = np.gradient(np.abs(s))
    ow = rng.uniform(0.5, 2.0, len(outs))
    got = fp.mean_square_batch(Ys, S, w, ow)
    for q, Y in enumerate(Ys):
        assert got[q] == pytest.approx(fp.mean_square(Y, S, w, ow), rel=1e-11)


def _coalescing_system():
    """A 2-device system and a complex frequency where the eigenvalues of G_UU coincide.

    ``G_UU(s) = U^T D(s)^-1 U`` is complex symmetric (symmetric M, C, K); its eigenvalues
    coincide where the discriminant ``(g11 - g22)^2 + 4 g12 g21`` vanishes, found here by
    Newton's method. There ``G_UU`` is defective (it is not a multiple of I).
    """
    rng = np.random.default_rng(11)
    n = 4
    A = rng.standard_normal((n, n))
    M = np.eye(n) + 0.1 * (A @ A.T)
    B = rng.standard_normal((n, n))
    K = 50.0 * (B @ B.T / n + np.eye(n))
    C = 0.5 * np.eye(n)
    U = rng.standard_normal((n, 2))

    def disc(s: complex) -> complex:  # relative discriminant of G_UU's eigenvalues
        G = U.T @ np.linalg.solve(s * s * M + s * C + K, U.astype(complex))
        return ((G[0, 0] - G[1, 1]) ** 2 + 4.0 * G[0, 1] * G[1, 0]) / np.trace(G) ** 2

    grid = [x + 1j * y for x in np.linspace(-3, 1, 41) for y in np.linspace(0.1, 15, 75)]
    s = min(grid, key=lambda z: abs(disc(z)))
    for _ in range(60):
        h = 1e-7 * (1.0 + abs(s))
        step = disc(s) / ((disc(s + h) - disc(s - h)) / (2.0 * h))
        s -= step
        if abs(step) < 1e-14 * abs(s):
            break
    return M, C, K, U, s


def test_coalescing_eigenvalues_fall_back_to_the_solve(nets):
    """Where G_UU's eigenvalues coalesce, cond(Q) flags the frequency and it is solved."""
    M, C, K, U, s_c = _coalescing_system()
    G = U.T @ np.linalg.solve(s_c * s_c * M + s_c * C + K, U.astype(complex))
    ev = np.linalg.eigvals(G)
    assert abs(ev[0] - ev[1]) <= 1e-6 * abs(ev[0])  # coalesced, and G is not scalar
    assert abs(G[0, 1]) > 1e-3 * abs(G[0, 0])
    # at s_c and 1e-12 from it: cond(Q) ~ |s - s_c|^-1/2 above cond_max; 1e-7 away: below
    # it, on the diagonal form, and still accurate
    s = np.concatenate([1j * np.logspace(-0.5, 1.5, 40), s_c * (1 + np.array([0, 1e-12, 1e-7]))])
    outs = [Output("x", "displacement", weights=np.ones(4))]
    outs += [Output(f"d{i}", "device_deflection", device=i) for i in range(2)]
    outs += [Output(f"f{i}", "device_force", device=i) for i in range(2)]
    Bm = np.eye(4)[:, :1]
    fp = FrequencyPrecompute(M, C, K, U, outs, s, B=Bm, method="direct")
    dg = fp.diagonal_form()
    assert set(dg.solve.tolist()) == {40, 41}, dg.cond[-3:]
    assert np.all(dg.cond[:40] < 1e3) and np.all(dg.cond[40:42] > dg.cond_max)
    assert 1e2 < dg.cond[42] <= dg.cond_max
    Ys = np.array([nets[n].admittance(s) for n in ("L1", "L3", "L5")])
    Hb = fp.transfer_batch(Ys)
    refs = [transfer(M, C, K, Bm, U, Y, s, outs) for Y in Ys]
    for q in range(len(Ys)):
        assert rel_err(Hb[q], refs[q]) <= TOL

    def point_err(H: np.ndarray, ref: np.ndarray) -> float:  # at the coalescence, pointwise
        return float(np.max(np.abs(H[40] - ref[40])) / np.max(np.abs(ref[40])))

    kept = max(point_err(Hb[q], refs[q]) for q in range(len(Ys)))
    assert kept <= 1e-11
    # forcing the diagonal form there loses digits (eps cond(Q)): what the fallback avoids
    fp._diag = DiagonalForm.build(fp, cond_max=np.inf)
    Hd = fp.transfer_batch(Ys)
    assert max(point_err(Hd[q], refs[q]) for q in range(len(Ys))) > 10 * max(kept, 1e-13)


@pytest.mark.slow
@pytest.mark.parametrize("numba_on", ["1", "0"])
def test_mean_square_batch_compiled_and_numpy_paths(nets, monkeypatch, numba_on):
    """Both paths of mean_square_batch (the numba loop if installed, the numpy fallback)
    equal mean_square one at a time, with a frequency on the solve (coalescence)."""
    import lmopt.dynamics.frequency as ff

    monkeypatch.setenv("LMOPT_NUMBA", numba_on)
    M, C, K, U, s_c = _coalescing_system()
    s = np.concatenate([1j * np.logspace(-0.5, 1.5, 60), [s_c]])
    rng = np.random.default_rng(2)
    outs = [Output(f"x{i}", "displacement", weights=rng.standard_normal(4)) for i in range(2)]
    outs.append(Output("a", "acceleration", weights=rng.standard_normal(4)))
    fp = FrequencyPrecompute(M, C, K, U, outs, s, B=rng.standard_normal((4, 2)))
    assert fp.diagonal_form().solve.size == 1
    Ys = np.array([nets[n].admittance(s) for n in ("L1", "L2", "L4", "L6")])
    S = rng.uniform(0.5, 2.0, (s.size, 2))
    w = rng.uniform(0.1, 1.0, s.size)
    ow = rng.uniform(0.5, 2.0, (s.size, 3))
    got = fp.mean_square_batch(Ys, S, w, ow)
    for q, Y in enumerate(Ys):
        assert got[q] == pytest.approx(fp.mean_square(Y, S, w, ow), rel=1e-11)
    if numba_on == "0":
        assert ff._numba_kernel() is None and ff._rational_kernel() is None
    # from the coefficients of Y = N / D (compiled: Y formed inside the loop)
    from lmopt.devices.batch import rational_batch

    for name in ("L1", "L2", "L4", "L6"):
        net = nets[name]
        V = net.defaults * 10 ** rng.uniform(-1, 1, (5, len(net.elements)))
        rb = rational_batch(net, V)
        got = fp.mean_square_rational_batch(rb.num, rb.den, S, w, ow)
        for q, v in enumerate(V):
            one = fp.mean_square(net.admittance(s, v), S, w, ow)
            assert got[q] == pytest.approx(one, rel=1e-11)
