"""The Location Matrix state space (Lewis et al. 2018, eqs 23-31).

Two realisations of the same input-output system

    (s^2 M0 + s C0 + K0 + s Y(s) U U^T) X(s) = B U_in(s)

are assembled here:

``paper``
    Eq. 31 as published: states ``[xdot, x, int w_1 .. int w_r]`` with one
    realisation ``(A1, b1, c1, d1)`` of ``Y'(s) = Y(s)/s`` per device copy,
    ``M' = M0 + d1 U U^T`` and ``C' = C0 + c1 b1 U U^T``. Because ``Y'`` has a
    pole at ``s = 0`` and a spring adds another, this realisation carries
    eigenvalues at exactly 0 that are not poles of the system (states the
    output never sees). Kept for fidelity to the paper and as a cross-check.

``physical`` (default)
    States ``[x, xdot, w_1 .. w_r]`` using the split
    ``Y(s) = b_inf s + d + k0/s + Y_sp(s)`` of
    :meth:`lmopt.devices.networks.Admittance.split`: ``M' = M0 + b_inf Lm``,
    ``C' = C0 + d Lm``, ``K' = K0 + k0 Lm``, and only the strictly proper
    ``Y_sp`` is realised (``q`` states per device). Its eigenvalues are the
    physical poles: the roots of ``det(s^2 M0 + s C0 + K0 + s Y(s) Lm)``
    (times the device-internal modes of any device no DOF sees). Use it for
    stability checks and Lyapunov-based costs.

Outputs are :class:`Output` objects: linear combinations of DOF displacements
(m), velocities (m/s) or accelerations (m/s^2, with a direct feedthrough
term), device forces (N) and deflections (m), and ``combination`` outputs
``w.x + r.xdot + g.u`` whose rows come from an export (e.g. wheel-rail
creepages). Inputs are the columns of B.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.dynamics.location import LocationMatrix
from lmopt.errors import InputError

if TYPE_CHECKING:
    from lmopt.devices.group_design import GroupedAdmittance
    from lmopt.dynamics.group_location import GroupedLocation

OUTPUT_KINDS: dict[str, str] = {
    "displacement": "m",
    "velocity": "m/s",
    "acceleration": "m/s^2",
    "device_force": "N",
    "device_deflection": "m",
    "combination": "-",
}
"""Output kinds and their units (rotational DOFs: rad, rad/s, rad/s^2)."""


@dataclass(frozen=True)
class Output:
    """One output signal.

    For ``displacement``, ``velocity`` and ``acceleration``: ``weights`` (n,)
    combines the DOFs, e.g. ``y + 9.5 yaw`` for a floor point. For
    ``device_force`` and ``device_deflection``: ``device`` is the column of U.
    For ``combination``: ``weights`` on displacements, ``rates`` on velocities
    (each (n,)) and ``input_weights`` on the model's inputs (all columns of B).
    """

    name: str
    kind: str
    weights: np.ndarray | None = None
    device: int | None = None
    rates: np.ndarray | None = None
    input_weights: np.ndarray | None = None
    unit_label: str = ""

    @property
    def unit(self) -> str:
        return self.unit_label or OUTPUT_KINDS[self.kind]

    def input_terms(self, input_columns: Sequence[int] | None, m: int) -> np.ndarray:
        """The direct input weights of a combination output for the given B columns."""
        if self.input_weights is None:
            return np.zeros(m)
        g = np.asarray(self.input_weights, dtype=float)
        return g if input_columns is None else g[list(input_columns)]


@dataclass(frozen=True)
class StateSpace:
    """``xdot = A x + B u``, ``y = C x + D u`` (time in s, frequencies in rad/s)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    realisation: str = "physical"

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    def poles(self) -> np.ndarray:
        """Eigenvalues of A (rad/s), sorted by real part, least damped last."""
        lam = np.linalg.eigvals(self.A)
        return lam[np.lexsort((lam.imag, lam.real))]

    def frequency_response(self, s: np.ndarray) -> np.ndarray:
        """``C (sI - A)^-1 B + D`` at complex ``s`` (rad/s): shape (len(s), n_out, n_in)."""
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        eye = np.eye(self.n_states)
        out = np.empty((s.size, self.C.shape[0], self.B.shape[1]), dtype=complex)
        for k, sk in enumerate(s):
            out[k] = self.C @ np.linalg.solve(sk * eye - self.A, self.B) + self.D
        return out


@dataclass(frozen=True)
class _Signals:
    """Maps from the state and input to the physical signals of a realisation.

    x = Px z, xdot = Pv z, xddot = Pa z + Da u, device forces = Pf z + Df u.
    """

    Px: np.ndarray
    Pv: np.ndarray
    Pa: np.ndarray
    Da: np.ndarray
    Pf: np.ndarray
    Df: np.ndarray


def _output_matrices(
    sig: _Signals, U: np.ndarray, outputs: Sequence[Output], input_columns=None
) -> tuple[np.ndarray, np.ndarray]:
    rows_c, rows_d = [], []
    m = sig.Da.shape[1]
    for out in outputs:
        if out.kind in ("displacement", "velocity", "acceleration"):
            w = np.asarray(out.weights, dtype=float)
            if out.kind == "displacement":
                rows_c.append(w @ sig.Px)
                rows_d.append(np.zeros(m))
            elif out.kind == "velocity":
                rows_c.append(w @ sig.Pv)
                rows_d.append(np.zeros(m))
            else:
                rows_c.append(w @ sig.Pa)
                rows_d.append(w @ sig.Da)
        elif out.kind == "device_force":
            rows_c.append(sig.Pf[out.device])
            rows_d.append(sig.Df[out.device])
        elif out.kind == "device_deflection":
            rows_c.append(U[:, out.device] @ sig.Px)
            rows_d.append(np.zeros(m))
        elif out.kind == "combination":
            row = np.zeros(sig.Px.shape[1])
            if out.weights is not None:
                row += np.asarray(out.weights, float) @ sig.Px
            if out.rates is not None:
                row += np.asarray(out.rates, float) @ sig.Pv
            rows_c.append(row)
            rows_d.append(out.input_terms(input_columns, m))
        else:
            raise InputError(f"output kind '{out.kind}' is not one of {sorted(OUTPUT_KINDS)}")
    N = sig.Px.shape[1]
    C = np.array(rows_c).reshape(len(outputs), N)
    D = np.array(rows_d).reshape(len(outputs), m)
    return C, D


def check_outputs(outputs: Sequence[Output], n: int, location: LocationMatrix) -> None:
    """Raise InputError for an output that does not fit the model and location."""
    for out in outputs:
        if out.kind not in OUTPUT_KINDS:
            raise InputError(
                f"output '{out.name}': kind '{out.kind}' is not one of {sorted(OUTPUT_KINDS)}"
            )
        if out.kind.startswith("device_"):
            if out.device is None or not 0 <= out.device < location.r:
                raise InputError(
                    f"output '{out.name}': device {out.device} does not exist "
                    f"(there are {location.r})"
                )
            per_device = getattr(location, "device_physical", None)  # device groups
            if not (location.physical if per_device is None else per_device(out.device)):
                raise InputError(
                    f"output '{out.name}': device outputs need physical device locations (V or "
                    "devices); a decomposed Lm gives only fictitious devices"
                )
        elif out.kind == "combination":
            for arr, what in ((out.weights, "displacement"), (out.rates, "velocity")):
                if arr is not None and np.shape(arr) != (n,):
                    raise InputError(
                        f"output '{out.name}': its {what} row has {np.size(arr)} entries; "
                        f"expected one per DOF ({n})"
                    )
        elif out.weights is None or np.shape(out.weights) != (n,):
            raise InputError(f"output '{out.name}': weights must have one entry per DOF ({n})")


def assemble(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    B: np.ndarray,
    location: LocationMatrix,
    admittance: Admittance,
    outputs: Sequence[Output],
    *,
    realisation: str = "physical",
    input_columns: Sequence[int] | None = None,
) -> StateSpace:
    """Assemble the Location Matrix state space for r identical devices.

    Parameters
    ----------
    M, C, K: base mass (kg), damping (Ns/m) and stiffness (N/m) matrices, n x n,
        without the device; need not be symmetric; K may be singular.
    B: input matrix, n x m.
    location: where the devices act (U, n x r).
    admittance: the device admittance Y(s) (Ns/m).
    outputs: the outputs, rows of C and D.
    realisation: ``"physical"`` (no spurious states) or ``"paper"`` (eq. 31).
    input_columns: which of the model's inputs the columns of B are (for the
        input terms of ``combination`` outputs); default: all, in order.
    """
    if not isinstance(admittance, Admittance):  # several device groups
        if realisation != "physical":
            raise InputError("a design of several device groups has the physical realisation only")
        return _assemble_groups(
            M, C, K, B, location, admittance, outputs, input_columns=input_columns
        )
    if realisation == "physical":
        return _assemble_physical(M, C, K, B, location.U, admittance, outputs, input_columns)
    if realisation == "paper":
        return _assemble_paper(M, C, K, B, location.U, admittance, outputs, input_columns)
    raise InputError(f"realisation '{realisation}' is not one of physical, paper")


def _assemble_physical(M, C, K, B, U, adm: Admittance, outputs, cols=None) -> StateSpace:
    n, r = U.shape
    m = B.shape[1]
    sp = adm.split()
    Lm = U @ U.T
    Mp = M + sp.b_inf * Lm
    Cp = C + sp.d * Lm
    Kp = K + sp.k0 * Lm
    A1, b1, c1 = sp.realisation()
    q = A1.shape[0]
    N = 2 * n + r * q
    Uc = np.hstack([U[:, [i]] @ c1 for i in range(r)]) if q else np.zeros((n, 0))
    Mi_rhs = np.linalg.solve(Mp, np.hstack([Kp, Cp, Uc, B]))
    MiK, MiC, MiUc, MiB = np.split(Mi_rhs, [n, 2 * n, 2 * n + r * q], axis=1)
    A = np.zeros((N, N))
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n, :n] = -MiK
    A[n : 2 * n, n : 2 * n] = -MiC
    A[n : 2 * n, 2 * n :] = -MiUc
    for i in range(r):
        rows = slice(2 * n + i * q, 2 * n + (i + 1) * q)
        A[rows, n : 2 * n] = b1 @ U[:, [i]].T
        A[rows, rows] = A1
    Bss = np.zeros((N, m))
    Bss[n : 2 * n] = MiB
    Px = np.hstack([np.eye(n), np.zeros((n, n + r * q))])
    Pv = np.hstack([np.zeros((n, n)), np.eye(n), np.zeros((n, r * q))])
    Pa = A[n : 2 * n]
    Da = MiB
    # device force f_i = k0 U_i^T x + d U_i^T xdot + b_inf U_i^T xddot + c1 w_i
    Pf = sp.k0 * U.T @ Px + sp.d * U.T @ Pv + sp.b_inf * U.T @ Pa
    for i in range(r):
        Pf[i, 2 * n + i * q : 2 * n + (i + 1) * q] += c1[0]
    Df = sp.b_inf * U.T @ Da
    Cout, Dout = _output_matrices(_Signals(Px, Pv, Pa, Da, Pf, Df), U, outputs, cols)
    return StateSpace(A, Bss, Cout, Dout, realisation="physical")


def paper_realisation(adm: Admittance) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Controllable canonical realisation of ``Y'(s) = Y(s)/s`` (paper eqs 4-9).

    Returns ``(A1, b1, c1, d1)`` with ``Y'(s) = c1 (sI - A1)^-1 b1 + d1``;
    ``d1`` is the inertance at high frequency (kg). Eq. 8 writes ``beta``
    where ``beta_0`` is meant.
    """
    yp = adm.over_s()
    num, den = yp.num, yp.den
    p = den.size - 1
    if num.size > den.size:
        raise ValueError("Y(s)/s is improper: the network is not passive")
    beta = np.concatenate([np.zeros(p + 1 - num.size), num])  # beta_0 .. beta_p
    alpha = den  # monic: 1, alpha_1 .. alpha_p
    A1 = np.zeros((p, p))
    if p:
        A1[:-1, 1:] = np.eye(p - 1)
        A1[-1, :] = -alpha[:0:-1]
    b1 = np.zeros((p, 1))
    if p:
        b1[-1, 0] = 1.0
    d1 = float(beta[0])
    c1 = (beta[:0:-1] - alpha[:0:-1] * d1).reshape(1, p)
    return A1, b1, c1, d1


def _assemble_paper(M, C, K, B, U, adm: Admittance, outputs, cols=None) -> StateSpace:
    n, r = U.shape
    m = B.shape[1]
    A1, b1, c1, d1 = paper_realisation(adm)
    p = A1.shape[0]
    Lm = U @ U.T
    c1b1 = float((c1 @ b1).item()) if p else 0.0
    Mp = M + d1 * Lm  # eq. 23
    Cp = C + c1b1 * Lm  # eq. 24
    c1A1 = c1 @ A1 if p else np.zeros((1, 0))
    UcA = np.hstack([U[:, [i]] @ c1A1 for i in range(r)]) if p else np.zeros((n, 0))
    Mi = np.linalg.solve(Mp, np.hstack([Cp, K, UcA, B]))
    MiC, MiK, MiUcA, MiB = np.split(Mi, [n, 2 * n, 2 * n + r * p], axis=1)
    N = 2 * n + r * p
    A = np.zeros((N, N))  # eq. 31, states [xdot, x, int w_1 .. int w_r]
    A[:n, :n] = -MiC
    A[:n, n : 2 * n] = -MiK
    A[:n, 2 * n :] = -MiUcA
    A[n : 2 * n, :n] = np.eye(n)
    for i in range(r):
        rows = slice(2 * n + i * p, 2 * n + (i + 1) * p)
        A[rows, :n] = b1 @ U[:, [i]].T
        A[rows, rows] = A1
    Bss = np.zeros((N, m))
    Bss[:n] = MiB  # eq. 32
    Pv = np.hstack([np.eye(n), np.zeros((n, n + r * p))])
    Px = np.hstack([np.zeros((n, n)), np.eye(n), np.zeros((n, r * p))])
    Pa = A[:n]
    Da = MiB
    # f_i = c1 w_i + d1 U_i^T xddot, with w_i = A1 W_i + b1 U_i^T xdot
    Pf = c1b1 * U.T @ Pv + d1 * U.T @ Pa
    for i in range(r):
        Pf[i, 2 * n + i * p : 2 * n + (i + 1) * p] += c1A1[0]
    Df = d1 * U.T @ Da
    Cout, Dout = _output_matrices(_Signals(Px, Pv, Pa, Da, Pf, Df), U, outputs, cols)
    return StateSpace(A, Bss, Cout, Dout, realisation="paper")


# Several device groups: each group's split ``Y_g(s) = b_g s + d_g + k_g / s + Y_sp,g(s)``
# joins the base matrices on its own ``U_g`` (``M0 + sum_g b_g U_g U_g^T``, likewise C and
# K), and each device of group g gets its own copy of group g's realisation of ``Y_sp,g``
# driven by its relative velocity ``U_i^T xdot``; states ``[x, xdot, w_1 .. w_r]``.


def _assemble_groups(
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


def physical_poles(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    location: LocationMatrix,
    admittance: Admittance,
) -> np.ndarray:
    """Poles of the system with the devices (rad/s), from the physical realisation."""
    n = M.shape[0]
    if not isinstance(admittance, Admittance):  # several device groups
        return assemble(M, C, K, np.zeros((n, 1)), location, admittance, []).poles()
    ss = _assemble_physical(M, C, K, np.zeros((n, 1)), location.U, admittance, [])
    return ss.poles()


RIGID_BODY_TOL = 1e-7
"""A pole is at the origin (a rigid-body pole) when ``|p| <= RIGID_BODY_TOL * max(1, max|p|)``."""


def without_rigid_body(poles: np.ndarray, count: int) -> np.ndarray:
    """``poles`` less at most ``count`` of them at the origin (rigid-body motion).

    Parameters
    ----------
    poles:
        Poles (rad/s), shape ``(N,)``.
    count:
        How many poles at the origin the model legitimately has: 2 for each free,
        undamped DOF (``M q'' = 0``), 1 for a free DOF with damping.

    Returns
    -------
    numpy.ndarray
        The poles kept for the stability test: only poles within
        :data:`RIGID_BODY_TOL` of the origin are removed, nearest first, so a pole
        that a device moves away from the origin is always tested.
    """
    poles = np.asarray(poles)
    if count <= 0 or poles.size == 0:
        return poles
    mag = np.abs(poles)
    near = at_origin(poles)
    order = np.argsort(mag, kind="stable")
    drop = [i for i in order[:count] if near[i]]
    return np.delete(poles, drop)


def at_origin(poles: np.ndarray) -> np.ndarray:
    """Which poles are at the origin to rounding (``|p| <= RIGID_BODY_TOL * max(1, max|p|)``).

    A double pole at 0 computes as ``±1e-15 ± 1e-7 j``: its margin is rounding, so such a
    pole fails the stability test (it is not in the open left half-plane) unless declared.
    """
    poles = np.asarray(poles)
    if poles.size == 0:
        return np.zeros(0, dtype=bool)
    mag = np.abs(poles)
    return mag <= RIGID_BODY_TOL * max(1.0, float(np.max(mag)))


def stability_margin(poles: np.ndarray) -> float:
    """``-max Re(pole)`` in 1/s: positive when every pole is in the open left half-plane."""
    return float(-np.max(poles.real)) if poles.size else float("inf")


def least_damped(poles: np.ndarray) -> tuple[complex, float]:
    """The pole with the largest real part and the smallest damping ratio of all poles.

    Damping ratio ``zeta = -Re(p)/|p|`` (1 for a pole at 0 that is absent).
    """
    if poles.size == 0:
        return complex("nan"), 1.0
    p = poles[np.argmax(poles.real)]
    mag = np.abs(poles)
    zeta = np.where(mag > 0, -poles.real / np.where(mag > 0, mag, 1.0), 0.0)
    return complex(p), float(np.min(zeta))
