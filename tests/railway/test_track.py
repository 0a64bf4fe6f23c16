"""Tests of track spectra, synthetic tracks and track files (lmopt.railway.track)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import welch

from lmopt.errors import InputError
from lmopt.io.tables import read_track_csv, write_track_csv
from lmopt.io.tables import spatial_psd_table as psd_table
from lmopt.railway.track import (
    ERRI_A,
    ERRI_OMEGA_C,
    ERRI_OMEGA_R,
    FRA_ALIGNMENT_AA_CM2,
    TabulatedPSD,
    erri_b176,
    fra_alignment,
    power_law,
    resample_track,
    rms_from_psd,
    synthesise_track,
    temporal_psd,
    variance_from_psd,
)


def erri_low(w):
    return erri_b176(w, "low")


def erri_variance_exact(a: float, b: float, A: float) -> float:
    """Closed form of the ERRI B176 integral over [a, b] (m^2).

    Partial fractions, with r = Omega_r and c = Omega_c:

        1 / ((W^2 + r^2)(W^2 + c^2)) = (1/(W^2 + r^2) - 1/(W^2 + c^2)) / (c^2 - r^2),

    and integral dW / (W^2 + q^2) = atan(W / q) / q, so

        integral_a^b S dW = A c^2 / (c^2 - r^2)
                            * [atan(W/r)/r - atan(W/c)/c]_a^b.
    """
    r, c = ERRI_OMEGA_R, ERRI_OMEGA_C

    def F(w):
        return math.atan(w / r) / r - math.atan(w / c) / c

    return A * c**2 / (c**2 - r**2) * (F(b) - F(a))


# --------------------------------------------------------------------------- spectra


def test_erri_formula_and_levels():
    w = np.array([0.01, 0.1, 1.0, 3.0])
    for level, A in [("low", 2.119e-7), ("high", 6.125e-7)]:
        expected = A * 0.8246**2 / ((w**2 + 0.0206**2) * (w**2 + 0.8246**2))
        np.testing.assert_allclose(erri_b176(w, level), expected, rtol=1e-15)
    assert erri_b176(0.5, "high") / erri_b176(0.5, "low") == pytest.approx(6.125 / 2.119)
    with pytest.raises(InputError) as info:
        erri_b176(1.0, "medium")
    assert info.value.key == "level"


def test_fra_alignment_formula_units_and_classes():
    w = np.array([0.05, 0.8245, 2.0])
    for cls, Aa_cm2 in FRA_ALIGNMENT_AA_CM2.items():
        expected = 0.25 * Aa_cm2 * 1e-4 * 0.8245**2 / (w**2 * (w**2 + 0.8245**2))
        np.testing.assert_allclose(fra_alignment(w, cls), expected, rtol=1e-15)
    # at Omega_c: S = k A_a / (2 Omega_c^2), in m^2/(rad/m)
    assert fra_alignment(0.8245, 6) == pytest.approx(0.25 * 0.0339e-4 / (2 * 0.8245**2))
    # class 1 is the roughest, class 6 the smoothest
    values = [float(fra_alignment(0.3, c)) for c in range(1, 7)]
    assert values == sorted(values, reverse=True)
    for bad in (0, 7, 2.0, True, "3"):
        with pytest.raises(InputError):
            fra_alignment(1.0, bad)


def test_power_law_with_cutoff():
    w = np.array([0.0, 0.01, 1.0, 10.0])
    np.testing.assert_allclose(power_law(w, 1e-7, 0.02), 1e-7 / (w**2 + 0.02**2), rtol=1e-15)
    assert power_law(10.0, 1e-7, 0.0) == pytest.approx(1e-9)
    # total variance pi A / (2 cutoff), tail beyond [1e-6, 1e6] is ~2 A (1e-6 + 1e-6)/cutoff^2.
    var = variance_from_psd(lambda w: power_law(w, 1e-7, 0.02), 1e-6, 1e6, n=20001)
    assert var == pytest.approx(math.pi * 1e-7 / (2 * 0.02), rel=1e-4)
    with pytest.raises(InputError):
        power_law(1.0, -1.0, 0.1)
    with pytest.raises(InputError):
        power_law(1.0, 1.0, -0.1)


# --------------------------------------------------------------------------- integrals


def test_rms_of_erri_low_matches_closed_form():
    exact = erri_variance_exact(0.01, 10.0, ERRI_A["low"])
    assert rms_from_psd(erri_low, 0.01, 10.0) == pytest.approx(math.sqrt(exact), rel=1e-6)
    assert variance_from_psd(erri_low, 0.01, 10.0) == pytest.approx(exact, rel=1e-9)


def test_rms_converges_with_grid():
    exact = erri_variance_exact(0.01, 10.0, ERRI_A["low"])
    errors = [abs(variance_from_psd(erri_low, 0.01, 10.0, n) / exact - 1) for n in (101, 201)]
    assert errors[1] < errors[0] / 10  # Simpson: error ~ h^4


def test_bad_band_and_grid():
    with pytest.raises(InputError):
        rms_from_psd(erri_low, 0.0, 1.0)
    with pytest.raises(InputError):
        rms_from_psd(erri_low, 1.0, 1.0)
    with pytest.raises(InputError):
        rms_from_psd(erri_low, 0.1, 1.0, n=2)


@pytest.mark.parametrize("V", [10.0, 55.5])
def test_temporal_psd_preserves_variance(V):
    S_t = temporal_psd(erri_low, V)
    w = np.array([0.3, 1.0, 30.0])
    np.testing.assert_allclose(S_t(w), erri_low(w / V) / V, rtol=1e-15)
    spatial = variance_from_psd(erri_low, 0.01, 10.0)
    temporal = variance_from_psd(S_t, 0.01 * V, 10.0 * V)
    assert temporal == pytest.approx(spatial, rel=1e-12)
    assert temporal == pytest.approx(erri_variance_exact(0.01, 10.0, ERRI_A["low"]), rel=1e-9)


def test_temporal_psd_bad_speed():
    for V in (0.0, -3.0, float("nan")):
        with pytest.raises(InputError) as info:
            temporal_psd(erri_low, V)
        assert info.value.key == "V"


# --------------------------------------------------------------------------- synthesis

LENGTH, DX, BAND = 5000.0, 0.25, (0.02, 6.0)


@pytest.fixture(scope="module")
def erri_track():
    return synthesise_track(erri_low, LENGTH, DX, 1, omega_min=BAND[0], omega_max=BAND[1])


def test_synthetic_grid(erri_track):
    x, y = erri_track
    assert x.size == y.size == 20001
    assert x[0] == 0.0 and x[-1] == pytest.approx(LENGTH)
    np.testing.assert_allclose(np.diff(x), DX)


def test_synthetic_variance_equals_integrated_psd(erri_track):
    """Equal amplitudes, random phases: the sample variance is not random.

    The cosines sit at the grid's Fourier wavenumbers, so they are orthogonal
    over the N samples and mean(y^2) = sum_k P_k, with P_k the integral of S
    over cell k (5-point Gauss). The cells tile the band exactly, so the only
    error is the per-cell quadrature and rounding: a 1e-9 tolerance.
    """
    _, y = erri_track
    exact = erri_variance_exact(*BAND, ERRI_A["low"])
    assert abs(np.mean(y)) < 1e-12 * np.std(y)
    assert np.var(y) == pytest.approx(exact, rel=1e-9)


def test_synthetic_variance_other_spectra():
    for S in (lambda w: fra_alignment(w, 4), lambda w: power_law(w, 1e-7, 0.05)):
        _, y = synthesise_track(S, 1000.0, 0.5, 7, omega_min=0.05, omega_max=5.0)
        assert np.var(y) == pytest.approx(variance_from_psd(S, 0.05, 5.0), rel=1e-8)


def test_welch_psd_reproduces_target(erri_track):
    """Welch estimate (Hann, 256 m segments, 50 % overlap: ~37 segments).

    welch with fs = 1/dx samples/m returns f in cycles/m and G in m^2/(cycle/m);
    Omega = 2 pi f and S = G / (2 pi). Compared over [0.1, 5] rad/m, more than
    three Welch bins (0.0245 rad/m) inside the band. For a Gaussian process a
    bin's relative standard deviation would be about 1/sqrt(37) = 0.17 (the
    equal-amplitude track fluctuates less); means over 20 adjacent bins (about
    10 independent) then have SD <= 0.17/sqrt(10) = 0.054, and the window's
    smoothing bias of a ~1/Omega^2..1/Omega^4 spectrum is < 3 % above 0.1
    rad/m. Tolerance: 15 % on 20-bin means (about 3 SD by the Gaussian bound
    plus the bias), 3 % on the band's geometric mean ratio.
    """
    _, y = erri_track
    f, G = welch(y, fs=1.0 / DX, nperseg=1024, return_onesided=True, scaling="density")
    Omega, S_w = 2 * np.pi * f, G / (2 * np.pi)
    m = (Omega > 0.1) & (Omega < 5.0)
    ratio = S_w[m] / erri_low(Omega[m])
    groups = ratio[: ratio.size // 20 * 20].reshape(-1, 20).mean(axis=1)
    assert groups.size >= 9
    np.testing.assert_allclose(groups, 1.0, atol=0.15)
    assert np.exp(np.mean(np.log(ratio))) == pytest.approx(1.0, abs=0.03)
    # outside the band the track carries (almost) nothing
    above = Omega > 7.0
    assert np.all(S_w[above] < 1e-3 * erri_low(6.0))


def test_seed_determinism():
    args = (erri_low, 500.0, 0.25)
    _, a = synthesise_track(*args, 11, omega_min=0.1, omega_max=5.0)
    _, b = synthesise_track(*args, 11, omega_min=0.1, omega_max=5.0)
    _, c = synthesise_track(*args, 12, omega_min=0.1, omega_max=5.0)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    assert np.var(c) == pytest.approx(np.var(a), rel=1e-9)  # same variance, other phases


def test_synthesis_rejects_bands_the_grid_cannot_carry():
    with pytest.raises(InputError) as info:  # Nyquist pi/dx = 12.57 rad/m
        synthesise_track(erri_low, 1000.0, 0.25, 0, omega_min=0.1, omega_max=13.0)
    assert info.value.key == "omega_max"
    with pytest.raises(InputError) as info:  # needs length >= pi / omega_min = 314 m
        synthesise_track(erri_low, 200.0, 0.25, 0, omega_min=0.01, omega_max=1.0)
    assert info.value.key == "omega_min"
    with pytest.raises(InputError):
        synthesise_track(erri_low, 100.0, 0.0, 0, omega_min=0.1, omega_max=1.0)
    with pytest.raises(InputError):
        synthesise_track(erri_low, 0.1, 0.25, 0, omega_min=0.1, omega_max=1.0)
    with pytest.raises(InputError):
        synthesise_track(erri_low, 1000.0, 0.25, 0, omega_min=2.0, omega_max=1.0)
    with pytest.raises(ValueError):
        synthesise_track(lambda w: -w, 1000.0, 0.25, 0, omega_min=0.1, omega_max=1.0)


# --------------------------------------------------------------------------- resampling


def test_resample_linear_track_is_exact():
    x = np.linspace(10.0, 110.0, 401)
    t, yt = resample_track(x, 2.0 * x, V=20.0, dt=0.01)
    assert t[0] == 0.0 and t[-1] == pytest.approx(5.0) and t.size == 501
    np.testing.assert_allclose(yt, 2.0 * (10.0 + 20.0 * t), rtol=1e-13)


def test_resample_preserves_samples_when_steps_match(erri_track):
    x, y = erri_track
    t, yt = resample_track(x, y, V=50.0, dt=DX / 50.0)
    np.testing.assert_allclose(yt, y, rtol=0, atol=1e-12 * np.max(np.abs(y)))
    assert t[-1] == pytest.approx(LENGTH / 50.0)


def test_resample_bad_arguments():
    x = np.arange(5.0)
    with pytest.raises(InputError):
        resample_track(x, x, V=0.0, dt=0.1)
    with pytest.raises(InputError):
        resample_track(x, x, V=1.0, dt=-0.1)
    with pytest.raises(ValueError):
        resample_track(x[::-1], x, V=1.0, dt=0.1)


# --------------------------------------------------------------------------- files


def test_track_csv_round_trip(tmp_path, erri_track):
    x, y = erri_track
    path = tmp_path / "track.csv"
    write_track_csv(path, x, y)
    assert path.read_text().splitlines()[0] == "distance_m,alignment_m"
    x2, y2 = read_track_csv(path)
    np.testing.assert_array_equal(x2, x)
    np.testing.assert_array_equal(y2, y)


def test_write_track_rejects_bad_arrays(tmp_path):
    with pytest.raises(ValueError):
        write_track_csv(tmp_path / "t.csv", [0.0, 0.0], [1.0, 2.0])
    with pytest.raises(ValueError):
        write_track_csv(tmp_path / "t.csv", [0.0, 1.0], [1.0])


BAD_TRACKS = {
    "0,1\n1,2\n": "line 1",  # no header
    "distance,alignment\n0,1\n1,2\n": "line 1",  # wrong columns
    "distance_m,alignment_m\n0,1\n1,2,3\n": "line 3",
    "distance_m,alignment_m\n0,1\n1,abc\n": "line 3",
    "distance_m,alignment_m\n0,1\n1,nan\n": "line 3",
    "distance_m,alignment_m\n0,1\n1,2\n1,3\n": "line 4",  # repeated distance
    "distance_m,alignment_m\n0,1\n2,2\n\n1,3\n": "line 5",  # decreasing, after a blank line
    "distance_m,alignment_m\n0,1\n": "two data rows",
    "": "empty",
}


@pytest.mark.parametrize(("text", "where"), list(BAD_TRACKS.items()))
def test_bad_track_files_name_file_and_line(tmp_path, text, where):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_track_csv(path)
    assert info.value.file == str(path)
    assert where in info.value.message


def test_missing_track_file(tmp_path):
    with pytest.raises(InputError) as info:
        read_track_csv(tmp_path / "nope.csv")
    assert "does not exist" in info.value.message
    assert info.value.file == str(tmp_path / "nope.csv")


def test_psd_table_log_log_interpolation(tmp_path):
    w = np.array([0.01, 0.1, 1.0, 10.0])
    S = 3e-7 / w**2
    path = tmp_path / "psd.csv"
    body = "\n".join(f"{a!r},{b!r}" for a, b in zip(w.tolist(), S.tolist(), strict=True))
    path.write_text("# measured\nwavenumber_rad_per_m,psd_m2_per_rad_per_m\n" + body + "\n")
    table = psd_table(path)
    assert isinstance(table, TabulatedPSD)
    assert (table.omega_min, table.omega_max) == (0.01, 10.0)
    probe = np.array([0.01, 0.0316, 0.5, 7.0, 10.0])
    np.testing.assert_allclose(table(probe), 3e-7 / probe**2, rtol=1e-12)  # power law: exact
    assert variance_from_psd(table, 0.1, 1.0) == pytest.approx(3e-7 * (10 - 1), rel=1e-9)
    # the header is optional
    headless = tmp_path / "headless.csv"
    headless.write_text(body + "\n")
    np.testing.assert_array_equal(psd_table(headless).psd, S)
    # no extrapolation
    with pytest.raises(InputError) as info:
        table(np.array([0.005, 1.0]))
    assert info.value.file == str(path)


def piecewise_power_law_integral(w, S, a, b):
    """Exact integral over [a, b] of the log-log interpolant of (w, S)."""
    total = 0.0
    for i in range(len(w) - 1):
        lo, hi = max(a, w[i]), min(b, w[i + 1])
        if hi > lo:
            p = math.log(S[i + 1] / S[i]) / math.log(w[i + 1] / w[i])
            total += S[i] * w[i] ** -p * (hi ** (p + 1) - lo ** (p + 1)) / (p + 1)
    return total


def test_psd_table_feeds_synthesis(tmp_path):
    w = np.logspace(-2, 1, 30)
    S = erri_low(w)
    path = tmp_path / "erri.csv"
    path.write_text("\n".join(f"{a!r},{b!r}" for a, b in zip(w.tolist(), S.tolist(), strict=True)))
    table = psd_table(path)
    exact = piecewise_power_law_integral(w, S, 0.02, 6.0)
    # The interpolant has slope kinks at the rows: Simpson on the log grid and the
    # per-cell Gauss rule of the synthesis are then O(h^2) there, ~1e-7 and ~1e-5.
    assert variance_from_psd(table, 0.02, 6.0) == pytest.approx(exact, rel=1e-6)
    _, y = synthesise_track(table, 2000.0, 0.25, 5, omega_min=0.02, omega_max=6.0)
    assert np.var(y) == pytest.approx(exact, rel=1e-4)
    # 30 log-spaced points: the interpolated ERRI spectrum is within 2 % in variance
    assert exact == pytest.approx(erri_variance_exact(0.02, 6.0, ERRI_A["low"]), rel=0.02)


BAD_TABLES = {
    "wavenumber_rad_per_m,psd_m2_per_rad_per_m\n0.1,1e-6\n0.05,1e-7\n": "line 3",  # decreasing
    "0.1,1e-6\n1.0,-1e-7\n": "line 2",  # negative
    "0.1,1e-6\n1.0,0\n": "line 2",  # zero: no logarithm
    "0.1,1e-6\n1.0,nan\n": "line 2",
    "0.0,1e-6\n1.0,1e-7\n": "line 1",  # zero wavenumber
    "frequency_hz,psd\n0.1,1e-6\n1.0,1e-7\n": "line 1",  # wrong columns
    "0.1,1e-6,3\n1.0,1e-7\n": "line 1",
    "0.1,1e-6\n": "two data rows",
}


@pytest.mark.parametrize(("text", "where"), list(BAD_TABLES.items()))
def test_bad_psd_tables(tmp_path, text, where):
    path = tmp_path / "bad_psd.csv"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        psd_table(path)
    assert info.value.file == str(path)
    assert where in info.value.message


def test_missing_psd_table(tmp_path):
    with pytest.raises(InputError) as info:
        psd_table(tmp_path / "absent.csv")
    assert info.value.file == str(tmp_path / "absent.csv")
