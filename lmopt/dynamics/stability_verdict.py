"""The stability verdict of a whole batch from one certifying line that every candidate
shares (:class:`StabilityVerdict`, behind
:meth:`~lmopt.dynamics.stability.StabilityPrecompute.verdict_batch`).

A population method (differential evolution) needs of each candidate its cost and whether
it meets the stability requirement, ``max Re p < -margin``; the least-damped pole itself
is read only where the candidate fails (its penalty grows with the violation) and at the
optimum, which is evaluated again one at a time. The verdict certifies exactly that:

    #{candidate poles with Re > sigma} = 0,   sigma = -max(margin, delta),

by the argument principle along ``Re s = sigma`` (the count formula and the tracking of
:mod:`lmopt.dynamics.stability`), with ``delta = 1e-6 omega_lo`` (1/s) so that a zero
margin still means the open left half-plane. The line, its starting samples (``omega =
omega_lo sinh(u)`` up to the batch's largest far end) and so every bisection point are the
same for all candidates of the batch, so ``G(s)``, the ``O(N)`` part of ``f = det(I +
h G)``, is evaluated once per distinct point for the whole batch; per candidate only
``h(s)`` and the ``r x r`` determinant remain. No Ritz values, Newton steps, residuals or
circles are computed.

A candidate whose count is 0 is certified stable with its poles left of the line (its
report has ``method = "line"`` and a NaN pole: not computed). Every other one (a pole right
of the line, or a line that could not be resolved) is analysed by
:meth:`~lmopt.dynamics.stability.StabilityPrecompute.analyse_batch`, so its report, pole
included, is the pole path's. Both are certified, so the verdict's ``stable`` is the
pole path's; a stable candidate that the line cannot certify (for a zero margin, a pole
within ``delta`` of the imaginary axis) costs the pole path, nothing else.

Units: s and poles in rad/s (1/s for real parts).
"""

from __future__ import annotations

import cmath
import math

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.devices.batch import RationalBatch
from lmopt.dynamics.argument_principle import (
    Candidate,
    CandidateBatch,
    PathTable,
    TrackedPath,
    log_f,
)
from lmopt.dynamics.batch_certification import BatchCertification
from lmopt.dynamics.dense_poles import StabilityReport
from lmopt.dynamics.pole_path import PolePath

__all__ = ["VERDICT_DELTA", "StabilityVerdict"]

VERDICT_DELTA = 1e-6
"""The verdict's line for a zero margin: ``Re s = -VERDICT_DELTA omega_lo`` (1/s)."""


class StabilityVerdict:
    """The shared-line verdict of batches of candidates.

    Parameters
    ----------
    batches:
        The pole path of batches, for every candidate the line does not certify.
    path:
        The fast path of one candidate (its reference modes and certification), or None
        when the reference modes could not be built (no candidate is then certified by
        the line).
    """

    def __init__(self, batches: BatchCertification, path: PolePath | None) -> None:
        self.batches = batches
        self.path = path

    def verdict_sigma(self, margin: float = 0.0) -> float:
        """The abscissa of the verdict's line for ``margin`` (1/s)."""
        if self.path is None:
            raise ValueError(f"no reference modes, so no verdict line: {self.batches.reason}")
        return -max(float(margin), VERDICT_DELTA * self.path.modes.omega_lo)

    def verdict_batch(
        self,
        admittances: list[Admittance] | RationalBatch,
        margin: float = 0.0,
        method: str = "auto",
    ) -> list[StabilityReport]:
        """Certified ``stable`` of many candidates from one shared line, the pole only where
        it is needed.

        Parameters
        ----------
        admittances:
            The candidate devices ``Y(s)``, Ns/m: a list, or a
            :class:`~lmopt.devices.batch.RationalBatch`.
        margin:
            Required decay rate (1/s): stable means every pole has ``Re p < -margin``.
        method:
            ``"auto"`` or ``"fast"``: the shared line first; ``"dense"``: no verdict, every
            candidate by the pole path of batches with dense eigenvalues.

        Returns
        -------
        list of StabilityReport
            One per candidate, in order: ``method = "line"`` (certified stable, every pole
            left of ``sigma_line``; ``pole`` NaN, not computed) or the report of
            :meth:`~lmopt.dynamics.batch_certification.BatchCertification.analyse_batch`
            (``method``) for every candidate the line does not certify stable.
        """
        if method not in ("fast", "dense", "auto"):
            raise ValueError(f"method '{method}' is not one of fast, dense, auto")
        if method == "dense":
            return self.batches.analyse_batch(admittances, margin, method)
        out = self.certified_stable(admittances, margin)
        rest = [i for i, rep in enumerate(out) if rep is None]
        if rest:
            if isinstance(admittances, RationalBatch):
                sub: list[Admittance] | RationalBatch = admittances.take(rest)
            else:
                adms = list(admittances)
                sub = [adms[i] for i in rest]
            reps = self.batches.analyse_batch(sub, margin, method)
            for i, rep in zip(rest, reps, strict=True):
                out[i] = rep
        return out  # type: ignore[return-value]

    def certified_stable(
        self, admittances: list[Admittance] | RationalBatch, margin: float = 0.0
    ) -> list[StabilityReport | None]:
        """The shared line's part of :meth:`verdict_batch`: per candidate its ``"line"``
        report when the line certifies it stable, else None (to be analysed otherwise:
        a pole right of the line, or a line that could not be resolved)."""
        batch = admittances if isinstance(admittances, RationalBatch) else None
        adms = list(admittances) if batch is None else None
        nq = len(batch) if batch is not None else len(adms)  # type: ignore[arg-type]
        out: list[StabilityReport | None] = [None] * nq
        path = self.path
        if path is None or nq == 0:
            return out
        cands = (
            path.modes.candidates(batch, list(range(nq)))
            if batch is not None
            else [path.modes.candidate(a) for a in adms]  # type: ignore[union-attr]
        )
        sigma = self.verdict_sigma(margin)
        for i, rep in self._shared_line(path, cands, sigma, margin).items():
            out[i] = rep
        return out

    def _shared_line(
        self, path: PolePath, cands: list[Candidate], sigma: float, margin: float
    ) -> dict[int, StabilityReport]:
        """Reports of the candidates that the line ``Re s = sigma`` certifies stable."""
        done: dict[int, StabilityReport] = {}
        # the reference itself (its poles are known) is left to the pole path
        certification = path.certification
        todo = [i for i, cand in enumerate(cands) if not cand.is_reference]
        ends = {i: certification.far_end(cands[i], sigma) for i in todo}
        live = [
            i
            for i in todo
            if cmath.isfinite(ends[i][1]) and ends[i][1] != 0 and math.isfinite(ends[i][0])
        ]
        if not live:
            return done
        # one far end for the batch (the largest of the candidates'): one grid for all
        u0 = certification.line_grid(max(ends[i][0] for i in live))
        u0.flags.writeable = False
        sub = [cands[i] for i in live]
        w_lo = float(path.modes.omega_lo)
        paths = [TrackedPath(complex(sigma), w_lo, False, u0, None, True, k)
                 for k in range(len(live))]  # fmt: skip
        outs, n_eval = certification.track(sub[0].stack(sub), paths, self._log_f_shared)
        nan3 = (complex("nan"),) * 3
        r = path.modes.r
        counts = certification.line_counts(
            sigma,
            np.array([ends[i][1] for i in live]),
            np.array([nan3 if o is None else o for o in outs], dtype=complex),
            np.array([int(np.sum(c.counted_device_poles(r).real > sigma)) for c in sub]),
        )
        for k in np.flatnonzero(counts == 0).tolist():
            done[live[k]] = StabilityReport(
                pole=complex("nan"),
                stable=True,
                method="line",
                margin=float(margin),
                sigma_line=float(sigma),
                count_right=0,
                n_evaluations=int(n_eval[k]),
            )
        return done

    def _log_f_shared(
        self, cb: CandidateBatch, tab: PathTable, t: np.ndarray, k: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``log f`` and ``d log f / dt`` at parameters ``t`` of the shared line's paths
        ``k`` (:meth:`~lmopt.dynamics.pole_certification.PoleCertification.log_f_paths`),
        with ``G`` evaluated once per distinct point: every path is the same line, so the
        candidates of a batch share most of their points."""
        tu, inv = np.unique(t, return_inverse=True)
        sigma, a = complex(tab.centre[0]), float(tab.scale[0])
        su = sigma + 1j * a * np.sinh(tu)
        md = self.path.modes  # type: ignore[union-attr]
        r = md.r
        with np.errstate(all="ignore"):
            Gf, Gpf = md.ps_line.evaluate(su)
            G = Gf.reshape(su.size, r, r)[inv]
            Gp = Gpf.reshape(su.size, r, r)[inv]
            hs, hp = cb.h(su[inv], tab.cand[k])
            lf, g = log_f(G, Gp, hs, hp)
        return lf, g * (1j * a * np.cosh(t))
