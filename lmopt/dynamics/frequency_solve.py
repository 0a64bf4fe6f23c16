"""The precomputed blocks of the frequency engine on its grid, and the solve per candidate.

:class:`FrequencyBlocks` holds what :class:`lmopt.dynamics.frequency.FrequencyPrecompute`
computes once (the blocks ``G_EB, G_EU, G_UU, G_UB`` of the reference system on the grid,
the bordered near-resonant poles :class:`Border`, the grid and the reference's polynomial
part, and where each output comes from, :class:`OutputPlan`) and the Woodbury solve of one
candidate or a batch of them on it (see :mod:`lmopt.dynamics.frequency` for the method),
with the reference's polynomial part :func:`reference_polynomial`.

Internal: the API shared by the frequency engine's modules, not part of lmopt's public
interface. Units: ``s`` in rad/s, ``Y`` in Ns/m, ``delta`` in N/m.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from lmopt.devices.admittance import Admittance, AdmittanceSplit
from lmopt.dynamics.statespace import OUTPUT_KINDS, Output

__all__ = [
    "DOF_KINDS",
    "Blocks",
    "Border",
    "FrequencyBlocks",
    "OutputPlan",
    "full_blocks_of",
    "plan_outputs",
    "reference_polynomial",
]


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


DOF_KINDS = {"displacement": 0, "velocity": 1, "acceleration": 2}
"""DOF-signal output kinds and the power of ``s`` each carries."""

Blocks = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""(G_EB, G_EU, G_UU, G_UB)."""


@dataclass(frozen=True)
class Border:
    """Bordered near-resonant poles, per frequency: ``L~_E`` (n_f, n_e, J), ``L~_U`` (n_f, r, J),
    ``A_JJ`` (n_f, J, J), ``R_UJ`` (n_f, J, r), ``R_BJ`` (n_f, J, m)."""

    LE: np.ndarray
    LU: np.ndarray
    A: np.ndarray
    RU: np.ndarray
    RB: np.ndarray


@dataclass(frozen=True)
class OutputPlan:
    """Where each output comes from: a DOF-signal row of E or a device column of U."""

    kind: str
    row: int  # row of E (DOF signals) or column of U (devices)


def plan_outputs(
    outputs: Sequence[Output], n: int, r: int
) -> tuple[list[OutputPlan], np.ndarray, np.ndarray]:
    """The plan of each output, the DOF-signal rows ``E`` (n_e, n) and their powers of s."""
    plan: list[OutputPlan] = []
    rows: list[np.ndarray] = []
    powers: list[int] = []
    for out in outputs:
        if out.kind in DOF_KINDS:
            w = np.asarray(out.weights, dtype=float)
            if w.shape != (n,):
                raise ValueError(f"output '{out.name}': weights must have {n} entries")
            plan.append(OutputPlan(out.kind, len(rows)))
            rows.append(w)
            powers.append(DOF_KINDS[out.kind])
        elif out.kind in ("device_deflection", "device_force"):
            if out.device is None or not 0 <= out.device < r:
                raise ValueError(f"output '{out.name}': device {out.device} not in 0..{r - 1}")
            plan.append(OutputPlan(out.kind, int(out.device)))
        else:
            raise ValueError(f"output kind {out.kind!r} is not one of {sorted(OUTPUT_KINDS)}")
    E = np.array(rows, dtype=float).reshape(len(rows), n)
    return plan, E, np.array(powers, dtype=int)


def full_blocks_of(blocks: Blocks, border: Border | None, idx: np.ndarray | None) -> Blocks:
    """``blocks`` with the ``border``'s poles added back, at the frequencies ``idx``."""
    sel = slice(None) if idx is None else np.asarray(idx)
    G_EB, G_EU, G_UU, G_UB = (g[sel] for g in blocks)
    bd = border
    if bd is None:
        return G_EB, G_EU, G_UU, G_UB
    A = bd.A[sel]
    XU = np.linalg.solve(A, bd.RU[sel])
    XB = np.linalg.solve(A, bd.RB[sel])
    LE, LU = bd.LE[sel], bd.LU[sel]
    return G_EB + LE @ XB, G_EU + LE @ XU, G_UU + LU @ XU, G_UB + LU @ XB


@dataclass(frozen=True, eq=False)
class FrequencyBlocks:
    """The blocks of one precompute and what a candidate's solve needs.

    ``s`` (n_f,) the grid (rad/s), ``Y_ref_poly`` (n_f,) the reference's polynomial part on
    it (Ns/m), ``plan`` the outputs' :class:`OutputPlan`, ``n_e`` the DOF-signal rows, ``r``
    devices, ``m`` inputs; ``G_EB`` (n_f, n_e, m), ``G_EU`` (n_f, n_e, r), ``G_UU`` (n_f, r,
    r), ``G_UB`` (n_f, r, m) without the bordered poles, ``border`` those poles (or None) and
    ``border_tol`` the relative distance that bordered them.
    """

    s: np.ndarray
    Y_ref_poly: np.ndarray
    plan: tuple[OutputPlan, ...]
    n_e: int
    r: int
    m: int
    G_EB: np.ndarray
    G_EU: np.ndarray
    G_UU: np.ndarray
    G_UB: np.ndarray
    border: Border | None
    border_tol: float
    eye_r: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "eye_r", np.eye(self.r))

    @property
    def n_f(self) -> int:
        """Frequencies of the grid."""
        return self.s.size

    @property
    def dof_signals_only(self) -> bool:
        """Whether every output is a DOF signal, in the order of the rows of ``E``."""
        return all(p.kind in DOF_KINDS for p in self.plan) and [p.row for p in self.plan] == list(
            range(self.n_e)
        )

    def full(self, idx: np.ndarray | None = None) -> Blocks:
        """``(G_EB, G_EU, G_UU, G_UB)`` including the bordered poles, at ``idx`` (all if
        None)."""
        return full_blocks_of((self.G_EB, self.G_EU, self.G_UU, self.G_UB), self.border, idx)

    def solve(self, dl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Device deflections ``Z`` (n_f, r, m) and DOF-signal outputs ``H_E`` (n_f, n_e, m)
        of one candidate, ``dl = delta(s)`` (n_f,) in N/m."""
        d3 = dl[:, None, None]
        bd = self.border
        if bd is None:
            A = self.eye_r + d3 * self.G_UU
            Zd = np.linalg.solve(A, self.G_UB)  # (n_f, r, m)
            return Zd, self.G_EB - d3 * (self.G_EU @ Zd)
        # bordered: unknowns [z; y_J] with
        # [[I + delta G_UU, -L~_U], [delta R_UJ, A_JJ]] [z; y_J] = [G_UB; R_BJ]
        r = self.r
        top = np.concatenate([self.eye_r + d3 * self.G_UU, -bd.LU], axis=2)
        bot = np.concatenate([d3 * bd.RU, bd.A], axis=2)
        X = np.linalg.solve(
            np.concatenate([top, bot], axis=1), np.concatenate([self.G_UB, bd.RB], axis=1)
        )
        Zd, yJ = X[:, :r], X[:, r:]
        return Zd, self.G_EB - d3 * (self.G_EU @ Zd) + bd.LE @ yJ

    def solve_columns(self, dl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`solve` with one ``delta`` per device column, ``dl`` (n_f, r) in N/m (several
        device groups): the update is ``U diag(dl) U^T``, so ``(I + G_UU diag(dl)) Z = G_UB``
        and ``H_E = G_EB - G_EU diag(dl) Z``, one r x r solve per frequency."""
        right = dl[:, None, :]  # multiplies the columns of G_UU (diag(dl) on the right)
        bd = self.border
        if bd is None:
            Zd = np.linalg.solve(self.eye_r + self.G_UU * right, self.G_UB)
            return Zd, self.G_EB - self.G_EU @ (dl[:, :, None] * Zd)
        r = self.r
        top = np.concatenate([self.eye_r + self.G_UU * right, -bd.LU], axis=2)
        bot = np.concatenate([bd.RU * right, bd.A], axis=2)
        X = np.linalg.solve(
            np.concatenate([top, bot], axis=1), np.concatenate([self.G_UB, bd.RB], axis=1)
        )
        Zd, yJ = X[:, :r], X[:, r:]
        return Zd, self.G_EB - self.G_EU @ (dl[:, :, None] * Zd) + bd.LE @ yJ

    def solve_at(self, dl: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`solve` for a batch: ``dl`` (Q, k) at the frequencies ``idx`` (k,).

        Returns ``Z`` (Q, k, r, m) and ``H_E`` (Q, k, n_e, m).
        """
        d4 = dl[:, :, None, None]
        G_EB, G_EU, G_UU, G_UB = (g[idx] for g in (self.G_EB, self.G_EU, self.G_UU, self.G_UB))
        bd = self.border
        nq = dl.shape[0]
        if bd is None:
            Zd = np.linalg.solve(self.eye_r + d4 * G_UU, np.broadcast_to(G_UB, (nq, *G_UB.shape)))
            return Zd, G_EB - d4 * (G_EU @ Zd)
        r = self.r
        LU, A, RU, RB, LE = bd.LU[idx], bd.A[idx], bd.RU[idx], bd.RB[idx], bd.LE[idx]
        shape = (nq, idx.size)
        top = np.concatenate(
            [self.eye_r + d4 * G_UU, np.broadcast_to(-LU, (*shape, *LU.shape[1:]))], axis=3
        )
        bot = np.concatenate([d4 * RU, np.broadcast_to(A, (*shape, *A.shape[1:]))], axis=3)
        rhs = np.concatenate([G_UB, RB], axis=1)
        X = np.linalg.solve(
            np.concatenate([top, bot], axis=2), np.broadcast_to(rhs, (*shape, *rhs.shape[1:]))
        )
        Zd, yJ = X[:, :, :r], X[:, :, r:]
        return Zd, G_EB - d4 * (G_EU @ Zd) + LE @ yJ
