"""Pieces shared by the matrix readers: numeric conversion, name lists, one-paragraph failures."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import scipy.io
import scipy.sparse

from lmopt.errors import InputError, did_you_mean, shown

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


MATLAB_NUMERIC_CLASSES = frozenset(
    {
        "double",
        "single",
        "logical",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
    }
)


MAX_LISTED = 12


def fail(message: str, file: str | Path | None, key: str | None) -> NoReturn:
    raise InputError(message, file=None if file is None else str(file), key=key)


def listing(names: Sequence[str], limit: int = MAX_LISTED) -> str:
    """``'a', 'b', 'c'`` with at most ``limit`` names shown."""
    shown = ", ".join(repr(n) for n in names[:limit])
    if len(names) > limit:
        shown += f", ... ({len(names) - limit} more)"
    return shown


def short_error(exc: BaseException) -> str:
    """A library exception as a short one-line phrase."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 200 else text[:197] + "..."


def shape_text(shape: tuple[int, ...]) -> str:
    return " x ".join(str(s) for s in shape) if shape else "scalar"


def check_file(path: str | Path, key: str | None) -> tuple[Path, str]:
    """The path and its lower-case extension, after checking the file exists."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in MATRIX_EXTENSIONS:
        what = f"extension {p.suffix!r}" if p.suffix else "no extension"
        fail(
            f"the file has {what}; supported formats are {', '.join(MATRIX_EXTENSIONS)} "
            "(MATLAB .mat v5 to v7.3, NumPy .npz/.npy, and plain-text numeric .csv/.txt/.dat).",
            p,
            key,
        )
    if not p.exists():
        fail("the file does not exist; expected an exported matrix file.", p, key)
    if not p.is_file():
        fail("the path is not a regular file (is it a directory?).", p, key)
    return p, ext


def pick_variable(
    available: Sequence[str], variable: str | None, path: Path, key: str | None
) -> str:
    """The top-level variable to read, checked against those in the file."""
    if variable is None:
        if len(available) == 1:
            return available[0]
        if not available:
            fail("the file holds no variables; expected a numeric matrix.", path, key)
        fail(
            f"the file holds {len(available)} variables ({listing(available)}); "
            "name the one to use.",
            path,
            key,
        )
    if variable in available:
        return variable
    fail(
        f"variable {variable!r} not found; the file holds {listing(available)}."
        + did_you_mean(variable, available),
        path,
        key,
    )


def split_variable(variable: str | None) -> tuple[str | None, list[str]]:
    """``"sys.M"`` -> ``("sys", ["M"])`` (MATLAB struct fields)."""
    if variable is None:
        return None, []
    parts = variable.split(".")
    if any(not p for p in parts):
        return variable, []
    return parts[0], parts[1:]


def describe_variable(variable: str | None) -> str:
    return f"variable {variable!r}" if variable else "the data"


def to_matrix(
    value: Any, label: str, path: str | Path | None, key: str | None, *, complex_note: str = ""
) -> np.ndarray:
    """A numeric array-like as a 2-D float64 C-contiguous array (1-D becomes a column)."""
    if scipy.sparse.issparse(value):
        value = value.toarray()
    arr = np.asarray(value)
    kind = arr.dtype.kind
    if kind == "c":
        note = ""
        if arr.size and not np.any(arr.imag):
            note = " (all imaginary parts are zero: save the real part instead)"
        fail(
            f"{label} holds complex values{note}{complex_note}; expected a real matrix.",
            path,
            key,
        )
    if kind not in "biuf":
        what = {
            "U": "text",
            "S": "text",
            "O": "a cell array / objects",
            "V": "a struct / record",
        }.get(kind, f"data of type {arr.dtype}")
        fail(f"{label} holds {what}; expected a real numeric matrix.", path, key)
    if arr.ndim == 0:
        fail(f"{label} is a scalar; expected a matrix (or a vector).", path, key)
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim > 2:
        fail(
            f"{label} is a {arr.ndim}-D array of shape {shape_text(arr.shape)}; "
            "expected a 2-D matrix.",
            path,
            key,
        )
    if arr.size == 0:
        fail(f"{label} is empty ({shape_text(arr.shape)}); expected a matrix.", path, key)
    return np.ascontiguousarray(arr, dtype=np.float64)


def clean_names(
    names: Iterable[Any], label: str, path: str | Path | None, key: str | None
) -> list[str]:
    out: list[str] = []
    for i, name in enumerate(names, start=1):
        if isinstance(name, bytes | np.bytes_):
            name = bytes(name).decode("utf-8", errors="replace")
        if not isinstance(name, str):
            fail(f"{label}: entry {i} is {shown(name)}, not text; expected names.", path, key)
        name = name.strip()
        if not name:
            fail(f"{label}: name {i} is empty; expected a non-empty name.", path, key)
        out.append(name)
    if not out:
        fail(f"{label} holds no names; expected one name per DOF or input.", path, key)
    return out


def array_names(arr: np.ndarray, label: str, path: Path, key: str | None) -> list[str]:
    if arr.dtype.kind not in "US" and not (
        arr.dtype.kind == "O" and all(isinstance(x, str | bytes) for x in arr.ravel())
    ):
        fail(f"{label} holds {arr.dtype} data, not text; expected an array of names.", path, key)
    if arr.ndim == 0:
        return [arr[()]]
    if sum(d > 1 for d in arr.shape) > 1:
        fail(
            f"{label} is a {shape_text(arr.shape)} array; expected a vector of names.",
            path,
            key,
        )
    return list(arr.ravel())


#: File extensions :func:`read_matrix` and :func:`read_names` understand.
MATRIX_EXTENSIONS: tuple[str, ...] = (".mat", ".npz", ".npy", ".csv", ".txt", ".dat")


TEXT_EXTENSIONS = frozenset({".csv", ".txt", ".dat"})
