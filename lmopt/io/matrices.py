"""Reading exported mass, damping, stiffness and input matrices, and DOF/input names.

Railway multibody packages (VAMPIRE, SIMPACK, ...) export a linearised vehicle as

.. math::  M \\ddot q + C \\dot q + K q = B u

with ``n`` degrees of freedom (DOFs) ``q`` and ``m`` inputs ``u``. This module reads those
matrices from the files users have; :mod:`lmopt.model.exported` checks them and holds them
as an :class:`~lmopt.model.exported.ExportedModel`.

Units (SI, as exported):

* ``M`` mass matrix: kg for translational DOFs, kg m^2 for rotational DOFs;
* ``C`` damping matrix: Ns/m (Nms/rad for rotational DOFs);
* ``K`` stiffness matrix: N/m (Nm/rad for rotational DOFs);
* ``B`` input matrix: maps the inputs to generalised forces (N or Nm per unit of input).

Supported files (chosen by extension, case-insensitive):

* ``.mat``: MATLAB v4/v5/v6/v7 (read with :func:`scipy.io.loadmat`) and v7.3 (HDF5, read with
  h5py). Struct fields are addressed with dots, e.g. ``variable="sys.M"``.
* ``.npz`` (one array per name) and ``.npy`` (one array; the variable name is ignored).
* ``.csv``, ``.txt``, ``.dat``: one numeric matrix per file; comma, semicolon, tab or
  whitespace delimited (detected); ``#`` starts a comment; the variable name is ignored.

Every problem with an input is raised as :class:`lmopt.errors.InputError` naming the file and
the configuration key. This module knows nothing of configuration files or the command line.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lmopt.errors import InputError, shown
from lmopt.io.arrays import (
    MATRIX_EXTENSIONS,
    TEXT_EXTENSIONS,
    array_names,
    check_file,
    clean_names,
    describe_variable,
    fail,
    pick_variable,
    short_error,
    to_matrix,
)
from lmopt.io.matlab import (
    _h5_locate,
    _h5_matrix,
    _h5_names,
    _h5_open,
    _is_hdf5,
    _v5_load,
    _v5_names,
)

__all__ = [
    "MATRIX_EXTENSIONS",
    "read_matrix",
    "read_names",
]

_FORTRAN_FLOAT = re.compile(r"^([+-]?(?:\d+\.?\d*|\.\d+))[dD]([+-]?\d+)$")


# --------------------------------------------------------------------------------------------
# small helpers
# --------------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------------
# MATLAB files
# --------------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------------
# NumPy and text files
# --------------------------------------------------------------------------------------------


def _np_load(path: Path, ext: str, variable: str | None, key: str | None) -> tuple[Any, str]:
    try:
        with path.open("rb") as fh:
            magic = fh.read(6)
    except OSError as exc:
        fail(f"the file could not be read ({exc.strerror or short_error(exc)}).", path, key)
    if not (magic.startswith(b"PK") or magic == b"\x93NUMPY"):
        kind = "a .npz (zip) archive" if ext == ".npz" else "a .npy array file"
        fail(
            f"the file is not a NumPy file; expected {kind}. It is corrupt or mislabelled.",
            path,
            key,
        )
    try:
        loaded = np.load(str(path), allow_pickle=False)
    except ValueError as exc:
        if "pickle" in str(exc):
            fail(
                "the file holds Python objects (pickled data), which are not read for safety; "
                "expected numeric or string arrays.",
                path,
                key,
            )
        fail(f"the file could not be read as a NumPy {ext} file ({short_error(exc)}).", path, key)
    except Exception as exc:
        fail(f"the file could not be read as a NumPy {ext} file ({short_error(exc)}).", path, key)
    if ext == ".npy":
        if not isinstance(loaded, np.ndarray):
            fail("the file is not a NumPy .npy array file.", path, key)
        return loaded, ""
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        fail("the file is not a NumPy .npz archive.", path, key)
    with loaded:
        name = pick_variable(list(loaded.files), variable, path, key)
        try:
            return loaded[name], name
        except ValueError as exc:
            if "pickle" in str(exc):
                fail(
                    f"array {shown(name)} holds Python objects (pickled data), which are not read "
                    "for safety; expected numeric or string arrays.",
                    path,
                    key,
                )
            fail(f"array {shown(name)} could not be read ({short_error(exc)}).", path, key)
        except Exception as exc:
            fail(f"array {shown(name)} could not be read ({short_error(exc)}).", path, key)


def _decode_text(path: Path, key: str | None, expected: str) -> str:
    """The file's text (UTF-8, else Latin-1); unreadable or binary files fail."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        fail(f"the file could not be read ({exc.strerror or short_error(exc)}).", path, key)
    if b"\x00" in raw[:4096]:
        fail(f"the file looks binary; expected {expected} as plain text.", path, key)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def _read_text(path: Path, key: str | None) -> list[tuple[int, str]]:
    """Non-blank, non-comment lines as ``(line_number, text)`` with comments removed."""
    text = _decode_text(path, key, "a numeric matrix")
    lines: list[tuple[int, str]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        line = line.split("#", 1)[0].strip()
        if line:
            lines.append((number, line))
    return lines


def _detect_delimiter(lines: Sequence[tuple[int, str]]) -> str | None:
    """``";"``, ``","`` or ``None`` (whitespace, including tabs)."""
    if any(";" in line for _, line in lines):
        return ";"
    if any("," in line for _, line in lines):
        return ","
    return None


def _split_fields(line: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return line.split()
    fields = [f.strip() for f in line.split(delimiter)]
    if len(fields) > 1 and fields[-1] == "":  # tolerate one trailing delimiter
        fields.pop()
    return fields


def _parse_float(token: str) -> float | None:
    try:
        return float(token)
    except ValueError:
        m = _FORTRAN_FLOAT.match(token)  # Fortran exponent, e.g. 1.5D+03
        return float(f"{m.group(1)}e{m.group(2)}") if m else None


def _text_matrix(path: Path, key: str | None) -> np.ndarray:
    lines = _read_text(path, key)
    if not lines:
        fail("the file holds no numbers (only blank or '#' comment lines).", path, key)
    delimiter = _detect_delimiter(lines)
    # Fast path (C parser); on any failure re-parse in Python to say where and why.
    try:
        with np.errstate(all="ignore"):
            arr = np.loadtxt(
                [line for _, line in lines], delimiter=delimiter, ndmin=2, dtype=np.float64
            )
        return to_matrix(arr, "the matrix", path, key)
    except InputError:
        raise
    except Exception:
        pass
    name = {None: "whitespace", ",": "comma", ";": "semicolon"}[delimiter]
    rows: list[list[float]] = []
    width = 0
    first_line = 0
    for number, line in lines:
        fields = _split_fields(line, delimiter)
        row: list[float] = []
        for col, token in enumerate(fields, start=1):
            value = _parse_float(token)
            if value is None:
                if not token:
                    problem = f"field {col} is empty"
                else:
                    problem = f"field {col} is {shown(token)}, which is not a number"
                    try:
                        complex(token.replace("i", "j"))
                        problem = f"field {col} is the complex value {shown(token)}"
                    except ValueError:
                        pass
                hint = ""
                if delimiter == ";" and re.fullmatch(r"[+-]?\d*,\d+([eE][+-]?\d+)?", token):
                    hint = " Decimal commas are not supported: export with '.' as decimal mark."
                elif not rows:
                    hint = " Mark header lines as comments with '#'."
                fail(
                    f"line {number}: {problem} ({name}-delimited numeric matrix expected).{hint}",
                    path,
                    key,
                )
            row.append(value)
        if not rows:
            width, first_line = len(row), number
        elif len(row) != width:
            fail(
                f"line {number} has {len(row)} values but line {first_line} has {width}; "
                f"expected a rectangular {name}-delimited matrix (ragged rows).",
                path,
                key,
            )
        rows.append(row)
    return to_matrix(np.array(rows, dtype=np.float64), "the matrix", path, key)


def _text_names(path: Path, key: str | None) -> list[str]:
    raw_lines = _read_text_names(path, key)
    if not raw_lines:
        fail("the file holds no names (only blank or '#' comment lines).", path, key)
    delimiter = next((d for d in (";", ",", "\t") if any(d in ln for ln in raw_lines)), ",")
    rows = []
    for fields in csv.reader(raw_lines, delimiter=delimiter, skipinitialspace=True):
        fields = [f.strip() for f in fields]
        while len(fields) > 1 and fields[-1] == "":
            fields.pop()
        rows.append(fields)
    if len(rows) == 1:
        return rows[0]
    if all(len(r) == 1 for r in rows):
        return [r[0] for r in rows]
    widest = max(len(r) for r in rows)
    fail(
        f"the file is a table of {len(rows)} rows and up to {widest} columns; "
        "expected one name per line, or a single delimited row.",
        path,
        key,
    )


def _read_text_names(path: Path, key: str | None) -> list[str]:
    text = _decode_text(path, key, "names")
    return [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.lstrip()[:1] == "#"]


# --------------------------------------------------------------------------------------------
# public readers
# --------------------------------------------------------------------------------------------


def read_matrix(path: str | Path, variable: str | None = None, *, key: str) -> np.ndarray:
    """Read one real numeric matrix from an exported file.

    Parameters
    ----------
    path:
        The file. Its extension picks the format: ``.mat`` (MATLAB v4 to v7.3), ``.npz``,
        ``.npy``, ``.csv``, ``.txt`` or ``.dat`` (plain text, comma / semicolon / tab /
        whitespace delimited, ``#`` comments).
    variable:
        The variable (``.mat``) or array (``.npz``) name; MATLAB struct fields with dots, e.g.
        ``"sys.M"``. ``None`` takes the file's only variable. Ignored for ``.npy`` and text.
    key:
        The configuration key the matrix is for (e.g. ``"model.M"``), used in error messages.

    Returns
    -------
    numpy.ndarray
        A 2-D float64, C-contiguous array in the units of the file (for a model: ``M`` in kg
        or kg m^2, ``C`` in Ns/m, ``K`` in N/m). A 1-D array is returned as an ``n x 1``
        column. MATLAB v7.3 data is transposed back from HDF5's storage order and sparse
        matrices are made dense.

    Raises
    ------
    InputError
        If the file is missing, unreadable or corrupt, has an unsupported extension, lacks
        the variable (the message lists those present and the nearest name), or holds
        non-numeric text, ragged rows, complex values, a scalar, an empty or an N-D array.
    """
    p, ext = check_file(path, key)
    if ext in TEXT_EXTENSIONS:
        return _text_matrix(p, key)
    if ext in (".npz", ".npy"):
        value, name = _np_load(p, ext, variable, key)
        return to_matrix(value, describe_variable(name) if name else "the array", p, key)
    if _is_hdf5(p):
        with _h5_open(p, key) as f:
            obj, where = _h5_locate(f, variable, p, key)
            return _h5_matrix(obj, where, p, key)
    value, where = _v5_load(p, variable, key)
    return to_matrix(value, describe_variable(where), p, key)


def read_names(path: str | Path, variable: str | None = None, *, key: str) -> list[str]:
    """Read DOF or input names.

    Parameters
    ----------
    path:
        A text file (``.txt``, ``.csv``, ``.dat``: one name per line, or a single comma /
        semicolon / tab delimited row; ``#`` lines are comments; CSV quoting is honoured),
        a ``.mat`` file (a char matrix, one name per row, or a cell array of strings, MATLAB
        v5 to v7.3) or a ``.npz`` / ``.npy`` file (a string array).
    variable:
        The variable or array name, as for :func:`read_matrix`.
    key:
        The configuration key (e.g. ``"model.dof_names"``), used in error messages.

    Returns
    -------
    list of str
        The names, stripped of surrounding white space, in file order.

    Raises
    ------
    InputError
        If the file cannot be read, the variable is missing, the data is not text, or a name
        is empty.
    """
    p, ext = check_file(path, key)
    if ext in TEXT_EXTENSIONS:
        return clean_names(_text_names(p, key), "the names", p, key)
    if ext in (".npz", ".npy"):
        value, name = _np_load(p, ext, variable, key)
        label = describe_variable(name) if name else "the array"
        return clean_names(array_names(np.asarray(value), label, p, key), label, p, key)
    if _is_hdf5(p):
        with _h5_open(p, key) as f:
            obj, where = _h5_locate(f, variable, p, key)
            label = describe_variable(where)
            return clean_names(_h5_names(obj, where, f, p, key), label, p, key)
    value, where = _v5_load(p, variable, key)
    label = describe_variable(where)
    return clean_names(_v5_names(value, label, p, key), label, p, key)


# --------------------------------------------------------------------------------------------
# the model
# --------------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------------
# writing MATLAB v7.3
# --------------------------------------------------------------------------------------------
