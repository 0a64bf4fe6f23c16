"""The precomputed blocks of the reference system (the n-sized work of the frequency engine).

The shift-invert reduction of the reference pencil and the three ways to the blocks
``G_EB, G_EU, G_UU, G_UB`` on the grid (``"modal"``, ``"schur"``, ``"direct"``), with the
bordered near-resonant poles and the check against a direct LU: :class:`ReferenceBlocks`,
the component that :class:`lmopt.dynamics.frequency.FrequencyPrecompute` builds its blocks
with (see that module's docstring for the method), and :class:`ModalBasis`, the
eigendecomposition several precomputes of one model share. Units: ``s`` and ``sigma`` in
rad/s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from lmopt.devices.admittance import Admittance, AdmittanceSplit
from lmopt.dynamics.frequency_solve import Blocks, Border, full_blocks_of, reference_polynomial

__all__ = ["ModalBasis", "ReferenceBlocks"]


@dataclass(frozen=True)
class ModalBasis:
    """The eigendecomposition of a reference system's balanced shift-invert matrix.

    Independent of the outputs, inputs and frequency grid of a precompute, so that several
    :class:`FrequencyPrecompute` of one model (one operating point: cost, constraint and
    report terms) and :class:`lmopt.dynamics.stability.StabilityPrecompute` (:meth:`modes`)
    share one ``O(n^3)`` step. ``sigma`` the real shift (rad/s), ``lu_sigma`` the equilibrated LU of
    ``D_ref(sigma)``, ``T`` (N,) the balancing scale, ``mu`` (N,) and ``V`` (N, N) the
    eigenvalues and eigenvectors of the balanced ``S``, ``lu_v`` the real LU of its real
    storage, ``pair`` the first index of each conjugate pair, ``cond_modal`` the condition
    estimate; ``n`` and ``reference`` ``(b_inf, d, k0)`` identify the model it belongs to.
    """

    n: int
    reference: tuple[float, float, float]
    sigma: float
    lu_sigma: tuple
    T: np.ndarray
    mu: np.ndarray
    V: np.ndarray
    lu_v: tuple
    pair: np.ndarray
    cond_modal: float

    @classmethod
    def compute(
        cls,
        M: np.ndarray,
        C: np.ndarray,
        K: np.ndarray,
        U: np.ndarray,
        s: np.ndarray,
        Y_ref: Admittance | AdmittanceSplit | Sequence[float] | None = None,
    ) -> ModalBasis | None:
        """The basis of one model and reference, its shift chosen for the grid ``s`` (rad/s;
        e.g. every grid of an operating point together); None when the modal form is not
        usable (then each precompute decides on its own)."""
        M = np.asarray(M, dtype=float)
        U = np.asarray(U, dtype=float)
        n = M.shape[0]
        s = np.atleast_1d(np.asarray(s, dtype=complex)).reshape(-1)
        C, K = np.asarray(C, dtype=float), np.asarray(K, dtype=float)
        if C.shape != (n, n) or K.shape != (n, n) or M.shape != (n, n):
            return None
        if U.ndim != 2 or U.shape[0] != n:
            return None
        try:
            reference = reference_polynomial(Y_ref)
        except ValueError:
            return None
        if reference[2] != 0.0 and np.any(s == 0):
            return None
        blocks = ReferenceBlocks(
            M, C, K, U, np.zeros((0, n)), np.zeros(0, dtype=int), s, reference,
            B_const=np.zeros((n, 1)), max_border=0, keep_basis=True,
        )  # fmt: skip
        try:
            S, T = blocks.shift_invert()
            found = None if S is None else blocks.modal(S, T)[0]
        except (ValueError, np.linalg.LinAlgError):
            return None
        return blocks.basis if found is not None else None

    def fits(self, n: int, reference: tuple[float, float, float], s: np.ndarray) -> bool:
        """Same model size and reference, and no grid point at the shift."""
        return (
            n == self.n
            and tuple(reference) == tuple(self.reference)
            and not np.any(s == self.sigma)
        )

    def modes(self, U: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``(lambda, Vx, R)`` with ``D_ref(s)^-1 U = Vx diag(1 / (s - lambda)) R`` (the
        ``modes=`` of :class:`lmopt.dynamics.stability.StabilityPrecompute`); None with an infinite
        eigenvalue (``mu = 0``)."""
        mu, V, n = self.mu, self.V, self.n
        if not np.all(mu != 0):
            return None
        lu, row, col = self.lu_sigma
        x = col[:, None] * sla.lu_solve(lu, row[:, None] * np.asarray(U, float), check_finite=False)
        z = np.vstack([x, self.sigma * x]) / self.T[:, None]
        Yr = sla.lu_solve(self.lu_v, z, check_finite=False).astype(complex)
        a, b = Yr[self.pair].copy(), Yr[self.pair + 1].copy()
        Yr[self.pair] = 0.5 * (a - 1j * b)
        Yr[self.pair + 1] = 0.5 * (a + 1j * b)
        return self.sigma - 1.0 / mu, self.T[:n, None] * V[:n], Yr / mu[:, None]


class ReferenceBlocks:
    """The blocks of the reference system ``D_ref(s)`` on a grid, by one of three methods.

    Parameters
    ----------
    M, C, K, U:
        The base model and device locations (n x n, n x r), as in
        :class:`~lmopt.dynamics.frequency.FrequencyPrecompute`.
    E, powers:
        The DOF-signal output rows (n_e, n) and the power of ``s`` of each.
    s:
        (n_f,) complex frequencies, rad/s.
    reference:
        ``(b_inf, d, k0)`` folded into ``D_ref`` (:func:`reference_polynomial`).
    B_const, B_of_s:
        The inputs: (n, m) constant or (n_f, n, m) per frequency (exactly one).
    cond_max, border_tol, max_border, keep_modes, keep_basis:
        As for :class:`~lmopt.dynamics.frequency.FrequencyPrecompute`.

    Attributes
    ----------
    M_ref, C_ref, K_ref:
        The reference matrices.
    sigma, lu_sigma:
        The real shift (rad/s; NaN until :meth:`shift_invert`) and the LU of the
        equilibrated ``D_ref(sigma)``.
    cond_modal, check_error, poles_ref:
        The modal matrix's condition estimate, the check's error and the reference poles of
        the last method run (NaN / None until then).
    border:
        The bordered near-resonant poles of the last method run (None: none).
    modes, basis:
        The reference modes ``(lambda, Vx, R)`` (``keep_modes``) and the
        :class:`ModalBasis` (``keep_basis``) of a modal reduction, else None.
    """

    def __init__(
        self,
        M: np.ndarray,
        C: np.ndarray,
        K: np.ndarray,
        U: np.ndarray,
        E: np.ndarray,
        powers: np.ndarray,
        s: np.ndarray,
        reference: tuple[float, float, float],
        *,
        B_const: np.ndarray | None = None,
        B_of_s: np.ndarray | None = None,
        cond_max: float = 1e5,
        border_tol: float = 1e-2,
        max_border: int = 12,
        keep_modes: bool = False,
        keep_basis: bool = False,
    ) -> None:
        self.n, self.r = U.shape
        self.s = s
        self.n_f = s.size
        self.U = U
        self.E = E
        self._powers = powers
        self.n_e = E.shape[0]
        self._B_const = B_const
        self._B_of_s = B_of_s
        self.m = B_const.shape[1] if B_const is not None else B_of_s.shape[2]  # type: ignore[union-attr]
        self.b_inf, self.d, self.k0 = reference
        Lm = U @ U.T
        self.M_ref = M + self.b_inf * Lm
        self.C_ref = C + self.d * Lm
        self.K_ref = K + self.k0 * Lm
        self._cond_max = float(cond_max)
        self._border_tol = float(border_tol)
        self._max_border = int(max_border)
        self._keep_modes = bool(keep_modes)
        self._keep_basis = bool(keep_basis)
        self.cond_modal = float("nan")
        self.check_error = float("nan")
        self.poles_ref: np.ndarray | None = None
        self._mu_blocks = np.zeros(0, dtype=complex)
        self.sigma = float("nan")
        self.lu_sigma: tuple | None = None
        self.border: Border | None = None
        self.modes: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.basis: ModalBasis | None = None

    # ------------------------------------------------------------------ set-up
    def _rhs_inputs(self, idx: np.ndarray) -> np.ndarray:
        """Input matrix at the frequencies ``idx``: (len(idx), n, m)."""
        if self._B_of_s is not None:
            return self._B_of_s[idx]
        return np.broadcast_to(self._B_const, (idx.size, self.n, self.m))

    def shift_invert(self) -> tuple[np.ndarray | None, np.ndarray]:
        """Balanced shift-invert matrix ``S_b = T^-1 (sigma E - A)^-1 E T`` of the pencil.

        Returns ``(S_b, T)`` with ``T`` the balancing scale (a vector), or ``(None, T)`` if no
        real shift gives a usable ``D_ref(sigma)``.
        """
        n = self.n
        a = np.abs(self.s)
        a = a[a > 0]
        w_mid = float(np.exp(np.mean(np.log(a)))) if a.size else 1.0
        # a real shift on the stable side, of the size of the grid, as far as possible from
        # the poles: the largest reciprocal condition of the equilibrated D_ref(sigma) among
        # a few candidates (scale-invariant, unlike that of D_ref(sigma) itself)
        best = None
        for factor in (1.0, 1.6, 0.62, 2.6, 0.38):
            sigma = -w_mid * factor
            if np.any(self.s == sigma):
                continue
            Ds = sigma * sigma * self.M_ref + sigma * self.C_ref + self.K_ref
            row = np.max(np.abs(Ds), axis=1)
            row = 1.0 / np.where(row > 0, row, 1.0)
            Ds = row[:, None] * Ds
            col = np.max(np.abs(Ds), axis=0)
            col = 1.0 / np.where(col > 0, col, 1.0)
            Ds *= col[None, :]
            lu = sla.lu_factor(Ds, check_finite=False)
            anorm = float(np.max(np.sum(np.abs(Ds), axis=0)))
            rcond, _info = sla.lapack.dgecon(lu[0], anorm)
            if best is None or rcond > best[0]:
                best = (float(rcond), sigma, (lu, row, col))
            if rcond > 1e-2:
                break
        if best is None or not best[0] > 1e-14:
            return None, np.ones(2 * n)
        _rcond, sigma, lu = best
        self.lu_sigma, self.sigma = lu, sigma
        X = self._solve_sigma(np.hstack([sigma * self.M_ref + self.C_ref, self.M_ref]))
        S = np.empty((2 * n, 2 * n))
        S[:n, :n] = X[:, :n]
        S[:n, n:] = X[:, n:]
        S[n:, :n] = sigma * X[:, :n]
        S[n:, n:] = sigma * X[:, n:]
        S[n:, :n] -= np.eye(n)
        Sb, (scale, _perm) = sla.matrix_balance(S, permute=False, separate=True)
        return Sb, scale

    def _factors(self, T: np.ndarray, basis: np.ndarray) -> np.ndarray:
        """Left factor ``[E P; U^T P_x] T basis`` (n_e + r, N) of the blocks, for a state basis.

        DOF-signal rows use the velocity states for velocity and acceleration outputs
        (``s^2 x = s v``: no cancellation of the 1/s terms at high frequency), so their
        remaining power of s is ``max(p - 1, 0)`` (:meth:`_e_power`).
        """
        n = self.n
        Tx, Tv = T[:n], T[n:]
        Lx = (self.E * Tx) @ basis[:n]
        Lv = (self.E * Tv) @ basis[n:]
        use_v = (self._powers >= 1)[:, None]
        LE = np.where(use_v, Lv, Lx)
        LU = (self.U.T * Tx) @ basis[:n]
        return np.vstack([LE, LU])

    def _solve_sigma(self, F: np.ndarray) -> np.ndarray:
        """``D_ref(sigma)^-1 F`` through the LU of the equilibrated ``R D_ref(sigma) C``."""
        lu, row, col = self.lu_sigma
        return col[:, None] * sla.lu_solve(lu, row[:, None] * F, check_finite=False)

    def _z_rhs(self, F: np.ndarray, T: np.ndarray) -> np.ndarray:
        """``T^-1 (sigma E - A)^-1 [0; F] = T^-1 [x; sigma x]``, ``x = D_ref(sigma)^-1 F``."""
        x = self._solve_sigma(F)
        return np.vstack([x, self.sigma * x]) / T[:, None]

    def _right(self, T: np.ndarray, left_solve) -> tuple[np.ndarray, np.ndarray]:
        """Right factors in a state basis: ``R_U`` (N, r) and ``R_B`` (N, m) or (N, n_f, m)."""
        RU = left_solve(self._z_rhs(self.U, T))
        if self._B_const is not None:
            return RU, left_solve(self._z_rhs(self._B_const, T))
        Bs = self._B_of_s.transpose(1, 0, 2).reshape(self.n, self.n_f * self.m)
        return RU, left_solve(self._z_rhs(Bs, T)).reshape(-1, self.n_f, self.m)

    def _e_power(self) -> np.ndarray:
        """Remaining power of s per E row after the state-space factor (see :meth:`_factors`)."""
        return np.maximum(self._powers - 1, 0)

    def _finish(self, G: np.ndarray, powers: np.ndarray, s: np.ndarray) -> Blocks:
        """Split (n_f, n_e + r, r + m) into the four blocks, folding the powers of s into E."""
        ne, r = self.n_e, self.r
        sp = s[:, None] ** powers[None, :]  # (n_f, n_e)
        G_EU = G[:, :ne, :r] * sp[:, :, None]
        G_EB = G[:, :ne, r:] * sp[:, :, None]
        return (
            np.ascontiguousarray(G_EB),
            np.ascontiguousarray(G_EU),
            np.ascontiguousarray(G[:, ne:, :r]),
            np.ascontiguousarray(G[:, ne:, r:]),
        )

    def _near_resonant(self, mu: np.ndarray) -> np.ndarray:
        """Indices of shift-invert eigenvalues ``mu`` whose pole the grid passes close to.

        ``1 + (s - sigma) mu = (s - lambda) / (sigma - lambda)``: its smallest magnitude over
        the grid is the pole's distance from the grid relative to its distance from sigma.
        """
        if self._max_border <= 0 or mu.size == 0:
            return np.zeros(0, dtype=int)
        h = self.s - self.sigma
        rho = np.empty(mu.size)
        for a in range(0, mu.size, 512):  # (n_f, 512) at a time
            rho[a : a + 512] = np.min(np.abs(1.0 + h[:, None] * mu[None, a : a + 512]), axis=0)
        idx = np.flatnonzero(rho < self._border_tol)
        return idx[np.argsort(rho[idx])][: self._max_border]

    def _set_poles(self, mu: np.ndarray, bordered: np.ndarray) -> None:
        """Poles ``lambda = sigma - 1/mu`` of the reference (mu = 0: infinite, left out).

        Also keeps the shift-invert eigenvalues that stay in the blocks (not ``bordered``)
        for the choice of the check frequencies.
        """
        nz = mu != 0
        self.poles_ref = self.sigma - 1.0 / mu[nz]
        keep = np.ones(mu.size, dtype=bool)
        keep[bordered] = False
        self._mu_blocks = mu[keep]

    # ------------------------------------------------------------------ methods
    def modal(
        self, S: np.ndarray | None, T: np.ndarray, basis: ModalBasis | None = None
    ) -> tuple[Blocks | None, str]:
        """Blocks from the eigendecomposition of the balanced shift-invert matrix (or a reason).

        ``(sE - A)^-1 [0; F] = T V diag(1 / (1 + (s - sigma) mu)) V^-1 T^-1 [x; sigma x]``.
        With ``basis`` (same model, reference and shift) its eigendecomposition is used.
        """
        if basis is None:
            mu, V = np.linalg.eig(S)
            N = mu.size
            # S is real: V = Vr P with the real matrix Vr = [.., Re v, Im v, ..] (LAPACK's own
            # storage) and P = [[1, 1], [i, -i]] per conjugate pair, so V^-1 = P^-1 Vr^-1
            # needs only a real LU (4x cheaper than a complex one)
            pair = np.flatnonzero(mu.imag > 0)
            if pair.size and (pair[-1] + 1 >= N or np.any(mu[pair + 1] != mu[pair].conj())):
                return None, "eigenvalues not in conjugate pairs"
            Vr = V.real.copy()
            Vr[:, pair + 1] = V[:, pair].imag
            lu_V = sla.lu_factor(Vr, check_finite=False)
            anorm = float(np.max(np.sum(np.abs(Vr), axis=0)))
            rcond, _info = sla.lapack.dgecon(lu_V[0], anorm)
            del Vr
            self.cond_modal = float("inf") if rcond == 0 else 1.0 / float(rcond)
        else:
            mu, V, lu_V, pair = basis.mu, basis.V, basis.lu_v, basis.pair
            N = mu.size
            self.cond_modal = basis.cond_modal
        if self._keep_basis and basis is None:
            self.basis = ModalBasis(
                n=self.n,
                reference=(self.b_inf, self.d, self.k0),
                sigma=self.sigma,
                lu_sigma=self.lu_sigma,
                T=T,
                mu=mu,
                V=V,
                lu_v=lu_V,
                pair=pair,
                cond_modal=self.cond_modal,
            )

        def v_inv(X: np.ndarray) -> np.ndarray:
            Yr = sla.lu_solve(lu_V, X, check_finite=False).astype(complex)
            a, b = Yr[pair].copy(), Yr[pair + 1].copy()
            Yr[pair] = 0.5 * (a - 1j * b)
            Yr[pair + 1] = 0.5 * (a + 1j * b)
            return Yr

        J = self._near_resonant(mu)
        self._set_poles(mu, J)
        if not self.cond_modal <= self._cond_max:
            return None, (
                f"modal matrix condition {self.cond_modal:.2e} > cond_max "
                f"{self._cond_max:.1e} (defective or nearly defective reference)"
            )
        L = self._factors(T, V)  # (n_L, N)
        RU, RB = self._right(T, v_inv)
        if self._keep_modes and np.all(mu != 0):
            # D_ref(s)^-1 U = Vx diag(1 / (s - lambda)) R_x with lambda = sigma - 1/mu:
            # the modal form lmopt.dynamics.stability needs, from this one eigendecomposition
            Vx = T[: self.n, None] * V[: self.n]
            self.modes = (self.sigma - 1.0 / mu, Vx, RU / mu[:, None])
        h = self.s - self.sigma
        W = 1.0 / (1.0 + h[:, None] * mu[None, :])  # (n_f, N)
        W[:, J] = 0.0  # bordered: explicit unknowns of the per-candidate solve
        nL, r, m, n_f = L.shape[0], self.r, self.m, self.n_f
        G = np.empty((n_f, nL, r + m), dtype=complex)
        PU = (L.T[:, :, None] * RU[:, None, :]).reshape(N, nL * r)
        G[:, :, :r] = (W @ PU).reshape(n_f, nL, r)
        if RB.ndim == 2:
            PB = (L.T[:, :, None] * RB[:, None, :]).reshape(N, nL * m)
            G[:, :, r:] = (W @ PB).reshape(n_f, nL, m)
            RBJ = np.broadcast_to(RB[J], (n_f, J.size, m))
        else:
            LT = L.T
            for j in range(m):
                G[:, :, r + j] = (W * RB[:, :, j].T) @ LT
            RBJ = RB[J].transpose(1, 0, 2)
        if J.size:
            A = np.zeros((n_f, J.size, J.size), dtype=complex)
            A[:, np.arange(J.size), np.arange(J.size)] = 1.0 + h[:, None] * mu[None, J]
            LJ = np.broadcast_to(L[:, J], (n_f, nL, J.size))
            lamJ = self.sigma - 1.0 / mu[J]
            self._set_border(LJ, A, np.broadcast_to(RU[J], (n_f, J.size, r)), RBJ, lamJ)
        return self._finish(G, self._e_power(), self.s), ""

    def schur(self, S: np.ndarray, T: np.ndarray) -> Blocks:
        """Blocks from the complex Schur form ``S_b = Z R Z^H``, one triangular solve per s.

        The near-resonant eigenvalues are moved to the bottom right (LAPACK ``ztrsen``), so
        ``R = [[R_rr, R_rJ], [0, R_JJ]]``; per frequency, with ``A_r = I + h R_rr``
        (``h = s - sigma``), ``A_r^-1 [R_r, h R_rJ]`` is one triangular solve
        ``(R_rr + I/h) y = [R_r / h, R_rJ]``: only the diagonal of a reused buffer changes.
        """
        Rm, Z = sla.schur(S.astype(complex), output="complex", check_finite=False)
        J0 = self._near_resonant(np.diag(Rm).copy())
        self._set_poles(np.diag(Rm).copy(), J0)
        nJ = J0.size
        if nJ:
            select = np.ones(Rm.shape[0], dtype=np.int32)
            select[J0] = 0
            Rm, Z, *_rest, info = sla.lapack.ztrsen(select, Rm, Z, job="N")
            if info != 0:
                raise np.linalg.LinAlgError(f"ztrsen failed (info {info})")
        N = Rm.shape[0]
        Nr = N - nJ
        L = self._factors(T, Z)
        ZH = Z.conj().T
        RU, RB = self._right(T, lambda X: ZH @ X)
        r, m, n_f = self.r, self.m, self.n_f
        buf = np.asfortranarray(Rm[:Nr, :Nr])
        diagR = np.diag(Rm).copy()
        ii = np.arange(Nr)
        RrJ = Rm[:Nr, Nr:].astype(complex)
        # a threaded level-3 trsm has a start-up cost per call that dominates on small
        # matrices; below ~600 states one level-2 ztrsv per column avoids it
        small = Nr < 600
        ztrsv = sla.blas.ztrsv
        Lr, LJ0 = L[:, :Nr], L[:, Nr:]
        nL = L.shape[0]
        G = np.empty((n_f, nL, r + m), dtype=complex)
        if nJ:
            LJ = np.empty((n_f, nL, nJ), dtype=complex)
            A = np.empty((n_f, nJ, nJ), dtype=complex)
            RJJ = Rm[Nr:, Nr:]
        for f in range(n_f):
            h = self.s[f] - self.sigma
            buf[ii, ii] = diagR[:Nr] + 1.0 / h
            RBf = RB if RB.ndim == 2 else RB[:, f, :]
            rhs = np.hstack([RU[:Nr] / h, RBf[:Nr] / h, RrJ])
            if small:  # level-2 BLAS: no thread start-up per call on small matrices
                y = np.empty_like(rhs)
                for j in range(rhs.shape[1]):
                    y[:, j] = ztrsv(buf, rhs[:, j])
            else:
                y = sla.solve_triangular(buf, rhs, lower=False, check_finite=False)
            G[f] = Lr @ y[:, : r + m]
            if nJ:
                LJ[f] = LJ0 - Lr @ y[:, r + m :]
                A[f] = np.eye(nJ) + h * RJJ
        if nJ:
            RBJ = np.broadcast_to(RB[Nr:], (n_f, nJ, m)) if RB.ndim == 2 else RB[Nr:]
            if RB.ndim == 3:
                RBJ = RBJ.transpose(1, 0, 2)
            lamJ = self.sigma - 1.0 / np.diag(RJJ)
            self._set_border(LJ, A, np.broadcast_to(RU[Nr:], (n_f, nJ, r)), RBJ, lamJ)
        return self._finish(G, self._e_power(), self.s)

    def _set_border(
        self, LJ: np.ndarray, A: np.ndarray, RUJ: np.ndarray, RBJ: np.ndarray, lamJ: np.ndarray
    ) -> None:
        """Store the bordered part ``L~_E`` (powers of s folded in), ``L~_U``, ``A_JJ``, ``R_J``.

        The diagonal of ``A_JJ``, ``1 + h mu = (s - lambda) / (sigma - lambda)``, is the small
        quantity the whole bordered solve hinges on: for the poles the grid passes very
        close to it is recomputed from the pole refined on the quadratic problem itself
        (:meth:`_refine_poles`), in extended precision, instead of ``1 + h mu`` (which
        cancels and carries the eigensolver's error in ``mu``, relative to ``||S||``).
        """
        # only where the pole's location error dominates (the grid within 1e-4 of it
        # relative to |sigma - lambda|): elsewhere the eigensolver's pole and residues, which
        # are consistent with each other (a nearby matrix), are the better pair
        rho = np.min(np.abs(self.s[:, None] - lamJ[None, :]), axis=0) / np.abs(self.sigma - lamJ)
        sel = np.flatnonzero(rho < 1e-4)
        if sel.size:
            lam = self._refine_poles(lamJ[sel])
            s_ld = self.s.astype(np.clongdouble)[:, None]
            d = (s_ld - lam[None, :]) / (np.longdouble(self.sigma) - lam[None, :])
            A = np.array(A, dtype=complex)
            A[:, sel, sel] = d.astype(complex)
        ne = self.n_e
        sp = self.s[:, None] ** self._e_power()[None, :]
        self.border = Border(
            LE=np.ascontiguousarray(LJ[:, :ne] * sp[:, :, None]),
            LU=np.ascontiguousarray(LJ[:, ne:]),
            A=np.ascontiguousarray(A),
            RU=np.ascontiguousarray(RUJ),
            RB=np.ascontiguousarray(RBJ),
        )

    def _refine_poles(self, lam0: np.ndarray) -> np.ndarray:
        """Poles of ``D_ref`` refined from ``lam0`` (clongdouble): two-sided Rayleigh-Newton.

        Eigenvectors by one step of inverse iteration with ``D_ref(lam0)`` (one n x n LU per
        pole), then ``lam <- lam - y^H D(lam) x / y^H D'(lam) x`` twice with the residual
        ``D(lam) x`` in extended precision: the pole to the accuracy the quadratic problem
        itself allows (like a direct LU), not relative to ``||S||``. A step that moves the
        pole by more than 1e-8 relative is refused (the estimate is kept).
        """
        out = np.asarray(lam0, dtype=np.clongdouble).copy()
        Ml, Cl, Kl = (a.astype(np.longdouble) for a in (self.M_ref, self.C_ref, self.K_ref))
        rng = np.random.default_rng(0)
        for k, lam in enumerate(np.asarray(lam0, dtype=complex)):
            D = lam * lam * self.M_ref + lam * self.C_ref + self.K_ref
            lu = sla.lu_factor(D, check_finite=False)
            b = rng.standard_normal(self.n) + 1j * rng.standard_normal(self.n)
            x = sla.lu_solve(lu, b, check_finite=False)
            y = sla.lu_solve(lu, b.conj(), trans=2, check_finite=False)
            if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
                continue
            x /= np.linalg.norm(x)
            y /= np.linalg.norm(y)
            xl, yl = x.astype(np.clongdouble), y.conj().astype(np.clongdouble)
            lk = np.clongdouble(lam)
            for _ in range(2):
                res = lk * lk * (Ml @ xl) + lk * (Cl @ xl) + Kl @ xl
                dres = 2 * lk * (Ml @ xl) + Cl @ xl
                den = yl @ dres
                if den == 0:
                    break
                lk = lk - (yl @ res) / den
            if abs(complex(lk) - lam) <= 1e-8 * max(abs(lam), 1e-300):
                out[k] = lk
        return out

    def direct(self, idx: np.ndarray) -> Blocks:
        """Blocks by one n x n LU of ``D_ref(s)`` per frequency, at the frequencies ``idx``."""
        n, r, m = self.n, self.r, self.m
        chunk = max(1, int(2**27 // (16 * n * n)))  # ~128 MiB of matrices per chunk
        G = np.empty((idx.size, self.n_e + r, r + m), dtype=complex)
        Xsel = np.vstack([self.E, self.U.T])  # displacement rows; powers applied below
        for a in range(0, idx.size, chunk):
            sel = idx[a : a + chunk]
            sk = self.s[sel][:, None, None]
            D = sk * sk * self.M_ref + sk * self.C_ref + self.K_ref
            rhs = np.concatenate(
                [np.broadcast_to(self.U, (sel.size, n, r)), self._rhs_inputs(sel)], axis=2
            )
            X = np.linalg.solve(D, rhs.astype(complex))
            G[a : a + sel.size] = Xsel @ X
        return self._finish(G, self._powers, self.s[idx])

    def check(self, blocks: Blocks, n_check: int) -> float:
        """Largest relative block error against a direct LU at ``n_check`` frequencies."""
        a = np.abs(self.s)
        cand = [int(np.argmin(a)), int(np.argmax(a))]
        mu = self._mu_blocks
        if mu.size:
            # nearest to a pole that stays in the blocks (|1 + h mu| smallest); the bordered
            # ones are exact by construction, and next to them the comparison would only
            # measure the LU's own sensitivity to |s - lambda|
            h = self.s - self.sigma
            rho = np.full(self.n_f, np.inf)
            for b in range(0, mu.size, 512):
                mb = mu[b : b + 512]
                rho = np.minimum(rho, np.min(np.abs(1.0 + h[:, None] * mb[None, :]), axis=1))
            cand.append(int(np.argmin(rho)))
        cand.append(self.n_f // 2)
        idx: list[int] = []
        for c in cand:
            if c not in idx:
                idx.append(c)
        idx_arr = np.array(idx[:n_check], dtype=int)
        ref = self.direct(idx_arr)
        full = full_blocks_of(blocks, self.border, None)
        err = 0.0
        for Gf, Gd in zip(full, ref, strict=True):
            if Gd.size == 0:
                continue
            # each entry relative to its largest magnitude over the grid (the accuracy
            # measure of the transfer functions); entries that are zero everywhere skipped
            scale = np.max(np.abs(Gf), axis=0)
            diff = np.max(np.abs(Gf[idx_arr] - Gd), axis=0)
            ok = scale > 0
            if np.any(ok):
                err = max(err, float(np.max(diff[ok] / scale[ok])))
        self.check_error = err
        return err
