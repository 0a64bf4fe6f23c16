"""The ceiling's records in the results file: ``/ceiling/d<k>``, one group per order.

An addition to the layout of :mod:`lmopt.io.results` (``format_version`` 1 readers ignore
the group). Written by ``lmopt ceiling``, read by :func:`read_ceilings`.

``/ceiling/d<k>/`` (``k`` the degree bound of the PR remainder ``Y_r``)
    attributes ``degree``, ``device_order`` (the order whose optimum is stored: lower than
    ``degree`` when the higher order bought nothing), ``total_degree`` (McMillan degree
    of ``Y``, poles at 0 and infinity counted), ``family`` (e.g. ``"n2+b"``), ``cost``,
    ``cost_name``, ``cost_unit``, ``feasible``, ``k_y`` (N/m), ``k_y_fixed``, ``passive`` (the KYP
    check), ``certificate``, ``passivity_reason``, ``n_evaluations``, ``wall_s`` (s),
    ``expression`` (the realised network, lmopt's grammar, ``""`` if synthesis failed),
    ``n_elements``, ``realisation_error`` (max relative deviation of the network's
    ``Y(s)`` from ``num/den`` on the check grid), ``synthesis_message``, and
    ``complete`` (written last).

    datasets ``num``, ``den`` (``Y(s)`` in Ns/m, highest power first),
    ``element_names``, ``element_types`` (spring, damper, inerter) and
    ``element_values`` (N/m, Ns/m, kg) of the realisation.

``/ceiling/<group>/d<k>/`` (a configuration with ``groups``)
    The ceiling of group ``<group>`` with the other groups held at one stored design's
    optimum: the attributes and datasets above (``num``, ``den``: that group's ``Y_g``;
    ``k_y``: its static stiffness), and ``group``, ``held_design`` (the design whose
    optimised values the other groups keep), ``held_basis`` (``"recommended"``: the
    recommendation of ``lmopt compare``; ``"best"``: the lowest stored cost),
    ``held_cost`` (that design's cost) and ``held_values`` (JSON text: the held groups'
    element values, qualified names, SI units).

Writing copies the file to a safe temporary file (:func:`lmopt.io.safe_files.safe_temporary`),
writes the group into the copy and renames it over the original; ``lmopt ceiling`` holds
the results file's lock (:class:`lmopt.io.results_lock.ResultsLock`) meanwhile. The
group ``/ceiling`` carries a manifest of checksums over its tree (:mod:`lmopt.io.integrity`).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

import h5py
import numpy as np

from lmopt.io import integrity
from lmopt.io.results_format import open_results, to_str
from lmopt.io.safe_files import written_from_memory

__all__ = ["CeilingRecord", "read_ceilings", "read_group_ceilings", "write_ceiling"]

_STR = h5py.string_dtype("utf-8")


@dataclass
class CeilingRecord:
    """One stored ceiling (see the module docstring for the units)."""

    degree: int
    total_degree: int
    family: str
    cost: float
    cost_name: str
    cost_unit: str
    feasible: bool
    k_y: float
    k_y_fixed: bool
    passive: bool
    certificate: str
    passivity_reason: str
    n_evaluations: int
    wall_s: float
    num: np.ndarray
    den: np.ndarray
    expression: str
    element_names: list[str]
    element_types: list[str]
    element_values: np.ndarray
    realisation_error: float
    synthesis_message: str = ""
    device_order: int = -1
    group: str = ""
    held_design: str = ""
    held_basis: str = ""
    held_cost: float = float("nan")
    held_values: dict[str, float] = field(default_factory=dict)

    @property
    def n_elements(self) -> int:
        return len(self.element_names)


_ATTRS = (
    "degree",
    "total_degree",
    "family",
    "cost",
    "cost_name",
    "cost_unit",
    "feasible",
    "k_y",
    "k_y_fixed",
    "passive",
    "certificate",
    "passivity_reason",
    "n_evaluations",
    "wall_s",
    "expression",
    "realisation_error",
    "synthesis_message",
    "device_order",
)

_GROUP_ATTRS = ("group", "held_design", "held_basis", "held_cost")
"""Attributes of a group's ceiling only (``/ceiling/<group>/d<k>``)."""


def write_ceiling(path: str | os.PathLike[str], rec: CeilingRecord) -> None:
    """Add (or replace) ``/ceiling/d<degree>`` in an existing results file, crash safe."""
    path = os.fspath(path)
    with open_results(path):
        pass
    with written_from_memory(path, source=path) as f:
        top = f.require_group("ceiling")
        parent = top.require_group(rec.group) if rec.group else top
        name = f"d{int(rec.degree)}"
        if name in parent:
            del parent[name]
        g = parent.create_group(name)
        for key in ("num", "den", "element_values"):
            g.create_dataset(key, data=np.asarray(getattr(rec, key), dtype=np.float64))
        for key in ("element_names", "element_types"):
            g.create_dataset(key, data=np.array(getattr(rec, key), dtype=object), dtype=_STR)
        for key in _ATTRS:
            v = getattr(rec, key)
            g.attrs[key] = v if isinstance(v, bool | int | float) else str(v)
        if rec.group:
            for key in _GROUP_ATTRS:
                v = getattr(rec, key)
                g.attrs[key] = v if isinstance(v, float) else str(v)
            g.attrs["held_values"] = json.dumps(rec.held_values, sort_keys=True)
        g.attrs["n_elements"] = rec.n_elements
        g.attrs["complete"] = True
        integrity.stamp(top)  # the whole /ceiling tree (lmopt.io.integrity.ADDITIONS)


def read_ceilings(path: str | os.PathLike[str]) -> dict[int, CeilingRecord]:
    """The complete ``/ceiling/d<k>`` groups of a results file, by degree (may be empty)."""
    with open_results(os.fspath(path)) as f:
        top = f.get("ceiling")
        return {} if top is None else _records(top)


def read_group_ceilings(path: str | os.PathLike[str]) -> dict[str, dict[int, CeilingRecord]]:
    """The complete ``/ceiling/<group>/d<k>`` groups of a results file: by group, then by
    degree (empty when the file holds none)."""
    out: dict[str, dict[int, CeilingRecord]] = {}
    with open_results(os.fspath(path)) as f:
        top = f.get("ceiling")
        if top is None:
            return out
        for name in sorted(top):
            g = top[name]
            if isinstance(g, h5py.Group) and "degree" not in g.attrs:
                recs = _records(g)
                if recs:
                    out[name] = recs
    return out


def _records(top: h5py.Group) -> dict[int, CeilingRecord]:
    """The complete records ``d<k>`` directly under ``top``, by degree."""
    out: dict[int, CeilingRecord] = {}
    for name in top:
        g = top[name]
        a = g.attrs
        if "degree" not in a or not a.get("complete", False):
            continue
        kw = {}
        for key in _ATTRS + (_GROUP_ATTRS if "group" in a else ()):
            v = a[key]
            kw[key] = to_str(v) if isinstance(v, bytes | str | np.bytes_) else v.item()
        if "held_values" in a:
            kw["held_values"] = {
                k: float(v) for k, v in json.loads(to_str(a["held_values"])).items()
            }
        rec = CeilingRecord(
            **kw,
            num=np.asarray(g["num"][()]),
            den=np.asarray(g["den"][()]),
            element_names=[to_str(v) for v in g["element_names"].asstr()[()]],
            element_types=[to_str(v) for v in g["element_types"].asstr()[()]],
            element_values=np.asarray(g["element_values"][()]),
        )
        out[rec.degree] = rec
    return dict(sorted(out.items()))
