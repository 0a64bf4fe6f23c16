"""EN 12299 / ISO 2631-1 ``Wd`` frequency weighting (lateral ride comfort).

The weighting is the product of three second-order filters in the Laplace
variable ``s`` (rad/s)::

    W(s) = Hh(s) Hl(s) Ht(s)

    Hh = s^2 / (s^2 + w1 s / Q1 + w1^2)                 high-pass, f1 = 0.4 Hz
    Hl = w2^2 / (s^2 + w2 s / Q2 + w2^2)                low-pass,  f2 = 100 Hz
    Ht = (1 + s / w3) / (1 + s / (Q4 w4) + s^2 / w4^2)  transition, f3 = f4 = 2 Hz

with ``wi = 2 pi fi``, Butterworth ``Q1 = Q2 = 1/sqrt(2)`` and ``Q4 = 0.63``.
``W`` is dimensionless: weighted acceleration (m/s^2) per acceleration
(m/s^2). Published check values: ``|W(j 100 rad/s)| = 0.1261``,
``|W(j 2 pi 1 Hz)| = 1.011``, ``|W(j 2 pi 4 Hz)| = 0.512``.

:func:`wd_weighting` evaluates ``W(s)``; :func:`wd_state_space` gives a
6-state realisation of the same filter (three cascaded, balanced second-order
sections); :func:`weight_time_series` filters a sampled acceleration with an
exact (matrix-exponential) first- or zero-order-hold discretisation of that
realisation.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from lmopt.dynamics.responses import discretise
from lmopt.errors import InputError


def lfilter(*args: Any, **kwargs: Any) -> Any:
    """:func:`scipy.signal.lfilter`, imported when first used (``scipy.signal`` takes
    about half of ``import lmopt``)."""
    from scipy.signal import lfilter as _lfilter

    return _lfilter(*args, **kwargs)


__all__ = [
    "F1_HZ",
    "F2_HZ",
    "F3_HZ",
    "F4_HZ",
    "Q1",
    "Q2",
    "Q4",
    "wd_frequency_response",
    "wd_state_space",
    "wd_weighting",
    "weight_time_series",
]

F1_HZ: float = 0.4
"""High-pass (band-limiting) corner frequency f1, Hz."""
F2_HZ: float = 100.0
"""Low-pass (band-limiting) corner frequency f2, Hz."""
F3_HZ: float = 2.0
"""Transition-filter numerator corner f3, Hz."""
F4_HZ: float = 2.0
"""Transition-filter denominator corner f4, Hz."""
Q1: float = 1.0 / np.sqrt(2.0)
"""Quality factor of the Butterworth high-pass."""
Q2: float = 1.0 / np.sqrt(2.0)
"""Quality factor of the Butterworth low-pass."""
Q4: float = 0.63
"""Quality factor of the transition filter."""

_W1 = 2.0 * np.pi * F1_HZ
_W2 = 2.0 * np.pi * F2_HZ
_W3 = 2.0 * np.pi * F3_HZ
_W4 = 2.0 * np.pi * F4_HZ


def wd_weighting(s: ArrayLike) -> np.ndarray:
    """The ``Wd`` weighting ``W(s)`` at complex Laplace frequencies ``s``.

    Parameters
    ----------
    s:
        Laplace variable, rad/s (complex; ``s = j omega`` on the frequency axis).
        Any shape.

    Returns
    -------
    numpy.ndarray
        Complex, dimensionless, same shape as ``s``.
    """
    s = np.asarray(s, dtype=complex)
    hh = s**2 / (s**2 + s * _W1 / Q1 + _W1**2)
    hl = _W2**2 / (s**2 + s * _W2 / Q2 + _W2**2)
    ht = (1.0 + s / _W3) / (1.0 + s / (Q4 * _W4) + s**2 / _W4**2)
    return hh * hl * ht


def wd_frequency_response(f_hz: ArrayLike) -> np.ndarray:
    """``W(j 2 pi f)`` for frequencies ``f_hz`` in Hz (complex, dimensionless)."""
    return wd_weighting(2j * np.pi * np.asarray(f_hz, dtype=float))


def _section(w: float, q: float) -> tuple[np.ndarray, np.ndarray]:
    """Balanced second-order section: ``x1' = w x2``, ``x2' = -w x1 - (w/q) x2 + w u``.

    From ``u``: ``x1 = w^2 / den``, ``x2 = w s / den``, ``den = s^2 + (w/q) s + w^2``.
    """
    A = np.array([[0.0, w], [-w, -w / q]])
    B = np.array([[0.0], [w]])
    return A, B


def _series(
    first: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    second: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """State space of ``second(first(u))``."""
    A1, B1, C1, D1 = first
    A2, B2, C2, D2 = second
    n1, n2 = A1.shape[0], A2.shape[0]
    A = np.zeros((n1 + n2, n1 + n2))
    A[:n1, :n1] = A1
    A[n1:, :n1] = B2 @ C1
    A[n1:, n1:] = A2
    B = np.vstack([B1, B2 @ D1])
    C = np.hstack([D2 @ C1, C2])
    D = D2 @ D1
    return A, B, C, D


def wd_state_space() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A state-space realisation ``(A, B, C, D)`` of ``Wd``.

    ``x' = A x + B a``, ``a_w = C x + D a`` with ``a`` the unweighted and ``a_w``
    the weighted acceleration (both m/s^2), time in s. Six states: the
    high-pass, low-pass and transition sections in that order, each in the
    balanced form of :func:`_section` (states scaled by the section's corner
    frequency, which keeps the matrix entries within a few orders of magnitude).

    Returns
    -------
    tuple of numpy.ndarray
        ``A`` (6, 6) in 1/s, ``B`` (6, 1), ``C`` (1, 6), ``D`` (1, 1); ``D = 0``
        since ``W`` is strictly proper (relative degree 3).
    """
    Ah, Bh = _section(_W1, Q1)
    # Hh = s^2/den = 1 - (w1 s / Q1 + w1^2)/den = 1 - x1 - x2 / Q1
    high = (Ah, Bh, np.array([[-1.0, -1.0 / Q1]]), np.array([[1.0]]))
    Al, Bl = _section(_W2, Q2)
    low = (Al, Bl, np.array([[1.0, 0.0]]), np.array([[0.0]]))
    At, Bt = _section(_W4, Q4)
    # Ht = w4^2 (1 + s/w3)/den = x1 + (w4/w3) x2
    trans = (At, Bt, np.array([[1.0, _W4 / _W3]]), np.array([[0.0]]))
    return _series(_series(high, low), trans)


def _simulate_loop(Phi, G0, G1, C, D, u):
    """Reference recursion, one step at a time (zero initial state)."""
    x = np.zeros(Phi.shape[0])
    y = np.empty(u.size)
    y[0] = (D[0, 0]) * u[0]
    for k in range(u.size - 1):
        x = Phi @ x + G0[:, 0] * u[k] + G1[:, 0] * u[k + 1]
        y[k + 1] = C[0] @ x + D[0, 0] * u[k + 1]
    return y


def _simulate_modal(Phi, G0, G1, C, D, u):
    """The same recursion in modal coordinates, one first-order IIR filter per mode.

    Returns None when the eigenvector matrix is too ill-conditioned to trust.
    """
    lam, V = np.linalg.eig(Phi)
    if np.linalg.cond(V) > 1e8:
        return None
    g0 = np.linalg.solve(V, G0[:, 0].astype(complex))
    g1 = np.linalg.solve(V, G1[:, 0].astype(complex))
    c = C[0] @ V
    y = D[0, 0] * u.astype(complex)
    for i in range(lam.size):
        # z[k] = lam z[k-1] + g0 u[k-1] + g1 u[k], z[0] = 0
        zi = np.array([-g1[i] * u[0]])
        z, _ = lfilter([g1[i], g0[i]], [1.0, -lam[i]], u.astype(complex), zi=zi)
        y += c[i] * z
    return y.real


def weight_time_series(
    a: ArrayLike, dt: float, *, hold: Literal["foh", "zoh"] = "foh"
) -> np.ndarray:
    """Apply the ``Wd`` weighting to a uniformly sampled acceleration.

    The continuous filter :func:`wd_state_space` is discretised exactly with a
    matrix exponential (Van Loan's method) for the chosen hold:

    * ``"foh"`` (default): the input varies linearly between samples; exact
      for a piecewise-linear input, identical to ``scipy.signal.lsim``.
    * ``"zoh"``: the input is held constant over each step; exact for a
      piecewise-constant input (``scipy.signal.lsim(..., interp=False)``).

    No bilinear (Tustin) approximation is involved, so there is no frequency
    warping; the only error is the assumption about the input between samples.
    The filter starts at rest (zero state), so the first few seconds (the
    0.4 Hz high-pass has a time constant of about 0.6 s) contain a transient.

    Parameters
    ----------
    a:
        Acceleration samples, m/s^2, 1-D, at times ``k dt``.
    dt:
        Sample interval, s (> 0).
    hold:
        ``"foh"`` or ``"zoh"``, the input between samples.

    Returns
    -------
    numpy.ndarray
        Weighted acceleration, m/s^2, same length as ``a``.

    Raises
    ------
    InputError
        If ``dt`` is not a positive finite number or ``hold`` is unknown.
    ValueError
        If ``a`` is not a non-empty 1-D array of finite numbers.
    """
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(
            f"the sample interval must be a positive number of seconds, got {dt}", key="dt"
        )
    if hold not in ("foh", "zoh"):
        raise InputError(f"hold '{hold}' is not one of foh, zoh", key="hold")
    u = np.asarray(a, dtype=float)
    if u.ndim != 1 or u.size == 0:
        raise ValueError("a must be a non-empty 1-D array of acceleration samples")
    if not np.all(np.isfinite(u)):
        raise ValueError("a contains NaN or infinite values")
    A, B, C, D = wd_state_space()
    Phi, G0, G1 = discretise(A, B, float(dt), hold)
    y = _simulate_modal(Phi, G0, G1, C, D, u)
    if y is None:
        y = _simulate_loop(Phi, G0, G1, C, D, u)
    return y
