"""The reference modes of one operating point: what the stability engine computes once.

:class:`ReferenceModes` holds the eigendecomposition of the reference pencil
``D_ref(s) = s^2 M_r + s C_r + K_r`` (``M_r = M0 + b Lm``, ``C_r = C0 + d Lm``, ``K_r = K0 +
k Lm``, ``Lm = U U^T``; see :mod:`lmopt.dynamics.stability`) and what is derived once from
it: the modal form ``G(s) = U^T D_ref(s)^-1 U = sum_i L_i R_i / (s - lambda_i)`` as a
:class:`~lmopt.dynamics.polesum.PoleSum` (``ps``, every mode) and the certifying line's
cheaper sum (``ps_line``, weakly coupled modes by their moments, with its checked error),
the modes the devices cannot see, the coupled modes and the sorted views that the
refinement, certification, batches and verdict components look up.
:func:`build_reference_modes` computes it (or takes given modes) and checks the modal
``G`` against direct solves.

Internal: the API of the stability engine's components, not part of lmopt's public
interface. Units: s and ``lambda`` in rad/s, ``G`` in m/N, ``M`` in kg, ``C`` in Ns/m,
``K`` in N/m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from lmopt.devices.admittance import Admittance
from lmopt.devices.batch import RationalBatch
from lmopt.devices.group_design import GroupedAdmittance
from lmopt.dynamics.argument_principle import (
    Candidate,
    CandidateBatch,
    candidate_of,
    candidates_of,
    deflation_terms,
    log_f,
)
from lmopt.dynamics.column_candidate import ColumnCandidate, column_candidate_of
from lmopt.dynamics.dense_poles import BaseModel
from lmopt.dynamics.polesum import PoleSum

__all__ = ["ReferenceModes", "build_reference_modes"]

Modes = tuple[np.ndarray, np.ndarray, np.ndarray]
"""``(lambda, Vx, R)`` with ``D_ref(s)^-1 U = Vx diag(1 / (s - lambda)) R``."""


@dataclass(frozen=True, eq=False)
class ReferenceModes:
    """The reference modes of one base model and reference, and what is derived from them.

    ``base`` the model (:class:`~lmopt.dynamics.dense_poles.BaseModel`), ``reference``
    ``(b_inf, d, k0)`` (kg, Ns/m, N/m), ``Mr``, ``Cr``, ``Kr`` the reference matrices;
    ``lam`` (N,) the modes (rad/s), ``Vx`` (n, N) their displacement parts, ``L = U^T Vx``
    (r, N), ``R`` (N, r), ``Zm`` (N, r r) the residues ``L_i R_i``; ``Gm = U^T M_r^-1 U``
    (``s^2 G`` at infinity), its 2-norm ``gm_norm`` and eigenvalues ``gm_eig``;
    ``omega_big`` the largest mode modulus and ``omega_lo`` a tenth of the smallest nonzero
    one (rad/s); ``fixed`` the modes the devices cannot see (and ``fixed_by_imag``),
    ``coupled_up`` the coupled modes in the upper half-plane with their real parts
    ``coupled_re`` and scales ``coupled_scale``; ``lam_by_imag`` / ``lam_imag_sorted`` and
    ``lam_real_sorted`` the modes sorted for look-ups; ``ps`` the modal sum over every
    mode, ``ps_line`` the certifying line's sum (``ps`` itself when no mode is cut),
    ``n_cut`` the modes it leaves out of the near sums, ``cut_error`` its largest checked
    relative error, ``cut_moduli`` / ``cut_err_upto`` that error by modulus; ``modal_error``
    and ``series_error`` the checks against direct solves and the direct modal sum;
    ``shared`` whether the modes were given (another engine's eigendecomposition).
    """

    base: BaseModel
    reference: tuple[float, float, float]
    Mr: np.ndarray
    Cr: np.ndarray
    Kr: np.ndarray
    lam: np.ndarray
    Vx: np.ndarray
    L: np.ndarray
    R: np.ndarray
    Zm: np.ndarray
    Gm: np.ndarray
    gm_norm: float
    gm_eig: list[complex]
    omega_big: float
    omega_lo: float
    fixed: np.ndarray
    fixed_by_imag: np.ndarray
    coupled_up: np.ndarray
    coupled_re: list[float]
    coupled_scale: list[float]
    lam_by_imag: np.ndarray
    lam_imag_sorted: list[float]
    lam_real_sorted: list[float]
    ps: PoleSum
    ps_line: PoleSum
    n_cut: int
    cut_error: float
    cut_moduli: np.ndarray
    cut_err_upto: np.ndarray
    modal_error: float
    series_error: float
    shared: bool

    @property
    def n(self) -> int:
        """Degrees of freedom of the base model."""
        return self.base.n

    @property
    def r(self) -> int:
        """Devices."""
        return self.base.r

    @property
    def has_cut(self) -> bool:
        """Whether the certifying line uses a cheaper ``G`` than the full modal sum."""
        return self.ps_line is not self.ps

    def G(self, s: np.ndarray) -> np.ndarray:
        """``G(s) = U^T D_ref(s)^-1 U`` (m/N) from the modes: near sums and far series."""
        return _modal_g(self.ps, self.r, s)

    def log_f_at(
        self,
        cb: CandidateBatch,
        s: np.ndarray,
        k: np.ndarray,
        deflate: np.ndarray | None = None,
        ps: PoleSum | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``log f(s)`` (principal phase) and ``f'/f`` at ``s`` for candidates ``k`` of ``cb``
        (``f = det(I + h G)``), with ``G`` from ``ps`` (default: every mode).

        Deflation multiplies ``f`` by ``prod (s - a_j) / (s - p_j)`` over the pairs given as
        rows ``(p_j, a_j)`` of ``deflate``.
        """
        s = np.asarray(s, dtype=complex).ravel()
        r = self.r
        with np.errstate(all="ignore"):
            Gf, Gpf = (self.ps if ps is None else ps).evaluate(s)
            G = Gf.reshape(s.size, r, r)
            Gp = Gpf.reshape(s.size, r, r)
            hs, hp = cb.h(s, k)
            logf, g = log_f(G, Gp, hs, hp)
            if deflate is not None and deflate.size:
                dl, dg = deflation_terms(s, deflate)
                logf, g = logf + dl, g + dg
        return logf, g

    def candidate(self, adm: Admittance | GroupedAdmittance) -> Candidate | ColumnCandidate:
        """One candidate relative to the reference (:func:`candidate_of`; a grouped design:
        :func:`~lmopt.dynamics.column_candidate.column_candidate_of`)."""
        if not isinstance(adm, Admittance):
            return column_candidate_of(adm, self.reference)
        return candidate_of(adm, self.reference)

    def candidates(self, batch: RationalBatch, idx: list[int]) -> list[Candidate]:
        """Rows ``idx`` of a batch relative to the reference (:func:`candidates_of`)."""
        return candidates_of(batch, idx, self.reference)

    def radius(self, p: np.ndarray | complex) -> np.ndarray:
        """The radius ``rho = 1e-8 (|p| + omega_lo)`` (rad/s) that a pole at ``p`` is
        certified to (the local circle) and the line's offset from it."""
        return 1e-8 * (np.abs(p) + self.omega_lo)

    def cut_errors(self, moduli: np.ndarray) -> np.ndarray:
        """:meth:`cut_error_at` of each modulus on its own."""
        if self.ps_line is self.ps or moduli.size == 0:
            return np.zeros(moduli.shape)
        j = np.searchsorted(self.cut_moduli, moduli, side="left")
        out = np.full(moduli.shape, np.inf)
        inside = j < self.cut_moduli.size
        out[inside] = self.cut_err_upto[j[inside]]
        return out

    def cut_error_at(self, moduli: np.ndarray) -> float:
        """Largest checked error of the line's ``G`` at moduli up to the next grid modulus
        of each given one (0 without a cut, inf beyond the check grid)."""
        if self.ps_line is self.ps or moduli.size == 0:
            return 0.0
        j = np.searchsorted(self.cut_moduli, moduli, side="left")
        if np.any(j >= self.cut_moduli.size):
            return float("inf")
        return float(np.max(self.cut_err_upto[j]))


def _modal_g(ps: PoleSum, r: int, s: np.ndarray) -> np.ndarray:
    s = np.asarray(s, dtype=complex).ravel()
    G, _ = ps.evaluate(s, derivative=False)
    return G.reshape(s.size, r, r)


def build_reference_modes(
    base: BaseModel,
    reference: tuple[float, float, float],
    Lm: np.ndarray,
    series_above: int,
    modes: Modes | None = None,
) -> tuple[ReferenceModes | None, str, float, float]:
    """The reference modes of ``base`` for the reference ``(b_inf, d, k0)`` (``Lm = U U^T``).

    ``modes`` given (``(lambda, Vx, R)``, e.g. a frequency precompute's): used instead of
    an eigendecomposition, after the same checks. With at least ``series_above`` modes
    ``G`` is evaluated by series for the far modes. Returns ``(modes or None, why not,
    modal_error, series_error)`` (NaN errors when not reached).
    """
    n, r = base.n, base.r
    b_ref, d_ref, k_ref = reference
    Mr = base.M + b_ref * Lm
    Cr = base.C + d_ref * Lm
    Kr = base.K + k_ref * Lm
    nan = float("nan")
    try:
        lu_m = sla.lu_factor(Mr)
    except (ValueError, np.linalg.LinAlgError):
        return None, "the reference mass matrix is singular", nan, nan
    MiU = sla.lu_solve(lu_m, base.U)
    N = 2 * n
    if modes is not None:
        lam, Vx, R = (np.asarray(x, dtype=complex) for x in modes)
        if lam.shape != (N,) or Vx.shape != (n, N) or R.shape != (N, r):
            return None, "the given modes do not match the model", nan, nan
        if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(R))):
            return None, "the given modes are not finite", nan, nan
    else:
        MiK = sla.lu_solve(lu_m, Kr)
        MiC = sla.lu_solve(lu_m, Cr)
        A = np.zeros((N, N))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -MiK
        A[n:, n:] = -MiC
        lam, Vr = sla.eig(A, check_finite=False, overwrite_a=True)
        del A, MiK, MiC
        if not np.all(np.isfinite(lam)):
            return None, "the reference eigenvalues are not finite", nan, nan
        # R = rows of V^-1 times [0; M_r^-1 U]: only r right-hand sides are needed
        rhs = np.zeros((N, r))
        rhs[n:] = MiU
        defective = "the reference eigenvector matrix is singular (defective)"
        with np.errstate(all="ignore"):
            try:
                lu_v = sla.lu_factor(Vr, check_finite=False)
                R = sla.lu_solve(lu_v, rhs.astype(complex), check_finite=False)
            except (ValueError, np.linalg.LinAlgError):
                return None, defective, nan, nan
            del lu_v
        if not np.all(np.isfinite(R)):
            return None, defective, nan, nan
        Vx = Vr[:n].copy()
        del Vr
    L = base.U.T @ Vx  # r x N
    Zm = (L.T[:, :, None] * R[:, None, :]).reshape(N, r * r)
    Gm = base.U.T @ MiU  # U^T M_r^-1 U
    mags = np.abs(lam)
    omega_big = float(max(np.max(mags), 1e-12))
    nz = mags[mags > 1e-9 * omega_big]
    omega_lo = float(0.1 * (np.min(nz) if nz.size else omega_big))
    # modes the devices cannot see are poles of every candidate; G is summed over the
    # others when that is as accurate (checked against direct solves below)
    coup = np.linalg.norm(L, axis=0) * np.linalg.norm(R, axis=1) / (mags + omega_lo)
    cmax = float(np.max(coup)) if coup.size else 0.0
    unseen = coup <= 1e-13 * cmax if cmax > 0 else np.ones(lam.size, dtype=bool)
    fixed = lam[unseen]
    coupled_up = lam[~unseen & (lam.imag > 0)]
    lam_by_imag = lam[np.argsort(lam.imag, kind="stable")]
    w_mid = float(np.sqrt(omega_lo * 10.0 * np.median(mags[mags > 0]))) if nz.size else 1.0
    tests = np.array([1j * w_mid, w_mid * (-0.05 + 0.7j), 10j * w_mid])
    direct = []
    for st in tests:
        Dt = st * st * Mr + st * Cr + Kr
        try:
            direct.append((st, base.U.T @ np.linalg.solve(Dt, base.U.astype(complex))))
        except np.linalg.LinAlgError:
            continue
    ps = PoleSum(lam, Zm, exact_below=series_above)
    ps_err = 0.0
    for st, _ in direct:  # the series against the direct modal sums
        Gs = ps.evaluate(np.array([st]), derivative=False)[0]
        Ge = ps.exact(np.array([st]), derivative=False)[0]
        ps_err = max(ps_err, float(np.linalg.norm(Gs - Ge) / max(np.linalg.norm(Ge), 1e-300)))
    err = 0.0
    for st, Gd in direct:
        Gmod = _modal_g(ps, r, np.array([st]))[0]
        err = max(err, float(np.linalg.norm(Gmod - Gd) / max(np.linalg.norm(Gd), 1e-300)))
    if not np.isfinite(err) or err > 1e-8:
        return (
            None,
            (
                f"the modal form of the reference is inaccurate (relative error {err:.2g}): "
                "defective reference modes, e.g. rigid-body modes the devices do not restrain"
            ),
            err,
            ps_err,
        )
    ps_line, n_cut, cut_error = ps, 0, 0.0
    cut_moduli, cut_err_upto = np.zeros(0), np.zeros(0)
    near = _near_mask(ps, lam, Zm, mags, omega_lo)
    if near is not None and not np.all(near):
        # for the certifying line only: modes whose contribution is small even at their own
        # resonance stay in the far series but are left out of the near sums, if G stays
        # within 1e-6 of the full modal sum on a wide grid (imaginary axis, a damped line,
        # every mode frequency)
        ps_cut = _line_sum(lam, Zm, mags, near, series_above)
        w = omega_lo * np.logspace(0.0, math.log10(1e5 * omega_big / omega_lo), 160)
        grid = np.concatenate([1j * w, -omega_lo + 1j * w, 1j * np.abs(lam.imag)])
        grid = grid[grid != 0]
        zn = np.linalg.norm(Zm, axis=1)
        cut_err = 0.0
        errs = []
        for k in range(0, grid.size, 256):  # in blocks: points x modes stays small
            g = grid[k : k + 256]
            full = ps.exact(g, derivative=False)[0]
            cut = ps_cut.evaluate(g, derivative=False)[0]
            # the direct sum's own rounding: eps times the sum of its terms' magnitudes
            with np.errstate(all="ignore"):
                terms = (1.0 / np.abs(g[:, None] - lam[None, :])) @ zn
            nf = np.linalg.norm(full, axis=1)
            e = np.linalg.norm(cut - full, axis=1) / (nf + 1e-13 * terms)
            cut_err = max(cut_err, float(np.max(e)))
            errs.append(e)
        if cut_err <= 1e-6:
            ps_line, n_cut, cut_error = ps_cut, int(np.sum(~near)), cut_err
            # largest error at moduli up to each grid modulus: where the cut G is as good
            # as the full one (the local circle around a pole may then use it too)
            order = np.argsort(np.abs(grid))
            cut_moduli = np.abs(grid)[order]
            cut_err_upto = np.maximum.accumulate(np.concatenate(errs)[order])
    out = ReferenceModes(
        base=base,
        reference=reference,
        Mr=Mr,
        Cr=Cr,
        Kr=Kr,
        lam=lam,
        Vx=Vx,
        L=L,
        R=R,
        Zm=Zm,
        Gm=Gm,
        gm_norm=float(np.linalg.norm(Gm, 2)),
        gm_eig=np.linalg.eigvals(Gm).astype(complex).tolist(),  # det(I + b Gm)
        omega_big=omega_big,
        omega_lo=omega_lo,
        fixed=fixed,
        fixed_by_imag=fixed[np.argsort(fixed.imag, kind="stable")],
        coupled_up=coupled_up,
        coupled_re=coupled_up.real.tolist(),
        coupled_scale=(np.abs(coupled_up) + omega_lo).tolist(),
        lam_by_imag=lam_by_imag,
        lam_imag_sorted=lam_by_imag.imag.tolist(),  # for bisect
        lam_real_sorted=np.sort(lam.real).tolist(),
        ps=ps,
        ps_line=ps_line,
        n_cut=n_cut,
        cut_error=cut_error,
        cut_moduli=cut_moduli,
        cut_err_upto=cut_err_upto,
        modal_error=err,
        series_error=ps_err,
        shared=modes is not None,
    )
    return out, "", err, ps_err


def _line_sum(
    lam: np.ndarray, Zm: np.ndarray, mags: np.ndarray, near: np.ndarray, series_above: int
) -> PoleSum:
    """``G`` for the certifying line without the near terms of the modes not in ``near``.

    Few modes left: direct sums over them plus three real poles (at 0.5, 1 and 2 times
    the others' largest modulus) whose residues keep the others' first three moments
    ``sum Z_i lambda_i^k``, k = 0, 1, 2 (so ``s^2 G -> U^T M_r^-1 U`` stays exact).
    Many: :class:`PoleSum` with every mode in its far series and only ``near`` in its
    near sums.
    """
    if int(np.sum(near)) >= series_above:
        return PoleSum(lam, Zm, exact_below=series_above, near=near)
    out = ~near
    top = float(np.max(mags[out]))
    x = lam[out] / top
    moments = np.vstack([(Zm[out] * (x**k)[:, None]).sum(axis=0) for k in range(3)])
    mu = np.array([-0.5, -1.0, -2.0])  # in units of top: sum_j R_j mu_j^k = moment k
    R = np.linalg.solve(np.vander(mu, 3, increasing=True).T, moments)
    lam_c = np.concatenate([lam[near], mu * top])
    Zm_c = np.vstack([Zm[near], R])
    return PoleSum(lam_c, Zm_c, exact_below=series_above)


def _near_mask(
    ps: PoleSum, lam: np.ndarray, Zm: np.ndarray, mags: np.ndarray, omega_lo: float
) -> np.ndarray | None:
    """Modes worth summing exactly near their resonance (False: negligible there too).

    A mode is negligible when ``|Z_i| / (d_i |G(i |Im lambda_i|)|) <= 1e-7``, its largest
    contribution (at resonance, ``d_i = |Re lambda_i|``) relative to ``G`` there.
    """
    N = lam.size
    if N < 2:
        return None
    zn = np.linalg.norm(Zm, axis=1)
    w = np.abs(lam.imag)
    pts = 1j * np.where(w > 0, w, mags)
    with np.errstate(all="ignore"):  # G at every mode frequency, with every mode
        gn = np.linalg.norm(ps.evaluate(pts, derivative=False)[0], axis=1)
        d = np.maximum(np.abs(lam.real), 1e-9 * (mags + omega_lo))
        ratio = zn / (d * gn)
    return ~(np.isfinite(ratio) & (ratio <= 1e-7))
