"""The paper's own validation (section 3) on the two-mass system, for L1..L6.

Three computations must agree: "Tfsys A" (the admittance written into the
dynamic stiffness by hand), "Tfsys Lm" (base matrices plus s Y(s) Lm) and
"YsLm SS" (the assembled state space, both realisations).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.signal as sig
from twomass import C0, K0, M0, NETWORKS, V1, V2, B, D_hand, Y_hand, poly_D_hand

from lmopt.dynamics.laplace import transfer
from lmopt.dynamics.location import from_lm, from_v
from lmopt.dynamics.responses import harmonic_response, simulate, step_response
from lmopt.dynamics.statespace import Output, assemble
from lmopt.io.network_files import network_catalogue

ROOT = Path(__file__).resolve().parents[2]
F_HZ = np.logspace(-2, 2, 240)
S = 2j * np.pi * F_HZ
X1 = Output("x1", "displacement", weights=np.array([1.0, 0.0]))
OUTS = [
    X1,
    Output("v1", "velocity", weights=np.array([1.0, 0.0])),
    Output("a1", "acceleration", weights=np.array([1.0, 0.0])),
    Output("rel", "displacement", weights=np.array([1.0, -1.0])),
]


@pytest.fixture(scope="module")
def nets():
    return network_catalogue([ROOT / "networks"])


def tfsys_a(name: str) -> np.ndarray:
    """(n_f, 4 outputs, 2 inputs) from the hand-written dynamic stiffness."""
    H = np.empty((S.size, 4, 2), dtype=complex)
    for k, s in enumerate(S):
        X = np.linalg.solve(D_hand(s, Y_hand(name, s)), B)
        H[k] = [X[0], s * X[0], s * s * X[0], X[0] - X[1]]
    return H


def rel_err(H, ref):
    """Error relative to the size of each transfer function over the grid."""
    scale = np.max(np.abs(ref), axis=0, keepdims=True)
    return float(np.max(np.abs(H - ref) / scale))


@pytest.mark.parametrize("name", list(NETWORKS))
def test_three_methods_agree_in_frequency(nets, name):
    net = nets[name]
    ref = tfsys_a(name)
    loc = from_v(V1)
    lm = transfer(M0, C0, K0, B, loc.U, net.admittance(S), S, OUTS)  # Tfsys Lm
    assert rel_err(lm, ref) <= 1e-12
    adm = net.rational()
    for realisation in ("physical", "paper"):
        ss = assemble(M0, C0, K0, B, loc, adm, OUTS, realisation=realisation)
        H = ss.frequency_response(S)  # YsLm SS
        assert rel_err(H, ref) <= 1e-9, realisation
        # pointwise too, away from exact zeros
        np.testing.assert_allclose(H[:, 0], ref[:, 0], rtol=1e-9)


@pytest.mark.parametrize("name", list(NETWORKS))
def test_device_force_and_deflection(nets, name):
    net = nets[name]
    loc = from_v(V1)
    outs = [Output("f", "device_force", device=0), Output("d", "device_deflection", device=0)]
    for realisation in ("physical", "paper"):
        H = assemble(M0, C0, K0, B, loc, net.rational(), outs, realisation=realisation)
        H = H.frequency_response(S)
        for k, s in enumerate(S):
            X = np.linalg.solve(D_hand(s, Y_hand(name, s)), B)
            defl = X[0] - X[1]
            np.testing.assert_allclose(H[k, 1], defl, rtol=1e-9)
            np.testing.assert_allclose(H[k, 0], Y_hand(name, s) * s * defl, rtol=1e-8)


@pytest.mark.parametrize("name", list(NETWORKS))
@pytest.mark.parametrize("method", ["eig", "svd"])
@pytest.mark.parametrize("V", [V1, V2], ids=["V1", "V2"])
def test_decomposed_location_matrices_give_identical_responses(nets, name, method, V):
    Lm = V @ V.T
    dec = from_lm(Lm, method=method)
    assert np.max(np.abs(dec.Lm - Lm)) <= 1e-12 * np.max(np.abs(Lm))
    assert dec.r == np.linalg.matrix_rank(Lm)
    adm = nets[name].rational()
    Hv = assemble(M0, C0, K0, B, from_v(V), adm, OUTS).frequency_response(S)
    for realisation in ("physical", "paper"):
        Hd = assemble(M0, C0, K0, B, dec, adm, OUTS, realisation=realisation).frequency_response(S)
        assert rel_err(Hd, Hv) <= 1e-9
    # and the direct Laplace solve with that Lm
    ref = transfer(M0, C0, K0, B, V, nets[name].admittance(S), S, OUTS)
    assert rel_err(Hv, ref) <= 1e-9


def test_eig_decomposition_reproduces_paper_eq37():
    # Paper eq. 37 gives U_2eig; the Lm it implies (eq. 38, in MATLAB's 1e3 display)
    # decomposes back to the same columns up to sign.
    U37 = np.array([[-5.1005, -0.9922], [-0.1462, 34.6141]])
    Lm = U37 @ U37.T
    np.testing.assert_allclose(Lm / 1e3, [[0.0270, -0.0336], [-0.0336, 1.1982]], atol=6e-5)
    U = from_lm(Lm, method="eig").U
    np.testing.assert_allclose(np.abs(U[:, ::-1]), np.abs(U37), atol=2e-4)
    # note: eq. 35 as printed gives Lm[0,1] = -35.6, not -33.6: the printed V2 has a sign slip


@pytest.mark.parametrize("name", list(NETWORKS))
def test_physical_poles_are_determinant_roots(nets, name):
    adm = nets[name].rational()
    ss = assemble(M0, C0, K0, B, from_v(V1), adm, [X1])
    poles = ss.poles()
    # det(den * D(s)) = den^2 det D(s); the physical poles are the roots of q det D with
    # den = s q (every Lx has a spring path), so divide out s^2 q.
    Dp = poly_D_hand(name)
    det = np.polysub(np.polymul(Dp[0][0], Dp[1][1]), np.polymul(Dp[0][1], Dp[1][0]))
    from twomass import Y_hand_poly

    _, den = Y_hand_poly(name)
    q = den[:-1]
    assert den[-1] == 0.0
    quot, rem = np.polydiv(det, np.polymul([1.0, 0.0, 0.0], q))
    assert np.max(np.abs(rem)) <= 1e-9 * np.max(np.abs(det))
    roots = np.roots(quot)
    assert roots.size == poles.size == ss.n_states
    for r in roots:
        assert np.min(np.abs(poles - r)) <= 1e-6 * max(1.0, abs(r))
    assert np.all(np.abs(poles) > 1e-3)  # no spurious zero eigenvalues


@pytest.mark.parametrize("name", list(NETWORKS))
def test_paper_realisation_has_the_spurious_zeros(nets, name):
    ss = assemble(M0, C0, K0, B, from_v(V1), nets[name].rational(), [X1], realisation="paper")
    phys = assemble(M0, C0, K0, B, from_v(V1), nets[name].rational(), [X1])
    lam = ss.poles()
    zeros = np.abs(lam) < 1e-6
    assert zeros.sum() == 2  # the Y' = Y/s pole and the spring's
    for p in phys.poles():
        assert np.min(np.abs(lam[~zeros] - p)) <= 1e-6 * abs(p)


def _tf_of_mass1(name: str, j: int):
    """Hand polynomial transfer function x1/F_j from Tfsys A, for scipy.signal."""
    Dp = poly_D_hand(name)
    det = np.polysub(np.polymul(Dp[0][0], Dp[1][1]), np.polymul(Dp[0][1], Dp[1][0]))
    # inverse of 2x2: x1 = (d22 F1 - d12 F2)/det, all times den: den cancels one power
    from twomass import Y_hand_poly

    _, den = Y_hand_poly(name)
    num = np.polymul(den, Dp[1][1] if j == 0 else -Dp[0][1])
    return num, det


@pytest.mark.parametrize("name", list(NETWORKS))
@pytest.mark.parametrize("j", [0, 1], ids=["Fs1", "Fs2"])
def test_step_and_harmonic_responses_match_tfsys_a(nets, name, j):
    t = np.arange(0.0, 3.0, 1e-3)
    num, den = _tf_of_mass1(name, j)
    scale = den[0]
    lti = sig.lti(num / scale, den / scale)
    adm = nets[name].rational()
    for realisation in ("physical", "paper"):
        ss = assemble(M0, C0, K0, B, from_v(V1), adm, [X1], realisation=realisation)
        y = step_response(ss, t, j, amplitude=1e4)[:, 0]
        _, yref = sig.step(lti, T=t)
        yref = 1e4 * yref
        assert np.max(np.abs(y - yref)) <= 1e-6 * np.max(np.abs(yref))
        f = 3.0
        yh = harmonic_response(ss, t, j, f, amplitude=1e4)[:, 0]
        u = 1e4 * np.sin(2 * np.pi * f * t)
        _, yhref, _ = sig.lsim(lti, u, t)
        # lsim interpolates the sine linearly: error about (w dt)^2 / 12 of the response
        assert np.max(np.abs(yh - yhref)) <= 1e-4 * np.max(np.abs(yhref))
        # exactness: a 10x coarser step gives the same samples (to rounding)
        yc = harmonic_response(ss, t[::10], j, f, amplitude=1e4)[:, 0]
        assert np.max(np.abs(yc - yh[::10])) <= 1e-9 * np.max(np.abs(yh))
        # a sampled input with a first-order hold is exact for the piecewise-linear
        # input lsim assumes
        U = np.zeros((t.size, 2))
        U[:, j] = u
        ys = simulate(ss, t, U)[:, 0]
        assert np.max(np.abs(ys - yhref)) <= 1e-6 * np.max(np.abs(yhref))


def test_harmonic_response_reaches_steady_state_amplitude(nets):
    adm = nets["L4"].rational()
    ss = assemble(M0, C0, K0, B, from_v(V1), adm, [X1])
    f = 2.0
    t = np.arange(0.0, 60.0, 2e-3)
    y = harmonic_response(ss, t, 0, f)[:, 0]
    s = 2j * np.pi * f
    H = np.linalg.solve(D_hand(s, Y_hand("L4", s)), B)[0, 0]
    tail = y[t > 50.0]
    assert np.max(np.abs(tail)) == pytest.approx(abs(H), rel=1e-3)
