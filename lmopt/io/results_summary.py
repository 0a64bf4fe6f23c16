"""The summary of a network as one JSON text, and the merged file's index of them.

``lmopt compare`` needs, per network, its attributes, element names, units,
bounds, best values and the ``extra`` datasets: about 13 attribute and 5 + n_extra
dataset reads through h5py per network (benchmarks/README.md). Two redundant
copies of exactly what :func:`lmopt.io.results.read_results` returns with
``summary=True`` make that one read:

``/networks/<name>`` attribute ``summary``
    a JSON text (UTF-8 string attribute), written with the group (in its part
    file) and copied with it by the merge. One attribute read per network.
``/summary_index`` (main file only, written by :meth:`ResultsWriter.merge
<lmopt.io.results_store.ResultsWriter.merge>`)
    the UTF-8 bytes (uint8 dataset) of one JSON text ``{"v": 1, "rows": [[name,
    creation order, summary], ...]}``: one row per group of ``/networks``, in the
    group's order, with the link's creation order in ``/networks`` (-1 when the
    group does not track it) and the summary JSON text (``""`` for an incomplete
    group). Built from the groups the file holds after the merge, inside the copy
    that replaces the main file, so it is never published half written. One
    dataset read per file. A resizable dataset, rewritten in place by the next
    merge rather than unlinked (``del``) and created again: in a process where a
    write failed (a full disk), any later unlink segfaults HDF5 2.0 (on main too),
    and the merge runs after such a failure.

The index is used only when its names and creation orders equal the links of
``/networks`` (one pass over the links; each group's header is then opened, not
read, so that a damaged group is still refused naming the network): a network added,
removed or replaced by anything else (every replacement of a link gets a new
creation order) makes it stale, and it is ignored. A missing, stale or unreadable
index, or a summary attribute that is missing or does not decode, falls back to the
next source (index, then attribute, then the datasets themselves): the summary is a
copy of data the group holds, so nothing is lost and a real corruption of the
data is still reported by the dataset read. The copies are not checked against
the datasets: a group edited in place with another tool (a dataset or attribute
overwritten, not the group replaced) must have its ``summary`` attribute deleted.

JSON layout (``"v": 1``): the string attributes, ``element_names`` and ``units``
(lists of strings), ``lower``, ``upper``, ``best_values`` (arrays), ``best_cost``,
``baseline_cost``, ``improvement_pct``, ``wall_s`` (numbers; ``"nan"``, ``"inf"``,
``"-inf"`` for non-finite ones, so the text is strict JSON), ``n_evaluations``,
``seed`` (integers), ``extra`` (key -> array, in the group's order) and
``extra_units`` (key -> unit, as :class:`~lmopt.io.results.NetworkResult` holds
them). An array is ``{"dtype": <numpy dtype string>, "shape": [...], "data":
...}``: base64 of the raw bytes for numbers (every dtype and NaN bit pattern back
exactly), a list of strings for text (``dtype`` ``"<U<n>"``).
"""

from __future__ import annotations

import base64
import binascii
import dataclasses
import json
import math
from typing import Any

import h5py
import numpy as np

from lmopt.errors import InputError
from lmopt.io.results_format import (
    CORRUPT,
    NetworkResult,
    derived_extra_unit,
    read_attr,
    read_network,
    short_h5_error,
    to_str,
)

__all__ = [
    "SUMMARY_ATTR",
    "SUMMARY_INDEX",
    "SUMMARY_VERSION",
    "decode_summary",
    "encode_summary",
    "group_summary",
    "link_orders",
    "read_index",
    "read_summary",
    "result_summary_text",
    "summary_text",
    "write_index",
]

SUMMARY_ATTR = "summary"
"""The attribute of a network group holding its summary JSON."""

SUMMARY_INDEX = "summary_index"
"""The root dataset of a merged main file holding every group's summary."""

SUMMARY_VERSION = 1
"""The ``"v"`` of the summary JSON this module writes and reads."""

_STRING_ATTRS = ("expression", "cost_name", "cost_unit", "status", "message", "baseline_network")
_FLOAT_ATTRS = ("best_cost", "baseline_cost", "improvement_pct", "wall_s")
_INT_ATTRS = ("n_evaluations", "seed")
_ARRAYS = ("lower", "upper", "best_values")
_STR = h5py.string_dtype("utf-8")
_BAD = (ValueError, KeyError, TypeError, IndexError, AttributeError, binascii.Error)
"""What a summary text that does not decode raises (json.JSONDecodeError is a ValueError)."""


# ----------------------------------------------------------------------------- the JSON text


def _float_out(x: float) -> float | str:
    x = float(x)
    return x if math.isfinite(x) else repr(x)  # "nan", "inf", "-inf": float() reads them


def _array_out(a: np.ndarray) -> dict[str, Any]:
    a = np.asarray(a)
    if a.dtype.kind == "U":
        return {"dtype": a.dtype.str, "shape": list(a.shape), "data": a.reshape(-1).tolist()}
    if a.dtype.kind not in "biufc" or a.dtype.fields is not None:
        raise ValueError(f"no summary for an array of dtype {a.dtype}")
    data = base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")
    return {"dtype": a.dtype.str, "shape": list(a.shape), "data": data}


def _array_in(d: dict[str, Any]) -> np.ndarray:
    dtype = np.dtype(str(d["dtype"]))
    shape = tuple(int(n) for n in d["shape"])
    if dtype.kind == "U":
        return np.array([str(s) for s in d["data"]], dtype=dtype).reshape(shape)
    if dtype.kind not in "biufc":
        raise ValueError(f"dtype {dtype} in a summary")
    raw = base64.b64decode(d["data"].encode("ascii"), validate=True)
    return np.frombuffer(raw, dtype=dtype).reshape(shape).copy()


def encode_summary(net: NetworkResult) -> str:
    """The summary JSON of a network (what a summary read returns; the name excluded).

    Raises
    ------
    ValueError
        An extra dataset of a dtype the summary cannot hold exactly (compound,
        object, raw bytes).
    """
    doc: dict[str, Any] = {"v": SUMMARY_VERSION}
    for key in _STRING_ATTRS:
        doc[key] = str(getattr(net, key))
    doc["element_names"] = [str(n) for n in net.element_names]
    doc["units"] = [str(u) for u in net.units]
    for key in _ARRAYS:
        doc[key] = _array_out(getattr(net, key))
    for key in _FLOAT_ATTRS:
        doc[key] = _float_out(getattr(net, key))
    for key in _INT_ATTRS:
        doc[key] = int(getattr(net, key))
    doc["extra"] = {str(k): _array_out(v) for k, v in net.extra.items()}
    doc["extra_units"] = {str(k): str(v) for k, v in net.extra_units.items()}
    return json.dumps(doc, allow_nan=False, separators=(",", ":"), ensure_ascii=False)


def decode_summary(name: str, text: str) -> NetworkResult:
    """The :class:`~lmopt.io.results.NetworkResult` of a summary JSON (stages, history... empty).

    Raises
    ------
    ValueError, KeyError, TypeError
        The text is not a summary of version :data:`SUMMARY_VERSION`.
    """
    doc = json.loads(text)
    if not isinstance(doc, dict) or doc.get("v") != SUMMARY_VERSION:
        raise ValueError("not a summary of version 1")
    names = [str(n) for n in doc["element_names"]]
    units = [str(u) for u in doc["units"]]
    arrays = {key: _array_in(doc[key]) for key in _ARRAYS}
    if len(units) != len(names) or any(a.shape != (len(names),) for a in arrays.values()):
        raise ValueError("the element arrays of a summary differ in length")
    return NetworkResult.without_history(
        name=name,
        **{key: str(doc[key]) for key in _STRING_ATTRS},
        element_names=names,
        units=units,
        **arrays,
        **{key: float(doc[key]) for key in _FLOAT_ATTRS},
        **{key: int(doc[key]) for key in _INT_ATTRS},
        extra={str(k): _array_in(v) for k, v in doc["extra"].items()},
        extra_units={str(k): str(v) for k, v in doc["extra_units"].items()},
        baseline_values=None,
        baseline_element_names=[],
    )


def result_summary_text(result: NetworkResult) -> str | None:
    """The summary JSON of a network about to be written, without reading it back.

    The writer's conversions are applied in memory: float64 bounds and values,
    strings as ``str``, text extras as the ``"<U<n>"`` array a read gives, numeric
    extras in their own (native) dtype, and the extras' units a reader reports
    (those that differ from the unit derived from the key). ``None`` when an
    extra is of another dtype or a text holds a NUL character: the writer then reads
    the group back (:func:`summary_text`).
    """
    texts = [str(getattr(result, key)) for key in _STRING_ATTRS]
    texts += [str(n) for n in result.element_names] + [str(u) for u in result.units]
    extra: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for key, value in result.extra.items():
        a = np.asarray(value)
        if a.dtype.kind in "USO":
            strings = a.astype(str).reshape(-1).tolist()
            texts += strings
            a = np.array(strings, dtype=str).reshape(a.shape)
            stored = _STR
        elif a.dtype.kind in "biufc" and a.dtype.isnative and a.dtype.fields is None:
            stored = a.dtype
        else:
            return None
        extra[str(key)] = a
        derived = derived_extra_unit(key, _Typed(stored), result.cost_unit)
        unit = str(result.extra_units[key]) if key in result.extra_units else derived
        if unit != derived:
            units[str(key)] = unit
    if any("\x00" in t for t in texts):
        return None
    net = dataclasses.replace(
        result,
        element_names=[str(n) for n in result.element_names],
        units=[str(u) for u in result.units],
        **{k: np.asarray(getattr(result, k), dtype=np.float64) for k in _ARRAYS},
        extra=extra,
        extra_units=units,
    )
    try:
        return encode_summary(net)
    except _BAD:
        return None


@dataclasses.dataclass
class _Typed:
    """Stands for a dataset of this dtype where only the dtype is looked at."""

    dtype: np.dtype


def summary_text(name: str, group: h5py.Group) -> str | None:
    """The summary JSON of a written network group, read back from its datasets.

    ``None`` when the summary could not hold the group exactly (its text does not
    come back unchanged through :func:`decode_summary`); readers then read the
    datasets.
    """
    net = read_network(name, group, summary=True)
    try:
        text = encode_summary(net)
        if encode_summary(decode_summary(name, text)) != text:
            return None
    except _BAD:
        return None
    return text


# ----------------------------------------------------------------------------- reading


def group_summary(name: str, group: h5py.Group) -> NetworkResult | None:
    """The network of a group's ``summary`` attribute; ``None`` when missing or undecodable."""
    try:
        text = read_attr(group, SUMMARY_ATTR)
        return None if text is None else decode_summary(name, to_str(text))
    except (*_BAD, OSError, RuntimeError):  # unreadable or undecodable: the datasets decide
        return None


def read_summary(name: str, group: h5py.Group) -> NetworkResult:
    """A network's summary: from its ``summary`` attribute, else from its datasets."""
    net = group_summary(name, group)
    return net if net is not None else read_network(name, group, summary=True)


def link_orders(networks: h5py.Group) -> list[tuple[str, int]]:
    """``(name, creation order)`` of every link of ``networks``, in the group's order.

    The creation order is -1 for a group that does not track it. One pass over the
    links; no group is opened.
    """
    tracked = bool(networks.id.get_create_plist().get_link_creation_order())
    out: list[tuple[str, int]] = []

    def visit(name: bytes, info: Any) -> None:
        out.append((name.decode("utf-8"), int(info.corder) if info.corder_valid else -1))

    index = h5py.h5.INDEX_CRT_ORDER if tracked else h5py.h5.INDEX_NAME
    networks.id.links.iterate(visit, idx_type=index, order=h5py.h5.ITER_INC, info=True)
    return out


def read_index(f: h5py.File) -> tuple[dict[str, NetworkResult], list[str]] | None:
    """The complete networks and the incomplete names from ``/summary_index``.

    ``None`` when the file has no index, or it is unreadable, does not decode or does
    not name exactly the links of ``/networks`` (see the module docstring).

    Raises
    ------
    InputError
        A group's header is damaged (each group is opened, not read).
    """
    try:
        ds = f.get(SUMMARY_INDEX)
        networks = f.get("networks")
        if not isinstance(ds, h5py.Dataset) or not isinstance(networks, h5py.Group):
            return None
        if ds.dtype != np.uint8 or ds.ndim != 1:
            return None
        doc = json.loads(ds[()].tobytes().decode("utf-8"))
        if not isinstance(doc, dict) or doc.get("v") != SUMMARY_VERSION:
            return None
        names = [str(n) for n, _, _ in doc["rows"]]
        orders = [int(o) for _, o, _ in doc["rows"]]
        texts = [str(t) for _, _, t in doc["rows"]]
        if list(zip(names, orders, strict=True)) != link_orders(networks):
            return None
    except (*_BAD, OSError, RuntimeError):
        return None
    _open_groups(f, networks, names)
    try:
        out = {n: decode_summary(n, t) for n, t in zip(names, texts, strict=True) if t}
    except _BAD:
        return None
    return out, [n for n, t in zip(names, texts, strict=True) if not t]


def _open_groups(f: h5py.File, networks: h5py.Group, names: list[str]) -> None:
    """Open (not read) every group's object header.

    That open is what detects a damaged group, as the reads without the index do:
    ``lmopt compare`` refuses such a file, naming the network, rather than print the
    index's copy. ~50 us a group through the low-level call.

    Raises
    ------
    InputError
        A group's object header is unreadable.
    """
    for name in names:
        try:
            h5py.h5o.open(networks.id, name.encode("utf-8"))
        except CORRUPT as exc:
            raise InputError(
                f"network {name}: its group is corrupt ({short_h5_error(exc)}); re-run "
                "`lmopt optimise` to write it again",
                file=f.filename,
                key=f"networks/{name}",
            ) from None


# ----------------------------------------------------------------------------- writing


def _drop_index(f: h5py.File) -> None:
    if SUMMARY_INDEX in f:
        del f[SUMMARY_INDEX]


def write_index(f: h5py.File) -> bool:
    """Write (or replace) ``/summary_index`` from the groups of ``/networks``.

    Returns ``False`` (and leaves no index) when some complete group has no exact
    summary: readers then read the groups one by one.
    """
    networks = f.get("networks")
    if not isinstance(networks, h5py.Group):
        _drop_index(f)
        return False
    rows = []
    for name, order in link_orders(networks):
        group = networks[name]
        if not isinstance(group, h5py.Group) or not bool(read_attr(group, "complete", False)):
            rows.append((name, order, ""))
            continue
        text = read_attr(group, SUMMARY_ATTR)
        text = to_str(text) if text is not None else summary_text(name, group)
        if text is None:
            _drop_index(f)
            return False
        try:  # an attribute copied from a part is trusted only when it decodes
            decode_summary(name, text)
        except _BAD:
            text = summary_text(name, group)
            if text is None:
                _drop_index(f)
                return False
        rows.append((name, order, text))
    text = json.dumps({"v": SUMMARY_VERSION, "rows": rows}, ensure_ascii=False)
    data = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
    ds = f.get(SUMMARY_INDEX)
    if isinstance(ds, h5py.Dataset) and ds.dtype == np.uint8 and ds.maxshape == (None,):
        ds.resize(data.shape)  # the previous merge's index, rewritten in place
        ds[...] = data
    else:
        _drop_index(f)
        ds = f.create_dataset(SUMMARY_INDEX, data=data, maxshape=(None,), chunks=(1 << 16,))
    ds.attrs["description"] = (
        "UTF-8 bytes of a JSON text {'v': 1, 'rows': [[name, link creation order, summary "
        "JSON text ('' for an incomplete group)], ...]}, one row per group of /networks in "
        "its order, that `lmopt compare` reads; ignored when it no longer names exactly "
        "the links of /networks"
    )
    ds.attrs["summary_version"] = np.int64(SUMMARY_VERSION)
    from lmopt.io.integrity import stamp_dataset

    stamp_dataset(ds)  # its bytes' CRC-32 (lmopt.io.integrity)
    return True
