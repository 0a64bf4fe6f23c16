"""Ranking of optimised networks, as printed by ``lmopt compare``.

:func:`rank_records` turns one or more :class:`~lmopt.io.results.ResultsFile` into
records, one per network per file, ranked within each file by optimal cost
(ascending). Networks whose status is ``"infeasible"`` or ``"failed"``, or whose
cost is not finite, come last and have no rank (``None``).

Each record is a dict with the keys

=================  ===========================================================
``rank``           1, 2, ... within its file; ``None`` for unranked networks
``network``        network name
``expression``     series-parallel expression
``cost_name``      name of the cost
``cost``           optimal cost, in ``cost_unit``
``cost_unit``      unit of the cost
``baseline_cost``  cost of the baseline, in ``cost_unit``
``improvement_pct`` improvement over the baseline, %
``values``         dict element name -> optimal value, SI units
``units``          dict element name -> SI unit
``status``         ``"converged"``, ``"budget"``, ``"infeasible"`` or ``"failed"``
``n_evaluations``  number of cost evaluations
``file``           the results file
=================  ===========================================================

:func:`format_ranking` prints records as

``table``
    aligned columns for a terminal, grouped per file under a line naming the
    file; numbers with 4 significant figures, values as ``ky=2.55e+05 N/m``.
``markdown``
    the same, one GitHub table per file under a ``### <file>`` heading.
``csv``
    one row per network per file, columns ``file, rank, network, expression,
    cost_name, cost, cost_unit, baseline_cost, improvement_pct, status,
    n_evaluations, values, units``. ``values`` is ``name=value`` pairs joined by
    ``;`` with values at full precision (``ky=255000.0;cy=1234.5``), ``units`` is
    ``name=unit`` pairs likewise (``ky=N/m;cy=N s/m``). Missing numbers (NaN) and
    ranks are empty cells.
``json``
    the list of records (indent 2), with NaN and infinite numbers as ``null``.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any

from lmopt.errors import InputError
from lmopt.formatting import json_safe

if TYPE_CHECKING:
    from lmopt.io.results import ResultsFile

FORMATS = ("table", "csv", "markdown", "json")
"""The formats :func:`format_ranking` accepts."""

_UNRANKED_STATUS = frozenset({"infeasible", "failed"})

CSV_COLUMNS = (
    "file",
    "rank",
    "network",
    "expression",
    "cost_name",
    "cost",
    "cost_unit",
    "baseline_cost",
    "improvement_pct",
    "status",
    "n_evaluations",
    "values",
    "units",
)
"""The columns of the ``csv`` format, in order."""


def _natural_key(name: str) -> list[Any]:
    """Sort ``L2`` before ``L10``."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", name)]


def _is_ranked(status: str, cost: float) -> bool:
    return status not in _UNRANKED_STATUS and math.isfinite(cost)


def rank_records(files: list[ResultsFile]) -> list[dict[str, Any]]:
    """One record per network per file, ranked by cost within each file.

    Parameters
    ----------
    files:
        Results files as read by :func:`lmopt.io.results.read_results`.

    Returns
    -------
    list of dict
        The records (keys in the module docstring), file by file in the order
        given; within a file ranked networks by ascending cost (ties by name),
        then the unranked ones (infeasible, failed or non-finite cost) by name.
    """
    records: list[dict[str, Any]] = []
    for results in files:
        networks = list(results.networks.values())

        def key(net: Any) -> tuple[Any, ...]:
            cost = float(net.best_cost)
            ranked = _is_ranked(net.status, cost)
            return (not ranked, cost if ranked else 0.0, _natural_key(net.name))

        rank = 0
        for net in sorted(networks, key=key):
            cost = float(net.best_cost)
            if _is_ranked(net.status, cost):
                rank += 1
                this_rank: int | None = rank
            else:
                this_rank = None
            records.append(
                {
                    "rank": this_rank,
                    "network": net.name,
                    "expression": net.expression,
                    "cost_name": net.cost_name,
                    "cost": cost,
                    "cost_unit": net.cost_unit,
                    "baseline_cost": float(net.baseline_cost),
                    "improvement_pct": float(net.improvement_pct),
                    "values": {
                        str(n): float(v)
                        for n, v in zip(net.element_names, net.best_values, strict=True)
                    },
                    "units": {
                        str(n): str(u) for n, u in zip(net.element_names, net.units, strict=True)
                    },
                    "status": net.status,
                    "n_evaluations": int(net.n_evaluations),
                    "file": str(results.path),
                }
            )
    return records


def top_records(records: list[dict[str, Any]], k: int) -> list[dict[str, Any]]:
    """The records ranked 1..k within each file (all records for ``k <= 0``)."""
    if k <= 0:
        return list(records)
    return [r for r in records if r.get("rank") is not None and r["rank"] <= k]


# ----------------------------------------------------------------------------- formatting


def _num(value: Any) -> str:
    """4 significant figures; ``-`` for a missing number."""
    if value is None:
        return "-"
    x = float(value)
    return "-" if math.isnan(x) else f"{x:.4g}"


def _values_text(record: dict[str, Any]) -> str:
    units = record.get("units", {})
    parts = []
    for name, value in record.get("values", {}).items():
        unit = units.get(name, "")
        parts.append(f"{name}={_num(value)}" + (f" {unit}" if unit else ""))
    return ", ".join(parts)


def _groups(records: Iterable[dict[str, Any]]) -> list[tuple[str, list[dict[str, Any]]]]:
    """Records grouped by file, files in order of first appearance."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for record in records:
        groups.setdefault(str(record.get("file", "")), []).append(record)
    return list(groups.items())


def _columns(group: list[dict[str, Any]]) -> list[tuple[str, bool, Callable[[dict], str]]]:
    """(header, right aligned, cell) for the table and markdown formats."""
    units = {r.get("cost_unit", "") for r in group}
    shared = units.pop() if len(units) == 1 else None

    def cost_cell(key: str) -> Callable[[dict], str]:
        def cell(r: dict) -> str:
            text = _num(r.get(key))
            unit = r.get("cost_unit", "")
            return text if shared is not None or not unit else f"{text} {unit}"

        return cell

    unit_suffix = f" [{shared}]" if shared else ""
    return [
        ("rank", True, lambda r: "-" if r.get("rank") is None else str(r["rank"])),
        ("network", False, lambda r: str(r.get("network", ""))),
        (f"cost{unit_suffix}", True, cost_cell("cost")),
        (f"baseline{unit_suffix}", True, cost_cell("baseline_cost")),
        ("improvement %", True, lambda r: _num(r.get("improvement_pct"))),
        ("status", False, lambda r: str(r.get("status", ""))),
        ("evaluations", True, lambda r: str(r.get("n_evaluations", ""))),
        ("expression", False, lambda r: str(r.get("expression", ""))),
        ("values", False, _values_text),
    ]


def _group_title(file: str, group: list[dict[str, Any]]) -> str:
    names = sorted({str(r.get("cost_name", "")) for r in group} - {""})
    cost = f"cost: {', '.join(names)}" if names else ""
    count = f"{len(group)} network" + ("" if len(group) == 1 else "s")
    return f"{file} ({count}" + (f", {cost})" if cost else ")")


def _format_table(records: list[dict[str, Any]]) -> str:
    blocks = []
    for file, group in _groups(records):
        columns = _columns(group)
        rows = [[header for header, _, _ in columns]]
        rows += [[cell(r) for _, _, cell in columns] for r in group]
        widths = [max(len(row[i]) for row in rows) for i in range(len(columns))]
        lines = [_group_title(file, group)]
        for index, row in enumerate(rows):
            cells = [
                text.rjust(width) if right else text.ljust(width)
                for text, width, (_, right, _) in zip(row, widths, columns, strict=True)
            ]
            lines.append("  ".join(cells).rstrip())
            if index == 0:
                lines.append("  ".join("-" * w for w in widths))
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) if blocks else "(no networks)"


def _md_cell(text: str) -> str:
    return text.replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def _format_markdown(records: list[dict[str, Any]]) -> str:
    blocks = []
    for file, group in _groups(records):
        columns = _columns(group)
        lines = [f"### {_md_cell(_group_title(file, group))}", ""]
        lines.append("| " + " | ".join(_md_cell(h) for h, _, _ in columns) + " |")
        lines.append("|" + "|".join("---:" if right else ":---" for _, right, _ in columns) + "|")
        for r in group:
            lines.append("| " + " | ".join(_md_cell(cell(r)) for _, _, cell in columns) + " |")
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) if blocks else "(no networks)"


def _csv_number(value: Any) -> str:
    if value is None:
        return ""
    x = float(value)
    return "" if math.isnan(x) else repr(x)


def _format_csv(records: list[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for r in records:
        values = ";".join(f"{n}={_csv_number(v)}" for n, v in r.get("values", {}).items())
        units = ";".join(f"{n}={u}" for n, u in r.get("units", {}).items())
        writer.writerow(
            [
                r.get("file", ""),
                "" if r.get("rank") is None else r["rank"],
                r.get("network", ""),
                r.get("expression", ""),
                r.get("cost_name", ""),
                _csv_number(r.get("cost")),
                r.get("cost_unit", ""),
                _csv_number(r.get("baseline_cost")),
                _csv_number(r.get("improvement_pct")),
                r.get("status", ""),
                r.get("n_evaluations", ""),
                values,
                units,
            ]
        )
    return buffer.getvalue()


def _format_json(records: list[dict[str, Any]]) -> str:
    return json.dumps(json_safe(records), indent=2, allow_nan=False)


def format_ranking(records: list[dict[str, Any]], fmt: str) -> str:
    """Print ranked records.

    Parameters
    ----------
    records:
        Records from :func:`rank_records`.
    fmt:
        ``"table"``, ``"csv"``, ``"markdown"`` or ``"json"`` (see the module
        docstring).

    Returns
    -------
    str
        The text; csv ends with a newline, the others do not.

    Raises
    ------
    InputError
        ``fmt`` is not one of :data:`FORMATS`.
    """
    formatters = {
        "table": _format_table,
        "csv": _format_csv,
        "markdown": _format_markdown,
        "json": _format_json,
    }
    if fmt not in formatters:
        raise InputError(
            f"unknown output format {fmt!r}; expected one of {', '.join(FORMATS)}", key="format"
        )
    return formatters[fmt](list(records))
