"""The state space of a design of several device groups, without spurious states.

Each group's admittance is split as ``Y_g(s) = b_g s + d_g + k_g / s + Y_sp,g(s)``
(:meth:`lmopt.devices.admittance.Admittance.split`); the polynomial parts join the
base matrices (``M0 + sum_g b_g L_g``, likewise C and K, ``L_g = U_g U_g^T``) and
each device of group g gets its own copy of group g's realisation of ``Y_sp,g``
driven by its relative velocity ``U_i^T xdot``. States: ``[x, xdot, w_1 .. w_r]``,
as :func:`lmopt.dynamics.statespace.assemble` for one group.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from lmopt.devices.group_design import GroupedAdmittance
from lmopt.dynamics.group_location import GroupedLocation
from lmopt.dynamics.statespace import Output, StateSpace, _output_matrices, _Signals


def assemble_groups(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    B: np.ndarray,
    location: GroupedLocation,
    admittance: GroupedAdmittance,
    outputs: Sequence[Output],
    *,
    input_columns: Sequence[int] | None = None,
) -> StateSpace:
    """The physical realisation of ``M0, C0, K0`` with every group's devices.

    Parameters
    ----------
    M, C, K: base matrices (kg, Ns/m, N/m), n x n, without any group's devices.
    B: inputs, n x m.
    location: the groups' locations (``U``, n x r).
    admittance: the groups' admittances, in the order of ``location.groups``.
    outputs: the outputs; a device output's ``device`` is a column of ``location.U``.
    input_columns: which of the model's inputs the columns of B are.
    """
    U = location.U
    n = U.shape[0]
    m = B.shape[1]
    if tuple(admittance.columns) != location.columns:
        raise ValueError(
            f"the design has groups of {admittance.columns} devices, "
            f"the location {location.columns}"
        )
    splits = [a.split() for a in admittance.parts]
    col_split = [sp for sp, c in zip(splits, admittance.columns, strict=True) for _ in range(c)]
    b = np.array([sp.b_inf for sp in col_split])
    d = np.array([sp.d for sp in col_split])
    k = np.array([sp.k0 for sp in col_split])
    Mp = M + (U * b) @ U.T
    Cp = C + (U * d) @ U.T
    Kp = K + (U * k) @ U.T
    reals = [sp.realisation() for sp in splits]
    col_real = [rl for rl, c in zip(reals, admittance.columns, strict=True) for _ in range(c)]
    qs = [rl[0].shape[0] for rl in col_real]
    offs = np.concatenate([[0], np.cumsum(qs)]).astype(int)
    nq = int(offs[-1])
    N = 2 * n + nq
    Uc = np.zeros((n, nq))
    for i, (_A1, _b1, c1) in enumerate(col_real):
        Uc[:, offs[i] : offs[i + 1]] = U[:, [i]] @ c1
    Mi_rhs = np.linalg.solve(Mp, np.hstack([Kp, Cp, Uc, B]))
    MiK, MiC, MiUc, MiB = np.split(Mi_rhs, [n, 2 * n, 2 * n + nq], axis=1)
    A = np.zeros((N, N))
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n, :n] = -MiK
    A[n : 2 * n, n : 2 * n] = -MiC
    A[n : 2 * n, 2 * n :] = -MiUc
    for i, (A1, b1, _c1) in enumerate(col_real):
        rows = slice(2 * n + offs[i], 2 * n + offs[i + 1])
        A[rows, n : 2 * n] = b1 @ U[:, [i]].T
        A[rows, rows] = A1
    Bss = np.zeros((N, m))
    Bss[n : 2 * n] = MiB
    Px = np.hstack([np.eye(n), np.zeros((n, n + nq))])
    Pv = np.hstack([np.zeros((n, n)), np.eye(n), np.zeros((n, nq))])
    Pa = A[n : 2 * n]
    Da = MiB
    # device force f_i = k_i U_i^T x + d_i U_i^T xdot + b_i U_i^T xddot + c1_i w_i
    Pf = k[:, None] * (U.T @ Px) + d[:, None] * (U.T @ Pv) + b[:, None] * (U.T @ Pa)
    for i, (_A1, _b1, c1) in enumerate(col_real):
        Pf[i, 2 * n + offs[i] : 2 * n + offs[i + 1]] += c1[0]
    Df = b[:, None] * (U.T @ Da)
    Cout, Dout = _output_matrices(_Signals(Px, Pv, Pa, Da, Pf, Df), U, outputs, input_columns)
    return StateSpace(A, Bss, Cout, Dout, realisation="physical")
