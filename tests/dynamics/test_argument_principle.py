"""lmopt.dynamics.argument_principle: log f and f'/f of f = det(I + h G) at many points."""

from __future__ import annotations

import numpy as np
import pytest

from lmopt.dynamics.argument_principle import _log_f


def _case(rng: np.random.Generator, P: int, r: int):
    G = rng.standard_normal((P, r, r)) + 1j * rng.standard_normal((P, r, r))
    Gp = rng.standard_normal((P, r, r)) + 1j * rng.standard_normal((P, r, r))
    hs = 10 ** rng.uniform(-3, 3, P) * np.exp(1j * rng.uniform(-np.pi, np.pi, P))
    hp = rng.standard_normal(P) + 1j * rng.standard_normal(P)
    return G, Gp, hs, hp


@pytest.mark.slow
@pytest.mark.parametrize("numba_on", ["1", "0"])
@pytest.mark.parametrize("r", [1, 3, 4, 8])
def test_log_f_against_det_and_inverse(monkeypatch, numba_on, r):
    """Compiled (numba) and numpy paths against numpy.linalg.det and an explicit inverse:
    ``exp(log f) = det(I + h G)``, ``f'/f = tr((I + h G)^-1 (h' G + h G'))``; a point where
    ``I + h G`` is singular is not finite and leaves the others alone (compiled path)."""
    if numba_on == "1":
        pytest.importorskip("numba")
    monkeypatch.setenv("LMOPT_NUMBA", numba_on)
    rng = np.random.default_rng(r)
    G, Gp, hs, hp = _case(rng, 200, r)
    T = np.eye(r)[None] + hs[:, None, None] * G
    det = np.linalg.det(T)
    g_ref = np.array([np.trace(np.linalg.inv(T[p]) @ (hp[p] * G[p] + hs[p] * Gp[p]))
                      for p in range(G.shape[0])])  # fmt: skip
    logf, g = _log_f(G, Gp, hs, hp)
    np.testing.assert_allclose(np.exp(logf), det, rtol=1e-11)
    assert np.all(np.abs(logf.imag) <= np.pi)  # the principal phase
    np.testing.assert_allclose(g, g_ref, rtol=1e-9)
    if numba_on == "1":
        G[7], hs[7] = -np.eye(r), 1.0  # I + h G = 0 exactly at point 7
        logf2, g2 = _log_f(G, Gp, hs, hp)
        assert not np.isfinite(logf2[7]) and not np.isfinite(g2[7])
        keep = np.arange(G.shape[0]) != 7
        np.testing.assert_array_equal(logf2[keep], logf[keep])
        np.testing.assert_array_equal(g2[keep], g[keep])


def test_compiled_and_numpy_paths_agree(monkeypatch):
    pytest.importorskip("numba")
    G, Gp, hs, hp = _case(np.random.default_rng(9), 500, 4)
    out = {}
    for flag in ("1", "0"):
        monkeypatch.setenv("LMOPT_NUMBA", flag)
        out[flag] = _log_f(G, Gp, hs, hp)
    d = out["1"][0] - out["0"][0]
    assert np.max(np.abs(d.real)) <= 1e-12 * np.max(np.abs(out["0"][0].real)) + 1e-12
    assert np.max(np.abs(np.angle(np.exp(1j * d.imag)))) <= 1e-12
    np.testing.assert_allclose(out["1"][1], out["0"][1], rtol=1e-10)


@pytest.mark.parametrize("numba_on", ["1", "0"])
def test_deflation_rows_against_the_factors_one_by_one(monkeypatch, numba_on):
    """``_deflation_rows`` (the log of the product of ``(s - a_j) / (s - p_j)``, compiled or
    numpy) against the factors multiplied out one at a time: ``exp(dl)`` equal to the product,
    ``dg`` to ``sum 1/(s - a_j) - 1/(s - p_j)``; padding rows (``_NEUTRAL``) contribute
    nothing."""
    from lmopt.dynamics.argument_principle import _NEUTRAL, _deflation_rows

    if numba_on == "1":
        pytest.importorskip("numba")
    monkeypatch.setenv("LMOPT_NUMBA", numba_on)
    rng = np.random.default_rng(4)
    P, J = 300, 7
    s = -1.0 + 1j * np.exp(rng.uniform(-2, 10, P))
    rows = (rng.standard_normal((P, J, 2)) + 1j * rng.standard_normal((P, J, 2))) * 30 - 40
    rows[::3, 5:] = _NEUTRAL
    prod = np.ones(P, dtype=complex)
    dg_ref = np.zeros(P, dtype=complex)
    for p in range(P):
        for j in range(J):
            pj, aj = rows[p, j]
            if pj == _NEUTRAL:
                continue
            prod[p] *= (s[p] - aj) / (s[p] - pj)
            dg_ref[p] += 1.0 / (s[p] - aj) - 1.0 / (s[p] - pj)
    dl, dg = _deflation_rows(s, rows)
    np.testing.assert_allclose(np.exp(dl), prod, rtol=1e-12)
    np.testing.assert_allclose(dg, dg_ref, rtol=1e-11, atol=1e-15)
