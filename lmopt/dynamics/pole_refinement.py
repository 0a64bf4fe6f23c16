"""Steps 1 and 2 of the fast least-damped pole (:mod:`lmopt.dynamics.stability`).

The Ritz values of the reduced model with the candidate (the starting points), Newton's
method on the exact ``f = det(I + h G)`` from them, and the residual check of a refined
pole against the full matrices (through a fixed random projection for large models):
:class:`PoleRefinement`, a component built on the
:class:`~lmopt.dynamics.reference_modes.ReferenceModes` of one operating point.

Units: s and poles in rad/s, ``M`` in kg, ``C`` in Ns/m, ``K`` in N/m.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from lmopt.dynamics.argument_principle import Candidate, CandidateBatch
from lmopt.dynamics.column_candidate import ColumnCandidate
from lmopt.dynamics.dense_poles import location_of
from lmopt.dynamics.group_location import GroupedLocation, grouped_location
from lmopt.dynamics.reference_modes import ReferenceModes
from lmopt.dynamics.statespace import physical_poles

__all__ = ["PoleRefinement"]


class PoleRefinement:
    """Ritz values, Newton's method and the residual check on the reference ``modes``.

    Parameters
    ----------
    modes:
        The reference modes of the operating point.
    n_modes, n_least_damped:
        Reference modes of smallest modulus, and further ones of largest real part, kept
        in the reduced model whose dense eigenvalues (the Ritz values) start Newton's
        method.
    sketch_rows, sketch_above:
        For ``n > sketch_above``, the residual is computed through a fixed random
        projection with ``sketch_rows`` rows (:meth:`_build_sketch`); 0 rows: always the
        full residual.

    Attributes
    ----------
    T:
        The reduced model's basis (n x k, orthonormal columns); ``Mred``, ``Cred``, ``Kred``
        (k x k), ``Ured`` (k x r) and ``Lred = Ured Ured^T`` the projected model.
    sketch:
        ``(S, W U)`` of the sketched residual, or None (the full residual).
    """

    def __init__(
        self,
        modes: ReferenceModes,
        n_modes: int = 10,
        n_least_damped: int = 4,
        sketch_rows: int = 16,
        sketch_above: int = 300,
    ) -> None:
        self.modes = modes
        self._build_reduced(int(n_modes), int(n_least_damped))
        self.sketch: tuple[np.ndarray, ...] | None = None
        if sketch_rows and modes.n > sketch_above:
            self._build_sketch(int(sketch_rows))

    def _build_reduced(self, n_modes: int, n_least: int) -> None:
        md = self.modes
        base = md.base
        n, lam = md.n, md.lam
        order = np.argsort(np.abs(lam), kind="stable")
        keep = set(order[: min(n_modes, lam.size)].tolist())
        keep |= set(np.argsort(-lam.real, kind="stable")[: min(n_least, lam.size)].tolist())
        idx = np.array(sorted(keep), dtype=int)
        cols = [md.Vx[:, idx].real, md.Vx[:, idx].imag]
        wc = float(np.max(np.abs(lam[idx]))) if idx.size else md.omega_lo
        # static (s0 = 0) and one dynamic correction D_ref(s0)^-1 U (modal acceleration)
        for s0 in (0.0, 1j * max(wc, md.omega_lo)):
            D0 = s0 * s0 * md.Mr + s0 * md.Cr + md.Kr
            with np.errstate(all="ignore"):
                try:
                    X = np.linalg.solve(D0, base.U.astype(complex))
                except np.linalg.LinAlgError:
                    continue
            if np.all(np.isfinite(X)):
                cols += [X.real, X.imag]
        B = np.hstack(cols)
        nrm = np.linalg.norm(B, axis=0)
        B = B[:, nrm > 0] / nrm[nrm > 0]
        Q, sv, _ = np.linalg.svd(B, full_matrices=False)
        T = Q[:, sv > 1e-10 * sv[0]] if sv.size else np.zeros((n, 0))
        if T.shape[1] >= n:
            T = np.eye(n)
        self.T = T
        self.Mred = T.T @ base.M @ T
        self.Cred = T.T @ base.C @ T
        self.Kred = T.T @ base.K @ T
        self.Ured = T.T @ base.U
        self.Lred = self.Ured @ self.Ured.T

    def ritz(self, cand: Candidate) -> np.ndarray:
        """Eigenvalues of the reduced model with the candidate (physical realisation, eq. 31
        without the outputs): ``[x, v, w_1 .. w_r]``, ``M_p v' = -K_p x - C_p v - U c w``."""
        if isinstance(cand, ColumnCandidate):  # device groups: each group on its columns
            return physical_poles(
                self.Mred, self.Cred, self.Kred, self._grouped_location(cand), cand.adm
            )
        A = self._ritz_matrix(cand)
        if A is None:
            Ur = self.Ured
            return physical_poles(self.Mred, self.Cred, self.Kred, location_of(Ur), cand.adm)
        return np.linalg.eigvals(A)

    def ritz_batch(self, cands: list[Candidate]) -> list[np.ndarray]:
        """:meth:`ritz` of many candidates: one stacked eigenvalue call per matrix size."""
        if any(isinstance(c, ColumnCandidate) for c in cands):
            return [self.ritz(c) for c in cands]
        mats = self._ritz_matrices(cands)
        out: list[np.ndarray | None] = [None] * len(cands)
        sizes: dict[int, list[int]] = {}
        for i, A in enumerate(mats):
            if A is None:
                out[i] = self.ritz(cands[i])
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
        """State matrices (Q, N, N) of :meth:`ritz` for candidates with the same number of
        device states; raises ``LinAlgError`` if a reduced mass (with the inerter) is
        singular."""
        Ur, Lr = self.Ured, self.Lred
        nr, r = Ur.shape
        Q, q = len(cs), cs[0].realisation[0].shape[0]
        b = np.array([c.b_inf for c in cs])[:, None, None]
        d = np.array([c.d for c in cs])[:, None, None]
        k = np.array([c.k0 for c in cs])[:, None, None]
        Mp = self.Mred[None] + b * Lr[None]
        rhs = [self.Kred[None] + k * Lr[None], self.Cred[None] + d * Lr[None]]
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
        """State matrix of :meth:`ritz` (None: singular reduced mass with the inerter)."""
        return self._ritz_matrices([cand])[0]

    def newton(
        self, cand: Candidate, s0: np.ndarray, known: np.ndarray | None = None
    ) -> tuple[np.ndarray, int]:
        """Refine zeros of ``f`` from ``s0``; returns the converged ones and the evaluations.

        ``known`` zeros (and their conjugates) are deflated: Newton's method then runs on
        ``f(s) / prod (s - z_j)``, so that starts which converged to a known zero reach the
        next one (e.g. two pole pairs 6e-8 apart, relative, of which the plain iteration
        found one from both starts)."""
        zs, ne = self.newton_batch(cand.stack([cand]), np.asarray(s0, dtype=complex),
                                    np.zeros(np.size(s0), dtype=int), known)  # fmt: skip
        return zs[0], int(ne[0])

    def log_f_auto(
        self, cb: CandidateBatch, s: np.ndarray, k: np.ndarray, tol: float = 1e-12
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`log_f_at` with every mode, or with the line's cheaper sum at the points whose
        modulus it is checked at to ``tol`` (:meth:`cut_errors`)."""
        if self.modes.ps_line is self.modes.ps:
            return self.modes.log_f_at(cb, s, k)
        cheap = self.modes.cut_errors(np.abs(s)) <= tol
        if np.all(cheap):
            return self.modes.log_f_at(cb, s, k, ps=self.modes.ps_line)
        if not np.any(cheap):
            return self.modes.log_f_at(cb, s, k)
        lf = np.empty(s.size, dtype=complex)
        g = np.empty(s.size, dtype=complex)
        for sel, ps in ((cheap, self.modes.ps_line), (~cheap, self.modes.ps)):
            lf[sel], g[sel] = self.modes.log_f_at(cb, s[sel], k[sel], ps=ps)
        return lf, g

    def newton_batch(
        self, cb: CandidateBatch, s0: np.ndarray, k: np.ndarray, known: np.ndarray | None = None
    ) -> tuple[list[np.ndarray], np.ndarray]:
        """:meth:`newton` for starting points ``s0`` of candidates ``k``: per candidate the
        converged zeros (deduplicated, by decreasing real part) and the evaluations.
        ``known`` zeros are deflated for every point (see :meth:`newton`)."""
        nq = len(cb.cands)
        s = np.asarray(s0, dtype=complex).copy()
        defl = np.zeros(0, dtype=complex)
        if known is not None and np.size(known):
            kz = np.asarray(known, dtype=complex).ravel()
            defl = np.concatenate([kz, kz[kz.imag != 0].conj()])
        done = np.zeros(s.size, dtype=bool)
        good = np.zeros(s.size, dtype=bool)
        n_eval = np.zeros(nq, dtype=int)
        floor = 1e-9 * self.modes.omega_lo
        last = np.full(s.size, np.inf)
        for _ in range(60):
            act = np.flatnonzero(~done)
            if act.size == 0:
                break
            _, g = self.log_f_auto(cb, s[act], k[act])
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
                if all(abs(zi - zj) > 1e-9 * (abs(zi) + self.modes.omega_lo) for zj in out):
                    out.append(complex(zi))
            res.append(np.array(out, dtype=complex))
        return res, n_eval

    def residual(self, cand: Candidate, p: complex) -> float:
        """Relative residual of one pole ``p``; see :meth:`residuals`."""
        return float(self.residuals([cand], np.array([p], dtype=complex))[0])

    def residuals(self, cands: list[Candidate], p: np.ndarray) -> np.ndarray:
        """Relative residual of ``p`` with the full matrices, O(n^2).

        ``||D(p) x|| / (|p|^2 ||M0 x|| + |p| ||C0 x|| + ||K0 x|| + |p Y(p)| ||Lm x||)``: how
        far the four terms of ``D(p) x`` are from cancelling, for the eigenvector
        ``x = D_ref(p)^-1 U alpha`` rebuilt from the modes. Its floor grows with the
        spread of the model (about 1e-14 for the 17-DOF vehicle, 1e-9 to 1e-8 for the
        flexible carbody with 600 to 2000 DOFs and modes up to 1e8 rad/s), so it is a check
        against gross errors (a point that is no pole at all); the local argument-principle
        count of :meth:`~lmopt.dynamics.pole_certification.PoleCertification.local_count`
        certifies the pole itself. The scale also holds the
        first-order change of ``D(s) x`` over the certified radius (:meth:`radius`):
        within about that distance of a device pole ``s Y(s)`` turns so fast that a pole
        exact to rounding in ``s`` would otherwise fail (four relaxation poles 3e-10 1/s
        from ``-c/b`` of a series damper-inerter: 1.3e-6 without this term, 3e-8 with it;
        away from device poles the term changes the residual by a factor ``1 + 2e-8``).
        """
        p = np.asarray(p, dtype=complex).ravel()
        P, r = p.size, self.modes.r
        if P == 0:
            return np.zeros(0)
        cands = list(cands)
        columns = isinstance(cands[0], ColumnCandidate)
        cb = cands[0].stack(cands)
        k = np.arange(P)
        hs, hp = cb.h(p, k)
        Gp = np.empty((P, r * r), dtype=complex)
        cheap = (
            self.modes.cut_errors(np.abs(p)) <= 1e-12
            if self.modes.ps_line is not self.modes.ps
            else np.zeros(P, dtype=bool)
        )
        for sel, ps in ((cheap, self.modes.ps_line), (~cheap, self.modes.ps)):
            if np.any(sel):
                Gp[sel] = ps.evaluate(p[sel], derivative=False)[0]
        hsx = hs[:, :, None] if columns else hs[:, None, None]
        Tm = np.eye(r)[None] + hsx * Gp.reshape(P, r, r)
        _, _, vh = np.linalg.svd(Tm)
        alpha = vh[:, -1].conj()  # (P, r)
        md, base = self.modes, self.modes.base
        c = (md.R @ alpha.T) / (p[None, :] - md.lam[:, None])  # (N, P) modal coordinates
        Utx = self.modes.L @ c  # U^T x, exact
        if columns:  # s U diag(Y_col) U^T x: each column's force by its own Y
            pYc = p[:, None] * np.concatenate(
                [cd.column_values(np.array([pi])) for cd, pi in zip(cands, p, strict=True)]
            )
            w = pYc.T * Utx  # (r, P)
        else:
            pY = p * np.array([complex(cd.adm(pi)) for cd, pi in zip(cands, p, strict=True)])
            w = Utx
        if self.sketch is None:
            x = self.modes.Vx @ c  # (n, P)
            xr = np.hstack([x.real, x.imag])  # real products: no complex copy of M, C, K

            def mul(A: np.ndarray) -> np.ndarray:
                y = A @ xr
                return y[:, :P] + 1j * y[:, P:]

            yM, yC, yK, yU = mul(base.M), mul(base.C), mul(base.K), base.U @ w
        else:
            S, SU = self.sketch
            yM, yC, yK = np.split(S @ c, 3)
            yU = SU @ w
        terms = (p * p * yM, p * yC, yK, yU if columns else pY * yU)
        Dx = terms[0] + terms[1] + terms[2] + terms[3]
        scale = sum(np.linalg.norm(t, axis=0) for t in terms)
        # what D(s) x changes by (first order) as s moves within the radius that the local
        # count certifies the pole to: next to a device pole, s Y(s) turns over that
        # distance, and a pole accurate to rounding in s would fail a test on s Y alone
        b_ref, d_ref, _ = self.modes.reference
        rho = self.modes.radius(p)
        if columns:  # d(s Y_col)/ds per column, on that column's part of U^T x
            dpY = hp + 2.0 * b_ref * p[:, None] + d_ref  # (P, r)
            wd = dpY.T * Utx
            dU = np.linalg.norm(base.U @ wd if self.sketch is None else self.sketch[1] @ wd, axis=0)
        else:
            dpY = hp + 2.0 * b_ref * p + d_ref  # d(s Y)/ds = h' + d(s Y_ref,poly)/ds
            dU = np.abs(dpY) * np.linalg.norm(yU, axis=0)
        scale = scale + rho * (
            2.0 * np.abs(p) * np.linalg.norm(yM, axis=0) + np.linalg.norm(yC, axis=0) + dU
        )
        with np.errstate(all="ignore"):
            return np.where(scale > 0, np.linalg.norm(Dx, axis=0) / scale, np.inf)

    def _grouped_location(self, cand: ColumnCandidate) -> GroupedLocation:
        """The reduced model's device locations split into the candidate's groups."""
        ends = np.cumsum((0, *cand.columns))
        parts = [location_of(self.Ured[:, a:b]) for a, b in itertools.pairwise(ends)]
        return grouped_location([f"g{i}" for i in range(len(parts))], parts)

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
        W = rng.standard_normal((rows, self.modes.n)) / math.sqrt(rows)
        Vx = self.modes.Vx
        # one stacked (3 rows x N) matrix: a single product per residual
        base = self.modes.base
        S = np.vstack([(W @ A) @ Vx for A in (base.M, base.C, base.K)])
        self.sketch = (S, W @ base.U)
