"""The fast path of one candidate (:mod:`lmopt.dynamics.stability`): steps 1-3 in order.

:class:`PolePath` drives the components on the reference modes of one operating point:
the Ritz values and Newton's method of :class:`~lmopt.dynamics.pole_refinement.
PoleRefinement`, the residual check, and the counts of :class:`~lmopt.dynamics.
pole_certification.PoleCertification`, with its later attempts (the leading Ritz values
again with the zeros found so far deflated, then every Ritz value) and the dense fallback
of the base model when nothing certifies.

Units: s and poles in rad/s (1/s for real parts).
"""

from __future__ import annotations

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.dynamics.argument_principle import Candidate, merge_zeros, nearest_distance
from lmopt.dynamics.dense_poles import StabilityReport, upper_half
from lmopt.dynamics.pole_certification import PoleCertification
from lmopt.dynamics.pole_refinement import PoleRefinement
from lmopt.dynamics.reference_modes import ReferenceModes

__all__ = ["PolePath"]


class PolePath:
    """The certified least-damped pole of one candidate, or the dense fallback.

    Parameters
    ----------
    modes, refinement, certification:
        The reference modes and the two components built on them.
    n_refine:
        Ritz values (upper half-plane) refined by Newton's method in the first attempts.
    residual_tol:
        Largest relative residual accepted for a refined pole
        (:meth:`~lmopt.dynamics.pole_refinement.PoleRefinement.residual`).
    """

    def __init__(
        self,
        modes: ReferenceModes,
        refinement: PoleRefinement,
        certification: PoleCertification,
        *,
        n_refine: int = 3,
        residual_tol: float = 1e-6,
    ) -> None:
        self.modes = modes
        self.refinement = refinement
        self.certification = certification
        self.n_refine = int(n_refine)
        self.residual_tol = float(residual_tol)

    def analyse(self, admittance: Admittance, margin: float = 0.0) -> StabilityReport:
        """The fast path of one candidate ``Y(s)`` (Ns/m) for ``margin`` (1/s): certified,
        else the dense fallback with its reason."""
        cand = self.modes.candidate(admittance)
        if cand.is_reference:
            return self.reference_report(margin)
        ritz = self.refinement.ritz(cand)
        up, extra = self.starts(cand, ritz)
        n_eval = 0
        why = ""
        # attempts: the leading Ritz values; the same with the zeros found so far deflated
        # (a pole next to a refined one that both starts converged to); every Ritz value
        top, rest = up[: self.n_refine], up[self.n_refine :]
        stages = [(top, False), (top, True)] + ([(rest, False)] if rest.size else [])
        zeros = np.zeros(0, dtype=complex)
        for starts, deflated in stages:
            if deflated and zeros.size == 0:
                continue
            z, ne = self.refinement.newton(cand, starts, zeros if deflated else None)
            n_eval += ne
            # with the known zeros deflated, a zero found again at one of them is a second
            # copy (a double pole: e.g. the relaxation modes of two identical device pairs),
            # kept so that the line deflates it twice
            zeros = (
                np.concatenate([zeros, z])
                if deflated
                else merge_zeros(zeros, z, self.modes.omega_lo)
            )
            excluded: set[int] = set()
            extra_a = np.array(extra, dtype=complex)
            seeds = np.concatenate([zeros, up])
            while True:
                p, res, i, dropped = self.best(cand, zeros, extra_a, excluded)
                if p is None:
                    n_rej = dropped + len(excluded)
                    why = (
                        f"no refined pole passed its checks ({n_rej} rejected)"
                        if n_rej
                        else "no pole found"
                    )
                    break
                local, cnt, sigma, ne = self.certification.certify(
                    cand, p, i < zeros.size, zeros, seeds
                )
                n_eval += ne
                if local is None or local < 1:  # no pole of the candidate at p after all
                    excluded.add(i)
                    continue
                if cnt == 0:
                    return StabilityReport(
                        pole=p,
                        stable=bool(p.real < -margin),
                        method="fast",
                        margin=float(margin),
                        residual=res,
                        sigma_line=sigma,
                        count_right=0,
                        n_evaluations=n_eval,
                        n_ritz=int(ritz.size),
                    )
                why = (
                    "argument-principle count unresolved"
                    if cnt is None
                    else f"{cnt} pole(s) right of the line Re s = {sigma:.6g} not found"
                )
                break
        return self.modes.base.fallback(admittance, margin, why, n_eval)

    def reference_report(self, margin: float) -> StabilityReport:
        """The candidate is the reference: its poles are the reference modes."""
        lam = self.modes.lam
        p = upper_half(lam[int(np.argmax(lam.real))])
        return StabilityReport(p, bool(p.real < -margin), "fast", float(margin))

    def starts(self, cand: Candidate, ritz: np.ndarray) -> tuple[np.ndarray, list[complex]]:
        """Ritz values to refine (upper half-plane, not unseen modes, by decreasing real
        part) and the exactly known pole that can be reached first (a list of 0 or 1)."""
        md = self.modes
        up = ritz[ritz.imag >= -1e-12 * (np.abs(ritz) + md.omega_lo)]
        fixed = md.fixed
        if fixed.size and up.size:
            dist = nearest_distance(up, md.fixed_by_imag)
            up = up[dist > 1e-8 * (np.abs(up) + md.omega_lo)]
        up = up[np.argsort(-up.real, kind="stable")]
        # poles known exactly: only the one with the largest real part can be reached first
        known = fixed
        if md.base.rank < md.r and cand.device_poles.size:
            known = np.concatenate([fixed, cand.device_poles])
        extra = [complex(known[int(np.argmax(known.real))])] if known.size else []
        return up, extra

    def best(
        self, cand: Candidate, zeros: np.ndarray, extra: np.ndarray, excluded: set[int]
    ) -> tuple[complex | None, float, int, int]:
        """The largest-real-part pole that passes the residual check.

        ``zeros`` are refined zeros of ``f`` (each must pass the residual check; those that
        fail are dropped), ``extra`` poles known exactly (unseen reference modes, uncancelled
        device poles), ``excluded`` indices into ``zeros`` already rejected by their local
        count. Returns ``(pole, residual, index into the pool, n_dropped)``; the pole is None
        when nothing passes.
        """
        pool = np.concatenate([zeros, extra])
        dropped = 0
        for i in np.argsort(-pool.real, kind="stable"):
            if int(i) in excluded:
                continue
            p = upper_half(pool[i])
            if i >= zeros.size:
                return p, float("nan"), int(i), dropped
            res = self.refinement.residual(cand, p)
            if res <= self.residual_tol:
                return p, res, int(i), dropped
            dropped += 1
        return None, float("nan"), -1, dropped
