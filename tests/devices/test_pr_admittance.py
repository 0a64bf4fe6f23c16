"""The PR admittance family: every point positive-real, degree as stated, complete.

Independent checks: direct evaluation of ``Re Y(jw)`` and of the poles from the
polynomials, lmopt's KYP certificate, hand-derived members (a damper in series with an
inerter, ``c s / (s + c/b)``), and round trips from the hand-derived L1..L6 admittances.
"""

from __future__ import annotations

import numpy as np
import pytest
import twomass as tm

from lmopt.devices.admittance import Admittance
from lmopt.devices.passivity import check_positive_real
from lmopt.devices.pr_admittance import PRFamily, mcmillan_degree, numerator_from_even_part

W0, Y0 = 27.8, 5.28e4  # rad/s, Ns/m: the scales the two-mass ceiling uses
FAMILIES = [(0, False), (1, False), (0, True), (2, False), (1, True), (3, False), (2, True)]


@pytest.mark.parametrize(("n", "inerter"), FAMILIES)
def test_every_point_of_the_box_is_positive_real_of_the_stated_degree(n, inerter):
    fam = PRFamily(n, inerter, W0, Y0)
    rng = np.random.default_rng(10 * n + inerter)
    w = np.logspace(-4, 5, 3000) * W0
    for _ in range(6):
        z = np.clip(rng.normal(fam.centre, 1.0), fam.lower, fam.upper)
        y = fam.admittance(z)
        vals = y(1j * w)
        assert np.min(vals.real) >= -1e-12 * np.max(np.abs(vals))
        if y.den.size > 1:
            assert np.all(np.roots(y.den).real < 0)
        assert y.degree == mcmillan_degree(y) == fam.degree
    assert check_positive_real(y.num, y.den).passive  # KYP certificate on the last point


def test_a_corner_point_is_the_hand_derived_damper_in_series_with_an_inerter():
    # n = 1: D = sigma + a, W = w0 + w1 sigma  =>  N = w0^2 / a + w1^2 sigma (by hand), so
    # W = (0, sqrt(c / Y0)) and a = c / (b W0) give Y = c s / (s + c / b) = c -- b
    c, b = 5.2e4, 6.67e3
    fam = PRFamily(1, False, W0, Y0)
    z = np.array([np.log10(c / (b * W0)), 0.0, np.arcsinh(np.sqrt(c / Y0))])
    s = 1j * np.logspace(-2, 3, 50)
    np.testing.assert_allclose(fam.admittance(z)(s), c * b * s / (c + b * s), rtol=1e-12)


def test_numerator_solves_the_even_part_equation():
    den = np.array([2.0, 0.7, 1.0])  # sigma^2 + 0.7 sigma + 2 (ascending)
    even = np.array([3.0, 0.0, -1.5, 0.0, 0.25])
    num = numerator_from_even_part(den, even)
    # N(sigma) D(-sigma) + N(-sigma) D(sigma) = 2 even, checked at sample points
    x = np.linspace(-2, 2, 7)
    lhs = np.polyval(num[::-1], x) * np.polyval(den[::-1], -x) + np.polyval(
        num[::-1], -x
    ) * np.polyval(den[::-1], x)
    np.testing.assert_allclose(lhs, 2 * np.polyval(even[::-1], x), rtol=1e-12)


@pytest.mark.parametrize("name", ["L2", "L3", "L4", "L5", "L6"])
def test_each_networks_remainder_is_a_member_of_its_degree(name):
    """k_y removed, the rest of L2..L6 (Table 1 values) maps into the family and back."""
    s = 1j * np.logspace(-3, 4, 400)
    rest = {
        "L2": ([tm.bs, tm.cs], [1.0]),
        "L3": ([tm.cs * tm.bs, 0.0], [tm.bs, tm.cs]),
        "L4": ([tm.ks * tm.bs, tm.ks * tm.cs], [tm.bs, tm.cs, tm.ks]),
        "L5": ([tm.cs * tm.bs, 0.0, tm.cs * tm.ks], [tm.bs, tm.cs, tm.ks]),
        "L6": (
            np.polyadd(
                np.polymul([tm.bs2, 0.0], [tm.bs, tm.cs, tm.ks]), [tm.cs * tm.bs, 0, tm.cs * tm.ks]
            ),
            [tm.bs, tm.cs, tm.ks],
        ),
    }[name]
    adm = Admittance.from_coefficients(*rest)
    whole = tm.Y_hand(name, s)  # the hand formula, k_y included
    assert np.max(np.abs(adm(s) + tm.ky / s - whole) / np.abs(whole)) < 1e-13
    hand = adm(s)
    sp = adm.split()
    n = adm.degree - int(sp.b_inf > 0)
    fam = PRFamily(n, sp.b_inf > 0, W0, Y0)
    z = fam.coordinates(adm)
    assert z is not None
    np.testing.assert_allclose(fam.admittance(z)(s), hand, rtol=1e-9)
    # a larger family holds it too, padded by a pole-zero pair at -W0 that the
    # Admittance cancels again (to the 1e-8 root tolerance of that cancellation)
    big = PRFamily(n + 1, sp.b_inf > 0, W0, Y0)
    np.testing.assert_allclose(big.admittance(big.coordinates(adm))(s), hand, rtol=1e-7)


def test_a_network_with_an_inerter_does_not_fit_a_family_without_one():
    fam = PRFamily(2, False, W0, Y0)
    assert fam.coordinates(Admittance.from_coefficients([tm.bs, tm.cs], [1.0])) is None
