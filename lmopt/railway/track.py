"""Lateral track alignment irregularity: spectra, synthetic tracks and track files.

Conventions
-----------
* Spatial PSDs are **one-sided** functions of the angular wavenumber
  ``Omega`` (rad/m, ``Omega = 2 pi / wavelength``), in m^2/(rad/m), normalised
  so that the alignment variance is ``sigma^2 = integral_0^inf S(Omega) dOmega``
  (m^2). A spectrum is any callable mapping an array of ``Omega`` to an array
  of ``S`` (:data:`PSDFunction`).
* Temporal PSDs at vehicle speed ``V`` (m/s) are one-sided in ``omega = V Omega``
  (rad/s), in m^2/(rad/s): ``S_t(omega) = S(omega / V) / V``, which keeps the
  variance (:func:`temporal_psd`).
* A PSD per cycle/m (as returned by ``scipy.signal.welch`` with ``fs`` in
  samples/m) is ``G(f) = 2 pi S(2 pi f)``.

Spectra: :func:`erri_b176` (ERRI B176 / ORE low and high levels),
:func:`fra_alignment` (US FRA track classes 1-6), :func:`power_law` and
:class:`TabulatedPSD` (a tabulated spectrum; files are read by
:mod:`lmopt.io.tables`). :func:`rms_from_psd` integrates a spectrum over a band;
:func:`synthesise_track` makes a seeded random track with a given spectrum;
:func:`resample_track` resamples a track (files: :mod:`lmopt.io.tables`),
distance and time.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from lmopt.errors import InputError

__all__ = [
    "ERRI_A",
    "ERRI_OMEGA_C",
    "ERRI_OMEGA_R",
    "FRA_ALIGNMENT_AA_CM2",
    "FRA_K",
    "FRA_OMEGA_C",
    "PSD_COLUMNS",
    "TRACK_COLUMNS",
    "PSDFunction",
    "TabulatedPSD",
    "check_track",
    "erri_b176",
    "fra_alignment",
    "power_law",
    "resample_track",
    "rms_from_psd",
    "synthesise_track",
    "temporal_psd",
    "variance_from_psd",
]

PSDFunction = Callable[[np.ndarray], np.ndarray]
"""A one-sided PSD: wavenumber (rad/m) or frequency (rad/s) array -> PSD array."""

ERRI_OMEGA_C: float = 0.8246
"""ERRI B176 corner wavenumber Omega_c, rad/m."""
ERRI_OMEGA_R: float = 0.0206
"""ERRI B176 long-wave corner wavenumber Omega_r, rad/m."""
ERRI_A: dict[str, float] = {"low": 2.119e-7, "high": 6.125e-7}
"""ERRI B176 alignment roughness A per level, m rad (i.e. m^2 rad/m)."""

FRA_OMEGA_C: float = 0.8245
"""FRA critical wavenumber Omega_c, rad/m."""
FRA_K: float = 0.25
"""FRA safety coefficient k (0.25 to 1.0; 0.25 is the value normally used)."""
FRA_ALIGNMENT_AA_CM2: dict[int, float] = {
    1: 3.3634,
    2: 1.2107,
    3: 0.4128,
    4: 0.3027,
    5: 0.0762,
    6: 0.0339,
}
"""FRA alignment roughness A_a per track class, cm^2 rad/m (multiply by 1e-4 for m^2 rad/m).

Values of the six-class table in the ``k A Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2))``
form, as tabulated by Garg and Dukkipati, *Dynamics of Railway Vehicle
Systems* (Academic Press, 1984), after Hamid et al., *Analytical descriptions
of track geometry variations*, DOT/FRA/ORD-83/03 (1983). Transcribed from a
public implementation of that table, not from the book itself.
"""

PSD_COLUMNS: tuple[str, str] = ("wavenumber_rad_per_m", "psd_m2_per_rad_per_m")
"""Column names of a PSD table file (:func:`lmopt.io.tables.spatial_psd_table`)."""
TRACK_COLUMNS: tuple[str, str] = ("distance_m", "alignment_m")
"""Column names of a track file (:mod:`lmopt.io.tables`)."""


def _wavenumbers(Omega: ArrayLike) -> np.ndarray:
    return np.asarray(Omega, dtype=float)


def erri_b176(Omega: ArrayLike, level: str = "low") -> np.ndarray:
    """ERRI B176 lateral alignment spectrum.

    ``S = A Omega_c^2 / ((Omega^2 + Omega_r^2) (Omega^2 + Omega_c^2))`` with
    ``Omega_c = 0.8246``, ``Omega_r = 0.0206`` rad/m and ``A = 2.119e-7``
    (low) or ``6.125e-7`` (high) m rad.

    Parameters
    ----------
    Omega:
        Wavenumber, rad/m (any shape).
    level:
        ``"low"`` or ``"high"``.

    Returns
    -------
    numpy.ndarray
        One-sided PSD, m^2/(rad/m), shape of ``Omega``.

    Raises
    ------
    InputError
        If ``level`` is not ``"low"`` or ``"high"``.
    """
    if level not in ERRI_A:
        raise InputError(f"ERRI B176 level '{level}' is not one of low, high", key="level")
    w2 = _wavenumbers(Omega) ** 2
    A = ERRI_A[level]
    return A * ERRI_OMEGA_C**2 / ((w2 + ERRI_OMEGA_R**2) * (w2 + ERRI_OMEGA_C**2))


def fra_alignment(Omega: ArrayLike, track_class: int) -> np.ndarray:
    """US FRA alignment spectrum of a track class (1 worst to 6 best).

    ``S = k A_a Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2))`` with ``k = 0.25``,
    ``Omega_c = 0.8245`` rad/m and ``A_a`` from :data:`FRA_ALIGNMENT_AA_CM2`
    converted from cm^2 rad/m to m^2 rad/m. Behaves as ``k A_a / Omega^2`` at
    long wavelengths (infinite at ``Omega = 0``: integrate over a band).

    Parameters
    ----------
    Omega:
        Wavenumber, rad/m (any shape; > 0 for a finite value).
    track_class:
        FRA class, an integer 1 to 6.

    Returns
    -------
    numpy.ndarray
        One-sided PSD, m^2/(rad/m), shape of ``Omega``.

    Raises
    ------
    InputError
        If ``track_class`` is not an integer 1 to 6.
    """
    valid = isinstance(track_class, int | np.integer) and not isinstance(track_class, bool)
    if not valid or int(track_class) not in FRA_ALIGNMENT_AA_CM2:
        raise InputError(
            f"FRA track class {track_class!r} is not an integer 1 to 6", key="track_class"
        )
    Aa = FRA_ALIGNMENT_AA_CM2[int(track_class)] * 1e-4  # cm^2 rad/m -> m^2 rad/m
    w2 = _wavenumbers(Omega) ** 2
    with np.errstate(divide="ignore"):
        return FRA_K * Aa * FRA_OMEGA_C**2 / (w2 * (w2 + FRA_OMEGA_C**2))


def power_law(Omega: ArrayLike, A: float, cutoff: float) -> np.ndarray:
    """A ``1/Omega^2`` spectrum with a low-wavenumber cut-off.

    ``S = A / (Omega^2 + cutoff^2)``: ``A / Omega^2`` for ``Omega >> cutoff``,
    flat at ``A / cutoff^2`` below it (a first-order, Ornstein-Uhlenbeck
    shaped spectrum; total variance ``pi A / (2 cutoff)``). ``cutoff = 0``
    gives the pure power law.

    Parameters
    ----------
    Omega:
        Wavenumber, rad/m (any shape).
    A:
        Roughness, m^2 rad/m (> 0).
    cutoff:
        Cut-off wavenumber, rad/m (>= 0).

    Returns
    -------
    numpy.ndarray
        One-sided PSD, m^2/(rad/m), shape of ``Omega``.

    Raises
    ------
    InputError
        If ``A`` is not positive or ``cutoff`` is negative.
    """
    if not (np.isfinite(A) and A > 0):
        raise InputError(f"the roughness must be positive (m^2 rad/m), got {A}", key="A")
    if not (np.isfinite(cutoff) and cutoff >= 0):
        raise InputError(f"the cut-off wavenumber must be >= 0 rad/m, got {cutoff}", key="cutoff")
    w2 = _wavenumbers(Omega) ** 2
    with np.errstate(divide="ignore"):
        return A / (w2 + cutoff**2)


# --------------------------------------------------------------------------- CSV files


@dataclass(frozen=True, eq=False)
class TabulatedPSD:
    """A one-sided spatial PSD from a table, interpolated linearly in log-log.

    Calling it with wavenumbers (rad/m) inside ``[omega_min, omega_max]``
    returns ``S`` in m^2/(rad/m); outside the table it raises
    :class:`~lmopt.errors.InputError` (no extrapolation).

    Attributes
    ----------
    omega:
        Tabulated wavenumbers, rad/m, strictly increasing, > 0.
    psd:
        Tabulated PSD values, m^2/(rad/m), > 0.
    source:
        The file the table came from (for error messages).
    """

    omega: np.ndarray
    psd: np.ndarray
    source: str = ""

    @property
    def omega_min(self) -> float:
        """Lowest tabulated wavenumber, rad/m."""
        return float(self.omega[0])

    @property
    def omega_max(self) -> float:
        """Highest tabulated wavenumber, rad/m."""
        return float(self.omega[-1])

    def __call__(self, Omega: ArrayLike) -> np.ndarray:
        w = _wavenumbers(Omega)
        lo, hi = self.omega_min, self.omega_max
        slack = 1e-12 * hi
        outside = (w < lo - slack) | (w > hi + slack) | ~np.isfinite(w)
        if np.any(outside):
            bad = w[outside].flat[0]
            raise InputError(
                f"wavenumber {bad!r} rad/m is outside the tabulated range [{lo!r}, {hi!r}] rad/m",
                file=self.source or None,
            )
        logw = np.log(np.clip(w, lo, hi))
        return np.exp(np.interp(logw, np.log(self.omega), np.log(self.psd)))


# --------------------------------------------------------------------------- spectra use


def temporal_psd(S_spatial: PSDFunction, V: float) -> PSDFunction:
    """The temporal PSD seen at speed ``V``: ``S_t(omega) = S(omega / V) / V``.

    Parameters
    ----------
    S_spatial:
        One-sided spatial PSD, m^2/(rad/m), of wavenumber in rad/m.
    V:
        Vehicle speed, m/s (> 0).

    Returns
    -------
    callable
        One-sided temporal PSD, m^2/(rad/s), of angular frequency ``omega`` in
        rad/s. ``integral S_t domega`` over ``[V a, V b]`` equals
        ``integral S dOmega`` over ``[a, b]``.

    Raises
    ------
    InputError
        If ``V`` is not a positive finite speed.
    """
    if not (np.isfinite(V) and V > 0):
        raise InputError(f"the speed must be positive (m/s), got {V}", key="V")
    V = float(V)

    def S_t(omega: ArrayLike) -> np.ndarray:
        return np.asarray(S_spatial(np.asarray(omega, dtype=float) / V), dtype=float) / V

    return S_t


def _check_band(omega_min: float, omega_max: float) -> None:
    if not (np.isfinite(omega_min) and omega_min > 0):
        raise InputError(
            f"the band's lower limit must be positive, got {omega_min}", key="omega_min"
        )
    if not (np.isfinite(omega_max) and omega_max > omega_min):
        raise InputError(
            f"the band's upper limit must exceed the lower limit {omega_min}, got {omega_max}",
            key="omega_max",
        )


def variance_from_psd(S: PSDFunction, omega_min: float, omega_max: float, n: int = 2001) -> float:
    """``integral S dOmega`` over ``[omega_min, omega_max]`` (a one-sided PSD).

    Composite Simpson's rule on a logarithmic grid: with ``u = ln Omega`` the
    integral is ``integral S(e^u) e^u du``, sampled at ``n`` equally spaced
    ``u`` (``n`` made odd). The error falls as ``(ln(omega_max/omega_min)/n)^4``:
    about 1e-12 relative for the rational spectra here over three decades with
    the default ``n``.

    Parameters
    ----------
    S:
        One-sided PSD (units U^2 per unit of ``Omega``), vectorised.
    omega_min, omega_max:
        Band limits, in the unit of the PSD's argument (rad/m or rad/s),
        ``0 < omega_min < omega_max``.
    n:
        Number of grid points (>= 3).

    Returns
    -------
    float
        The variance, U^2 (m^2 for an alignment spectrum).

    Raises
    ------
    InputError
        If the band is not ``0 < omega_min < omega_max`` or ``n < 3``.
    """
    _check_band(omega_min, omega_max)
    if n < 3:
        raise InputError(f"at least 3 grid points are needed, got {n}", key="n")
    n = int(n) | 1  # odd
    u = np.linspace(math.log(omega_min), math.log(omega_max), n)
    w = np.exp(u)
    w[0], w[-1] = omega_min, omega_max
    f = np.asarray(S(w), dtype=float) * w
    h = (u[-1] - u[0]) / (n - 1)
    weights = np.ones(n)
    weights[1:-1:2] = 4.0
    weights[2:-1:2] = 2.0
    return float(h / 3.0 * weights @ f)


def rms_from_psd(S: PSDFunction, omega_min: float, omega_max: float, n: int = 2001) -> float:
    """RMS over a band: ``sqrt`` of :func:`variance_from_psd` (m for an alignment spectrum)."""
    return math.sqrt(variance_from_psd(S, omega_min, omega_max, n))


_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(5)


def synthesise_track(
    S_spatial: PSDFunction,
    length_m: float,
    dx_m: float,
    seed: int,
    *,
    omega_min: float,
    omega_max: float,
) -> tuple[np.ndarray, np.ndarray]:
    """A seeded random track whose alignment has the one-sided PSD ``S_spatial`` over a band.

    Sum of cosines at the discrete Fourier wavenumbers of the sample grid,
    with deterministic amplitudes and random phases, evaluated by an inverse
    real FFT::

        y(x_n) = sum_k sqrt(2 P_k) cos(Omega_k x_n + phi_k)

    * ``x_n = n dx`` for ``n = 0 .. N-1``, ``N = floor(length / dx) + 1``;
    * ``Omega_k = k dOmega``, ``dOmega = 2 pi / (N dx)``, ``1 <= k < N/2``;
    * ``P_k`` is the integral of ``S`` over the cell
      ``[Omega_k - dOmega/2, Omega_k + dOmega/2]`` clipped to ``[omega_min,
      omega_max]`` (5-point Gauss-Legendre per cell), zero outside the band;
    * ``phi_k`` uniform on ``[0, 2 pi)``, drawn for every ``k`` from
      ``numpy.random.default_rng(seed)`` (so the result depends only on the
      seed, the grid and the spectrum).

    Because the cosines are orthogonal over the ``N`` samples, the sample mean
    is zero and the sample variance (``ddof = 0``) is exactly
    ``sum_k P_k = integral S dOmega`` over the band, up to the per-cell
    quadrature and rounding (relative 1e-10 or better for smooth spectra,
    about 1e-5 for a :class:`TabulatedPSD`, whose slope kinks at the rows
    fall inside cells); it is not a random quantity. The track is periodic with period ``N dx``.
    With equal amplitudes the ensemble is not Gaussian for small ``N`` but
    tends to Gaussian (central limit) as the number of cosines grows.

    Parameters
    ----------
    S_spatial:
        One-sided spatial PSD, m^2/(rad/m), of wavenumber (rad/m), vectorised.
    length_m:
        Track length, m (> 0).
    dx_m:
        Sample spacing, m (> 0, at most half the length).
    seed:
        Seed of the phase generator.
    omega_min, omega_max:
        Band of wavenumbers, rad/m. Needs ``omega_min >= dOmega / 2`` (the
        track must be at least ``pi / omega_min`` long) and ``omega_max`` at
        most the top of the last cell below the Nyquist wavenumber ``pi / dx``
        (``pi / dx`` for odd ``N``, ``pi / dx - dOmega / 2`` for even ``N``).

    Returns
    -------
    x, y : numpy.ndarray
        Distance (m) and lateral alignment (m), length ``N``.

    Raises
    ------
    InputError
        For a bad length, spacing or band, or a band the grid cannot carry.
    ValueError
        If ``S_spatial`` returns negative or non-finite values in the band.
    """
    if not (np.isfinite(dx_m) and dx_m > 0):
        raise InputError(f"the sample spacing must be positive (m), got {dx_m}", key="dx_m")
    if not (np.isfinite(length_m) and length_m >= 2 * dx_m):
        raise InputError(
            f"the track length must be at least twice the spacing {dx_m} m, got {length_m}",
            key="length_m",
        )
    _check_band(omega_min, omega_max)
    N = math.floor(length_m / dx_m + 1e-9) + 1
    d_omega = 2.0 * math.pi / (N * dx_m)
    K = (N - 1) // 2  # highest k strictly below the Nyquist wavenumber
    top = (K + 0.5) * d_omega
    if omega_min < 0.5 * d_omega * (1 - 1e-12):
        raise InputError(
            f"the band starts at {omega_min} rad/m, below the lowest wavenumber a "
            f"{N * dx_m:g} m periodic track can carry ({0.5 * d_omega:.6g} rad/m); "
            f"make the track at least {math.pi / omega_min:.6g} m long",
            key="omega_min",
        )
    if omega_max > top * (1 + 1e-12):
        raise InputError(
            f"the band ends at {omega_max} rad/m, above {top:.6g} rad/m, the highest "
            f"wavenumber below the Nyquist limit pi/dx = {math.pi / dx_m:.6g} rad/m; "
            "use a finer spacing or a lower limit",
            key="omega_max",
        )
    k = np.arange(1, K + 1)
    lo = np.clip((k - 0.5) * d_omega, omega_min, omega_max)
    hi = np.clip((k + 0.5) * d_omega, omega_min, omega_max)
    inside = hi > lo
    P = np.zeros(K)
    if np.any(inside):
        a, b = lo[inside], hi[inside]
        nodes = 0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * _GAUSS_X[None, :]
        S = np.asarray(S_spatial(nodes.ravel()), dtype=float).reshape(nodes.shape)
        if not np.all(np.isfinite(S)) or np.any(S < 0):
            raise ValueError("the spectrum returned negative or non-finite values in the band")
        P[inside] = 0.5 * (b - a) * (S @ _GAUSS_W)
    rng = np.random.default_rng(seed)
    phi = rng.uniform(0.0, 2.0 * math.pi, size=K)
    Y = np.zeros(N // 2 + 1, dtype=complex)
    Y[1 : K + 1] = 0.5 * N * np.sqrt(2.0 * P) * np.exp(1j * phi)
    y = np.fft.irfft(Y, n=N)
    x = dx_m * np.arange(N)
    return x, y


def resample_track(
    x: ArrayLike, y: ArrayLike, V: float, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """The alignment seen at constant speed, sampled uniformly in time.

    A vehicle starting at ``x[0]`` at ``t = 0`` is at ``x[0] + V t``; the
    alignment there is linearly interpolated from the track samples. Times
    are ``k dt`` up to the end of the track.

    Parameters
    ----------
    x:
        Distance, m, strictly increasing, 1-D.
    y:
        Lateral alignment, m, same length.
    V:
        Speed, m/s (> 0).
    dt:
        Time step, s (> 0).

    Returns
    -------
    t, y_t : numpy.ndarray
        Time (s) and alignment (m).

    Raises
    ------
    InputError
        If ``V`` or ``dt`` is not positive.
    ValueError
        If ``x`` and ``y`` are not a valid track (:func:`check_track`).
    """
    if not (np.isfinite(V) and V > 0):
        raise InputError(f"the speed must be positive (m/s), got {V}", key="V")
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"the time step must be positive (s), got {dt}", key="dt")
    x, y = check_track(x, y)
    duration = (x[-1] - x[0]) / V
    n = math.floor(duration / dt + 1e-9) + 1
    t = dt * np.arange(n)
    return t, np.interp(x[0] + V * t, x, y)


def check_track(x: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """A track profile's distances ``x`` (m) and values ``y`` as float arrays.

    Raises
    ------
    ValueError
        ``x`` and ``y`` are not 1-D arrays of one length (at least 2), hold a
        non-finite value, or ``x`` is not strictly increasing.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.ndim != 1 or y.shape != x.shape or x.size < 2:
        raise ValueError("x and y must be 1-D arrays of the same length (at least 2)")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("x and y must be finite")
    if np.any(np.diff(x) <= 0):
        raise ValueError("the distance x must be strictly increasing")
    return x, y
