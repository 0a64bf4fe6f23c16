"""``lmopt export`` of a design of several device groups: one device per group.

Each group's device is written as :func:`lmopt.io.export.device_record` writes one
device (its network with the optimised values, ``Y_g(s)`` and a minimal
realisation), its element names without the group's prefix:

``json``
    ``{name, groups: [{group, network, expression, element_names, element_values,
    element_units, num, den, admittance, A, B, C, D, E, input, output, equations}],
    cost, cost_unit, cost_name, results_file}``.
``mat``
    one struct per group, ``device_<group>``, with the fields of a one-group export,
    and ``design`` (name, cost, results file).
``yaml``
    a ``groups:`` fragment for a configuration: each group's name and its optimised
    network inline (``networks: [{name, expression, elements}]``), Y(s) and the
    realisation as comments. Each group still needs its ``location``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from lmopt.devices.realisation import realise_admittance
from lmopt.io.group_results import group_admittances


def group_records(net: Any) -> list[dict[str, Any]]:
    """One device record per group of a stored grouped design (see the module docstring)."""
    extra = net.extra
    groups = [str(g) for g in np.atleast_1d(extra["group_names"])]
    nets = [str(g) for g in np.atleast_1d(extra["group_networks"])]
    exprs = [str(g) for g in np.atleast_1d(extra["group_expressions"])]
    adms = group_admittances(extra)
    out = []
    for g, nw, ex in zip(groups, nets, exprs, strict=True):
        pre = f"{g}."
        idx = [i for i, n in enumerate(net.element_names) if str(n).startswith(pre)]
        real = realise_admittance(adms[g].num, adms[g].den)
        out.append(
            {
                "group": g,
                "network": nw,
                "expression": ex,
                "element_names": [str(net.element_names[i])[len(pre) :] for i in idx],
                "element_values": np.asarray([net.best_values[i] for i in idx], dtype=float),
                "element_units": [str(net.units[i]) for i in idx],
                "lower": [float(net.lower[i]) for i in idx],
                "upper": [float(net.upper[i]) for i in idx],
                **real.record(),
            }
        )
    return out


def design_record(results: Any, net: Any) -> dict[str, Any]:
    """Everything a grouped export writes, as plain Python and numpy values."""
    return {
        "name": net.name,
        "groups": group_records(net),
        "cost": float(net.best_cost),
        "cost_unit": net.cost_unit,
        "cost_name": net.cost_name,
        "results_file": str(results.path),
    }


def write_group_export(fmt: str, tmp: Path, record: dict[str, Any], plain) -> None:
    """Write ``record`` (:func:`design_record`) to ``tmp`` in format ``fmt``; ``plain``
    turns arrays into lists (:func:`lmopt.io.export._plain`)."""
    if fmt == "json":
        tmp.write_text(json.dumps(plain_record(record, plain), indent=2) + "\n")
    elif fmt == "mat":
        from scipy.io import savemat

        data: dict[str, Any] = {
            "design": {
                k: record[k] for k in ("name", "cost", "cost_unit", "cost_name", "results_file")
            }
        }
        for dev in record["groups"]:
            struct = dict(dev)
            for key in ("element_names", "element_units"):
                struct[key] = np.array(dev[key], dtype=object)
            for key in ("num", "den", "element_values", "lower", "upper"):
                struct[key] = np.atleast_2d(np.asarray(dev[key], dtype=float))
            data[f"device_{dev['group']}"] = struct
        with open(tmp, "wb") as fh:
            savemat(fh, data, format="5", oned_as="row")
    else:
        tmp.write_text(_yaml_text(record, plain))


def plain_record(record: dict[str, Any], plain) -> dict[str, Any]:
    """``record`` with every array a list (for JSON)."""
    return {
        **{k: plain(v) for k, v in record.items() if k != "groups"},
        "groups": [{k: plain(v) for k, v in dev.items()} for dev in record["groups"]],
    }


_KIND = {"N/m": "spring", "Ns/m": "damper", "kg": "inerter"}


def _yaml_text(record: dict[str, Any], plain) -> str:
    lines = [
        f"# Design {record['name']} at its optimum, exported by `lmopt export` from",
        f"# {record['results_file']} ({record['cost_name']} = {record['cost']:.10g} "
        f"{record['cost_unit']}).",
        "# A groups: fragment: give each group its location; fix every element to evaluate",
        "# the optimum itself.",
    ]
    groups = []
    for dev in record["groups"]:
        elements = {
            n: {"type": _KIND[u], "value": float(v), "bounds": [min(lo, v), max(hi, v)]}
            for n, u, v, lo, hi in zip(
                dev["element_names"],
                dev["element_units"],
                dev["element_values"].tolist(),
                dev["lower"],
                dev["upper"],
                strict=True,
            )
        }
        groups.append(
            {
                "name": dev["group"],
                "networks": [
                    {"name": dev["network"], "expression": dev["expression"], "elements": elements}
                ],
            }
        )
        real = {k: plain(dev[k]) for k in ("A", "B", "C", "D", "E")}
        lines.append(f"# {dev['group']}: {dev['admittance']}")
        lines.extend(
            f"#   {line}"
            for line in yaml.safe_dump(
                {"realisation": real}, sort_keys=False, default_flow_style=None
            ).splitlines()
        )
    body = yaml.safe_dump({"groups": groups}, sort_keys=False, default_flow_style=None)
    return "\n".join(lines) + "\n" + body
