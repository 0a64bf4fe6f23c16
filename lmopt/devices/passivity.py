"""Positive-real (passivity) certificates for device admittances.

A device's admittance ``Y(s)`` is force over relative velocity (N s/m). A network of
positive springs (``k/s``), dampers (``c``) and inerters (``b s``) is passive, i.e. its
admittance is *positive-real* (PR): analytic in Re s > 0 with Re Y(s) >= 0 there. When a
user gives ``Y`` directly as polynomial coefficients, :func:`check_positive_real` decides
whether it is PR and says why not. It returns a :class:`PassivityReport`; it never raises
for bad user input, so the caller decides whether to raise :class:`lmopt.errors.InputError`.

The test runs in five steps; the first one that fails gives the reason:

1. input sanity (real, finite, denominator not zero); leading zeros are stripped and
   numerically coinciding pole/zero pairs are cancelled;
2. relative degree at most one, with a positive residue at infinity;
3. poles and zeros in the closed left half-plane, those on the imaginary axis simple with
   real positive residues;
4. Re Y(jw) >= 0 on a dense logarithmic frequency grid;
5. a Kalman-Yakubovich-Popov (KYP) certificate, solved as a semidefinite programme with
   cvxpy, for the part of ``Y`` left after removing the lossless (imaginary-axis) terms.

Steps 2 and 3 are reported together, so one reason may name several problems. When the
grid (step 4) and KYP (step 5) disagree, the KYP verdict is kept and the reason says so.

All work is done on a normalised copy of ``Y``: ``s = w0 * sigma`` with ``w0`` the geometric
mean of the pole and zero magnitudes (rad/s), and ``Y = g * Ys`` with ``g > 0`` chosen so that
numerator and denominator of ``Ys`` have unit coefficient norm. Both scalings preserve
positive-realness. Numbers in reasons and in the report are converted back to SI units.

Tolerances (all relative, so independent of units):

* ``_ROOT_RTOL = 1e-6``: a pole and a zero cancel when ``|p - z| <= 1e-6 max(|p|, |z|)``;
  a root is on the imaginary axis when ``|Re p| <= 1e-6 |p|`` (except a simple one with
  Re p < 0 and a non-real residue: a lightly damped mode, left to steps 4 and 5); two
  imaginary-axis roots coincide (multiple root) under the same test.
* ``_TINY_ROOT_RTOL = 1e-12``: a real root smaller than 1e-12 x the largest root magnitude is
  rounding noise in a constant term and is taken as exactly s = 0.
* ``_RESIDUE_RTOL = 1e-6``: an imaginary-axis residue is real when
  ``|Im r| <= 1e-6 |r|``.
* ``rtol`` (argument, default ``1e-9``): the grid accepts ``Re Y(jw) >= -rtol * max |Y(jw)|``.
* ``_KYP_TOL = 1e-6``: the KYP matrix inequality is accepted when its largest eigenvalue at
  the solver's ``P`` is ``<= 1e-6`` (normalised units, where ``|Y| ~ 1``), with
  ``P >= _KYP_P_MIN I = 1e-6 I`` in the normalised, balanced coordinates.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import reduce

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.signal

from lmopt.devices.kyp import (
    _as_realisation,
    _BadInputError,
    _constant_certificate,
    _is_minimal,
    _kyp_certificate,
    _KypResult,
    _realisation_response,
)
from lmopt.devices.polynomials import (
    cancel_common_factors,
    frequency_scale,
    nonzero_roots,
    snap_tiny_roots,
    trailing_zeros,
    trim,
)
from lmopt.formatting import format_complex

__all__ = ["PassivityReport", "check_positive_real", "realisation_is_positive_real"]

_ROOT_RTOL = 1e-6
_RESIDUE_RTOL = 1e-6
_TINY_ROOT_RTOL = 1e-12
_DECOMPOSITION_RTOL = 1e-6
_GRID_DECADES_BEYOND = 3.0
_GRID_POINTS_PER_DECADE = 200

_PR_SUMMARY = (
    "all poles and zeros are in the closed left half-plane, imaginary-axis poles and zeros "
    "are simple with positive residues"
)


@dataclass(frozen=True)
class PassivityReport:
    """Outcome of a positive-real test.

    Attributes
    ----------
    passive:
        True when the admittance is positive-real (passive).
    reason:
        One sentence saying why it is, or is not, positive-real.
    min_real_part:
        Minimum of Re Y(jw) over the frequency grid, N s/m (``nan`` if not evaluated).
    at_frequency:
        Angular frequency w where that minimum occurs, rad/s (``0`` for the static limit,
        ``inf`` for the high-frequency limit, ``nan`` if not evaluated).
    certificate:
        The KYP certificate, e.g. ``"KYP LMI feasible (CLARABEL), P min eigenvalue 3.2e-03
        ..."``, or ``""`` if the test stopped before step 5.
    """

    passive: bool
    reason: str
    min_real_part: float
    at_frequency: float
    certificate: str


# --------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------


def check_positive_real(
    num: Sequence[float] | np.ndarray,
    den: Sequence[float] | np.ndarray,
    *,
    rtol: float = 1e-9,
) -> PassivityReport:
    """Decide whether the admittance ``Y(s) = num(s) / den(s)`` is positive-real.

    Parameters
    ----------
    num, den:
        Real polynomial coefficients of Y(s), highest power first (the
        :func:`numpy.polyval` convention), so that Y is in N s/m when s is in rad/s.
        Leading zeros are ignored and common factors need not be cancelled.
    rtol:
        Relative tolerance of the frequency-grid test: Re Y(jw) >= -rtol * max |Y(jw)|
        over the grid counts as non-negative.

    Returns
    -------
    PassivityReport
        The verdict, a one-sentence reason, the minimum of Re Y(jw) on the grid (N s/m) and
        where it occurs (rad/s), and the KYP certificate (``""`` if not reached).

    Raises
    ------
    ValueError
        If ``rtol`` is negative or not finite (a programming error, not user input).
    """
    _check_rtol(rtol)
    try:
        num0 = trim(_as_coefficients(num, "num"))
        den0 = trim(_as_coefficients(den, "den"))
    except _BadInputError as exc:
        return PassivityReport(False, str(exc), math.nan, math.nan, "")
    if not np.any(den0):
        return PassivityReport(
            False,
            "The denominator den is identically zero, so Y(s) = num/den is undefined.",
            math.nan,
            math.nan,
            "",
        )
    if not np.any(num0):
        return PassivityReport(
            True,
            "Y(s) is identically zero (no device), which is trivially positive-real.",
            0.0,
            0.0,
            "Y = 0",
        )

    num1, den1, n_snapped, n_cancelled = num0, den0, 0, 0
    for _ in range(2):  # cancellation can expose a rounding-level root, so repeat once
        num1, den1, snapped = snap_tiny_roots(num1, den1, _TINY_ROOT_RTOL)
        num1, den1, cancelled = cancel_common_factors(num1, den1, _ROOT_RTOL)
        n_snapped, n_cancelled = n_snapped + snapped, n_cancelled + cancelled
    tf = _ScaledTf.from_coefficients(num1, den1)
    notes = []
    if n_snapped:
        plural = "s" if n_snapped != 1 else ""
        notes.append(f"taking {n_snapped} rounding-level root{plural} as s = 0")
    if n_cancelled:
        plural = "s" if n_cancelled != 1 else ""
        notes.append(f"cancelling {n_cancelled} common pole-zero pair{plural}")
    note = f" (after {' and '.join(notes)})" if notes else ""

    problems = _structural_problems(tf)
    if problems:
        min_re, at_w = _grid_minimum_full(tf)
        return PassivityReport(
            False,
            "Y(s) is not positive-real: " + "; ".join(problems) + note + ".",
            min_re,
            at_w,
            "",
        )

    parts = _split_lossless(tf)
    min_re, at_w, grid_ok, grid_tol = _grid_test(tf, parts, rtol)
    grid_text = f"min Re Y(jw) = {min_re:.3g} N s/m at w = {at_w:.3g} rad/s"

    if parts.num_p is None:
        kyp = _KypResult(None, "", math.nan, math.nan, "")
        kyp_error = "the partial-fraction split of the imaginary-axis poles was inaccurate"
    elif parts.den_p.size == 1:
        kyp = _constant_certificate(float(parts.num_p[-1] / parts.den_p[0]), tf.g, rtol)
        kyp_error = ""
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", scipy.signal.BadCoefficients)
            A, B, C, D = scipy.signal.tf2ss(parts.num_p, parts.den_p)
        eig = np.linalg.eigvals(A)
        if np.any(eig.real > _ROOT_RTOL * np.abs(eig)):  # cannot happen after steps 2-3
            kyp = _KypResult(None, "", math.nan, math.nan, "")
            kyp_error = "the proper remainder Y_p(s) has a right half-plane pole"
        else:
            kyp = _kyp_certificate(A, B, C, D)
            kyp_error = "no solver returned a usable solution"

    reason = _combine_verdicts(grid_ok, grid_text, grid_tol * tf.g, kyp, kyp_error, note)
    passive = grid_ok if kyp.feasible is None else kyp.feasible
    return PassivityReport(passive, reason, min_re, at_w, kyp.certificate)


def realisation_is_positive_real(
    A: np.ndarray | Sequence[Sequence[float]],
    B: np.ndarray | Sequence[float],
    C: np.ndarray | Sequence[float],
    D: float | np.ndarray,
    *,
    rtol: float = 1e-9,
) -> PassivityReport:
    """KYP positive-real test of a SISO realisation ``Y(s) = C (sI - A)^-1 B + D``.

    The same KYP semidefinite programme as step 5 of :func:`check_positive_real` is solved
    on the given realisation (after frequency/magnitude normalisation and diagonal
    balancing, which do not change Y). The realisation should be minimal: for a
    non-minimal one an infeasible LMI does not prove that Y is not positive-real, and the
    reason says so.

    Parameters
    ----------
    A:
        State matrix, shape (n, n), 1/s.
    B:
        Input matrix, shape (n, 1) or (n,).
    C:
        Output matrix, shape (1, n) or (n,).
    D:
        Feedthrough, a scalar or shape (1, 1), N s/m. B and C are in any units whose
        product with (sI - A)^-1 gives N s/m.
    rtol:
        Relative tolerance of the frequency-grid test, as in :func:`check_positive_real`.

    Returns
    -------
    PassivityReport
        The verdict (from the KYP test when it was solved), reason, minimum of Re Y(jw)
        over the grid (N s/m) and where it occurs (rad/s), and the certificate.

    Raises
    ------
    ValueError
        If ``rtol`` is negative or not finite.
    """
    _check_rtol(rtol)
    try:
        A, B, C, D = _as_realisation(A, B, C, D)
    except _BadInputError as exc:
        return PassivityReport(False, str(exc), math.nan, math.nan, "")
    n = A.shape[0]
    eig = np.linalg.eigvals(A) if n else np.zeros(0, complex)

    def y_of(w: np.ndarray) -> np.ndarray:
        return _realisation_response(A, B, C, D, w)

    mags = np.abs(eig[eig != 0])
    avoid = np.abs(eig[np.abs(eig.real) <= _ROOT_RTOL * np.abs(eig)])
    w_grid = _frequency_grid(mags, np.concatenate([mags, np.abs(eig.imag)]), avoid)
    with np.errstate(all="ignore"):
        y_abs = np.abs(y_of(w_grid))
    finite_abs = y_abs[np.isfinite(y_abs)]
    scale = float(finite_abs.max()) if finite_abs.size else abs(D)
    specials = [(0.0, float(y_of(np.array([0.0]))[0].real))] if np.all(eig != 0) else []
    specials.append((math.inf, D))
    min_re, at_w = _grid_minimum(lambda w: y_of(w).real, w_grid, specials, avoid)
    grid_tol = rtol * scale
    grid_ok = bool(min_re >= -grid_tol)
    grid_text = f"min Re Y(jw) = {min_re:.3g} N s/m at w = {at_w:.3g} rad/s"

    unstable = eig[eig.real > _ROOT_RTOL * np.abs(eig)]
    if unstable.size:
        return PassivityReport(
            False,
            f"A has an eigenvalue in the right half-plane at s = {_fmt_root(unstable[0])} "
            "rad/s, so no P > 0 satisfies the KYP inequality and the realisation is not "
            "positive-real (if that mode is uncontrollable or unobservable, remove it first).",
            min_re,
            at_w,
            "",
        )
    if n == 0:
        kyp = _constant_certificate(D, 1.0, rtol)
    else:
        kyp = _kyp_certificate(A, B, C, D)
    note = ""
    if kyp.feasible is False and not _is_minimal(A, B, C):
        note = (
            " (the realisation is not minimal, so this infeasibility may come from "
            "uncontrollable or unobservable modes rather than from Y itself)"
        )
    reason = _combine_verdicts(
        grid_ok,
        grid_text,
        grid_tol,
        kyp,
        "no solver returned a usable solution",
        note,
        summary="A has no eigenvalue in the open right half-plane",
        no_rhp="A has no eigenvalue in the open right half-plane",
    )
    passive = grid_ok if kyp.feasible is None else kyp.feasible
    return PassivityReport(passive, reason, min_re, at_w, kyp.certificate)


# --------------------------------------------------------------------------------------
# Step 1: input sanity, cancellation and normalisation
# --------------------------------------------------------------------------------------


def _check_rtol(rtol: float) -> None:
    if not (isinstance(rtol, int | float) and math.isfinite(rtol) and rtol >= 0):
        raise ValueError(f"rtol must be a finite non-negative number, got {rtol!r}")


def _as_coefficients(x: object, name: str) -> np.ndarray:
    """Real, finite, one-dimensional float coefficients, or :class:`_BadInputError`."""
    try:
        arr = np.atleast_1d(np.asarray(x))
    except (TypeError, ValueError) as exc:
        msg = f"The coefficients {name} must be a sequence of real numbers."
        raise _BadInputError(msg) from exc
    if arr.ndim != 1:
        raise _BadInputError(
            f"The coefficients {name} must be a one-dimensional sequence, got shape {arr.shape}."
        )
    if arr.size == 0:
        raise _BadInputError(f"The coefficients {name} are empty; give at least one number.")
    if np.iscomplexobj(arr):
        if np.any(arr.imag != 0):
            raise _BadInputError(f"The coefficients {name} must be real, got complex values.")
        arr = arr.real
    try:
        arr = arr.astype(float)
    except (TypeError, ValueError) as exc:
        raise _BadInputError(f"The coefficients {name} must be real numbers.") from exc
    if not np.all(np.isfinite(arr)):
        raise _BadInputError(f"The coefficients {name} must be finite, got {arr.tolist()}.")
    return arr


@dataclass(frozen=True)
class _ScaledTf:
    """``Y(s) = g * num(s / w0) / den(s / w0)`` with unit-norm num, den and den[0] > 0."""

    num: np.ndarray
    den: np.ndarray
    w0: float
    g: float

    @classmethod
    def from_coefficients(cls, num: np.ndarray, den: np.ndarray) -> _ScaledTf:
        mags = np.abs(np.concatenate([nonzero_roots(num), nonzero_roots(den)]))
        w0 = float(np.exp(np.mean(np.log(mags)))) if mags.size else 1.0
        ns, ds = frequency_scale(num, w0), frequency_scale(den, w0)
        nn, nd = float(np.linalg.norm(ns)), float(np.linalg.norm(ds))
        sign = 1.0 if ds[0] > 0 else -1.0
        return cls(sign * ns / nn, sign * ds / nd, w0, nn / nd)

    @property
    def relative_degree(self) -> int:
        """deg den - deg num."""
        return self.den.size - self.num.size

    def __call__(self, w: np.ndarray) -> np.ndarray:
        """Ys(j w) for normalised frequencies w."""
        s = 1j * w
        with np.errstate(all="ignore"):
            return np.polyval(self.num, s) / np.polyval(self.den, s)


# --------------------------------------------------------------------------------------
# Steps 2 and 3: relative degree, poles, zeros, residues
# --------------------------------------------------------------------------------------


def _fmt_root(p: complex) -> str:
    if p.imag == 0:
        return f"{p.real:.4g}"
    return f"{p.real:.4g} ± {abs(p.imag):.4g}j"


@dataclass(frozen=True)
class _AxisRoots:
    """Roots of one polynomial classified against the imaginary axis (normalised units)."""

    at_zero: int  # multiplicity of the exact root at s = 0
    rhp: list[complex]  # right half-plane roots with Im >= 0
    axis: list[list[complex]]  # clusters of coinciding imaginary-axis roots with Im > 0


def _classify_roots(bottom: np.ndarray, top: np.ndarray) -> _AxisRoots:
    """Classify the roots of ``bottom`` (poles of ``top/bottom``) against the imaginary axis.

    A root with ``|Re p| <= _ROOT_RTOL |p|`` is taken to be on the axis, except that a simple
    one with Re p < 0 whose residue is not real (a lightly damped mode, which a
    positive-real function may have) is left in the open left half-plane for the frequency
    grid and the KYP test to judge.
    """
    roots = nonzero_roots(bottom)
    mag = np.abs(roots)
    on_axis = np.abs(roots.real) <= _ROOT_RTOL * mag
    rhp = [complex(r) for r in roots[(roots.real > 0) & ~on_axis] if r.imag >= 0]
    upper = sorted((complex(r) for r in roots[on_axis] if r.imag > 0), key=lambda r: r.imag)
    clusters: list[list[complex]] = []
    for r in upper:
        if clusters and abs(r - clusters[-1][-1]) <= _ROOT_RTOL * abs(r):
            clusters[-1].append(r)
        else:
            clusters.append([r])
    axis = []
    for cluster in clusters:
        if len(cluster) == 1 and cluster[0].real < 0:
            res = _axis_residue(top, bottom, abs(cluster[0]))
            if abs(res.imag) > _RESIDUE_RTOL * abs(res) and res.real > 0:
                continue
        axis.append(cluster)
    return _AxisRoots(trailing_zeros(bottom), rhp, axis)


def _axis_residue(top: np.ndarray, bottom: np.ndarray, w: float) -> complex:
    """Residue of top/bottom at the simple root s = j w of bottom."""
    s = 1j * w
    return complex(np.polyval(top, s) / np.polyval(np.polyder(bottom), s))


def _structural_problems(tf: _ScaledTf) -> list[str]:
    """Steps 2 and 3: every violated necessary condition, as reason fragments (SI units)."""
    problems: list[str] = []
    num, den, w0, g = tf.num, tf.den, tf.w0, tf.g
    rel = tf.relative_degree
    if abs(rel) > 1:
        problems.append(
            f"the relative degree deg(den) - deg(num) is {rel}, but a positive-real function "
            "has at most a simple pole or zero at infinity (relative degree -1, 0 or 1)"
        )
    elif rel == -1 and num[0] / den[0] < 0:
        problems.append(
            "the residue at infinity (inerter-like coefficient lim Y(s)/s) is "
            f"{num[0] / den[0] * g / w0:.3g} kg, but it must be positive"
        )
    elif rel == 1 and num[0] / den[0] < 0:
        problems.append(
            "the zero at infinity has a negative residue: Y(s) ~ k/s at high frequency with "
            f"k = {num[0] / den[0] * g * w0:.3g} N/m, but k must be positive"
        )

    for kind, top, bottom, res_scale, res_unit in (
        ("pole", num, den, g * w0, "N/m"),
        ("zero", den, num, w0 / g, "m/(N s^2) (residue of 1/Y)"),
    ):
        roots = _classify_roots(bottom, top)
        if roots.rhp:
            where = ", ".join(f"s = {_fmt_root(r * w0)}" for r in roots.rhp)
            problems.append(f"{kind} in the right half-plane at {where} rad/s")
        if roots.at_zero > 1:
            problems.append(
                f"the {kind} at s = 0 has multiplicity {roots.at_zero}, but imaginary-axis "
                f"{kind}s of a positive-real function must be simple"
            )
        elif roots.at_zero == 1:
            res = top[-1] / bottom[-2]
            if res <= 0:
                what = "static stiffness lim s Y(s)" if kind == "pole" else "lim s / Y(s)"
                problems.append(
                    f"the {kind} at s = 0 has residue ({what}) {res * res_scale:.3g} "
                    f"{res_unit}, but it must be positive"
                )
        for cluster in roots.axis:
            w = float(np.mean([abs(r) for r in cluster]))
            if len(cluster) > 1:
                problems.append(
                    f"the imaginary-axis {kind} pair at s = ±{w * w0:.4g}j rad/s has "
                    f"multiplicity {len(cluster)}, but it must be simple"
                )
                continue
            r = _axis_residue(top, bottom, w)
            if abs(r.imag) > _RESIDUE_RTOL * abs(r) or r.real <= 0:
                problems.append(
                    f"the imaginary-axis {kind} pair at s = ±{w * w0:.4g}j rad/s has residue "
                    f"{format_complex(r * res_scale, 3, _RESIDUE_RTOL)} {res_unit}, "
                    "but it must be real and positive"
                )
    return problems


# --------------------------------------------------------------------------------------
# Lossless split: Y = b s + k0/s + sum 2 r_i s/(s^2 + w_i^2) + Y_p
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Split:
    """Normalised ``Y_p = num_p / den_p`` (proper, poles in the open LHP) and flags.

    ``num_p`` is None when the partial-fraction remainder was not at rounding level.
    """

    num_p: np.ndarray | None
    den_p: np.ndarray
    pole_at_zero: bool
    pole_at_infinity: bool


def _pad(p: np.ndarray, n: int) -> np.ndarray:
    """``p`` left-padded with zeros to length ``n``."""
    return np.concatenate([np.zeros(n - p.size), p]) if p.size < n else p


def _split_lossless(tf: _ScaledTf) -> _Split:
    """Remove the pole at infinity and the simple imaginary-axis poles from ``Ys``.

    Requires :func:`_structural_problems` to have found nothing.
    """
    num, den = tf.num, tf.den
    nd = den.size - 1
    roots = _classify_roots(den, num)
    factors: list[np.ndarray] = []
    tops: list[np.ndarray] = []
    if roots.at_zero == 1:
        factors.append(np.array([1.0, 0.0]))
        tops.append(np.array([num[-1] / den[-2]]))
    for cluster in roots.axis:
        w = abs(cluster[0])
        factors.append(np.array([1.0, 0.0, w * w]))
        tops.append(np.array([2.0 * _axis_residue(num, den, w).real, 0.0]))
    one = np.array([1.0])
    F = reduce(np.polymul, factors, one)
    G, rem_g = np.polydiv(den, F)
    lossless_num = np.zeros(1)
    for i, top in enumerate(tops):
        others = reduce(np.polymul, [f for j, f in enumerate(factors) if j != i], one)
        lossless_num = np.polyadd(lossless_num, np.polymul(top, others))

    work = num.copy()
    if tf.relative_degree == -1:
        work = (work - (num[0] / den[0]) * np.append(den, 0.0))[1:]
    work = _pad(work, nd + 1) - _pad(np.polymul(lossless_num, G), nd + 1)
    num_p, rem = np.polydiv(work, F)
    num_p = _pad(num_p, G.size)
    if tf.relative_degree == 1:
        num_p[0] = 0.0  # Y and the lossless terms vanish at infinity, so Y_p does too
    scale = max(1.0, float(np.max(np.abs(work))))
    accurate = np.max(np.abs(rem)) <= _DECOMPOSITION_RTOL * scale and np.max(
        np.abs(rem_g)
    ) <= _DECOMPOSITION_RTOL * max(1.0, float(np.max(np.abs(den))))
    return _Split(
        num_p=num_p if accurate else None,
        den_p=G,
        pole_at_zero=roots.at_zero == 1,
        pole_at_infinity=tf.relative_degree == -1,
    )


# --------------------------------------------------------------------------------------
# Step 4: frequency grid
# --------------------------------------------------------------------------------------


def _frequency_grid(
    pole_mags: np.ndarray, extra: np.ndarray, avoid: np.ndarray | None = None
) -> np.ndarray:
    """Log grid from 1e-3 x the smallest to 1e3 x the largest magnitude (at least 1e-3..1e3).

    ``extra`` points are added; points within 1e-4 (relative) of ``avoid`` (imaginary-axis
    pole frequencies, where Y is infinite) are removed.
    """
    mags = pole_mags[np.isfinite(pole_mags) & (pole_mags > 0)]
    lo = min(float(mags.min()) if mags.size else 1.0, 1.0) * 10.0**-_GRID_DECADES_BEYOND
    hi = max(float(mags.max()) if mags.size else 1.0, 1.0) * 10.0**_GRID_DECADES_BEYOND
    n = math.ceil(math.log10(hi / lo) * _GRID_POINTS_PER_DECADE) + 1
    w = np.logspace(math.log10(lo), math.log10(hi), n)
    extra = extra[np.isfinite(extra) & (extra > lo) & (extra < hi)]
    w = np.unique(np.concatenate([w, extra]))
    if avoid is not None and avoid.size:
        near = np.abs(w[:, None] - avoid[None, :]) <= 1e-4 * avoid[None, :]
        w = w[~near.any(axis=1)]
    return w


def _grid_minimum(
    re_of: Callable[[np.ndarray], np.ndarray],
    w: np.ndarray,
    specials: list[tuple[float, float]],
    avoid: np.ndarray | None = None,
) -> tuple[float, float]:
    """Minimum of ``re_of`` over ``w`` (refined locally) and the exact ``specials``.

    ``specials`` are (frequency, value) limits such as w = 0 and w = inf; w = 0 wins ties.
    The local refinement is skipped next to an ``avoid`` frequency (an imaginary-axis pole).
    """
    best_w, best = math.nan, math.inf
    for ws, v in specials:
        if ws == 0.0 and math.isfinite(v):
            best_w, best = 0.0, v
    with np.errstate(all="ignore"):
        re = re_of(w)
    ok = np.flatnonzero(np.isfinite(re))
    if ok.size:
        i = int(ok[np.argmin(re[ok])])
        if re[i] < best:
            best_w, best = float(w[i]), float(re[i])
            lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]

            def f(x: float) -> float:
                with np.errstate(all="ignore"):
                    v = float(re_of(np.array([10.0**x]))[0])
                return v if math.isfinite(v) else math.inf

            blocked = avoid is not None and bool(np.any((avoid >= lo) & (avoid <= hi)))
            if hi > lo and not blocked:
                res = scipy.optimize.minimize_scalar(
                    f,
                    bounds=(math.log10(lo), math.log10(hi)),
                    method="bounded",
                    options={"xatol": 1e-12},
                )
                if res.fun < best:
                    best_w, best = float(10.0**res.x), float(res.fun)
    for ws, v in specials:
        if ws != 0.0 and math.isfinite(v) and v < best:
            best_w, best = ws, v
    return best, best_w


def _tf_grid(tf: _ScaledTf) -> tuple[np.ndarray, np.ndarray]:
    """Frequency grid (normalised units) for ``tf`` and its imaginary-axis pole frequencies."""
    zeros, poles = nonzero_roots(tf.num), nonzero_roots(tf.den)
    roots = np.concatenate([zeros, poles])
    axis = _classify_roots(tf.den, tf.num).axis
    avoid = np.array([abs(r) for cluster in axis for r in cluster])
    grid = _frequency_grid(
        np.abs(roots), np.concatenate([np.abs(roots), np.abs(roots.imag)]), avoid
    )
    return grid, avoid


def _grid_minimum_full(tf: _ScaledTf) -> tuple[float, float]:
    """Grid minimum of Re Y(jw) evaluated directly (used when steps 2-3 failed), SI units."""
    w, avoid = _tf_grid(tf)
    specials: list[tuple[float, float]] = []
    if tf.den[-1] != 0:
        specials.append((0.0, float(tf.num[-1] / tf.den[-1])))
    if tf.relative_degree >= 0:
        specials.append((math.inf, float(tf.num[0] / tf.den[0]) if tf.relative_degree == 0 else 0))
    min_re, at_w = _grid_minimum(lambda x: tf(x).real, w, specials, avoid)
    return min_re * tf.g, at_w * tf.w0


def _grid_test(tf: _ScaledTf, parts: _Split, rtol: float) -> tuple[float, float, bool, float]:
    """Step 4 on Re Y_p(jw) (= Re Y(jw) off the poles). Returns SI min, w, verdict, tol."""
    w, avoid = _tf_grid(tf)
    y_abs = np.abs(tf(w))
    finite = y_abs[np.isfinite(y_abs)]
    tol = rtol * (float(finite.max()) if finite.size else 1.0)
    if parts.num_p is None:
        num_p, den_p = tf.num, tf.den
    else:
        num_p, den_p = parts.num_p, parts.den_p

    def re_of(x: np.ndarray) -> np.ndarray:
        s = 1j * x
        return (np.polyval(num_p, s) / np.polyval(den_p, s)).real

    specials: list[tuple[float, float]] = []
    if not parts.pole_at_zero:
        specials.append((0.0, float(num_p[-1] / den_p[-1])))
    if not parts.pole_at_infinity:
        specials.append((math.inf, float(num_p[0] / den_p[0]) if num_p.size == den_p.size else 0))
    min_re, at_w = _grid_minimum(re_of, w, specials, avoid)
    return min_re * tf.g, at_w * tf.w0, bool(min_re >= -tol), tol


# --------------------------------------------------------------------------------------
# Step 5: KYP certificate
# --------------------------------------------------------------------------------------


def _combine_verdicts(
    grid_ok: bool,
    grid_text: str,
    grid_tol: float,
    kyp: _KypResult,
    kyp_error: str,
    note: str,
    *,
    summary: str = _PR_SUMMARY,
    no_rhp: str = "no pole or zero is in the right half-plane",
) -> str:
    """One-sentence reason from the grid (step 4) and KYP (step 5) outcomes.

    ``summary`` and ``no_rhp`` describe the structural checks that passed before.
    """
    trust = "the frequency grid and the KYP test disagree and the KYP verdict is trusted"
    if kyp.feasible is None:
        head = (
            f"the KYP certificate was not obtained ({kyp_error}), so the verdict rests on the "
            "frequency grid"
        )
        if grid_ok:
            return (
                f"Y(s) is taken as positive-real: {head}, where Re Y(jw) >= 0 ({grid_text}){note}."
            )
        return (
            f"Y(s) is not positive-real: Y(jw) has negative real part ({grid_text}); {head}{note}."
        )
    if kyp.feasible and grid_ok:
        return (
            f"Y(s) is positive-real: {summary}, Re Y(jw) >= 0 on the frequency grid "
            f"({grid_text}) and the KYP certificate holds{note}."
        )
    if not kyp.feasible and not grid_ok:
        return (
            f"Y(s) is not positive-real: Y(jw) has negative real part ({grid_text}) although "
            f"{no_rhp}, and the KYP LMI is infeasible{note}."
        )
    if kyp.feasible:
        return (
            "Y(s) is taken as positive-real: the KYP LMI is feasible although the frequency "
            f"grid found a negative real part beyond the tolerance {grid_tol:.2g} N s/m "
            f"({grid_text}); {trust}{note}."
        )
    return (
        "Y(s) is not positive-real: the KYP LMI is infeasible although Re Y(jw) >= 0 on the "
        f"frequency grid ({grid_text}), so a negative real part lies between grid points or "
        f"within the grid tolerance; {trust}{note}."
    )


# --------------------------------------------------------------------------------------
# Realisation helpers
# --------------------------------------------------------------------------------------
