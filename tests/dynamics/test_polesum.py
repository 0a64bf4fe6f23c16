"""lmopt.dynamics.polesum: near sums and far series against the direct sum of every pole."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lmopt.dynamics.polesum import PoleSum


def _spectrum(rng: np.random.Generator, n_pairs: int, decades: float, zeta: float) -> np.ndarray:
    """Lightly damped conjugate pairs spread over ``decades`` (rad/s from 1)."""
    w = 10.0 ** rng.uniform(0.0, decades, n_pairs)
    return np.concatenate([-zeta * w + 1j * w, -zeta * w - 1j * w])


def _rel(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.linalg.norm(a - b, axis=1) / np.linalg.norm(b, axis=1)


def _points(rng: np.random.Generator, decades: float, sigma: float = 0.3) -> np.ndarray:
    w = 10.0 ** np.linspace(-2.0, decades + 3.0, 120)
    extra = 10.0 ** rng.uniform(-1.0, decades + 1.0, 40) * np.exp(1j * rng.uniform(0, np.pi, 40))
    return np.concatenate([sigma + 1j * w, extra, [0.0, 1e-3]])


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**31 - 1),
    n_pairs=st.integers(1, 600),
    decades=st.floats(0.0, 9.0),
    zeta=st.floats(0.0, 0.3),
    m=st.sampled_from([1, 4, 9]),
    zeros=st.integers(0, 2),
)
@pytest.mark.slow
def test_series_equal_direct_sum(seed, n_pairs, decades, zeta, m, zeros):
    """G and G' from the split evaluation equal the direct sums to rounding."""
    rng = np.random.default_rng(seed)
    lam = np.concatenate([_spectrum(rng, n_pairs, decades, zeta), np.zeros(zeros)])
    Z = rng.standard_normal((lam.size, m)) + 1j * rng.standard_normal((lam.size, m))
    ps = PoleSum(lam, Z, exact_below=0)
    assert ps.use_series
    s = _points(rng, decades)
    if zeros:
        s = s[np.abs(s) > 0]
    G, Gp = ps.evaluate(s)
    Ge, Gpe = ps.exact(s)
    # rounding of the direct sum itself: eps times the sum of the magnitudes of its terms
    with np.errstate(divide="ignore"):
        absd = 1.0 / np.abs(s[:, None] - ps.poles[None, :])
    zn = np.linalg.norm(ps.residues, axis=1)
    floor = 1e-13 * (absd @ zn) / np.linalg.norm(Ge, axis=1)
    floor_p = 1e-13 * ((absd**2) @ zn) / np.linalg.norm(Gpe, axis=1)
    assert np.all(_rel(G, Ge) <= np.maximum(floor, 1e-12))
    assert np.all(_rel(Gp, Gpe) <= np.maximum(floor_p, 1e-12))
    Gonly, none = ps.evaluate(s, derivative=False)
    assert none is None
    np.testing.assert_allclose(Gonly, G, rtol=1e-12, atol=0)


def test_remainder_bound_holds_and_is_attained_in_order():
    """With few terms (tol 1e-4) the truncation error dominates: it stays under the bound."""
    rng = np.random.default_rng(3)
    lam = _spectrum(rng, 400, 8.0, 0.02)
    Z = rng.standard_normal((lam.size, 4)) + 1j * rng.standard_normal((lam.size, 4))
    ps = PoleSum(lam, Z, tol=1e-4, exact_below=0)
    assert ps.n_terms == 15  # 0.5^15 / 0.5 < 1e-4 < 0.5^14 / 0.5
    s = _points(rng, 8.0)
    G, _ = ps.evaluate(s, derivative=False)
    Ge, _ = ps.exact(s, derivative=False)
    err = np.linalg.norm(G - Ge, axis=1)
    bound = ps.bound(s)
    assert np.all(err <= bound * (1 + 1e-9) + 1e-15 * np.linalg.norm(Ge, axis=1))
    assert np.max(err / np.maximum(bound, 1e-300)) > 1e-4  # the bound is not vacuous
    # the default tolerance: the bound is at rounding level relative to G
    fine = PoleSum(lam, Z, exact_below=0)
    assert np.all(fine.bound(s) <= 1e-13 * np.linalg.norm(Ge, axis=1))


def test_cost_is_near_poles_only():
    """For a spectrum over many decades the near group is a small part of all poles."""
    rng = np.random.default_rng(5)
    lam = _spectrum(rng, 2000, 8.0, 0.02)
    ps = PoleSum(lam, np.ones((lam.size, 1)), exact_below=0)
    s = 0.1 + 1j * 10.0 ** np.linspace(-1, 12, 200)
    assert np.mean(ps.near_count(s)) < 0.1 * lam.size


def test_small_sets_and_degenerate_spectra():
    # fewer poles than exact_below: the direct sum
    lam = np.array([-1.0 + 2j, -1.0 - 2j])
    Z = np.array([[1.0], [2.0]])
    ps = PoleSum(lam, Z)
    assert not ps.use_series
    s = np.array([0.5j, 3.0 + 1j])
    np.testing.assert_allclose(ps.evaluate(s)[0][:, 0], 1 / (s - lam[0]) + 2 / (s - lam[1]))
    # all poles at zero: only Laurent/near sums, no break radii
    ps0 = PoleSum(np.zeros(3), np.ones((3, 2)), exact_below=0)
    G, Gp = ps0.evaluate(np.array([2.0 + 0j]))
    np.testing.assert_allclose(G, [[1.5, 1.5]])
    np.testing.assert_allclose(Gp, [[-0.75, -0.75]])
    # every pole of one modulus
    lam = 5.0 * np.exp(1j * np.linspace(0.5, 2.5, 50))
    Z = np.arange(50.0).reshape(50, 1) + 1j
    ps = PoleSum(lam, Z, exact_below=0)
    s = np.array([0.01, 1.0, 4.9j, 6.0, 1e3, 1e6j])
    np.testing.assert_allclose(ps.evaluate(s)[0], ps.exact(s)[0], rtol=1e-12)
    # no points
    G, Gp = ps.evaluate(np.zeros(0))
    assert G.shape == (0, 1) and Gp.shape == (0, 1)


@pytest.mark.parametrize(("kw", "msg"), [({"rho": 1.0}, "rho"), ({"ratio": 1.0}, "ratio")])
def test_bad_parameters(kw, msg):
    with pytest.raises(ValueError, match=msg):
        PoleSum(np.array([-1.0]), np.ones((1, 1)), **kw)


@pytest.mark.parametrize("with_mask", [False, True])
def test_compiled_near_sums_equal_the_sparse_product(monkeypatch, with_mask):
    """With numba the near sums and the far series are compiled loops per point; without
    (``LMOPT_NUMBA=0``) the sparse product and the stacked series products. Both against
    each other and the direct sum, for a spectrum dense in the band (hundreds of near poles
    per point) and a near mask."""
    pytest.importorskip("numba")
    import lmopt.dynamics.polesum as polesum

    rng = np.random.default_rng(5)
    lam = _spectrum(rng, 700, 2.5, 0.02)
    Z = rng.standard_normal((lam.size, 16)) + 1j * rng.standard_normal((lam.size, 16))
    near = rng.uniform(size=lam.size) > 0.1 if with_mask else None
    ps = PoleSum(lam, Z, exact_below=0, near=near)
    assert ps.use_series and polesum._near_kernel() is not None
    s = _points(rng, 2.5)
    assert np.max(ps.near_count(s)) > 300
    out = {}
    for flag in ("1", "0"):
        monkeypatch.setenv("LMOPT_NUMBA", flag)
        out[flag] = ps.evaluate(s) + ps.evaluate(s, derivative=False)[:1]
    for a, b in zip(out["1"], out["0"], strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=0)
    if near is None:
        Ge, Gpe = ps.exact(s)
        assert np.max(_rel(out["1"][0], Ge)) <= 1e-11
        assert np.max(_rel(out["1"][1], Gpe)) <= 1e-11
    # a point on a pole: not finite either way
    monkeypatch.setenv("LMOPT_NUMBA", "1")
    on = ps.evaluate(ps.poles[ps.poles.size // 2 : ps.poles.size // 2 + 1])[0]
    assert not np.all(np.isfinite(on))
