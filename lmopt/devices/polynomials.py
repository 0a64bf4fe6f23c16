"""One polynomial toolkit for admittances and passivity checks.

Coefficients are real, highest power first (``numpy.polyval`` order). Plain
functions on arrays; nothing here knows of networks or files.
"""

from __future__ import annotations

import numpy as np


def trim(p: np.ndarray) -> np.ndarray:
    """Strip leading zeros; the zero polynomial is ``[0.0]``."""
    p = np.atleast_1d(np.asarray(p, dtype=float))
    nz = np.flatnonzero(p != 0.0)
    return p[nz[0] :].copy() if nz.size else np.zeros(1)


def polymul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Product of two polynomials (``numpy.polymul`` without its poly1d detour)."""
    return np.convolve(a, b)


def polyadd(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sum of two polynomials, highest power first."""
    if a.size < b.size:
        a, b = b, a
    out = a.astype(float, copy=True)
    out[a.size - b.size :] += b
    return out


def strip_s_power(p: np.ndarray) -> tuple[np.ndarray, int]:
    """Split ``p(s) = s^m q(s)`` with ``q(0) != 0``; returns ``(q, m)``."""
    p = trim(p)
    m = 0
    while p.size > 1 and p[-1] == 0.0:
        p = p[:-1]
        m += 1
    return p, m


def cancel_common_roots(num: np.ndarray, den: np.ndarray, rtol: float) -> tuple[np.ndarray, ...]:
    """Divide out the common factors of ``num`` and ``den`` (see :func:`cancel_common_factors`)."""
    qn, qd, _ = cancel_common_factors(num, den, rtol)
    return trim(qn), trim(qd)


def format_polynomial(p: np.ndarray, var: str = "s") -> str:
    """Human-readable polynomial, e.g. ``5.2e+04 s + 2.55e+05``."""
    p = trim(p)
    deg = p.size - 1
    terms = []
    for i, a in enumerate(p):
        k = deg - i
        if a == 0.0 and p.size > 1:
            continue
        mag = f"{abs(a):.4g}"
        pw = "" if k == 0 else (f" {var}" if k == 1 else f" {var}^{k}")
        if k > 0 and mag == "1":
            mag, pw = "", pw.strip()
        sign = "-" if a < 0 else "+"
        terms.append((sign, f"{mag}{pw}"))
    if not terms:
        return "0"
    first = ("-" if terms[0][0] == "-" else "") + terms[0][1]
    return " ".join([first] + [f"{sg} {t}" for sg, t in terms[1:]])


def trailing_zeros(p: np.ndarray) -> int:
    """Multiplicity of the exact root at s = 0 of a polynomial that is not all zero."""
    return int(p.size - 1 - np.flatnonzero(p)[-1])


def snap_tiny_roots(
    num: np.ndarray, den: np.ndarray, rtol: float
) -> tuple[np.ndarray, np.ndarray, int]:
    """Replace real roots with ``|r| <= rtol * max |root|`` by exact roots at 0.

    Such roots come from rounding in a constant term that should be zero (e.g. a
    coefficient 6e4 next to 1e23); left alone, one at +1e-19 would read as a right
    half-plane pole or zero.
    """
    roots = [nonzero_roots(num), nonzero_roots(den)]
    mags = np.abs(np.concatenate(roots))
    if mags.size == 0:
        return num, den, 0
    limit = rtol * float(mags.max())
    out = []
    count = 0
    for p, r in zip((num, den), roots, strict=True):
        tiny = r[(np.abs(r) <= limit) & (r.imag == 0)].real
        if tiny.size:
            p = np.polydiv(p, np.poly(tiny))[0]
            p = np.concatenate([p, np.zeros(tiny.size)])
            count += tiny.size
        out.append(p)
    return out[0], out[1], count


def cancel_common_factors(
    num: np.ndarray, den: np.ndarray, rtol: float
) -> tuple[np.ndarray, np.ndarray, int]:
    """Cancel exact common roots at 0 and numerically coinciding other roots.

    A zero ``z`` and a pole ``p`` (neither exactly 0) coincide when
    ``|z - p| <= rtol * max(|z|, |p|)``: the tolerance is relative to the roots'
    own scale, so a pair 3e-9 apart at |s| = 0.01 (relative 2.4e-7, a real
    lightly damped zero-pole pair of a damper in series with an inerter) stays.
    Each polynomial is divided by the product over its OWN matched roots, with
    its exact roots at 0 taken off first and put back afterwards, so neither the
    remaining roots nor a pole at s = 0 move (dividing by an averaged factor would
    shift a pole at 0 into the right half-plane by the pair's distance).

    Returns
    -------
    (num, den, count):
        The reduced coefficients (highest power first) and the number of pole-zero
        pairs cancelled (exact ones at 0 included).
    """
    num = trim(num)
    den = trim(den)
    if not np.any(num) or not np.any(den):
        return num, den, 0
    mz, mp = trailing_zeros(num), trailing_zeros(den)
    k = min(mz, mp)
    qn, qd = num[: num.size - mz], den[: den.size - mp]
    zeros = np.roots(qn) if qn.size > 1 else np.zeros(0, dtype=complex)
    poles = np.roots(qd) if qd.size > 1 else np.zeros(0, dtype=complex)
    used = np.zeros(poles.size, dtype=bool)
    matched_z: list[complex] = []
    matched_p: list[complex] = []
    for z in sorted(zeros, key=lambda r: (r.real, abs(r.imag), r.imag)):
        if poles.size == 0:
            break
        dist = np.where(used, np.inf, np.abs(poles - z))
        j = int(np.argmin(dist))
        if dist[j] <= rtol * max(abs(z), abs(poles[j])):
            used[j] = True
            matched_z.append(z)
            matched_p.append(poles[j])
    if matched_z:
        rn, rd = deflate(qn, matched_z, zeros), deflate(qd, matched_p, poles)
        if rn is None or rd is None:  # not a clean common factor after all: keep the pair
            matched_z = []
        else:
            qn, qd = rn, rd
    num = np.concatenate([qn, np.zeros(mz - k)])
    den = np.concatenate([qd, np.zeros(mp - k)])
    return num, den, k + len(matched_z)


def deflate(
    p: np.ndarray, roots: list[complex], all_roots: np.ndarray, rtol: float = 1e-9
) -> np.ndarray | None:
    """``p`` divided by the factors of ``roots`` (closed under conjugation), or None.

    Each real root or conjugate pair is divided out in the direction that is
    numerically stable: forwards (``numpy.polydiv``) for roots no larger than the
    median root magnitude of ``p``, backwards (on the reversed coefficients, i.e.
    dividing out ``1/r``) for the larger ones; forward division by a large root
    loses the small coefficients. None when a root is unpaired or a remainder is
    not at rounding level (``rtol`` of the coefficients' scale).
    """
    roots = list(roots)
    if any(
        abs(r.imag) > 0 and not any(abs(q - np.conj(r)) <= 1e-12 * abs(r) for q in roots)
        for r in roots
    ):
        return None
    mid = float(np.median(np.abs(all_roots))) if all_roots.size else 1.0
    q = np.asarray(p, dtype=float)
    done: list[complex] = []
    for r in sorted(roots, key=lambda x: (abs(x), x.imag)):
        if any(abs(r - d) <= 1e-12 * abs(r) for d in done):
            continue
        if abs(r.imag) > 0:
            factor = np.array([1.0, -2.0 * r.real, abs(r) ** 2])
            done += [r, np.conj(r)]
        else:
            factor = np.array([1.0, -r.real])
            done.append(r)
        scale = np.max(np.abs(q))
        if abs(r) <= mid:
            quot, rem = np.polydiv(q, factor)
        else:  # backwards: the reversed polynomial has the root 1/r
            rq, rem = np.polydiv(q[::-1], factor[::-1] / factor[-1])
            quot = rq[::-1] / factor[-1]
        if np.max(np.abs(rem), initial=0.0) > rtol * scale:
            return None
        q = trim(quot)
    return q


def nonzero_roots(p: np.ndarray) -> np.ndarray:
    """Roots of ``p`` other than its exact roots at s = 0."""
    m0 = trailing_zeros(p)
    q = p[: p.size - m0]
    return np.roots(q) if q.size > 1 else np.zeros(0, dtype=complex)


def frequency_scale(p: np.ndarray, w0: float) -> np.ndarray:
    """Coefficients of ``p(w0 * sigma)`` in powers of sigma."""
    return p * w0 ** np.arange(p.size - 1, -1, -1, dtype=float)
