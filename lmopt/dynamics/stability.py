"""Fast, certified least-damped pole of many candidate devices on one base model.

The physical poles of a candidate are the roots of ``det D(s)``,

    D(s) = s^2 M0 + s C0 + K0 + s Y(s) U U^T,

the eigenvalues of the ``physical`` realisation of :mod:`lmopt.dynamics.statespace` (size
``2n + r q``). Dense eigenvalues cost ``O(n^3)`` per candidate; this module does the
``O(n^3)`` work once per base model. Per candidate it then costs a few hundred evaluations
of an ``r x r`` determinant, each ``O(r^2)`` times the number of reference modes near the
evaluation point (:class:`~lmopt.dynamics.polesum.PoleSum`: far modes enter through precomputed
series with a bounded remainder), a small dense eigenproblem and an ``O(N)`` residual
check through a fixed random projection.

Reference and rank-r update
---------------------------
A reference admittance ``Y_ref`` (its polynomial part ``b s + d + k/s`` only) is folded
into ``M_r = M0 + b Lm``, ``C_r = C0 + d Lm``, ``K_r = K0 + k Lm`` (``Lm = U U^T``), so
``D_ref(s) = s^2 M_r + s C_r + K_r`` is a plain quadratic pencil. Its ``N = 2n`` modes
(``lambda_i``, right eigenvectors of the first-order form) are computed once, and with
``h(s) = s (Y(s) - Y_ref,poly(s))`` (N/m),

    det D(s) = det D_ref(s) f(s),   f(s) = det(I_r + h(s) G(s)),
    G(s) = U^T D_ref(s)^-1 U = sum_i L_i R_i / (s - lambda_i)   (r x r, m/N).

Exactly (both sides are ratios of characteristic polynomials),

    f(s) = c p_cand(s) / (p_ref(s) den_sp(s)^r),   c = det(M0 + b_inf Lm) / det(M_r),

with ``p_cand`` and ``p_ref`` the characteristic polynomials of the candidate's physical
state matrix and of the reference, and ``den_sp`` the denominator of the strictly proper
part of ``Y`` (the device poles). Hence, for any line ``Re s = sigma``,

    #{candidate poles with Re > sigma} = W(sigma) + #{lambda_i: Re > sigma}
                                          + r #{device poles: Re > sigma},

where ``W`` is the winding number of ``f`` along the line (argument principle; the
reference and device poles are known). Nothing here assumes symmetry; ``K0`` may be
singular as long as the reference restrains the rigid-body modes (the default reference
adds a spring and a damper at the device locations for that reason).

Per candidate
-------------
1. Candidates for the least-damped pole: the dense eigenvalues of a reduced model (a
   one-sided Galerkin projection of ``M0, C0, K0, U`` on the reference modes of smallest
   modulus and the least damped ones, plus the static and one dynamic correction
   ``D_ref(s0)^-1 U``); for ``n`` no larger than the basis the projection is exact.
2. Each of the ``n_refine`` least damped Ritz values is refined by Newton's method on the
   exact ``f`` (``f'/f = tr((I + hG)^-1 (h' G + h G'))``). Reference modes that the devices
   cannot see (zero coupling) are poles of every candidate and are added as they are.
3. Certification of the largest real part ``p*``:

   * the pole itself: the argument principle on the circle ``|s - p*| = rho``,
     ``rho = 1e-8 (|p*| + omega_lo)``, must count at least one candidate pole inside; and,
     against gross errors, the eigenvector ``x = D_ref(p*)^-1 U alpha`` (``alpha`` spanning
     the null space of ``I + h G``) must satisfy the ORIGINAL matrices, with the relative
     residual ``||D(p*) x|| / (|p|^2 ||M0 x|| + |p| ||C0 x|| + ||K0 x|| + |p Y| ||Lm x||)``
     below ``residual_tol`` (1e-6; about 1e-14 for the 17-DOF vehicle, 1e-8 for the
     2000-DOF flexible carbody whose modes reach 1e8 rad/s; above ``sketch_above`` DOFs it
     is estimated through a fixed random projection, see :meth:`StabilityPrecompute.
     _build_sketch`). Refined zeros that fail are dropped and the next one is tried;
   * nothing to its right: the argument principle along ``Re s = Re p* + delta``
     (``delta = 1e-8 (|p*| + omega_lo)``) must count no candidate pole to the right. The
     phase of ``f`` (deflated by the refined poles, which removes their sharp features next
     to the line) is tracked by adaptive bisection on ``omega = omega_lo sinh(u)`` up to
     ``1e5`` times the largest reference, device or coupling frequency, a sub-interval
     accepted only when both half-steps turn by less than pi/4 and the Simpson and
     trapezoid integrals of ``f'/f`` agree with the sampled change of ``log f``; the far
     end must reach ``f -> c`` (within 5 %) and the winding number come out an integer.
     A refined zero whose nearest coupled reference mode lies close to the line takes that
     mode as its deflation partner, which removes the mode's pole from ``f`` as well (the
     reference's least damped mode, moved by the device across the line, is otherwise a
     sharp feature there); factors with a point right of the line are counted back.
     The starting grid holds ``grid_density`` samples per unit of ``u`` plus one at the
     frequency of every Ritz value and refined zero (except Ritz values nearly cancelled
     by a reference mode: a pole-zero pair closer together than a tenth of its distance
     to the line cannot straddle it).

   The circle and the line are tracked together: each bisection round is one evaluation
   of ``f`` at the new points of both.

   So the largest real part is certified to within ``rho + delta`` (about 2e-8 relative)
   and the returned pole is within ``rho`` of a true pole. If the count fails, the
   leading Ritz values are refined again with the zeros found so far deflated (two pole
   pairs closer than the Ritz values resolve, e.g. next to a lightly damped device
   resonance, converge to one zero from both starts; a zero the deflated iteration finds
   again is the second copy of a double pole, e.g. of two identical device pairs, and is
   kept, so the line deflates it twice), then all Ritz values are refined,
   the count repeated after each; if it still fails (or no refined zero
   passes, or the precompute could not be verified), the dense eigenvalues are computed.
   :attr:`StabilityReport.method` says which path gave the answer and
   :attr:`StabilityReport.reason` why a fallback happened.

Reference modes the devices cannot see (coupling ``|L_i| |R_i| / |lambda_i|`` below 1e-13
of the largest, e.g. bending modes with nodes at the device locations) are poles of every
candidate to within that coupling and enter the pool of poles as they are.

Newton's method, the residual and the local circle use every mode, unless the line's ``G``
below is checked to 1e-12 (1e-11 for the circle) at their moduli. The certifying line, which
needs the phase of ``f`` and not its last digits, leaves out the near terms of weakly coupled
modes (those contributing at most 1e-7 of ``G`` even at their own resonance): with few modes
left, a direct sum over them plus three real poles that carry the others' first three
moments (keeping ``s^2 G -> U^T M_r^-1 U`` exact); with many,
:class:`~lmopt.dynamics.polesum.PoleSum` with
all modes in its far series. This line ``G`` is used only if it stays within 1e-6 of the
full modal sum on a wide grid (imaginary axis, a damped line and every mode frequency;
:attr:`StabilityPrecompute.cut_error`). A relative change that small in ``G`` changes ``f``
by far less than ``|f|`` wherever ``I + h G`` is not nearly singular, so it cannot change the
winding number unless a candidate pole lies within about that distance of the line: the
pole being certified is deflated and resolved with every mode.

The eigendecomposition can come from a
:class:`~lmopt.dynamics.frequency.FrequencyPrecompute` with the
same reference (``keep_modes=True`` there, ``modes=`` here), so one ``O(n^3)`` step serves
both engines; the modes are checked against direct solves either way.

Residual risk (stated, not hidden): sampling cannot exclude two unknown zeros lying
within one accepted sub-interval and much closer to the line than its length (a
double-pole feature that the endpoints and midpoint of the sub-interval do not see).
The Ritz values are a second, independent net for exactly those poles.

Units: s and poles in rad/s (1/s for real parts), ``Y`` in Ns/m, ``M`` in kg, ``C`` in
Ns/m, ``K`` in N/m (rotational DOFs: kg m^2, Nms/rad, Nm/rad).

Code: the precompute and the per-candidate driver are here; the dense reference and
:class:`StabilityReport` in :mod:`lmopt.dynamics.dense_poles`, steps 1 and 2 in
:mod:`lmopt.dynamics.pole_refinement`, step 3 in :mod:`lmopt.dynamics.pole_certification`,
batches (``analyse_batch``: the engine per candidate and the fast path's first attempt for
all at once) in :mod:`lmopt.dynamics.batch_certification`, the shared line's verdict of a
batch (``verdict_batch``) in :mod:`lmopt.dynamics.stability_verdict` and the candidate's
``h(s)``, the paths and the deflation factors in :mod:`lmopt.dynamics.argument_principle`.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla

from lmopt.devices.admittance import Admittance
from lmopt.devices.batch import RationalBatch
from lmopt.dynamics.argument_principle import (
    _Batch,
    _Candidate,
    _deflation_terms,
    _log_f,
    _merge,
    _nearest_distance,
    candidate_of,
    candidates_of,
)
from lmopt.dynamics.batch_certification import BatchCertification
from lmopt.dynamics.dense_poles import (
    StabilityReport,
    _as_u,
    _upper,
    dense_least_damped,
    dense_least_damped_batch,
)
from lmopt.dynamics.location import LocationMatrix
from lmopt.dynamics.pole_certification import PoleCertification
from lmopt.dynamics.pole_refinement import PoleRefinement
from lmopt.dynamics.polesum import PoleSum
from lmopt.dynamics.stability_verdict import StabilityVerdict

__all__ = [
    "BATCH_DENSE_BELOW",
    "StabilityPrecompute",
    "StabilityReport",
    "dense_least_damped",
    "dense_least_damped_batch",
    "least_damped_pole",
]


BATCH_DENSE_BELOW = 78
"""Physical state size up to which :meth:`StabilityPrecompute.analyse_batch` with
``method="auto"`` uses dense eigenvalues: the measured crossover in batches
(``python benchmarks/crossover.py``, two runs on 22 Dec: dense cheaper up to 68 and 78
states, the fast path from 70 and 80 states on; 88 / 100 before the fast path's batch
costs fell that day; see benchmarks/README.md). One at a time the crossover is higher
(``auto_dense_below``, 150), since batching removes more of the fast path's Python
overhead than of the dense one's."""


def least_damped_pole(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    U: np.ndarray | LocationMatrix,
    admittance: Admittance,
    *,
    margin: float = 0.0,
    precompute: StabilityPrecompute | None = None,
    method: str = "auto",
) -> tuple[complex, bool, str]:
    """Least-damped physical pole (rad/s), stability by ``margin`` (1/s), and the path used.

    Parameters
    ----------
    M, C, K, U, admittance, margin:
        As for :func:`dense_least_damped`.
    precompute:
        A :class:`StabilityPrecompute` of the same ``(M, C, K, U)``; without one the dense
        eigenvalues are used (building a precompute costs one dense eigendecomposition).
    method:
        ``"auto"`` (with a precompute: fast unless the model is small enough for dense
        eigenvalues to be cheaper, see :meth:`StabilityPrecompute.analyse`; without one:
        dense), ``"fast"`` or ``"dense"``.

    Returns
    -------
    (pole, stable, method_used):
        ``method_used`` is ``"fast"``, ``"dense"`` or ``"dense-fallback"``.
    """
    if method not in ("auto", "fast", "dense"):
        raise ValueError(f"method '{method}' is not one of auto, fast, dense")
    if method == "dense" or precompute is None:
        return dense_least_damped(M, C, K, U, admittance, margin).as_tuple()
    return precompute.analyse(admittance, margin, "fast" if method == "fast" else "auto").as_tuple()


# ---------------------------------------------------------------------------
# The precompute
# ---------------------------------------------------------------------------


class StabilityPrecompute(PoleRefinement, PoleCertification, BatchCertification, StabilityVerdict):
    """Once-per-model data for the fast least-damped pole of many candidate devices.

    Parameters
    ----------
    M, C, K:
        Base mass (kg), damping (Ns/m) and stiffness (N/m) matrices, n x n, without the
        device; need not be symmetric; ``K`` may be singular (``M`` must not be).
    U:
        Device locations, n x r (or a :class:`~lmopt.dynamics.location.LocationMatrix`).
    Y_ref:
        Reference admittance (e.g. the baseline design); only its polynomial part
        ``b_inf s + d + k0/s`` is used. ``None``: a spring and a damper at the device
        locations scaled from the model, ``k = 0.1 ||K||_F / ||Lm||_F`` and
        ``c = 0.1 ||C||_F / ||Lm||_F`` (raised tenfold, twice, if that reference is
        defective), so that rigid-body modes the devices restrain are removed from the
        reference.
    n_modes:
        Reference modes of smallest modulus kept in the reduced model.
    n_least_damped:
        Further reference modes of largest real part kept in the reduced model. The
        Ritz values only start Newton's method and seed the line, so the basis is kept
        small: its dense eigenvalues are the largest single cost per candidate (10 and 4
        against the former 40 and 10: 29 -> 23 basis vectors at n = 200, 52 -> 22 for the
        2000-DOF export with modes to 2 kHz, 3.7 against 5.9 ms per candidate there; see
        benchmarks/README.md).
    n_refine:
        Ritz values (upper half-plane) refined by Newton's method per candidate.
    residual_tol:
        Largest relative residual accepted for a refined pole (see :meth:`_residual`: a
        check against gross errors; the local count certifies the pole).
    max_evaluations:
        Budget of evaluations of ``f`` for one argument-principle count.
    auto_dense_below:
        With ``method="auto"``, physical state sizes up to this use dense eigenvalues.
    auto_dense_below_batch:
        The same for :meth:`analyse_batch` (default :data:`BATCH_DENSE_BELOW`).
    grid_density:
        Initial samples per unit of ``u = asinh(omega / omega_lo)`` on the certifying line
        (adaptive bisection refines from there; the acceptance tests do not depend on it).
    sketch_rows, sketch_above:
        For ``n > sketch_above``, the residual check of a refined pole is computed through a
        fixed random projection with ``sketch_rows`` rows (``O(rows N)`` instead of
        ``O(n^2)``; see :meth:`_build_sketch`); 0 rows: always the full residual.
    modes:
        The reference modes ``(lambda, Vx, R)`` with ``D_ref(s)^-1 U = Vx diag(1 / (s -
        lambda)) R`` for ``Y_ref``'s polynomial part, e.g. :attr:`lmopt.dynamics.frequency.
        FrequencyPrecompute.modes` of a frequency precompute with the same reference: the
        eigendecomposition (the bulk of the precompute) is then not repeated. They are
        checked like the precompute's own (direct solves at three points); if they fail,
        the modes are computed here.
    series_above:
        With at least this many reference modes, ``G(s)`` is evaluated by
        :class:`~lmopt.dynamics.polesum.PoleSum` (near modes summed, far modes by series with a
        bounded remainder) instead of the direct modal sum.

    Attributes
    ----------
    available:
        Whether the fast path can be used; when not, :meth:`analyse` returns dense results
        with ``method="dense-fallback"`` and :attr:`reason`.
    reason:
        Why the fast path is unavailable.
    reference:
        ``(b_inf, d, k0)`` of the reference: kg, Ns/m, N/m.
    modal_error:
        Relative error of the modal ``G(s)`` (as evaluated, series included) against a
        direct solve at three test points.
    series_error:
        Relative difference of the series evaluation and the direct modal sum at the same
        points (0 when the direct sum is used).
    n_cut, cut_error:
        Weakly coupled modes whose near terms the certifying line leaves out, and the largest
        relative change of ``G`` that causes on the check grid (0 when none are left out).
    """

    def __init__(
        self,
        M: np.ndarray,
        C: np.ndarray,
        K: np.ndarray,
        U: np.ndarray | LocationMatrix,
        Y_ref: Admittance | None = None,
        *,
        n_modes: int = 10,
        n_least_damped: int = 4,
        n_refine: int = 3,
        residual_tol: float = 1e-6,
        max_evaluations: int = 20000,
        auto_dense_below: int = 150,
        auto_dense_below_batch: int = BATCH_DENSE_BELOW,
        grid_density: float = 1.5,
        sketch_rows: int = 16,
        sketch_above: int = 300,
        series_above: int = 1000,
        modes: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self.M = np.asarray(M, dtype=float)
        self.C = np.asarray(C, dtype=float)
        self.K = np.asarray(K, dtype=float)
        self.U = _as_u(U)
        n, r = self.U.shape
        if self.M.shape != (n, n) or self.C.shape != (n, n) or self.K.shape != (n, n):
            raise ValueError(f"M, C, K must be {n} x {n} to match U ({n} x {r})")
        self.n, self.r = n, r
        self.n_refine = int(n_refine)
        self.residual_tol = float(residual_tol)
        self.max_evaluations = int(max_evaluations)
        self.auto_dense_below = int(auto_dense_below)
        self.auto_dense_below_batch = int(auto_dense_below_batch)
        self.grid_density = float(grid_density)
        self.series_above = int(series_above)
        self.shared_modes = False
        self.series_error = float("nan")
        self.available = False
        self.reason = ""
        self.modal_error = float("nan")
        Lm = self.U @ self.U.T
        sv = np.linalg.svd(self.U, compute_uv=False)
        self.rank_U = int(np.sum(sv > 1e-12 * max(sv[0], 1e-300))) if sv.size else 0

        if Y_ref is not None:
            sp = Y_ref.split()
            tries = [(sp.b_inf, sp.d, sp.k0)]
        else:
            UtU = float(np.linalg.norm(self.U.T @ self.U)) ** 2
            UtU = max(UtU, 1e-300)
            k_s = 0.1 * float(np.linalg.norm(self.U.T @ self.K @ self.U)) / UtU
            c_s = 0.1 * float(np.linalg.norm(self.U.T @ self.C @ self.U)) / UtU
            if k_s == 0.0:
                k_s = 0.1 * float(np.linalg.norm(self.U.T @ self.M @ self.U)) / UtU  # 1 rad/s
            tries = [(0.0, c_s * f, k_s * f) for f in (1.0, 10.0, 100.0)]
        if modes is not None and Y_ref is None:
            raise ValueError("modes= needs the reference Y_ref they were computed for")
        for b_ref, d_ref, k_ref in tries:
            self.reference = (float(b_ref), float(d_ref), float(k_ref))
            ok, why = False, ""
            if modes is not None:
                ok, why = self._build_modal(Lm, modes)
                self.shared_modes = ok
            if not ok:
                ok, why = self._build_modal(Lm)
            if ok:
                self.available = True
                self.reason = ""
                break
            self.reason = why
        self._sketch: tuple[np.ndarray, ...] | None = None
        if self.available:
            self._build_reduced(int(n_modes), int(n_least_damped))
            if sketch_rows and self.n > sketch_above:
                self._build_sketch(int(sketch_rows))

    # -- precompute -----------------------------------------------------------
    def _build_modal(
        self, Lm: np.ndarray, modes: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    ) -> tuple[bool, str]:
        n = self.n
        b_ref, d_ref, k_ref = self.reference
        Mr = self.M + b_ref * Lm
        Cr = self.C + d_ref * Lm
        Kr = self.K + k_ref * Lm
        self._Mr, self._Cr, self._Kr = Mr, Cr, Kr
        try:
            lu_m = sla.lu_factor(Mr)
        except (ValueError, np.linalg.LinAlgError):
            return False, "the reference mass matrix is singular"
        MiU = sla.lu_solve(lu_m, self.U)
        N = 2 * n
        if modes is not None:
            lam, Vx, R = (np.asarray(x, dtype=complex) for x in modes)
            if lam.shape != (N,) or Vx.shape != (n, N) or R.shape != (N, self.r):
                return False, "the given modes do not match the model"
            if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(R))):
                return False, "the given modes are not finite"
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
                return False, "the reference eigenvalues are not finite"
            # R = rows of V^-1 times [0; M_r^-1 U]: only r right-hand sides are needed
            rhs = np.zeros((N, self.r))
            rhs[n:] = MiU
            with np.errstate(all="ignore"):
                try:
                    lu_v = sla.lu_factor(Vr, check_finite=False)
                    R = sla.lu_solve(lu_v, rhs.astype(complex), check_finite=False)
                except (ValueError, np.linalg.LinAlgError):
                    return False, "the reference eigenvector matrix is singular (defective)"
                del lu_v
            if not np.all(np.isfinite(R)):
                return False, "the reference eigenvector matrix is singular (defective)"
            Vx = Vr[:n].copy()
            del Vr
        L = self.U.T @ Vx  # r x N
        self.lam = lam
        self._Vx = Vx
        self._L = L
        self._R = R
        self._Zm = (L.T[:, :, None] * R[:, None, :]).reshape(N, self.r * self.r)
        self._Gm = self.U.T @ MiU  # U^T M_r^-1 U
        self._gm_norm = float(np.linalg.norm(self._Gm, 2))
        self._gm_eig = np.linalg.eigvals(self._Gm).astype(complex).tolist()  # det(I + b Gm)
        mags = np.abs(lam)
        self.omega_big = float(max(np.max(mags), 1e-12))
        nz = mags[mags > 1e-9 * self.omega_big]
        self.omega_lo = float(0.1 * (np.min(nz) if nz.size else self.omega_big))
        # modes the devices cannot see are poles of every candidate; G is summed over the
        # others when that is as accurate (checked against direct solves below)
        coup = np.linalg.norm(L, axis=0) * np.linalg.norm(R, axis=1) / (mags + self.omega_lo)
        cmax = float(np.max(coup)) if coup.size else 0.0
        unseen = coup <= 1e-13 * cmax if cmax > 0 else np.ones(lam.size, dtype=bool)
        self._fixed = lam[unseen]
        self._coupled_up = lam[~unseen & (lam.imag > 0)]
        self._coupled_re = self._coupled_up.real.tolist()
        self._coupled_scale = (np.abs(self._coupled_up) + self.omega_lo).tolist()
        self._fixed_by_imag = self._fixed[np.argsort(self._fixed.imag, kind="stable")]
        self._lam_by_imag = lam[np.argsort(lam.imag, kind="stable")]
        self._lam_imag_sorted = self._lam_by_imag.imag.tolist()  # for bisect
        self._lam_real_sorted = np.sort(lam.real).tolist()
        w_mid = float(np.sqrt(self.omega_lo * 10.0 * np.median(mags[mags > 0]))) if nz.size else 1.0
        tests = np.array([1j * w_mid, w_mid * (-0.05 + 0.7j), 10j * w_mid])
        direct = []
        for st in tests:
            Dt = st * st * Mr + st * Cr + Kr
            try:
                direct.append((st, self.U.T @ np.linalg.solve(Dt, self.U.astype(complex))))
            except np.linalg.LinAlgError:
                continue

        def modal_error() -> float:
            err = 0.0
            for st, Gd in direct:
                Gmod = self._G(np.array([st]))[0]
                err = max(err, float(np.linalg.norm(Gmod - Gd) / max(np.linalg.norm(Gd), 1e-300)))
            return err

        self.n_cut = 0
        self.cut_error = 0.0
        self._ps = PoleSum(lam, self._Zm, exact_below=self.series_above)
        self._ps_line = self._ps
        self._cut_moduli = np.zeros(0)
        self._cut_err_upto = np.zeros(0)
        ps_err = 0.0
        for st, _ in direct:  # the series against the direct modal sums
            Gs = self._ps.evaluate(np.array([st]), derivative=False)[0]
            Ge = self._ps.exact(np.array([st]), derivative=False)[0]
            ps_err = max(ps_err, float(np.linalg.norm(Gs - Ge) / max(np.linalg.norm(Ge), 1e-300)))
        self.series_error = ps_err
        self.modal_error = err = modal_error()
        if not np.isfinite(err) or err > 1e-8:
            return False, (
                f"the modal form of the reference is inaccurate (relative error {err:.2g}): "
                "defective reference modes, e.g. rigid-body modes the devices do not restrain"
            )
        near = self._near_mask(lam, self._Zm, mags)
        if near is not None and not np.all(near):
            # for the certifying line only: modes whose contribution is small even at their own
            # resonance stay in the far series but are left out of the near sums, if G stays
            # within 1e-6 of the full modal sum on a wide grid (imaginary axis, a damped line,
            # every mode frequency)
            ps_cut = self._line_sum(lam, self._Zm, mags, near)
            w = self.omega_lo * np.logspace(
                0.0, math.log10(1e5 * self.omega_big / self.omega_lo), 160
            )
            grid = np.concatenate([1j * w, -self.omega_lo + 1j * w, 1j * np.abs(lam.imag)])
            grid = grid[grid != 0]
            zn = np.linalg.norm(self._Zm, axis=1)
            cut_err = 0.0
            errs = []
            for k in range(0, grid.size, 256):  # in blocks: points x modes stays small
                g = grid[k : k + 256]
                full = self._ps.exact(g, derivative=False)[0]
                cut = ps_cut.evaluate(g, derivative=False)[0]
                # the direct sum's own rounding: eps times the sum of its terms' magnitudes
                with np.errstate(all="ignore"):
                    terms = (1.0 / np.abs(g[:, None] - lam[None, :])) @ zn
                nf = np.linalg.norm(full, axis=1)
                e = np.linalg.norm(cut - full, axis=1) / (nf + 1e-13 * terms)
                cut_err = max(cut_err, float(np.max(e)))
                errs.append(e)
            if cut_err <= 1e-6:
                self._ps_line, self.n_cut, self.cut_error = ps_cut, int(np.sum(~near)), cut_err
                # largest error at moduli up to each grid modulus: where the cut G is as good
                # as the full one (the local circle around a pole may then use it too)
                order = np.argsort(np.abs(grid))
                self._cut_moduli = np.abs(grid)[order]
                self._cut_err_upto = np.maximum.accumulate(np.concatenate(errs)[order])
        return True, ""

    def _line_sum(
        self, lam: np.ndarray, Zm: np.ndarray, mags: np.ndarray, near: np.ndarray
    ) -> PoleSum:
        """``G`` for the certifying line without the near terms of the modes not in ``near``.

        Few modes left: direct sums over them plus three real poles (at 0.5, 1 and 2 times
        the others' largest modulus) whose residues keep the others' first three moments
        ``sum Z_i lambda_i^k``, k = 0, 1, 2 (so ``s^2 G -> U^T M_r^-1 U`` stays exact).
        Many: :class:`PoleSum` with every mode in its far series and only ``near`` in its
        near sums.
        """
        if int(np.sum(near)) >= self.series_above:
            return PoleSum(lam, Zm, exact_below=self.series_above, near=near)
        out = ~near
        top = float(np.max(mags[out]))
        x = lam[out] / top
        moments = np.vstack([(Zm[out] * (x**k)[:, None]).sum(axis=0) for k in range(3)])
        mu = np.array([-0.5, -1.0, -2.0])  # in units of top: sum_j R_j mu_j^k = moment k
        R = np.linalg.solve(np.vander(mu, 3, increasing=True).T, moments)
        lam_c = np.concatenate([lam[near], mu * top])
        Zm_c = np.vstack([Zm[near], R])
        return PoleSum(lam_c, Zm_c, exact_below=self.series_above)

    def _near_mask(self, lam: np.ndarray, Zm: np.ndarray, mags: np.ndarray) -> np.ndarray | None:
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
            gn = np.linalg.norm(self._ps.evaluate(pts, derivative=False)[0], axis=1)
            d = np.maximum(np.abs(lam.real), 1e-9 * (mags + self.omega_lo))
            ratio = zn / (d * gn)
        return ~(np.isfinite(ratio) & (ratio <= 1e-7))

    def _build_reduced(self, n_modes: int, n_least: int) -> None:
        n, lam = self.n, self.lam
        order = np.argsort(np.abs(lam), kind="stable")
        keep = set(order[: min(n_modes, lam.size)].tolist())
        keep |= set(np.argsort(-lam.real, kind="stable")[: min(n_least, lam.size)].tolist())
        idx = np.array(sorted(keep), dtype=int)
        cols = [self._Vx[:, idx].real, self._Vx[:, idx].imag]
        wc = float(np.max(np.abs(lam[idx]))) if idx.size else self.omega_lo
        # static (s0 = 0) and one dynamic correction D_ref(s0)^-1 U (modal acceleration)
        for s0 in (0.0, 1j * max(wc, self.omega_lo)):
            D0 = s0 * s0 * self._Mr + s0 * self._Cr + self._Kr
            with np.errstate(all="ignore"):
                try:
                    X = np.linalg.solve(D0, self.U.astype(complex))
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
        self._T = T
        self._Mred = T.T @ self.M @ T
        self._Cred = T.T @ self.C @ T
        self._Kred = T.T @ self.K @ T
        self._Ured = T.T @ self.U
        self._Lred = self._Ured @ self._Ured.T

    # -- the exact r x r function -----------------------------------------------
    def _G(self, s: np.ndarray) -> np.ndarray:
        """``G(s) = U^T D_ref(s)^-1 U`` (m/N) from the modes: near sums and far series."""
        s = np.asarray(s, dtype=complex).ravel()
        G, _ = self._ps.evaluate(s, derivative=False)
        return G.reshape(s.size, self.r, self.r)

    def _eval(
        self,
        cb: _Batch,
        s: np.ndarray,
        k: np.ndarray,
        deflate: np.ndarray | None = None,
        ps: PoleSum | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``log f(s)`` (principal phase) and ``f'/f`` at ``s`` for candidates ``k`` of ``cb``.

        Deflation multiplies ``f`` by ``prod (s - a_j) / (s - p_j)`` over the pairs given as
        rows ``(p_j, a_j)`` of ``deflate``.
        """
        s = np.asarray(s, dtype=complex).ravel()
        r = self.r
        with np.errstate(all="ignore"):
            Gf, Gpf = (self._ps if ps is None else ps).evaluate(s)
            G = Gf.reshape(s.size, r, r)
            Gp = Gpf.reshape(s.size, r, r)
            hs, hp = cb.h(s, k)
            logf, g = _log_f(G, Gp, hs, hp)
            if deflate is not None and deflate.size:
                dl, dg = _deflation_terms(s, deflate)
                logf, g = logf + dl, g + dg
        return logf, g

    def _candidate(self, adm: Admittance) -> _Candidate:
        """One candidate relative to the reference (:func:`candidate_of`)."""
        return candidate_of(adm, self.reference)

    def _candidates(self, batch: RationalBatch, idx: list[int]) -> list[_Candidate]:
        """Rows ``idx`` of a batch relative to the reference (:func:`candidates_of`)."""
        return candidates_of(batch, idx, self.reference)

    # -- pieces of the fast path -------------------------------------------------
    def _radius(self, p: np.ndarray | complex) -> np.ndarray:
        """The radius ``rho = 1e-8 (|p| + omega_lo)`` (rad/s) that a pole at ``p`` is
        certified to (the local circle) and the line's offset from it."""
        return 1e-8 * (np.abs(p) + self.omega_lo)

    def _cut_errors(self, moduli: np.ndarray) -> np.ndarray:
        """:meth:`_cut_error_at` of each modulus on its own."""
        if self._ps_line is self._ps or moduli.size == 0:
            return np.zeros(moduli.shape)
        j = np.searchsorted(self._cut_moduli, moduli, side="left")
        out = np.full(moduli.shape, np.inf)
        inside = j < self._cut_moduli.size
        out[inside] = self._cut_err_upto[j[inside]]
        return out

    def _cut_error_at(self, moduli: np.ndarray) -> float:
        """Largest checked error of the line's ``G`` at moduli up to the next grid modulus
        of each given one (0 without a cut, inf beyond the check grid)."""
        if self._ps_line is self._ps or moduli.size == 0:
            return 0.0
        j = np.searchsorted(self._cut_moduli, moduli, side="left")
        if np.any(j >= self._cut_moduli.size):
            return float("inf")
        return float(np.max(self._cut_err_upto[j]))

    def _best(
        self, cand: _Candidate, zeros: np.ndarray, extra: np.ndarray, excluded: set[int]
    ) -> tuple[complex | None, float, int, int]:
        """The largest-real-part pole that passes the residual check.

        ``zeros`` are refined zeros of ``f`` (each must pass :meth:`_residual`; those that fail
        are dropped), ``extra`` poles known exactly (unseen reference modes, uncancelled
        device poles), ``excluded`` indices into ``zeros`` already rejected by their local
        count. Returns ``(pole, residual, index into the pool, n_dropped)``; the pole is None
        when nothing passes.
        """
        pool = np.concatenate([zeros, extra])
        dropped = 0
        for i in np.argsort(-pool.real, kind="stable"):
            if int(i) in excluded:
                continue
            p = _upper(pool[i])
            if i >= zeros.size:
                return p, float("nan"), int(i), dropped
            res = self._residual(cand, p)
            if res <= self.residual_tol:
                return p, res, int(i), dropped
            dropped += 1
        return None, float("nan"), -1, dropped

    def count_right_of(
        self, admittance: Admittance, sigma: float, deflate: np.ndarray | None = None
    ) -> tuple[int | None, int]:
        """Certified number of candidate poles with ``Re > sigma`` (argument principle).

        Parameters
        ----------
        admittance:
            The candidate ``Y(s)``, Ns/m.
        sigma:
            Abscissa of the line, 1/s.
        deflate:
            Optional rows ``(p_j, a_j)`` (complex, off the line, conjugate pairs included)
            whose factor ``(s - a_j)/(s - p_j)`` multiplies ``f``; the count is corrected
            for those right of the line, so it does not change.

        Returns
        -------
        (count, n_evaluations):
            ``count`` is None when the phase could not be resolved within the budget.
        """
        if not self.available:
            return None, 0
        cand = self._candidate(admittance)
        return self._count(cand, float(sigma), deflate, seeds=np.zeros(0))

    # -- public ---------------------------------------------------------------
    def analyse(
        self, admittance: Admittance, margin: float = 0.0, method: str = "fast"
    ) -> StabilityReport:
        """Least-damped pole of one candidate, certified (or from the dense fallback).

        Parameters
        ----------
        admittance:
            The candidate device ``Y(s)``, Ns/m.
        margin:
            Required decay rate, 1/s: stable means ``max Re(pole) < -margin``.
        method:
            ``"fast"`` (certified, dense fallback), ``"dense"``, or ``"auto"``: dense when
            the physical state has at most :attr:`auto_dense_below` states (dense
            eigenvalues are then cheaper: 0.4 ms against 2.6 ms for the 17-DOF vehicle),
            else fast.
        """
        if method not in ("fast", "dense", "auto"):
            raise ValueError(f"method '{method}' is not one of fast, dense, auto")
        if method == "auto":
            q = admittance.split().n_states
            small = 2 * self.n + self.r * q <= self.auto_dense_below
            method = "dense" if small else "fast"
        if method == "dense":
            return dense_least_damped(self.M, self.C, self.K, self.U, admittance, margin)
        if not self.available:
            return self._fallback(admittance, margin, self.reason)
        cand = self._candidate(admittance)
        if self._is_reference(cand):
            return self._reference_report(margin)
        ritz = self._ritz(cand)
        up, extra = self._starts(cand, ritz)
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
            z, ne = self._newton(cand, starts, zeros if deflated else None)
            n_eval += ne
            # with the known zeros deflated, a zero found again at one of them is a second
            # copy (a double pole: e.g. the relaxation modes of two identical device pairs),
            # kept so that the line deflates it twice
            zeros = np.concatenate([zeros, z]) if deflated else _merge(zeros, z, self.omega_lo)
            excluded: set[int] = set()
            extra_a = np.array(extra, dtype=complex)
            seeds = np.concatenate([zeros, up])
            while True:
                p, res, i, dropped = self._best(cand, zeros, extra_a, excluded)
                if p is None:
                    n_rej = dropped + len(excluded)
                    why = (
                        f"no refined pole passed its checks ({n_rej} rejected)"
                        if n_rej
                        else "no pole found"
                    )
                    break
                local, cnt, sigma, ne = self._certify(cand, p, i < zeros.size, zeros, seeds)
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
        return self._fallback(admittance, margin, why, n_eval)

    @staticmethod
    def _is_reference(cand: _Candidate) -> bool:
        return cand.q == 0 and cand.db == 0.0 and cand.dd == 0.0 and cand.dk == 0.0

    def _reference_report(self, margin: float) -> StabilityReport:
        """The candidate is the reference: its poles are the reference modes."""
        p = _upper(self.lam[int(np.argmax(self.lam.real))])
        return StabilityReport(p, bool(p.real < -margin), "fast", float(margin))

    def _starts(self, cand: _Candidate, ritz: np.ndarray) -> tuple[np.ndarray, list[complex]]:
        """Ritz values to refine (upper half-plane, not unseen modes, by decreasing real
        part) and the exactly known pole that can be reached first (a list of 0 or 1)."""
        up = ritz[ritz.imag >= -1e-12 * (np.abs(ritz) + self.omega_lo)]
        fixed = self._fixed
        if fixed.size and up.size:
            dist = _nearest_distance(up, self._fixed_by_imag)
            up = up[dist > 1e-8 * (np.abs(up) + self.omega_lo)]
        up = up[np.argsort(-up.real, kind="stable")]
        # poles known exactly: only the one with the largest real part can be reached first
        known = fixed
        if self.rank_U < self.r and cand.device_poles.size:
            known = np.concatenate([fixed, cand.device_poles])
        extra = [complex(known[int(np.argmax(known.real))])] if known.size else []
        return up, extra

    def least_damped(
        self, admittance: Admittance, margin: float = 0.0, method: str = "fast"
    ) -> tuple[complex, bool, str]:
        """``(pole, stable, method_used)`` of one candidate; see :meth:`analyse`."""
        return self.analyse(admittance, margin, method).as_tuple()

    def _fallback(
        self, admittance: Admittance, margin: float, why: str, n_eval: int = 0
    ) -> StabilityReport:
        rep = dense_least_damped(
            self.M, self.C, self.K, self.U, admittance, margin, method="dense-fallback", reason=why
        )
        return StabilityReport(
            rep.pole, rep.stable, rep.method, rep.margin, why, n_evaluations=n_eval
        )
