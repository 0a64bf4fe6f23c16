"""Batched admittances (lmopt.devices.batch) against the one-candidate path and by hand.

References: :meth:`Network.rational` (its cancellation included), :meth:`Admittance.split`
and :meth:`AdmittanceSplit.realisation` of each row, and the admittances of the shipped
networks L1..L6 derived by hand below (series: reciprocals add; parallel: admittances add).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lmopt.devices.batch import rational_batch, rational_values
from lmopt.devices.enumeration import enumerate_networks
from lmopt.devices.networks import Network, network_from_mapping
from lmopt.io.network_files import network_catalogue

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def shipped() -> dict[str, Network]:
    return network_catalogue([ROOT / "networks"])


def _values(net: Network, rng: np.random.Generator, count: int) -> np.ndarray:
    lo = np.log10([e.lower for e in net.elements])
    hi = np.log10([e.upper for e in net.elements])
    return 10 ** rng.uniform(lo, hi, (count, lo.size))


def _hand(name: str, v: dict[str, float]) -> tuple[list[float], list[float], tuple]:
    """(num, den, (b_inf, d, k0, n_states)) of L1..L6 by hand, den not normalised."""
    ky, ks, c = v.get("k_y"), v.get("k_s"), v.get("c_s")
    b, b2 = v.get("b_s"), v.get("b_s2")
    if name == "L1":  # c + k/s
        return [c, ky], [1.0, 0.0], (0.0, c, ky, 0)
    if name == "L2":  # b s + c + k/s
        return [b, c, ky], [1.0, 0.0], (b, c, ky, 0)
    if name == "L3":  # k/s + c b s / (b s + c) = k/s + c - c^2 / (b s + c)
        return [c * b, ky * b, ky * c], [b, c, 0.0], (0.0, c, ky, 1)
    if name == "L4":  # k_y/s + k_s (c + b s) / (b s^2 + c s + k_s)
        return (
            [b * (ky + ks), c * (ky + ks), ky * ks],
            [b, c, ks, 0.0],
            (0.0, 0.0, ky, 2),
        )
    l5 = [c * b, ky * b, c * (ky + ks), ky * ks]  # k_y/s + c (b s^2 + k_s) / (b s^2 + c s + k_s)
    if name == "L5":
        return l5, [b, c, ks, 0.0], (0.0, c, ky, 2)
    # L6 = L5 + b2 s
    num = [b2 * b, l5[0] + b2 * c, l5[1] + b2 * ks, l5[2], l5[3]]
    return num, [b, c, ks, 0.0], (b2, c, ky, 2)


@pytest.mark.parametrize("name", ["L1", "L2", "L3", "L4", "L5", "L6"])
def test_shipped_networks_by_hand_and_against_rational(shipped, name):
    """Every row (values over the full bounds): the tree polynomials equal the hand-derived
    ones; where the row is exact (no pole-zero pair within 1e-7), the coefficients equal
    Network.rational's and the split the hand-derived one and Admittance.split's to rounding;
    the realisation equals AdmittanceSplit.realisation's."""
    net = shipped[name]
    V = _values(net, np.random.default_rng(1), 40)
    rb = rational_batch(net, V)
    sb = rb.split()
    assert rb.exact.sum() >= 35
    s = 1j * np.logspace(-1, 3, 50)
    Yb = rb.evaluate(s)
    for q, v in enumerate(V):
        vals = dict(zip(net.element_names, v, strict=True))
        num, den, (b_inf, d, k0, n_st) = _hand(name, vals)
        num, den = np.array(num) / den[0], np.array(den) / den[0]
        ref = net.rational(v)
        for got, hand, one in ((rb.num[q], num, ref.num), (rb.den[q], den, ref.den)):
            assert got.shape == hand.shape
            assert np.max(np.abs(got - hand)) <= 1e-14 * np.max(np.abs(hand))
            if rb.exact[q]:
                assert got.shape == one.shape
                assert np.max(np.abs(got - one)) <= 1e-15 * np.max(np.abs(one))
        Y = net.admittance(s, v)
        assert np.max(np.abs(Yb[q] - Y) / np.abs(Y)) <= 1e-13
        sp = ref.split()
        assert (sb.b_inf[q], sb.d[q], sb.k0[q]) == (sp.b_inf, sp.d, sp.k0) or rb.exact[q]
        assert sb.n_states[q] == sp.n_states
        if not rb.exact[q]:
            continue
        assert (sb.b_inf[q], sb.d[q], sb.k0[q]) == pytest.approx((b_inf, d, k0), rel=1e-11)
        assert (sb.b_inf[q], sb.d[q], sb.k0[q]) == pytest.approx((sp.b_inf, sp.d, sp.k0), 1e-12)
        assert sb.n_states[q] == n_st
    for q_st in set(sb.n_states.tolist()):
        idx = [int(i) for i in np.flatnonzero(sb.n_states == q_st)]
        A, b, c = sb.realisation(idx)
        for j, i in enumerate(idx):
            A1, b1, c1 = net.rational(V[i]).split().realisation()
            assert np.allclose(A[j], A1, rtol=1e-13, atol=0)
            assert np.allclose(b[j], b1[:, 0], rtol=1e-13, atol=0)
            assert np.allclose(c[j], c1[0], rtol=1e-13, atol=0)


def test_random_enumerated_networks_equal_the_one_candidate_path():
    """50 enumerated networks of up to 5 elements (with a parallel spring) over their full
    bounds: exact rows equal Network.rational and its split to rounding, the others are
    Network.rational's own (many such rows cancel a pole-zero pair: the degree drops)."""
    rng = np.random.default_rng(7)
    nets = enumerate_networks(5, parallel_with="k_p")
    n_exact = n_other = n_dropped = 0
    for k in rng.choice(len(nets), 50, replace=False):
        net = nets[int(k)]
        V = _values(net, rng, 24)
        rb = rational_batch(net, V)
        sb = rb.split()
        for q, v in enumerate(V):
            ref = net.rational(v)
            got = rb.admittance(q)
            sp = ref.split()
            assert sb.n_states[q] == sp.n_states
            assert (sb.b_inf[q], sb.d[q], sb.k0[q]) == pytest.approx(
                (sp.b_inf, sp.d, sp.k0), rel=1e-12, abs=1e-300
            )
            if rb.exact[q]:
                n_exact += 1
                assert got.num.shape == ref.num.shape and got.den.shape == ref.den.shape
                assert np.max(np.abs(got.num - ref.num)) <= 1e-14 * np.max(np.abs(ref.num))
                assert np.max(np.abs(got.den - ref.den)) <= 1e-14 * np.max(np.abs(ref.den))
            else:
                n_other += 1
                assert np.array_equal(got.num, ref.num) and np.array_equal(got.den, ref.den)
                n_dropped += ref.den.size < rb.den.shape[1]
        for q_st in set(sb.n_states.tolist()) - {0}:
            idx = [int(i) for i in np.flatnonzero(sb.n_states == q_st)]
            A, b, c = sb.realisation(idx)
            for j, i in enumerate(idx):
                A1, b1, c1 = net.rational(V[i]).split().realisation()
                scale = np.max(np.abs(A1))
                assert np.max(np.abs(A[j] - A1)) <= 1e-12 * scale
                assert np.max(np.abs(b[j] * c[j] - b1[:, 0] * c1[0])) <= 1e-12 * np.max(
                    np.abs(b1[:, 0] * c1[0])
                )
    assert n_exact > 500 and n_other > 20 and n_dropped > 10  # both paths exercised


def test_value_dependent_cancellation_is_detected():
    """(k1 -- c1) || (k2 -- c2) has a common pole-zero pair exactly when k1/c1 = k2/c2:
    that row is left to Network.rational (degree 1), the others keep degree 2."""
    net = Network.from_expression("(k1 -- c1) || (k2 -- c2)")
    V = np.array([[1e5, 1e3, 2e5, 2e3], [1e5, 1e3, 3e5, 2e3], [1e5, 1e3, 2e5, 2e3 * (1 + 1e-12)]])
    rb = rational_batch(net, V)
    assert list(rb.exact) == [False, True, False]
    for q in (0, 2):
        adm = rb.admittance(q)
        assert adm.den.size == 2  # c1 a / (s + a) + c2 a / (s + a), a = 100 1/s
        assert adm(1j * 50.0) == pytest.approx(3e3 * 100 / (50j + 100), rel=1e-9)
    assert rb.admittance(1).den.size == 3
    assert rb.split().n_states.tolist() == [1, 2, 1]


def test_invalid_values_and_fixed_admittances(shipped):
    """Non-positive or non-finite values take the one-candidate path (its error included);
    a fixed admittance is every row; a wrong number of values is refused."""
    net = shipped["L4"]
    V = np.array([[2e5, 3e5, 5e4, 6e3], [2e5, -3e5, 5e4, 6e3], [2e5, 3e5, np.nan, 6e3]])
    rb = rational_batch(net, V)
    assert list(rb.exact) == [True, False, False]
    for q in (1, 2):
        try:
            ref = net.rational(V[q])
        except ValueError as exc:
            with pytest.raises(ValueError, match=str(exc)[:20]):
                rb.admittance(q)
        else:
            got = rb.admittance(q)
            assert np.array_equal(got.num, ref.num, equal_nan=True)
    with pytest.raises(ValueError, match="takes 4 element values"):
        rational_batch(net, np.ones((2, 3)))
    fixed = network_from_mapping(
        {"name": "F", "admittance": {"num": [1.0, 3.0, 2.0], "den": [1.0, 1.0, 0.0]}}
    )
    fb = rational_batch(fixed, np.zeros((3, 0)))
    assert fb.exact.all() and np.array_equal(fb.num[2], fixed.fixed.num)
    sp, sb = fixed.fixed.split(), fb.split()
    assert sb.d[1] == pytest.approx(sp.d) and sb.k0[1] == pytest.approx(sp.k0)
    assert sb.n_states.tolist() == [sp.n_states] * 3


def test_rational_values_is_the_polynomial_ratio():
    """Horner's rule against numpy.polyval row by row."""
    rng = np.random.default_rng(3)
    num, den = rng.uniform(1, 2, (4, 3)), rng.uniform(1, 2, (4, 5))
    s = 1j * np.linspace(0.5, 50, 20) - 0.3
    got = rational_values(num, den, s)
    for q in range(4):
        ref = np.polyval(num[q], s) / np.polyval(den[q], s)
        assert np.max(np.abs(got[q] - ref) / np.abs(ref)) <= 1e-14
