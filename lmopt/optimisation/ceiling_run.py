"""A ceiling run: search each order, realise it, store it, compare the networks with it.

:func:`run` is what ``lmopt ceiling`` calls: the ceilings of :mod:`lmopt.optimisation.ceiling`
for the requested orders, each realised by :func:`lmopt.devices.synthesis.realise` and
written to ``/ceiling/d<k>`` of the configuration's results file
(:mod:`lmopt.io.ceiling_results`), and the table that says how close each optimised
network gets to the ceiling of its order (:func:`compare_with_networks`). With device
groups, :func:`run_groups`: each group's ceiling with the other groups held at the
recommended design's optimum (:mod:`lmopt.optimisation.group_ceiling`), under
``/ceiling/<group>/d<k>``.
"""

from __future__ import annotations

import logging
import math
import shlex
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from lmopt.config import load_config
from lmopt.devices.networks import network_from_mapping
from lmopt.devices.synthesis import realise
from lmopt.errors import InputError
from lmopt.io import results as res
from lmopt.io.ceiling_results import (
    CeilingRecord,
    read_ceilings,
    read_group_ceilings,
    write_ceiling,
)
from lmopt.io.output_folder import check_not_a_file
from lmopt.io.results_lock import ResultsLock
from lmopt.model.setup import Setup, prepare
from lmopt.optimisation.ceiling import CeilingResult, HeldGroups, ceilings, static_stiffness
from lmopt.optimisation.group_ceiling import (
    check_static,
    chosen_groups,
    compare_with_designs,
    held_design,
    held_groups,
    row,
)
from lmopt.optimisation.run import new_results_file, results_path

LOG = logging.getLogger("lmopt")

__all__ = [
    "compare_with_networks",
    "format_summary",
    "network_order",
    "record_of",
    "run",
    "run_groups",
]


def record_of(result: CeilingResult, held: HeldGroups | None = None) -> CeilingRecord:
    """The stored form of a ceiling, with its Bott-Duffin realisation (when it succeeds).

    The realisation's check (``realisation_error``) compares the network's ``Y(s)``,
    evaluated from its tree, with the ceiling's on a grid over eight decades. ``held``: a
    group's ceiling, stored with the group and the design the other groups keep.
    """
    names: list[str] = []
    types: list[str] = []
    values: list[float] = []
    expression, err, message = "", float("nan"), ""
    if result.feasible:
        try:
            r = realise(result.admittance, name=f"ceiling_d{result.degree}")
            expression, err = r.expression, r.max_rel_error
            for nm, (kind, v) in r.elements.items():
                names.append(nm)
                types.append(kind)
                values.append(v)
            if r.polished:
                message = "element values refined by least squares"
        except ArithmeticError as exc:
            message = f"synthesis failed: {exc}"
    extra = {}
    if held is not None:
        extra = {
            "group": held.group,
            "held_design": held.design,
            "held_basis": held.basis,
            "held_cost": float(held.cost),
            "held_values": dict(held.values),
        }
    return CeilingRecord(
        **extra,
        degree=result.degree,
        device_order=result.device_order,
        total_degree=result.total_degree,
        family=result.family,
        cost=result.cost,
        cost_name=result.cost_name,
        cost_unit=result.cost_unit,
        feasible=result.feasible,
        k_y=result.k_y,
        k_y_fixed=result.k_y_fixed,
        passive=result.passive,
        certificate=result.certificate,
        passivity_reason=result.passivity_reason,
        n_evaluations=result.n_evaluations,
        wall_s=result.wall_s,
        num=result.admittance.num,
        den=result.admittance.den,
        expression=expression,
        element_names=names,
        element_types=types,
        element_values=np.array(values),
        realisation_error=err,
        synthesis_message=message,
    )


_KIND_OF_UNIT = {"N/m": "spring", "Ns/m": "damper", "kg": "inerter"}


def network_order(expression: str, element_names: Sequence[str], units: Sequence[str]):
    """``(McMillan degree of Y, has a spring path)`` of a stored network, at generic values.

    The degree is structural: element values ``1 + 0.37 i`` (in SI units) avoid accidental
    pole-zero cancellations that an optimum at a bound can show.
    """
    elements = {
        nm: {"type": _KIND_OF_UNIT[u], "value": 1.0 + 0.37 * i}
        for i, (nm, u) in enumerate(zip(element_names, units, strict=True))
    }
    net = network_from_mapping({"name": "n", "expression": expression, "elements": elements})
    adm = net.rational()
    return adm.degree, adm.split().k0 > 0.0


def compare_with_networks(records, networks, *, k_y: float, k_y_fixed: bool) -> list[dict]:
    """How close each optimised network gets to the ceiling of its order.

    Parameters
    ----------
    records : dict of int -> CeilingRecord
        The ceilings by order ``d``.
    networks : dict of str -> lmopt.io.results.NetworkResult
        The optimised networks (a results file's ``networks``).
    k_y, k_y_fixed
        The ceilings' static stiffness (N/m) and whether it was fixed.

    Returns
    -------
    list of dict
        Per network: ``network``, ``expression``, ``n_elements``, ``degree`` (of its Y),
        ``order`` (``d = degree - 1`` for a network with a spring path), ``cost``,
        ``ceiling`` (cost of the ceiling of that order, NaN when not computed or not
        comparable), ``gap_pct`` (``100 (cost - ceiling) / ceiling``) and ``note``.
    """
    rows = []
    for name, r in networks.items():
        degree, spring = network_order(r.expression, r.element_names, r.units)
        order = degree - 1 if spring else degree
        note = ""
        elements = {
            nm: {"type": _KIND_OF_UNIT[u], "value": float(v)}
            for nm, u, v in zip(r.element_names, r.units, r.best_values, strict=True)
        }
        k0 = (
            network_from_mapping({"name": name, "expression": r.expression, "elements": elements})
            .rational()
            .split()
            .k0
        )
        comparable = (not k_y_fixed) or np.isclose(k0, k_y, rtol=1e-6)
        if not comparable:
            note = f"static stiffness {k0:.4g} N/m differs from the ceiling's k_y"
        rec = records.get(order)
        ceil = rec.cost if (rec is not None and comparable) else float("nan")
        if rec is None:
            note = note or f"no ceiling of order {order} computed"
        rows.append(
            {
                "network": name,
                "expression": r.expression,
                "n_elements": len(r.element_names),
                "degree": degree,
                "order": order,
                "cost": r.best_cost,
                "ceiling": ceil,
                "gap_pct": 100.0 * (r.best_cost - ceil) / ceil if np.isfinite(ceil) else np.nan,
                "note": note,
            }
        )
    return sorted(rows, key=lambda row: (row["n_elements"], row["cost"], row["network"]))


def run_config(
    config: str | Path,
    output_dir: str | Path,
    degrees: Sequence[int],
    *,
    quick: bool = False,
    groups: Sequence[str] = (),
) -> dict:
    """``lmopt ceiling``: check the output folder, load and prepare ``config``, :func:`run`."""
    check_not_a_file(output_dir, "the results file")
    return run(prepare(load_config(config)), output_dir, degrees, quick=quick, groups=groups)


def run(
    setup: Setup,
    output_dir,
    degrees: Sequence[int],
    *,
    quick: bool = False,
    log: Callable[[str], None] | None = None,
    groups: Sequence[str] = (),
) -> dict:
    """Ceilings of ``degrees`` for one configuration, stored in ``DIR/<name>.h5``.

    When the results file exists (``lmopt optimise`` wrote it for the same
    configuration), its optimised networks are the warm starts and the comparison;
    otherwise the file is created holding the ceilings only. A configuration with
    ``groups`` takes :func:`run_groups` (``groups``: the groups to run, default every
    one).

    Returns
    -------
    dict
        ``results_file``, ``ceilings`` (one dict per order) and ``networks`` (the rows of
        :func:`compare_with_networks`); with groups, :func:`run_groups`'s.

    Raises
    ------
    InputError
        When the results file was written for another configuration, or ``groups`` is
        given for a configuration without groups.
    """
    if setup.config.groups:
        return run_groups(setup, output_dir, degrees, quick=quick, log=log, groups=groups)
    if groups:
        raise InputError(
            f"--group {groups[0]} names a device group, but the configuration has one "
            "location and no 'groups' section: leave out --group (the ceiling is then "
            "that of its one group)",
            file=str(setup.config.path),
            key="--group",
        )
    log = log or LOG.info
    config = setup.config
    path = results_path(config, Path(output_dir))
    Path(output_dir).mkdir(parents=True, exist_ok=True)
    with ResultsLock(path, shlex.join(sys.argv)):  # one writer of the file at a time
        networks: dict = {}
        if path.exists():
            rf = res.read_results(path)
            if rf.config_sha256 != config.sha256:
                raise InputError(
                    "the results file was written for another version of the configuration; "
                    "the ceiling is compared with its networks, so run `lmopt optimise "
                    "--overwrite` first or choose another output folder",
                    file=str(path),
                )
            networks = rf.networks
        else:
            new_results_file(path, config)
        by_name = {n.name: n for n in setup.networks}
        warm = [
            (name, by_name[name].rational(r.best_values))
            for name, r in networks.items()
            if name in by_name and np.isfinite(r.best_cost)
        ]
        for result in ceilings(setup, degrees, warm_starts=warm, quick=quick, log=log):
            rec = record_of(result)
            write_ceiling(path, rec)
            same = "" if rec.device_order == rec.degree else f"the device of d={rec.device_order}, "
            log(
                f"{config.name} ceiling d={rec.degree}: cost {rec.cost:.6g} {rec.cost_unit}, {same}"
                f"Y of degree {rec.total_degree}, realised with {rec.n_elements} elements "
                f"(max rel. error {rec.realisation_error:.1e})"
            )
    records = read_ceilings(path)
    static = static_stiffness(setup)
    rows = compare_with_networks(records, networks, k_y=static.value, k_y_fixed=static.fixed)
    return {
        "config": str(config.path),
        "results_file": str(path),
        "ceilings": [_record_dict(r) for r in records.values() if r.degree in set(degrees)],
        "networks": rows,
    }


def run_groups(
    setup: Setup,
    output_dir,
    degrees: Sequence[int],
    *,
    quick: bool = False,
    log: Callable[[str], None] | None = None,
    groups: Sequence[str] = (),
) -> dict:
    """Each chosen group's ceilings of ``degrees``, the other groups held at the file's
    recommended design, stored under ``/ceiling/<group>/d<k>`` of ``DIR/<name>.h5``.

    Returns
    -------
    dict
        ``results_file``, ``ceilings`` (one dict per group and order, with ``group``) and
        ``groups``: per group ``group``, ``held_design``, ``held_basis``, ``held_cost``,
        ``held_values``, ``k_y``, ``k_y_fixed`` and ``networks`` (the rows of
        :func:`compare_with_designs`).

    Raises
    ------
    InputError
        An unknown group, no results file yet, or one written for another configuration.
    """
    log = log or LOG.info
    config = setup.config
    chosen = chosen_groups(setup, groups)
    check_static(setup, chosen)
    path = results_path(config, Path(output_dir))
    if not path.exists():
        raise InputError(
            "the ceiling of a device group holds the other groups at the optimised values "
            "of a stored design, and there is no results file yet: run `lmopt optimise "
            f"{config.path} -o {output_dir}` first, then the ceiling with the same output "
            "folder",
            file=str(path),
        )
    with ResultsLock(path, shlex.join(sys.argv)):  # one writer of the file at a time
        rf = res.read_results(path)
        if rf.config_sha256 != config.sha256:
            raise InputError(
                "the results file was written for another configuration (or another "
                "version of it); the ceiling holds the other groups at its stored optimum, "
                "so run `lmopt optimise --overwrite` first or choose another output folder",
                file=str(path),
            )
        design, basis = held_design(setup, rf)
        held = {g: held_groups(setup, rf, design, basis, g) for g in chosen}
        for g in chosen:
            h = held[g]
            i = setup.location.groups.index(g)
            own = [(design, h.admittances[i])]
            warm = own + [
                (d.name, d.rational(rf.networks[d.name].best_values).parts[i])
                for d in row(setup, design, g)
                if d.name != design
                and d.name in rf.networks
                and math.isfinite(float(rf.networks[d.name].best_cost))
            ]
            log(
                f"{config.name} ceiling of group {g}: the other groups at {design}'s optimum "
                f"({basis}, cost {h.cost:.6g})"
            )
            for result in ceilings(setup, degrees, warm_starts=warm, quick=quick, log=log, held=h):
                rec = record_of(result, h)
                write_ceiling(path, rec)
                same = (
                    ""
                    if rec.device_order == rec.degree
                    else f"the device of d={rec.device_order}, "
                )
                log(
                    f"{config.name} ceiling of group {g} d={rec.degree}: cost {rec.cost:.6g} "
                    f"{rec.cost_unit}, {same}Y of degree {rec.total_degree}, realised with "
                    f"{rec.n_elements} elements (max rel. error {rec.realisation_error:.1e})"
                )
    stored = read_group_ceilings(path)
    out_groups, flat = [], []
    wanted = set(degrees)
    for g in chosen:
        records = stored.get(g, {})
        static = static_stiffness(setup, group=g)
        h = held[g]
        rows = compare_with_designs(setup, records, rf.networks, h, static.value, static.fixed)
        mine = []
        for r in records.values():
            if r.degree in wanted:
                dct = {"group": g, **_record_dict(r)}
                mine.append(dct)
                flat.append(dct)
        out_groups.append(
            {
                "group": g,
                "held_design": h.design,
                "held_basis": h.basis,
                "held_cost": h.cost,
                "held_values": h.values,
                "k_y": static.value,
                "k_y_fixed": static.fixed,
                "ceilings": mine,
                "networks": rows,
            }
        )
    return {
        "config": str(config.path),
        "results_file": str(path),
        "ceilings": flat,
        "groups": out_groups,
        "networks": [],
    }


def _record_dict(r: CeilingRecord) -> dict:
    return {
        "degree": r.degree,
        "device_order": r.device_order,
        "total_degree": r.total_degree,
        "family": r.family,
        "cost": r.cost,
        "cost_unit": r.cost_unit,
        "feasible": r.feasible,
        "passive": r.passive,
        "k_y": r.k_y,
        "k_y_fixed": r.k_y_fixed,
        "num": [float(v) for v in r.num],
        "den": [float(v) for v in r.den],
        "expression": r.expression,
        "n_elements": r.n_elements,
        "elements": {
            n: {"type": t, "value": float(v)}
            for n, t, v in zip(r.element_names, r.element_types, r.element_values, strict=True)
        },
        "realisation_error": r.realisation_error,
        "synthesis_message": r.synthesis_message,
        "n_evaluations": r.n_evaluations,
        "wall_s": r.wall_s,
    }


def _g(x: float) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x:.6g}"


def format_summary(summary: dict) -> str:
    """Two plain-text tables: the ceilings, then each network against its order's ceiling;
    with device groups, the two per group, each headed by the design held."""
    if summary.get("groups"):
        blocks = []
        for g in summary["groups"]:
            held = ", ".join(f"{k} = {v:.4g}" for k, v in g["held_values"].items())
            head = (
                f"{summary['results_file']}: ceiling of group {g['group']} (best "
                f"positive-real device of each order on its devices), the other groups held "
                f"at {g['held_design']}'s optimum ({g['held_basis']}, cost "
                f"{_g(g['held_cost'])}): {held}"
            )
            sub = {
                "results_file": "",
                "ceilings": g["ceilings"],
                "networks": g["networks"],
                "grouped": True,
            }
            body = format_summary(sub).splitlines()[1:]
            blocks.append("\n".join([head, *body]))
        return "\n\n".join(blocks) + "\n"
    lines = [f"{summary['results_file']}: ceiling (best positive-real device of each order)"]
    head = ["order d", "device", "deg Y", "cost", "family", "realised", "elements"]
    head += ["max rel err"]
    head += ["KYP"]
    rows = []
    unit = ""
    for c in summary["ceilings"]:
        unit = c["cost_unit"]
        rows.append(
            [
                str(c["degree"]),
                "same" if c["device_order"] == c["degree"] else f"as d={c['device_order']}",
                str(c["total_degree"]),
                _g(c["cost"]),
                c["family"],
                c["expression"] or (c["synthesis_message"] or "-"),
                str(c["n_elements"]) if c["expression"] else "-",
                f"{c['realisation_error']:.1e}" if c["expression"] else "-",
                "passive" if c["passive"] else "NOT passive",
            ]
        )
    head[3] = f"cost [{unit}]"
    lines += _table(head, rows)
    if summary["networks"]:
        lines.append("")
        lines.append(
            "designs against the ceiling of their group's order (order = deg Y_g - 1 beside k_y)"
            if summary.get("grouped")
            else "networks against the ceiling of their order (order = deg Y - 1 beside k_y)"
        )
        nrows = [
            [
                r["network"],
                str(r["n_elements"]),
                str(r["degree"]),
                str(r["order"]),
                _g(r["cost"]),
                _g(r["ceiling"]),
                "-" if not np.isfinite(r["gap_pct"]) else f"{r['gap_pct']:.4g}",
                r["note"],
            ]
            for r in summary["networks"]
        ]
        lines += _table(
            ["network", "elements", "deg Y", "order", "cost", "ceiling", "gap %", "note"], nrows
        )
    return "\n".join(lines) + "\n"


def _table(head: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max([len(h)] + [len(r[i]) for r in rows]) for i, h in enumerate(head)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    out = [fmt.format(*head).rstrip(), fmt.format(*("-" * w for w in widths)).rstrip()]
    out += [fmt.format(*r).rstrip() for r in rows]
    return out
