"""The least-damped pole of a whole batch (:class:`BatchCertification`): the engine per
candidate (dense eigenvalues below the crossover, the fast path above it) and the fast
path's first attempt for every candidate at once.

Steps 1-3 of :mod:`lmopt.dynamics.stability` for every candidate at once: one stacked call
for the Ritz values, Newton's method on every candidate's starts together, the residual
checks one pool position per round for all candidates, and every candidate's line and
circle tracked as one computation. A candidate whose first certification does not
succeed is finished by :meth:`lmopt.dynamics.pole_path.PolePath.analyse` one at a time
(its later attempts and dense fallback).

Units: s and poles in rad/s (1/s for real parts).
"""

from __future__ import annotations

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.devices.batch import RationalBatch, SplitBatch
from lmopt.dynamics.argument_principle import (
    Candidate,
    CertifyJob,
    merge_zeros,
    nearest_distance,
)
from lmopt.dynamics.dense_poles import BaseModel, StabilityReport, batch_split, upper_half
from lmopt.dynamics.pole_path import PolePath

__all__ = ["BATCH_DENSE_BELOW", "BatchCertification"]

BATCH_DENSE_BELOW = 78
"""Physical state size up to which :meth:`BatchCertification.analyse_batch` with
``method="auto"`` uses dense eigenvalues: the crossover in batches measured by
``python benchmarks/crossover.py`` (figures in benchmarks/README.md). One at a time the
crossover is higher (``auto_dense_below`` of
:class:`~lmopt.dynamics.stability.StabilityPrecompute`, 150), since batching removes more
of the fast path's Python overhead than of the dense one's."""


class BatchCertification:
    """The least-damped poles of batches of candidates on one base model.

    Parameters
    ----------
    base:
        The base model (dense eigenvalues, the fallback).
    path:
        The fast path of one candidate on the reference modes, or None when the reference
        modes could not be built (every fast candidate then falls back, with ``reason``).
    reason:
        Why ``path`` is None.
    auto_dense_below_batch:
        With ``method="auto"``, physical state sizes up to this use dense eigenvalues.
    """

    def __init__(
        self,
        base: BaseModel,
        path: PolePath | None,
        reason: str = "",
        auto_dense_below_batch: int = BATCH_DENSE_BELOW,
    ) -> None:
        self.base = base
        self.path = path
        self.reason = reason
        self.auto_dense_below_batch = int(auto_dense_below_batch)

    def analyse_batch(
        self,
        admittances: list[Admittance] | RationalBatch,
        margin: float = 0.0,
        method: str = "fast",
    ) -> list[StabilityReport]:
        """The least-damped pole of many candidates, each round vectorised across the batch.

        The Ritz values (one stacked eigenvalue call), Newton's method, the residual checks
        and the tracking of every candidate's line and circle run as one computation over
        the whole batch, with each candidate's own evaluation budget; the results equal
        the fast path one at a time (:meth:`~lmopt.dynamics.pole_path.PolePath.analyse`) to
        rounding. A candidate whose first certification does not succeed (a rejected
        refined zero, an unresolved or nonzero count) is finished by that one at a time
        (its later attempts and dense fallback).

        Parameters
        ----------
        admittances:
            The candidate devices ``Y(s)``, Ns/m: a list, or a
            :class:`~lmopt.devices.batch.RationalBatch` (element values of one network; the
            dense path then splits and realises the whole batch at once).
        margin, method:
            As for :meth:`lmopt.dynamics.stability.StabilityPrecompute.analyse`, except
            that ``"auto"`` switches at
            :attr:`auto_dense_below_batch` states (the crossover in batches).

        Returns
        -------
        list of StabilityReport
            One per candidate, in order.
        """
        if method not in ("fast", "dense", "auto"):
            raise ValueError(f"method '{method}' is not one of fast, dense, auto")
        batch = admittances if isinstance(admittances, RationalBatch) else None
        adms = list(admittances) if batch is None else None
        nq = len(batch) if batch is not None else len(adms)  # type: ignore[arg-type]

        def adm_of(i: int) -> Admittance:
            return batch.admittance(i) if batch is not None else adms[i]  # type: ignore[index]

        out: list[StabilityReport | None] = [None] * nq
        split = None
        if method == "auto" or method == "dense":
            split = batch_split(batch if batch is not None else adms)  # type: ignore[arg-type]
        if method == "auto":
            q = split.n_states if isinstance(split, SplitBatch) else [sp.n_states for sp in split]
            n, r = self.base.n, self.base.r
            small = 2 * n + r * np.asarray(q, dtype=int) <= self.auto_dense_below_batch
            dense = [int(i) for i in np.flatnonzero(small)]
            fast = [int(i) for i in np.flatnonzero(~small)]
        else:
            dense, fast = (list(range(nq)), []) if method == "dense" else ([], list(range(nq)))
        if dense:
            reps = self.base.dense_rows(batch if batch is not None else adms, split, dense, margin)
            for i, rep in zip(dense, reps, strict=True):
                out[i] = rep
        path = self.path
        if fast and path is None:
            for i in fast:
                out[i] = self.base.fallback(adm_of(i), margin, self.reason)
        elif fast and path is not None:
            cands = (
                path.modes.candidates(batch, fast)
                if batch is not None
                else [path.modes.candidate(adm_of(i)) for i in fast]
            )
            for i, rep in zip(fast, self._fast_batch(path, cands, margin), strict=True):
                out[i] = rep
        return out  # type: ignore[return-value]

    @staticmethod
    def _fast_batch(path: PolePath, cands: list[Candidate], margin: float) -> list[StabilityReport]:
        """The first attempt of the fast path for every candidate at once (see
        :meth:`analyse_batch`); the others are finished one at a time."""
        nq = len(cands)
        adms = [c.adm for c in cands]
        out: list[StabilityReport | None] = [None] * nq
        refinement, certification = path.refinement, path.certification
        omega_lo = path.modes.omega_lo
        todo = [i for i in range(nq) if not cands[i].is_reference]
        for i in range(nq):
            if i not in todo:
                out[i] = path.reference_report(margin)
        ritz = dict(zip(todo, refinement.ritz_batch([cands[i] for i in todo]), strict=True))
        ups, extras = {}, {}
        s0, k0 = [], []
        for i in todo:
            ups[i], extras[i] = path.starts(cands[i], ritz[i])
            st = ups[i][: path.n_refine]
            s0.append(st)
            k0.append(np.full(st.size, i, dtype=int))
        cb = cands[0].stack(cands)
        zs, n_eval = refinement.newton_batch(
            cb,
            np.concatenate(s0) if s0 else np.zeros(0, dtype=complex),
            np.concatenate(k0) if k0 else np.zeros(0, dtype=int),
        )
        zeros = {i: merge_zeros(np.zeros(0, dtype=complex), zs[i], omega_lo) for i in todo}
        # the largest-real-part pole that passes the residual check (PolePath.best), the
        # residuals of all candidates computed together, one pool position per round
        pools = {i: np.concatenate([zeros[i], np.array(extras[i], dtype=complex)]) for i in todo}
        order = {i: np.argsort(-pools[i].real, kind="stable") for i in todo}
        pos = dict.fromkeys(todo, 0)
        best: dict[int, tuple[complex, float, int]] = {}
        open_ = list(todo)
        while open_:
            ask: list[tuple[int, complex, int]] = []
            for i in open_:
                if pos[i] >= order[i].size:
                    continue  # nothing passes: finished one at a time
                j = int(order[i][pos[i]])
                p = upper_half(pools[i][j])
                if j >= zeros[i].size:
                    best[i] = (p, float("nan"), j)
                else:
                    ask.append((i, p, j))
            if not ask:
                break
            res = refinement.residuals([cands[i] for i, _, _ in ask], np.array([a[1] for a in ask]))
            open_ = []
            for (i, p, j), rv in zip(ask, res, strict=True):
                if rv <= path.residual_tol:
                    best[i] = (p, float(rv), j)
                else:
                    pos[i] += 1
                    open_.append(i)
        jobs: dict[int, CertifyJob] = {}
        seeds = {i: np.concatenate([zeros[i], ups[i]]) for i in best}
        # every candidate's seeds' nearest reference modes in one call
        near_all = nearest_distance(
            np.concatenate([seeds[i] for i in best] + [np.zeros(0, dtype=complex)]),
            path.modes.lam_by_imag,
        )
        at = 0
        for i, (p, _res, j) in best.items():
            near = near_all[at : at + seeds[i].size]
            at += seeds[i].size
            jobs[i] = certification.certify_paths(
                cands[i], p, j < zeros[i].size, zeros[i], seeds[i], i, near
            )
        paths = [pa for job in jobs.values() for pa in job.paths]
        outs = []
        if paths:
            outs, ne = certification.track(cb, paths)
            n_eval = n_eval + ne
        at = 0
        for i, job in jobs.items():
            n = len(job.paths)
            local, cnt = certification.certify_counts(cands[i], job, outs[at : at + n])
            at += n
            if local is not None and local >= 1 and cnt == 0:
                p, res_i, _ = best[i]
                out[i] = StabilityReport(
                    pole=p,
                    stable=bool(p.real < -margin),
                    method="fast",
                    margin=float(margin),
                    residual=res_i,
                    sigma_line=job.sigma,
                    count_right=0,
                    n_evaluations=int(n_eval[i]),
                    n_ritz=int(ritz[i].size),
                )
        for i in range(nq):
            if out[i] is None:
                out[i] = path.analyse(adms[i], margin)
        return out  # type: ignore[return-value]
