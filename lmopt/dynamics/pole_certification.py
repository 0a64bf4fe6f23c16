"""Step 3 of the fast least-damped pole (:mod:`lmopt.dynamics.stability`): certification.

The argument principle on the circle ``|s - p| = rho`` around a refined pole (at least
one candidate pole inside) and along the line ``Re s = Re p + delta`` (no candidate pole
to its right), the phase of ``f`` tracked by adaptive bisection with every path of every
candidate of a batch advancing together: :class:`PoleCertification`, a component built on
the :class:`~lmopt.dynamics.reference_modes.ReferenceModes` of one operating point.

Units: s and poles in rad/s (1/s for real parts).
"""

from __future__ import annotations

import bisect
import cmath
import math

import numpy as np

from lmopt.dynamics.argument_principle import (
    Candidate,
    CandidateBatch,
    CertifyJob,
    PathTable,
    TrackedPath,
    accept_intervals,
    deflation_pairs,
    deflation_per_point,
    deflation_shift,
    nearest_distance,
    wrap_angle,
)
from lmopt.dynamics.reference_modes import ReferenceModes

__all__ = ["PoleCertification"]

_CIRCLE_T0 = np.linspace(0.0, 2.0 * math.pi, 9)
_CIRCLE_T0.flags.writeable = False


class PoleCertification:
    """The argument-principle counts on the reference ``modes``: the local circle around a
    refined pole, the line right of it, and the tracking of their phase.

    Parameters
    ----------
    modes:
        The reference modes of the operating point.
    grid_density:
        Initial samples per unit of ``u = asinh(omega / omega_lo)`` on a line.
    max_evaluations:
        Budget of evaluations of ``f`` per candidate for one tracking.
    """

    def __init__(
        self, modes: ReferenceModes, grid_density: float = 1.5, max_evaluations: int = 20000
    ) -> None:
        self.modes = modes
        self.grid_density = float(grid_density)
        self.max_evaluations = int(max_evaluations)

    def circle(self, p: complex, rho: float, cand: int = 0) -> TrackedPath:
        """The circle ``|s - p| = rho`` as a tracked path (9 starting samples)."""
        # the line's G is used on the circle too where its error is below 1e-11 (the circle's
        # radius is 1e-8 |p|: |f| on it is about 1e-8 of its size, far above that change)
        use_cut = self.modes.cut_error_at(np.array([abs(p) + rho])) <= 1e-11
        return TrackedPath(complex(p), float(rho), True, _CIRCLE_T0, None, use_cut, cand)

    def circle_count(
        self, cand: Candidate, p: complex, rho: float, out: tuple[float, complex, complex] | None
    ) -> int | None:
        """Candidate poles in ``|s - p| < rho`` from the tracked circle (None: unresolved)."""
        if out is None:
            return None
        w = out[0] / (2.0 * math.pi)
        if abs(w - round(w)) > 0.1:
            return None
        # reference modes within rho of p: among those whose imaginary part is within rho
        by_imag = self.modes.lam_by_imag
        lo = bisect.bisect_left(self.modes.lam_imag_sorted, p.imag - rho)
        hi = bisect.bisect_right(self.modes.lam_imag_sorted, p.imag + rho)
        inside_ref = int(np.sum(np.abs(by_imag[lo:hi] - p) < rho)) if hi > lo else 0
        counted = cand.counted_device_poles(self.modes.r)
        inside_dev = sum(abs(d - p) < rho for d in counted.tolist())
        return int(round(w) + inside_ref + inside_dev)

    def local_count(self, cand: Candidate, p: complex, rho: float) -> tuple[int | None, int]:
        """Certified number of candidate poles in the disc ``|s - p| < rho`` (argument principle).

        ``rho`` in rad/s; the circle is tracked as in :meth:`track`.
        """
        (out,), n_eval = self.track(cand.stack([cand]), [self.circle(p, rho)])
        return self.circle_count(cand, p, rho, out), int(n_eval[0])

    def certify(
        self,
        cand: Candidate,
        p: complex,
        refined: bool,
        zeros: np.ndarray,
        seeds: np.ndarray,
    ) -> tuple[int | None, int | None, float, int]:
        """Local count around ``p`` (if ``refined``) and the count right of ``Re p + delta``.

        Both paths are tracked together (:meth:`track`). Returns ``(local count or None,
        count right or None, sigma, evaluations)``; the local count is 1 by construction for
        a pole known exactly (``refined`` False).
        """
        job = self.certify_paths(cand, p, refined, zeros, seeds, 0)
        if not job.paths:
            return (None if refined else 1), None, job.sigma, 0
        outs, n_eval = self.track(cand.stack([cand]), job.paths)
        local, cnt = self.certify_counts(cand, job, outs)
        return local, cnt, job.sigma, int(n_eval[0])

    def certify_paths(
        self,
        cand: Candidate,
        p: complex,
        refined: bool,
        zeros: np.ndarray,
        seeds: np.ndarray,
        ci: int,
        near: np.ndarray | None = None,
    ) -> CertifyJob:
        """The paths of :meth:`certify` (candidate index ``ci`` in its batch); ``near``, if
        given, is ``nearest_distance(seeds, self.modes.lam_by_imag)`` (computed for a whole
        batch at once)."""
        rho = float(self.modes.radius(p))
        sigma = p.real + rho
        if seeds.size:
            # a seed nearly cancelled by a reference mode (distance under a tenth of its
            # distance to the line) marks a pole-zero pair on one side of the line: its phase
            # feature is small and cannot change the count, so no sample is placed there
            if near is None:
                near = nearest_distance(seeds, self.modes.lam_by_imag)
            seeds = seeds[near >= 0.1 * np.maximum(sigma - seeds.real, 0.0)]
        rows = self.line_deflation(sigma, zeros)
        line = self.line(cand, sigma, rows, seeds, ci)
        paths = [] if line is None else [line[0]]
        if refined:
            paths.append(self.circle(p, rho, ci))
        return CertifyJob(p, rho, sigma, refined, paths, None if line is None else line[1])

    def certify_counts(
        self, cand: Candidate, job: CertifyJob, outs: list
    ) -> tuple[int | None, int | None]:
        """``(local count, count right)`` of a tracked :class:`CertifyJob`."""
        if not job.paths:
            return (None if job.refined else 1), None
        cnt = (
            None
            if job.c is None
            else self.line_count(
                cand, job.sigma, job.c, outs[0], deflation_shift(job.paths[0].deflate, job.sigma)
            )
        )
        local = self.circle_count(cand, job.p, job.rho, outs[-1]) if job.refined else 1
        return local, cnt

    def track(
        self, cb: CandidateBatch, paths: list[TrackedPath], evaluate=None
    ) -> tuple[list[tuple[float, complex, complex] | None], np.ndarray]:
        """Continuous change of ``arg f`` along paths ``t -> s(t)`` by adaptive bisection.

        All paths advance together, so each round of bisection is one evaluation of ``f``
        at the midpoints of every pending sub-interval of every path (from the second round
        on also at their quarter points, so that a failed sub-interval's halves are tested
        in the same round: fewer rounds, the same acceptance tests). A sub-interval
        ``[a, b]`` with midpoint ``m`` is accepted when both half-steps turn by less than
        pi/4 and the Simpson and trapezoid integrals of ``d log f / dt`` agree with the
        sampled changes of ``log f`` (0.05 and 0.2); otherwise it is bisected. Returns, per
        path, ``(total phase change, log f(t0[0]), log f(t0[-1]))`` or None when values are
        not finite or an interval cannot be resolved (all pending paths of a candidate: None
        when its budget is exhausted), and the number of evaluations per candidate of ``cb``
        (the paths of several candidates advance together, each candidate with its own
        budget :attr:`max_evaluations`). ``evaluate(cb, table, t, k)``, when given, replaces
        :meth:`log_f_paths` (e.g. the shared line of
        :mod:`lmopt.dynamics.stability_verdict`).
        """
        ev = self.log_f_paths if evaluate is None else evaluate
        n_p = len(paths)
        nq = len(cb.cands)
        pc = np.array([pa.cand for pa in paths], dtype=int)
        sizes = [pa.t0.size for pa in paths]
        offs = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        t = np.concatenate([pa.t0 for pa in paths])
        k = np.repeat(np.arange(n_p), sizes)
        tab = PathTable.of(paths)
        F, D = ev(cb, tab, t, k)
        n_eval = np.bincount(pc[k], minlength=nq)
        alive = np.ones(n_p, dtype=bool)
        for i in range(n_p):
            seg = slice(offs[i], offs[i + 1])
            if not (np.all(np.isfinite(F[seg])) and np.all(np.isfinite(D[seg]))):
                alive[i] = False
        ia = np.concatenate([np.arange(offs[i], offs[i + 1] - 1) for i in range(n_p)])
        ia = ia.astype(int)
        ua, ub, ka = t[ia], t[ia + 1], k[ia]
        Fa, Fb, Da, Db = F[ia], F[ia + 1], D[ia], D[ia + 1]
        keep = alive[ka]
        ua, ub, ka, Fa, Fb, Da, Db = (x[keep] for x in (ua, ub, ka, Fa, Fb, Da, Db))
        total = np.zeros(n_p)
        min_width = np.array([1e-14 * max(float(pa.t0[-1] - pa.t0[0]), 1e-300) for pa in paths])

        def settle(test: tuple[np.ndarray, np.ndarray], k: np.ndarray, width: np.ndarray):
            """Add the accepted phase changes; mask of the failed intervals still alive (a
            path whose failed interval is already too narrow is given up)."""
            ok, inc = test
            total[:] += np.bincount(k[ok], weights=inc[ok], minlength=n_p)
            narrow = ~ok & (width < min_width[k])
            if np.any(narrow):
                alive[np.unique(k[narrow])] = False
            return ~ok & alive[k]

        first = True
        while ua.size:
            # after the first round an interval that failed is likely to fail again: its
            # quarter points are evaluated with its midpoint, so one round tests two levels
            spec = not first
            new_c = np.bincount(pc[ka], minlength=nq) * (3 if spec else 1)
            over = n_eval + new_c > self.max_evaluations
            if np.any(over):  # those candidates' pending paths are given up
                dead = over[pc[ka]]
                alive[np.unique(ka[dead])] = False
                new_c[over] = 0
                live = ~dead
                ua, ub, ka, Fa, Fb, Da, Db = (x[live] for x in (ua, ub, ka, Fa, Fb, Da, Db))
                if not ua.size:
                    break
            um = 0.5 * (ua + ub)
            if spec:
                ul, ur = 0.5 * (ua + um), 0.5 * (um + ub)
                P = ua.size
                Fx, Dx = ev(cb, tab, np.concatenate([um, ul, ur]), np.concatenate([ka, ka, ka]))
                Fm, Fl, Fr = Fx[:P], Fx[P : 2 * P], Fx[2 * P :]
                Dm, Dl, Dr = Dx[:P], Dx[P : 2 * P], Dx[2 * P :]
            else:
                Fm, Dm = ev(cb, tab, um, ka)
            n_eval += new_c
            first = False
            new_k = np.concatenate([ka, ka, ka]) if spec else ka
            new_F = np.concatenate([Fm, Fl, Fr]) if spec else Fm
            new_D = np.concatenate([Dm, Dl, Dr]) if spec else Dm
            fin = np.isfinite(new_F) & np.isfinite(new_D)
            if not np.all(fin):  # a path through a pole (or an overflow): unresolved
                alive[np.unique(new_k[~fin])] = False
            sel = settle(accept_intervals(Fa, Fm, Fb, Da, Dm, Db, ub - ua), ka, ub - ua)
            # the two halves of every failed interval
            ka2 = np.concatenate([ka[sel], ka[sel]])
            ua2 = np.concatenate([ua[sel], um[sel]])
            ub2 = np.concatenate([um[sel], ub[sel]])
            Fa2 = np.concatenate([Fa[sel], Fm[sel]])
            Fb2 = np.concatenate([Fm[sel], Fb[sel]])
            Da2 = np.concatenate([Da[sel], Dm[sel]])
            Db2 = np.concatenate([Dm[sel], Db[sel]])
            if spec:  # test the halves now, with the quarter points as their midpoints
                Fq = np.concatenate([Fl[sel], Fr[sel]])
                Dq = np.concatenate([Dl[sel], Dr[sel]])
                test = accept_intervals(Fa2, Fq, Fb2, Da2, Dq, Db2, ub2 - ua2)
                keep = settle(test, ka2, ub2 - ua2)
                # failed halves split again at their (known) quarter points
                uq = np.concatenate([ul[sel], ur[sel]])[keep]
                kk = ka2[keep]
                ua = np.concatenate([ua2[keep], uq])
                ub = np.concatenate([uq, ub2[keep]])
                ka = np.concatenate([kk, kk])
                Fa = np.concatenate([Fa2[keep], Fq[keep]])
                Fb = np.concatenate([Fq[keep], Fb2[keep]])
                Da = np.concatenate([Da2[keep], Dq[keep]])
                Db = np.concatenate([Dq[keep], Db2[keep]])
            else:
                keep = alive[ka2]
                ua, ub, ka = ua2[keep], ub2[keep], ka2[keep]
                Fa, Fb, Da, Db = Fa2[keep], Fb2[keep], Da2[keep], Db2[keep]
        out: list[tuple[float, complex, complex] | None] = []
        for i in range(n_p):
            out.append(
                (float(total[i]), complex(F[offs[i]]), complex(F[offs[i + 1] - 1]))
                if alive[i]
                else None
            )
        return out, n_eval

    def log_f_paths(
        self, cb: CandidateBatch, paths: list[TrackedPath] | PathTable, t: np.ndarray, k: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``log f`` and ``d log f / dt`` at parameters ``t`` of paths ``k`` (one ``f`` call)."""
        tab = paths if isinstance(paths, PathTable) else PathTable.of(paths)
        circ = tab.circle[k]
        c0, a = tab.centre[k], tab.scale[k]
        s = np.empty(t.size, dtype=complex)
        ds = np.empty(t.size, dtype=complex)
        if np.any(circ):
            e = np.exp(1j * t[circ])
            s[circ] = c0[circ] + a[circ] * e
            ds[circ] = 1j * a[circ] * e
        ln = ~circ
        if np.any(ln):
            s[ln] = c0[ln] + 1j * a[ln] * np.sinh(t[ln])
            ds[ln] = 1j * a[ln] * np.cosh(t[ln])
        kc = tab.cand[k]
        if self.modes.ps_line is self.modes.ps:
            lf, g = self.modes.log_f_at(cb, s, kc)
        else:  # the line with the near-sum cut, the rest (circles) with every mode
            on_line = tab.line[k]
            lf = np.empty(t.size, dtype=complex)
            g = np.empty(t.size, dtype=complex)
            for sel, ps in ((on_line, self.modes.ps_line), (~on_line, self.modes.ps)):
                if np.any(sel):
                    lf[sel], g[sel] = self.modes.log_f_at(cb, s[sel], kc[sel], ps=ps)
        if tab.deflate is not None:
            dfl = tab.has_deflate[k]
            if np.any(dfl):
                dl, dg = deflation_per_point(s[dfl], tab.deflate[k[dfl]])
                lf[dfl] += dl
                g[dfl] += dg
        return lf, g * ds

    def line_deflation(self, sigma: float, zeros: np.ndarray) -> np.ndarray:
        """Deflation rows ``(p, a)`` for the line ``Re s = sigma`` (conjugates included).

        Each refined zero ``z`` left of the line is removed with a partner ``a``: far to its
        left (:func:`deflation_pairs`), or a coupled reference mode ``lambda`` close to the line
        (distance below ``0.1 (|lambda| + omega_lo)``, where its pole gives ``f`` a sharp
        phase feature) when ``lambda`` is the coupled mode nearest to ``z``, within that
        distance, and ``z`` is the nearest such zero to ``lambda``. The row ``(z, lambda)``
        removes the pole-zero pair of ``f`` that a device moved apart (e.g. the least damped
        mode, whose shifted pole is certified next to the line while the reference pole sits
        0.01 1/s across it): fewer points on the line. Any rows leave the count unchanged
        once corrected by :func:`deflation_shift`, so the choice affects the cost only.
        """
        lam = self.modes.coupled_up
        up = np.flatnonzero((zeros.real < sigma) & (zeros.imag > 0))
        partners: dict[int, complex] = {}
        if lam.size and up.size:
            dz = np.abs(zeros[up][:, None] - lam[None, :])  # zeros x coupled modes
            nearest = dz.argmin(axis=1).tolist()  # each zero's nearest coupled mode
            pairs = []
            for i, m in enumerate(nearest):
                gap = abs(self.modes.coupled_re[m] - sigma) / self.modes.coupled_scale[m]
                d = float(dz[i, m])
                if 1e-6 < gap < 0.1 and d < 0.1 * self.modes.coupled_scale[m]:  # sharp, close
                    pairs.append((d, i, m))
            used: set[int] = set()
            for _, i, m in sorted(pairs):  # one zero per mode, the nearest first
                if m not in used:
                    used.add(m)
                    partners[int(up[i])] = complex(lam[m])
        return deflation_pairs(zeros, sigma, self.modes.omega_lo, partners)

    def line(
        self,
        cand: Candidate,
        sigma: float,
        deflate: np.ndarray | None,
        seeds: np.ndarray,
        ci: int = 0,
    ) -> tuple[TrackedPath, complex] | None:
        """The line ``Re s = sigma`` as a tracked path, and ``c = f(i inf)`` (None: c = 0)."""
        w_lo = self.modes.omega_lo
        u_max, c = self.far_end(cand, sigma, deflate)
        if not cmath.isfinite(c) or c == 0 or not math.isfinite(u_max):
            return None
        w_max = w_lo * math.sinh(u_max)
        u0 = self.line_grid(u_max)
        if seeds.size:
            ws = np.abs(seeds.imag)
            ws = ws[(ws > 0) & (ws < w_max)]
            if ws.size:
                u0 = np.unique(np.concatenate([u0, np.arcsinh(ws / w_lo)]))
        return TrackedPath(complex(sigma), float(w_lo), False, u0, deflate, True, ci), c

    def line_grid(self, u_max: float) -> np.ndarray:
        """A line's starting samples in ``u``: ``grid_density`` per unit on ``[0, u_max]``,
        at least 16."""
        n0 = max(16, math.ceil(self.grid_density * u_max))
        u0 = np.arange(n0) * (u_max / (n0 - 1))
        u0[-1] = u_max
        return u0

    def far_end(
        self, cand: Candidate, sigma: float, deflate: np.ndarray | None = None
    ) -> tuple[float, complex]:
        """The line's far end ``u_max`` (``omega = omega_lo sinh(u)`` up to 1e5 times the
        largest reference, device, coupling or deflation frequency) and ``c = f(i inf) =
        det(I + db Gm)`` (from the eigenvalues of ``Gm``)."""
        gm = self.modes.gm_norm
        w_big = max(
            self.modes.omega_big,
            max((abs(x) for x in cand.device_poles.tolist()), default=0.0),
            math.sqrt(float(np.max(np.abs(cand.dk))) * gm),
            float(np.max(np.abs(cand.dd))) * gm,
            abs(sigma),
        )
        if deflate is not None and deflate.size:
            w_big = max(w_big, float(np.abs(deflate).max()))
        if np.ndim(cand.db):  # one inertance per column (device groups)
            Gm = self.modes.Gm
            c = complex(np.linalg.det(np.eye(Gm.shape[0]) + cand.db[:, None] * Gm))
        else:
            c = 1.0 + 0.0j
            for mu in self.modes.gm_eig:
                c *= 1.0 + cand.db * mu
        return math.asinh(1e5 * w_big / self.modes.omega_lo), c

    def line_counts(
        self,
        sigma: float,
        c: np.ndarray,
        out: np.ndarray,
        n_device_right: np.ndarray,
        shift: np.ndarray | int = 0,
    ) -> np.ndarray:
        """:meth:`line_count` of several tracked lines at one ``sigma``: ``c`` (L,),
        ``out`` (L, 3) the tracked ``(total, log f(start), log f(end))`` (NaN rows:
        unresolved), ``n_device_right`` (L,) device poles right of the line, every
        device's copy counted (:meth:`~lmopt.dynamics.argument_principle.Candidate.
        counted_device_poles`); counts (L,) with -1 where unresolved."""
        total, F0, F_end = out[:, 0].real.copy(), out[:, 1], out[:, 2]
        with np.errstate(all="ignore"):
            f_end = np.exp(F_end - np.log(c))  # far end: f -> c
            ok = np.abs(f_end - 1.0) <= 0.05
            total += wrap_angle(np.angle(1.0 / f_end))
            # start on the real axis: f(sigma) real, so its phase is 0 or pi; end at arg c
            ok &= np.abs(wrap_angle(F0.imag + total - np.angle(c))) <= 0.1
            w = -total / math.pi
            wi = np.round(w)
            ok &= np.abs(w - wi) <= 0.1
        re_sorted = self.modes.lam_real_sorted
        p_ref = len(re_sorted) - bisect.bisect_right(re_sorted, sigma)
        counts = wi - shift + p_ref + n_device_right
        return np.where(ok & np.isfinite(counts), counts, -1).astype(int)

    def line_count(
        self,
        cand: Candidate,
        sigma: float,
        c: complex,
        out: tuple[float, complex, complex] | None,
        shift: int = 0,
    ) -> int | None:
        """Candidate poles right of ``Re s = sigma`` from the tracked line (None: unresolved).

        ``shift`` is what the deflation factors on the line add to the count of zeros less
        poles of ``f`` right of it (:func:`deflation_shift`)."""
        if out is None:
            return None
        z_dev = sum(d.real > sigma for d in cand.counted_device_poles(self.modes.r).tolist())
        (cnt,) = self.line_counts(
            sigma, np.array([c]), np.array([out], dtype=complex), np.array([z_dev]), shift
        )
        return None if cnt < 0 else int(cnt)

    def count(
        self, cand: Candidate, sigma: float, deflate: np.ndarray | None, seeds: np.ndarray
    ) -> tuple[int | None, int]:
        """Certified number of candidate poles with ``Re s > sigma`` (None: unresolved)."""
        line = self.line(cand, sigma, deflate, seeds)
        if line is None:
            return None, 0
        path, c = line
        (out,), n_eval = self.track(cand.stack([cand]), [path])
        shift = deflation_shift(path.deflate, sigma)
        return self.line_count(cand, sigma, c, out, shift), int(n_eval[0])
