"""A candidate of several device groups for the stability engine: one ``h`` per column.

With device groups (:mod:`lmopt.devices.group_design`) the candidate's devices are the
columns of ``U = [U_1 .. U_G]`` and group ``g``'s admittance ``Y_g`` acts on its ``r_g``
columns, so ``D(s) = s^2 M0 + s C0 + K0 + s U diag(Y_col(s)) U^T``. Relative to a
reference polynomial part ``b s + d + k/s`` on every column (:mod:`lmopt.dynamics.stability`),

    det D(s) = det D_ref(s) f(s),   f(s) = det(I_r + diag(h_col(s)) G(s)),
    h_col(s) = s (Y_col(s) - Y_ref,poly(s))   (N/m),

and the argument principle counts, right of ``Re s = sigma``,

    #{candidate poles} = W(sigma) + #{lambda_i} + sum_columns #{device poles of the column},

each column carrying its own copy of its group's device poles. :class:`ColumnCandidate`
holds one :class:`~lmopt.dynamics.argument_principle.Candidate` per group and offers what
the engine's components read of a candidate (``h(s)`` per column, the device poles as
counted, the polynomial differences per column); :class:`ColumnCandidateBatch` is its
stacked form (one candidate at a time: grouped designs are not batched).

Internal: the stability engine's API, not part of lmopt's public interface. Units: s and
poles in rad/s, ``h`` in N/m, ``h'`` in Ns/m, ``b`` in kg, ``d`` in Ns/m, ``k`` in N/m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lmopt.devices.group_design import GroupedAdmittance
from lmopt.dynamics.argument_principle import Candidate, candidate_of

__all__ = ["ColumnCandidate", "ColumnCandidateBatch", "column_candidate_of"]


@dataclass(frozen=True, eq=False)
class ColumnCandidate:
    """The candidate of a grouped design relative to one reference on every column.

    ``adm`` the design's :class:`~lmopt.devices.group_design.GroupedAdmittance`, ``parts``
    one :class:`~lmopt.dynamics.argument_principle.Candidate` per group, ``columns`` each
    group's number of devices; ``db``, ``dd``, ``dk`` (r,) the polynomial differences per
    column (kg, Ns/m, N/m); ``device_poles`` every column's device poles (rad/s), each
    group's repeated over its columns.
    """

    adm: GroupedAdmittance
    parts: tuple[Candidate, ...]
    columns: tuple[int, ...]
    db: np.ndarray
    dd: np.ndarray
    dk: np.ndarray
    device_poles: np.ndarray

    @property
    def is_reference(self) -> bool:
        """Whether every group's admittance is the reference (its poles are the modes)."""
        return all(p.is_reference for p in self.parts)

    @property
    def q(self) -> int:
        """Internal states of the whole design (every device's copy)."""
        return sum(p.q * c for p, c in zip(self.parts, self.columns, strict=True))

    @staticmethod
    def stack(cands: list[ColumnCandidate]) -> ColumnCandidateBatch:
        """The candidates stacked for ``h(s)`` (:class:`ColumnCandidateBatch`)."""
        return ColumnCandidateBatch(tuple(cands))

    def counted_device_poles(self, r: int) -> np.ndarray:
        """The device poles as the argument principle counts them: one copy per column
        (``r``, the number of columns, is implied by the groups)."""
        return self.device_poles

    def column_of(self) -> np.ndarray:
        """The group of each column (r,)."""
        return np.repeat(np.arange(len(self.parts)), self.columns)

    def h(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``h_col(s)`` (N/m) and ``h_col'(s)`` (Ns/m) at complex ``s`` (P,): (P, r) each."""
        s = np.asarray(s, dtype=complex).ravel()
        vals = [p.h(s) for p in self.parts]
        col = self.column_of()
        hs = np.stack([np.broadcast_to(v[0], s.shape) for v in vals], axis=1)[:, col]
        hp = np.stack([np.broadcast_to(v[1], s.shape) for v in vals], axis=1)[:, col]
        return hs, hp

    def column_values(self, s: np.ndarray) -> np.ndarray:
        """``Y_col(s)`` (Ns/m) of every column at ``s`` (P,): (P, r)."""
        return self.adm.column_values(np.asarray(s, dtype=complex))


@dataclass(frozen=True, eq=False)
class ColumnCandidateBatch:
    """Grouped candidates for the components' ``cb.h(s, k)``: per point its candidate."""

    cands: tuple[ColumnCandidate, ...]

    def h(self, s: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``h_col(s)`` (N/m) and ``h_col'(s)`` (Ns/m) at points ``s`` of candidates ``k``:
        (P, r) each."""
        s = np.asarray(s, dtype=complex).ravel()
        k = np.asarray(k, dtype=int).ravel()
        r = self.cands[0].db.size
        hs = np.empty((s.size, r), dtype=complex)
        hp = np.empty((s.size, r), dtype=complex)
        for q, cand in enumerate(self.cands):
            sel = k == q
            if np.any(sel):
                hs[sel], hp[sel] = cand.h(s[sel])
        return hs, hp


def column_candidate_of(
    adm: GroupedAdmittance, reference: tuple[float, float, float]
) -> ColumnCandidate:
    """The grouped design ``adm`` relative to the reference polynomial part ``reference =
    (b_inf, d, k0)`` (kg, Ns/m, N/m) on every column."""
    parts = tuple(candidate_of(a, reference) for a in adm.parts)
    cols = tuple(int(c) for c in adm.columns)
    return ColumnCandidate(
        adm,
        parts,
        cols,
        np.repeat([p.db for p in parts], cols).astype(float),
        np.repeat([p.dd for p in parts], cols).astype(float),
        np.repeat([p.dk for p in parts], cols).astype(float),
        np.concatenate(
            [np.tile(p.device_poles, c) for p, c in zip(parts, cols, strict=True)]
            or [np.zeros(0, dtype=complex)]
        ).astype(complex),
    )
