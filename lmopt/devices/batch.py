"""The admittances of many element-value vectors of one network, computed at once.

An optimiser evaluates a generation of candidates of ONE network: the same tree of springs,
dampers and inerters with different element values. :func:`rational_batch` forms the
coefficients of ``Y(s) = N(s) / D(s)`` (Ns/m) for a whole batch of values ``(Q, p)`` by the
series-parallel polynomial arithmetic of :meth:`lmopt.devices.networks.Network.rational`,
vectorised over the batch, and :meth:`RationalBatch.split` splits them as
:meth:`lmopt.devices.admittance.Admittance.split` does (``b_inf s + d + k0/s + Y_sp``, with
the balanced realisation of ``Y_sp``), again for the whole batch.

Exactness against the one-candidate path
-----------------------------------------
With positive element values every coefficient of the composed polynomials is a sum of
products of element values, so its zero pattern (which coefficients vanish, the powers of
s that cancel) is the network's, independent of the values; it is read off a row of unit
values. :meth:`~lmopt.devices.networks.Network.rational` then cancels common roots of N and
D that coincide to ``1e-8`` (relative), which depends on the values, and
:meth:`~lmopt.devices.admittance.Admittance.split` drops leading remainder coefficients
below ``1e-8`` (``numpy.polydiv``). A row is *exact* when neither can happen: its zero
pattern is the network's, its coefficients are finite, no zero and pole of it are within
``10 x 1e-8`` (relative) of each other and no remainder coefficient is within a factor 10
of the ``1e-8`` threshold. For exact rows the normalised coefficients equal
``Network.rational`` to rounding (the same operations in the same order, except that
``numpy.convolve``'s dot products may round differently); every other row (and any row
with a non-positive or non-finite value) is computed by ``Network.rational`` itself, so it
is identical to the one-candidate path, failures included.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg.lapack as lapack

from lmopt.devices.admittance import Admittance, AdmittanceSplit
from lmopt.devices.grammar import Node
from lmopt.devices.networks import Network

__all__ = ["RationalBatch", "SplitBatch", "rational_batch", "rational_values"]

CANCEL_RTOL = 1e-8
"""Relative distance at which ``Network.rational`` cancels a zero against a pole."""

MARGIN = 10.0
"""Safety factor on the value-dependent thresholds (see the module docstring): rows within
``MARGIN`` times a threshold take the one-candidate path. The roots and coefficients here
differ from the one-candidate path's by rounding; only a (nearly) double root, whose
computed position is uncertain to about 1e-8, could move a pair across that factor, and the
pair is then within rounding of cancelling either way."""

_POLYDIV_ATOL = 1e-8  # numpy.polydiv drops leading remainder coefficients with |r| <= 1e-8


def _mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise polynomial products: (Q, la) x (Q, lb) -> (Q, la + lb - 1)."""
    out = np.zeros((a.shape[0], a.shape[1] + b.shape[1] - 1))
    for i in range(a.shape[1]):
        out[:, i : i + b.shape[1]] += a[:, i : i + 1] * b
    return out


def _add(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise polynomial sums, highest power first."""
    if a.shape[1] < b.shape[1]:
        a, b = b, a
    out = a.copy()
    out[:, a.shape[1] - b.shape[1] :] += b
    return out


def _trailing_zeros(p: np.ndarray) -> int:
    """Exact powers of s in the polynomial of row ``p`` (1-D, not all zero)."""
    nz = np.flatnonzero(p)
    return int(p.size - 1 - nz[-1]) if nz.size else 0


def _s_cancel(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Common powers of s cancelled, as the last row (unit values: the pattern) says."""
    m = min(_trailing_zeros(num[-1]), _trailing_zeros(den[-1]))
    return (num[:, : num.shape[1] - m], den[:, : den.shape[1] - m]) if m else (num, den)


def _compose(network: Network, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Raw ``(num, den)`` of every row of ``V`` (the tree's arithmetic, powers of s cancelled)."""
    index = {e.name: i for i, e in enumerate(network.elements)}
    nq = V.shape[0]
    one = np.ones((nq, 1))

    def build(node: Node) -> tuple[np.ndarray, np.ndarray]:
        if node.op == "element":
            i = index[node.name]
            kind, v = network.elements[i].kind, V[:, i : i + 1]
            if kind == "spring":
                return v.copy(), np.hstack([one, np.zeros((nq, 1))])
            if kind == "damper":
                return v.copy(), one.copy()
            return np.hstack([v, np.zeros((nq, 1))]), one.copy()
        parts = [build(c) for c in node.children]
        num, den = parts[0]
        for pn, pd in parts[1:]:
            if node.op == "parallel":
                num, den = _add(_mul(num, pd), _mul(pn, den)), _mul(den, pd)
            else:
                num, den = _mul(num, pn), _add(_mul(den, pn), _mul(pd, num))
            num, den = _s_cancel(num, den)
        return num, den

    assert network.tree is not None
    return build(network.tree)


def _roots(P: np.ndarray) -> np.ndarray:
    """Roots (Q, L - 1) of each row of ``P`` (Q, L), leading coefficient nonzero, no root
    at 0 (the companion matrices of ``numpy.roots``, one stacked eigenvalue call)."""
    nq, L = P.shape
    if L < 2:
        return np.zeros((nq, 0), dtype=complex)
    A = np.zeros((nq, L - 1, L - 1))
    A[:, 0, :] = -P[:, 1:] / P[:, :1]
    if L > 2:
        A[:, np.arange(1, L - 1), np.arange(L - 2)] = 1.0
    return np.linalg.eigvals(A).astype(complex)


def _near_common_root(num: np.ndarray, den: np.ndarray, mz: int, mp: int) -> np.ndarray:
    """(Q,) bool: some zero and pole (other than exact ones at 0) within ``MARGIN`` times the
    cancellation tolerance of each other."""
    nq = num.shape[0]
    qn, qd = num[:, : num.shape[1] - mz], den[:, : den.shape[1] - mp]
    if qn.shape[1] < 2 or qd.shape[1] < 2:
        return np.zeros(nq, dtype=bool)
    z, p = _roots(qn), _roots(qd)
    dist = np.abs(z[:, :, None] - p[:, None, :])
    scale = np.maximum(np.abs(z)[:, :, None], np.abs(p)[:, None, :])
    close = dist <= MARGIN * CANCEL_RTOL * scale
    return np.any(close, axis=(1, 2)) | ~np.all(np.isfinite(dist), axis=(1, 2))


@dataclass
class RationalBatch:
    """``Y(s) = num(s) / den(s)`` (Ns/m) of Q element-value vectors of one network.

    Attributes
    ----------
    network:
        The network.
    values:
        Element values (Q, p), in element order and units.
    num, den:
        (Q, Ln) and (Q, Ld) coefficients, highest power first, ``den`` monic: row q equals
        ``network.rational(values[q])`` to rounding where :attr:`exact` is true. Where it is
        not, the row holds the same normalised tree polynomial (mathematically ``Y`` before
        any root cancellation; NaN where the values are not positive and finite).
    exact:
        (Q,) bool, see the module docstring.
    """

    network: Network
    values: np.ndarray
    num: np.ndarray
    den: np.ndarray
    exact: np.ndarray
    _rows: dict[int, Admittance | Exception] = field(default_factory=dict, repr=False)
    _split: SplitBatch | None = field(default=None, repr=False)

    def __len__(self) -> int:
        return int(self.values.shape[0])

    def admittance(self, q: int) -> Admittance:
        """Row q as an :class:`~lmopt.devices.admittance.Admittance`, equal to
        ``network.rational(values[q])`` (to rounding; the very same where not :attr:`exact`).

        Raises
        ------
        ValueError, numpy.linalg.LinAlgError
            As ``network.rational(values[q])`` does.
        """
        got = self._rows.get(q)
        if got is None:
            if self.exact[q]:
                got = Admittance(self.num[q].copy(), self.den[q].copy())
            else:
                try:
                    got = self.network.rational(self.values[q])
                except (ValueError, np.linalg.LinAlgError) as exc:
                    got = exc
            self._rows[q] = got
        if isinstance(got, Exception):
            raise got
        return got

    def take(self, rows: Sequence[int]) -> RationalBatch:
        """The batch of the given rows only (in that order)."""
        idx = [int(q) for q in rows]
        pos = {q: j for j, q in enumerate(idx)}
        return RationalBatch(
            self.network,
            self.values[idx],
            self.num[idx],
            self.den[idx],
            self.exact[idx],
            {pos[q]: a for q, a in self._rows.items() if q in pos},
        )

    def admittances(self) -> list[Admittance]:
        """Every row, see :meth:`admittance`."""
        return [self.admittance(q) for q in range(len(self))]

    def failed(self) -> list[int]:
        """Rows whose one-candidate ``network.rational`` raises."""
        out = []
        for q in np.flatnonzero(~self.exact):
            try:
                self.admittance(int(q))
            except (ValueError, np.linalg.LinAlgError):
                out.append(int(q))
        return out

    def evaluate(self, s: np.ndarray) -> np.ndarray:
        """``Y(s)`` (Q, n_f), Ns/m, of the tree polynomials at complex ``s`` (rad/s) by
        Horner's rule (equal to :meth:`~lmopt.devices.networks.Network.admittance` to
        rounding)."""
        return rational_values(self.num, self.den, s)

    def split(self) -> SplitBatch:
        """``Y = b_inf s + d + k0/s + Y_sp`` of every row (kept after the first call).

        Raises
        ------
        ValueError
            As :meth:`~lmopt.devices.admittance.Admittance.split` of a row does.
        """
        if self._split is None:
            self._split = _split(self)
        return self._split


def rational_values(num: np.ndarray, den: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``num(s) / den(s)`` (Q, n_f) by Horner's rule: ``num`` (Q, Ln), ``den`` (Q, Ld) real
    coefficients, highest power first, at (n_f,) complex ``s`` (rad/s)."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))

    def horner(P: np.ndarray) -> np.ndarray:
        out = np.broadcast_to(P[:, :1].astype(complex), (P.shape[0], s.size)).copy()
        for j in range(1, P.shape[1]):
            out *= s[None]
            out += P[:, j : j + 1]
        return out

    return horner(np.atleast_2d(num)) / horner(np.atleast_2d(den))


def rational_batch(
    network: Network, values: np.ndarray | Sequence[Sequence[float]]
) -> RationalBatch:
    """The admittances of a batch of element values of ``network`` (see the module docstring).

    Parameters
    ----------
    network:
        A series-parallel network (or a fixed admittance: every row is that one).
    values:
        (Q, p) element values, element order and units (N/m, Ns/m, kg).

    Raises
    ------
    ValueError
        ``values`` does not have one column per element.
    """
    V = np.atleast_2d(np.asarray(values, dtype=float))
    nq = V.shape[0]
    if network.fixed is not None:
        f = network.fixed
        return RationalBatch(
            network, V, np.tile(f.num, (nq, 1)), np.tile(f.den, (nq, 1)), np.ones(nq, bool)
        )
    if V.shape[1] != len(network.elements):
        raise ValueError(
            f"network {network.name} takes {len(network.elements)} element values, got {V.shape[1]}"
        )
    ok = np.all(np.isfinite(V) & (V > 0.0), axis=1)
    # the last row, unit values, gives the network's zero pattern
    Vx = np.vstack([np.where(ok[:, None], V, 1.0), np.ones((1, V.shape[1]))])
    with np.errstate(all="ignore"):
        num, den = _compose(network, Vx)
        pn, pd = num[-1] != 0.0, den[-1] != 0.0  # the network's zero pattern
        num, den = num[:-1], den[:-1]
        ok &= np.all((num != 0.0) == pn, axis=1) & np.all((den != 0.0) == pd, axis=1)
        ok &= np.all(np.isfinite(num), axis=1) & np.all(np.isfinite(den), axis=1)
        mz, mp = _trailing_zeros(pn.astype(float)), _trailing_zeros(pd.astype(float))
        if np.any(ok):
            near = np.ones(nq, dtype=bool)
            near[ok] = _near_common_root(num[ok], den[ok], mz, mp)
            ok &= ~near
        lead = den[:, :1]
        num, den = num / lead, den / lead
    valid = np.all(np.isfinite(V) & (V > 0.0), axis=1)
    num[~valid], den[~valid] = np.nan, np.nan
    return RationalBatch(network, V, num, den, ok)


@dataclass
class SplitBatch:
    """:class:`~lmopt.devices.admittance.AdmittanceSplit` of every row of a
    :class:`RationalBatch`.

    Attributes
    ----------
    b_inf, d, k0:
        (Q,) inertance at high frequency (kg), direct damping (Ns/m), static stiffness (N/m).
    n_states:
        (Q,) int, internal states per device (the degree of ``den_sp``, 0 when ``Y_sp = 0``).
    rows:
        Row -> AdmittanceSplit for the rows done one at a time (not exact, or a remainder
        coefficient near the threshold of ``numpy.polydiv``).
    num_sp, den_sp:
        (Q, q) and (Q, q + 1) coefficients of ``Y_sp`` (``num_sp`` padded with leading zeros),
        for the other rows.
    """

    b_inf: np.ndarray
    d: np.ndarray
    k0: np.ndarray
    n_states: np.ndarray
    num_sp: np.ndarray
    den_sp: np.ndarray
    rows: dict[int, AdmittanceSplit]

    def realisation(self, idx: Sequence[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Balanced realisations ``(A, b, c)`` of ``Y_sp`` for rows ``idx`` with the same
        number of states q: (G, q, q), (G, q), (G, q), each row equal to
        :meth:`~lmopt.devices.admittance.AdmittanceSplit.realisation` (``b`` and ``c`` as
        vectors) to rounding."""
        idx = list(idx)
        g = len(idx)
        q = int(self.n_states[idx[0]]) if g else 0
        A = np.zeros((g, q, q))
        b = np.zeros((g, q))
        c = np.zeros((g, q))
        if q == 0:
            return A, b, c
        for j, i in enumerate(idx):
            sp = self.rows.get(i)
            if sp is not None:
                a1, b1, c1 = sp.realisation()
                A[j], b[j], c[j] = a1, b1[:, 0], c1[0]
                continue
            den = self.den_sp[i]
            comp = np.zeros((q, q))
            comp[:-1, 1:] = np.eye(q - 1)
            comp[-1, :] = -den[:0:-1]
            cc = self.num_sp[i][::-1]
            if q == 1:  # LAPACK's balancing leaves a 1 x 1 matrix alone
                A[j], b[j, -1], c[j] = comp, 1.0, cc
                continue
            B, _lo, _hi, scale, _info = lapack.dgebal(comp, scale=1, permute=0)
            A[j], b[j, -1], c[j] = B, 1.0 / scale[-1], cc * scale
        return A, b, c


def _split(rb: RationalBatch) -> SplitBatch:
    nq = len(rb)
    num, den = rb.num, rb.den
    Ln, Ld = num.shape[1], den.shape[1]
    rows: dict[int, AdmittanceSplit] = {}
    exact = rb.exact.copy()
    if Ln - Ld > 1 or not np.any(exact):
        exact[:] = False  # every row one at a time (raising as Admittance.split does)
    # the pattern: exact powers of s in den (the same in every exact row)
    pd = np.all(den[exact] != 0.0, axis=0) if np.any(exact) else np.ones(Ld, bool)
    m = _trailing_zeros(pd.astype(float))
    if m > 1:
        exact[:] = False
    b_inf, d, k0 = np.zeros(nq), np.zeros(nq), np.zeros(nq)
    q = Ld - 1 - m
    num_sp, den_sp = np.zeros((nq, max(q, 0))), np.zeros((nq, max(q, 0) + 1))
    n_states = np.zeros(nq, dtype=int)
    if np.any(exact):
        e = np.flatnonzero(exact)
        r = num[e].copy()
        quot = np.zeros((e.size, 2))
        if Ln >= Ld:  # numpy.polydiv by a monic den
            qk = np.zeros((e.size, Ln - Ld + 1))
            for k in range(Ln - Ld + 1):
                dk = r[:, k].copy()
                qk[:, k] = dk
                r[:, k : k + Ld] -= dk[:, None] * den[e]
            quot[:, 2 - qk.shape[1] :] = qk
            r = r[:, Ln - Ld + 1 :]
            if r.shape[1] == 0:
                r = np.zeros((e.size, 1))
            elif r.shape[1] > 1:  # polydiv strips |r| <= 1e-8 off the front: keep clear of it
                exact[e[np.abs(r[:, 0]) <= MARGIN * _POLYDIV_ATOL]] = False
        b_inf[e], d[e] = quot[:, 0], quot[:, 1]
        qd = den[e][:, : Ld - m]
        if m == 1:
            kk = r[:, -1] / qd[:, -1]
            k0[e] = kk
            width = max(r.shape[1], qd.shape[1])
            rp = np.zeros((e.size, width))
            rp[:, width - r.shape[1] :] = r
            r2 = rp - np.hstack([np.zeros((e.size, width - qd.shape[1])), kk[:, None] * qd])
            r = r2[:, :-1] if r2.shape[1] > 1 else np.zeros((e.size, 1))
        # num_sp padded to q coefficients (leading zeros do not change the realisation)
        rr = np.zeros((e.size, max(q, 0)))
        if q > 0:
            w = min(q, r.shape[1])
            rr[:, q - w :] = r[:, r.shape[1] - w :]
            if r.shape[1] > q:  # coefficients beyond deg den_sp: must be zero (else one at a time)
                extra = np.any(r[:, : r.shape[1] - q] != 0.0, axis=1)
                exact[e[extra]] = False
        num_sp[e], den_sp[e] = rr, qd
        n_states[e] = np.where(np.any(rr != 0.0, axis=1), q, 0) if q > 0 else 0
    for i in np.flatnonzero(~exact):
        sp = rb.admittance(int(i)).split()
        rows[int(i)] = sp
        b_inf[i], d[i], k0[i], n_states[i] = sp.b_inf, sp.d, sp.k0, sp.n_states
    return SplitBatch(b_inf, d, k0, n_states, num_sp, den_sp, rows)
