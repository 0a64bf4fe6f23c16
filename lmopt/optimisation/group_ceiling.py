"""The ceiling of a configuration with device groups: one group at a time, the others held.

The parts of :func:`lmopt.optimisation.ceiling_run.run_groups`: which design is held
(:func:`held_design`, :func:`held_groups`), which groups run (:func:`chosen_groups`,
:func:`check_static`) and the comparison with the stored designs
(:func:`compare_with_designs`).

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

import math
from collections.abc import Sequence

import numpy as np

from lmopt.devices.group_design import GroupDesign
from lmopt.errors import InputError, one_of
from lmopt.io import results as res
from lmopt.model.setup import Setup
from lmopt.optimisation.ceiling import HeldGroups, static_stiffness

__all__ = [
    "check_static",
    "chosen_groups",
    "compare_with_designs",
    "held_design",
    "held_groups",
    "row",
]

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


def row(setup: Setup, design: str, group: str) -> list[GroupDesign]:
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
    for d in row(setup, held.design, group):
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


def chosen_groups(setup: Setup, groups: Sequence[str]) -> list[str]:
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


def check_static(setup: Setup, chosen: Sequence[str]) -> None:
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
