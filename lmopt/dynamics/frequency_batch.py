"""Batches of candidates in the frequency engine: the per-frequency diagonal form.

Every device carries the same admittance, so ``I + delta(s) G_UU(s)`` diagonalises in the
eigenvectors of ``G_UU(s)`` (:class:`DiagonalForm`): a batch of Q candidates costs no linear
solve per candidate. :class:`CandidateBatches` is the component of
:class:`lmopt.dynamics.frequency.FrequencyPrecompute` that evaluates batches on its
:class:`~lmopt.dynamics.frequency_solve.FrequencyBlocks` (``transfer_batch``,
``mean_square_batch``, ``mean_square_rational_batch``), with the compiled loops of
:mod:`lmopt.dynamics.frequency_kernels` and their numpy fallback. Units: ``s`` in rad/s,
``Y`` in Ns/m, ``delta`` in N/m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lmopt.devices.batch import rational_values
from lmopt.dynamics.frequency_kernels import numba_kernel, rational_kernel
from lmopt.dynamics.frequency_solve import DOF_KINDS, FrequencyBlocks

__all__ = ["CandidateBatches", "DiagonalForm"]


@dataclass(frozen=True)
class DiagonalForm:
    """``G_UU(s_f) = Q diag(lam) Q^-1`` per frequency, for batches of candidates.

    See :meth:`CandidateBatches.diagonal_form`. Arrays at the ``k`` frequencies ``ok``
    (indices into the grid): ``lam`` (k, r), ``Q`` (k, r, r) with unit columns, ``beta =
    G_EU Q`` (k, n_e, r), ``gamma = Q^-1 G_UB`` (k, r, m), ``G_EB`` (k, n_e, m), the
    kernels ``kernel_e[f, (o, j), i] = beta_oi gamma_ij`` (k, n_e m, r) and ``kernel_z`` (the
    same with ``Q`` for ``beta``, (k, r m, r)); ``solve``
    the frequencies kept on the direct ``r x r`` solve, ``cond`` (n_f,) the 2-norm condition
    number of ``Q`` at every frequency (inf where ``G_UU`` is not finite), ``cond_max`` the
    largest accepted.
    """

    lam: np.ndarray
    Q: np.ndarray
    beta: np.ndarray
    gamma: np.ndarray
    G_EB: np.ndarray
    kernel_e: np.ndarray
    kernel_z: np.ndarray
    ok: np.ndarray
    solve: np.ndarray
    cond: np.ndarray
    cond_max: float

    @classmethod
    def build(cls, blocks: FrequencyBlocks, cond_max: float = 1e5) -> DiagonalForm:
        """The diagonal form of a precompute's (full) blocks; see the class docstring."""
        G_EB, G_EU, G_UU, G_UB = blocks.full()
        n_f, r = G_UU.shape[0], G_UU.shape[1]
        fin = np.all(np.isfinite(G_UU), axis=(1, 2))
        lam = np.zeros((n_f, r), dtype=complex)
        Q = np.zeros((n_f, r, r), dtype=complex)
        cond = np.full(n_f, np.inf)
        if np.any(fin):
            lam[fin], Q[fin] = np.linalg.eig(G_UU[fin])
            sv = np.linalg.svd(Q[fin], compute_uv=False)
            with np.errstate(divide="ignore", invalid="ignore"):
                cond[fin] = sv[:, 0] / sv[:, -1]
        bad = ~(cond <= cond_max)
        bd = blocks.border
        if bd is not None:  # near a bordered pole the full blocks are large: keep the solve
            dA = np.abs(np.diagonal(bd.A, axis1=1, axis2=2))
            bad |= np.min(dA, axis=1) < blocks.border_tol
        ok, solve = np.flatnonzero(~bad), np.flatnonzero(bad)
        Qo = Q[ok]
        beta = G_EU[ok] @ Qo
        gamma = np.linalg.solve(Qo, G_UB[ok]) if ok.size else G_UB[ok]
        k, ne, m = ok.size, G_EB.shape[1], G_EB.shape[2]
        # per frequency, output row (o, j) = sum_i beta_oi gamma_ij w_i: kernels (k, rows, r)
        gT = gamma.transpose(0, 2, 1)[:, None]  # (k, 1, m, r)
        return cls(
            lam=np.ascontiguousarray(lam[ok]),
            Q=np.ascontiguousarray(Qo),
            beta=beta,
            gamma=gamma,
            G_EB=np.ascontiguousarray(G_EB[ok]),
            kernel_e=np.ascontiguousarray((beta[:, :, None, :] * gT).reshape(k, ne * m, r)),
            kernel_z=np.ascontiguousarray((Qo[:, :, None, :] * gT).reshape(k, r * m, r)),
            ok=ok,
            solve=solve,
            cond=cond,
            cond_max=float(cond_max),
        )


class CandidateBatches:
    """Transfer matrices and mean squares of Q candidates at once on precomputed ``blocks``.

    ``cond_max`` is the largest condition number of the eigenvectors of ``G_UU`` at which
    a frequency uses the diagonal form (:meth:`diagonal_form`); the others keep the
    direct solve.
    """

    def __init__(self, blocks: FrequencyBlocks, cond_max: float = 1e5) -> None:
        self.blocks = blocks
        self.cond_max = float(cond_max)
        self._diag: DiagonalForm | None = None
        self._workspace: dict[str, np.ndarray] = {}

    def diagonal_form(self) -> DiagonalForm:
        """The per-frequency eigendecomposition of ``G_UU`` (built on first use, then kept).

        Every device carries the same admittance, so ``I + delta(s) G_UU(s)`` diagonalises
        in the eigenvectors of ``G_UU(s)``, independent of the candidate:
        ``G_UU = Q diag(lam) Q^-1`` and

            Z = U^T X = (Q) diag(1 / (1 + delta lam)) (Q^-1 G_UB),
            H_E = G_EB - delta (G_EU Q) diag(1 / (1 + delta lam)) (Q^-1 G_UB),

        no linear solve per candidate. The blocks include the bordered poles
        (:meth:`full_blocks`). Frequencies where this is not accurate are kept on the
        per-frequency ``r x r`` (bordered ``r + J``) solve: where the 2-norm condition
        number of ``Q`` (unit columns) exceeds :attr:`DiagonalForm.cond_max` (eigenvalues of
        ``G_UU`` coalescing: a defective or nearly defective ``G_UU``; the error of the
        diagonal form grows like ``eps cond(Q)``) and, with bordered poles, where the grid is
        within ``border_tol`` (relative) of one of them (the full blocks are large there and
        the difference cancels, which the bordered solve avoids).
        """
        if self._diag is None:
            self._diag = DiagonalForm.build(self.blocks, self.cond_max)
        return self._diag

    def transfer_batch(self, Y: np.ndarray) -> np.ndarray:
        """Transfer matrices of a batch of candidates: the diagonal form, no solve per candidate.

        Parameters
        ----------
        Y:
            (Q, n_f) complex admittances (Ns/m) of Q candidates on the grid ``s``.

        Returns
        -------
        numpy.ndarray
            H, (Q, n_f, n_outputs, m) complex (a view), equal to :meth:`transfer` of each
            row to rounding (see :meth:`diagonal_form` for the frequencies solved directly).
        """
        return np.moveaxis(self.transfer_fq(Y), 3, 0)

    def transfer_fq(self, Y: np.ndarray) -> np.ndarray:
        """:meth:`transfer_batch` frequency-major: H (n_f, n_outputs, m, Q).

        Per frequency, every output row is ``alpha + K w``: ``K`` (rows x r) fixed, ``w``
        (r x Q) the candidates' ``1 / (1 + delta lam_i)`` (times ``-delta`` for DOF
        signals), so the whole batch is one stacked product over the frequencies.
        """
        Yb = np.asarray(Y, dtype=complex)
        if Yb.ndim == 1:
            Yb = Yb[None]
        nq = Yb.shape[0]
        YT = np.ascontiguousarray(np.broadcast_to(Yb, (nq, self.blocks.n_f)).T)  # (n_f, Q)
        dg = self.diagonal_form()
        dl = self.blocks.s[:, None] * (YT - self.blocks.Y_ref_poly[:, None])  # (n_f, Q)
        r, m, ne = self.blocks.r, self.blocks.m, self.blocks.n_e
        need_z = any(p.kind not in DOF_KINDS for p in self.blocks.plan)
        ok = dg.ok
        if ok.size < self.blocks.n_f:
            Zd = np.empty((self.blocks.n_f, r, m, nq), dtype=complex) if need_z else None
            HE = np.empty((self.blocks.n_f, ne, m, nq), dtype=complex)
        if ok.size:
            dlo = dl if ok.size == self.blocks.n_f else dl[ok]
            # w = 1 / (1 + delta lam), (k, r, Q), in place in a kept work array (a fresh
            # multi-MB temporary per call costs more in page faults than the arithmetic)
            w = self._work("w", (ok.size, r, nq))
            np.multiply(dlo[:, None, :], dg.lam[:, :, None], out=w)
            w += 1.0
            np.reciprocal(w, out=w)
            full = ok.size == self.blocks.n_f  # no frequency on the solve: no scatter
            if ne:
                X = dg.kernel_e @ w  # (k, n_e m, Q)
                X *= dlo[:, None, :]
                X = np.subtract(dg.G_EB.reshape(ok.size, ne * m, 1), X, out=X)
                X = X.reshape(ok.size, ne, m, nq)
                if full:
                    HE = X
                else:
                    HE[ok] = X
            if need_z:
                X = (dg.kernel_z @ w).reshape(ok.size, r, m, nq)
                if full:
                    Zd = X
                else:
                    Zd[ok] = X
        if dg.solve.size:
            zs, hs = self.blocks.solve_at(dl[dg.solve].T, dg.solve)  # (Q, k, ., m)
            HE[dg.solve] = np.moveaxis(hs, 0, 3)
            if need_z:
                Zd[dg.solve] = np.moveaxis(zs, 0, 3)
        rows = [p.row for p in self.blocks.plan]
        if not need_z and rows == list(range(ne)):
            return HE  # DOF signals only, in output order
        H = np.empty((self.blocks.n_f, len(self.blocks.plan), m, nq), dtype=complex)
        for j, p in enumerate(self.blocks.plan):
            if p.kind in DOF_KINDS:
                H[:, j] = HE[:, p.row]
            elif p.kind == "device_deflection":
                H[:, j] = Zd[:, p.row]
            else:
                H[:, j] = (self.blocks.s[:, None] * YT)[:, None, :] * Zd[:, p.row]
        return H

    def _work(self, key: str, shape: tuple[int, ...]) -> np.ndarray:
        """A complex work array of ``shape`` kept between calls (temporaries only)."""
        buf = self._workspace.get(key)
        if buf is None or buf.shape != shape:
            buf = self._workspace[key] = np.empty(shape, dtype=complex)
        return buf

    def mean_square_batch(
        self,
        Y: np.ndarray,
        spectra: np.ndarray,
        weights: np.ndarray,
        output_weights: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`mean_square` of a batch: ``Y`` (Q, n_f); returns (Q,) in output unit^2.

        With numba installed (and ``LMOPT_NUMBA`` not ``0``) and DOF-signal outputs only,
        one compiled loop over frequencies and candidates forms ``1 / (1 + delta lam)``, the
        outputs and the weighted ``|H|^2`` without temporaries (equal to rounding; the
        speed-up is in benchmarks/README.md); otherwise, and
        at the frequencies kept on the solve, the numpy path.
        """
        kernel = numba_kernel()
        dofs_only = self.blocks.dof_signals_only
        if kernel is not None and dofs_only and self.blocks.n_e:
            return self._mean_square_compiled(kernel, Y, spectra, weights, output_weights)
        return self._mean_square_numpy(Y, spectra, weights, output_weights)

    def mean_square_rational_batch(
        self,
        num: np.ndarray,
        den: np.ndarray,
        spectra: np.ndarray,
        weights: np.ndarray,
        output_weights: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`mean_square_batch` of candidates given by the coefficients of
        ``Y(s) = num(s) / den(s)`` (Ns/m): ``num`` (Q, Ln), ``den`` (Q, Ld), highest power
        first (e.g. :class:`lmopt.devices.batch.RationalBatch`); returns (Q,).

        With numba (and DOF-signal outputs only) one compiled loop forms ``Y`` by Horner's
        rule, ``1 / (1 + delta lam)`` (as ``conj(z) / |z|^2``), the outputs and the weighted
        ``|H|^2``, without an (n_f, Q) array of ``Y``; otherwise ``Y`` by
        :func:`rational_values` and :meth:`mean_square_batch`. Equal to
        :meth:`mean_square_batch` of ``num(s) / den(s)`` to rounding.
        """
        num = np.ascontiguousarray(np.atleast_2d(num), dtype=float)
        den = np.ascontiguousarray(np.atleast_2d(den), dtype=float)
        kernel = rational_kernel()
        dofs_only = self.blocks.dof_signals_only
        if kernel is None or not dofs_only or not self.blocks.n_e:
            return self.mean_square_batch(
                rational_values(num, den, self.blocks.s), spectra, weights, output_weights
            )
        dg = self.diagonal_form()
        coef = self._coefficients(spectra, weights, output_weights)
        ok = dg.ok
        k, R = ok.size, self.blocks.n_e * self.blocks.m
        out = np.zeros(num.shape[0])
        if k:
            out += kernel(
                np.ascontiguousarray(self.blocks.s[ok]),
                np.ascontiguousarray(num.T),
                np.ascontiguousarray(den.T),
                np.ascontiguousarray(self.blocks.Y_ref_poly[ok]),
                dg.lam,
                dg.kernel_e,
                np.ascontiguousarray(dg.G_EB.reshape(k, R)),
                np.ascontiguousarray(coef[ok]),
            )
        if dg.solve.size:
            sv = self.blocks.s[dg.solve]
            dl = sv[None] * (rational_values(num, den, sv) - self.blocks.Y_ref_poly[dg.solve][None])
            _zs, hs = self.blocks.solve_at(dl, dg.solve)  # (Q, k, n_e, m)
            P = (hs.real**2 + hs.imag**2).reshape(num.shape[0], dg.solve.size, R)
            out += np.einsum("qfj,fj->q", P, coef[dg.solve])
        return out

    def _coefficients(
        self, spectra: np.ndarray, weights: np.ndarray, output_weights: np.ndarray | None
    ) -> np.ndarray:
        """``weights_f ow_fo S_fi`` per frequency and output row (o, i): (n_f, n_e m)."""
        S = np.broadcast_to(np.asarray(spectra, dtype=float), (self.blocks.n_f, self.blocks.m))
        ow = (
            np.ones((self.blocks.n_f, self.blocks.n_e))
            if output_weights is None
            else np.broadcast_to(
                np.asarray(output_weights, dtype=float), (self.blocks.n_f, self.blocks.n_e)
            )
        )
        w = np.asarray(weights, dtype=float)
        return np.ascontiguousarray(
            (w[:, None, None] * ow[:, :, None] * S[:, None, :]).reshape(self.blocks.n_f, -1)
        )

    def _mean_square_compiled(self, kernel, Y, spectra, weights, output_weights) -> np.ndarray:
        Yb = np.atleast_2d(np.asarray(Y, dtype=complex))
        nq = Yb.shape[0]
        YT = np.ascontiguousarray(np.broadcast_to(Yb, (nq, self.blocks.n_f)).T)
        dl = self.blocks.s[:, None] * (YT - self.blocks.Y_ref_poly[:, None])  # (n_f, Q)
        dg = self.diagonal_form()
        coef = self._coefficients(spectra, weights, output_weights)
        ok = dg.ok
        k, R = ok.size, self.blocks.n_e * self.blocks.m
        out = np.zeros(nq)
        if k:
            out += kernel(
                np.ascontiguousarray(dl[ok]),
                dg.lam,
                dg.kernel_e,
                np.ascontiguousarray(dg.G_EB.reshape(k, R)),
                np.ascontiguousarray(coef[ok]),
            )
        if dg.solve.size:
            _zs, hs = self.blocks.solve_at(dl[dg.solve].T, dg.solve)  # (Q, k, n_e, m)
            P = (hs.real**2 + hs.imag**2).reshape(nq, dg.solve.size, R)
            out += np.einsum("qfj,fj->q", P, coef[dg.solve])
        return out

    def _mean_square_numpy(
        self,
        Y: np.ndarray,
        spectra: np.ndarray,
        weights: np.ndarray,
        output_weights: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`mean_square_batch` with numpy only (the fallback without numba)."""
        H = self.transfer_fq(Y)  # (n_f, n_out, m, Q)
        P = H.real**2 + H.imag**2
        S = np.broadcast_to(np.asarray(spectra, dtype=float), (self.blocks.n_f, self.blocks.m))
        per_out = np.einsum("foiq,fi->foq", P, S)
        if output_weights is not None:
            ow = np.broadcast_to(np.asarray(output_weights, dtype=float), per_out.shape[:2])
            per_out = per_out * ow[:, :, None]
        return np.asarray(weights, dtype=float) @ np.sum(per_out, axis=1)
