"""A MATLAB v7.3 (HDF5) writer, for tests only: it writes what MATLAB's save -v7.3 writes."""

from __future__ import annotations

import re
import time
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import scipy.io
import scipy.sparse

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
