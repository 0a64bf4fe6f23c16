"""Recover the location matrix from two exports that differ only in one device element value."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lmopt.dynamics import location as loc_mod
from lmopt.errors import InputError
from lmopt.io.matrices import read_matrix

LOCATE_MATRIX = {"spring": "K", "damper": "C", "inerter": "M"}


def locate(
    file_a: Path,
    file_b: Path,
    value_a: float,
    value_b: float,
    *,
    element: str = "spring",
    variables: dict[str, str] | None = None,
    rank_tol: float = 1e-9,
    method: str = "eig",
) -> dict:
    """Recover Lm = (A_b - A_a) / (value_b - value_a) from two exports and decompose it.

    ``element`` says which matrix carries the change (spring: K, damper: C,
    inerter: M); the other two must be equal in both exports, else the
    exports differ in more than that element and an InputError says so.
    Returns Lm, U, the eigenvalues of Lm, the relative asymmetry and the rank.
    """
    if element not in LOCATE_MATRIX:
        raise InputError(
            f"element '{element}' is not one of spring, damper, inerter", key="--element"
        )
    names = {"M": "M0", "C": "C0", "K": "K0", **(variables or {})}
    mats = {}
    for tag, f in (("a", file_a), ("b", file_b)):
        mats[tag] = {k: read_matrix(f, names[k], key=names[k]) for k in ("M", "C", "K")}
    changed = LOCATE_MATRIX[element]
    for k in ("M", "C", "K"):
        A, B = mats["a"][k], mats["b"][k]
        if A.shape != B.shape or A.shape[0] != A.shape[1]:
            raise InputError(
                f"{names[k]} has shape {A.shape} in one export and {B.shape} in the other; "
                "expected the same square matrix",
                file=str(file_b),
                key=names[k],
            )
        if k != changed:
            diff = np.max(np.abs(B - A))
            scale = max(np.max(np.abs(A)), 1e-300)
            if diff > 1e-9 * scale:
                raise InputError(
                    f"{names[k]} differs between the exports (max |difference| {diff:.3g}, "
                    f"{diff / scale:.2g} of its largest entry), but changing a {element} changes "
                    f"only {names[changed]}: the exports differ in more than that element",
                    file=str(file_b),
                    key=names[k],
                )
    Lm = loc_mod.from_difference(mats["a"][changed], mats["b"][changed], value_a, value_b)
    scale = np.max(np.abs(Lm))
    if scale == 0.0:
        raise InputError(
            f"{names[changed]} is identical in both exports: the element is not in the model",
            file=str(file_b),
            key=names[changed],
        )
    asym = float(np.max(np.abs(Lm - Lm.T)) / scale)
    if asym > 1e-8:
        i, j = np.unravel_index(np.argmax(np.abs(Lm - Lm.T)), Lm.shape)
        raise InputError(
            f"the difference of {names[changed]} divided by the value change is not symmetric "
            f"(relative asymmetry {asym:.2g} at row {i + 1}, column {j + 1}): the exports differ "
            "in more than one device element, or the element is not a two-terminal device",
            file=str(file_b),
            key=names[changed],
        )
    w = np.linalg.eigvalsh(0.5 * (Lm + Lm.T))
    try:
        located = loc_mod.from_lm(Lm, method=method, rank_tol=rank_tol)
    except InputError as exc:
        raise exc.located(file=str(file_b), key=names[changed]) from None
    return {
        "Lm": Lm,
        "U": located.U,
        "rank": located.r,
        "eigenvalues": w[::-1],
        "relative_asymmetry": asym,
        "matrix": names[changed],
    }


def write_location(path: Path, found: dict) -> None:
    """Write ``Lm`` and ``U`` of a :func:`locate` result to ``path``: MATLAB for a ``.mat``
    suffix, else NumPy ``.npz``."""
    if path.suffix == ".mat":
        import scipy.io

        scipy.io.savemat(path, {"Lm": found["Lm"], "U": found["U"]})
    else:
        np.savez(path, Lm=found["Lm"], U=found["U"])
