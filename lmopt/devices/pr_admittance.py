"""Positive-real admittances of a given McMillan degree, passive by construction.

Every candidate of the ceiling search (:mod:`lmopt.optimisation.ceiling`) is a point ``z`` of a
box, and every point of the box is a positive-real (PR) admittance: no certificate has to
be checked per candidate. The family with ``n`` finite poles and an optional inerter term is

    Y(s) = b s + Y0 N(sigma) / D(sigma),      sigma = s / w0,

with ``w0`` a reference frequency (rad/s) and ``Y0`` a reference admittance (Ns/m) that only
scale the coordinates, and

* ``D`` monic and strictly Hurwitz of degree ``n``: a product of quadratic factors
  ``sigma^2 + 2 zeta nu sigma + nu^2`` (``zeta > 1`` gives two real poles) and one linear
  factor ``sigma + a`` when ``n`` is odd; every monic Hurwitz polynomial is such a product;
* ``N`` of degree ``<= n``, the unique solution of the linear equations

      (N(sigma) D(-sigma) + N(-sigma) D(sigma)) / 2 = W(sigma) W(-sigma)

  for a real polynomial ``W`` of degree ``<= n`` (the spectral factor of the even part):
  on the imaginary axis ``Re Y(j w) = Y0 |W(j nu)|^2 / |D(j nu)|^2 >= 0``;
* ``b >= 0`` (kg), the inerter seen at high frequency.

``D`` Hurwitz and ``Re Y(j w) >= 0`` make ``Y`` PR (the real part of a function analytic in
the closed right half-plane takes its minimum on the boundary). Conversely every PR ``Y``
with poles in the open left half-plane (and possibly at infinity) has this form: its even
part is non-negative on the axis, so it factors as ``W(sigma) W(-sigma)`` (Fejer-Riesz), and
``N`` is fixed by ``D`` and the even part. Poles on the imaginary axis (lossless resonators,
springs at ``s = 0``) are limits ``zeta -> 0`` or are added outside the family. The
dimension ``2 n + 1 (+ 1 with b)`` equals the number of free coefficients of a rational
function of that degree: there is no continuous redundancy.

Coordinates ``z`` (what an optimiser moves, each in a fixed box, :attr:`PRFamily.lower`,
:attr:`PRFamily.upper`): per quadratic factor ``log10 nu`` and ``log10 zeta``; the linear
factor ``log10 a``; the coefficients of ``W`` (ascending powers) as ``asinh(w_i)``, so that
``|w_i|`` spans decades while ``w_i = 0`` stays reachable; ``log10 (b w0 / Y0)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as P  # noqa: N812

from lmopt.devices.admittance import Admittance

__all__ = ["PRFamily", "mcmillan_degree"]

LOG_NU = (-3.0, 3.0)
"""Bounds of log10 of a normalised natural frequency of ``D``."""
LOG_ZETA = (-4.0, 2.0)
"""Bounds of log10 of a damping ratio of ``D`` (1e-4: nearly lossless; 100: real poles)."""
LOG_A = (-4.0, 4.0)
"""Bounds of log10 of the normalised real pole of the linear factor of ``D``."""
ASINH_W = (-8.0, 8.0)
"""Bounds of asinh of a coefficient of ``W`` (|w| up to 1490, ``Re Y / Y0`` up to 2e6)."""
LOG_B = (-6.0, 3.0)
"""Bounds of log10 of the normalised inerter ``b w0 / Y0``."""


def mcmillan_degree(adm: Admittance) -> int:
    """McMillan degree of ``Y = num/den``: poles counted at 0, finite points and infinity.

    ``max(deg num, deg den)`` of the cancelled ratio (:meth:`Admittance.cancelled`).
    """
    return adm.cancelled().degree


def _even_part(p: np.ndarray) -> np.ndarray:
    """Coefficients (ascending) of ``(p(sigma) + p(-sigma)) / 2``."""
    q = np.array(p, dtype=float)
    q[1::2] = 0.0
    return q


def _reflect(p: np.ndarray) -> np.ndarray:
    """Coefficients (ascending) of ``p(-sigma)``."""
    q = np.array(p, dtype=float)
    q[1::2] *= -1.0
    return q


def numerator_from_even_part(den: np.ndarray, even: np.ndarray) -> np.ndarray:
    """The ``N`` (ascending, degree ``<= n``) with ``Ev(N(sigma) D(-sigma)) = even``.

    Parameters
    ----------
    den : ndarray, shape (n + 1,)
        ``D``, ascending coefficients, strictly Hurwitz.
    even : ndarray, shape (<= 2 n + 1,)
        The wanted even part, ascending coefficients (odd powers ignored).

    Returns
    -------
    ndarray, shape (n + 1,)
        ``N``, ascending coefficients.
    """
    n = den.size - 1
    dm = _reflect(den)
    M = np.zeros((n + 1, n + 1))
    for i in range(n + 1):
        col = _even_part(P.polymul(np.eye(1, i + 1, i).ravel(), dm))
        M[:, i] = np.pad(col, (0, 2 * n + 1 - col.size))[0::2]
    rhs = np.pad(np.asarray(even, float), (0, max(0, 2 * n + 1 - len(even))))[: 2 * n + 1]
    return np.linalg.solve(M, rhs[0::2])


@dataclass(frozen=True)
class PRFamily:
    """PR admittances ``b s + Y0 N(s/w0)/D(s/w0)`` with ``n`` finite poles (see module).

    Attributes
    ----------
    n : int
        Number of finite poles (degree of ``D``).
    inerter : bool
        Whether the family has the ``b s`` term (one more pole, at infinity).
    w0 : float
        Reference frequency, rad/s.
    y0 : float
        Reference admittance, Ns/m.
    """

    n: int
    inerter: bool
    w0: float
    y0: float

    @property
    def degree(self) -> int:
        """McMillan degree of a generic member: ``n`` (+ 1 with the inerter)."""
        return self.n + int(self.inerter)

    @property
    def n_quadratic(self) -> int:
        return self.n // 2

    @property
    def dim(self) -> int:
        """Number of coordinates: ``2 n + 1`` (+ 1 with the inerter)."""
        return 2 * self.n + 1 + int(self.inerter)

    @property
    def label(self) -> str:
        """E.g. ``"n2+b"``: two finite poles and the inerter term."""
        return f"n{self.n}" + ("+b" if self.inerter else "")

    @property
    def lower(self) -> np.ndarray:
        return self._bounds()[0]

    @property
    def upper(self) -> np.ndarray:
        return self._bounds()[1]

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = [LOG_NU[0], LOG_ZETA[0]] * self.n_quadratic
        hi = [LOG_NU[1], LOG_ZETA[1]] * self.n_quadratic
        if self.n % 2:
            lo.append(LOG_A[0])
            hi.append(LOG_A[1])
        lo += [ASINH_W[0]] * (self.n + 1)
        hi += [ASINH_W[1]] * (self.n + 1)
        if self.inerter:
            lo.append(LOG_B[0])
            hi.append(LOG_B[1])
        return np.array(lo), np.array(hi)

    @property
    def centre(self) -> np.ndarray:
        """A neutral start: poles at ``w0``, ``zeta = 0.5``, ``W = 1``, ``b w0 / Y0 = 0.1``."""
        z = [0.0, np.log10(0.5)] * self.n_quadratic
        if self.n % 2:
            z.append(0.0)
        z += [0.0] * self.n + [np.arcsinh(1.0)]
        if self.inerter:
            z.append(-1.0)
        return np.array(z)

    # -- coordinates -> polynomials ------------------------------------------------
    def normalised(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """``(N, D, b~)`` in normalised units: ascending coefficients in ``sigma``.

        ``Y(s) = Y0 (b~ sigma + N(sigma) / D(sigma))``.
        """
        z = np.asarray(z, dtype=float)
        if z.shape != (self.dim,):
            raise ValueError(f"family {self.label} takes {self.dim} coordinates, got {z.shape}")
        den = np.ones(1)
        k = 0
        for _ in range(self.n_quadratic):
            nu, zeta = 10.0 ** z[k], 10.0 ** z[k + 1]
            den = P.polymul(den, [nu * nu, 2.0 * zeta * nu, 1.0])
            k += 2
        if self.n % 2:
            den = P.polymul(den, [10.0 ** z[k], 1.0])
            k += 1
        w = np.sinh(z[k : k + self.n + 1])
        k += self.n + 1
        even = P.polymul(w, _reflect(w))
        num = numerator_from_even_part(den, even)
        bt = 10.0 ** z[k] if self.inerter else 0.0
        return num, den, float(bt)

    def admittance(self, z: np.ndarray) -> Admittance:
        """``Y(s)`` (Ns/m) of the point ``z`` as a cancelled polynomial ratio."""
        num, den, bt = self.normalised(z)
        scale = self.w0 ** -np.arange(self.n + 1)  # sigma^i = s^i / w0^i
        num_s = self.y0 * num * scale
        den_s = den * scale
        if bt > 0.0:
            # b s with b = bt Y0 / w0: numerator b s D(s) + N(s)
            num_s = P.polyadd(num_s, P.polymul([0.0, bt * self.y0 / self.w0], den_s))
        return Admittance.from_coefficients(num_s[::-1], den_s[::-1])

    # -- admittance -> coordinates (warm starts) -------------------------------------
    def coordinates(self, adm: Admittance) -> np.ndarray | None:
        """Coordinates of a PR ``Y`` in this family, or None when it does not fit.

        ``Y`` fits when it has no pole at ``s = 0``, poles in the open left half-plane,
        at most ``n`` of them, and a pole at infinity only if the family has the inerter
        term. Fewer poles are padded by a pole-zero pair at ``s = -w0`` that cancels.
        Coordinates are clipped to the box, so a ``Y`` outside it maps to a nearby member.
        """
        sp = adm.split()
        if sp.k0 != 0.0 or (sp.b_inf > 0.0 and not self.inerter):
            return None
        # Y = b s + d + num_sp/den_sp: proper part N/D = d + num_sp / den_sp
        den_s = np.asarray(sp.den_sp, float)[::-1]  # ascending, monic
        num_s = P.polyadd(sp.d * den_s, np.asarray(sp.num_sp, float)[::-1])
        m = den_s.size - 1
        if m > self.n:
            return None
        if m < self.n:  # pad with (s + w0)^(n - m) on both sides
            pad = P.polypow([self.w0, 1.0], self.n - m)
            den_s, num_s = P.polymul(den_s, pad), P.polymul(num_s, pad)
        scale = self.w0 ** np.arange(den_s.size)
        den = den_s * scale
        lead = den[-1]
        den = den / lead
        num = np.pad(num_s * scale[: num_s.size], (0, self.n + 1 - num_s.size)) / (lead * self.y0)
        poles = P.polyroots(den) if self.n else np.zeros(0, complex)
        if np.any(poles.real >= 0.0):
            return None
        z: list[float] = []
        cplx = sorted((p for p in poles if p.imag > 0), key=lambda p: abs(p))
        reals = sorted(-p.real for p in poles if p.imag == 0)
        for p in cplx:
            z += [np.log10(abs(p)), np.log10(-p.real / abs(p))]
        while len(reals) >= 2 and len(z) < 2 * self.n_quadratic:
            r1, r2 = reals.pop(0), reals.pop(0)
            nu = np.sqrt(r1 * r2)
            z += [np.log10(nu), np.log10((r1 + r2) / (2.0 * nu))]
        if self.n % 2:
            z.append(np.log10(reals.pop(0)))
        even = _even_part(P.polymul(num, _reflect(den)))
        w = _spectral_factor(even, self.n)
        z += list(np.arcsinh(w))
        if self.inerter:
            z.append(np.log10(max(sp.b_inf * self.w0 / self.y0, 10.0 ** LOG_B[0])))
        return np.clip(np.array(z), self.lower, self.upper)


def _spectral_factor(even: np.ndarray, n: int) -> np.ndarray:
    """A real ``W`` (ascending, size ``n + 1``) with ``W(sigma) W(-sigma) = even(sigma)``.

    ``even`` must be non-negative on the imaginary axis. In ``x = -sigma^2`` the even
    polynomial is ``E(x) >= 0`` for ``x >= 0``; each root ``x_r`` gives the root
    ``-sqrt(-x_r)`` of ``W`` (left half-plane), and each double root on ``x > 0``
    (a zero of ``Re Y`` on the axis) gives one factor ``sigma^2 + x_r``.
    """
    ev = np.asarray(even, float)[0::2]  # E(x) coefficients in x = -sigma^2: E_j = (-1)^j ev_j
    ex = ev * (-1.0) ** np.arange(ev.size)
    ex = np.where(np.abs(ex) > 1e-13 * np.max(np.abs(ex), initial=0.0), ex, 0.0)
    nz = np.flatnonzero(ex)
    if nz.size == 0:
        return np.zeros(n + 1)
    ex = ex[: nz[-1] + 1]
    lead = ex[-1]
    roots = P.polyroots(ex) if ex.size > 1 else np.zeros(0, complex)
    w = np.array([np.sqrt(abs(lead))])
    axis = sorted(r.real for r in roots if r.real > 0 and abs(r.imag) <= 1e-6 * abs(r))
    for r in roots:
        if r.real > 0 and abs(r.imag) <= 1e-6 * abs(r):
            continue
        w = P.polymul(w, [np.sqrt(-r + 0j), 1.0])  # sigma + sqrt(-x_r): root -sqrt(-x_r)
    for a, b in zip(axis[0::2], axis[1::2], strict=False):
        w = P.polymul(w, [0.5 * (a + b), 0.0, 1.0])
    w = np.real_if_close(w, tol=1e6).real
    return np.pad(w, (0, n + 1 - w.size))[: n + 1]
