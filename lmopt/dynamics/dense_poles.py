"""The least-damped physical pole by dense eigenvalues, and the report of every path.

:func:`dense_least_damped` (one candidate) and :func:`dense_least_damped_batch` (one
stacked eigenvalue call per state size) compute the eigenvalues of the ``physical``
realisation of :mod:`lmopt.dynamics.statespace`: the reference against which the fast
path of :mod:`lmopt.dynamics.stability` is checked, its fallback, and the cheaper method
for small models. :class:`StabilityReport` is the result of both.

:class:`BaseModel` holds the base model ``M0, C0, K0, U`` that every path of the stability
engine starts from, with its dense answers. The engines' internal API (not part of lmopt's
public interface): :func:`location_array`
and :func:`location_of` (the device locations as an array and as a location matrix),
:func:`upper_half` (the member of a conjugate pair with ``Im >= 0``), :func:`batch_split`,
:func:`dense_rows` and :func:`physical_matrices` (the dense path of a batch).

Units: poles in rad/s (1/s for real parts), ``Y`` in Ns/m, ``M`` in kg, ``C`` in Ns/m,
``K`` in N/m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.devices.batch import RationalBatch, SplitBatch
from lmopt.dynamics.location import LocationMatrix
from lmopt.dynamics.statespace import physical_poles

__all__ = [
    "BaseModel",
    "StabilityReport",
    "batch_split",
    "dense_least_damped",
    "dense_least_damped_batch",
    "dense_rows",
    "location_array",
    "location_of",
    "physical_matrices",
    "upper_half",
]


# ---------------------------------------------------------------------------
# Results and the dense reference
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class StabilityReport:
    """The least-damped physical pole of one candidate and how it was obtained.

    Attributes
    ----------
    pole:
        The pole with the largest real part (rad/s); of a complex pair, the one with
        ``Im >= 0``.
    stable:
        ``Re(pole) < -margin``: every pole in the open left half-plane by ``margin`` (1/s).
    method:
        ``"fast"`` (certified fast path), ``"dense"`` (dense eigenvalues asked for) or
        ``"dense-fallback"`` (the fast path could not certify its answer).
    margin:
        The margin used, 1/s.
    reason:
        Why the fast path fell back to dense eigenvalues (empty otherwise).
    residual:
        Relative residual of ``pole`` against the full matrices (fast path; NaN if not
        computed, e.g. for a reference mode the devices cannot see).
    sigma_line:
        Abscissa of the certifying line ``Re s = sigma`` (1/s); NaN for dense.
    count_right:
        Certified number of candidate poles with ``Re > sigma_line`` (0 when certified).
    n_evaluations:
        Evaluations of ``f`` and ``f'/f`` (each ``O(N r^2)``).
    n_ritz:
        Size of the reduced eigenproblem (its physical state dimension).
    """

    pole: complex
    stable: bool
    method: str
    margin: float = 0.0
    reason: str = ""
    residual: float = float("nan")
    sigma_line: float = float("nan")
    count_right: int | None = None
    n_evaluations: int = 0
    n_ritz: int = 0

    def as_tuple(self) -> tuple[complex, bool, str]:
        """``(pole, stable, method)``."""
        return self.pole, self.stable, self.method


def location_array(U: np.ndarray | LocationMatrix) -> np.ndarray:
    if isinstance(U, LocationMatrix):
        return np.asarray(U.U, dtype=float)
    U = np.asarray(U, dtype=float)
    return U.reshape(-1, 1) if U.ndim == 1 else U


def location_of(U: np.ndarray) -> LocationMatrix:
    names = tuple(f"device{i + 1}" for i in range(U.shape[1]))
    return LocationMatrix(U, names, physical=True, method="V")


def upper_half(p: complex) -> complex:
    p = complex(p)
    return p.conjugate() if p.imag < 0 else p


@dataclass(frozen=True, eq=False)
class BaseModel:
    """The base model of a stability engine: ``M``, ``C``, ``K`` (n x n; kg, Ns/m, N/m,
    without the devices) and the device locations ``U`` (n x r), with ``rank`` the
    numerical rank of ``U`` and ``location`` the location matrix it came from (None for an
    array; a :class:`~lmopt.dynamics.group_location.GroupedLocation` carries the device
    groups that a grouped design's dense poles need). Built by :meth:`of`, which checks
    the shapes."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    U: np.ndarray
    rank: int
    location: LocationMatrix | None = None

    @classmethod
    def of(
        cls, M: np.ndarray, C: np.ndarray, K: np.ndarray, U: np.ndarray | LocationMatrix
    ) -> BaseModel:
        """The model of ``M, C, K`` and ``U`` (an array or a location matrix)."""
        Ma = np.asarray(M, dtype=float)
        Ca = np.asarray(C, dtype=float)
        Ka = np.asarray(K, dtype=float)
        Ua = location_array(U)
        n, r = Ua.shape
        if Ma.shape != (n, n) or Ca.shape != (n, n) or Ka.shape != (n, n):
            raise ValueError(f"M, C, K must be {n} x {n} to match U ({n} x {r})")
        sv = np.linalg.svd(Ua, compute_uv=False)
        rank = int(np.sum(sv > 1e-12 * max(sv[0], 1e-300))) if sv.size else 0
        return cls(Ma, Ca, Ka, Ua, rank, U if isinstance(U, LocationMatrix) else None)

    @property
    def n(self) -> int:
        """Degrees of freedom."""
        return self.U.shape[0]

    @property
    def r(self) -> int:
        """Devices (columns of ``U``)."""
        return self.U.shape[1]

    def dense(self, admittance: Admittance, margin: float) -> StabilityReport:
        """:func:`dense_least_damped` of one candidate on this model."""
        return dense_least_damped(self.M, self.C, self.K, self._where, admittance, margin)

    @property
    def _where(self) -> np.ndarray | LocationMatrix:
        return self.U if self.location is None else self.location

    def fallback(
        self, admittance: Admittance, margin: float, why: str, n_eval: int = 0
    ) -> StabilityReport:
        """The dense answer when the fast path cannot certify one (``why``), with the
        evaluations ``n_eval`` it spent."""
        rep = dense_least_damped(
            self.M, self.C, self.K, self._where, admittance, margin,
            method="dense-fallback", reason=why,
        )  # fmt: skip
        return StabilityReport(
            rep.pole, rep.stable, rep.method, rep.margin, why, n_evaluations=n_eval
        )

    def dense_rows(
        self,
        admittances: list[Admittance] | RationalBatch,
        split: SplitBatch | list,
        rows: list[int],
        margin: float,
    ) -> list[StabilityReport]:
        """:func:`dense_rows` on this model."""
        return dense_rows(self.M, self.C, self.K, self.U, admittances, split, rows, margin)


def dense_least_damped(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    U: np.ndarray | LocationMatrix,
    admittance: Admittance,
    margin: float = 0.0,
    *,
    method: str = "dense",
    reason: str = "",
) -> StabilityReport:
    """Least-damped pole from the dense eigenvalues of the physical realisation (reference).

    Parameters
    ----------
    M, C, K:
        Base mass (kg), damping (Ns/m) and stiffness (N/m) matrices, n x n.
    U:
        Device locations, n x r (or a :class:`~lmopt.dynamics.location.LocationMatrix`).
    admittance:
        Device admittance ``Y(s)``, Ns/m.
    margin:
        Required decay rate, 1/s: stable means ``max Re(pole) < -margin``.
    method, reason:
        Recorded in the report.
    """
    Um = location_array(U)
    poles = physical_poles(
        np.asarray(M, float), np.asarray(C, float), np.asarray(K, float),
        U if isinstance(U, LocationMatrix) else location_of(Um), admittance,
    )  # fmt: skip
    if poles.size == 0:
        return StabilityReport(complex("nan"), True, method, margin, reason)
    p = upper_half(poles[int(np.argmax(poles.real))])
    return StabilityReport(p, bool(p.real < -margin), method, float(margin), reason)


def dense_least_damped_batch(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    U: np.ndarray | LocationMatrix,
    admittances: list[Admittance] | RationalBatch,
    margin: float = 0.0,
) -> list[StabilityReport]:
    """:func:`dense_least_damped` of many candidates: one stacked eigenvalue call per size.

    ``admittances`` is a list of admittances or a
    :class:`~lmopt.devices.batch.RationalBatch` (element values of one network: split and
    realised for the whole batch at once, no per-candidate polynomial work).
    """
    split = batch_split(admittances)
    return dense_rows(M, C, K, U, admittances, split, list(range(len(admittances))), margin)


def batch_split(admittances: list[Admittance] | RationalBatch) -> SplitBatch | list:
    """The splits of every candidate: a SplitBatch, or a list of AdmittanceSplit."""
    if isinstance(admittances, RationalBatch):
        return admittances.split()
    return [adm.split() for adm in admittances]


def dense_rows(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    U: np.ndarray | LocationMatrix,
    admittances: list[Admittance] | RationalBatch,
    split: SplitBatch | list,
    rows: list[int],
    margin: float,
) -> list[StabilityReport]:
    """Dense least-damped poles of the candidates ``rows`` (reports in that order)."""
    Um = location_array(U)
    loc = location_of(Um)
    M, C, K = (np.asarray(a, float) for a in (M, C, K))
    if isinstance(split, SplitBatch):
        n_states = split.n_states
        b, d, k = split.b_inf, split.d, split.k0
        realise = split.realisation
    else:
        n_states = np.array([sp.n_states for sp in split], dtype=int)
        b = np.array([sp.b_inf for sp in split])
        d = np.array([sp.d for sp in split])
        k = np.array([sp.k0 for sp in split])

        def realise(idx: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            reals = [split[i].realisation() for i in idx]
            q = int(n_states[idx[0]])
            return (
                np.stack([re[0] for re in reals]).reshape(len(idx), q, q),
                np.stack([re[1][:, 0] for re in reals]).reshape(len(idx), q),
                np.stack([re[2][0] for re in reals]).reshape(len(idx), q),
            )

    pos = {i: j for j, i in enumerate(rows)}
    out: list[StabilityReport | None] = [None] * len(rows)
    groups: dict[int, list[int]] = {}
    for i in rows:
        groups.setdefault(int(n_states[i]), []).append(i)
    for idx in groups.values():
        A = physical_matrices(M, C, K, Um, b[idx], d[idx], k[idx], realise(idx))
        if A is None:  # singular mass with the inerters: one at a time, as the reference
            for i in idx:
                adm = admittances[i] if isinstance(admittances, list) else admittances.admittance(i)
                out[pos[i]] = dense_least_damped(M, C, K, loc, adm, margin)
            continue
        ev = np.linalg.eigvals(A)
        top = ev[np.arange(len(idx)), np.argmax(ev.real, axis=1)] if A.shape[1] else None
        for j, i in enumerate(idx):
            if top is None:
                out[pos[i]] = StabilityReport(complex("nan"), True, "dense", float(margin))
                continue
            p = upper_half(top[j])
            out[pos[i]] = StabilityReport(p, bool(p.real < -margin), "dense", float(margin))
    return out  # type: ignore[return-value]


def physical_matrices(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    U: np.ndarray,
    b: np.ndarray,
    d: np.ndarray,
    k: np.ndarray,
    realisation: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> np.ndarray | None:
    """State matrices (G, N, N) of the physical realisation (:mod:`lmopt.dynamics.statespace`,
    ``[x, v, w_1 .. w_r]``) for G candidates with the same number of internal states q, by
    one stacked solve; None when a mass matrix with the inerters is singular.

    ``b``, ``d``, ``k`` (G,): inertance (kg), damping (Ns/m) and static stiffness (N/m) of
    each split; ``realisation`` the stacked ``(A (G, q, q), b (G, q), c (G, q))`` of the
    strictly proper parts."""
    n, r = U.shape
    A1, b1, c1 = realisation
    G, q = A1.shape[0], A1.shape[1]
    N = 2 * n + r * q
    Lm = U @ U.T
    b, d, k = (np.asarray(x, dtype=float)[:, None, None] for x in (b, d, k))
    Mi = np.empty((G, n, 2 * n + r * q))
    plain = b[:, 0, 0] == 0.0  # no inerter at high frequency: the mass matrix is M for all
    try:
        if np.any(plain):
            # M^-1 (K + k Lm) = M^-1 K + k (M^-1 U) U^T: one solve for every such candidate
            X = np.linalg.solve(M, np.concatenate([K, C, U], axis=1))
            XL = X[:, 2 * n :] @ U.T
            kp, dp = k[plain], d[plain]
            Mi[plain, :, :n] = X[None, :, :n] + kp * XL[None]
            Mi[plain, :, n : 2 * n] = X[None, :, n : 2 * n] + dp * XL[None]
            if q:
                XU = X[None, :, 2 * n :, None] * c1[plain][:, None, None, :]
                Mi[plain, :, 2 * n :] = XU.reshape(-1, n, r * q)
        if not np.all(plain):
            o = ~plain
            rhs = [K[None] + k[o] * Lm[None], C[None] + d[o] * Lm[None]]
            if q:
                rhs.append((U[None, :, :, None] * c1[o][:, None, None, :]).reshape(-1, n, r * q))
            Mi[o] = np.linalg.solve(M[None] + b[o] * Lm[None], np.concatenate(rhs, axis=2))
    except np.linalg.LinAlgError:
        return None
    A = np.zeros((G, N, N))
    A[:, :n, n : 2 * n] = np.eye(n)
    A[:, n : 2 * n, :n] = -Mi[:, :, :n]
    A[:, n : 2 * n, n : 2 * n] = -Mi[:, :, n : 2 * n]
    if q:
        A[:, n : 2 * n, 2 * n :] = -Mi[:, :, 2 * n :]
        for i in range(r):
            rows = slice(2 * n + i * q, 2 * n + (i + 1) * q)
            A[:, rows, n : 2 * n] = b1[:, :, None] * U[None, :, i][:, None, :]
            A[:, rows, rows] = A1
    return A
