"""Steps 1 and 2 of the fast least-damped pole (:mod:`lmopt.dynamics.stability`).

The Ritz values of the reduced model with the candidate (the starting points), Newton's
method on the exact ``f = det(I + h G)`` from them, and the residual check of a refined
pole against the full matrices (through a fixed random projection for large models).

Units: s and poles in rad/s, ``M`` in kg, ``C`` in Ns/m, ``K`` in N/m.
"""

from __future__ import annotations

import math

import numpy as np

from lmopt.dynamics.argument_principle import Candidate, CandidateBatch
from lmopt.dynamics.dense_poles import location_of
from lmopt.dynamics.statespace import physical_poles

__all__ = ["PoleRefinement"]


class PoleRefinement:
    """Ritz values, Newton's method and the residual check of
    :class:`~lmopt.dynamics.stability.StabilityPrecompute` (a mixin of it).

    The host supplies the model (``M``, ``C``, ``K``, ``U``, ``n``, ``r``, ``reference``),
    the reference modes (``lam``, ``_Vx``, ``_L``, ``_R``, ``omega_lo``, ``_ps``,
    ``_ps_line``), the reduced model (``_Mred``, ``_Cred``, ``_Kred``, ``_Ured``,
    ``_Lred``), ``_sketch`` (None until :meth:`_build_sketch`) and the methods ``_eval``,
    ``_cut_errors`` and ``_radius``.
    """

    def _ritz(self, cand: Candidate) -> np.ndarray:
        """Eigenvalues of the reduced model with the candidate (physical realisation, eq. 31
        without the outputs): ``[x, v, w_1 .. w_r]``, ``M_p v' = -K_p x - C_p v - U c w``."""
        A = self._ritz_matrix(cand)
        if A is None:
            Ur = self._Ured
            return physical_poles(self._Mred, self._Cred, self._Kred, location_of(Ur), cand.adm)
        return np.linalg.eigvals(A)

    def _ritz_batch(self, cands: list[Candidate]) -> list[np.ndarray]:
        """:meth:`_ritz` of many candidates: one stacked eigenvalue call per matrix size."""
        mats = self._ritz_matrices(cands)
        out: list[np.ndarray | None] = [None] * len(cands)
        sizes: dict[int, list[int]] = {}
        for i, A in enumerate(mats):
            if A is None:
                out[i] = self._ritz(cands[i])
            else:
                sizes.setdefault(A.shape[0], []).append(i)
        for idx in sizes.values():
            ev = np.linalg.eigvals(np.stack([mats[i] for i in idx]))
            for j, i in enumerate(idx):
                out[i] = ev[j]
        return out  # type: ignore[return-value]

    def _ritz_matrices(self, cands: list[Candidate]) -> list[np.ndarray | None]:
        """:meth:`_ritz_matrix` of many candidates: per number of device states one stacked
        solve with the reduced masses and one filled stack (one at a time if a mass of the
        stack is singular; None for that candidate)."""
        out: list[np.ndarray | None] = [None] * len(cands)
        groups: dict[int, list[int]] = {}
        for i, c in enumerate(cands):
            groups.setdefault(c.realisation[0].shape[0], []).append(i)
        for idx in groups.values():
            try:
                A = self._ritz_stack([cands[i] for i in idx])
            except np.linalg.LinAlgError:
                for i in idx:
                    try:
                        out[i] = self._ritz_stack([cands[i]])[0]
                    except np.linalg.LinAlgError:
                        out[i] = None
                continue
            for j, i in enumerate(idx):
                out[i] = A[j]
        return out

    def _ritz_stack(self, cs: list[Candidate]) -> np.ndarray:
        """State matrices (Q, N, N) of :meth:`_ritz` for candidates with the same number of
        device states; raises ``LinAlgError`` if a reduced mass (with the inerter) is
        singular."""
        Ur, Lr = self._Ured, self._Lred
        nr, r = Ur.shape
        Q, q = len(cs), cs[0].realisation[0].shape[0]
        b = np.array([c.b_inf for c in cs])[:, None, None]
        d = np.array([c.d for c in cs])[:, None, None]
        k = np.array([c.k0 for c in cs])[:, None, None]
        Mp = self._Mred[None] + b * Lr[None]
        rhs = [self._Kred[None] + k * Lr[None], self._Cred[None] + d * Lr[None]]
        if q:
            c1 = np.stack([c.realisation[2][0] for c in cs])  # (Q, q)
            rhs.append((Ur[None, :, :, None] * c1[:, None, None, :]).reshape(Q, nr, r * q))
        Mi = np.linalg.solve(Mp, np.concatenate(rhs, axis=2))
        N = 2 * nr + r * q
        A = np.zeros((Q, N, N))
        A[:, :nr, nr : 2 * nr] = np.eye(nr)
        A[:, nr : 2 * nr, :] = -Mi
        if q:
            A1 = np.stack([c.realisation[0] for c in cs])  # (Q, q, q)
            b1 = np.stack([c.realisation[1] for c in cs])  # (Q, q, 1)
            for j in range(r):
                rows = slice(2 * nr + j * q, 2 * nr + (j + 1) * q)
                A[:, rows, nr : 2 * nr] = b1 * Ur[None, :, j][:, None, :]
                A[:, rows, rows] = A1
        return A

    def _ritz_matrix(self, cand: Candidate) -> np.ndarray | None:
        """State matrix of :meth:`_ritz` (None: singular reduced mass with the inerter)."""
        return self._ritz_matrices([cand])[0]

    def _newton(
        self, cand: Candidate, s0: np.ndarray, known: np.ndarray | None = None
    ) -> tuple[np.ndarray, int]:
        """Refine zeros of ``f`` from ``s0``; returns the converged ones and the evaluations.

        ``known`` zeros (and their conjugates) are deflated: Newton's method then runs on
        ``f(s) / prod (s - z_j)``, so that starts which converged to a known zero reach the
        next one (e.g. two pole pairs 6e-8 apart, relative, of which the plain iteration
        found one from both starts)."""
        zs, ne = self._newton_batch(CandidateBatch.of([cand]), np.asarray(s0, dtype=complex),
                                    np.zeros(np.size(s0), dtype=int), known)  # fmt: skip
        return zs[0], int(ne[0])

    def _eval_auto(
        self, cb: CandidateBatch, s: np.ndarray, k: np.ndarray, tol: float = 1e-12
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_eval` with every mode, or with the line's cheaper sum at the points whose
        modulus it is checked at to ``tol`` (:meth:`_cut_errors`)."""
        if self._ps_line is self._ps:
            return self._eval(cb, s, k)
        cheap = self._cut_errors(np.abs(s)) <= tol
        if np.all(cheap):
            return self._eval(cb, s, k, ps=self._ps_line)
        if not np.any(cheap):
            return self._eval(cb, s, k)
        lf = np.empty(s.size, dtype=complex)
        g = np.empty(s.size, dtype=complex)
        for sel, ps in ((cheap, self._ps_line), (~cheap, self._ps)):
            lf[sel], g[sel] = self._eval(cb, s[sel], k[sel], ps=ps)
        return lf, g

    def _newton_batch(
        self, cb: CandidateBatch, s0: np.ndarray, k: np.ndarray, known: np.ndarray | None = None
    ) -> tuple[list[np.ndarray], np.ndarray]:
        """:meth:`_newton` for starting points ``s0`` of candidates ``k``: per candidate the
        converged zeros (deduplicated, by decreasing real part) and the evaluations.
        ``known`` zeros are deflated for every point (see :meth:`_newton`)."""
        nq = len(cb.cands)
        s = np.asarray(s0, dtype=complex).copy()
        defl = np.zeros(0, dtype=complex)
        if known is not None and np.size(known):
            kz = np.asarray(known, dtype=complex).ravel()
            defl = np.concatenate([kz, kz[kz.imag != 0].conj()])
        done = np.zeros(s.size, dtype=bool)
        good = np.zeros(s.size, dtype=bool)
        n_eval = np.zeros(nq, dtype=int)
        floor = 1e-9 * self.omega_lo
        last = np.full(s.size, np.inf)
        for _ in range(60):
            act = np.flatnonzero(~done)
            if act.size == 0:
                break
            _, g = self._eval_auto(cb, s[act], k[act])
            n_eval += np.bincount(k[act], minlength=nq)
            with np.errstate(all="ignore"):
                if defl.size:
                    g = g - np.sum(1.0 / (s[act, None] - defl[None, :]), axis=1)
                step = 1.0 / g
            bad = ~np.isfinite(step)
            step[bad] = 0.0
            s[act] = s[act] - step
            rel = np.abs(step) / (np.abs(s[act]) + floor)
            last[act] = np.where(bad, np.inf, rel)
            conv = rel <= 1e-12
            done[act[bad]] = True
            fin = conv & ~bad
            done[act[fin]] = True
            good[act[fin]] = True
        # stagnated at the noise level of f (reference far from the candidate): keep, and
        # let the residual check against the full matrices decide
        good |= ~done & (last <= 1e-7)
        s = np.where(np.abs(s.imag) <= 1e-12 * (np.abs(s) + floor), s.real + 0j, s)
        res = []
        for q in range(nq):
            z = s[good & (k == q)]
            # deduplicate
            out: list[complex] = []
            for zi in z[np.argsort(-z.real)] if z.size else z:
                if all(abs(zi - zj) > 1e-9 * (abs(zi) + self.omega_lo) for zj in out):
                    out.append(complex(zi))
            res.append(np.array(out, dtype=complex))
        return res, n_eval

    def _residual(self, cand: Candidate, p: complex) -> float:
        """Relative residual of one pole ``p``; see :meth:`_residuals`."""
        return float(self._residuals([cand], np.array([p], dtype=complex))[0])

    def _residuals(self, cands: list[Candidate], p: np.ndarray) -> np.ndarray:
        """Relative residual of ``p`` with the full matrices, O(n^2).

        ``||D(p) x|| / (|p|^2 ||M0 x|| + |p| ||C0 x|| + ||K0 x|| + |p Y(p)| ||Lm x||)``: how
        far the four terms of ``D(p) x`` are from cancelling, for the eigenvector
        ``x = D_ref(p)^-1 U alpha`` rebuilt from the modes. Its floor grows with the
        spread of the model (about 1e-14 for the 17-DOF vehicle, 1e-9 to 1e-8 for the
        flexible carbody with 600 to 2000 DOFs and modes up to 1e8 rad/s), so it is a check
        against gross errors (a point that is no pole at all); the local argument-principle
        count of :meth:`_local_count` certifies the pole itself. The scale also holds the
        first-order change of ``D(s) x`` over the certified radius (:meth:`_radius`):
        within about that distance of a device pole ``s Y(s)`` turns so fast that a pole
        exact to rounding in ``s`` would otherwise fail (four relaxation poles 3e-10 1/s
        from ``-c/b`` of a series damper-inerter: 1.3e-6 without this term, 3e-8 with it;
        away from device poles the term changes the residual by a factor ``1 + 2e-8``).
        """
        p = np.asarray(p, dtype=complex).ravel()
        P, r = p.size, self.r
        if P == 0:
            return np.zeros(0)
        cb = CandidateBatch.of(list(cands))
        k = np.arange(P)
        hs, hp = cb.h(p, k)
        Gp = np.empty((P, r * r), dtype=complex)
        cheap = (
            self._cut_errors(np.abs(p)) <= 1e-12
            if self._ps_line is not self._ps
            else np.zeros(P, dtype=bool)
        )
        for sel, ps in ((cheap, self._ps_line), (~cheap, self._ps)):
            if np.any(sel):
                Gp[sel] = ps.evaluate(p[sel], derivative=False)[0]
        Tm = np.eye(r)[None] + hs[:, None, None] * Gp.reshape(P, r, r)
        _, _, vh = np.linalg.svd(Tm)
        alpha = vh[:, -1].conj()  # (P, r)
        c = (self._R @ alpha.T) / (p[None, :] - self.lam[:, None])  # (N, P) modal coordinates
        pY = p * np.array([complex(cd.adm(pi)) for cd, pi in zip(cands, p, strict=True)])
        Utx = self._L @ c  # U^T x, exact
        if self._sketch is None:
            x = self._Vx @ c  # (n, P)
            xr = np.hstack([x.real, x.imag])  # real products: no complex copy of M, C, K

            def mul(A: np.ndarray) -> np.ndarray:
                y = A @ xr
                return y[:, :P] + 1j * y[:, P:]

            yM, yC, yK, yU = mul(self.M), mul(self.C), mul(self.K), self.U @ Utx
        else:
            S, SU = self._sketch
            yM, yC, yK = np.split(S @ c, 3)
            yU = SU @ Utx
        terms = (p * p * yM, p * yC, yK, pY * yU)
        Dx = terms[0] + terms[1] + terms[2] + terms[3]
        scale = sum(np.linalg.norm(t, axis=0) for t in terms)
        # what D(s) x changes by (first order) as s moves within the radius that the local
        # count certifies the pole to: next to a device pole, s Y(s) turns over that
        # distance, and a pole accurate to rounding in s would fail a test on s Y alone
        b_ref, d_ref, _ = self.reference
        dpY = hp + 2.0 * b_ref * p + d_ref  # d(s Y)/ds = h' + d(s Y_ref,poly)/ds
        rho = self._radius(p)
        scale = scale + rho * (
            2.0 * np.abs(p) * np.linalg.norm(yM, axis=0)
            + np.linalg.norm(yC, axis=0)
            + np.abs(dpY) * np.linalg.norm(yU, axis=0)
        )
        with np.errstate(all="ignore"):
            return np.where(scale > 0, np.linalg.norm(Dx, axis=0) / scale, np.inf)

    def _build_sketch(self, rows: int) -> None:
        """Random projections ``W M0 V_x``, ``W C0 V_x``, ``W K0 V_x``, ``W U`` for the residual.

        ``W`` (rows x n, Gaussian, fixed seed) maps every ``n``-vector of the residual to
        ``rows`` numbers, so the per-candidate residual costs ``O(rows N)`` instead of
        ``O(n^2)``. For any fixed vector ``y``, ``||W y|| / ||y||`` concentrates around 1
        (a chi distribution with ``rows`` degrees of freedom: with 16 rows it lies in
        ``[0.5, 1.5]`` with probability about 0.99, in ``[0.2, 2]`` with probability above
        0.9999), which is ample for a check whose
        tolerance (1e-6) sits two or more decades above the residual's floor.
        """
        rng = np.random.default_rng(20181)
        W = rng.standard_normal((rows, self.n)) / math.sqrt(rows)
        Vx = self._Vx
        # one stacked (3 rows x N) matrix: a single product per residual
        S = np.vstack([(W @ A) @ Vx for A in (self.M, self.C, self.K)])
        self._sketch = (S, W @ self.U)
