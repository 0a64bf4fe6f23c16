"""The exported model: checked mass, damping, stiffness and input matrices.

An :class:`ExportedModel` holds ``M q'' + C q' + K q = B u`` with DOF and input names;
:func:`make_model` checks shapes, finiteness and the mass matrix, naming the file and key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import scipy.io
import scipy.sparse

from lmopt.config.limits import MAX_DOFS, MAX_MODEL_ENTRY
from lmopt.errors import did_you_mean, shown
from lmopt.io.arrays import (
    MAX_LISTED,
    clean_names,
    fail,
    listing,
    shape_text,
    short_error,
    to_matrix,
)

MASS_SYMMETRY_TOL = 1e-9
"""Largest ``max|M - M^T| / max|M|`` accepted for a symmetric mass matrix."""


@dataclass(frozen=True, eq=False, repr=False)
class ExportedModel:
    """A checked linear model ``M q'' + C q' + K q = B u``; build it with :func:`make_model`.

    Attributes
    ----------
    M:
        Mass matrix, ``n x n``, kg (kg m^2 for rotational DOFs). Non-singular.
    C:
        Damping matrix, ``n x n``, Ns/m (Nms/rad for rotational DOFs). Not necessarily
        symmetric (creep forces).
    K:
        Stiffness matrix, ``n x n``, N/m (Nm/rad for rotational DOFs). Not necessarily
        symmetric nor invertible (rigid-body modes).
    B:
        Input matrix, ``n x n_inputs``.
    dof_names, input_names:
        Unique names of the DOFs and of the inputs.
    source:
        Where the model came from (e.g. the file name), for reports.

    Notes
    -----
    All arrays are float64, C-contiguous and read-only. Models compare by identity.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    B: np.ndarray
    dof_names: tuple[str, ...]
    input_names: tuple[str, ...]
    source: str = field(default="")

    @property
    def n(self) -> int:
        """The number of degrees of freedom."""
        return int(self.M.shape[0])

    @property
    def n_inputs(self) -> int:
        """The number of inputs (columns of ``B``)."""
        return int(self.B.shape[1])

    @cached_property
    def dof_index(self) -> dict[str, int]:
        """DOF name -> index (built once: outputs of thousands of weights look names up)."""
        return {name: i for i, name in enumerate(self.dof_names)}

    @cached_property
    def dof_index_lower(self) -> dict[str, int]:
        """Lower-case DOF name -> index."""
        return {name.lower(): i for i, name in enumerate(self.dof_names)}

    def __repr__(self) -> str:
        return f"ExportedModel(n={self.n}, n_inputs={self.n_inputs}, source={self.source!r})"


_MATRIX_ROLES = {"M": "mass matrix", "C": "damping matrix", "K": "stiffness matrix"}


def _first_nonfinite(arr: np.ndarray) -> tuple[int, int, int, float] | None:
    bad = ~np.isfinite(arr)
    count = int(bad.sum())
    if not count:
        return None
    row, col = (int(i) for i in np.argwhere(bad)[0])
    return count, row, col, float(arr[row, col])


def _check_names(
    names: Sequence[str] | None,
    default: str,
    count: int,
    what: str,
    against: str,
    file: str | None,
    key: str,
) -> tuple[str, ...]:
    if names is None:
        return tuple(f"{default}{i}" for i in range(1, count + 1))
    if isinstance(names, str):
        fail(f"the {what} names are one string; expected a list of {count} names.", file, key)
    out = tuple(clean_names(list(names), f"the {what} names", file, key))
    if len(out) != count:
        fail(
            f"{len(out)} {what} names given but {against} has {count}; "
            f"expected exactly one name per {what}.",
            file,
            key,
        )
    seen: dict[str, list[int]] = {}
    for i, name in enumerate(out, start=1):
        seen.setdefault(name, []).append(i)
    dups = {n: pos for n, pos in seen.items() if len(pos) > 1}
    if dups:
        listed = "; ".join(
            f"{shown(n)} at positions {', '.join(map(str, pos))}"
            for n, pos in list(dups.items())[:8]
        )
        fail(f"the {what} names must be unique; duplicated: {listed}.", file, key)
    return out


def make_model(
    M: Any,
    C: Any,
    K: Any,
    B: Any,
    *,
    dof_names: Sequence[str] | None = None,
    input_names: Sequence[str] | None = None,
    source: str = "",
    files: Mapping[str, str | Path | None] | None = None,
    keys: Mapping[str, str] | None = None,
    mass_matrix: str = "symmetric",
) -> ExportedModel:
    """Check exported matrices and build an :class:`ExportedModel`.

    Parameters
    ----------
    M, C, K:
        Mass (kg, kg m^2), damping (Ns/m) and stiffness (N/m) matrices, all ``n x n``.
        C and K need not be symmetric; K may be singular.
    B:
        Input matrix with ``n`` rows; a 1-D ``B`` becomes ``n x 1``.
    dof_names, input_names:
        Unique names; default ``dof1 ... dofn`` and ``u1 ... um``.
    source:
        A description of where the model came from (e.g. the file name).
    mass_matrix:
        ``"symmetric"`` (the default): M must be symmetric, to a relative
        :data:`MASS_SYMMETRY_TOL`, and positive definite, as the kinetic energy of a
        mechanical model is. ``"general"``: M need only be non-singular (an export whose
        coordinates make M non-symmetric, e.g. constraint-eliminated DOFs).
    files, keys:
        Map ``"M"``, ``"C"``, ``"K"``, ``"B"``, ``"dof_names"``, ``"input_names"`` to the file
        and configuration key each came from, so errors name them. Keys default to the
        matrix name (``"M"`` ...).

    Returns
    -------
    ExportedModel
        With float64, C-contiguous, read-only copies of the arrays.

    Raises
    ------
    InputError
        If a matrix is not numeric, not square or of the wrong size, has NaN or inf entries
        (the count and the first, 1-based row / column, are reported), if ``M`` is singular
        (its condition number and any all-zero row / column DOF are reported), or if the
        names do not match the sizes or are not unique.
    """
    files = dict(files or {})
    keys = dict(keys or {})

    def where(role: str) -> tuple[str | None, str]:
        file = files.get(role)
        return (None if file is None else str(file)), keys.get(role, role)

    arrays: dict[str, np.ndarray] = {}
    for role, value in (("M", M), ("C", C), ("K", K), ("B", B)):
        file, key = where(role)
        label = f"the {_MATRIX_ROLES.get(role, 'input matrix')} {role}"
        if value is None:
            fail(f"{label} is missing; expected a numeric matrix.", file, key)
        try:
            arr = to_matrix(value, label, file, key)
        except (TypeError, ValueError) as exc:
            fail(f"{label} is not numeric ({short_error(exc)}); expected a matrix.", file, key)
        if role != "B" and np.ndim(value) == 1 and not scipy.sparse.issparse(value):
            fail(f"{label} is a vector; expected a square matrix.", file, key)
        arrays[role] = arr

    n = arrays["M"].shape[0]
    for role in ("M", "C", "K"):
        arr = arrays[role]
        file, key = where(role)
        label = f"the {_MATRIX_ROLES[role]} {role}"
        if arr.shape[0] != arr.shape[1]:
            fail(f"{label} is {shape_text(arr.shape)}; expected a square matrix.", file, key)
        if arr.shape[0] != n:
            fail(
                f"{label} is {shape_text(arr.shape)} but the mass matrix M is "
                f"{n} x {n}; expected all of M, C and K to be the same size.",
                file,
                key,
            )
    file, key = where("B")
    if arrays["B"].shape[0] != n:
        fail(
            f"the input matrix B has {arrays['B'].shape[0]} rows but the model has {n} DOFs "
            f"(M is {n} x {n}); expected B to be {n} x (number of inputs).",
            file,
            key,
        )

    for role in ("M", "C", "K", "B"):
        bad = _first_nonfinite(arrays[role])
        if bad is not None:
            count, row, col, value = bad
            file, key = where(role)
            what = "NaN" if math.isnan(value) else ("inf" if value > 0 else "-inf")
            fail(
                f"{role} has {count} non-finite entr{'y' if count == 1 else 'ies'} "
                f"(NaN or inf); the first is {what} at row {row + 1}, column {col + 1} "
                "(1-based); expected finite numbers.",
                file,
                key,
            )

    if n > MAX_DOFS:
        file, key = where("M")
        fail(
            f"the model has {n} DOFs, beyond the limit {MAX_DOFS} (dense eigenvalues of "
            f"{2 * n} states); reduce the model before exporting.",
            file,
            key,
        )
    for role in ("M", "C", "K", "B"):
        arr = arrays[role]
        big = np.abs(arr) > MAX_MODEL_ENTRY
        if big.any():
            row, col = (int(i) for i in np.argwhere(big)[0])
            file, key = where(role)
            fail(
                f"{role} has {int(big.sum())} entr{'y' if big.sum() == 1 else 'ies'} beyond "
                f"{MAX_MODEL_ENTRY:g} in magnitude; the first is {float(arr[row, col]):.3g} at "
                f"row {row + 1}, column {col + 1} (1-based). Expected SI values (kg, Ns/m, N/m): "
                "such an entry overflows the state space.",
                file,
                key,
            )

    dfile, dkey = where("dof_names")
    dofs = _check_names(dof_names, "dof", n, "DOF", "the model (M)", dfile, dkey)
    ifile, ikey = where("input_names")
    inputs = _check_names(
        input_names,
        "u",
        arrays["B"].shape[1],
        "input",
        "the input matrix B (columns)",
        ifile,
        ikey,
    )

    _check_mass(arrays["M"], dofs if dof_names is not None else None, *where("M"))
    if mass_matrix == "symmetric":
        _check_mass_spd(arrays["M"], dofs if dof_names is not None else None, *where("M"))
    elif mass_matrix != "general":
        raise ValueError(f"mass_matrix must be 'symmetric' or 'general', got {shown(mass_matrix)}")

    frozen = {}
    for role, arr in arrays.items():
        copy = np.array(arr, dtype=np.float64, order="C", copy=True)
        copy.flags.writeable = False
        frozen[role] = copy
    return ExportedModel(
        M=frozen["M"],
        C=frozen["C"],
        K=frozen["K"],
        B=frozen["B"],
        dof_names=dofs,
        input_names=inputs,
        source=str(source),
    )


def _check_mass(M: np.ndarray, names: tuple[str, ...] | None, file: str | None, key: str) -> None:
    """Raise unless ``M`` is numerically non-singular (reciprocal 2-norm condition number)."""
    n = M.shape[0]
    tol = 1e3 * np.finfo(np.float64).eps * n
    offdiag = M - np.diag(np.diag(M))
    if not offdiag.any():  # diagonal (lumped) mass: singular values are |diagonal|
        s = np.abs(np.diag(M))
    else:
        s = np.linalg.svd(M, compute_uv=False)
    smax, smin = float(s.max()), float(s.min())
    rcond = smin / smax if smax > 0 else 0.0
    if rcond >= tol:
        return
    zero_rows = set(np.flatnonzero(~M.any(axis=1)).tolist())
    zero_cols = set(np.flatnonzero(~M.any(axis=0)).tolist())
    cond = "infinite" if rcond == 0 else f"{1 / rcond:.3g}"
    message = (
        f"the mass matrix M is singular (condition number {cond}; reciprocal {rcond:.3g} "
        f"is below the tolerance {tol:.3g})."
    )
    zero = sorted(zero_rows | zero_cols)
    if zero:
        parts = []
        for i in zero[:MAX_LISTED]:
            which = (
                "row and column"
                if i in zero_rows and i in zero_cols
                else ("row" if i in zero_rows else "column")
            )
            name = f" ({shown(names[i])})" if names is not None else ""
            parts.append(f"DOF {i + 1}{name} has an all-zero {which}")
        more = f" and {len(zero) - MAX_LISTED} more" if len(zero) > MAX_LISTED else ""
        message += " " + "; ".join(parts) + more + ", i.e. no mass or inertia."
    message += (
        " Expected every DOF to carry mass or inertia: remove massless DOFs (e.g. by static "
        "condensation) before exporting."
    )
    fail(message, file, key)


def _check_mass_spd(
    M: np.ndarray, names: tuple[str, ...] | None, file: str | None, key: str
) -> None:
    """Raise unless ``M`` (already non-singular) is symmetric and positive definite."""

    def dof(i: int) -> str:
        return f"DOF {i + 1}" + (f" ({shown(names[i])})" if names is not None else "")

    scale = float(np.max(np.abs(M)))
    asym = np.abs(M - M.T)
    worst = float(asym.max()) / scale
    hint = (
        " If the export is right as it stands, set 'mass_matrix: general' under 'model' "
        "(then M need only be non-singular)."
    )
    if worst > MASS_SYMMETRY_TOL:
        i, j = (int(v) for v in np.unravel_index(int(np.argmax(asym)), asym.shape))
        fail(
            f"the mass matrix M is not symmetric: M[{i + 1},{j + 1}] = {M[i, j]:.6g} but "
            f"M[{j + 1},{i + 1}] = {M[j, i]:.6g} ({dof(i)}, {dof(j)}; relative asymmetry "
            f"{worst:.3g}, tolerance {MASS_SYMMETRY_TOL:g}). Expected a symmetric mass matrix "
            "(the kinetic energy q'^T M q' / 2)." + hint,
            file,
            key,
        )
    sym = 0.5 * (M + M.T)
    w, v = np.linalg.eigh(sym)
    tol = 1e3 * np.finfo(np.float64).eps * M.shape[0] * float(np.max(np.abs(w)))
    if w[0] <= tol:
        main = int(np.argmax(np.abs(v[:, 0])))
        count = int(np.sum(w <= tol))
        fail(
            f"the mass matrix M is not positive definite: its smallest eigenvalue is "
            f"{w[0]:.6g} ({count} eigenvalue{'s' if count > 1 else ''} <= {tol:.3g}; the "
            f"eigenvector is largest at {dof(main)}). Expected every mode to carry positive "
            "mass or inertia: a negative mass gives a model that no damping can stabilise." + hint,
            file,
            key,
        )


def _resolve(
    names: Sequence[str],
    name_or_index: Any,
    what: str,
    file: str | Path | None,
    key: str | None,
) -> int:
    n = len(names)
    if isinstance(name_or_index, bool | np.bool_):
        fail(
            f"{what} reference {shown(name_or_index)} is a boolean; expected a {what} name or a "
            f"1-based index from 1 to {n}.",
            file,
            key,
        )
    if isinstance(name_or_index, int | np.integer):
        index = int(name_or_index)
        if not 1 <= index <= n:
            fail(
                f"{what} index {index} is out of range; expected 1 to {n} (indices are 1-based).",
                file,
                key,
            )
        return index - 1
    if not isinstance(name_or_index, str):
        fail(
            f"{what} reference {shown(name_or_index)} is neither a name nor an integer; expected a "
            f"{what} name or a 1-based index from 1 to {n}.",
            file,
            key,
        )
    text = name_or_index.strip()
    if text in names:
        return list(names).index(text)
    folded = [i for i, nm in enumerate(names) if nm.casefold() == text.casefold()]
    if len(folded) == 1:
        return folded[0]
    if len(folded) > 1:
        fail(
            f"{what} {text!r} matches {listing([names[i] for i in folded])} when case is "
            "ignored; give the exact name.",
            file,
            key,
        )
    if text.isdigit():
        return _resolve(names, int(text), what, file, key)
    fail(
        f"unknown {what} {text!r}."
        + did_you_mean(text, names)
        + f" The model has {n} {what}s: {listing(names)}.",
        file,
        key,
    )


def dof_index(
    model: ExportedModel,
    name_or_index: str | int,
    *,
    file: str | Path | None = None,
    key: str | None = None,
) -> int:
    """The 0-based position of a DOF given by name or by 1-based index.

    Parameters
    ----------
    model:
        The model.
    name_or_index:
        A DOF name (exact match first, then case-insensitive), or a 1-based integer index
        (also accepted as a string of digits when no DOF has that name).
    file, key:
        Where the reference came from, for error messages.

    Returns
    -------
    int
        The 0-based index into ``model.dof_names`` and the rows of ``model.M``.

    Raises
    ------
    InputError
        If the name is unknown (the nearest names are suggested), ambiguous when case is
        ignored, or the index is out of range.
    """
    return _resolve(model.dof_names, name_or_index, "DOF", file, key)


def input_index(
    model: ExportedModel,
    name_or_index: str | int,
    *,
    file: str | Path | None = None,
    key: str | None = None,
) -> int:
    """The 0-based position of an input (column of ``B``) by name or 1-based index.

    See :func:`dof_index`; the same rules apply to ``model.input_names``.
    """
    return _resolve(model.input_names, name_or_index, "input", file, key)
