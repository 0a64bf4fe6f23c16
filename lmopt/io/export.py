"""Writing an optimum out of a results file for other tools: ``lmopt export``.

Three formats hold the same content (:func:`device_record`):

``yaml``
    a network file (``name``, ``description``, ``expression``, ``elements``
    with ``type``, ``value``, ``bounds``) with the optimised values as the
    elements' values: listed as a network in a configuration, with every element
    fixed, it gives the stored cost again. The admittance, its realisation and the
    provenance follow as comments.
``mat``
    a MATLAB v5 file (``scipy.io.savemat``) with one struct ``device``: fields
    ``name``, ``expression``, ``element_names`` (cell), ``element_values``,
    ``element_units`` (cell), ``num``, ``den`` (``Y(s) = num/den``, highest
    power first), ``A``, ``B``, ``C``, ``D``, ``E`` (the minimal realisation of
    :mod:`lmopt.devices.realisation`), ``input``, ``output``, ``equations``,
    ``cost``, ``cost_unit``, ``cost_name``, ``results_file``. ``load('f.mat')``
    in MATLAB gives ``device.A`` etc.
``json``
    the same fields; matrices as lists of rows.

A design of several device groups is written one device per group
(:mod:`lmopt.io.group_export`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from lmopt.devices.admittance import Admittance
from lmopt.devices.realisation import realise_admittance
from lmopt.errors import InputError
from lmopt.io.group_export import design_record, write_group_export
from lmopt.io.group_results import is_group_result
from lmopt.io.safe_files import safe_temporary

__all__ = [
    "EXPORT_FORMATS",
    "FORMATS",
    "ExportFormat",
    "device_record",
    "export_network",
    "format_of_suffix",
]

_KIND_OF_UNIT = {"N/m": "spring", "Ns/m": "damper", "kg": "inerter"}


def _admittance(net: Any) -> Admittance:
    """``Y(s)`` at the optimum: stored num/den, else rebuilt from the expression."""
    if net.admittance_num is not None and net.admittance_den is not None:
        return Admittance.from_coefficients(net.admittance_num, net.admittance_den)
    return network_of(net).rational(net.best_values)


def network_of(net: Any):
    """The :class:`lmopt.networks.Network` of a stored network, values at the optimum."""
    from lmopt.devices.networks import network_from_mapping

    return network_from_mapping(network_mapping(net), source=f"network {net.name}")


def network_mapping(net: Any) -> dict[str, Any]:
    """The network-file mapping of a stored network with its optimised values."""
    elements = {}
    for name, unit, value, lo, hi in zip(
        net.element_names, net.units, net.best_values, net.lower, net.upper, strict=True
    ):
        kind = _KIND_OF_UNIT.get(str(unit))
        if kind is None:
            raise InputError(
                f"element {name} has unit {unit!r}; expected N/m, Ns/m or kg",
                key=f"networks/{net.name}/units",
            )
        elements[str(name)] = {
            "type": kind,
            "value": float(value),
            "bounds": [float(min(lo, value)), float(max(hi, value))],
        }
    return {
        "name": str(net.name),
        "description": f"optimum of {net.name}: {net.cost_name} = {net.best_cost:.6g} "
        f"{net.cost_unit}",
        "expression": str(net.expression),
        "elements": elements,
    }


def device_record(results: Any, network: str) -> dict[str, Any]:
    """Everything :func:`export_network` writes, as plain Python and numpy values.

    Parameters
    ----------
    results : lmopt.results.ResultsFile
        A results file as read by :func:`lmopt.results.read_results`.
    network : str
        The name of one of its networks.

    Returns
    -------
    dict
        Keys as the ``mat`` struct's fields (module docstring).

    Raises
    ------
    InputError
        No network of that name in the file.
    """
    if network not in results.networks:
        raise InputError(
            f"has no complete network {network!r}; networks: {', '.join(results.networks)}",
            file=str(results.path),
        )
    net = results.networks[network]
    adm = _admittance(net)
    real = realise_admittance(adm.num, adm.den)
    return {
        "name": net.name,
        "expression": net.expression,
        "element_names": [str(n) for n in net.element_names],
        "element_values": np.asarray(net.best_values, dtype=float),
        "element_units": [str(u) for u in net.units],
        **real.record(),
        "cost": float(net.best_cost),
        "cost_unit": net.cost_unit,
        "cost_name": net.cost_name,
        "results_file": str(results.path),
    }


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()] if value.ndim else _plain(value.item())
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _yaml_text(results: Any, network: str, record: dict[str, Any]) -> str:
    net = results.networks[network]
    mapping = network_mapping(net)
    lines = [
        f"# Network {net.name} at its optimum, exported by `lmopt export` from",
        f"# {results.path} ({net.cost_name} = {net.best_cost:.10g} {net.cost_unit}).",
        "# Use it as a network in a configuration (a file path under `networks:`); fix every",
        "# element (optimisation.fixed) to evaluate the optimum itself.",
        f"# {record['admittance']}",
        f"# Realisation ({record['equations']}), input: {record['input']}; "
        f"output: {record['output']}",
    ]
    realisation = {k: _plain(record[k]) for k in ("A", "B", "C", "D", "E")}
    body = yaml.safe_dump(mapping, sort_keys=False, default_flow_style=None)
    extra = yaml.safe_dump({"realisation": realisation}, sort_keys=False, default_flow_style=None)
    return "\n".join(lines) + "\n" + body + "".join(f"# {line}\n" for line in extra.splitlines())


def export_network(
    results: Any, network: str, fmt: str, path: str | os.PathLike[str]
) -> dict[str, Any]:
    """Write one optimised network of ``results`` to ``path`` in format ``fmt``.

    Parameters
    ----------
    results : lmopt.results.ResultsFile
        The results file.
    network : str
        Name of the network.
    fmt : str
        A name of :data:`EXPORT_FORMATS` (module docstring).
    path : path-like
        The file to write; its folder must exist.

    Returns
    -------
    dict
        The record written (:func:`device_record`).

    Raises
    ------
    InputError
        Unknown network or format, or the folder does not exist.
    """
    if fmt not in FORMATS:
        raise InputError(f"unknown format {fmt!r}; expected one of {', '.join(FORMATS)}")
    path = Path(path)
    if not path.parent.is_dir():
        raise InputError(f"cannot write: no folder {path.parent}", file=str(path))
    net = results.networks.get(network)
    if net is not None and is_group_result(net.extra):  # one device per group
        record = design_record(results, net)
        with safe_temporary(str(path)) as (tmp_name, _fd):
            tmp = Path(tmp_name)
            write_group_export(fmt, tmp, record, _plain)
            os.replace(tmp, path)
        return record
    record = device_record(results, network)
    with safe_temporary(str(path)) as (tmp_name, _fd):
        tmp = Path(tmp_name)
        EXPORT_FORMATS[fmt].write(tmp, results, network, record)
        os.replace(tmp, path)
    return record


def _write_yaml(tmp: Path, results: Any, network: str, record: dict[str, Any]) -> None:
    tmp.write_text(_yaml_text(results, network, record))


def _write_json(tmp: Path, results: Any, network: str, record: dict[str, Any]) -> None:
    tmp.write_text(json.dumps({k: _plain(v) for k, v in record.items()}, indent=2) + "\n")


def _write_mat(tmp: Path, results: Any, network: str, record: dict[str, Any]) -> None:
    from scipy.io import savemat

    struct = dict(record)
    for key in ("element_names", "element_units"):
        struct[key] = np.array(record[key], dtype=object)
    for key in ("num", "den", "element_values"):
        struct[key] = np.atleast_2d(np.asarray(record[key], dtype=float))
    with open(tmp, "wb") as fh:
        savemat(fh, {"device": struct}, format="5", oned_as="row")


@dataclass(frozen=True)
class ExportFormat:
    """One format of :func:`export_network`: its name, the file suffixes that select it,
    and its writer ``write(tmp_path, results, network, record)``."""

    name: str
    suffixes: tuple[str, ...]
    write: Callable[[Path, Any, str, dict[str, Any]], None]


EXPORT_FORMATS: dict[str, ExportFormat] = {
    f.name: f
    for f in (
        ExportFormat("yaml", (".yaml", ".yml"), _write_yaml),
        ExportFormat("mat", (".mat",), _write_mat),
        ExportFormat("json", (".json",), _write_json),
    )
}
"""The formats :func:`export_network` writes, by name (the module docstring describes each)."""

FORMATS = tuple(EXPORT_FORMATS)
"""The names of :data:`EXPORT_FORMATS`."""


def format_of_suffix(suffix: str) -> str | None:
    """The format a file suffix selects (``".yml"`` -> ``"yaml"``), None for none."""
    return next((f.name for f in EXPORT_FORMATS.values() if suffix.lower() in f.suffixes), None)
