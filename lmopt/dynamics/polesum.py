"""Pole sums ``G(s) = sum_i Z_i / (s - lambda_i)`` at many points, in time nearly independent of N.

A modal transfer matrix of a large base model (``N = 2n`` reference modes, residues
``Z_i = L_i R_i`` of size ``r x r``) is such a sum. Summed directly it costs ``O(N r^2)``
per point. :class:`PoleSum` sorts the poles by modulus and, for each point ``s``, splits
them into three groups:

* far above (``|lambda_i| >= |s| / rho``): a Taylor series in ``s / lambda_i``,
* far below (``|lambda_i| <= rho |s|``): a Laurent series in ``lambda_i / s``,
* near: summed exactly.

The series coefficients are precomputed once at a geometric grid of break radii
``a_b`` (ratio ``q``), scaled so that every stored term is bounded by ``|Z_i|``:

    T[b, k] = sum_{|lambda_i| >= a_b} Z_i (a_b / lambda_i)^(k+1),
    G_above(s) = -(1 / a_b) sum_k (s / a_b)^k T[b, k],

    L[b, k] = sum_{|lambda_i| < a_b} Z_i (lambda_i / a_b)^k,
    G_below(s) = (1 / s) sum_k (a_b / s)^k L[b, k].

With ``K`` terms each series' remainder is bounded term by term:

    |error| <= rho^K / (1 - rho) (sum_above |Z_i| / |lambda_i| + sum_below |Z_i| / |s|),

which :meth:`PoleSum.bound` returns (``K`` is chosen so that ``rho^K / (1 - rho)`` is
below ``tol``, 1e-16 by default: the series are as accurate as the direct sum's own
rounding). The cost per point is ``O((near + 2K) r^2)``: for a spectrum spread over many
decades (modal models with bending modes up to 1e8 rad/s) the near group is a small
fraction of ``N`` except at the top of the spectrum.

Units: whatever ``s`` and ``Z`` carry (here rad/s and m/N rad/s).
"""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np
import scipy.sparse as sparse

from lmopt.dynamics.compiled import compiled_loops

__all__ = ["PoleSum"]


class PoleSum:
    """``G(s) = sum_i Z_i / (s - lambda_i)`` and ``G'(s)`` by near sums and far series.

    Parameters
    ----------
    poles:
        ``lambda_i`` (N,), complex, rad/s; zero poles are allowed.
    residues:
        ``Z_i`` (N, ...) complex: each row is flattened; :meth:`evaluate` returns arrays of
        shape ``(points, m)`` with ``m`` the flattened size.
    rho:
        Largest ratio ``|s / lambda|`` (Taylor) or ``|lambda / s|`` (Laurent) for which a pole
        is summed by a series (0 < rho < 1). Smaller: fewer terms, more poles summed exactly.
    ratio:
        Ratio ``q > 1`` of successive break radii.
    tol:
        Target for ``rho^K / (1 - rho)``, which fixes the number of series terms ``K``.
    exact_below:
        With fewer poles than this, :meth:`evaluate` sums directly (cheaper for small N).
        Counted over the poles eligible for near sums when ``near`` is given.
    near:
        Optional mask (N,) of the poles summed exactly when near a point; the others enter
        only through the series and are left out when near (for poles whose contribution is
        negligible even at resonance: a weakly coupled mode). Default: all.
    """

    def __init__(
        self,
        poles: np.ndarray,
        residues: np.ndarray,
        *,
        rho: float = 0.5,
        ratio: float = 2.0**0.25,
        tol: float = 1e-15,
        exact_below: int = 1000,
        near: np.ndarray | None = None,
    ) -> None:
        if not 0.0 < rho < 1.0:
            raise ValueError(f"rho must lie in (0, 1), got {rho}")
        if not ratio > 1.0:
            raise ValueError(f"ratio must exceed 1, got {ratio}")
        lam = np.asarray(poles, dtype=complex).ravel()
        Z = np.asarray(residues, dtype=complex).reshape(lam.size, -1)
        order = np.argsort(np.abs(lam), kind="stable")
        self.poles = lam[order]
        self.residues = Z[order]
        self.order = order
        self.rho = float(rho)
        eligible = np.ones(lam.size, bool) if near is None else np.asarray(near, bool).ravel()
        if eligible.size != lam.size:
            raise ValueError(f"near has {eligible.size} entries for {lam.size} poles")
        eligible = eligible[order]
        self.n_dropped_near = int(np.sum(~eligible))
        self._near_idx = np.flatnonzero(eligible)
        self._cum_near = np.concatenate([[0], np.cumsum(eligible)]).astype(int)
        self.use_series = int(np.sum(eligible)) >= exact_below or self.n_dropped_near > 0
        self.n_terms = K = max(1, math.ceil(math.log(tol * (1.0 - rho)) / math.log(rho)))
        N, m = self.residues.shape
        self.m = m
        mags = np.abs(self.poles)
        self._mags = mags
        znorm = np.linalg.norm(self.residues, axis=1) if N else np.zeros(0)
        # prefix sums for the bound: sum_{i<j} |Z_i| and sum_{i>=j} |Z_i| / |lambda_i|
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(mags > 0, znorm / np.where(mags > 0, mags, 1.0), np.inf)
        self._cum_z = np.concatenate([[0.0], np.cumsum(znorm)])
        self._suf_zl = np.concatenate([np.cumsum(inv[::-1])[::-1], [0.0]]) if N else np.zeros(1)

        nz = mags[mags > 0]
        if nz.size == 0:
            self.radii = np.zeros(0)
            self._j = np.zeros(0, dtype=int)
            self._T = np.zeros((0, K, m), dtype=complex)
            self._L = np.zeros((0, K, m), dtype=complex)
            return
        lo, hi = float(nz.min()), float(nz.max())
        n_b = max(1, math.ceil(math.log(hi / lo) / math.log(ratio)) + 1)
        a = lo * ratio ** np.arange(n_b + 1, dtype=float)
        if a[-1] <= hi:
            a = np.append(a, hi * ratio)
        self.radii = a
        j = np.searchsorted(mags, a, side="left")  # first pole with |lambda| >= a_b
        self._j = j
        B = a.size
        kk = np.arange(K)
        T = np.zeros((B, K, m), dtype=complex)
        L = np.zeros((B, K, m), dtype=complex)
        # Taylor, from the top down: T[b] = (a_b / a_{b+1})^(k+1) T[b+1] + block b
        for b in range(B - 1, -1, -1):
            if b + 1 < B:
                T[b] = ((a[b] / a[b + 1]) ** (kk + 1))[:, None] * T[b + 1]
            i0, i1 = j[b], (j[b + 1] if b + 1 < B else N)
            if i1 > i0:
                w = (a[b] / self.poles[i0:i1])[None, :] ** (kk + 1)[:, None]  # K x block
                T[b] += w @ self.residues[i0:i1]
        # Laurent, from the bottom up: L[b] = (a_{b-1} / a_b)^k L[b-1] + block below a_b
        for b in range(B):
            i0 = j[b - 1] if b > 0 else 0
            i1 = j[b]
            if b > 0:
                L[b] = ((a[b - 1] / a[b]) ** kk)[:, None] * L[b - 1]
            if i1 > i0:
                w = (self.poles[i0:i1] / a[b])[None, :] ** kk[:, None]
                L[b] += w @ self.residues[i0:i1]
        self._T, self._L = T, L

    # ------------------------------------------------------------------
    def _split(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Break indices ``(b_lo, b_hi)`` (-1 / B: no series) and pole ranges per point."""
        N = self.poles.size
        B = self.radii.size
        if B == 0:
            z = np.zeros(s.size, dtype=int)
            return z - 1, z + B, z, z + N
        m = np.abs(s)
        b_hi = np.searchsorted(self.radii, m / self.rho, side="left")
        b_lo = np.searchsorted(self.radii, self.rho * m, side="right") - 1
        j_hi = np.where(b_hi < B, self._j[np.minimum(b_hi, B - 1)], N)
        j_lo = np.where(b_lo >= 0, self._j[np.maximum(b_lo, 0)], 0)
        # a group of fewer poles than series terms is cheaper summed exactly
        few = N - j_hi <= self.n_terms
        b_hi = np.where(few, B, b_hi)
        j_hi = np.where(few, N, j_hi)
        few = j_lo <= self.n_terms
        b_lo = np.where(few, -1, b_lo)
        j_lo = np.where(few, 0, j_lo)
        return b_lo, b_hi, j_lo, j_hi

    def evaluate(
        self, s: np.ndarray, derivative: bool = True
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """``G(s)`` and (optionally) ``G'(s)`` at the points ``s``; shapes ``(points, m)``."""
        s = np.asarray(s, dtype=complex).ravel()
        if not self.use_series:
            return self.exact(s, derivative)
        P, m, K = s.size, self.m, self.n_terms
        G = np.zeros((P, m), dtype=complex)
        Gp = np.zeros((P, m), dtype=complex) if derivative else None
        if P == 0:
            return G, Gp
        b_lo, b_hi, j_lo, j_hi = self._split(s)
        B = self.radii.size
        kk = np.arange(K)
        series = _series_kernel()
        with np.errstate(all="ignore"):
            if series is not None:  # both series in one compiled loop
                series(
                    s, self.radii, self._T, self._L, b_lo, b_hi, G,
                    Gp if Gp is not None else np.zeros((0, m), dtype=complex),
                )  # fmt: skip
            sel = np.flatnonzero(b_hi < B) if series is None else np.zeros(0, dtype=int)
            if sel.size:  # far above: -(1/a) sum_k (s/a)^k T[b, k]
                a = self.radii[b_hi[sel]]
                pw = _powers(s[sel] / a, K)
                w = [-pw / a[:, None]]
                if derivative:
                    dp = np.zeros_like(pw)
                    dp[:, 1:] = kk[1:] * pw[:, :-1]
                    w.append(-dp / (a * a)[:, None])
                out = np.stack(w, axis=1) @ self._T[b_hi[sel]]  # points x (1|2) x m
                G[sel] += out[:, 0]
                if Gp is not None:
                    Gp[sel] += out[:, 1]
            sel = np.flatnonzero(b_lo >= 0) if series is None else np.zeros(0, dtype=int)
            if sel.size:  # far below: (1/s) sum_k (a/s)^k L[b, k]
                a = self.radii[b_lo[sel]]
                ss = s[sel]
                pw = _powers(a / ss, K)
                w = [pw / ss[:, None]]
                if derivative:
                    w.append(-(pw * (kk + 1)) / (ss * ss)[:, None])
                out = np.stack(w, axis=1) @ self._L[b_lo[sel]]
                G[sel] += out[:, 0]
                if Gp is not None:
                    Gp[sel] += out[:, 1]
            # near: exact over the poles eligible for it, as one sparse (points x N) times Z
            # (or one compiled loop over each point's near range, with numba)
            e_lo, e_hi = self._cum_near[j_lo], self._cum_near[j_hi]
            counts = e_hi - e_lo
            tot = int(counts.sum())
            kernel = _near_kernel() if tot else None
            if kernel is not None:
                kernel(
                    s, self.poles, self.residues, self._near_idx, e_lo, e_hi, G,
                    Gp if Gp is not None else np.zeros((0, m), dtype=complex),
                )  # fmt: skip
            elif tot:
                first = np.cumsum(counts) - counts
                idx = self._near_idx[np.arange(tot) - np.repeat(first - e_lo, counts)]
                d = 1.0 / (np.repeat(s, counts) - self.poles[idx])
                indptr = np.concatenate([[0], np.cumsum(counts)])
                N = self.poles.size
                if Gp is None:
                    G += sparse.csr_matrix((d, idx, indptr), shape=(P, N)) @ self.residues
                else:
                    A = sparse.csr_matrix(
                        (
                            np.concatenate([d, -d * d]),
                            np.concatenate([idx, idx]),
                            np.concatenate([indptr, tot + indptr[1:]]),
                        ),
                        shape=(2 * P, N),
                    )
                    out = A @ self.residues
                    G += out[:P]
                    Gp += out[P:]
        return G, Gp

    def exact(self, s: np.ndarray, derivative: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """Direct ``O(N m)`` sums (the reference for :meth:`evaluate`)."""
        s = np.asarray(s, dtype=complex).ravel()
        with np.errstate(all="ignore"):
            D = np.reciprocal(s[:, None] - self.poles[None, :])
            if not derivative:
                return D @ self.residues, None
            G = D @ self.residues
            D *= D
            Gp = D @ self.residues
        return G, np.negative(Gp, out=Gp)

    def bound(self, s: np.ndarray) -> np.ndarray:
        """Bound on ``||G_series(s) - G(s)||`` (2-norm of the flattened rows) at ``s``."""
        s = np.asarray(s, dtype=complex).ravel()
        _, _, j_lo, j_hi = self._split(s)
        c = self.rho**self.n_terms / (1.0 - self.rho)
        with np.errstate(divide="ignore", invalid="ignore"):
            below = np.where(j_lo > 0, self._cum_z[j_lo] / np.abs(s), 0.0)
        return c * (self._suf_zl[j_hi] + below)

    def near_count(self, s: np.ndarray) -> np.ndarray:
        """Poles summed exactly at each point (the per-point cost, in poles)."""
        _, _, j_lo, j_hi = self._split(np.asarray(s, dtype=complex).ravel())
        return self._cum_near[j_hi] - self._cum_near[j_lo]


_KERNEL: list = []  # [(near sums, series) compiled, or None], filled on first use


def _near_kernel():
    """The compiled near sums of :meth:`PoleSum.evaluate`, or None (numba not installed,
    or ``LMOPT_NUMBA=0``: the sparse product and the stacked series products).

    ``kernel(s, poles, residues, near_idx, e_lo, e_hi, G, Gp)`` adds, for every point
    ``p``, ``Z_i / (s_p - lambda_i)`` to ``G[p]`` and ``-Z_i / (s_p - lambda_i)^2`` to
    ``Gp[p]`` (when ``Gp`` has rows) over ``i = near_idx[e_lo[p]:e_hi[p]]``: the same
    terms as the sparse product, without building its index arrays (the bulk of the time
    for a spectrum dense in the band, where each point has hundreds of near poles).
    """
    loops = compiled_loops(_KERNEL, _build_loops)
    return None if loops is None else loops[0]


def _build_loops(numba: ModuleType) -> tuple:  # pragma: no cover - compiled
    """The near-sum and series loops of :func:`_near_kernel` and :func:`_series_kernel`."""

    @numba.njit(cache=True, error_model="numpy")
    def near_sums(s, poles, residues, near_idx, e_lo, e_hi, G, Gp):  # pragma: no cover
        m = residues.shape[1]
        deriv = Gp.shape[0] > 0
        # one point's sums in real local arrays, added to G and Gp once: accumulating into
        # G[p, c] directly (which the compiler cannot prove apart from the residues) took
        # twice as long for hundreds of near poles per point
        gr = np.empty(m)
        gi = np.empty(m)
        hr = np.empty(m)
        hi = np.empty(m)
        for p in range(s.shape[0]):
            sr, si = s[p].real, s[p].imag
            gr[:] = 0.0
            gi[:] = 0.0
            hr[:] = 0.0
            hi[:] = 0.0
            for e in range(e_lo[p], e_hi[p]):
                i = near_idx[e]
                xr = sr - poles[i].real
                xi = si - poles[i].imag
                inv = 1.0 / (xr * xr + xi * xi)
                dr, di = xr * inv, -xi * inv  # 1 / (s - lambda)
                d2r, d2i = di * di - dr * dr, -2.0 * dr * di  # -1 / (s - lambda)^2
                for c in range(m):
                    zr, zi = residues[i, c].real, residues[i, c].imag
                    gr[c] += dr * zr - di * zi
                    gi[c] += dr * zi + di * zr
                    if deriv:
                        hr[c] += d2r * zr - d2i * zi
                        hi[c] += d2r * zi + d2i * zr
            for c in range(m):
                G[p, c] += complex(gr[c], gi[c])
                if deriv:
                    Gp[p, c] += complex(hr[c], hi[c])

    @numba.njit(cache=True, error_model="numpy")
    def series_sums(s, radii, T, L, b_lo, b_hi, G, Gp):  # pragma: no cover - compiled
        B, K, m = T.shape
        deriv = Gp.shape[0] > 0
        for p in range(s.shape[0]):
            sp = s[p]
            b = b_hi[p]
            if b < B:  # far above: -(1/a) sum_k (s/a)^k T[b, k]
                a = radii[b]
                x = sp / a
                pw = 1.0 + 0j  # (s/a)^k
                pm = 0j  # k (s/a)^(k-1)
                for k in range(K):
                    w, wd = -pw / a, -pm / (a * a)
                    for c in range(m):
                        G[p, c] += w * T[b, k, c]
                        if deriv:
                            Gp[p, c] += wd * T[b, k, c]
                    pm = (k + 1) * pw
                    pw = pw * x
            b = b_lo[p]
            if b >= 0:  # far below: (1/s) sum_k (a/s)^k L[b, k]
                a = radii[b]
                x = a / sp
                pw = 1.0 + 0j
                for k in range(K):
                    w, wd = pw / sp, -(k + 1) * pw / (sp * sp)
                    for c in range(m):
                        G[p, c] += w * L[b, k, c]
                        if deriv:
                            Gp[p, c] += wd * L[b, k, c]
                    pw = pw * x

    return near_sums, series_sums


def _series_kernel():
    """The compiled far series of :meth:`PoleSum.evaluate` (the same sums as its numpy
    products, per point), or None; see :func:`_near_kernel`."""
    loops = compiled_loops(_KERNEL, _build_loops)
    return None if loops is None else loops[1]


def _powers(x: np.ndarray, K: int) -> np.ndarray:
    """``x[:, None] ** arange(K)`` by repeated products (points x K)."""
    pw = np.empty((x.size, K), dtype=complex)
    pw[:, 0] = 1.0
    if K > 1:
        pw[:, 1:] = x[:, None]
        np.cumprod(pw[:, 1:], axis=1, out=pw[:, 1:])
    return pw
