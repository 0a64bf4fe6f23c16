"""Tests for lmopt.devices.passivity: positive-real checks and KYP certificates.

Passive examples are hand-derived admittances (force / relative velocity, N s/m) of networks
of positive springs k/s, dampers c and inerters b s with realistic element values.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from lmopt.devices import kyp, passivity
from lmopt.devices.passivity import (
    PassivityReport,
    check_positive_real,
    realisation_is_positive_real,
)

K = 2.55e5  # N/m
C = 5.2e4  # N s/m
B = 6.67e3  # kg
KS = 1.2e6  # N/m, series spring

# Subtle cases: all poles and zeros in the open LHP.
# (s^2 + 0.1 s + 4)/(s^2 + 2 s + 1): Re Y(jw) = [(4 - w^2)(1 - w^2) + 0.2 w^2] / |den|^2,
# which at w^2 = 2 is (2)(-1) + 0.4 = -1.6 over 9, i.e. -0.178 < 0: not PR.
SUBTLE_BAD = ([1.0, 0.1, 4.0], [1.0, 2.0, 1.0])
# (s^2 + 1.2 s + 4)/(s^2 + s + 1): numerator of Re Y(jw) is w^4 - 3.8 w^2 + 4, whose
# discriminant 3.8^2 - 16 < 0, so Re Y(jw) > 0 for all w: PR with a margin.
SUBTLE_OK = ([1.0, 1.2, 4.0], [1.0, 1.0, 1.0])
# (s^2 + s + 4)/(s^2 + s + 1): numerator of Re Y(jw) is (w^2 - 2)^2 >= 0, touching zero at
# w = sqrt(2): PR on the boundary.
BOUNDARY = ([1.0, 1.0, 4.0], [1.0, 1.0, 1.0])


def re_y(num, den, w):
    """Re Y(jw) by direct evaluation."""
    s = 1j * np.asarray(w)
    return (np.polyval(num, s) / np.polyval(den, s)).real


def physical(num, den, *, w=20.0, gain=C):
    """Y_phys(s) = gain * Y(s / w): the same shape at w rad/s and gain N s/m."""
    num, den = np.asarray(num, float), np.asarray(den, float)
    return (
        gain * num / w ** np.arange(num.size - 1, -1, -1),
        den / w ** np.arange(den.size - 1, -1, -1),
    )


# Hand-derived network admittances --------------------------------------------------------

# k || c: Y = k/s + c = (c s + k)/s
K_PAR_C = ([C, K], [1.0, 0.0])
# k || c || b: Y = b s + c + k/s = (b s^2 + c s + k)/s
K_PAR_C_PAR_B = ([B, C, K], [1.0, 0.0])
# k || (c series b): Y = k/s + c b s/(b s + c) = (c b s^2 + k b s + k c)/(b s^2 + c s)
K_PAR_C_SER_B = ([C * B, K * B, K * C], [B, C, 0.0])
# k || (ks series (c || b)): Y = k/s + ks (b s + c)/(b s^2 + c s + ks)
#   = [k (b s^2 + c s + ks) + ks s (b s + c)] / [s (b s^2 + c s + ks)]
K_PAR_KS_SER_CB = (
    [K * B + KS * B, K * C + KS * C, K * KS],
    [B, C, KS, 0.0],
)
DAMPER = ([C], [1.0])
# k series b (lossless): Y = 1/(s/k + 1/(b s)) = k b s/(b s^2 + k), poles at +-j sqrt(k/b)
K_SER_B = ([K * B, 0.0], [B, 0.0, K])

PASSIVE = {
    "k||c": K_PAR_C,
    "k||c||b": K_PAR_C_PAR_B,
    "k||(c series b)": K_PAR_C_SER_B,
    "k||(ks series (c||b))": K_PAR_KS_SER_CB,
    "damper": DAMPER,
    "k series b (lossless)": K_SER_B,
    "inerter": ([B, 0.0], [1.0]),
    "spring": ([K], [1.0, 0.0]),
    "subtle PR": SUBTLE_OK,
    "subtle PR, physical units": physical(*SUBTLE_OK),
    "boundary PR": BOUNDARY,
    "boundary PR, physical units": physical(*BOUNDARY),
}


def test_hand_derived_admittances_match_element_sums():
    """The polynomial forms above equal the element-wise admittances."""
    w = np.array([0.3, 2.0, 17.0, 400.0])
    s = 1j * w

    def ev(tf):
        return np.polyval(tf[0], s) / np.polyval(tf[1], s)

    np.testing.assert_allclose(ev(K_PAR_C), K / s + C)
    np.testing.assert_allclose(ev(K_PAR_C_PAR_B), B * s + C + K / s)
    np.testing.assert_allclose(ev(K_PAR_C_SER_B), K / s + 1 / (1 / C + 1 / (B * s)))
    np.testing.assert_allclose(ev(K_PAR_KS_SER_CB), K / s + 1 / (s / KS + 1 / (B * s + C)))
    np.testing.assert_allclose(ev(K_SER_B), 1 / (s / K + 1 / (B * s)))


def test_subtle_examples_really_are_what_they_claim():
    w = np.logspace(-3, 3, 200_001)
    assert re_y(*SUBTLE_BAD, w).min() < -0.17
    assert re_y(*SUBTLE_BAD, math.sqrt(2.0)) == pytest.approx(-1.6 / 9.0)
    assert re_y(*SUBTLE_OK, w).min() > 0.1
    assert re_y(*BOUNDARY, w).min() >= -1e-12
    assert re_y(*BOUNDARY, math.sqrt(2.0)) == pytest.approx(0.0, abs=1e-12)
    for num, den in (SUBTLE_BAD, SUBTLE_OK, BOUNDARY):
        assert np.all(np.roots(num).real < 0) and np.all(np.roots(den).real < 0)


# Passive verdicts --------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(PASSIVE))
def test_passive_networks(name):
    report = check_positive_real(*PASSIVE[name])
    assert isinstance(report, PassivityReport)
    assert report.passive, report.reason
    assert report.reason.startswith("Y(s) is positive-real")
    assert "KYP certificate holds" in report.reason
    assert report.certificate
    assert report.min_real_part >= -1e-9 * C
    assert report.at_frequency >= 0


@pytest.mark.parametrize(
    "name", ["k||(c series b)", "k||(ks series (c||b))", "subtle PR", "boundary PR"]
)
def test_passive_with_dynamic_proper_part_uses_an_sdp(name):
    report = check_positive_real(*PASSIVE[name])
    assert report.certificate.startswith("KYP LMI feasible (CLARABEL)")
    assert "P min eigenvalue" in report.certificate


@pytest.mark.parametrize("name", ["k||c", "k||c||b", "damper", "k series b (lossless)"])
def test_constant_proper_part_needs_no_sdp(name):
    report = check_positive_real(*PASSIVE[name])
    assert "no SDP needed" in report.certificate


def test_damper_report_values():
    report = check_positive_real(*DAMPER)
    assert report.min_real_part == pytest.approx(C)
    assert "5.2e+04 N s/m" in report.certificate


def test_lossless_spring_inerter_has_zero_real_part():
    report = check_positive_real(*K_SER_B)
    assert report.passive
    assert report.min_real_part == pytest.approx(0.0, abs=1e-6)


def test_common_factors_are_cancelled():
    num = np.polymul(K_PAR_C[0], [1.0, 7.0])
    den = np.polymul(K_PAR_C[1], [1.0, 7.0])
    report = check_positive_real(num, den)
    assert report.passive
    assert "cancelling 1 common pole-zero pair" in report.reason


def test_cancelled_right_half_plane_pair_is_not_held_against_y():
    # (s - 2)(s + 1) / ((s - 2)(s + 3)) = (s + 1)/(s + 3), which is PR.
    report = check_positive_real(np.polymul([1, -2], [1, 1]), np.polymul([1, -2], [1, 3]))
    assert report.passive, report.reason


def test_repeated_common_factor_is_cancelled():
    sq = np.poly([-1.0, -1.0])
    report = check_positive_real(np.polymul(sq, [1, 3]), np.polymul(sq, [1, 5]))
    assert report.passive, report.reason
    assert "cancelling 2 common pole-zero pairs" in report.reason


def test_rounding_level_constant_term_is_a_root_at_zero():
    # (c b s^2 + k b s + e)/(b s^2 + c s) with e = -1e-9 rounding noise: the numerator then
    # has a root at about +6e-19 rad/s, which read literally is a right half-plane zero.
    # Taken as s = 0 it cancels the pole at 0, leaving b (c s + k)/(b s + c), which is PR.
    num = [C * B, K * B, -1e-9]
    den = [B, C, 0.0]
    assert np.roots(num).real.max() > 0
    report = check_positive_real(num, den)
    assert report.passive, report.reason
    assert "rounding-level root" in report.reason
    assert "right half-plane" not in report.reason


def test_leading_zeros_are_stripped():
    report = check_positive_real([0.0, 0.0, C, K], [0.0, 1.0, 0.0])
    assert report.passive
    assert report.min_real_part == pytest.approx(C)


def test_zero_admittance_is_trivially_passive():
    report = check_positive_real([0.0], [1.0, 2.0])
    assert report.passive
    assert "identically zero" in report.reason


@pytest.mark.parametrize("seed", range(3))
def test_random_positive_networks_are_passive(seed):
    """Random series/parallel networks of positive k, c, b are always PR."""
    rng = np.random.default_rng(seed)

    def element():
        v = 10 ** rng.uniform(3, 6)
        return [([v], [1.0, 0.0]), ([v], [1.0]), ([v, 0.0], [1.0])][rng.integers(3)]

    def parallel(a, b):
        return np.polyadd(np.polymul(a[0], b[1]), np.polymul(b[0], a[1])), np.polymul(a[1], b[1])

    def series(a, b):
        num = np.polymul(a[0], b[0])
        return num, np.polyadd(np.polymul(a[0], b[1]), np.polymul(b[0], a[1]))

    for _ in range(10):
        net = element()
        for _ in range(rng.integers(1, 4)):
            net = (parallel if rng.random() < 0.5 else series)(net, element())
        report = check_positive_real(*net)
        assert report.passive, (net, report.reason)
        assert "disagree" not in report.reason


# Non-passive verdicts ------------------------------------------------------------------------

NOT_PASSIVE = {
    "negative damper": (([-C], [1.0]), ["negative real part"]),
    "(s-1)/(s+1)": (([1.0, -1.0], [1.0, 1.0]), ["zero in the right half-plane", "s = 1 rad/s"]),
    "1/(s^2+s+1)": (([1.0], [1.0, 1.0, 1.0]), ["relative degree", "is 2"]),
    "s^2+s+1": (([1.0, 1.0, 1.0], [1.0]), ["relative degree", "is -2"]),
    "(s+1)/(s-1)": (([1.0, 1.0], [1.0, -1.0]), ["pole in the right half-plane", "s = 1 rad/s"]),
    "1/s^2": (([1.0], [1.0, 0.0, 0.0]), ["relative degree", "pole at s = 0 has multiplicity 2"]),
    "(c s^2 + k s + k)/s^2": (([C, K, K], [1.0, 0.0, 0.0]), ["pole at s = 0 has multiplicity 2"]),
    "-k/s + c": (
        ([C, -K], [1.0, 0.0]),
        ["residue", "static stiffness", "-2.55e+05 N/m", "zero in the right half-plane"],
    ),
    "negative inerter": (([-B, C], [1.0]), ["residue at infinity", "-6.67e+03 kg"]),
    "negative high-frequency spring": (([-K], [1.0, C / B]), ["zero at infinity", "residue"]),
    "c - (k series b)": (
        (np.polyadd(np.polymul([C], [B, 0.0, K]), [-K * B, 0.0]), [B, 0.0, K]),
        ["imaginary-axis pole pair", "residue", "must be real and positive"],
    ),
    "complex residue on the axis": (
        ([1.0, 2.0], [1.0, 0.0, 1.0]),
        ["imaginary-axis pole pair at s = ±1j rad/s", "residue 0.5 - 1j"],
    ),
    "double imaginary-axis pole": (
        (np.poly([-1.0, -1.0, -1.0]), np.polymul([1.0, 0.0, 1.0], [1.0, 0.0, 1.0])),
        ["imaginary-axis pole pair", "multiplicity 2"],
    ),
    "subtle": (SUBTLE_BAD, ["negative real part", "KYP LMI is infeasible"]),
    "subtle, physical units": (physical(*SUBTLE_BAD), ["negative real part", "KYP LMI"]),
}


@pytest.mark.parametrize("name", list(NOT_PASSIVE))
def test_not_passive(name):
    (num, den), words = NOT_PASSIVE[name]
    report = check_positive_real(num, den)
    assert not report.passive, report.reason
    assert report.reason.startswith("Y(s) is not positive-real")
    for word in words:
        assert word in report.reason, (word, report.reason)


def test_structural_failures_stop_before_kyp():
    report = check_positive_real([1.0, 1.0], [1.0, -1.0])
    assert report.certificate == ""
    # (s + 1)/(s - 1) at s = jw has real part (w^2 - 1)/(w^2 + 1), minimum -1 at w = 0.
    assert report.min_real_part == pytest.approx(-1.0)
    assert report.at_frequency == 0.0


def test_negative_damper_values():
    report = check_positive_real([-C], [1.0])
    assert report.min_real_part == pytest.approx(-C)
    assert "D = -5.2e+04 N s/m < 0" in report.certificate


def test_subtle_minimum_matches_brute_force():
    report = check_positive_real(*SUBTLE_BAD)
    w = np.logspace(-2, 2, 400_001)
    re = re_y(*SUBTLE_BAD, w)
    assert report.min_real_part == pytest.approx(re.min(), rel=1e-6)
    assert report.at_frequency == pytest.approx(w[np.argmin(re)], rel=1e-4)
    assert report.certificate.startswith("KYP LMI infeasible (CLARABEL)")


def test_scaling_moves_the_minimum_but_keeps_the_verdict():
    w0 = 20.0
    base = check_positive_real(*SUBTLE_BAD)
    scaled = check_positive_real(*physical(*SUBTLE_BAD, w=w0, gain=C))
    assert not scaled.passive
    assert scaled.at_frequency == pytest.approx(w0 * base.at_frequency, rel=1e-6)
    assert scaled.min_real_part == pytest.approx(C * base.min_real_part, rel=1e-6)


# Input sanity -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("num", "den", "word"),
    [
        ([1.0, math.nan], [1.0], "finite"),
        ([1.0], [math.inf, 1.0], "finite"),
        ([1.0], [0.0, 0.0], "identically zero"),
        ([], [1.0], "empty"),
        ([1.0 + 1.0j], [1.0], "real"),
        ([[1.0, 2.0]], [1.0], "one-dimensional"),
        (["spring"], [1.0], "real numbers"),
    ],
)
def test_bad_input_is_reported_not_raised(num, den, word):
    report = check_positive_real(num, den)
    assert not report.passive
    assert word in report.reason
    assert report.certificate == ""
    assert math.isnan(report.min_real_part)


def test_bad_rtol_is_a_programming_error():
    with pytest.raises(ValueError, match="rtol"):
        check_positive_real([1.0], [1.0], rtol=-1.0)


# Grid / KYP disagreement handling ---------------------------------------------------------------


def test_kyp_verdict_wins_over_the_grid(monkeypatch):
    def infeasible(*args):
        return kyp._KypResult(False, "CLARABEL", 0.5, 1.0, "KYP LMI infeasible (fake)")

    monkeypatch.setattr(passivity, "_kyp_certificate", infeasible)
    report = check_positive_real(*K_PAR_C_SER_B)
    assert not report.passive
    assert "disagree" in report.reason and "KYP verdict is trusted" in report.reason
    assert report.certificate == "KYP LMI infeasible (fake)"


def test_solver_failure_falls_back_to_the_grid(monkeypatch):
    def failed(*args):
        return kyp._KypResult(None, "", math.nan, math.nan, "")

    monkeypatch.setattr(passivity, "_kyp_certificate", failed)
    ok = check_positive_real(*K_PAR_C_SER_B)
    bad = check_positive_real(*SUBTLE_BAD)
    assert ok.passive and bad.passive is False
    assert ok.certificate == "" and bad.certificate == ""
    assert "rests on the frequency grid" in ok.reason
    assert "negative real part" in bad.reason


# KYP certificate on its own ----------------------------------------------------------------------

PROPER_PASSIVE = {
    # Proper parts Y_p of the networks above, in SI units.
    "c series b": ([C * B, 0.0], [B, C]),
    "ks series (c||b)": ([KS * B, KS * C], [B, C, KS]),
    "subtle PR": SUBTLE_OK,
    "boundary PR": BOUNDARY,
    "subtle PR, physical units": physical(*SUBTLE_OK),
}


@pytest.mark.parametrize("name", list(PROPER_PASSIVE))
def test_kyp_certificate_feasible_for_passive_proper_parts(name):
    A, Bm, Cm, D = scipy.signal.tf2ss(*PROPER_PASSIVE[name])
    result = kyp._kyp_certificate(A, Bm, Cm, D)
    assert result.feasible is True, result.certificate
    assert result.solver == "CLARABEL"
    assert result.p_min_eig > 0
    assert result.lmi_max_eig <= kyp._KYP_TOL


@pytest.mark.parametrize("tf", [SUBTLE_BAD, physical(*SUBTLE_BAD)], ids=["unit", "physical"])
def test_kyp_certificate_infeasible_for_subtle_non_passive(tf):
    A, Bm, Cm, D = scipy.signal.tf2ss(*tf)
    result = kyp._kyp_certificate(A, Bm, Cm, D)
    assert result.feasible is False
    assert result.lmi_max_eig > 100 * kyp._KYP_TOL
    assert result.certificate.startswith("KYP LMI infeasible")


def test_kyp_certificate_proves_lmi_on_the_returned_p():
    """Independent check of the feasible case: the frequency-domain identity.

    For any P, v* KYP(P) v = -2 Re Y(jw) with v = [(jwI - A)^-1 B; 1], so the LMI is a
    certificate of Re Y(jw) >= 0.
    """
    A, Bm, Cm, D = scipy.signal.tf2ss(*SUBTLE_OK)
    P = np.array([[2.0, 0.3], [0.3, 1.0]])
    M = kyp._kyp_matrix(P, A, Bm, Cm, float(D[0, 0]))
    for w in (0.1, 1.0, 7.0):
        x = np.linalg.solve(1j * w * np.eye(2) - A, Bm)
        v = np.vstack([x, [[1.0]]])
        lhs = (v.conj().T @ M @ v)[0, 0].real
        assert lhs == pytest.approx(-2 * re_y(*SUBTLE_OK, w))


# Realisations -------------------------------------------------------------------------------


def test_realisation_passive():
    report = realisation_is_positive_real(*scipy.signal.tf2ss(*PROPER_PASSIVE["ks series (c||b)"]))
    assert report.passive, report.reason
    assert report.certificate.startswith("KYP LMI feasible")


def test_realisation_not_passive():
    report = realisation_is_positive_real(*scipy.signal.tf2ss(*SUBTLE_BAD))
    assert not report.passive
    assert "negative real part" in report.reason
    assert report.min_real_part == pytest.approx(check_positive_real(*SUBTLE_BAD).min_real_part)


def test_realisation_lossless_oscillator():
    # s/(s^2 + 1): x1' = x2, x2' = -x1 + u, y = x2.
    report = realisation_is_positive_real([[0.0, 1.0], [-1.0, 0.0]], [0.0, 1.0], [0.0, 1.0], 0.0)
    assert report.passive, report.reason


def test_realisation_unstable():
    report = realisation_is_positive_real([[1.0]], [1.0], [1.0], 1.0)
    assert not report.passive
    assert "right half-plane" in report.reason
    assert report.certificate == ""


def test_realisation_constant_and_bad_shapes():
    assert realisation_is_positive_real(np.zeros((0, 0)), [], [], C).passive
    assert not realisation_is_positive_real(np.zeros((0, 0)), [], [], -C).passive
    bad = realisation_is_positive_real([[1.0, 2.0]], [1.0], [1.0], 0.0)
    assert not bad.passive and "square" in bad.reason
    mimo = realisation_is_positive_real(np.eye(2), np.ones((2, 2)), np.ones((1, 2)), 0.0)
    assert not mimo.passive and "single-input single-output" in mimo.reason
