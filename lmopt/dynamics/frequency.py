"""Fast frequency responses for many candidate devices on one model (rank-r updates).

The Location Matrix equation of motion (paper eq. 1),

    D(s) X(s) = B(s) U(s),    D(s) = s^2 M0 + s C0 + K0 + s Y(s) U U^T,

changes between candidate devices only through the scalar admittance ``Y(s)``
(Ns/m): ``D(s)`` is a rank-r update of a fixed matrix. :class:`FrequencyPrecompute`
does every n-sized piece of work once per (model, location, inputs, outputs,
frequency grid), so that one candidate costs one batched r x r solve per grid and
one reduction, independent of the model size n.

Splitting off a reference
-------------------------
With an optional reference admittance ``Y_ref`` (e.g. the baseline design), its
polynomial part ``Y_ref_poly(s) = b_inf s + d + k0/s`` (the split of
:meth:`lmopt.devices.networks.Admittance.split`) is folded into a plain second-order
reference system

    D_ref(s) = s^2 (M0 + b_inf Lm) + s (C0 + d Lm) + (K0 + k0 Lm),    Lm = U U^T,

and a candidate is the rank-r update ``D(s) = D_ref(s) + delta(s) U U^T`` with
``delta(s) = s (Y(s) - Y_ref_poly(s))`` (N/m). The strictly proper remainder of
``Y_ref`` (series networks: internal states) stays in ``delta``, so ``D_ref`` is
always second order. Without ``Y_ref``, ``D_ref = D0`` and ``delta = s Y``.
A reference matters for base models that are singular at ``s = 0`` (rigid-body
modes: ``K0`` singular, a double pole at 0) or unstable (the railway vehicle
without its primary lateral suspension): the reference system of a damped
physical design is well conditioned, so its modal form is accurate and its
poles keep away from the frequency axis.

Precomputed blocks, per frequency s_f (rad/s)
---------------------------------------------
``G_EB = E D_ref^-1 B``, ``G_EU = E D_ref^-1 U``, ``G_UU = U^T D_ref^-1 U`` and
``G_UB = U^T D_ref^-1 B``, where the rows of ``E`` are the DOF-signal outputs
(displacement ``w^T X``, velocity ``s w^T X``, acceleration ``s^2 w^T X``; the
powers of s are folded in). Nothing assumes symmetry: exported ``C0`` and ``K0``
are not symmetric (creep forces), so left and right factors are kept apart.

Per candidate (Woodbury), with ``A_f = I_r + delta_f G_UU(s_f)``:

    Z = A_f^-1 G_UB              = U^T X   (device deflections, m per input unit)
    H_E = G_EB - delta_f G_EU Z             (DOF-signal outputs)
    device force = s Y(s) Z                 (N per input unit)

Method: reducing the first-order pencil once (shift-invert)
-----------------------------------------------------------
With the states ``z = [x, xdot]`` the reference is the pencil ``s E - A``,
``E = [[I, 0], [0, M_ref]]``, ``A = [[0, I], [-K_ref, -C_ref]]``, and
``D_ref(s)^-1 F = P (sE - A)^-1 [0; F]`` (``P`` picks the displacements, or the
velocities). Rather than ``M_ref^-1 A`` (whose norm is set by the stiffest mode:
flexible carbody modes of 1e7 Hz made the low-frequency blocks lose 5 digits), the
pencil is reduced through the shift-invert matrix with a real shift ``sigma < 0`` of
the size of the grid,

    S = (sigma E - A)^-1 E,    (sE - A)^-1 = (I + (s - sigma) S)^-1 (sigma E - A)^-1,

formed from one LU of the equilibrated ``D_ref(sigma)`` (``sigma`` chosen among a few
candidates for the best-conditioned one: away from the poles). ``S`` is bounded by the
poles nearest to the grid, so their parts are computed to full relative accuracy;
stiff modes map to ``mu ~ 0`` and a singular ``M_ref`` (massless DOFs) is allowed.
``S`` is balanced (diagonal similarity, ``scipy.linalg.matrix_balance``) first.
Velocity and acceleration outputs use the velocity states (``s^2 x = s v``).

``"modal"`` (tried first by ``"auto"``)
    One eigendecomposition ``S_b = V diag(mu) V^-1`` (N = 2n, about 25 N^3 flops
    once). Every block is a sum of N partial fractions
    ``G(s) = sum_k L_k R_k / (1 + (s - sigma) mu_k)`` (poles ``sigma - 1/mu_k``),
    evaluated on the whole grid by one matrix product: O(n_f N (n_e + r)(m + r)).
    Fastest, but only as accurate as ``V`` is well conditioned; a defective or
    nearly defective reference (an undamped rigid-body mode: a Jordan block at 0)
    breaks it. So the 1-norm condition number of ``V`` is estimated (LAPACK
    ``zgecon`` on its LU, unit columns) and the blocks are compared against a
    direct LU solve at a few check frequencies (lowest, highest, nearest to a pole,
    middle), relative to each entry's largest magnitude over the grid; if
    ``cond(V) > cond_max`` or the check error exceeds ``check_tol``, ``"auto"``
    falls back to the Schur form.
``"schur"``
    One complex Schur form ``S_b = Z R Z^H`` (unitary, backward stable, insensitive
    to defective eigenvalues), then per frequency one triangular solve
    ``(R + I/h) y = Z^H q / h`` (``h = s - sigma``): O(N^2 (m + r)) per frequency,
    only the diagonal of a reused buffer changing (no O(N^2) copy per frequency).
``"direct"``
    The reference and last fallback: one n x n LU of ``D_ref(s_f)`` per frequency
    (O(n^3) each), in frequency chunks; also what ``"auto"`` uses if no usable
    shift exists. It is the plain Woodbury about ``D_ref`` (no bordering, below).

Near-resonant poles (bordering)
-------------------------------
If the grid passes within a small relative distance of a lightly damped reference
pole (``|1 + (s - sigma) mu| < border_tol`` somewhere on the grid), the blocks are
huge there and the Woodbury difference ``G_EB - delta G_EU Z`` cancels: about
``eps |G| / |H|`` is lost (1e-10 at 1e-6 relative distance). Such poles (at most
``max_border``) are kept out of the blocks and carried as explicit unknowns
``y_J`` of the per-candidate solve (size ``r + J``), which then never forms the
large numbers:

    [[I + delta G_UU, -L~_U], [delta R_UJ, A_JJ]] [Z; y_J] = [G_UB; R_BJ],
    H_E = G_EB - delta G_EU Z + L~_E y_J,

with ``A_JJ = I + h R_JJ`` (diagonal in the modal form; the trailing block of a
reordered Schur form, LAPACK ``ztrsen``) and ``L~`` the left factors of those poles
(minus ``L_r A_r^-1 h R_rJ`` in the Schur form).

Why this method
---------------
The modal form makes the one-off grid evaluation a single matrix product (the Schur
path spends its time per frequency in triangular solves of size N), and its
accuracy is verified, not assumed, with the unitary Schur form as the safe fallback.
A Hessenberg reduction would need a per-frequency Hessenberg LU, which has no LAPACK
kernel (an O(N^2) Python-level loop per frequency), with no gain over the Schur path.

Units: ``s`` in rad/s, ``Y`` in Ns/m, ``delta`` in N/m; ``H`` in output unit per
input unit (e.g. m/s^2 per m of track alignment).

Code: :class:`FrequencyPrecompute` chooses the method and holds the result, a
:class:`~lmopt.dynamics.frequency_solve.FrequencyBlocks` (the blocks on the grid, the
bordered poles and the per-candidate solve); the blocks are built by the component
:class:`~lmopt.dynamics.frequency_blocks.ReferenceBlocks` (with :class:`ModalBasis`), and
batches of candidates are evaluated by the component
:class:`~lmopt.dynamics.frequency_batch.CandidateBatches` (with :class:`DiagonalForm`) and its
compiled loops, :mod:`lmopt.dynamics.frequency_kernels`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from lmopt.devices.admittance import Admittance, AdmittanceSplit
from lmopt.devices.batch import rational_values
from lmopt.dynamics.frequency_batch import CandidateBatches, DiagonalForm
from lmopt.dynamics.frequency_blocks import ModalBasis, ReferenceBlocks
from lmopt.dynamics.frequency_inputs import delay_mix, delayed_input
from lmopt.dynamics.frequency_solve import (
    DOF_KINDS,
    Blocks,
    Border,
    FrequencyBlocks,
    plan_outputs,
    reference_polynomial,
)
from lmopt.dynamics.statespace import Output

__all__ = [
    "METHODS",
    "DiagonalForm",
    "FrequencyPrecompute",
    "ModalBasis",
    "delay_mix",
    "delayed_input",
    "rational_values",
    "reference_polynomial",
]

METHODS: tuple[str, ...] = ("auto", "modal", "schur", "direct")
"""Precompute methods (see the module docstring)."""


class FrequencyPrecompute:
    """Precomputed rank-r update structure for fast per-candidate frequency responses.

    Parameters
    ----------
    M, C, K:
        Base mass (kg), damping (Ns/m) and stiffness (N/m) matrices, n x n, without the
        devices; need not be symmetric; ``K`` may be singular (rigid-body modes) and ``M``
        may be singular (massless DOFs).
    U:
        Location, n x r (``Lm = U U^T``); column i maps the DOFs to the deflection of device i.
    outputs:
        :class:`lmopt.dynamics.statespace.Output` objects: ``displacement``, ``velocity``,
        ``acceleration`` (weights over DOFs), ``device_deflection``, ``device_force``.
    s:
        (n_f,) complex frequencies, rad/s (e.g. ``2j pi f``); must avoid the poles of the
        reference system, and 0 if ``Y_ref`` has a spring part.
    B:
        (n, m) constant input matrix (generalised force per input unit), or
    B_of_s:
        (n_f, n, m) input matrix per frequency (e.g. delayed track inputs,
        :func:`delayed_input`). Give exactly one of ``B`` and ``B_of_s``.
    input_mix:
        Optional (n_f, k, m) with ``B`` of shape (n, k): the inputs are
        ``B(s_f) = B @ input_mix[f]`` (e.g. :func:`delay_mix`: one track alignment
        reaching k wheelsets with delays). Same result as ``B_of_s``, but the n-sized
        work is done for k columns only (not ``n_f m``).
    Y_ref:
        Optional reference admittance (see :func:`reference_polynomial`): its polynomial
        part is folded into the reference system ``D_ref``.
    method:
        ``"auto"`` (modal, verified, falling back to Schur), ``"modal"``, ``"schur"`` or
        ``"direct"``; see the module docstring.
    cond_max:
        Largest accepted 1-norm condition number of the (balanced, unit-column) modal
        matrix in ``"auto"``.
    check_tol:
        Largest accepted difference of the blocks against a direct LU solve at the check
        frequencies, relative to each entry's largest magnitude over the grid.
    n_check:
        Number of check frequencies (0 disables the check; ``"direct"`` is never checked).
    border_tol, max_border:
        Reference poles ``lambda`` with ``min_f |s_f - lambda| / |sigma - lambda| <
        border_tol`` (near-resonant on the grid: lightly damped modes the grid passes
        close to) are kept as explicit unknowns of the per-candidate solve, at most
        ``max_border`` of them (the nearest); see the module docstring.
    keep_modes:
        Keep the reference modes of a modal precompute as :attr:`modes`
        ``(lambda, Vx, R)``, ``D_ref(s)^-1 U = Vx diag(1 / (s - lambda)) R`` (rad/s, n x N,
        N x r), so that :class:`lmopt.dynamics.stability.StabilityPrecompute` can reuse this one
        eigendecomposition (``modes=``) instead of its own (n x N complex: 128 MB at n =
        2000). None for the Schur and direct methods.
    keep_basis:
        Keep the eigendecomposition itself as :attr:`basis` (a :class:`ModalBasis`, about
        ``N^2`` complex numbers: 256 MB at n = 2000) for further precomputes of the same model
        and reference (other outputs, inputs or grids).
    basis:
        A :class:`ModalBasis` of the same model and reference (e.g. another precompute's
        :attr:`basis`): its shift and eigendecomposition are used instead of computing them
        (the O(n^3) step); the blocks are then checked like the precompute's own and, in
        ``"auto"``, a failed check falls back to this precompute's own computation.

    Attributes
    ----------
    method:
        The method actually used.
    fallback_reason:
        Why ``"auto"`` left the modal form (empty if it did not).
    shared_basis:
        Whether the blocks came from a given :class:`ModalBasis`.
    cond_modal:
        Estimated condition number of the modal matrix (nan if not computed).
    check_error:
        Largest relative block error at the check frequencies (nan if not checked).
    sigma:
        The real shift of the shift-invert reduction, rad/s (nan for ``"direct"``).
    poles_ref:
        Finite poles of the reference system, rad/s (None for ``"direct"``).
    n_border:
        Number of bordered near-resonant poles.
    precompute_s:
        Wall time of the precompute, s.
    G_EB, G_EU, G_UU, G_UB:
        The blocks without the bordered poles (all of them if ``n_border == 0``):
        (n_f, n_e, m), (n_f, n_e, r), (n_f, r, r), (n_f, r, m), complex, with ``n_e`` the
        number of DOF-signal outputs in output order. :meth:`full_blocks` adds the
        bordered poles back.
    blocks:
        The same with the grid and the outputs' plan, and the per-candidate solve
        (:class:`~lmopt.dynamics.frequency_solve.FrequencyBlocks`).
    batches:
        The component that evaluates batches of candidates on them
        (:class:`~lmopt.dynamics.frequency_batch.CandidateBatches`).
    """

    def __init__(
        self,
        M: np.ndarray,
        C: np.ndarray,
        K: np.ndarray,
        U: np.ndarray,
        outputs: Sequence[Output],
        s: np.ndarray,
        *,
        B: np.ndarray | None = None,
        B_of_s: np.ndarray | None = None,
        input_mix: np.ndarray | None = None,
        Y_ref: Admittance | AdmittanceSplit | Sequence[float] | None = None,
        method: str = "auto",
        cond_max: float = 1e5,
        check_tol: float = 1e-10,
        n_check: int = 3,
        border_tol: float = 1e-2,
        max_border: int = 12,
        keep_modes: bool = False,
        keep_basis: bool = False,
        basis: ModalBasis | None = None,
    ) -> None:
        t0 = time.perf_counter()
        if method not in METHODS:
            raise ValueError(f"method {method!r} is not one of {METHODS}")
        M = np.asarray(M, dtype=float)
        C = np.asarray(C, dtype=float)
        K = np.asarray(K, dtype=float)
        U = np.asarray(U, dtype=float)
        n = M.shape[0]
        if M.shape != (n, n) or C.shape != (n, n) or K.shape != (n, n):
            raise ValueError(f"M, C, K must be n x n alike, got {M.shape}, {C.shape}, {K.shape}")
        if U.ndim != 2 or U.shape[0] != n:
            raise ValueError(f"U must be n x r with n = {n}, got {U.shape}")
        self.s = np.atleast_1d(np.asarray(s, dtype=complex)).reshape(-1)
        n_f = self.s.size
        if (B is None) == (B_of_s is None):
            raise ValueError("give exactly one of B (n, m) and B_of_s (n_f, n, m)")
        B_const: np.ndarray | None = None
        if B is not None:
            B = np.asarray(B)
            if B.ndim != 2 or B.shape[0] != n:
                raise ValueError(f"B must be (n, m) with n = {n}, got {B.shape}")
            B_const = B.astype(complex if B.dtype.kind == "c" else float)
            m = B.shape[1]
        else:
            B_of_s = np.asarray(B_of_s, dtype=complex)
            if B_of_s.ndim != 3 or B_of_s.shape[:2] != (n_f, n):
                raise ValueError(
                    f"B_of_s must be (n_f, n, m) = ({n_f}, {n}, m), got {B_of_s.shape}"
                )
            m = B_of_s.shape[2]
        mix = None
        if input_mix is not None:
            if B is None:
                raise ValueError("input_mix goes with B (n, k), not with B_of_s")
            mix = np.asarray(input_mix, dtype=complex)
            if mix.ndim != 3 or mix.shape[:2] != (n_f, m):
                raise ValueError(
                    f"input_mix must be (n_f, k, m) = ({n_f}, {m}, m), got {mix.shape}"
                )
        self.n, self.r, self.m, self.n_f = n, U.shape[1], m, n_f
        self.U = U
        self.outputs = tuple(outputs)
        plan, self.E, powers = plan_outputs(self.outputs, n, self.r)
        self.n_e = self.E.shape[0]

        self.b_inf, self.d, self.k0 = reference_polynomial(Y_ref)
        if self.k0 != 0.0 and np.any(self.s == 0):
            raise ValueError("the reference has a spring part (k0/s): s = 0 is not allowed")
        with np.errstate(divide="ignore", invalid="ignore"):
            k0_term = self.k0 / self.s if self.k0 != 0.0 else 0.0
        self.Y_ref_poly = self.b_inf * self.s + self.d + k0_term
        rb = ReferenceBlocks(
            M, C, K, U, self.E, powers, self.s, (self.b_inf, self.d, self.k0),
            B_const=B_const, B_of_s=None if B_const is not None else B_of_s,
            cond_max=cond_max, border_tol=border_tol, max_border=max_border,
            keep_modes=keep_modes, keep_basis=keep_basis,
        )  # fmt: skip
        self.M_ref, self.C_ref, self.K_ref = rb.M_ref, rb.C_ref, rb.K_ref
        self.shared_basis = False
        self.method = method
        blocks, reasons = self._choose(rb, method, basis, n_check, check_tol)
        self.fallback_reason = "; ".join(reasons)
        G_EB, G_EU, G_UU, G_UB = blocks
        border = rb.border
        if mix is not None:  # B(s) = B mix(s): the B columns of every block times mix
            G_EB = G_EB @ mix
            G_UB = G_UB @ mix
            if border is not None:
                bd = border
                border = Border(bd.LE, bd.LU, bd.A, bd.RU, bd.RB @ mix)
            self.m = mix.shape[2]
        self.G_EB, self.G_EU, self.G_UU, self.G_UB = G_EB, G_EU, G_UU, G_UB
        self.n_border = 0 if border is None else border.A.shape[1]
        self.cond_modal, self.check_error = rb.cond_modal, rb.check_error
        self.sigma, self.poles_ref = rb.sigma, rb.poles_ref
        self.modes: tuple[np.ndarray, np.ndarray, np.ndarray] | None = rb.modes
        self.basis: ModalBasis | None = rb.basis
        self.blocks = FrequencyBlocks(
            self.s, self.Y_ref_poly, tuple(plan), self.n_e, self.r, self.m,
            G_EB, G_EU, G_UU, G_UB, border, float(border_tol),
        )  # fmt: skip
        self.batches = CandidateBatches(self.blocks)
        self.precompute_s = time.perf_counter() - t0

    def _choose(
        self,
        rb: ReferenceBlocks,
        method: str,
        basis: ModalBasis | None,
        n_check: int,
        check_tol: float,
    ) -> tuple[Blocks, list[str]]:
        """The blocks by ``method`` (see the module docstring), with the reasons of every
        fallback; sets :attr:`method` and :attr:`shared_basis`."""
        reasons: list[str] = []
        blocks = None
        use_basis = (
            basis is not None
            and method in ("auto", "modal")
            and basis.fits(self.n, (self.b_inf, self.d, self.k0), self.s)
        )
        if method != "direct" and use_basis:
            # the shared eigendecomposition (ModalBasis); a failed check makes this term
            # compute its own shift-invert matrix and fall back exactly as without it
            rb.lu_sigma, rb.sigma = basis.lu_sigma, basis.sigma  # type: ignore[union-attr]
            blocks, why = rb.modal(None, basis.T, basis)  # type: ignore[union-attr]
            if blocks is None:
                reasons.append(f"shared basis: {why}")
            elif n_check > 0:
                err = rb.check(blocks, n_check)
                if not err <= check_tol:
                    reasons.append(f"shared basis: check error {err:.2e} > {check_tol:.1e}")
                    blocks = None
            if blocks is not None:
                self.method = "modal"
                self.shared_basis = True
            else:
                rb.border = None
                rb.modes = None
                rb.basis = None
        if method != "direct" and blocks is None:
            S, T = rb.shift_invert()
            if S is None:
                if method != "auto":
                    raise np.linalg.LinAlgError("no real shift sigma with D_ref(sigma) regular")
                reasons.append("no real shift sigma with D_ref(sigma) regular")
            else:
                if method in ("auto", "modal"):
                    blocks, why = rb.modal(S, T)
                    if blocks is None:
                        if method == "modal":
                            raise np.linalg.LinAlgError(why)
                        reasons.append(why)
                    elif n_check > 0:
                        err = rb.check(blocks, n_check)
                        if method == "auto" and not err <= check_tol:
                            reasons.append(
                                f"modal check error {err:.2e} > check_tol {check_tol:.1e}"
                            )
                            blocks = None
                    if blocks is not None:
                        self.method = "modal"
                if blocks is None and method in ("auto", "schur"):
                    # unitary reduction: backward stable, so its check error measures the
                    # conditioning of the problem itself; recorded, never a reason to fall back
                    rb.border = None  # drop a rejected modal attempt's bordered part
                    rb.modes = None
                    rb.basis = None
                    blocks = rb.schur(S, T)
                    self.method = "schur"
                    if n_check > 0:
                        rb.check(blocks, n_check)
        if blocks is None:
            rb.border = None
            blocks = rb.direct(np.arange(self.n_f))
            self.method = "direct"
        return blocks, reasons

    # ------------------------------------------------------------------ per candidate
    def delta(self, Y: np.ndarray) -> np.ndarray:
        """``delta(s) = s (Y(s) - Y_ref_poly(s))`` (N/m) on the grid, for admittance values Y."""
        Y = np.broadcast_to(np.asarray(Y, dtype=complex), self.s.shape)
        return self.s * (Y - self.Y_ref_poly)

    def full_blocks(self, idx: np.ndarray | None = None) -> Blocks:
        """``(G_EB, G_EU, G_UU, G_UB)`` of ``D_ref`` including the bordered poles.

        Parameters
        ----------
        idx:
            Frequency indices (all if None).
        """
        return self.blocks.full(idx)

    def transfer(self, Y: np.ndarray) -> np.ndarray:
        """Transfer matrix of the outputs for a candidate admittance.

        Parameters
        ----------
        Y:
            (n_f,) complex admittance of one device (Ns/m) at the grid frequencies ``s``
            (evaluated by the caller, e.g. ``network.admittance(s, values)``).

        Returns
        -------
        numpy.ndarray
            H, (n_f, n_outputs, m) complex, in the order of ``outputs``.
        """
        if np.ndim(Y) == 2:
            return self.transfer_columns(Y)
        Yb = np.broadcast_to(np.asarray(Y, dtype=complex), self.s.shape)
        Zd, HE = self.blocks.solve(self.s * (Yb - self.Y_ref_poly))
        return self._outputs(Zd, HE, self.s * Yb)

    def transfer_columns(self, Y: np.ndarray) -> np.ndarray:
        """:meth:`transfer` with one admittance per device column, ``Y`` (n_f, r) in Ns/m
        (several device groups, each ``Y_g`` repeated over its columns): the block-diagonal
        Woodbury update, one r x r solve per frequency
        (:meth:`~lmopt.dynamics.frequency_solve.FrequencyBlocks.solve_columns`)."""
        Yc = np.asarray(Y, dtype=complex)
        if Yc.shape != (self.n_f, self.r):
            raise ValueError(f"Y must be (n_f, r) = {(self.n_f, self.r)}, got {Yc.shape}")
        Zd, HE = self.blocks.solve_columns(self.s[:, None] * (Yc - self.Y_ref_poly[:, None]))
        return self._outputs(Zd, HE, self.s[:, None] * Yc)

    def _outputs(self, Zd: np.ndarray, HE: np.ndarray, sY: np.ndarray) -> np.ndarray:
        """The declared outputs (n_f, n_out, m) from the solve's device deflections ``Zd``
        and DOF responses ``HE``; a device force is ``s Y`` times its deflection, ``sY``
        (n_f,) for one admittance on every device or (n_f, r) one per column."""
        plan = self.blocks.plan
        H = np.empty((self.n_f, len(plan), self.m), dtype=complex)
        for j, p in enumerate(plan):
            if p.kind in DOF_KINDS:
                H[:, j] = HE[:, p.row]
            elif p.kind == "device_deflection":
                H[:, j] = Zd[:, p.row]
            else:
                force = sY if sY.ndim == 1 else sY[:, p.row]
                H[:, j] = force[:, None] * Zd[:, p.row]
        return H

    def mean_square(
        self,
        Y: np.ndarray,
        spectra: np.ndarray,
        weights: np.ndarray,
        output_weights: np.ndarray | None = None,
    ) -> float:
        """``sum_f weights_f sum_o sum_i ow_fo |H_foi|^2 S_fi`` for a candidate admittance.

        Parameters
        ----------
        Y:
            (n_f,) admittance values (Ns/m) on the grid.
        spectra:
            (n_f, m) one-sided input PSDs (input unit^2 per unit of the integration
            variable, e.g. m^2/(rad/s)), or (m,) constant; uncorrelated inputs.
        weights:
            (n_f,) integration weights in the integration variable (e.g. trapezoid
            weights in rad/s).
        output_weights:
            Optional (n_f, n_out) or (n_out,) non-negative weights on ``|H|^2`` per output
            (e.g. ``|Wd(j w)|^2``, or 0 to leave an output out); 1 if omitted.

        Returns
        -------
        float
            The mean square in output unit^2 (its root is the RMS of :meth:`rms`).
        """
        H = self.transfer(Y)
        P = H.real**2 + H.imag**2  # (n_f, n_out, m)
        S = np.broadcast_to(np.asarray(spectra, dtype=float), (self.n_f, self.m))
        per_out = np.einsum("foi,fi->fo", P, S)
        if output_weights is not None:
            ow = np.broadcast_to(np.asarray(output_weights, dtype=float), per_out.shape)
            per_out = per_out * ow
        return float(np.sum(per_out, axis=1) @ np.asarray(weights, dtype=float))

    def rms(
        self,
        Y: np.ndarray,
        spectra: np.ndarray,
        weights: np.ndarray,
        output_weights: np.ndarray | None = None,
    ) -> float:
        """Root of :meth:`mean_square` (output unit), clipped at 0 against rounding."""
        return math.sqrt(max(self.mean_square(Y, spectra, weights, output_weights), 0.0))

    # ------------------------------------------------------------ batches of candidates
    def diagonal_form(self) -> DiagonalForm:
        """The per-frequency eigendecomposition of ``G_UU`` for batches
        (:meth:`~lmopt.dynamics.frequency_batch.CandidateBatches.diagonal_form`)."""
        return self.batches.diagonal_form()

    def transfer_batch(self, Y: np.ndarray) -> np.ndarray:
        """:meth:`transfer` of a batch ``Y`` (Q, n_f): H (Q, n_f, n_outputs, m)
        (:meth:`~lmopt.dynamics.frequency_batch.CandidateBatches.transfer_batch`)."""
        return self.batches.transfer_batch(Y)

    def transfer_fq(self, Y: np.ndarray) -> np.ndarray:
        """:meth:`transfer_batch` frequency-major: H (n_f, n_outputs, m, Q)."""
        return self.batches.transfer_fq(Y)

    def mean_square_batch(
        self,
        Y: np.ndarray,
        spectra: np.ndarray,
        weights: np.ndarray,
        output_weights: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`mean_square` of a batch ``Y`` (Q, n_f): (Q,) in output unit^2
        (:meth:`~lmopt.dynamics.frequency_batch.CandidateBatches.mean_square_batch`)."""
        return self.batches.mean_square_batch(Y, spectra, weights, output_weights)

    def mean_square_rational_batch(
        self,
        num: np.ndarray,
        den: np.ndarray,
        spectra: np.ndarray,
        weights: np.ndarray,
        output_weights: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`mean_square_batch` of candidates ``Y = num / den`` given by coefficients
        (Q, L), highest power first
        (:meth:`~lmopt.dynamics.frequency_batch.CandidateBatches.mean_square_rational_batch`)."""
        return self.batches.mean_square_rational_batch(num, den, spectra, weights, output_weights)
