"""The ceiling of a configuration with device groups: one group at a time, the others held.

The ceiling of group ``g`` and order ``d`` is the best configured cost over every device

    Y_g(s) = k_y,g / s + Y_r(s),      Y_r PR, McMillan degree <= d,

on every device of group ``g``, with every other group held at one stored design's
optimised element values: the design ``lmopt compare`` recommends (the design the
recommendation comes from, at its stored optimum; for a recommendation that takes
elements to their limits, the source design with those elements at the bounds it
reached), or the design of lowest cost when nothing is recommended. The held design is
stored with each record (:mod:`lmopt.io.ceiling_results`).

The candidate is evaluated as any grouped design
(:class:`lmopt.optimisation.ceiling.HeldGroupsDevice`): one admittance per device
column, through the frequency engines' block-diagonal form, the state space with every
group's realisation and the stability check. A held group with internal states is
therefore exact too; nothing is folded into ``M0``, ``C0``, ``K0``.

The held design's own network of group ``g`` is one of the candidates of the ceiling of
its order, so that ceiling is never above the held design's cost (to the search's
tolerance). A design whose other groups hold other values is compared too, but the
ceiling does not bound it.
"""

from __future__ import annotations

import logging
import math
import shlex
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from lmopt.devices.group_design import GroupDesign
from lmopt.errors import InputError, one_of
from lmopt.io import results as res
from lmopt.io.ceiling_results import read_group_ceilings, write_ceiling
from lmopt.io.results_store import ResultsLock
from lmopt.model.setup import Setup
from lmopt.optimisation.ceiling import HeldGroups, ceilings, static_stiffness
from lmopt.optimisation.run import results_path

LOG = logging.getLogger("lmopt")

__all__ = ["compare_with_designs", "held_design", "held_groups", "run_groups"]

SAME_VALUES_RTOL = 1e-9
"""A design's other groups hold the held design's values when every one agrees to this."""

GENERIC = 1.0 + 0.37 * np.arange(64)
"""Element values (SI) at which a network's structural McMillan degree is read."""


def _order(net) -> int:
    """The order of a group's network: ``deg Y - 1`` with a spring path, else ``deg Y``."""
    adm = net.rational(GENERIC[: len(net.elements)])
    return adm.degree - 1 if adm.split().k0 > 0.0 else adm.degree


def held_design(setup: Setup, rf: res.ResultsFile) -> tuple[str, str]:
    """``(design, basis)``: the stored design the other groups are held at, and why.

    ``basis`` is ``"recommended"`` (:func:`lmopt.optimisation.recommendation.recommend`
    of the file, as ``lmopt compare`` leads with it) or ``"best"`` (the lowest finite
    stored cost, when nothing is recommended).

    Raises
    ------
    InputError
        The file holds no design of this configuration with a finite cost.
    """
    from lmopt.optimisation.ranking import _is_ranked, rank_records
    from lmopt.optimisation.recommendation import recommend

    known = {d.name for d in setup.networks}
    rec = recommend([r for r in rank_records([rf]) if r["network"] in known], rf.config_text)
    if rec is not None:
        return rec.network, "recommended"
    finite = [
        (float(n.best_cost), name)
        for name, n in rf.networks.items()
        if name in known and _is_ranked(n.status, float(n.best_cost))
    ]
    if not finite:
        raise InputError(
            "the ceiling of a group holds the other groups at a stored design's optimum, but "
            "the results file holds no feasible design of this configuration: run `lmopt "
            "optimise` (with a budget that finds a feasible design) first",
            file=str(rf.path),
        )
    return min(finite)[1], "best"


def held_groups(
    setup: Setup, rf: res.ResultsFile, design: str, basis: str, group: str
) -> HeldGroups:
    """The other groups of ``group``'s ceiling at the stored optimum of ``design``."""
    d = _design(setup, design)
    values = np.asarray(rf.networks[design].best_values, dtype=float)
    adm = d.rational(values)
    held = {
        nm: float(v)
        for nm, v in zip(d.element_names, values, strict=True)
        if not nm.startswith(f"{group}.")
    }
    return HeldGroups(group, design, basis, adm.parts, held, float(rf.networks[design].best_cost))


def _design(setup: Setup, name: str) -> GroupDesign:
    return next(d for d in setup.networks if d.name == name)


def _row(setup: Setup, design: str, group: str) -> list[GroupDesign]:
    """The designs whose other groups hold the same networks as ``design``'s."""
    d = _design(setup, design)
    i = d.groups.index(group)
    others = [n.name for j, n in enumerate(d.networks) if j != i]
    return [
        x for x in setup.networks if [n.name for j, n in enumerate(x.networks) if j != i] == others
    ]


def compare_with_designs(
    setup: Setup, records, networks, held: HeldGroups, k_y: float, k_y_fixed: bool
) -> list[dict]:
    """How close each stored design of ``held.design``'s row gets to the ceiling of its
    group's order: the designs whose other groups hold the held design's networks.

    Returns
    -------
    list of dict
        As :func:`lmopt.optimisation.ceiling_run.compare_with_networks`, ``network`` the
        design and ``expression`` its group's network; ``note`` says when the design's
        other groups hold values other than the held ones (the ceiling then does not
        bound it) and when the ceiling was computed at another held design.
    """
    group = held.group
    rows = []
    for d in _row(setup, held.design, group):
        r = networks.get(d.name)
        if r is None or not math.isfinite(float(r.best_cost)):
            continue
        i = d.groups.index(group)
        net = d.networks[i]
        values = np.asarray(r.best_values, dtype=float)
        order = _order(net)
        degree = net.rational(GENERIC[: len(net.elements)]).degree
        notes = []
        k0 = net.rational(d.split(values)[i]).split().k0
        comparable = (not k_y_fixed) or bool(np.isclose(k0, k_y, rtol=1e-6))
        if not comparable:
            notes.append(f"static stiffness {k0:.4g} N/m differs from the ceiling's k_y")
        own = dict(zip(d.element_names, values, strict=True))
        same = all(
            math.isclose(own.get(nm, math.nan), v, rel_tol=SAME_VALUES_RTOL)
            for nm, v in held.values.items()
        )
        if d.name == held.design:
            notes.append("the held design")
        elif not same:
            notes.append("other groups at its own values: not bounded by the ceiling")
        rec = records.get(order)
        if rec is None:
            notes.append(f"no ceiling of order {order} computed")
        elif rec.held_design != held.design:
            notes.append(f"ceiling computed with {rec.held_design} held")
        ceil = rec.cost if (rec is not None and comparable) else float("nan")
        rows.append(
            {
                "network": d.name,
                "expression": net.expression,
                "n_elements": len(net.elements),
                "degree": degree,
                "order": order,
                "cost": float(r.best_cost),
                "ceiling": ceil,
                "gap_pct": (
                    100.0 * (float(r.best_cost) - ceil) / ceil if np.isfinite(ceil) else np.nan
                ),
                "note": "; ".join(notes),
            }
        )
    return sorted(rows, key=lambda row: (row["n_elements"], row["cost"], row["network"]))


def _chosen(setup: Setup, groups: Sequence[str]) -> list[str]:
    """The groups to run, in configuration order (InputError naming ``--group``)."""
    names = [g.name for g in setup.config.groups]
    for g in groups:
        if g not in names:
            raise InputError(
                f"--group {g}: the configuration has no device group '{g}'; expected "
                + one_of(g, names),
                file=str(setup.config.path),
                key="--group",
            )
    return [n for n in names if not groups or n in set(groups)]


def _check_static(setup: Setup, chosen: Sequence[str]) -> None:
    """Every chosen group's networks carry the static stiffness ``k_y`` (InputError naming
    the group's networks and the groups that do)."""
    ok, missing = [], []
    for g in (x.name for x in setup.config.groups):
        try:
            static_stiffness(setup, group=g)
            ok.append(g)
        except InputError:
            missing.append(g)
    bad = [g for g in chosen if g in missing]
    if bad:
        key = next(x.key for x in setup.config.groups if x.name == bad[0])
        hint = (
            "choose the groups that have one with " + " ".join(f"--group {g}" for g in ok)
            if ok
            else "no group has one"
        )
        raise InputError(
            f"the ceiling of a group is its static stiffness k_y/s beside any passive "
            f"remainder, but no network of group '{bad[0]}' has an element 'k_y': name the "
            f"static spring of its networks k_y, or {hint}",
            file=str(setup.config.path),
            key=f"{key}.networks",
        )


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
    from lmopt.optimisation.ceiling_run import _record_dict, record_of

    log = log or LOG.info
    config = setup.config
    chosen = _chosen(setup, groups)
    _check_static(setup, chosen)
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
                for d in _row(setup, design, g)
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
