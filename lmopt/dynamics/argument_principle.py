"""Pieces of the argument-principle count of :mod:`lmopt.dynamics.stability`.

Internal: the names below are the shared API of the stability engine's components
(:mod:`~lmopt.dynamics.reference_modes`, :mod:`~lmopt.dynamics.pole_refinement`,
:mod:`~lmopt.dynamics.pole_certification`, :mod:`~lmopt.dynamics.batch_certification`,
:mod:`~lmopt.dynamics.stability_verdict`), not part of lmopt's public interface.

A candidate relative to the reference (:class:`Candidate`, built by :func:`candidate_of`,
or :func:`candidates_of` for rows of a batch; stacked in a :class:`CandidateBatch`:
``h(s) = s (Y(s) - Y_ref,poly(s))`` and ``h'(s)``), the paths along which the phase of
``f = det(I + h G)`` is tracked (:class:`TrackedPath`, :class:`PathTable`, the jobs of one
certification :class:`CertifyJob`), the acceptance test of one bisection sub-interval
(:func:`accept_intervals`), the deflation factors ``prod (s - a_j) / (s - p_j)`` that remove
known zeros from ``f`` without changing the count (:func:`deflation_pairs`), and ``log f`` with
``f'/f`` from the ``r x r`` matrices at many points (:func:`log_f`).

Units: s and poles in rad/s, ``h`` in N/m, ``h'`` in Ns/m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.devices.batch import RationalBatch
from lmopt.dynamics.compiled import compiled_loops

__all__ = [
    "NEUTRAL",
    "Candidate",
    "CandidateBatch",
    "CertifyJob",
    "PathTable",
    "TrackedPath",
    "accept_intervals",
    "candidate_of",
    "candidates_of",
    "deflation_pairs",
    "deflation_per_point",
    "deflation_shift",
    "deflation_terms",
    "log_f",
    "merge_zeros",
    "nearest_distance",
    "polyval_rows",
    "wrap_angle",
]


# ---------------------------------------------------------------------------
# One candidate: h(s) = s (Y(s) - Y_ref,poly(s)) and its derivative
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Candidate:
    """One candidate device relative to the reference: ``h(s) = db s^2 + dd s + dk + s Y_sp``.

    ``db`` (kg), ``dd`` (Ns/m), ``dk`` (N/m) are the candidate's polynomial part minus the
    reference's; ``num``/``den`` the strictly proper part ``Y_sp`` (Ns/m) with derivatives
    ``dnum``/``dden``; ``device_poles`` the roots of ``den`` (rad/s).
    """

    adm: Admittance
    db: float
    dd: float
    dk: float
    num: np.ndarray
    den: np.ndarray
    dnum: np.ndarray
    dden: np.ndarray
    q: int
    device_poles: np.ndarray
    b_inf: float
    d: float
    k0: float
    realisation: tuple[np.ndarray, np.ndarray, np.ndarray]

    @property
    def is_reference(self) -> bool:
        """Whether the candidate is the reference itself (its poles are the reference modes)."""
        return self.q == 0 and self.db == 0.0 and self.dd == 0.0 and self.dk == 0.0

    @staticmethod
    def stack(cands: list[Candidate]) -> CandidateBatch:
        """The candidates stacked for a vectorised ``h(s)`` (:class:`CandidateBatch`)."""
        return CandidateBatch.of(cands)

    def counted_device_poles(self, r: int) -> np.ndarray:
        """The device poles as the argument principle counts them: each of the ``r``
        devices carries its own copy (rad/s)."""
        return np.tile(self.device_poles, r)

    def h(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``h(s)`` (N/m) and ``h'(s)`` (Ns/m) at complex ``s``."""
        hs = (self.db * s + self.dd) * s + self.dk
        hp = 2.0 * self.db * s + self.dd
        if self.q:
            nu = np.polyval(self.num, s)
            de = np.polyval(self.den, s)
            ysp = nu / de
            dysp = (np.polyval(self.dnum, s) * de - nu * np.polyval(self.dden, s)) / de**2
            hs = hs + s * ysp
            hp = hp + ysp + s * dysp
        return hs, hp


@dataclass(frozen=True)
class TrackedPath:
    """A path ``t -> s(t)`` for the argument principle, of one candidate (``cand``, an index
    into a :class:`CandidateBatch`): the line ``s = centre + 1j scale sinh(t)`` (``circle``
    False) or the circle ``s = centre + scale exp(1j t)``; starting grid ``t0``
    (increasing), optional deflation rows ``(p_j, a_j)`` applied on this path only, and
    whether the line's cheaper ``G`` is used on it (``line``)."""

    centre: complex
    scale: float
    circle: bool
    t0: np.ndarray
    deflate: np.ndarray | None = None
    line: bool = False
    cand: int = 0


@dataclass(frozen=True)
class PathTable:
    """The paths of one :meth:`StabilityPrecompute._track` call as arrays (n_p,): centre,
    scale, circle, line, cand; ``deflate`` (n_p, J, 2) padded with neutral pairs (None
    when no path deflates) and ``has_deflate``."""

    centre: np.ndarray
    scale: np.ndarray
    circle: np.ndarray
    line: np.ndarray
    cand: np.ndarray
    deflate: np.ndarray | None
    has_deflate: np.ndarray

    @classmethod
    def of(cls, paths: list[TrackedPath]) -> PathTable:
        J = max((pa.deflate.shape[0] for pa in paths if pa.deflate is not None), default=0)
        has = np.array([pa.deflate is not None and pa.deflate.size > 0 for pa in paths])
        dfl = None
        if J and np.any(has):
            dfl = np.full((len(paths), J, 2), NEUTRAL, dtype=complex)
            for i, pa in enumerate(paths):
                if has[i]:
                    dfl[i, : pa.deflate.shape[0]] = pa.deflate
        return cls(
            np.array([pa.centre for pa in paths], dtype=complex),
            np.array([pa.scale for pa in paths], dtype=float),
            np.array([pa.circle for pa in paths], dtype=bool),
            np.array([pa.line for pa in paths], dtype=bool),
            np.array([pa.cand for pa in paths], dtype=int),
            dfl,
            has.astype(bool).reshape(len(paths)),
        )


@dataclass(frozen=True)
class CertifyJob:
    """The paths certifying one pole ``p``: the line ``Re s = sigma`` (first, if there is
    one: ``c = f(i inf)`` not None) and the circle of radius ``rho`` (if ``refined``)."""

    p: complex
    rho: float
    sigma: float
    refined: bool
    paths: list[TrackedPath]
    c: complex | None


@dataclass(frozen=True)
class CandidateBatch:
    """Candidates stacked for a vectorised ``h(s)``: per-point candidate indices ``k``.

    ``db``, ``dd``, ``dk`` (Q,) as in :class:`Candidate`; ``num``, ``den``, ``dnum``,
    ``dden`` (Q, L) the strictly proper parts' polynomials padded with leading zeros (Horner
    with leading zeros gives the same values); ``has_sp`` (Q,) whether ``q > 0``.
    """

    cands: tuple[Candidate, ...]
    db: np.ndarray
    dd: np.ndarray
    dk: np.ndarray
    num: np.ndarray
    den: np.ndarray
    dnum: np.ndarray
    dden: np.ndarray
    has_sp: np.ndarray

    @classmethod
    def of(cls, cands: list[Candidate]) -> CandidateBatch:
        def pad(key: str) -> np.ndarray:
            polys = [np.atleast_1d(getattr(c, key)) for c in cands]
            L = max(p.size for p in polys)
            out = np.zeros((len(polys), L))
            for i, p in enumerate(polys):
                out[i, L - p.size :] = p
            return out

        return cls(
            tuple(cands),
            np.array([c.db for c in cands], dtype=float),
            np.array([c.dd for c in cands], dtype=float),
            np.array([c.dk for c in cands], dtype=float),
            pad("num"),
            pad("den"),
            pad("dnum"),
            pad("dden"),
            np.array([c.q > 0 for c in cands], dtype=bool),
        )

    def h(self, s: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``h(s)`` (N/m) and ``h'(s)`` (Ns/m) at points ``s`` of candidates ``k``."""
        db, dd, dk = self.db[k], self.dd[k], self.dk[k]
        hs = (db * s + dd) * s + dk
        hp = 2.0 * db * s + dd
        sel = self.has_sp[k]
        if np.any(sel):
            ss, kk = s[sel], k[sel]
            nu = polyval_rows(self.num, kk, ss)
            de = polyval_rows(self.den, kk, ss)
            ysp = nu / de
            dysp = (
                polyval_rows(self.dnum, kk, ss) * de - nu * polyval_rows(self.dden, kk, ss)
            ) / de**2
            hs[sel] = hs[sel] + ss * ysp
            hp[sel] = hp[sel] + ysp + ss * dysp
        return hs, hp


def polyval_rows(P: np.ndarray, k: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``polyval(P[k_i], s_i)`` for every point (Horner, like :func:`numpy.polyval`)."""
    y = np.zeros(s.shape, dtype=complex)
    for j in range(P.shape[1]):
        y = y * s + P[k, j]
    return y


def accept_intervals(
    Fa: np.ndarray,
    Fm: np.ndarray,
    Fb: np.ndarray,
    Da: np.ndarray,
    Dm: np.ndarray,
    Db: np.ndarray,
    h: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Acceptance of sub-intervals ``[a, b]`` with midpoint ``m`` and their phase change.

    ``F`` is ``log f`` and ``D`` its derivative along the path at ``a``, ``m``, ``b``; ``h``
    the parameter length. Accepted when both half-steps turn by less than pi/4 and the
    Simpson and trapezoid integrals of ``D`` agree with the sampled changes of ``log f``
    (0.05 and 0.2), every value being finite.
    """
    d1 = (Fm.real - Fa.real) + 1j * wrap_angle(Fm.imag - Fa.imag)
    d2 = (Fb.real - Fm.real) + 1j * wrap_angle(Fb.imag - Fm.imag)
    simpson = h / 6.0 * (Da + 4.0 * Dm + Db)
    t1 = h / 4.0 * (Da + Dm)
    t2 = h / 4.0 * (Dm + Db)
    q4 = math.pi / 4
    with np.errstate(invalid="ignore"):
        ok = (
            (np.abs(d1.imag) < q4)
            & (np.abs(d2.imag) < q4)
            & (np.abs(simpson - (d1 + d2)) < 0.05)
            & (np.abs(t1 - d1) < 0.2)
            & (np.abs(t2 - d2) < 0.2)
            & np.isfinite(Fm)
            & np.isfinite(Dm)
        )
    return ok, d1.imag + d2.imag


def wrap_angle(x: np.ndarray | float) -> np.ndarray | float:
    """Angle wrapped to ``(-pi, pi]``."""
    return np.pi - np.mod(np.pi - x, 2.0 * np.pi)


def merge_zeros(a: np.ndarray, b: np.ndarray, floor: float) -> np.ndarray:
    out = list(a)
    for z in b:
        if all(abs(z - y) > 1e-9 * (abs(z) + floor) for y in out):
            out.append(complex(z))
    return np.array(out, dtype=complex)


def nearest_distance(z: np.ndarray, by_imag: np.ndarray, k: int = 8) -> np.ndarray:
    """Distance from each ``z`` to the nearest of ``by_imag`` (sorted by imaginary part),
    searched among the ``k`` neighbours in imaginary part on each side: an upper bound on
    the true distance, exact unless more than ``k`` points crowd one imaginary part."""
    if by_imag.size == 0:
        return np.full(z.size, np.inf)
    j = np.searchsorted(by_imag.imag, z.imag)
    idx = np.minimum(np.maximum(j[:, None] + np.arange(-k, k)[None, :], 0), by_imag.size - 1)
    return np.min(np.abs(z[:, None] - by_imag[idx]), axis=1)


def deflation_terms(s: np.ndarray, deflate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``log prod (s - a_j) / (s - p_j)`` and its derivative, rows ``(p_j, a_j)``."""
    pj, aj = deflate[:, 0], deflate[:, 1]
    with np.errstate(all="ignore"):
        dl = np.sum(np.log((s[:, None] - aj[None]) / (s[:, None] - pj[None])), axis=1)
        dg = np.sum(1.0 / (s[:, None] - aj[None]) - 1.0 / (s[:, None] - pj[None]), axis=1)
    return dl, dg


def deflation_per_point(s: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`deflation_terms` with rows per point: ``rows`` (points, J, 2).

    The logarithm is taken of the product of the factors (one per point, not one per
    factor): it differs from the sum of their logarithms by a multiple of ``2 pi i``,
    which no use of ``log f`` sees (phase changes are wrapped, the ends compared modulo
    ``2 pi``). Compiled with numba when available."""
    kernel = _deflation_kernel()
    if kernel is not None:
        dl = np.empty(s.size, dtype=complex)
        dg = np.empty(s.size, dtype=complex)
        kernel(
            np.ascontiguousarray(s, dtype=complex), np.ascontiguousarray(rows, dtype=complex),
            dl, dg,
        )  # fmt: skip
        return dl, dg
    pj, aj = rows[:, :, 0], rows[:, :, 1]
    with np.errstate(all="ignore"):
        da = s[:, None] - aj
        dp = s[:, None] - pj
        ip = 1.0 / dp
        dl = np.log(np.prod(da * ip, axis=1))
        dg = np.sum(1.0 / da - ip, axis=1)
    return dl, dg


NEUTRAL = complex(-1e300, 0.0)
"""A deflation pair ``(p, a) = (NEUTRAL, NEUTRAL)`` contributes exactly 0 (padding)."""


def deflation_pairs(
    zeros: np.ndarray, sigma: float, floor: float, partners: dict[int, complex] | None = None
) -> np.ndarray:
    """Rows ``(p, a)`` deflating the refined zeros (and conjugates) left of ``sigma``.

    Each zero's partner ``a`` lies far to its left (``|z| + floor`` further), unless
    ``partners`` gives one for its index in ``zeros``."""
    rows: list[tuple[complex, complex]] = []
    for i, z in enumerate(zeros):
        if z.real >= sigma:
            continue
        a = complex(z.real - (abs(z) + floor), z.imag)
        if partners and i in partners:
            a = complex(partners[i])
        rows.append((complex(z), a))
        if z.imag != 0.0:
            rows.append((complex(z).conjugate(), a.conjugate()))
    return np.array(rows, dtype=complex).reshape(-1, 2)


def deflation_shift(rows: np.ndarray | None, sigma: float) -> int:
    """What deflation rows ``(p_j, a_j)`` add to the zeros less poles right of ``Re s =
    sigma``: the factor ``(s - a_j) / (s - p_j)`` adds a zero at ``a_j`` and a pole at
    ``p_j``, so ``sum_j [Re a_j > sigma] - [Re p_j > sigma]``."""
    if rows is None or rows.size == 0:
        return 0
    return int(np.sum(rows[:, 1].real > sigma) - np.sum(rows[:, 0].real > sigma))


def candidate_of(adm: Admittance, reference: tuple[float, float, float]) -> Candidate:
    """The candidate device ``adm`` relative to the reference polynomial part
    ``reference = (b_inf, d, k0)`` (kg, Ns/m, N/m): split, derivatives, device poles and
    the balanced realisation of its strictly proper part."""
    sp = adm.split()
    b_ref, d_ref, k_ref = reference
    q = sp.n_states
    if q:
        num = np.asarray(sp.num_sp, float)
        den = np.asarray(sp.den_sp, float)
        dnum, dden = np.polyder(num), np.polyder(den)
        poles = np.roots(den)
    else:
        num = den = dnum = dden = np.zeros(1)
        poles = np.zeros(0, dtype=complex)
    return Candidate(
        adm,
        sp.b_inf - b_ref,
        sp.d - d_ref,
        sp.k0 - k_ref,
        num,
        den,
        dnum,
        dden,
        q,
        poles.astype(complex),
        sp.b_inf,
        sp.d,
        sp.k0,
        sp.realisation(),
    )


def candidates_of(
    batch: RationalBatch, idx: list[int], reference: tuple[float, float, float]
) -> list[Candidate]:
    """:func:`candidate_of` of rows ``idx`` of a batch from its :class:`~lmopt.devices.
    batch.SplitBatch`: one stacked realisation and one stacked eigenvalue call for the
    device poles per number of internal states, instead of a polynomial split, a
    balanced realisation and a companion eigenproblem per candidate. Rows the batch
    splits one at a time keep :func:`candidate_of`."""
    sb = batch.split()
    b_ref, d_ref, k_ref = reference
    out: dict[int, Candidate] = {}
    groups: dict[int, list[int]] = {}
    for i in idx:
        if i in sb.rows:
            out[i] = candidate_of(batch.admittance(i), reference)
        else:
            groups.setdefault(int(sb.n_states[i]), []).append(i)
    zero = np.zeros(1)
    for q, rows in groups.items():
        A, bv, cv = sb.realisation(rows)
        if q:
            num, den = sb.num_sp[rows], sb.den_sp[rows]
            comp = np.zeros((len(rows), q, q))
            comp[:, 1:, :-1] = np.eye(q - 1)
            comp[:, 0, :] = -den[:, 1:] / den[:, :1]
            poles = np.linalg.eigvals(comp).astype(complex)  # as numpy.roots does
            # the derivatives' coefficients of every row at once (numpy.polyder's values)
            dnum = num[:, :-1] * np.arange(num.shape[1] - 1, 0, -1, dtype=float)
            dden = den[:, :-1] * np.arange(den.shape[1] - 1, 0, -1, dtype=float)
        for j, i in enumerate(rows):
            if q:
                polys = (num[j], den[j], dnum[j], dden[j])
                dp = poles[j]
            else:
                polys = (zero, zero, zero, zero)
                dp = np.zeros(0, dtype=complex)
            b, d, k = float(sb.b_inf[i]), float(sb.d[i]), float(sb.k0[i])
            out[i] = Candidate(
                batch.admittance(i), b - b_ref, d - d_ref, k - k_ref, *polys, q, dp,
                b, d, k, (A[j], bv[j][:, None], cv[j][None, :]),
            )  # fmt: skip
    return [out[i] for i in idx]


# ---------------------------------------------------------------------------
_KERNEL: list = []  # [compiled r x r loop or None], filled on first use


def _log_f_kernel():
    """The compiled loop of :func:`log_f`, or None (numba not installed, or
    ``LMOPT_NUMBA=0``: numpy's stacked ``slogdet`` and ``solve``)."""
    loops = compiled_loops(_KERNEL, _build_loops)
    return None if loops is None else loops[0]


def _deflation_kernel():
    """The compiled loop of :func:`deflation_per_point`, or None (numba not installed, or
    ``LMOPT_NUMBA=0``: the stacked numpy expressions)."""
    loops = compiled_loops(_KERNEL, _build_loops)
    return None if loops is None else loops[1]


def _build_loops(numba: ModuleType) -> tuple:  # pragma: no cover - compiled
    """The loops of :func:`_log_f_kernel` and :func:`_deflation_kernel`."""

    @numba.njit(cache=True, error_model="numpy")
    def deflation_loop(s, rows, dl, dg):  # pragma: no cover - compiled
        for p in range(s.size):
            prod = 1.0 + 0.0j
            acc = 0.0j
            for j in range(rows.shape[1]):
                da = s[p] - rows[p, j, 1]
                dp = s[p] - rows[p, j, 0]
                prod *= da / dp
                acc += 1.0 / da - 1.0 / dp
            dl[p] = np.log(prod)
            dg[p] = acc

    @numba.njit(cache=True, error_model="numpy")
    def log_f_loop(G, Gp, hs, hp, logf, g):  # pragma: no cover - compiled
        P, r = G.shape[0], G.shape[1]
        T = np.empty((r, r), np.complex128)
        X = np.empty((r, r), np.complex128)
        for p in range(P):
            for i in range(r):
                for j in range(r):
                    T[i, j] = hs[p, i] * G[p, i, j]
                    X[i, j] = hp[p, i] * G[p, i, j] + hs[p, i] * Gp[p, i, j]
                T[i, i] += 1.0
            # LU with partial pivoting, the row swaps applied to X as well
            logabs = 0.0
            phase = 1.0 + 0j
            singular = False
            for c in range(r):
                piv, best = c, abs(T[c, c])
                for i in range(c + 1, r):
                    if abs(T[i, c]) > best:
                        piv, best = i, abs(T[i, c])
                if piv != c:
                    phase = -phase
                    for j in range(r):
                        T[c, j], T[piv, j] = T[piv, j], T[c, j]
                        X[c, j], X[piv, j] = X[piv, j], X[c, j]
                u = T[c, c]
                au = abs(u)
                if au == 0.0:  # singular: numba's complex division would raise
                    singular = True
                    break
                logabs += math.log(au)
                phase *= u / au
                for i in range(c + 1, r):
                    m = T[i, c] / u
                    for j in range(c + 1, r):
                        T[i, j] -= m * T[c, j]
                    for j in range(r):
                        X[i, j] -= m * X[c, j]
            if singular:  # f = 0 here: as numpy's slogdet (sign 0) and a failed solve
                logf[p] = complex(-np.inf, 0.0)
                g[p] = complex(np.nan, np.nan)
                continue
            # back substitution: only the diagonal of T^-1 rhs is needed, but every
            # column's back substitution needs the rows below it
            tr = 0j
            for j in range(r):
                for i in range(r - 1, -1, -1):
                    acc = X[i, j]
                    for k in range(i + 1, r):
                        acc -= T[i, k] * X[k, j]
                    X[i, j] = acc / T[i, i]
                tr += X[j, j]
            logf[p] = complex(logabs, math.atan2(phase.imag, phase.real))
            g[p] = tr


    return (log_f_loop, deflation_loop)


def log_f(
    G: np.ndarray, Gp: np.ndarray, hs: np.ndarray, hp: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``log f`` (principal phase) and ``f'/f`` of ``f = det(I + h G)`` at P points.

    ``G``, ``Gp`` (P, r, r): ``G(s)`` (m/N) and ``G'(s)``; ``hs``, ``hp`` (P,): ``h(s)``
    (N/m) and ``h'(s)``, or (P, r) with one ``h`` per device column (device groups:
    ``f = det(I + diag(h) G)``). ``f'/f = tr((I + h G)^-1 (h' G + h G'))``. Where ``I + h G`` is
    singular the point's values are not finite (the other points are unaffected).
    """
    kernel = _log_f_kernel()
    P, r = G.shape[0], G.shape[1]
    if kernel is not None:  # the loop takes one h per column: a scalar h is repeated
        logf = np.empty(P, dtype=complex)
        g = np.empty(P, dtype=complex)
        hs_c, hp_c = (
            np.ascontiguousarray(np.broadcast_to(np.reshape(x, (P, -1)), (P, r)), dtype=complex)
            for x in (hs, hp)
        )
        kernel(np.ascontiguousarray(G), np.ascontiguousarray(Gp), hs_c, hp_c, logf, g)
        return logf, g
    if hs.ndim == 2:  # one h per device column (device groups): rows of G scaled
        hsx, hpx = hs[:, :, None], hp[:, :, None]
    else:
        hsx, hpx = hs[:, None, None], hp[:, None, None]
    T = np.eye(r)[None] + hsx * G
    sign, logabs = np.linalg.slogdet(T)
    rhs = hpx * G + hsx * Gp
    try:
        g = np.trace(np.linalg.solve(T, rhs), axis1=1, axis2=2)
    except np.linalg.LinAlgError:
        g = np.full(P, np.nan + 0j)
    return logabs + 1j * np.angle(sign), g
