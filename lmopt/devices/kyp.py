"""The KYP-lemma certificate of positive-realness, solved as a semidefinite program with cvxpy."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.signal

_KYP_TOL = 1e-6
_KYP_P_MIN = 1e-6
_SOLVERS = ("CLARABEL", "SCS")
_SOLVER_OPTIONS: dict[str, dict[str, float | int]] = {
    "CLARABEL": {},
    "SCS": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 200_000},
}


class _BadInputError(Exception):
    """Input that fails the input checks (step 1 of the passivity check); the message says why."""


@dataclass(frozen=True)
class _KypResult:
    """Outcome of the KYP semidefinite programme on one realisation.

    ``feasible`` is None when no solver produced a usable answer. ``lmi_max_eig`` is the
    largest eigenvalue of the KYP matrix at the solver's ``P`` and ``p_min_eig`` the smallest
    eigenvalue of ``P``, both in normalised, balanced coordinates.
    """

    feasible: bool | None
    solver: str
    lmi_max_eig: float
    p_min_eig: float
    certificate: str


def _constant_certificate(d: float, g: float, rtol: float) -> _KypResult:
    """Y_p = d (normalised; g converts to N s/m): PR iff d >= 0, no SDP needed."""
    ok = d >= -rtol * max(abs(d), 1.0)
    cmp = ">=" if ok else "<"
    return _KypResult(
        ok,
        "",
        -2.0 * d,
        math.nan,
        f"Y_p(s) is the constant D = {d * g:.3g} N s/m {cmp} 0 (no SDP needed)",
    )


def _normalise_realisation(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Frequency-scale, balance and magnitude-scale a realisation (positive-realness kept).

    ``s -> w0 s`` with w0 the geometric mean of the nonzero |eig(A)|; diagonal balancing of
    ``[[A, B], [C, 0]]`` (a state similarity); ``Y -> Y / max(|D|, |B| |C|)``; finally a
    scalar state scaling makes ``|B| = |C|``.
    """
    n = A.shape[0]
    eig = np.abs(np.linalg.eigvals(A))
    eig = eig[eig > 0]
    w0 = float(np.exp(np.mean(np.log(eig)))) if eig.size else 1.0
    A, B = A / w0, B / w0
    S = np.block([[A, B], [C, np.zeros((1, 1))]])
    _, (scale, _) = scipy.linalg.matrix_balance(S, permute=False, separate=True)
    T = scale[:n] / scale[n]
    A = A * T[None, :] / T[:, None]
    B = B / T[:, None]
    C = C * T[None, :]
    nb, nc = float(np.linalg.norm(B)), float(np.linalg.norm(C))
    g = max(abs(D), nb * nc)
    if g > 0:
        C, D, nc = C / g, D / g, nc / g
    if nb > 0 and nc > 0:
        alpha = math.sqrt(nb / nc)
        B, C = B / alpha, C * alpha
    return A, B, C, D


def _kyp_matrix(P: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray, D: float):
    return np.block([[A.T @ P + P @ A, P @ B - C.T], [B.T @ P - C, np.array([[-2.0 * D]])]])


def _solve_kyp(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: float, solver: str
) -> tuple[str, np.ndarray] | None:
    """Minimise t s.t. KYP(P) <= t I, P >= _KYP_P_MIN I. Returns (status, P) or None.

    For any P, ``v* KYP(P) v = -2 Re Y(jw)`` with ``v = [(jwI - A)^-1 B; 1]``, so the optimal
    t is positive whenever Re Y(jw) < 0 somewhere, and t <= 0 is attainable iff Y is PR.
    """
    n = A.shape[0]
    P = cp.Variable((n, n), symmetric=True)
    t = cp.Variable()
    M = cp.bmat([[A.T @ P + P @ A, P @ B - C.T], [B.T @ P - C, np.array([[-2.0 * D]])]])
    constraints = [
        t * np.eye(n + 1) - (M + M.T) / 2 >> 0,
        P >> _KYP_P_MIN * np.eye(n),
    ]
    problem = cp.Problem(cp.Minimize(t), constraints)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            problem.solve(solver=solver, **_SOLVER_OPTIONS.get(solver, {}))
    except (cp.error.SolverError, ValueError, ArithmeticError):
        return None
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or P.value is None:
        return None
    return problem.status, (P.value + P.value.T) / 2


def _kyp_certificate(
    A: np.ndarray | Sequence[Sequence[float]],
    B: np.ndarray | Sequence[float],
    C: np.ndarray | Sequence[float],
    D: float | np.ndarray,
) -> _KypResult:
    """The KYP (positive-real lemma) test of a SISO realisation.

    ``Y(s) = C (sI - A)^-1 B + D`` with minimal (A, B, C, D) is positive-real iff some
    ``P = P^T > 0`` has ``[[A^T P + P A, P B - C^T], [B^T P - C, -(D + D^T)]] <= 0``. The
    realisation is normalised first (:func:`_normalise_realisation`); then
    :func:`_solve_kyp` is tried with CLARABEL and then SCS. The verdict is re-checked on the
    returned P: feasible iff the largest eigenvalue of the KYP matrix is <= ``_KYP_TOL``.
    """
    A, B, C, D = _as_realisation(A, B, C, D)
    if A.shape[0] == 0:
        return _constant_certificate(D, 1.0, 0.0)
    A, B, C, D = _normalise_realisation(A, B, C, D)
    fallback: _KypResult | None = None
    for solver in _SOLVERS:
        out = _solve_kyp(A, B, C, D, solver)
        if out is None:
            continue
        status, P = out
        lmi_max = float(np.linalg.eigvalsh(_kyp_matrix(P, A, B, C, D)).max())
        p_min = float(np.linalg.eigvalsh(P).min())
        feasible = lmi_max <= _KYP_TOL and p_min > 0
        accuracy = "" if status == cp.OPTIMAL else ", inaccurate"
        if feasible:
            text = (
                f"KYP LMI feasible ({solver}{accuracy}), P min eigenvalue {p_min:.2e}, "
                f"LMI max eigenvalue {lmi_max:.1e} <= {_KYP_TOL:g} (normalised coordinates)"
            )
        else:
            text = (
                f"KYP LMI infeasible ({solver}{accuracy}): least LMI max eigenvalue "
                f"{lmi_max:.3g} > {_KYP_TOL:g} with P >= {_KYP_P_MIN:g} I (normalised "
                "coordinates)"
            )
        result = _KypResult(feasible, solver, lmi_max, p_min, text)
        if status == cp.OPTIMAL:
            return result
        fallback = fallback or result
    return fallback or _KypResult(None, "", math.nan, math.nan, "")


def _as_realisation(
    A: object, B: object, C: object, D: object
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Float SISO matrices A (n, n), B (n, 1), C (1, n) and scalar D, or :class:`_BadInputError`."""
    try:
        A = np.atleast_2d(np.asarray(A, dtype=float))
        B = np.asarray(B, dtype=float)
        C = np.asarray(C, dtype=float)
        D_arr = np.asarray(D, dtype=float)
    except (TypeError, ValueError) as exc:
        raise _BadInputError("The realisation (A, B, C, D) must hold real numbers.") from exc
    if A.size == 0:
        A = np.zeros((0, 0))
    n = A.shape[0]
    if A.ndim != 2 or A.shape != (n, n):
        raise _BadInputError(f"A must be square, got shape {A.shape}.")
    if B.size != n or C.size != n or D_arr.size != 1:
        raise _BadInputError(
            "The realisation must be single-input single-output: B (n, 1), C (1, n) and a "
            f"scalar D for n = {n}, got shapes {B.shape}, {C.shape}, {D_arr.shape}."
        )
    B, C, D = B.reshape(n, 1), C.reshape(1, n), float(D_arr.reshape(()))
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(C))):
        raise _BadInputError("The realisation (A, B, C, D) must be finite.")
    if not math.isfinite(D):
        raise _BadInputError("The realisation (A, B, C, D) must be finite.")
    return A, B, C, D


def _realisation_response(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: float, w: np.ndarray
) -> np.ndarray:
    """Y(j w) = C (j w I - A)^-1 B + D for each w (nan where jwI - A is singular)."""
    n = A.shape[0]
    if n == 0:
        return np.full(w.shape, D, dtype=complex)
    M = 1j * w[:, None, None] * np.eye(n)[None] - A[None]
    rhs = np.broadcast_to(B.astype(complex), (w.size, n, 1))
    try:
        x = np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError:
        x = np.full((w.size, n, 1), np.nan, dtype=complex)
        for i in range(w.size):
            try:
                x[i] = np.linalg.solve(M[i], rhs[i])
            except np.linalg.LinAlgError:
                pass
    return (C.astype(complex) @ x)[:, 0, 0] + D


def _is_minimal(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> bool:
    """PBH test: rank [A - lI, B] = rank [A - lI; C] = n at every eigenvalue l."""
    n = A.shape[0]
    scale = max(float(np.linalg.norm(A)), float(np.linalg.norm(B)), float(np.linalg.norm(C)))
    tol = 1e-9 * max(scale, 1e-300) * n
    for lam in np.linalg.eigvals(A):
        shifted = A - lam * np.eye(n)
        for m in (np.hstack([shifted, B]), np.vstack([shifted, C])):
            if np.linalg.svd(m, compute_uv=False).min() <= tol:
                return False
    return True
