"""Compiled inner loops (numba) of the batched frequency engine.

The mean-square loops of :meth:`lmopt.dynamics.frequency.FrequencyPrecompute.mean_square_batch`
and :meth:`~lmopt.dynamics.frequency.FrequencyPrecompute.mean_square_rational_batch` over
frequencies and candidates, compiled on first use. :func:`numba_kernel` and
:func:`rational_kernel` return None without numba or with ``LMOPT_NUMBA=0`` (the numpy path
is then used). ``_KERNEL`` caches the compiled functions. Internal: the two accessors are
the API of :mod:`lmopt.dynamics.frequency_batch`, not part of lmopt's public interface.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

from lmopt.dynamics.compiled import compiled_loops

__all__ = ["numba_kernel", "rational_kernel"]


_KERNEL: list = []  # [(mean square, rational) compiled, or None], filled on first use


def numba_kernel():
    """The compiled mean-square loop of :meth:`FrequencyPrecompute.mean_square_batch`, or
    None (numba not installed, or ``LMOPT_NUMBA=0``: the numpy path)."""
    loops = compiled_loops(_KERNEL, _build_loops)
    return None if loops is None else loops[0]


def _build_loops(numba: ModuleType) -> tuple:  # pragma: no cover - compiled
    """The loops of :func:`numba_kernel` and :func:`rational_kernel`."""

    @numba.njit(cache=True)
    def mean_square_kernel(dl, lam, Ke, geb, coef):  # pragma: no cover - compiled
        n_f, nq = dl.shape
        r = lam.shape[1]
        R = Ke.shape[1]
        out = np.zeros(nq)
        w = np.empty(r, np.complex128)
        for f in range(n_f):
            for q in range(nq):
                d = dl[f, q]
                for i in range(r):
                    w[i] = 1.0 / (1.0 + d * lam[f, i])
                acc = 0.0
                for j in range(R):
                    x = 0j
                    for i in range(r):
                        x += Ke[f, j, i] * w[i]
                    h = geb[f, j] - d * x
                    acc += coef[f, j] * (h.real * h.real + h.imag * h.imag)
                out[q] += acc
        return out

    @numba.njit(cache=True, error_model="numpy")
    def rational_kernel(s, numT, denT, yref, lam, Ke, geb, coef):  # pragma: no cover
        # as mean_square_kernel, with delta = s (N(s) / D(s) - Y_ref,poly(s)) formed here by
        # Horner's rule from the candidates' coefficients (numT (Ln, Q), denT (Ld, Q)); real
        # arithmetic on work rows over the candidates, so that the inner loops vectorise
        n_f = s.shape[0]
        ln, nq = numT.shape
        ld = denT.shape[0]
        r = lam.shape[1]
        R = Ke.shape[1]
        out = np.zeros(nq)
        ar, ai = np.empty(nq), np.empty(nq)
        br, bi = np.empty(nq), np.empty(nq)
        dr, di = np.empty(nq), np.empty(nq)
        wr, wi = np.empty((r, nq)), np.empty((r, nq))
        for f in range(n_f):
            sr, si = s[f].real, s[f].imag
            for q in range(nq):
                ar[q] = numT[0, q]
                ai[q] = 0.0
                br[q] = denT[0, q]
                bi[q] = 0.0
            for j in range(1, ln):
                for q in range(nq):
                    x = ar[q] * sr - ai[q] * si + numT[j, q]
                    ai[q] = ar[q] * si + ai[q] * sr
                    ar[q] = x
            for j in range(1, ld):
                for q in range(nq):
                    x = br[q] * sr - bi[q] * si + denT[j, q]
                    bi[q] = br[q] * si + bi[q] * sr
                    br[q] = x
            yr, yi = yref[f].real, yref[f].imag
            for q in range(nq):
                inv = 1.0 / (br[q] * br[q] + bi[q] * bi[q])
                er = (ar[q] * br[q] + ai[q] * bi[q]) * inv - yr
                ei = (ai[q] * br[q] - ar[q] * bi[q]) * inv - yi
                dr[q] = sr * er - si * ei
                di[q] = sr * ei + si * er
            for i in range(r):
                lr, li = lam[f, i].real, lam[f, i].imag
                for q in range(nq):
                    zr = 1.0 + dr[q] * lr - di[q] * li
                    zi = dr[q] * li + di[q] * lr
                    inv = 1.0 / (zr * zr + zi * zi)
                    wr[i, q] = zr * inv
                    wi[i, q] = -zi * inv
            for j in range(R):
                gr, gi = geb[f, j].real, geb[f, j].imag
                c = coef[f, j]
                for q in range(nq):
                    xr = 0.0
                    xi = 0.0
                    for i in range(r):
                        kr, ki = Ke[f, j, i].real, Ke[f, j, i].imag
                        xr += kr * wr[i, q] - ki * wi[i, q]
                        xi += kr * wi[i, q] + ki * wr[i, q]
                    hr = gr - (dr[q] * xr - di[q] * xi)
                    hi = gi - (dr[q] * xi + di[q] * xr)
                    out[q] += c * (hr * hr + hi * hi)
        return out

    return mean_square_kernel, rational_kernel


def rational_kernel():
    """The compiled loop of :meth:`FrequencyPrecompute.mean_square_rational_batch`, or None."""
    loops = compiled_loops(_KERNEL, _build_loops)
    return None if loops is None else loops[1]
