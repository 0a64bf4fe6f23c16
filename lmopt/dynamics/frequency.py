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
path spends ~10-20 ms per frequency at n = 2000 in triangular solves), and its
accuracy is verified, not assumed, with the unitary Schur form as the safe fallback.
A Hessenberg reduction would need a per-frequency Hessenberg LU, which has no LAPACK
kernel (an O(N^2) Python-level loop per frequency), with no gain over the Schur path.

Units: ``s`` in rad/s, ``Y`` in Ns/m, ``delta`` in N/m; ``H`` in output unit per
input unit (e.g. m/s^2 per m of track alignment).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from lmopt.devices.admittance import Admittance, AdmittanceSplit
from lmopt.devices.batch import rational_values
from lmopt.dynamics.statespace import OUTPUT_KINDS, Output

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

_DOF_KINDS = {"displacement": 0, "velocity": 1, "acceleration": 2}


_KERNEL: list = []  # [compiled function or None], filled on first use


def _numba_kernel():
    """The compiled mean-square loop of :meth:`FrequencyPrecompute.mean_square_batch`, or
    None (numba not installed, or ``LMOPT_NUMBA=0``: the numpy path)."""
    if os.environ.get("LMOPT_NUMBA", "1") == "0":
        return None
    if not _KERNEL:
        try:
            import numba
        except ImportError:
            _KERNEL.append(None)
            return None

        @numba.njit(cache=True)
        def mean_square_kernel(dl, lam, Ke, geb, coef):  # pragma: no cover - compiled
            n_f, nq = dl.shape
            r = lam.shape[1]
            R = Ke.shape[1]
            out = np.zeros(nq)
            w = np.empty(r, np.complex128)
            for f in range(n_f):
                for q in range(nq):
                    d = dl[f, q]
                    for i in range(r):
                        w[i] = 1.0 / (1.0 + d * lam[f, i])
                    acc = 0.0
                    for j in range(R):
                        x = 0j
                        for i in range(r):
                            x += Ke[f, j, i] * w[i]
                        h = geb[f, j] - d * x
                        acc += coef[f, j] * (h.real * h.real + h.imag * h.imag)
                    out[q] += acc
            return out

        @numba.njit(cache=True, error_model="numpy")
        def rational_kernel(s, numT, denT, yref, lam, Ke, geb, coef):  # pragma: no cover
            # as mean_square_kernel, with delta = s (N(s) / D(s) - Y_ref,poly(s)) formed here by
            # Horner's rule from the candidates' coefficients (numT (Ln, Q), denT (Ld, Q)); real
            # arithmetic on work rows over the candidates, so that the inner loops vectorise
            n_f = s.shape[0]
            ln, nq = numT.shape
            ld = denT.shape[0]
            r = lam.shape[1]
            R = Ke.shape[1]
            out = np.zeros(nq)
            ar, ai = np.empty(nq), np.empty(nq)
            br, bi = np.empty(nq), np.empty(nq)
            dr, di = np.empty(nq), np.empty(nq)
            wr, wi = np.empty((r, nq)), np.empty((r, nq))
            for f in range(n_f):
                sr, si = s[f].real, s[f].imag
                for q in range(nq):
                    ar[q] = numT[0, q]
                    ai[q] = 0.0
                    br[q] = denT[0, q]
                    bi[q] = 0.0
                for j in range(1, ln):
                    for q in range(nq):
                        x = ar[q] * sr - ai[q] * si + numT[j, q]
                        ai[q] = ar[q] * si + ai[q] * sr
                        ar[q] = x
                for j in range(1, ld):
                    for q in range(nq):
                        x = br[q] * sr - bi[q] * si + denT[j, q]
                        bi[q] = br[q] * si + bi[q] * sr
                        br[q] = x
                yr, yi = yref[f].real, yref[f].imag
                for q in range(nq):
                    inv = 1.0 / (br[q] * br[q] + bi[q] * bi[q])
                    er = (ar[q] * br[q] + ai[q] * bi[q]) * inv - yr
                    ei = (ai[q] * br[q] - ar[q] * bi[q]) * inv - yi
                    dr[q] = sr * er - si * ei
                    di[q] = sr * ei + si * er
                for i in range(r):
                    lr, li = lam[f, i].real, lam[f, i].imag
                    for q in range(nq):
                        zr = 1.0 + dr[q] * lr - di[q] * li
                        zi = dr[q] * li + di[q] * lr
                        inv = 1.0 / (zr * zr + zi * zi)
                        wr[i, q] = zr * inv
                        wi[i, q] = -zi * inv
                for j in range(R):
                    gr, gi = geb[f, j].real, geb[f, j].imag
                    c = coef[f, j]
                    for q in range(nq):
                        xr = 0.0
                        xi = 0.0
                        for i in range(r):
                            kr, ki = Ke[f, j, i].real, Ke[f, j, i].imag
                            xr += kr * wr[i, q] - ki * wi[i, q]
                            xi += kr * wi[i, q] + ki * wr[i, q]
                        hr = gr - (dr[q] * xr - di[q] * xi)
                        hi = gi - (dr[q] * xi + di[q] * xr)
                        out[q] += c * (hr * hr + hi * hi)
            return out

        _KERNEL.append(mean_square_kernel)
        _KERNEL.append(rational_kernel)
    return _KERNEL[0]


def _rational_kernel():
    """The compiled loop of :meth:`FrequencyPrecompute.mean_square_rational_batch`, or None."""
    return _KERNEL[1] if _numba_kernel() is not None else None


def delayed_input(B: np.ndarray, delays: np.ndarray, s: np.ndarray) -> np.ndarray:
    """One input seen by several DOFs with time delays: ``b(s) = sum_i B[:, i] exp(-s tau_i)``.

    Parameters
    ----------
    B:
        (n, k) generalised force per unit input at each entry point (e.g. N/m per m of
        track alignment under wheelset i).
    delays:
        (k,) delays ``tau_i`` in s (e.g. ``x_i / V`` behind the leading wheelset).
    s:
        (n_f,) complex frequencies, rad/s.

    Returns
    -------
    numpy.ndarray
        ``B_of_s``, (n_f, n, 1) complex: the per-frequency input vector of one input.
    """
    B = np.asarray(B, dtype=float)
    tau = np.asarray(delays, dtype=float).reshape(-1)
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    if B.ndim != 2 or B.shape[1] != tau.size:
        raise ValueError(f"B is {B.shape} but there are {tau.size} delays")
    return (np.exp(-np.outer(s, tau)) @ B.T)[:, :, None]


def delay_mix(delays: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``input_mix`` for one input reaching k entry points with delays: ``exp(-s tau_i)``.

    With ``B`` (n, k) the columns of the entry points, ``B @ delay_mix(tau, s)[f]`` is
    :func:`delayed_input` at ``s_f``.

    Parameters
    ----------
    delays:
        (k,) delays ``tau_i`` in s.
    s:
        (n_f,) complex frequencies, rad/s.

    Returns
    -------
    numpy.ndarray
        (n_f, k, 1) complex.
    """
    tau = np.asarray(delays, dtype=float).reshape(-1)
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    return np.exp(-np.outer(s, tau))[:, :, None]


def reference_polynomial(
    Y_ref: Admittance | AdmittanceSplit | Sequence[float] | None,
) -> tuple[float, float, float]:
    """``(b_inf, d, k0)`` of a reference admittance: ``Y_ref_poly(s) = b_inf s + d + k0 / s``.

    Parameters
    ----------
    Y_ref:
        ``None`` (no reference: zeros), an :class:`~lmopt.devices.networks.Admittance` (split with
        :meth:`~lmopt.devices.networks.Admittance.split`; its strictly proper remainder is dropped
        here and so stays in the candidates' ``delta``), an
        :class:`~lmopt.devices.networks.AdmittanceSplit`, or three numbers ``(b_inf, d, k0)`` in
        kg, Ns/m and N/m.

    Returns
    -------
    tuple of float
        ``b_inf`` (kg), ``d`` (Ns/m), ``k0`` (N/m).
    """
    if Y_ref is None:
        return 0.0, 0.0, 0.0
    if isinstance(Y_ref, Admittance):
        Y_ref = Y_ref.split()
    if isinstance(Y_ref, AdmittanceSplit):
        return float(Y_ref.b_inf), float(Y_ref.d), float(Y_ref.k0)
    if isinstance(Y_ref, np.ndarray) and Y_ref.dtype.kind == "c":
        raise TypeError(
            "Y_ref must be an Admittance (or (b_inf, d, k0)), not sampled values: the reference "
            "system needs the exact split b_inf s + d + k0/s to stay second order"
        )
    vals = tuple(float(v) for v in Y_ref)
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"Y_ref as numbers must be finite (b_inf, d, k0), got {Y_ref!r}")
    return vals  # type: ignore[return-value]


_Blocks = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""(G_EB, G_EU, G_UU, G_UB)."""


@dataclass(frozen=True)
class _Border:
    """Bordered near-resonant poles, per frequency: ``L~_E`` (n_f, n_e, J), ``L~_U`` (n_f, r, J),
    ``A_JJ`` (n_f, J, J), ``R_UJ`` (n_f, J, r), ``R_BJ`` (n_f, J, m)."""

    LE: np.ndarray
    LU: np.ndarray
    A: np.ndarray
    RU: np.ndarray
    RB: np.ndarray


@dataclass(frozen=True)
class _OutputPlan:
    """Where each output comes from: a DOF-signal row of E or a device column of U."""

    kind: str
    row: int  # row of E (DOF signals) or column of U (devices)


@dataclass(frozen=True)
class ModalBasis:
    """The eigendecomposition of a reference system's balanced shift-invert matrix.

    Independent of the outputs, inputs and frequency grid of a precompute, so that several
    :class:`FrequencyPrecompute` of one model (one operating point: cost, constraint and
    report terms) and :class:`lmopt.dynamics.stability.StabilityPrecompute` (:meth:`modes`)
    share one ``O(n^3)`` step. ``sigma`` the real shift (rad/s), ``lu_sigma`` the equilibrated LU of
    ``D_ref(sigma)``, ``T`` (N,) the balancing scale, ``mu`` (N,) and ``V`` (N, N) the
    eigenvalues and eigenvectors of the balanced ``S``, ``lu_v`` the real LU of its real
    storage, ``pair`` the first index of each conjugate pair, ``cond_modal`` the condition
    estimate; ``n`` and ``reference`` ``(b_inf, d, k0)`` identify the model it belongs to.
    """

    n: int
    reference: tuple[float, float, float]
    sigma: float
    lu_sigma: tuple
    T: np.ndarray
    mu: np.ndarray
    V: np.ndarray
    lu_v: tuple
    pair: np.ndarray
    cond_modal: float

    @classmethod
    def compute(
        cls,
        M: np.ndarray,
        C: np.ndarray,
        K: np.ndarray,
        U: np.ndarray,
        s: np.ndarray,
        Y_ref: Admittance | AdmittanceSplit | Sequence[float] | None = None,
    ) -> ModalBasis | None:
        """The basis of one model and reference, its shift chosen for the grid ``s`` (rad/s;
        e.g. every grid of an operating point together); None when the modal form is not
        usable (then each precompute decides on its own)."""
        n = np.asarray(M).shape[0]
        try:
            fp = FrequencyPrecompute(
                M, C, K, U, [], s, B=np.zeros((n, 1)), Y_ref=Y_ref, method="modal",
                n_check=0, max_border=0, keep_basis=True,
            )  # fmt: skip
        except (ValueError, np.linalg.LinAlgError):
            return None
        return fp.basis

    def fits(self, n: int, reference: tuple[float, float, float], s: np.ndarray) -> bool:
        """Same model size and reference, and no grid point at the shift."""
        return (
            n == self.n
            and tuple(reference) == tuple(self.reference)
            and not np.any(s == self.sigma)
        )

    def modes(self, U: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``(lambda, Vx, R)`` with ``D_ref(s)^-1 U = Vx diag(1 / (s - lambda)) R`` (the
        ``modes=`` of :class:`lmopt.dynamics.stability.StabilityPrecompute`); None with an infinite
        eigenvalue (``mu = 0``)."""
        mu, V, n = self.mu, self.V, self.n
        if not np.all(mu != 0):
            return None
        lu, row, col = self.lu_sigma
        x = col[:, None] * sla.lu_solve(lu, row[:, None] * np.asarray(U, float), check_finite=False)
        z = np.vstack([x, self.sigma * x]) / self.T[:, None]
        Yr = sla.lu_solve(self.lu_v, z, check_finite=False).astype(complex)
        a, b = Yr[self.pair].copy(), Yr[self.pair + 1].copy()
        Yr[self.pair] = 0.5 * (a - 1j * b)
        Yr[self.pair + 1] = 0.5 * (a + 1j * b)
        return self.sigma - 1.0 / mu, self.T[:n, None] * V[:n], Yr / mu[:, None]


@dataclass(frozen=True)
class DiagonalForm:
    """``G_UU(s_f) = Q diag(lam) Q^-1`` per frequency, for batches of candidates.

    See :meth:`FrequencyPrecompute.diagonal_form`. Arrays at the ``k`` frequencies ``ok``
    (indices into the grid): ``lam`` (k, r), ``Q`` (k, r, r) with unit columns, ``beta =
    G_EU Q`` (k, n_e, r), ``gamma = Q^-1 G_UB`` (k, r, m), ``G_EB`` (k, n_e, m), the
    kernels ``kernel_e[f, (o, j), i] = beta_oi gamma_ij`` (k, n_e m, r) and ``kernel_z`` (the
    same with ``Q`` for ``beta``, (k, r m, r)); ``solve``
    the frequencies kept on the direct ``r x r`` solve, ``cond`` (n_f,) the 2-norm condition
    number of ``Q`` at every frequency (inf where ``G_UU`` is not finite), ``cond_max`` the
    largest accepted.
    """

    lam: np.ndarray
    Q: np.ndarray
    beta: np.ndarray
    gamma: np.ndarray
    G_EB: np.ndarray
    kernel_e: np.ndarray
    kernel_z: np.ndarray
    ok: np.ndarray
    solve: np.ndarray
    cond: np.ndarray
    cond_max: float

    @classmethod
    def build(cls, fp: FrequencyPrecompute, cond_max: float = 1e5) -> DiagonalForm:
        """The diagonal form of a precompute's (full) blocks; see the class docstring."""
        G_EB, G_EU, G_UU, G_UB = fp.full_blocks()
        n_f, r = G_UU.shape[0], G_UU.shape[1]
        fin = np.all(np.isfinite(G_UU), axis=(1, 2))
        lam = np.zeros((n_f, r), dtype=complex)
        Q = np.zeros((n_f, r, r), dtype=complex)
        cond = np.full(n_f, np.inf)
        if np.any(fin):
            lam[fin], Q[fin] = np.linalg.eig(G_UU[fin])
            sv = np.linalg.svd(Q[fin], compute_uv=False)
            with np.errstate(divide="ignore", invalid="ignore"):
                cond[fin] = sv[:, 0] / sv[:, -1]
        bad = ~(cond <= cond_max)
        bd = fp._border
        if bd is not None:  # near a bordered pole the full blocks are large: keep the solve
            dA = np.abs(np.diagonal(bd.A, axis1=1, axis2=2))
            bad |= np.min(dA, axis=1) < fp._border_tol
        ok, solve = np.flatnonzero(~bad), np.flatnonzero(bad)
        Qo = Q[ok]
        beta = G_EU[ok] @ Qo
        gamma = np.linalg.solve(Qo, G_UB[ok]) if ok.size else G_UB[ok]
        k, ne, m = ok.size, G_EB.shape[1], G_EB.shape[2]
        # per frequency, output row (o, j) = sum_i beta_oi gamma_ij w_i: kernels (k, rows, r)
        gT = gamma.transpose(0, 2, 1)[:, None]  # (k, 1, m, r)
        return cls(
            lam=np.ascontiguousarray(lam[ok]),
            Q=np.ascontiguousarray(Qo),
            beta=beta,
            gamma=gamma,
            G_EB=np.ascontiguousarray(G_EB[ok]),
            kernel_e=np.ascontiguousarray((beta[:, :, None, :] * gT).reshape(k, ne * m, r)),
            kernel_z=np.ascontiguousarray((Qo[:, :, None, :] * gT).reshape(k, r * m, r)),
            ok=ok,
            solve=solve,
            cond=cond,
            cond_max=float(cond_max),
        )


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
        self._keep_modes = bool(keep_modes)
        self._keep_basis = bool(keep_basis)
        self.basis: ModalBasis | None = None
        self.shared_basis = False
        self.modes: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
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
        if B is not None:
            B = np.asarray(B)
            if B.ndim != 2 or B.shape[0] != n:
                raise ValueError(f"B must be (n, m) with n = {n}, got {B.shape}")
            self._B_const: np.ndarray | None = B.astype(complex if B.dtype.kind == "c" else float)
            self._B_of_s: np.ndarray | None = None
            m = B.shape[1]
        else:
            B_of_s = np.asarray(B_of_s, dtype=complex)
            if B_of_s.ndim != 3 or B_of_s.shape[:2] != (n_f, n):
                raise ValueError(
                    f"B_of_s must be (n_f, n, m) = ({n_f}, {n}, m), got {B_of_s.shape}"
                )
            self._B_const = None
            self._B_of_s = B_of_s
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
        self._plan, self.E, self._powers = self._plan_outputs(self.outputs, n, self.r)
        self.n_e = self.E.shape[0]

        self.b_inf, self.d, self.k0 = reference_polynomial(Y_ref)
        if self.k0 != 0.0 and np.any(self.s == 0):
            raise ValueError("the reference has a spring part (k0/s): s = 0 is not allowed")
        with np.errstate(divide="ignore", invalid="ignore"):
            k0_term = self.k0 / self.s if self.k0 != 0.0 else 0.0
        self.Y_ref_poly = self.b_inf * self.s + self.d + k0_term
        Lm = U @ U.T
        self.M_ref = M + self.b_inf * Lm
        self.C_ref = C + self.d * Lm
        self.K_ref = K + self.k0 * Lm

        self._cond_max = float(cond_max)
        self._border_tol = float(border_tol)
        self._max_border = int(max_border)
        self.cond_modal = float("nan")
        self.check_error = float("nan")
        self.poles_ref: np.ndarray | None = None
        self._mu_blocks = np.zeros(0, dtype=complex)
        self.sigma = float("nan")
        self.method = method
        self._border: _Border | None = None
        reasons: list[str] = []
        blocks = None
        use_basis = (
            basis is not None
            and method in ("auto", "modal")
            and basis.fits(n, (self.b_inf, self.d, self.k0), self.s)
        )
        if method != "direct" and use_basis:
            # the shared eigendecomposition (ModalBasis); a failed check makes this term
            # compute its own shift-invert matrix and fall back exactly as without it
            self._lu_sigma, self.sigma = basis.lu_sigma, basis.sigma
            blocks, why = self._modal(None, basis.T, basis)
            if blocks is None:
                reasons.append(f"shared basis: {why}")
            elif n_check > 0:
                err = self._check(blocks, n_check)
                if not err <= check_tol:
                    reasons.append(f"shared basis: check error {err:.2e} > {check_tol:.1e}")
                    blocks = None
            if blocks is not None:
                self.method = "modal"
                self.shared_basis = True
            else:
                self._border = None
                self.modes = None
                self.basis = None
        if method != "direct" and blocks is None:
            S, T = self._shift_invert()
            if S is None:
                if method != "auto":
                    raise np.linalg.LinAlgError("no real shift sigma with D_ref(sigma) regular")
                reasons.append("no real shift sigma with D_ref(sigma) regular")
            else:
                if method in ("auto", "modal"):
                    blocks, why = self._modal(S, T)
                    if blocks is None:
                        if method == "modal":
                            raise np.linalg.LinAlgError(why)
                        reasons.append(why)
                    elif n_check > 0:
                        err = self._check(blocks, n_check)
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
                    self._border = None  # drop a rejected modal attempt's bordered part
                    self.modes = None
                    self.basis = None
                    blocks = self._schur(S, T)
                    self.method = "schur"
                    if n_check > 0:
                        self._check(blocks, n_check)
        if blocks is None:
            self._border = None
            blocks = self._direct(np.arange(n_f))
            self.method = "direct"
        self.fallback_reason = "; ".join(reasons)
        self.G_EB, self.G_EU, self.G_UU, self.G_UB = blocks
        if mix is not None:  # B(s) = B mix(s): the B columns of every block times mix
            self.G_EB = self.G_EB @ mix
            self.G_UB = self.G_UB @ mix
            if self._border is not None:
                bd = self._border
                self._border = _Border(bd.LE, bd.LU, bd.A, bd.RU, bd.RB @ mix)
            self.m = mix.shape[2]
        self.n_border = 0 if self._border is None else self._border.A.shape[1]
        self._lu_sigma = None  # n x n, only needed while precomputing
        self._eye_r = np.eye(self.r)
        self._diag: DiagonalForm | None = None
        self._workspace: dict[str, np.ndarray] = {}
        self.precompute_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ set-up
    @staticmethod
    def _plan_outputs(
        outputs: Sequence[Output], n: int, r: int
    ) -> tuple[list[_OutputPlan], np.ndarray, np.ndarray]:
        plan: list[_OutputPlan] = []
        rows: list[np.ndarray] = []
        powers: list[int] = []
        for out in outputs:
            if out.kind in _DOF_KINDS:
                w = np.asarray(out.weights, dtype=float)
                if w.shape != (n,):
                    raise ValueError(f"output '{out.name}': weights must have {n} entries")
                plan.append(_OutputPlan(out.kind, len(rows)))
                rows.append(w)
                powers.append(_DOF_KINDS[out.kind])
            elif out.kind in ("device_deflection", "device_force"):
                if out.device is None or not 0 <= out.device < r:
                    raise ValueError(f"output '{out.name}': device {out.device} not in 0..{r - 1}")
                plan.append(_OutputPlan(out.kind, int(out.device)))
            else:
                raise ValueError(f"output kind {out.kind!r} is not one of {sorted(OUTPUT_KINDS)}")
        E = np.array(rows, dtype=float).reshape(len(rows), n)
        return plan, E, np.array(powers, dtype=int)

    def _rhs_inputs(self, idx: np.ndarray) -> np.ndarray:
        """Input matrix at the frequencies ``idx``: (len(idx), n, m)."""
        if self._B_of_s is not None:
            return self._B_of_s[idx]
        return np.broadcast_to(self._B_const, (idx.size, self.n, self.m))

    def _shift_invert(self) -> tuple[np.ndarray | None, np.ndarray]:
        """Balanced shift-invert matrix ``S_b = T^-1 (sigma E - A)^-1 E T`` of the pencil.

        Returns ``(S_b, T)`` with ``T`` the balancing scale (a vector), or ``(None, T)`` if no
        real shift gives a usable ``D_ref(sigma)``.
        """
        n = self.n
        a = np.abs(self.s)
        a = a[a > 0]
        w_mid = float(np.exp(np.mean(np.log(a)))) if a.size else 1.0
        # a real shift on the stable side, of the size of the grid, as far as possible from
        # the poles: the largest reciprocal condition of the equilibrated D_ref(sigma) among
        # a few candidates (scale-invariant, unlike that of D_ref(sigma) itself)
        best = None
        for factor in (1.0, 1.6, 0.62, 2.6, 0.38):
            sigma = -w_mid * factor
            if np.any(self.s == sigma):
                continue
            Ds = sigma * sigma * self.M_ref + sigma * self.C_ref + self.K_ref
            row = np.max(np.abs(Ds), axis=1)
            row = 1.0 / np.where(row > 0, row, 1.0)
            Ds = row[:, None] * Ds
            col = np.max(np.abs(Ds), axis=0)
            col = 1.0 / np.where(col > 0, col, 1.0)
            Ds *= col[None, :]
            lu = sla.lu_factor(Ds, check_finite=False)
            anorm = float(np.max(np.sum(np.abs(Ds), axis=0)))
            rcond, _info = sla.lapack.dgecon(lu[0], anorm)
            if best is None or rcond > best[0]:
                best = (float(rcond), sigma, (lu, row, col))
            if rcond > 1e-2:
                break
        if best is None or not best[0] > 1e-14:
            return None, np.ones(2 * n)
        _rcond, sigma, lu = best
        self._lu_sigma, self.sigma = lu, sigma
        X = self._solve_sigma(np.hstack([sigma * self.M_ref + self.C_ref, self.M_ref]))
        S = np.empty((2 * n, 2 * n))
        S[:n, :n] = X[:, :n]
        S[:n, n:] = X[:, n:]
        S[n:, :n] = sigma * X[:, :n]
        S[n:, n:] = sigma * X[:, n:]
        S[n:, :n] -= np.eye(n)
        Sb, (scale, _perm) = sla.matrix_balance(S, permute=False, separate=True)
        return Sb, scale

    def _factors(self, T: np.ndarray, basis: np.ndarray) -> np.ndarray:
        """Left factor ``[E P; U^T P_x] T basis`` (n_e + r, N) of the blocks, for a state basis.

        DOF-signal rows use the velocity states for velocity and acceleration outputs
        (``s^2 x = s v``: no cancellation of the 1/s terms at high frequency), so their
        remaining power of s is ``max(p - 1, 0)`` (:meth:`_e_power`).
        """
        n = self.n
        Tx, Tv = T[:n], T[n:]
        Lx = (self.E * Tx) @ basis[:n]
        Lv = (self.E * Tv) @ basis[n:]
        use_v = (self._powers >= 1)[:, None]
        LE = np.where(use_v, Lv, Lx)
        LU = (self.U.T * Tx) @ basis[:n]
        return np.vstack([LE, LU])

    def _solve_sigma(self, F: np.ndarray) -> np.ndarray:
        """``D_ref(sigma)^-1 F`` through the LU of the equilibrated ``R D_ref(sigma) C``."""
        lu, row, col = self._lu_sigma
        return col[:, None] * sla.lu_solve(lu, row[:, None] * F, check_finite=False)

    def _z_rhs(self, F: np.ndarray, T: np.ndarray) -> np.ndarray:
        """``T^-1 (sigma E - A)^-1 [0; F] = T^-1 [x; sigma x]``, ``x = D_ref(sigma)^-1 F``."""
        x = self._solve_sigma(F)
        return np.vstack([x, self.sigma * x]) / T[:, None]

    def _right(self, T: np.ndarray, left_solve) -> tuple[np.ndarray, np.ndarray]:
        """Right factors in a state basis: ``R_U`` (N, r) and ``R_B`` (N, m) or (N, n_f, m)."""
        RU = left_solve(self._z_rhs(self.U, T))
        if self._B_const is not None:
            return RU, left_solve(self._z_rhs(self._B_const, T))
        Bs = self._B_of_s.transpose(1, 0, 2).reshape(self.n, self.n_f * self.m)
        return RU, left_solve(self._z_rhs(Bs, T)).reshape(-1, self.n_f, self.m)

    def _e_power(self) -> np.ndarray:
        """Remaining power of s per E row after the state-space factor (see :meth:`_factors`)."""
        return np.maximum(self._powers - 1, 0)

    def _finish(self, G: np.ndarray, powers: np.ndarray, s: np.ndarray) -> _Blocks:
        """Split (n_f, n_e + r, r + m) into the four blocks, folding the powers of s into E."""
        ne, r = self.n_e, self.r
        sp = s[:, None] ** powers[None, :]  # (n_f, n_e)
        G_EU = G[:, :ne, :r] * sp[:, :, None]
        G_EB = G[:, :ne, r:] * sp[:, :, None]
        return (
            np.ascontiguousarray(G_EB),
            np.ascontiguousarray(G_EU),
            np.ascontiguousarray(G[:, ne:, :r]),
            np.ascontiguousarray(G[:, ne:, r:]),
        )

    def _near_resonant(self, mu: np.ndarray) -> np.ndarray:
        """Indices of shift-invert eigenvalues ``mu`` whose pole the grid passes close to.

        ``1 + (s - sigma) mu = (s - lambda) / (sigma - lambda)``: its smallest magnitude over
        the grid is the pole's distance from the grid relative to its distance from sigma.
        """
        if self._max_border <= 0 or mu.size == 0:
            return np.zeros(0, dtype=int)
        h = self.s - self.sigma
        rho = np.empty(mu.size)
        for a in range(0, mu.size, 512):  # (n_f, 512) at a time
            rho[a : a + 512] = np.min(np.abs(1.0 + h[:, None] * mu[None, a : a + 512]), axis=0)
        idx = np.flatnonzero(rho < self._border_tol)
        return idx[np.argsort(rho[idx])][: self._max_border]

    def _set_poles(self, mu: np.ndarray, bordered: np.ndarray) -> None:
        """Poles ``lambda = sigma - 1/mu`` of the reference (mu = 0: infinite, left out).

        Also keeps the shift-invert eigenvalues that stay in the blocks (not ``bordered``)
        for the choice of the check frequencies.
        """
        nz = mu != 0
        self.poles_ref = self.sigma - 1.0 / mu[nz]
        keep = np.ones(mu.size, dtype=bool)
        keep[bordered] = False
        self._mu_blocks = mu[keep]

    # ------------------------------------------------------------------ methods
    def _modal(
        self, S: np.ndarray | None, T: np.ndarray, basis: ModalBasis | None = None
    ) -> tuple[_Blocks | None, str]:
        """Blocks from the eigendecomposition of the balanced shift-invert matrix (or a reason).

        ``(sE - A)^-1 [0; F] = T V diag(1 / (1 + (s - sigma) mu)) V^-1 T^-1 [x; sigma x]``.
        With ``basis`` (same model, reference and shift) its eigendecomposition is used.
        """
        if basis is None:
            mu, V = np.linalg.eig(S)
            N = mu.size
            # S is real: V = Vr P with the real matrix Vr = [.., Re v, Im v, ..] (LAPACK's own
            # storage) and P = [[1, 1], [i, -i]] per conjugate pair, so V^-1 = P^-1 Vr^-1
            # needs only a real LU (4x cheaper than a complex one)
            pair = np.flatnonzero(mu.imag > 0)
            if pair.size and (pair[-1] + 1 >= N or np.any(mu[pair + 1] != mu[pair].conj())):
                return None, "eigenvalues not in conjugate pairs"
            Vr = V.real.copy()
            Vr[:, pair + 1] = V[:, pair].imag
            lu_V = sla.lu_factor(Vr, check_finite=False)
            anorm = float(np.max(np.sum(np.abs(Vr), axis=0)))
            rcond, _info = sla.lapack.dgecon(lu_V[0], anorm)
            del Vr
            self.cond_modal = float("inf") if rcond == 0 else 1.0 / float(rcond)
        else:
            mu, V, lu_V, pair = basis.mu, basis.V, basis.lu_v, basis.pair
            N = mu.size
            self.cond_modal = basis.cond_modal
        if self._keep_basis and basis is None:
            self.basis = ModalBasis(
                n=self.n,
                reference=(self.b_inf, self.d, self.k0),
                sigma=self.sigma,
                lu_sigma=self._lu_sigma,
                T=T,
                mu=mu,
                V=V,
                lu_v=lu_V,
                pair=pair,
                cond_modal=self.cond_modal,
            )

        def v_inv(X: np.ndarray) -> np.ndarray:
            Yr = sla.lu_solve(lu_V, X, check_finite=False).astype(complex)
            a, b = Yr[pair].copy(), Yr[pair + 1].copy()
            Yr[pair] = 0.5 * (a - 1j * b)
            Yr[pair + 1] = 0.5 * (a + 1j * b)
            return Yr

        J = self._near_resonant(mu)
        self._set_poles(mu, J)
        if not self.cond_modal <= self._cond_max:
            return None, (
                f"modal matrix condition {self.cond_modal:.2e} > cond_max "
                f"{self._cond_max:.1e} (defective or nearly defective reference)"
            )
        L = self._factors(T, V)  # (n_L, N)
        RU, RB = self._right(T, v_inv)
        if self._keep_modes and np.all(mu != 0):
            # D_ref(s)^-1 U = Vx diag(1 / (s - lambda)) R_x with lambda = sigma - 1/mu:
            # the modal form lmopt.dynamics.stability needs, from this one eigendecomposition
            Vx = T[: self.n, None] * V[: self.n]
            self.modes = (self.sigma - 1.0 / mu, Vx, RU / mu[:, None])
        h = self.s - self.sigma
        W = 1.0 / (1.0 + h[:, None] * mu[None, :])  # (n_f, N)
        W[:, J] = 0.0  # bordered: explicit unknowns of the per-candidate solve
        nL, r, m, n_f = L.shape[0], self.r, self.m, self.n_f
        G = np.empty((n_f, nL, r + m), dtype=complex)
        PU = (L.T[:, :, None] * RU[:, None, :]).reshape(N, nL * r)
        G[:, :, :r] = (W @ PU).reshape(n_f, nL, r)
        if RB.ndim == 2:
            PB = (L.T[:, :, None] * RB[:, None, :]).reshape(N, nL * m)
            G[:, :, r:] = (W @ PB).reshape(n_f, nL, m)
            RBJ = np.broadcast_to(RB[J], (n_f, J.size, m))
        else:
            LT = L.T
            for j in range(m):
                G[:, :, r + j] = (W * RB[:, :, j].T) @ LT
            RBJ = RB[J].transpose(1, 0, 2)
        if J.size:
            A = np.zeros((n_f, J.size, J.size), dtype=complex)
            A[:, np.arange(J.size), np.arange(J.size)] = 1.0 + h[:, None] * mu[None, J]
            LJ = np.broadcast_to(L[:, J], (n_f, nL, J.size))
            lamJ = self.sigma - 1.0 / mu[J]
            self._set_border(LJ, A, np.broadcast_to(RU[J], (n_f, J.size, r)), RBJ, lamJ)
        return self._finish(G, self._e_power(), self.s), ""

    def _schur(self, S: np.ndarray, T: np.ndarray) -> _Blocks:
        """Blocks from the complex Schur form ``S_b = Z R Z^H``, one triangular solve per s.

        The near-resonant eigenvalues are moved to the bottom right (LAPACK ``ztrsen``), so
        ``R = [[R_rr, R_rJ], [0, R_JJ]]``; per frequency, with ``A_r = I + h R_rr``
        (``h = s - sigma``), ``A_r^-1 [R_r, h R_rJ]`` is one triangular solve
        ``(R_rr + I/h) y = [R_r / h, R_rJ]``: only the diagonal of a reused buffer changes.
        """
        Rm, Z = sla.schur(S.astype(complex), output="complex", check_finite=False)
        J0 = self._near_resonant(np.diag(Rm).copy())
        self._set_poles(np.diag(Rm).copy(), J0)
        nJ = J0.size
        if nJ:
            select = np.ones(Rm.shape[0], dtype=np.int32)
            select[J0] = 0
            Rm, Z, *_rest, info = sla.lapack.ztrsen(select, Rm, Z, job="N")
            if info != 0:
                raise np.linalg.LinAlgError(f"ztrsen failed (info {info})")
        N = Rm.shape[0]
        Nr = N - nJ
        L = self._factors(T, Z)
        ZH = Z.conj().T
        RU, RB = self._right(T, lambda X: ZH @ X)
        r, m, n_f = self.r, self.m, self.n_f
        buf = np.asfortranarray(Rm[:Nr, :Nr])
        diagR = np.diag(Rm).copy()
        ii = np.arange(Nr)
        RrJ = Rm[:Nr, Nr:].astype(complex)
        # OpenBLAS's threaded trsm can cost milliseconds per call on small matrices on a
        # busy machine; below ~600 states one ztrsv per column is as fast and predictable
        small = Nr < 600
        ztrsv = sla.blas.ztrsv
        Lr, LJ0 = L[:, :Nr], L[:, Nr:]
        nL = L.shape[0]
        G = np.empty((n_f, nL, r + m), dtype=complex)
        if nJ:
            LJ = np.empty((n_f, nL, nJ), dtype=complex)
            A = np.empty((n_f, nJ, nJ), dtype=complex)
            RJJ = Rm[Nr:, Nr:]
        for f in range(n_f):
            h = self.s[f] - self.sigma
            buf[ii, ii] = diagR[:Nr] + 1.0 / h
            RBf = RB if RB.ndim == 2 else RB[:, f, :]
            rhs = np.hstack([RU[:Nr] / h, RBf[:Nr] / h, RrJ])
            if small:  # level-2 BLAS: no thread start-up per call on small matrices
                y = np.empty_like(rhs)
                for j in range(rhs.shape[1]):
                    y[:, j] = ztrsv(buf, rhs[:, j])
            else:
                y = sla.solve_triangular(buf, rhs, lower=False, check_finite=False)
            G[f] = Lr @ y[:, : r + m]
            if nJ:
                LJ[f] = LJ0 - Lr @ y[:, r + m :]
                A[f] = np.eye(nJ) + h * RJJ
        if nJ:
            RBJ = np.broadcast_to(RB[Nr:], (n_f, nJ, m)) if RB.ndim == 2 else RB[Nr:]
            if RB.ndim == 3:
                RBJ = RBJ.transpose(1, 0, 2)
            lamJ = self.sigma - 1.0 / np.diag(RJJ)
            self._set_border(LJ, A, np.broadcast_to(RU[Nr:], (n_f, nJ, r)), RBJ, lamJ)
        return self._finish(G, self._e_power(), self.s)

    def _set_border(
        self, LJ: np.ndarray, A: np.ndarray, RUJ: np.ndarray, RBJ: np.ndarray, lamJ: np.ndarray
    ) -> None:
        """Store the bordered part ``L~_E`` (powers of s folded in), ``L~_U``, ``A_JJ``, ``R_J``.

        The diagonal of ``A_JJ``, ``1 + h mu = (s - lambda) / (sigma - lambda)``, is the small
        quantity the whole bordered solve hinges on: for the poles the grid passes very
        close to it is recomputed from the pole refined on the quadratic problem itself
        (:meth:`_refine_poles`), in extended precision, instead of ``1 + h mu`` (which
        cancels and carries the eigensolver's error in ``mu``, relative to ``||S||``).
        """
        # only where the pole's location error dominates (the grid within 1e-4 of it
        # relative to |sigma - lambda|): elsewhere the eigensolver's pole and residues, which
        # are consistent with each other (a nearby matrix), are the better pair
        rho = np.min(np.abs(self.s[:, None] - lamJ[None, :]), axis=0) / np.abs(self.sigma - lamJ)
        sel = np.flatnonzero(rho < 1e-4)
        if sel.size:
            lam = self._refine_poles(lamJ[sel])
            s_ld = self.s.astype(np.clongdouble)[:, None]
            d = (s_ld - lam[None, :]) / (np.longdouble(self.sigma) - lam[None, :])
            A = np.array(A, dtype=complex)
            A[:, sel, sel] = d.astype(complex)
        ne = self.n_e
        sp = self.s[:, None] ** self._e_power()[None, :]
        self._border = _Border(
            LE=np.ascontiguousarray(LJ[:, :ne] * sp[:, :, None]),
            LU=np.ascontiguousarray(LJ[:, ne:]),
            A=np.ascontiguousarray(A),
            RU=np.ascontiguousarray(RUJ),
            RB=np.ascontiguousarray(RBJ),
        )

    def _refine_poles(self, lam0: np.ndarray) -> np.ndarray:
        """Poles of ``D_ref`` refined from ``lam0`` (clongdouble): two-sided Rayleigh-Newton.

        Eigenvectors by one step of inverse iteration with ``D_ref(lam0)`` (one n x n LU per
        pole), then ``lam <- lam - y^H D(lam) x / y^H D'(lam) x`` twice with the residual
        ``D(lam) x`` in extended precision: the pole to the accuracy the quadratic problem
        itself allows (like a direct LU), not relative to ``||S||``. A step that moves the
        pole by more than 1e-8 relative is refused (the estimate is kept).
        """
        out = np.asarray(lam0, dtype=np.clongdouble).copy()
        Ml, Cl, Kl = (a.astype(np.longdouble) for a in (self.M_ref, self.C_ref, self.K_ref))
        rng = np.random.default_rng(0)
        for k, lam in enumerate(np.asarray(lam0, dtype=complex)):
            D = lam * lam * self.M_ref + lam * self.C_ref + self.K_ref
            lu = sla.lu_factor(D, check_finite=False)
            b = rng.standard_normal(self.n) + 1j * rng.standard_normal(self.n)
            x = sla.lu_solve(lu, b, check_finite=False)
            y = sla.lu_solve(lu, b.conj(), trans=2, check_finite=False)
            if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
                continue
            x /= np.linalg.norm(x)
            y /= np.linalg.norm(y)
            xl, yl = x.astype(np.clongdouble), y.conj().astype(np.clongdouble)
            lk = np.clongdouble(lam)
            for _ in range(2):
                res = lk * lk * (Ml @ xl) + lk * (Cl @ xl) + Kl @ xl
                dres = 2 * lk * (Ml @ xl) + Cl @ xl
                den = yl @ dres
                if den == 0:
                    break
                lk = lk - (yl @ res) / den
            if abs(complex(lk) - lam) <= 1e-8 * max(abs(lam), 1e-300):
                out[k] = lk
        return out

    def _direct(self, idx: np.ndarray) -> _Blocks:
        """Blocks by one n x n LU of ``D_ref(s)`` per frequency, at the frequencies ``idx``."""
        n, r, m = self.n, self.r, self.m
        chunk = max(1, int(2**27 // (16 * n * n)))  # ~128 MiB of matrices per chunk
        G = np.empty((idx.size, self.n_e + r, r + m), dtype=complex)
        Xsel = np.vstack([self.E, self.U.T])  # displacement rows; powers applied below
        for a in range(0, idx.size, chunk):
            sel = idx[a : a + chunk]
            sk = self.s[sel][:, None, None]
            D = sk * sk * self.M_ref + sk * self.C_ref + self.K_ref
            rhs = np.concatenate(
                [np.broadcast_to(self.U, (sel.size, n, r)), self._rhs_inputs(sel)], axis=2
            )
            X = np.linalg.solve(D, rhs.astype(complex))
            G[a : a + sel.size] = Xsel @ X
        return self._finish(G, self._powers, self.s[idx])

    def full_blocks(self, idx: np.ndarray | None = None) -> _Blocks:
        """``(G_EB, G_EU, G_UU, G_UB)`` of ``D_ref`` including the bordered poles.

        Parameters
        ----------
        idx:
            Frequency indices (all if None).
        """
        return self._full_blocks((self.G_EB, self.G_EU, self.G_UU, self.G_UB), idx)

    def _full_blocks(self, blocks: _Blocks, idx: np.ndarray | None) -> _Blocks:
        sel = slice(None) if idx is None else np.asarray(idx)
        G_EB, G_EU, G_UU, G_UB = (g[sel] for g in blocks)
        bd = self._border
        if bd is None:
            return G_EB, G_EU, G_UU, G_UB
        A = bd.A[sel]
        XU = np.linalg.solve(A, bd.RU[sel])
        XB = np.linalg.solve(A, bd.RB[sel])
        LE, LU = bd.LE[sel], bd.LU[sel]
        return G_EB + LE @ XB, G_EU + LE @ XU, G_UU + LU @ XU, G_UB + LU @ XB

    def _check(self, blocks: _Blocks, n_check: int) -> float:
        """Largest relative block error against a direct LU at ``n_check`` frequencies."""
        a = np.abs(self.s)
        cand = [int(np.argmin(a)), int(np.argmax(a))]
        mu = self._mu_blocks
        if mu.size:
            # nearest to a pole that stays in the blocks (|1 + h mu| smallest); the bordered
            # ones are exact by construction, and next to them the comparison would only
            # measure the LU's own sensitivity to |s - lambda|
            h = self.s - self.sigma
            rho = np.full(self.n_f, np.inf)
            for b in range(0, mu.size, 512):
                mb = mu[b : b + 512]
                rho = np.minimum(rho, np.min(np.abs(1.0 + h[:, None] * mb[None, :]), axis=1))
            cand.append(int(np.argmin(rho)))
        cand.append(self.n_f // 2)
        idx: list[int] = []
        for c in cand:
            if c not in idx:
                idx.append(c)
        idx_arr = np.array(idx[:n_check], dtype=int)
        ref = self._direct(idx_arr)
        full = self._full_blocks(blocks, None)
        err = 0.0
        for Gf, Gd in zip(full, ref, strict=True):
            if Gd.size == 0:
                continue
            # each entry relative to its largest magnitude over the grid (the accuracy
            # measure of the transfer functions); entries that are zero everywhere skipped
            scale = np.max(np.abs(Gf), axis=0)
            diff = np.max(np.abs(Gf[idx_arr] - Gd), axis=0)
            ok = scale > 0
            if np.any(ok):
                err = max(err, float(np.max(diff[ok] / scale[ok])))
        self.check_error = err
        return err

    # ------------------------------------------------------------------ per candidate
    def delta(self, Y: np.ndarray) -> np.ndarray:
        """``delta(s) = s (Y(s) - Y_ref_poly(s))`` (N/m) on the grid, for admittance values Y."""
        Y = np.broadcast_to(np.asarray(Y, dtype=complex), self.s.shape)
        return self.s * (Y - self.Y_ref_poly)

    def _solve(self, dl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Device deflections ``Z`` (n_f, r, m) and DOF-signal outputs ``H_E`` (n_f, n_e, m)."""
        d3 = dl[:, None, None]
        bd = self._border
        if bd is None:
            A = self._eye_r + d3 * self.G_UU
            Zd = np.linalg.solve(A, self.G_UB)  # (n_f, r, m)
            return Zd, self.G_EB - d3 * (self.G_EU @ Zd)
        # bordered: unknowns [z; y_J] with
        # [[I + delta G_UU, -L~_U], [delta R_UJ, A_JJ]] [z; y_J] = [G_UB; R_BJ]
        r = self.r
        top = np.concatenate([self._eye_r + d3 * self.G_UU, -bd.LU], axis=2)
        bot = np.concatenate([d3 * bd.RU, bd.A], axis=2)
        X = np.linalg.solve(
            np.concatenate([top, bot], axis=1), np.concatenate([self.G_UB, bd.RB], axis=1)
        )
        Zd, yJ = X[:, :r], X[:, r:]
        return Zd, self.G_EB - d3 * (self.G_EU @ Zd) + bd.LE @ yJ

    def _solve_at(self, dl: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_solve` for a batch: ``dl`` (Q, k) at the frequencies ``idx`` (k,).

        Returns ``Z`` (Q, k, r, m) and ``H_E`` (Q, k, n_e, m).
        """
        d4 = dl[:, :, None, None]
        G_EB, G_EU, G_UU, G_UB = (g[idx] for g in (self.G_EB, self.G_EU, self.G_UU, self.G_UB))
        bd = self._border
        nq = dl.shape[0]
        if bd is None:
            Zd = np.linalg.solve(self._eye_r + d4 * G_UU, np.broadcast_to(G_UB, (nq, *G_UB.shape)))
            return Zd, G_EB - d4 * (G_EU @ Zd)
        r = self.r
        LU, A, RU, RB, LE = bd.LU[idx], bd.A[idx], bd.RU[idx], bd.RB[idx], bd.LE[idx]
        shape = (nq, idx.size)
        top = np.concatenate(
            [self._eye_r + d4 * G_UU, np.broadcast_to(-LU, (*shape, *LU.shape[1:]))], axis=3
        )
        bot = np.concatenate([d4 * RU, np.broadcast_to(A, (*shape, *A.shape[1:]))], axis=3)
        rhs = np.concatenate([G_UB, RB], axis=1)
        X = np.linalg.solve(
            np.concatenate([top, bot], axis=2), np.broadcast_to(rhs, (*shape, *rhs.shape[1:]))
        )
        Zd, yJ = X[:, :, :r], X[:, :, r:]
        return Zd, G_EB - d4 * (G_EU @ Zd) + LE @ yJ

    # ------------------------------------------------------------ batches of candidates
    def diagonal_form(self) -> DiagonalForm:
        """The per-frequency eigendecomposition of ``G_UU`` (built on first use, then kept).

        Every device carries the same admittance, so ``I + delta(s) G_UU(s)`` diagonalises
        in the eigenvectors of ``G_UU(s)``, independent of the candidate:
        ``G_UU = Q diag(lam) Q^-1`` and

            Z = U^T X = (Q) diag(1 / (1 + delta lam)) (Q^-1 G_UB),
            H_E = G_EB - delta (G_EU Q) diag(1 / (1 + delta lam)) (Q^-1 G_UB),

        no linear solve per candidate. The blocks include the bordered poles
        (:meth:`full_blocks`). Frequencies where this is not accurate are kept on the
        per-frequency ``r x r`` (bordered ``r + J``) solve: where the 2-norm condition
        number of ``Q`` (unit columns) exceeds :attr:`DiagonalForm.cond_max` (eigenvalues of
        ``G_UU`` coalescing: a defective or nearly defective ``G_UU``; the error of the
        diagonal form grows like ``eps cond(Q)``) and, with bordered poles, where the grid is
        within ``border_tol`` (relative) of one of them (the full blocks are large there and
        the difference cancels, which the bordered solve avoids).
        """
        if self._diag is None:
            self._diag = DiagonalForm.build(self)
        return self._diag

    def transfer_batch(self, Y: np.ndarray) -> np.ndarray:
        """Transfer matrices of a batch of candidates: the diagonal form, no solve per candidate.

        Parameters
        ----------
        Y:
            (Q, n_f) complex admittances (Ns/m) of Q candidates on the grid ``s``.

        Returns
        -------
        numpy.ndarray
            H, (Q, n_f, n_outputs, m) complex (a view), equal to :meth:`transfer` of each
            row to rounding (see :meth:`diagonal_form` for the frequencies solved directly).
        """
        return np.moveaxis(self._transfer_fq(Y), 3, 0)

    def _transfer_fq(self, Y: np.ndarray) -> np.ndarray:
        """:meth:`transfer_batch` frequency-major: H (n_f, n_outputs, m, Q).

        Per frequency, every output row is ``alpha + K w``: ``K`` (rows x r) fixed, ``w``
        (r x Q) the candidates' ``1 / (1 + delta lam_i)`` (times ``-delta`` for DOF
        signals), so the whole batch is one stacked product over the frequencies.
        """
        Yb = np.asarray(Y, dtype=complex)
        if Yb.ndim == 1:
            Yb = Yb[None]
        nq = Yb.shape[0]
        YT = np.ascontiguousarray(np.broadcast_to(Yb, (nq, self.n_f)).T)  # (n_f, Q)
        dg = self.diagonal_form()
        dl = self.s[:, None] * (YT - self.Y_ref_poly[:, None])  # (n_f, Q)
        r, m, ne = self.r, self.m, self.n_e
        need_z = any(p.kind not in _DOF_KINDS for p in self._plan)
        ok = dg.ok
        if ok.size < self.n_f:
            Zd = np.empty((self.n_f, r, m, nq), dtype=complex) if need_z else None
            HE = np.empty((self.n_f, ne, m, nq), dtype=complex)
        if ok.size:
            dlo = dl if ok.size == self.n_f else dl[ok]
            # w = 1 / (1 + delta lam), (k, r, Q), in place in a kept work array (a fresh
            # multi-MB temporary per call costs more in page faults than the arithmetic)
            w = self._work("w", (ok.size, r, nq))
            np.multiply(dlo[:, None, :], dg.lam[:, :, None], out=w)
            w += 1.0
            np.reciprocal(w, out=w)
            full = ok.size == self.n_f  # no frequency on the solve: no scatter
            if ne:
                X = dg.kernel_e @ w  # (k, n_e m, Q)
                X *= dlo[:, None, :]
                X = np.subtract(dg.G_EB.reshape(ok.size, ne * m, 1), X, out=X)
                X = X.reshape(ok.size, ne, m, nq)
                if full:
                    HE = X
                else:
                    HE[ok] = X
            if need_z:
                X = (dg.kernel_z @ w).reshape(ok.size, r, m, nq)
                if full:
                    Zd = X
                else:
                    Zd[ok] = X
        if dg.solve.size:
            zs, hs = self._solve_at(dl[dg.solve].T, dg.solve)  # (Q, k, ., m)
            HE[dg.solve] = np.moveaxis(hs, 0, 3)
            if need_z:
                Zd[dg.solve] = np.moveaxis(zs, 0, 3)
        rows = [p.row for p in self._plan]
        if not need_z and rows == list(range(ne)):
            return HE  # DOF signals only, in output order
        H = np.empty((self.n_f, len(self._plan), m, nq), dtype=complex)
        for j, p in enumerate(self._plan):
            if p.kind in _DOF_KINDS:
                H[:, j] = HE[:, p.row]
            elif p.kind == "device_deflection":
                H[:, j] = Zd[:, p.row]
            else:
                H[:, j] = (self.s[:, None] * YT)[:, None, :] * Zd[:, p.row]
        return H

    def _work(self, key: str, shape: tuple[int, ...]) -> np.ndarray:
        """A complex work array of ``shape`` kept between calls (temporaries only)."""
        buf = self._workspace.get(key)
        if buf is None or buf.shape != shape:
            buf = self._workspace[key] = np.empty(shape, dtype=complex)
        return buf

    def mean_square_batch(
        self,
        Y: np.ndarray,
        spectra: np.ndarray,
        weights: np.ndarray,
        output_weights: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`mean_square` of a batch: ``Y`` (Q, n_f); returns (Q,) in output unit^2.

        With numba installed (and ``LMOPT_NUMBA`` not ``0``) and DOF-signal outputs only,
        one compiled loop over frequencies and candidates forms ``1 / (1 + delta lam)``, the
        outputs and the weighted ``|H|^2`` without temporaries (about 4x faster than the
        numpy path on the 17-DOF vehicle, batches of 64; equal to rounding); otherwise, and
        at the frequencies kept on the solve, the numpy path.
        """
        kernel = _numba_kernel()
        dofs_only = all(p.kind in _DOF_KINDS for p in self._plan) and [
            p.row for p in self._plan
        ] == list(range(self.n_e))
        if kernel is not None and dofs_only and self.n_e:
            return self._mean_square_compiled(kernel, Y, spectra, weights, output_weights)
        return self._mean_square_numpy(Y, spectra, weights, output_weights)

    def mean_square_rational_batch(
        self,
        num: np.ndarray,
        den: np.ndarray,
        spectra: np.ndarray,
        weights: np.ndarray,
        output_weights: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`mean_square_batch` of candidates given by the coefficients of
        ``Y(s) = num(s) / den(s)`` (Ns/m): ``num`` (Q, Ln), ``den`` (Q, Ld), highest power
        first (e.g. :class:`lmopt.devices.batch.RationalBatch`); returns (Q,).

        With numba (and DOF-signal outputs only) one compiled loop forms ``Y`` by Horner's
        rule, ``1 / (1 + delta lam)`` (as ``conj(z) / |z|^2``), the outputs and the weighted
        ``|H|^2``, without an (n_f, Q) array of ``Y``; otherwise ``Y`` by
        :func:`rational_values` and :meth:`mean_square_batch`. Equal to
        :meth:`mean_square_batch` of ``num(s) / den(s)`` to rounding.
        """
        num = np.ascontiguousarray(np.atleast_2d(num), dtype=float)
        den = np.ascontiguousarray(np.atleast_2d(den), dtype=float)
        kernel = _rational_kernel()
        dofs_only = all(p.kind in _DOF_KINDS for p in self._plan) and [
            p.row for p in self._plan
        ] == list(range(self.n_e))
        if kernel is None or not dofs_only or not self.n_e:
            return self.mean_square_batch(
                rational_values(num, den, self.s), spectra, weights, output_weights
            )
        dg = self.diagonal_form()
        coef = self._coefficients(spectra, weights, output_weights)
        ok = dg.ok
        k, R = ok.size, self.n_e * self.m
        out = np.zeros(num.shape[0])
        if k:
            out += kernel(
                np.ascontiguousarray(self.s[ok]),
                np.ascontiguousarray(num.T),
                np.ascontiguousarray(den.T),
                np.ascontiguousarray(self.Y_ref_poly[ok]),
                dg.lam,
                dg.kernel_e,
                np.ascontiguousarray(dg.G_EB.reshape(k, R)),
                np.ascontiguousarray(coef[ok]),
            )
        if dg.solve.size:
            sv = self.s[dg.solve]
            dl = sv[None] * (rational_values(num, den, sv) - self.Y_ref_poly[dg.solve][None])
            _zs, hs = self._solve_at(dl, dg.solve)  # (Q, k, n_e, m)
            P = (hs.real**2 + hs.imag**2).reshape(num.shape[0], dg.solve.size, R)
            out += np.einsum("qfj,fj->q", P, coef[dg.solve])
        return out

    def _coefficients(
        self, spectra: np.ndarray, weights: np.ndarray, output_weights: np.ndarray | None
    ) -> np.ndarray:
        """``weights_f ow_fo S_fi`` per frequency and output row (o, i): (n_f, n_e m)."""
        S = np.broadcast_to(np.asarray(spectra, dtype=float), (self.n_f, self.m))
        ow = (
            np.ones((self.n_f, self.n_e))
            if output_weights is None
            else np.broadcast_to(np.asarray(output_weights, dtype=float), (self.n_f, self.n_e))
        )
        w = np.asarray(weights, dtype=float)
        return np.ascontiguousarray(
            (w[:, None, None] * ow[:, :, None] * S[:, None, :]).reshape(self.n_f, -1)
        )

    def _mean_square_compiled(self, kernel, Y, spectra, weights, output_weights) -> np.ndarray:
        Yb = np.atleast_2d(np.asarray(Y, dtype=complex))
        nq = Yb.shape[0]
        YT = np.ascontiguousarray(np.broadcast_to(Yb, (nq, self.n_f)).T)
        dl = self.s[:, None] * (YT - self.Y_ref_poly[:, None])  # (n_f, Q)
        dg = self.diagonal_form()
        coef = self._coefficients(spectra, weights, output_weights)
        ok = dg.ok
        k, R = ok.size, self.n_e * self.m
        out = np.zeros(nq)
        if k:
            out += kernel(
                np.ascontiguousarray(dl[ok]),
                dg.lam,
                dg.kernel_e,
                np.ascontiguousarray(dg.G_EB.reshape(k, R)),
                np.ascontiguousarray(coef[ok]),
            )
        if dg.solve.size:
            _zs, hs = self._solve_at(dl[dg.solve].T, dg.solve)  # (Q, k, n_e, m)
            P = (hs.real**2 + hs.imag**2).reshape(nq, dg.solve.size, R)
            out += np.einsum("qfj,fj->q", P, coef[dg.solve])
        return out

    def _mean_square_numpy(
        self,
        Y: np.ndarray,
        spectra: np.ndarray,
        weights: np.ndarray,
        output_weights: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`mean_square_batch` with numpy only (the fallback without numba)."""
        H = self._transfer_fq(Y)  # (n_f, n_out, m, Q)
        P = H.real**2 + H.imag**2
        S = np.broadcast_to(np.asarray(spectra, dtype=float), (self.n_f, self.m))
        per_out = np.einsum("foiq,fi->foq", P, S)
        if output_weights is not None:
            ow = np.broadcast_to(np.asarray(output_weights, dtype=float), per_out.shape[:2])
            per_out = per_out * ow[:, :, None]
        return np.asarray(weights, dtype=float) @ np.sum(per_out, axis=1)

    def device_deflections(self, Y: np.ndarray) -> np.ndarray:
        """``U^T X`` per input: (n_f, r, m) (m per input unit), by one batched small solve."""
        return self._solve(self.delta(Y))[0]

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
        Yb = np.broadcast_to(np.asarray(Y, dtype=complex), self.s.shape)
        Zd, HE = self._solve(self.s * (Yb - self.Y_ref_poly))
        H = np.empty((self.n_f, len(self._plan), self.m), dtype=complex)
        for j, p in enumerate(self._plan):
            if p.kind in _DOF_KINDS:
                H[:, j] = HE[:, p.row]
            elif p.kind == "device_deflection":
                H[:, j] = Zd[:, p.row]
            else:
                H[:, j] = (self.s * Yb)[:, None] * Zd[:, p.row]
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
