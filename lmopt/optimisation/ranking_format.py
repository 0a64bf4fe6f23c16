"""The printed forms of the ranking (``lmopt compare``): table, markdown, csv, json.

:func:`format_ranking` prints the records of
:func:`~lmopt.optimisation.ranking.rank_records` as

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
from collections.abc import Callable, Iterable
from typing import Any

from lmopt.errors import InputError
from lmopt.formatting import json_safe

FORMATS = ("table", "csv", "markdown", "json")
"""The formats :func:`format_ranking` accepts."""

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
    "flags",
)
"""The fixed columns of the ``csv`` format, in order; the quantities of
:func:`available_columns` (reports, curving, critical speed, constraints) follow."""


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


def _worst(values: list[float]) -> float:
    """The value of largest magnitude over the exports (signed); NaN when none."""
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return max(vals, key=abs) if vals else math.nan


def _flag_text(r: dict) -> str:
    kinds = [f["flag"] for f in r.get("flags", [])]
    return ", ".join(dict.fromkeys(kinds)) or "-"


def _quantity_columns(records: list[dict[str, Any]]) -> list[tuple[str, str, Callable]]:
    """(key, header, value of a record) for every quantity some record holds."""
    out: list[tuple[str, str, Callable]] = []
    seen: dict[str, None] = {}
    for r in records:
        for name in r.get("reports", {}):
            seen.setdefault(f"report:{name}")
        for name in r.get("curving", {}):
            seen.setdefault(f"curving:{name}")
        if "curving_tgamma" in r:
            seen.setdefault("tgamma_curve")
        if "critical_speed_m_s" in r:
            seen.setdefault("critical_speed")
            seen.setdefault("baseline_critical_speed")
        for name in r.get("constraints", {}):
            seen.setdefault(f"constraint:{name}")
        if "nonlinear_critical_speed_m_s" in r:
            seen.setdefault("nonlinear_critical_speed")
            seen.setdefault("nonlinear_comfort_ratio")
    for key in seen:
        kind, _, name = key.partition(":")
        if kind == "report":
            out.append((key, name, lambda r, n=name: r.get("reports", {}).get(n)))
        elif kind == "curving":
            out.append(
                (key, f"curve {name}", lambda r, n=name: _worst(r.get("curving", {}).get(n, [])))
            )
        elif key == "tgamma_curve":
            out.append((key, "T-gamma curve [N]", lambda r: _worst(r.get("curving_tgamma", []))))
        elif key == "critical_speed":
            out.append((key, "critical speed [m/s]", lambda r: r.get("critical_speed_m_s")))
        elif key == "baseline_critical_speed":
            out.append(
                (key, "baseline crit. [m/s]", lambda r: r.get("baseline_critical_speed_m_s"))
            )
        elif key == "nonlinear_critical_speed":
            out.append(
                (key, "nonlinear crit. [m/s]", lambda r: r.get("nonlinear_critical_speed_m_s"))
            )
        elif key == "nonlinear_comfort_ratio":
            out.append(
                (key, "nonlinear/linear comfort", lambda r: r.get("nonlinear_comfort_ratio"))
            )
        else:
            out.append(
                (
                    key,
                    f"{name} (max {{}})",
                    lambda r, n=name: r.get("constraints", {}).get(n),
                )
            )
    return out


def available_columns(records: list[dict[str, Any]]) -> list[str]:
    """The column keys ``--columns`` accepts for these records, in their default order."""
    return [
        *_BASE_COLUMNS,
        *(k for k, _, _ in _quantity_columns(records)),
        "flags",
        "expression",
        "values",
    ]


_BASE_COLUMNS = ("rank", "network", "cost", "baseline", "improvement", "status", "evaluations")


def _select(records: list[dict[str, Any]], columns: list[str] | None) -> list[str]:
    keys = available_columns(records)
    if columns is None:
        return keys
    bad = [c for c in columns if c not in keys]
    if bad:
        raise InputError(
            f"unknown column(s) {', '.join(bad)}; expected some of {', '.join(keys)}",
            key="--columns",
        )
    return list(columns)


def _columns(
    group: list[dict[str, Any]], columns: list[str] | None = None
) -> list[tuple[str, bool, Callable[[dict], str]]]:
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
    limits: dict[str, float] = {}
    for r in group:
        limits.update(r.get("constraint_limits", {}))
    spec: dict[str, tuple[str, bool, Callable[[dict], str]]] = {
        "rank": ("rank", True, lambda r: "-" if r.get("rank") is None else str(r["rank"])),
        "network": ("network", False, lambda r: str(r.get("network", ""))),
        "cost": (f"cost{unit_suffix}", True, cost_cell("cost")),
        "baseline": (f"baseline{unit_suffix}", True, cost_cell("baseline_cost")),
        "improvement": ("improvement %", True, lambda r: _num(r.get("improvement_pct"))),
        "status": ("status", False, lambda r: str(r.get("status", ""))),
        "evaluations": ("evaluations", True, lambda r: str(r.get("n_evaluations", ""))),
        "flags": ("flags", False, _flag_text),
        "expression": ("expression", False, lambda r: str(r.get("expression", ""))),
        "values": ("values", False, _values_text),
    }
    for key, header, value in _quantity_columns(group):
        if key.startswith("constraint:"):
            lim = limits.get(key.partition(":")[2])
            header = header.format(_num(lim)) if lim is not None else header[: -len(" (max {})")]
        spec[key] = (header, True, lambda r, v=value: _num(v(r)))
    return [spec[k] for k in _select(group, columns)]


def _notes(group: list[dict[str, Any]]) -> list[str]:
    """One line per flag, under the table: the advice the flag column only names."""
    return [
        f"  {r.get('network', '')}: {f['flag']}: {f['message']}"
        for r in group
        for f in r.get("flags", [])
    ]


def _group_title(file: str, group: list[dict[str, Any]]) -> str:
    names = sorted({str(r.get("cost_name", "")) for r in group} - {""})
    cost = f"cost: {', '.join(names)}" if names else ""
    count = f"{len(group)} network" + ("" if len(group) == 1 else "s")
    return f"{file} ({count}" + (f", {cost})" if cost else ")")


def _format_table(records: list[dict[str, Any]], columns: list[str] | None = None) -> str:
    blocks = []
    for file, group in _groups(records):
        columns_ = _columns(group, columns)
        rows = [[header for header, _, _ in columns_]]
        rows += [[cell(r) for _, _, cell in columns_] for r in group]
        widths = [max(len(row[i]) for row in rows) for i in range(len(columns_))]
        lines = [_group_title(file, group)]
        for index, row in enumerate(rows):
            cells = [
                text.rjust(width) if right else text.ljust(width)
                for text, width, (_, right, _) in zip(row, widths, columns_, strict=True)
            ]
            lines.append("  ".join(cells).rstrip())
            if index == 0:
                lines.append("  ".join("-" * w for w in widths))
        if columns is None or "flags" in columns:
            notes = _notes(group)
            lines += ["flags:", *notes] if notes else []
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) if blocks else "(no networks)"


def _md_cell(text: str) -> str:
    return text.replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def _format_markdown(records: list[dict[str, Any]], columns: list[str] | None = None) -> str:
    blocks = []
    for file, group in _groups(records):
        columns_ = _columns(group, columns)
        lines = [f"### {_md_cell(_group_title(file, group))}", ""]
        lines.append("| " + " | ".join(_md_cell(h) for h, _, _ in columns_) + " |")
        lines.append("|" + "|".join("---:" if right else ":---" for _, right, _ in columns_) + "|")
        for r in group:
            lines.append("| " + " | ".join(_md_cell(cell(r)) for _, _, cell in columns_) + " |")
        if columns is None or "flags" in columns:
            notes = _notes(group)
            if notes:
                lines += ["", "Flags:", ""] + [f"* {_md_cell(n.strip())}" for n in notes]
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) if blocks else "(no networks)"


def _csv_number(value: Any) -> str:
    if value is None:
        return ""
    x = float(value)
    return "" if math.isnan(x) else repr(x)


def _format_csv(records: list[dict[str, Any]], columns: list[str] | None = None) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    quantities = _quantity_columns(records)
    chosen = None if columns is None else set(_select(records, columns))
    base = [
        c
        for c in CSV_COLUMNS
        if chosen is None or c in chosen | {"file"} or (_CSV_KEY.get(c) in chosen)
    ]
    extra = [(k, v) for k, _, v in quantities if chosen is None or k in chosen]
    writer.writerow(base + [k for k, _ in extra])
    for r in records:
        values = ";".join(f"{n}={_csv_number(v)}" for n, v in r.get("values", {}).items())
        units = ";".join(f"{n}={u}" for n, u in r.get("units", {}).items())
        cells = {
            "file": r.get("file", ""),
            "rank": "" if r.get("rank") is None else r["rank"],
            "network": r.get("network", ""),
            "expression": r.get("expression", ""),
            "cost_name": r.get("cost_name", ""),
            "cost": _csv_number(r.get("cost")),
            "cost_unit": r.get("cost_unit", ""),
            "baseline_cost": _csv_number(r.get("baseline_cost")),
            "improvement_pct": _csv_number(r.get("improvement_pct")),
            "status": r.get("status", ""),
            "n_evaluations": r.get("n_evaluations", ""),
            "values": values,
            "units": units,
            "flags": ";".join(f["flag"] for f in r.get("flags", [])),
        }
        writer.writerow([cells[c] for c in base] + [_csv_number(v(r)) for _, v in extra])
    return buffer.getvalue()


_CSV_KEY = {
    "cost_name": "cost",
    "cost_unit": "cost",
    "baseline_cost": "baseline",
    "improvement_pct": "improvement",
    "n_evaluations": "evaluations",
    "units": "values",
}


def _format_json(records: list[dict[str, Any]], columns: list[str] | None = None) -> str:
    if columns is not None:
        _select(records, columns)  # the same names are accepted; JSON keeps every key
    return json.dumps(json_safe(records), indent=2, allow_nan=False)


def format_ranking(
    records: list[dict[str, Any]], fmt: str, columns: list[str] | None = None
) -> str:
    """Print ranked records.

    Parameters
    ----------
    records:
        Records from :func:`rank_records`.
    fmt:
        ``"table"``, ``"csv"``, ``"markdown"`` or ``"json"`` (see the module
        docstring).
    columns:
        Column keys to show (:func:`available_columns`); default all of them.
        JSON always holds every key of every record.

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
    return formatters[fmt](list(records), columns)


def format_fronts(records: list[dict[str, Any]], fmt: str) -> str:
    """Every network's Pareto front on one table per results file.

    One row per network per weight ``w`` of the sweep (``(1 - w) J1 / J1_base +
    w J2 / J2_base``): the two cost terms at that optimum, in their units, its element
    values and whether it is feasible; the baseline's two terms head the table.
    ``fmt`` as for :func:`format_ranking` (csv: ``file, network, weight, <term1>,
    <term2>, feasible, values``).
    """
    rows: list[dict[str, Any]] = []
    for r in records:
        for pt in r.get("pareto", []):
            rows.append({"file": r.get("file", ""), "network": r["network"], **pt})
    if fmt == "json":
        return json.dumps(json_safe(rows), indent=2, allow_nan=False)
    if not rows:
        return "(no Pareto fronts in these files: run with optimisation.pareto_points or --pareto)"
    terms = list(rows[0]["terms"])
    if fmt == "csv":
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(["file", "network", "weight", *terms, "feasible", "values"])
        for row in rows:
            values = ";".join(f"{n}={_csv_number(v)}" for n, v in row["values"].items())
            writer.writerow(
                [row["file"], row["network"], repr(row["weight"])]
                + [_csv_number(row["terms"].get(t)) for t in terms]
                + [row["feasible"], values]
            )
        return buffer.getvalue()
    header = ["network", "weight", *terms, "feasible", "values"]
    base = next((r.get("pareto_baseline") for r in records if r.get("pareto_baseline")), {})
    body = [
        [
            row["network"],
            f"{row['weight']:.3g}",
            *(_num(row["terms"].get(t)) for t in terms),
            "yes" if row["feasible"] else "NO",
            ", ".join(f"{n}={_num(v)}" for n, v in row["values"].items()),
        ]
        for row in rows
    ]
    if base:
        body.insert(0, ["baseline", "-", *(_num(base.get(t)) for t in terms), "-", ""])
    if fmt == "markdown":
        lines = ["| " + " | ".join(_md_cell(h) for h in header) + " |"]
        lines.append("|:---|---:|" + "---:|" * len(terms) + ":---|:---|")
        lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in body]
        return "\n".join(lines)
    widths = [max(len(str(x[i])) for x in [header, *body]) for i in range(len(header))]
    lines = ["  ".join(str(h).ljust(w) for h, w in zip(header, widths, strict=True)).rstrip()]
    lines.append("  ".join("-" * w for w in widths))
    lines += [
        "  ".join(str(c).ljust(w) for c, w in zip(row, widths, strict=True)).rstrip()
        for row in body
    ]
    return "\n".join(lines)


def split_columns(text: str) -> list[str]:
    """``"rank,report:track_wear(gamma_x1,gamma_y1),flags"`` -> the three column keys:
    commas inside parentheses belong to a term's label."""
    out, depth, cur = [], 0, ""
    for ch in text:
        depth += (ch == "(") - (ch == ")")
        if ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    out.append(cur.strip())
    return [c for c in out if c]
