"""The admittance ``Y(s)`` of one device as an exact ratio of polynomials.

``Y(s)`` is force / relative velocity (Ns/m). :class:`Admittance` composes in
parallel and series, cancels common factors, and splits itself for the Location
Matrix state space as ``Y(s) = b_inf s + d + k0 / s + Y_sp(s)``
(:class:`AdmittanceSplit`): ``b_inf`` the inertance at high frequency (kg), ``d``
the direct damping (Ns/m), ``k0`` the static stiffness (N/m) and ``Y_sp``
strictly proper with no pole at 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lmopt.devices.polynomials import (
    cancel_common_roots,
    format_polynomial,
    polyadd,
    polymul,
    strip_s_power,
    trim,
)


@dataclass(frozen=True)
class Admittance:
    """A rational admittance ``Y(s) = num(s) / den(s)`` in Ns/m.

    ``num`` and ``den`` are real coefficients, highest power first; ``den`` is
    monic after :meth:`cancelled`. Construct through :meth:`from_coefficients`
    to get the normalised form.
    """

    num: np.ndarray
    den: np.ndarray

    @classmethod
    def from_coefficients(
        cls, num: Sequence[float], den: Sequence[float], *, rtol: float = 1e-8
    ) -> Admittance:
        """Normalised ratio with common factors cancelled and a monic denominator."""
        return cls(trim(np.asarray(num, float)), trim(np.asarray(den, float))).cancelled(rtol)

    def cancelled(self, rtol: float = 1e-8) -> Admittance:
        """Cancel common powers of s exactly and other common roots to ``rtol`` (relative).

        See :func:`~lmopt.devices.polynomials.cancel_common_factors`: a pole and
        a zero cancel when ``|z - p| <= rtol max(|z|, |p|)``, and an exact pole at
        s = 0 stays exactly at 0.
        """
        num, den = trim(self.num), trim(self.den)
        if not np.any(den):
            raise ValueError("admittance denominator is zero")
        if not np.any(num):
            return Admittance(np.zeros(1), np.ones(1))
        num, den = cancel_common_roots(num, den, rtol)
        lead = den[0]
        return Admittance(num / lead, den / lead)

    # -- arithmetic for series-parallel composition --------------------------
    def parallel(self, other: Admittance, *, cancel: bool = True) -> Admittance:
        """Admittances in parallel add (``cancel=False``: only common powers of s cancelled)."""
        num = polyadd(polymul(self.num, other.den), polymul(other.num, self.den))
        out = Admittance(trim(num), trim(polymul(self.den, other.den)))
        return out.cancelled() if cancel else out._s_cancelled()

    def series(self, other: Admittance, *, cancel: bool = True) -> Admittance:
        """In series the reciprocals add: Y = Y1 Y2 / (Y1 + Y2)."""
        num = polymul(self.num, other.num)
        den = polyadd(polymul(self.den, other.num), polymul(other.den, self.num))
        out = Admittance(trim(num), trim(den))
        return out.cancelled() if cancel else out._s_cancelled()

    def _s_cancelled(self) -> Admittance:
        """Common powers of s cancelled exactly (no root finding); not normalised."""
        num, mn = strip_s_power(self.num)
        den, md = strip_s_power(self.den)
        if not np.any(den):
            raise ValueError("admittance denominator is zero")
        m = min(mn, md)
        return Admittance(
            np.concatenate([num, np.zeros(mn - m)]), np.concatenate([den, np.zeros(md - m)])
        )

    def over_s(self) -> Admittance:
        """``Y'(s) = Y(s) / s``: force per relative acceleration (kg)."""
        return Admittance(self.num, np.concatenate([self.den, [0.0]])).cancelled()

    # -- evaluation ----------------------------------------------------------
    def __call__(self, s: complex | np.ndarray) -> np.ndarray:
        """Evaluate ``Y(s)`` (Ns/m) at complex frequencies ``s`` (rad/s)."""
        s = np.asarray(s, dtype=complex)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    @property
    def degree(self) -> int:
        """McMillan degree: the number of states of a minimal realisation."""
        return max(self.num.size, self.den.size) - 1

    @property
    def static_stiffness(self) -> float:
        """``lim_{s->0} s Y(s)`` in N/m (0 when there is no spring path)."""
        return self.split().k0

    def split(self) -> AdmittanceSplit:
        """Split into ``b_inf s + d + k0/s + Y_sp(s)``; see :class:`AdmittanceSplit`."""
        num, den = self.num, self.den
        if num.size - den.size > 1:
            raise ValueError(
                "admittance has a pole of order > 1 at infinity (relative degree "
                f"{den.size - num.size}); a passive network has at most an inerter's s term"
            )
        quotient, rem = np.polydiv(num, den) if num.size >= den.size else (np.zeros(1), num)
        quotient = np.concatenate([np.zeros(2 - quotient.size), quotient])
        b_inf, d = float(quotient[-2]), float(quotient[-1])
        rem = trim(rem)
        q, m = strip_s_power(den)
        if m > 1:
            raise ValueError(
                f"admittance has a pole of order {m} at s = 0; a passive network has 1"
            )
        k0 = 0.0
        if m == 1:
            k0 = float(np.polyval(rem, 0.0) / q[-1])
            r2 = trim(np.polysub(rem, k0 * q))
            # r2(0) is zero up to rounding: divide by s
            r2 = r2[:-1] if r2.size > 1 else np.zeros(1)
            rem = trim(r2)
        return AdmittanceSplit(b_inf=b_inf, d=d, k0=k0, num_sp=rem, den_sp=q)

    def __str__(self) -> str:
        return f"({format_polynomial(self.num)}) / ({format_polynomial(self.den)})"


@dataclass(frozen=True)
class AdmittanceSplit:
    """``Y(s) = b_inf s + d + k0 / s + num_sp(s) / den_sp(s)``.

    Attributes
    ----------
    b_inf: inertance at high frequency, kg.
    d: direct damping, Ns/m.
    k0: static stiffness, N/m.
    num_sp, den_sp: the strictly proper remainder, ``den_sp`` monic with
        ``den_sp(0) != 0``; ``deg den_sp`` device states per device.
    """

    b_inf: float
    d: float
    k0: float
    num_sp: np.ndarray
    den_sp: np.ndarray

    @property
    def n_states(self) -> int:
        """Internal states of one device in the realisation without spurious states."""
        return 0 if not np.any(self.num_sp) else self.den_sp.size - 1

    def realisation(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A balanced realisation ``(A, b, c)`` of ``Y_sp(s) = c (sI - A)^-1 b``.

        ``A`` is q x q, ``b`` is q x 1 and ``c`` is 1 x q (q = :attr:`n_states`).
        """
        q = self.n_states
        if q == 0:
            return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0))
        den = self.den_sp
        num = np.concatenate([np.zeros(q - self.num_sp.size), self.num_sp])
        A = np.zeros((q, q))
        A[:-1, 1:] = np.eye(q - 1)
        A[-1, :] = -den[:0:-1]
        b = np.zeros((q, 1))
        b[-1, 0] = 1.0
        c = num[::-1].reshape(1, q)
        # diagonal similarity that balances the companion matrix
        from scipy.linalg import matrix_balance

        _, (scale, _perm) = matrix_balance(A, permute=False, separate=True)
        T = np.diag(scale)
        Ti = np.diag(1.0 / scale)
        return Ti @ A @ T, Ti @ b, c @ T
