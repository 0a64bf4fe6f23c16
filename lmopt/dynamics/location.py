"""Location matrices: where the identical devices act on the model.

The Location Matrix method (Lewis et al. 2018, eq. 1) adds ``s Y(s) Lm`` to the
dynamic stiffness of the base model, with ``Lm = U U^T`` symmetric positive
semi-definite (n x n). Column ``U_i`` maps the DOF displacements ``x`` to the
relative displacement across device ``i``: ``delta_i = U_i^T x`` (m), and the
device force ``f_i`` acts on the DOFs as ``U_i f_i`` (N).

Three ways to give it:

* :func:`from_v`: V (n x m), one column per physical device location;
  the devices stay physical, so device forces and deflections are real.
* :func:`from_lm`: Lm itself, decomposed into U U^T by eigenvalues or SVD
  (paper section 3), keeping the r = rank(Lm) columns above a relative
  tolerance. The columns are "fictitious" devices (U = V Q, paper eq. 10):
  device outputs are then not physical.
* :func:`from_devices`: each device as named DOFs and coefficients, e.g.
  ``wheelset1_y - bogie1_y - 1.28 bogie1_yaw``.

Problems raise :class:`~lmopt.errors.InputError` without a file; the
configuration layer adds the file and key.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from lmopt.errors import InputError, did_you_mean

DEFAULT_RANK_TOL = 1e-9
"""Eigenvalues (singular values) of Lm below this fraction of the largest are zero."""

DECOMPOSITIONS = ("eig", "svd")
"""The ways :func:`from_lm` splits Lm into U U^T."""


@dataclass(frozen=True)
class LocationMatrix:
    """``Lm = U U^T`` with U (n x r).

    Attributes
    ----------
    U: n x r, dimensionless (or m/rad, m per DOF unit, for lever arms).
    device_names: one name per column of U.
    physical: True when the columns are physical device locations (V given);
        False for a decomposition of Lm, whose columns are fictitious.
    method: ``"V"``, ``"devices"``, ``"eig"`` or ``"svd"``.
    """

    U: np.ndarray
    device_names: tuple[str, ...]
    physical: bool
    method: str

    @property
    def n(self) -> int:
        return self.U.shape[0]

    @property
    def r(self) -> int:
        """Number of (possibly fictitious) device copies."""
        return self.U.shape[1]

    @property
    def Lm(self) -> np.ndarray:
        """The location matrix U U^T (n x n)."""
        return self.U @ self.U.T


def _finite(a: np.ndarray, what: str) -> None:
    if not np.all(np.isfinite(a)):
        i, j = np.argwhere(~np.isfinite(a))[0]
        raise InputError(
            f"{what} has a non-finite entry (NaN or inf) at row {i + 1}, column {j + 1}; "
            "expected finite numbers"
        )


def from_v(V: np.ndarray, device_names: Sequence[str] | None = None) -> LocationMatrix:
    """Location matrix from V (n x m), one column per physical device."""
    V = np.atleast_2d(np.asarray(V, dtype=float))
    if V.ndim != 2:
        raise InputError(f"V must be a matrix (n x m), got shape {V.shape}")
    _finite(V, "V")
    zero = np.flatnonzero(~np.any(V != 0.0, axis=0))
    if zero.size:
        raise InputError(f"V column {zero[0] + 1} is all zeros: that device acts on no DOF")
    names = _names(device_names, V.shape[1])
    return LocationMatrix(V.copy(), names, physical=True, method="V")


def from_lm(
    Lm: np.ndarray, *, method: str = "eig", rank_tol: float = DEFAULT_RANK_TOL
) -> LocationMatrix:
    """Decompose a symmetric positive semi-definite Lm into U U^T.

    Parameters
    ----------
    Lm: n x n location matrix.
    method: ``"eig"`` (U = U_e sqrt(Sigma)) or ``"svd"`` (U = U_s sqrt(kappa)).
    rank_tol: eigenvalues below ``rank_tol * max|eigenvalue|`` count as zero.

    Raises
    ------
    InputError
        Lm not square, not finite, not symmetric, or with a negative
        eigenvalue beyond the tolerance (the eigenvalue is reported).
    """
    Lm = np.asarray(Lm, dtype=float)
    if Lm.ndim != 2 or Lm.shape[0] != Lm.shape[1]:
        raise InputError(f"Lm must be square (n x n), got shape {Lm.shape}")
    _finite(Lm, "Lm")
    scale = np.max(np.abs(Lm))
    if scale == 0.0:
        raise InputError("Lm is all zeros: the device acts on no DOF")
    asym = np.max(np.abs(Lm - Lm.T))
    if asym > 1e-10 * scale:
        i, j = np.unravel_index(np.argmax(np.abs(Lm - Lm.T)), Lm.shape)
        raise InputError(
            f"Lm is not symmetric (Lm[{i + 1},{j + 1}] = {Lm[i, j]:.6g} but "
            f"Lm[{j + 1},{i + 1}] = {Lm[j, i]:.6g}), so it cannot be written U U^T"
        )
    Ls = 0.5 * (Lm + Lm.T)
    w, Q = np.linalg.eigh(Ls)
    top = np.max(np.abs(w))
    if w[0] < -rank_tol * top:
        raise InputError(
            f"Lm is indefinite: it has eigenvalue {w[0]:.6g} (largest {top:.6g}), so it cannot "
            "be written U U^T; a location matrix must be positive semi-definite"
        )
    if method == "eig":
        keep = w > rank_tol * top
        U = Q[:, keep] * np.sqrt(w[keep])
        U = U[:, ::-1]  # largest first
    elif method == "svd":
        Us, sv, _ = np.linalg.svd(Ls)
        keep = sv > rank_tol * sv[0]
        U = Us[:, keep] * np.sqrt(sv[keep])
    else:
        raise InputError(f"decomposition '{method}' is not one of {', '.join(DECOMPOSITIONS)}")
    names = tuple(f"fictitious{i + 1}" for i in range(U.shape[1]))
    return LocationMatrix(U, names, physical=False, method=method)


def from_devices(
    devices: Sequence[tuple[str, Mapping[str, float]]], dof_names: Sequence[str]
) -> LocationMatrix:
    """Location matrix from devices given as DOF names and coefficients.

    Each device is ``(name, {dof_name: coefficient})``: its deflection is
    ``sum(coefficient * x[dof])``. Unknown DOF names raise InputError with the
    nearest valid names.
    """
    index = {nm: i for i, nm in enumerate(dof_names)}
    lower = {nm.lower(): i for i, nm in enumerate(dof_names)}
    V = np.zeros((len(dof_names), len(devices)))
    for j, (dev, terms) in enumerate(devices):
        if not terms:
            raise InputError(f"device '{dev}' names no DOF")
        for dof, coef in terms.items():
            i = index.get(dof, lower.get(str(dof).lower()))
            if i is None:
                hint = did_you_mean(str(dof), list(dof_names), n=3)
                raise InputError(
                    f"device '{dev}' names unknown DOF '{dof}'; expected a DOF name of the "
                    f"model{hint}"
                )
            V[i, j] += float(coef)
    return from_v(V, [d for d, _ in devices])


def from_difference(
    A_a: np.ndarray, A_b: np.ndarray, value_a: float, value_b: float, *, rank_tol: float = 1e-6
) -> np.ndarray:
    """Lm from two exports that differ only in one device element value.

    ``Lm = (A_b - A_a) / (value_b - value_a)``, where A is K for a spring,
    C for a damper or M for an inerter. Returns Lm; check and decompose it
    with :func:`from_lm`.
    """
    if value_a == value_b:
        raise InputError("the two element values are equal: the difference carries no information")
    return (np.asarray(A_b, float) - np.asarray(A_a, float)) / (value_b - value_a)


def _names(names: Sequence[str] | None, m: int) -> tuple[str, ...]:
    if names is None:
        return tuple(f"device{i + 1}" for i in range(m))
    if len(names) != m:
        raise InputError(
            f"{len(names)} device names given for {m} devices; expected one name per device"
        )
    return tuple(str(n) for n in names)
