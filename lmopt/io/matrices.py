"""Exported mass, damping, stiffness and input matrices.

Railway multibody packages (VAMPIRE, SIMPACK, ...) export a linearised vehicle as

.. math::  M \\ddot q + C \\dot q + K q = B u

with ``n`` degrees of freedom (DOFs) ``q`` and ``m`` inputs ``u``. This module reads those
matrices from the files users have, checks them, and holds them as an :class:`ExportedModel`.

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
import math
import re
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import h5py
import numpy as np
import scipy.io
import scipy.sparse

from lmopt.errors import InputError, did_you_mean

__all__ = [
    "MATRIX_EXTENSIONS",
    "ExportedModel",
    "dof_index",
    "input_index",
    "make_model",
    "read_matrix",
    "read_names",
    "write_mat73",
]

#: File extensions :func:`read_matrix` and :func:`read_names` understand.
MATRIX_EXTENSIONS: tuple[str, ...] = (".mat", ".npz", ".npy", ".csv", ".txt", ".dat")
_TEXT_EXTENSIONS = frozenset({".csv", ".txt", ".dat"})
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
_MATLAB_NUMERIC_CLASSES = frozenset(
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
_FORTRAN_FLOAT = re.compile(r"^([+-]?(?:\d+\.?\d*|\.\d+))[dD]([+-]?\d+)$")
_MAX_LISTED = 12


# --------------------------------------------------------------------------------------------
# small helpers
# --------------------------------------------------------------------------------------------


def _fail(message: str, file: str | Path | None, key: str | None) -> NoReturn:
    raise InputError(message, file=None if file is None else str(file), key=key)


def _listing(names: Sequence[str], limit: int = _MAX_LISTED) -> str:
    """``'a', 'b', 'c'`` with at most ``limit`` names shown."""
    shown = ", ".join(repr(n) for n in names[:limit])
    if len(names) > limit:
        shown += f", ... ({len(names) - limit} more)"
    return shown


def _short(exc: BaseException) -> str:
    """A library exception as a short one-line phrase."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 200 else text[:197] + "..."


def _shape_text(shape: tuple[int, ...]) -> str:
    return " x ".join(str(s) for s in shape) if shape else "scalar"


def _check_file(path: str | Path, key: str | None) -> tuple[Path, str]:
    """The path and its lower-case extension, after checking the file exists."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in MATRIX_EXTENSIONS:
        what = f"extension {p.suffix!r}" if p.suffix else "no extension"
        _fail(
            f"the file has {what}; supported formats are {', '.join(MATRIX_EXTENSIONS)} "
            "(MATLAB .mat v5 to v7.3, NumPy .npz/.npy, and plain-text numeric .csv/.txt/.dat).",
            p,
            key,
        )
    if not p.exists():
        _fail("the file does not exist; expected an exported matrix file.", p, key)
    if not p.is_file():
        _fail("the path is not a regular file (is it a directory?).", p, key)
    return p, ext


def _pick_variable(
    available: Sequence[str], variable: str | None, path: Path, key: str | None
) -> str:
    """The top-level variable to read, checked against those in the file."""
    if variable is None:
        if len(available) == 1:
            return available[0]
        if not available:
            _fail("the file holds no variables; expected a numeric matrix.", path, key)
        _fail(
            f"the file holds {len(available)} variables ({_listing(available)}); "
            "name the one to use.",
            path,
            key,
        )
    if variable in available:
        return variable
    _fail(
        f"variable {variable!r} not found; the file holds {_listing(available)}."
        + did_you_mean(variable, available),
        path,
        key,
    )


def _split_variable(variable: str | None) -> tuple[str | None, list[str]]:
    """``"sys.M"`` -> ``("sys", ["M"])`` (MATLAB struct fields)."""
    if variable is None:
        return None, []
    parts = variable.split(".")
    if any(not p for p in parts):
        return variable, []
    return parts[0], parts[1:]


def _describe(variable: str | None) -> str:
    return f"variable {variable!r}" if variable else "the data"


def _to_matrix(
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
        _fail(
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
        _fail(f"{label} holds {what}; expected a real numeric matrix.", path, key)
    if arr.ndim == 0:
        _fail(f"{label} is a scalar; expected a matrix (or a vector).", path, key)
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim > 2:
        _fail(
            f"{label} is a {arr.ndim}-D array of shape {_shape_text(arr.shape)}; "
            "expected a 2-D matrix.",
            path,
            key,
        )
    if arr.size == 0:
        _fail(f"{label} is empty ({_shape_text(arr.shape)}); expected a matrix.", path, key)
    return np.ascontiguousarray(arr, dtype=np.float64)


def _clean_names(
    names: Iterable[Any], label: str, path: str | Path | None, key: str | None
) -> list[str]:
    out: list[str] = []
    for i, name in enumerate(names, start=1):
        if isinstance(name, bytes | np.bytes_):
            name = bytes(name).decode("utf-8", errors="replace")
        if not isinstance(name, str):
            _fail(f"{label}: entry {i} is {name!r}, not text; expected names.", path, key)
        name = name.strip()
        if not name:
            _fail(f"{label}: name {i} is empty; expected a non-empty name.", path, key)
        out.append(name)
    if not out:
        _fail(f"{label} holds no names; expected one name per DOF or input.", path, key)
    return out


# --------------------------------------------------------------------------------------------
# MATLAB files
# --------------------------------------------------------------------------------------------


def _is_hdf5(path: Path) -> bool:
    try:
        with path.open("rb") as fh:
            head = fh.read(520)
    except OSError:
        return False
    if head[:8] == _HDF5_SIGNATURE or head[512:520] == _HDF5_SIGNATURE:
        return True
    try:
        return bool(h5py.is_hdf5(str(path)))
    except Exception:
        return False


def _v5_load(path: Path, variable: str | None, key: str | None) -> tuple[Any, str]:
    """Load one variable (navigating struct fields) from a MATLAB v4-v7 file."""
    top, fields = _split_variable(variable)
    try:
        available = [entry[0] for entry in scipy.io.whosmat(str(path))]
    except NotImplementedError:
        _fail(
            "the file says it is a MATLAB v7.3 file but holds no HDF5 data; "
            "it is corrupt or truncated.",
            path,
            key,
        )
    except Exception as exc:
        _fail(f"the file could not be read as a MATLAB .mat file ({_short(exc)}).", path, key)
    name = _pick_variable(available, top, path, key)
    try:
        value = scipy.io.loadmat(str(path), variable_names=[name], squeeze_me=False)[name]
    except Exception as exc:
        _fail(
            f"variable {name!r} could not be read from the MATLAB file ({_short(exc)}).",
            path,
            key,
        )
    where = name
    for f in fields:
        names = getattr(getattr(value, "dtype", None), "names", None)
        if not names:
            _fail(f"{where!r} is not a struct, so it has no field {f!r}.", path, key)
        if value.size != 1:
            _fail(
                f"{where!r} is a struct array of size {_shape_text(value.shape)}; "
                "expected a single struct.",
                path,
                key,
            )
        if f not in names:
            _fail(
                f"struct {where!r} has no field {f!r}; its fields are {_listing(names)}."
                + did_you_mean(f, names),
                path,
                key,
            )
        value = value.flat[0][f]
        where = f"{where}.{f}"
    return value, where


def _v5_names(value: Any, label: str, path: Path, key: str | None) -> list[str]:
    """Names from a loadmat char array or cell array of strings."""
    if isinstance(value, str):
        return [value]
    arr = np.asarray(value)
    if arr.dtype.kind in "US":
        if arr.ndim == 0:
            return [str(arr[()])]
        if arr.ndim == 1:  # char matrix: one string per row
            return [str(s) for s in arr]
        _fail(f"{label} is a {arr.ndim}-D char array; expected a char matrix.", path, key)
    if arr.dtype.kind == "O":
        if sum(d > 1 for d in arr.shape) > 1:
            _fail(
                f"{label} is a {_shape_text(arr.shape)} cell array; expected a vector of strings.",
                path,
                key,
            )
        out: list[str] = []
        for i, item in enumerate(arr.ravel(order="F"), start=1):
            a = np.asarray(item)
            if a.dtype.kind not in "US":
                _fail(f"{label}: cell {i} is not a string; expected text.", path, key)
            if a.size == 0:
                out.append("")
            elif a.size == 1:
                out.append(str(a.ravel()[0]))
            else:
                _fail(f"{label}: cell {i} holds several rows of text; expected one.", path, key)
        return out
    _fail(
        f"{label} holds {'numbers' if arr.dtype.kind in 'biufc' else 'non-text data'}; "
        "expected a char array or a cell array of strings.",
        path,
        key,
    )


def _h5_class(obj: Any) -> str | None:
    value = obj.attrs.get("MATLAB_class")
    if value is None:
        return None
    if isinstance(value, np.ndarray):
        value = value.ravel()[0] if value.size else b""
    if isinstance(value, bytes | np.bytes_):
        return bytes(value).decode("ascii", errors="replace")
    return str(value)


def _h5_is_empty(obj: Any) -> bool:
    flag = obj.attrs.get("MATLAB_empty")
    return flag is not None and bool(np.any(flag))


def _h5_open(path: Path, key: str | None) -> h5py.File:
    try:
        return h5py.File(str(path), "r")
    except Exception as exc:
        _fail(f"the MATLAB v7.3 (HDF5) file could not be opened ({_short(exc)}).", path, key)


def _h5_locate(f: h5py.File, variable: str | None, path: Path, key: str | None) -> tuple[Any, str]:
    top, fields = _split_variable(variable)
    available = [k for k in f if not k.startswith("#")]
    name = _pick_variable(available, top, path, key)
    obj = f[name]
    where = name
    for fld in fields:
        if not isinstance(obj, h5py.Group) or _h5_class(obj) not in (None, "struct"):
            _fail(f"{where!r} is not a struct, so it has no field {fld!r}.", path, key)
        members = [k for k in obj if not k.startswith("#")]
        if fld not in members:
            _fail(
                f"struct {where!r} has no field {fld!r}; its fields are {_listing(members)}."
                + did_you_mean(fld, members),
                path,
                key,
            )
        obj = obj[fld]
        where = f"{where}.{fld}"
    return obj, where


def _h5_matrix(obj: Any, where: str, path: Path, key: str | None) -> np.ndarray:
    label = f"variable {where!r}"
    cls = _h5_class(obj)
    if isinstance(obj, h5py.Group):
        if "MATLAB_sparse" in obj.attrs:
            nrows = int(np.asarray(obj.attrs["MATLAB_sparse"]).ravel()[0])
            if "jc" not in obj:
                _fail(f"{label} is a sparse matrix without its 'jc' dataset.", path, key)
            jc = np.asarray(obj["jc"][()], dtype=np.int64).ravel()
            ncols = jc.size - 1
            if "data" in obj:
                data = np.asarray(obj["data"][()])
                if data.dtype.names and {"real", "imag"} <= set(data.dtype.names):
                    _fail(f"{label} holds complex values; expected a real matrix.", path, key)
                ir = np.asarray(obj["ir"][()], dtype=np.int64).ravel()
                data = data.ravel().astype(np.float64)
            else:  # all-zero sparse matrix: MATLAB stores only jc
                data, ir = np.zeros(0), np.zeros(0, dtype=np.int64)
            try:
                mat = scipy.sparse.csc_matrix((data, ir, jc), shape=(nrows, ncols))
            except Exception as exc:
                _fail(f"{label} is a corrupt sparse matrix ({_short(exc)}).", path, key)
            return _to_matrix(mat, label, path, key)
        what = "a struct" if cls in (None, "struct") else f"a MATLAB {cls!r} object"
        _fail(f"{label} is {what}; expected a numeric matrix.", path, key)
    if cls is not None and cls not in _MATLAB_NUMERIC_CLASSES:
        what = {"char": "text", "cell": "a cell array"}.get(cls, f"a MATLAB {cls!r} object")
        _fail(f"{label} holds {what}; expected a real numeric matrix.", path, key)
    if _h5_is_empty(obj):
        _fail(f"{label} is empty; expected a matrix.", path, key)
    try:
        data = obj[()]
    except Exception as exc:
        _fail(f"{label} could not be read ({_short(exc)}).", path, key)
    data = np.asarray(data)
    if data.dtype.names and {"real", "imag"} <= set(data.dtype.names):
        _fail(f"{label} holds complex values; expected a real matrix.", path, key)
    # MATLAB writes column-major: the HDF5 dataset is the transpose of the MATLAB matrix.
    return _to_matrix(data.T, label, path, key)


def _h5_char(obj: Any, label: str, path: Path, key: str | None) -> list[str]:
    """Rows of a MATLAB char matrix stored in HDF5 (uint16 code units, transposed)."""
    if _h5_is_empty(obj):
        return [""]
    codes = np.asarray(obj[()])
    if codes.dtype.kind not in "iu":
        _fail(f"{label} is not a valid char array.", path, key)
    codes = np.atleast_2d(codes).T  # back to MATLAB rows x columns
    if codes.ndim != 2:
        _fail(f"{label} is a {codes.ndim}-D char array; expected a char matrix.", path, key)
    return [
        np.ascontiguousarray(row, dtype="<u2").tobytes().decode("utf-16-le", errors="replace")
        for row in codes
    ]


def _h5_names(obj: Any, where: str, f: h5py.File, path: Path, key: str | None) -> list[str]:
    label = f"variable {where!r}"
    cls = _h5_class(obj)
    if isinstance(obj, h5py.Dataset) and cls == "char":
        return _h5_char(obj, label, path, key)
    if isinstance(obj, h5py.Dataset) and cls == "cell":
        if _h5_is_empty(obj):
            return []
        refs = np.asarray(obj[()])
        if h5py.check_ref_dtype(refs.dtype) is None:
            _fail(f"{label} is not a valid cell array.", path, key)
        if sum(d > 1 for d in refs.shape) > 1:
            _fail(
                f"{label} is a {_shape_text(refs.T.shape)} cell array; "
                "expected a vector of strings.",
                path,
                key,
            )
        out: list[str] = []
        for i, ref in enumerate(refs.T.ravel(order="F"), start=1):
            try:
                item = f[ref]
            except Exception as exc:
                _fail(f"{label}: cell {i} could not be read ({_short(exc)}).", path, key)
            if not isinstance(item, h5py.Dataset) or _h5_class(item) != "char":
                _fail(f"{label}: cell {i} is not a string; expected text.", path, key)
            rows = _h5_char(item, f"{label} cell {i}", path, key)
            if len(rows) != 1:
                _fail(f"{label}: cell {i} holds several rows of text; expected one.", path, key)
            out.append(rows[0])
        return out
    if cls == "string":
        _fail(
            f"{label} is a MATLAB string array, which cannot be read outside MATLAB; "
            "save it as a cell array of character vectors (cellstr) instead.",
            path,
            key,
        )
    if isinstance(obj, h5py.Dataset) and cls is None and obj.dtype.kind in "SUO":
        return _array_names(np.asarray(obj.asstr()[()]).T, label, path, key)
    _fail(f"{label} is not text; expected a char array or a cell array of strings.", path, key)


# --------------------------------------------------------------------------------------------
# NumPy and text files
# --------------------------------------------------------------------------------------------


def _np_load(path: Path, ext: str, variable: str | None, key: str | None) -> tuple[Any, str]:
    try:
        with path.open("rb") as fh:
            magic = fh.read(6)
    except OSError as exc:
        _fail(f"the file could not be read ({exc.strerror or _short(exc)}).", path, key)
    if not (magic.startswith(b"PK") or magic == b"\x93NUMPY"):
        kind = "a .npz (zip) archive" if ext == ".npz" else "a .npy array file"
        _fail(
            f"the file is not a NumPy file; expected {kind}. It is corrupt or mislabelled.",
            path,
            key,
        )
    try:
        loaded = np.load(str(path), allow_pickle=False)
    except ValueError as exc:
        if "pickle" in str(exc):
            _fail(
                "the file holds Python objects (pickled data), which are not read for safety; "
                "expected numeric or string arrays.",
                path,
                key,
            )
        _fail(f"the file could not be read as a NumPy {ext} file ({_short(exc)}).", path, key)
    except Exception as exc:
        _fail(f"the file could not be read as a NumPy {ext} file ({_short(exc)}).", path, key)
    if ext == ".npy":
        if not isinstance(loaded, np.ndarray):
            _fail("the file is not a NumPy .npy array file.", path, key)
        return loaded, ""
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        _fail("the file is not a NumPy .npz archive.", path, key)
    with loaded:
        name = _pick_variable(list(loaded.files), variable, path, key)
        try:
            return loaded[name], name
        except ValueError as exc:
            if "pickle" in str(exc):
                _fail(
                    f"array {name!r} holds Python objects (pickled data), which are not read "
                    "for safety; expected numeric or string arrays.",
                    path,
                    key,
                )
            _fail(f"array {name!r} could not be read ({_short(exc)}).", path, key)
        except Exception as exc:
            _fail(f"array {name!r} could not be read ({_short(exc)}).", path, key)


def _read_text(path: Path, key: str | None) -> list[tuple[int, str]]:
    """Non-blank, non-comment lines as ``(line_number, text)`` with comments removed."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        _fail(f"the file could not be read ({exc.strerror or _short(exc)}).", path, key)
    if b"\x00" in raw[:4096]:
        _fail("the file looks binary; expected a plain-text numeric matrix.", path, key)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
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
        _fail("the file holds no numbers (only blank or '#' comment lines).", path, key)
    delimiter = _detect_delimiter(lines)
    # Fast path (C parser); on any failure re-parse in Python to say where and why.
    try:
        with np.errstate(all="ignore"):
            arr = np.loadtxt(
                [line for _, line in lines], delimiter=delimiter, ndmin=2, dtype=np.float64
            )
        return _to_matrix(arr, "the matrix", path, key)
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
                    problem = f"field {col} is {token!r}, which is not a number"
                    try:
                        complex(token.replace("i", "j"))
                        problem = f"field {col} is the complex value {token!r}"
                    except ValueError:
                        pass
                hint = ""
                if delimiter == ";" and re.fullmatch(r"[+-]?\d*,\d+([eE][+-]?\d+)?", token):
                    hint = " Decimal commas are not supported: export with '.' as decimal mark."
                elif not rows:
                    hint = " Mark header lines as comments with '#'."
                _fail(
                    f"line {number}: {problem} ({name}-delimited numeric matrix expected).{hint}",
                    path,
                    key,
                )
            row.append(value)
        if not rows:
            width, first_line = len(row), number
        elif len(row) != width:
            _fail(
                f"line {number} has {len(row)} values but line {first_line} has {width}; "
                f"expected a rectangular {name}-delimited matrix (ragged rows).",
                path,
                key,
            )
        rows.append(row)
    return _to_matrix(np.array(rows, dtype=np.float64), "the matrix", path, key)


def _text_names(path: Path, key: str | None) -> list[str]:
    raw_lines = _read_text_names(path, key)
    if not raw_lines:
        _fail("the file holds no names (only blank or '#' comment lines).", path, key)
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
    _fail(
        f"the file is a table of {len(rows)} rows and up to {widest} columns; "
        "expected one name per line, or a single delimited row.",
        path,
        key,
    )


def _read_text_names(path: Path, key: str | None) -> list[str]:
    try:
        raw = path.read_bytes()
    except OSError as exc:
        _fail(f"the file could not be read ({exc.strerror or _short(exc)}).", path, key)
    if b"\x00" in raw[:4096]:
        _fail("the file looks binary; expected names as plain text.", path, key)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    return [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.lstrip()[:1] == "#"]


def _array_names(arr: np.ndarray, label: str, path: Path, key: str | None) -> list[str]:
    if arr.dtype.kind not in "US" and not (
        arr.dtype.kind == "O" and all(isinstance(x, str | bytes) for x in arr.ravel())
    ):
        _fail(f"{label} holds {arr.dtype} data, not text; expected an array of names.", path, key)
    if arr.ndim == 0:
        return [arr[()]]
    if sum(d > 1 for d in arr.shape) > 1:
        _fail(
            f"{label} is a {_shape_text(arr.shape)} array; expected a vector of names.",
            path,
            key,
        )
    return list(arr.ravel())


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
    p, ext = _check_file(path, key)
    if ext in _TEXT_EXTENSIONS:
        return _text_matrix(p, key)
    if ext in (".npz", ".npy"):
        value, name = _np_load(p, ext, variable, key)
        return _to_matrix(value, _describe(name) if name else "the array", p, key)
    if _is_hdf5(p):
        with _h5_open(p, key) as f:
            obj, where = _h5_locate(f, variable, p, key)
            return _h5_matrix(obj, where, p, key)
    value, where = _v5_load(p, variable, key)
    return _to_matrix(value, _describe(where), p, key)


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
    p, ext = _check_file(path, key)
    if ext in _TEXT_EXTENSIONS:
        return _clean_names(_text_names(p, key), "the names", p, key)
    if ext in (".npz", ".npy"):
        value, name = _np_load(p, ext, variable, key)
        label = _describe(name) if name else "the array"
        return _clean_names(_array_names(np.asarray(value), label, p, key), label, p, key)
    if _is_hdf5(p):
        with _h5_open(p, key) as f:
            obj, where = _h5_locate(f, variable, p, key)
            label = _describe(where)
            return _clean_names(_h5_names(obj, where, f, p, key), label, p, key)
    value, where = _v5_load(p, variable, key)
    label = _describe(where)
    return _clean_names(_v5_names(value, label, p, key), label, p, key)


# --------------------------------------------------------------------------------------------
# the model
# --------------------------------------------------------------------------------------------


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
        _fail(f"the {what} names are one string; expected a list of {count} names.", file, key)
    out = tuple(_clean_names(list(names), f"the {what} names", file, key))
    if len(out) != count:
        _fail(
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
        shown = "; ".join(
            f"{n!r} at positions {', '.join(map(str, pos))}" for n, pos in list(dups.items())[:8]
        )
        _fail(f"the {what} names must be unique; duplicated: {shown}.", file, key)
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
            _fail(f"{label} is missing; expected a numeric matrix.", file, key)
        try:
            arr = _to_matrix(value, label, file, key)
        except (TypeError, ValueError) as exc:
            _fail(f"{label} is not numeric ({_short(exc)}); expected a matrix.", file, key)
        if role != "B" and np.ndim(value) == 1 and not scipy.sparse.issparse(value):
            _fail(f"{label} is a vector; expected a square matrix.", file, key)
        arrays[role] = arr

    n = arrays["M"].shape[0]
    for role in ("M", "C", "K"):
        arr = arrays[role]
        file, key = where(role)
        label = f"the {_MATRIX_ROLES[role]} {role}"
        if arr.shape[0] != arr.shape[1]:
            _fail(f"{label} is {_shape_text(arr.shape)}; expected a square matrix.", file, key)
        if arr.shape[0] != n:
            _fail(
                f"{label} is {_shape_text(arr.shape)} but the mass matrix M is "
                f"{n} x {n}; expected all of M, C and K to be the same size.",
                file,
                key,
            )
    file, key = where("B")
    if arrays["B"].shape[0] != n:
        _fail(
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
            _fail(
                f"{role} has {count} non-finite entr{'y' if count == 1 else 'ies'} "
                f"(NaN or inf); the first is {what} at row {row + 1}, column {col + 1} "
                "(1-based); expected finite numbers.",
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
        for i in zero[:_MAX_LISTED]:
            which = (
                "row and column"
                if i in zero_rows and i in zero_cols
                else ("row" if i in zero_rows else "column")
            )
            name = f" ({names[i]!r})" if names is not None else ""
            parts.append(f"DOF {i + 1}{name} has an all-zero {which}")
        more = f" and {len(zero) - _MAX_LISTED} more" if len(zero) > _MAX_LISTED else ""
        message += " " + "; ".join(parts) + more + ", i.e. no mass or inertia."
    message += (
        " Expected every DOF to carry mass or inertia: remove massless DOFs (e.g. by static "
        "condensation) before exporting."
    )
    _fail(message, file, key)


def _resolve(
    names: Sequence[str],
    name_or_index: Any,
    what: str,
    file: str | Path | None,
    key: str | None,
) -> int:
    n = len(names)
    if isinstance(name_or_index, bool | np.bool_):
        _fail(
            f"{what} reference {name_or_index!r} is a boolean; expected a {what} name or a "
            f"1-based index from 1 to {n}.",
            file,
            key,
        )
    if isinstance(name_or_index, int | np.integer):
        index = int(name_or_index)
        if not 1 <= index <= n:
            _fail(
                f"{what} index {index} is out of range; expected 1 to {n} (indices are 1-based).",
                file,
                key,
            )
        return index - 1
    if not isinstance(name_or_index, str):
        _fail(
            f"{what} reference {name_or_index!r} is neither a name nor an integer; expected a "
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
        _fail(
            f"{what} {text!r} matches {_listing([names[i] for i in folded])} when case is "
            "ignored; give the exact name.",
            file,
            key,
        )
    if text.isdigit():
        return _resolve(names, int(text), what, file, key)
    _fail(
        f"unknown {what} {text!r}."
        + did_you_mean(text, names)
        + f" The model has {n} {what}s: {_listing(names)}.",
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


# --------------------------------------------------------------------------------------------
# writing MATLAB v7.3
# --------------------------------------------------------------------------------------------

_MATLAB_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,62}$")
_NUMPY_TO_MATLAB = {
    "float64": "double",
    "float32": "single",
    "int8": "int8",
    "uint8": "uint8",
    "int16": "int16",
    "uint16": "uint16",
    "int32": "int32",
    "uint32": "uint32",
    "int64": "int64",
    "uint64": "uint64",
}


def _set_class(obj: Any, cls: str) -> None:
    obj.attrs.create("MATLAB_class", np.bytes_(cls))


def _write_char(parent: Any, name: str, text: str) -> Any:
    if not text:
        ds = parent.create_dataset(name, data=np.array([1, 0], dtype=np.uint64))
        _set_class(ds, "char")
        ds.attrs.create("MATLAB_empty", np.uint8(1))
        return ds
    codes = np.frombuffer(text.encode("utf-16-le"), dtype="<u2").reshape(1, -1)
    ds = parent.create_dataset(name, data=codes.T)  # MATLAB 1 x len stored as len x 1
    _set_class(ds, "char")
    ds.attrs.create("MATLAB_int_decode", np.int32(2))
    return ds


def _write_value(f: h5py.File, name: str, value: Any) -> None:
    if isinstance(value, str):
        _write_char(f, name, value)
        return
    if isinstance(value, list | tuple) and value and all(isinstance(v, str) for v in value):
        refs_group = f.require_group("#refs#")
        refs = []
        for v in value:
            item = _write_char(refs_group, f"{name}_{len(refs_group)}", v)
            refs.append(item.ref)
        cell = np.array(refs, dtype=h5py.ref_dtype).reshape(1, -1)  # n x 1 cell, transposed
        ds = f.create_dataset(name, data=cell, dtype=h5py.ref_dtype)
        _set_class(ds, "cell")
        return
    if scipy.sparse.issparse(value):
        csc = scipy.sparse.csc_matrix(value)
        csc.sort_indices()
        if csc.dtype.kind == "c":
            raise TypeError(f"{name}: complex sparse matrices are not supported by write_mat73")
        is_bool = csc.dtype.kind == "b"
        grp = f.create_group(name)
        _set_class(grp, "logical" if is_bool else "double")
        grp.attrs.create("MATLAB_sparse", np.uint64(csc.shape[0]))
        if csc.nnz:
            grp.create_dataset("data", data=csc.data.astype(np.uint8 if is_bool else np.float64))
            grp.create_dataset("ir", data=csc.indices.astype(np.uint64))
        grp.create_dataset("jc", data=csc.indptr.astype(np.uint64))
        return
    arr = np.asarray(value)
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    elif arr.ndim == 1:
        arr = arr.reshape(-1, 1)  # a column, as read_matrix reads 1-D data
    kind = arr.dtype.kind
    if kind == "b":
        cls, arr = "logical", arr.astype(np.uint8)
    elif kind in "iuf":
        if arr.dtype.name not in _NUMPY_TO_MATLAB:
            arr = arr.astype(np.float64)
        cls = _NUMPY_TO_MATLAB[arr.dtype.name]
    elif kind == "c":
        real = np.float32 if arr.dtype == np.complex64 else np.float64
        cls = "single" if real is np.float32 else "double"
        compound = np.empty(arr.shape, dtype=[("real", real), ("imag", real)])
        compound["real"], compound["imag"] = arr.real, arr.imag
        arr = compound
    else:
        raise TypeError(f"{name}: cannot write data of type {arr.dtype} to a MATLAB file")
    if arr.size == 0:
        ds = f.create_dataset(name, data=np.array(arr.shape, dtype=np.uint64))
        ds.attrs.create("MATLAB_empty", np.uint8(1))
    else:
        ds = f.create_dataset(name, data=arr.T)  # HDF5 holds MATLAB's column-major data
    _set_class(ds, cls)


def write_mat73(path: str | Path, /, **arrays: Any) -> None:
    """Write variables to a MATLAB v7.3 (HDF5) .mat file, laid out the way MATLAB does.

    The file starts with a 512-byte user block holding MATLAB's text header (so MATLAB and
    :func:`scipy.io.loadmat` recognise it as v7.3), followed by HDF5 data. Every dataset is
    stored transposed, as MATLAB stores column-major arrays, and carries the ``MATLAB_class``
    attribute. Useful for tests and for converting data for MATLAB users; :func:`read_matrix`
    and :func:`read_names` read it back.

    Parameters
    ----------
    path:
        The file to create (overwritten if it exists).
    **arrays:
        Variable name to value. Values may be numeric arrays (float64 -> ``double``,
        float32 -> ``single``, integers -> ``intN`` / ``uintN``, bool -> ``logical``, complex
        -> complex ``double``; 0-D becomes 1 x 1 and 1-D an ``n x 1`` column; units are
        whatever the data is in), :mod:`scipy.sparse` matrices (MATLAB sparse), a ``str``
        (char row vector) or a non-empty list / tuple of ``str`` (``n x 1`` cellstr).

    Raises
    ------
    ValueError
        If a name is not a valid MATLAB variable name.
    TypeError
        If a value cannot be written.
    """
    for name in arrays:
        if not _MATLAB_NAME.match(name):
            raise ValueError(f"{name!r} is not a valid MATLAB variable name")
    p = Path(path)
    with h5py.File(str(p), "w", userblock_size=512, libver="earliest") as f:
        for name, value in arrays.items():
            _write_value(f, name, value)
    stamp = time.strftime("%a %b %d %H:%M:%S %Y")
    text = f"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: {stamp} HDF5 schema 1.00 ."
    header = text.encode("ascii").ljust(116, b" ")[:116] + b"\x00" * 8 + b"\x00\x02" + b"IM"
    with p.open("r+b") as fh:
        fh.write(header.ljust(512, b"\x00"))
