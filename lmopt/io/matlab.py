"""MATLAB files: v4-v7 through scipy.io, v7.3 (HDF5) through h5py; struct fields by dots."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import h5py
import numpy as np
import scipy.io
import scipy.sparse

from lmopt.errors import did_you_mean
from lmopt.io.arrays import (
    HDF5_SIGNATURE,
    MATLAB_NUMERIC_CLASSES,
    array_names,
    fail,
    listing,
    pick_variable,
    shape_text,
    short_error,
    split_variable,
    to_matrix,
)


def _is_hdf5(path: Path) -> bool:
    try:
        with path.open("rb") as fh:
            head = fh.read(520)
    except OSError:
        return False
    if head[:8] == HDF5_SIGNATURE or head[512:520] == HDF5_SIGNATURE:
        return True
    try:
        return bool(h5py.is_hdf5(str(path)))
    except Exception:
        return False


def _v5_load(path: Path, variable: str | None, key: str | None) -> tuple[Any, str]:
    """Load one variable (navigating struct fields) from a MATLAB v4-v7 file."""
    top, fields = split_variable(variable)
    try:
        available = [entry[0] for entry in scipy.io.whosmat(str(path))]
    except NotImplementedError:
        fail(
            "the file says it is a MATLAB v7.3 file but holds no HDF5 data; "
            "it is corrupt or truncated.",
            path,
            key,
        )
    except Exception as exc:
        fail(f"the file could not be read as a MATLAB .mat file ({short_error(exc)}).", path, key)
    name = pick_variable(available, top, path, key)
    try:
        value = scipy.io.loadmat(str(path), variable_names=[name], squeeze_me=False)[name]
    except Exception as exc:
        fail(
            f"variable {name!r} could not be read from the MATLAB file ({short_error(exc)}).",
            path,
            key,
        )
    where = name
    for f in fields:
        names = getattr(getattr(value, "dtype", None), "names", None)
        if not names:
            fail(f"{where!r} is not a struct, so it has no field {f!r}.", path, key)
        if value.size != 1:
            fail(
                f"{where!r} is a struct array of size {shape_text(value.shape)}; "
                "expected a single struct.",
                path,
                key,
            )
        if f not in names:
            fail(
                f"struct {where!r} has no field {f!r}; its fields are {listing(names)}."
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
        fail(f"{label} is a {arr.ndim}-D char array; expected a char matrix.", path, key)
    if arr.dtype.kind == "O":
        if sum(d > 1 for d in arr.shape) > 1:
            fail(
                f"{label} is a {shape_text(arr.shape)} cell array; expected a vector of strings.",
                path,
                key,
            )
        out: list[str] = []
        for i, item in enumerate(arr.ravel(order="F"), start=1):
            a = np.asarray(item)
            if a.dtype.kind not in "US":
                fail(f"{label}: cell {i} is not a string; expected text.", path, key)
            if a.size == 0:
                out.append("")
            elif a.size == 1:
                out.append(str(a.ravel()[0]))
            else:
                fail(f"{label}: cell {i} holds several rows of text; expected one.", path, key)
        return out
    fail(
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
        fail(f"the MATLAB v7.3 (HDF5) file could not be opened ({short_error(exc)}).", path, key)


def _h5_locate(f: h5py.File, variable: str | None, path: Path, key: str | None) -> tuple[Any, str]:
    top, fields = split_variable(variable)
    available = [k for k in f if not k.startswith("#")]
    name = pick_variable(available, top, path, key)
    obj = f[name]
    where = name
    for fld in fields:
        if not isinstance(obj, h5py.Group) or _h5_class(obj) not in (None, "struct"):
            fail(f"{where!r} is not a struct, so it has no field {fld!r}.", path, key)
        members = [k for k in obj if not k.startswith("#")]
        if fld not in members:
            fail(
                f"struct {where!r} has no field {fld!r}; its fields are {listing(members)}."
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
                fail(f"{label} is a sparse matrix without its 'jc' dataset.", path, key)
            jc = np.asarray(obj["jc"][()], dtype=np.int64).ravel()
            ncols = jc.size - 1
            if "data" in obj:
                data = np.asarray(obj["data"][()])
                if data.dtype.names and {"real", "imag"} <= set(data.dtype.names):
                    fail(f"{label} holds complex values; expected a real matrix.", path, key)
                ir = np.asarray(obj["ir"][()], dtype=np.int64).ravel()
                data = data.ravel().astype(np.float64)
            else:  # all-zero sparse matrix: MATLAB stores only jc
                data, ir = np.zeros(0), np.zeros(0, dtype=np.int64)
            try:
                mat = scipy.sparse.csc_matrix((data, ir, jc), shape=(nrows, ncols))
            except Exception as exc:
                fail(f"{label} is a corrupt sparse matrix ({short_error(exc)}).", path, key)
            return to_matrix(mat, label, path, key)
        what = "a struct" if cls in (None, "struct") else f"a MATLAB {cls!r} object"
        fail(f"{label} is {what}; expected a numeric matrix.", path, key)
    if cls is not None and cls not in MATLAB_NUMERIC_CLASSES:
        what = {"char": "text", "cell": "a cell array"}.get(cls, f"a MATLAB {cls!r} object")
        fail(f"{label} holds {what}; expected a real numeric matrix.", path, key)
    if _h5_is_empty(obj):
        fail(f"{label} is empty; expected a matrix.", path, key)
    try:
        data = obj[()]
    except Exception as exc:
        fail(f"{label} could not be read ({short_error(exc)}).", path, key)
    data = np.asarray(data)
    if data.dtype.names and {"real", "imag"} <= set(data.dtype.names):
        fail(f"{label} holds complex values; expected a real matrix.", path, key)
    # MATLAB writes column-major: the HDF5 dataset is the transpose of the MATLAB matrix.
    return to_matrix(data.T, label, path, key)


def _h5_char(obj: Any, label: str, path: Path, key: str | None) -> list[str]:
    """Rows of a MATLAB char matrix stored in HDF5 (uint16 code units, transposed)."""
    if _h5_is_empty(obj):
        return [""]
    codes = np.asarray(obj[()])
    if codes.dtype.kind not in "iu":
        fail(f"{label} is not a valid char array.", path, key)
    codes = np.atleast_2d(codes).T  # back to MATLAB rows x columns
    if codes.ndim != 2:
        fail(f"{label} is a {codes.ndim}-D char array; expected a char matrix.", path, key)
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
            fail(f"{label} is not a valid cell array.", path, key)
        if sum(d > 1 for d in refs.shape) > 1:
            fail(
                f"{label} is a {shape_text(refs.T.shape)} cell array; "
                "expected a vector of strings.",
                path,
                key,
            )
        out: list[str] = []
        for i, ref in enumerate(refs.T.ravel(order="F"), start=1):
            try:
                item = f[ref]
            except Exception as exc:
                fail(f"{label}: cell {i} could not be read ({short_error(exc)}).", path, key)
            if not isinstance(item, h5py.Dataset) or _h5_class(item) != "char":
                fail(f"{label}: cell {i} is not a string; expected text.", path, key)
            rows = _h5_char(item, f"{label} cell {i}", path, key)
            if len(rows) != 1:
                fail(f"{label}: cell {i} holds several rows of text; expected one.", path, key)
            out.append(rows[0])
        return out
    if cls == "string":
        fail(
            f"{label} is a MATLAB string array, which cannot be read outside MATLAB; "
            "save it as a cell array of character vectors (cellstr) instead.",
            path,
            key,
        )
    if isinstance(obj, h5py.Dataset) and cls is None and obj.dtype.kind in "SUO":
        return array_names(np.asarray(obj.asstr()[()]).T, label, path, key)
    fail(f"{label} is not text; expected a char array or a cell array of strings.", path, key)
