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
     is estimated through a fixed random projection, see
     :class:`~lmopt.dynamics.pole_refinement.PoleRefinement`). Refined zeros that fail
     are dropped and the next one is tried;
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

Device groups
-------------
A grouped design (:class:`~lmopt.devices.group_design.GroupedAdmittance`: group ``g``'s
``Y_g`` on its ``r_g`` columns of ``U``) is a candidate with one ``h`` per device column,
``f(s) = det(I + diag(h_col(s)) G(s))`` on the same reference modes, and the count's device
term is the sum over the columns of their group's device poles right of the line
(:class:`~lmopt.dynamics.column_candidate.ColumnCandidate`); ``c = det(I + diag(db_col)
Gm)``. Its Ritz values come from the reduced model with each group on its own columns.
The shared line's verdict takes grouped designs as it takes one-group batches (one ``G`` per
point, one ``h`` per candidate and column); the pole path analyses them one at a time.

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

Code: one object holds what is computed once per operating point, the
:class:`~lmopt.dynamics.reference_modes.ReferenceModes` (the reference eigendecomposition,
the modal ``G`` and the line's cheaper one); components take it: steps 1 and 2 in
:class:`~lmopt.dynamics.pole_refinement.PoleRefinement`, step 3 in
:class:`~lmopt.dynamics.pole_certification.PoleCertification`, the per-candidate driver
with its later attempts in :class:`~lmopt.dynamics.pole_path.PolePath`, batches in
:class:`~lmopt.dynamics.batch_certification.BatchCertification` and the shared line's
verdict of a batch in :class:`~lmopt.dynamics.stability_verdict.StabilityVerdict`; the
dense reference, the base model and :class:`StabilityReport` are in
:mod:`lmopt.dynamics.dense_poles`, the candidate's ``h(s)``, the paths and the deflation
factors in :mod:`lmopt.dynamics.argument_principle`. :class:`StabilityPrecompute` builds
them and offers their public operations; :mod:`lmopt.dynamics.engines` states the
interfaces that the optimiser uses.
"""

from __future__ import annotations

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.devices.batch import RationalBatch
from lmopt.devices.group_design import GroupedAdmittance
from lmopt.dynamics.batch_certification import BATCH_DENSE_BELOW, BatchCertification
from lmopt.dynamics.dense_poles import (
    BaseModel,
    StabilityReport,
    dense_least_damped,
    dense_least_damped_batch,
)
from lmopt.dynamics.location import LocationMatrix
from lmopt.dynamics.pole_certification import PoleCertification
from lmopt.dynamics.pole_path import PolePath
from lmopt.dynamics.pole_refinement import PoleRefinement
from lmopt.dynamics.reference_modes import ReferenceModes, build_reference_modes
from lmopt.dynamics.stability_verdict import StabilityVerdict

__all__ = [
    "BATCH_DENSE_BELOW",
    "StabilityPrecompute",
    "StabilityReport",
    "dense_least_damped",
    "dense_least_damped_batch",
    "least_damped_pole",
]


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


class StabilityPrecompute:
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
        small: its dense eigenvalues are the largest single cost per candidate (figures in
        benchmarks/README.md).
    n_refine:
        Ritz values (upper half-plane) refined by Newton's method per candidate.
    residual_tol:
        Largest relative residual accepted for a refined pole (see
        :meth:`~lmopt.dynamics.pole_refinement.PoleRefinement.residual`: a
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
        ``O(n^2)``; see :class:`~lmopt.dynamics.pole_refinement.PoleRefinement`); 0 rows:
        always the full residual.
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
    base:
        The base model (:class:`~lmopt.dynamics.dense_poles.BaseModel`).
    reference_modes:
        The :class:`~lmopt.dynamics.reference_modes.ReferenceModes` (None when unavailable).
    refinement, certification, path, batches, verdict:
        The components built on them (None when unavailable, except ``batches`` and
        ``verdict``, which then fall back to dense eigenvalues):
        :class:`~lmopt.dynamics.pole_refinement.PoleRefinement`,
        :class:`~lmopt.dynamics.pole_certification.PoleCertification`,
        :class:`~lmopt.dynamics.pole_path.PolePath`,
        :class:`~lmopt.dynamics.batch_certification.BatchCertification` and
        :class:`~lmopt.dynamics.stability_verdict.StabilityVerdict`.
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
        base = BaseModel.of(M, C, K, U)
        self.base = base
        self.M, self.C, self.K, self.U = base.M, base.C, base.K, base.U
        self.n, self.r = base.n, base.r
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
        self.reference_modes: ReferenceModes | None = None
        for b_ref, d_ref, k_ref in tries:
            self.reference = (float(b_ref), float(d_ref), float(k_ref))
            found, why = None, ""
            if modes is not None:
                found, why = self._build(Lm, modes)
                self.shared_modes = found is not None
            if found is None:
                found, why = self._build(Lm)
            if found is not None:
                self.reference_modes = found
                self.available = True
                self.reason = ""
                break
            self.reason = why
        self.refinement: PoleRefinement | None = None
        self.certification: PoleCertification | None = None
        self.path: PolePath | None = None
        if self.reference_modes is not None:
            rm = self.reference_modes
            self.refinement = PoleRefinement(
                rm, int(n_modes), int(n_least_damped), int(sketch_rows), int(sketch_above)
            )
            self.certification = PoleCertification(rm, self.grid_density, self.max_evaluations)
            self.path = PolePath(
                rm,
                self.refinement,
                self.certification,
                n_refine=self.n_refine,
                residual_tol=self.residual_tol,
            )
        self.batches = BatchCertification(base, self.path, self.reason, self.auto_dense_below_batch)
        self.verdict = StabilityVerdict(self.batches, self.path)

    def _build(
        self, Lm: np.ndarray, modes: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    ) -> tuple[ReferenceModes | None, str]:
        """The reference modes for :attr:`reference` (given ``modes``, or computed), with
        :attr:`modal_error` and :attr:`series_error` recorded when they were checked."""
        found, why, modal_error, series_error = build_reference_modes(
            self.base, self.reference, Lm, self.series_above, modes
        )
        if not np.isnan(series_error):
            self.series_error = series_error
        if not np.isnan(modal_error):
            self.modal_error = modal_error
        return found, why

    # -- what is derived from the reference modes --------------------------------
    @property
    def lam(self) -> np.ndarray:
        """The reference modes (rad/s); empty when unavailable."""
        rm = self.reference_modes
        return np.zeros(0, dtype=complex) if rm is None else rm.lam

    @property
    def omega_lo(self) -> float:
        """A tenth of the smallest nonzero reference mode modulus (rad/s); NaN when
        unavailable."""
        return float("nan") if self.reference_modes is None else self.reference_modes.omega_lo

    @property
    def omega_big(self) -> float:
        """The largest reference mode modulus (rad/s); NaN when unavailable."""
        return float("nan") if self.reference_modes is None else self.reference_modes.omega_big

    @property
    def n_cut(self) -> int:
        """Weakly coupled modes the certifying line leaves out of its near sums."""
        return 0 if self.reference_modes is None else self.reference_modes.n_cut

    @property
    def cut_error(self) -> float:
        """The largest checked relative error of the line's ``G`` (0 without a cut)."""
        return 0.0 if self.reference_modes is None else self.reference_modes.cut_error

    # -- public ---------------------------------------------------------------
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
        if self.reference_modes is None or self.certification is None:
            return None, 0
        cand = self.reference_modes.candidate(admittance)
        return self.certification.count(cand, float(sigma), deflate, seeds=np.zeros(0))

    def analyse(
        self, admittance: Admittance | GroupedAdmittance, margin: float = 0.0, method: str = "fast"
    ) -> StabilityReport:
        """Least-damped pole of one candidate, certified (or from the dense fallback).

        Parameters
        ----------
        admittance:
            The candidate device ``Y(s)``, Ns/m, or a grouped design (one ``Y_g`` per
            device group, on a precompute built with the groups' location).
        margin:
            Required decay rate, 1/s: stable means ``max Re(pole) < -margin``.
        method:
            ``"fast"`` (certified, dense fallback), ``"dense"``, or ``"auto"``: dense when
            the physical state has at most :attr:`auto_dense_below` states (dense
            eigenvalues are then cheaper), else fast.
        """
        if method not in ("fast", "dense", "auto"):
            raise ValueError(f"method '{method}' is not one of fast, dense, auto")
        if method == "auto":
            if isinstance(admittance, Admittance):
                states = self.r * admittance.split().n_states
            else:  # device groups: every device's copy of its group's states
                states = admittance.n_states
            small = 2 * self.n + states <= self.auto_dense_below
            method = "dense" if small else "fast"
        if method == "dense":
            return self.base.dense(admittance, margin)
        if self.path is None:
            return self.base.fallback(admittance, margin, self.reason)
        return self.path.analyse(admittance, margin)

    def least_damped(
        self, admittance: Admittance | GroupedAdmittance, margin: float = 0.0, method: str = "fast"
    ) -> tuple[complex, bool, str]:
        """``(pole, stable, method_used)`` of one candidate; see :meth:`analyse`."""
        return self.analyse(admittance, margin, method).as_tuple()

    def analyse_batch(
        self,
        admittances: list[Admittance] | RationalBatch,
        margin: float = 0.0,
        method: str = "fast",
    ) -> list[StabilityReport]:
        """:meth:`analyse` of many candidates, each round vectorised across the batch
        (:meth:`~lmopt.dynamics.batch_certification.BatchCertification.analyse_batch`;
        ``"auto"`` switches at :attr:`auto_dense_below_batch` states). Grouped designs
        are analysed one at a time."""
        if _grouped(admittances):
            return [self.analyse(a, margin, method) for a in admittances]
        return self.batches.analyse_batch(admittances, margin, method)

    def verdict_sigma(self, margin: float = 0.0) -> float:
        """The abscissa of the verdict's line for ``margin`` (1/s)."""
        return self.verdict.verdict_sigma(margin)

    def verdict_batch(
        self,
        admittances: list[Admittance] | RationalBatch,
        margin: float = 0.0,
        method: str = "auto",
    ) -> list[StabilityReport]:
        """Certified ``stable`` of many candidates from one shared line, the pole only where
        it is needed
        (:meth:`~lmopt.dynamics.stability_verdict.StabilityVerdict.verdict_batch`); grouped
        designs: the shared line, then the pole path one at a time."""
        if _grouped(admittances):  # the shared line, then one at a time
            out = self.certified_stable(admittances, margin) if method != "dense" else None
            return [
                self.analyse(a, margin, method) if out is None or out[i] is None else out[i]
                for i, a in enumerate(admittances)
            ]
        return self.verdict.verdict_batch(admittances, margin, method)

    def certified_stable(
        self, admittances: list[Admittance] | RationalBatch, margin: float = 0.0
    ) -> list[StabilityReport | None]:
        """Per candidate its ``"line"`` report when the shared line certifies it stable,
        else None (:meth:`~lmopt.dynamics.stability_verdict.StabilityVerdict.
        certified_stable`)."""
        return self.verdict.certified_stable(admittances, margin)


def _grouped(admittances: list | RationalBatch) -> bool:
    """Whether a list holds a grouped design (one admittance per device group)."""
    return isinstance(admittances, list) and any(not isinstance(a, Admittance) for a in admittances)
