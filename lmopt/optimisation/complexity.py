"""Best cost against complexity across the networks of one run, as ``lmopt compare`` prints it.

A larger network contains the smaller ones as limits of its element values (an
element in series going to infinity is a rigid link, one in parallel going to
0 is removed), so its best cost can be no worse than theirs. Where a results
file says otherwise, the larger network's search is under-converged (or its
bounds keep it too far from the limit): that is flagged, never reported as a
finding about the network.

* :func:`complexity_table` gives, for each number of elements and of
  inerters, the best network and its cost, flagging a row that is worse than a
  row it contains.
* :func:`under_converged` compares every network with each network of the file
  it contains (:func:`lmopt.devices.containment.contained_networks`).
* :func:`reduction_groups` groups networks whose optimum reduces to the same
  simpler network: elements at a bound are taken to their limit (lower bound:
  removed, 0; upper bound: rigid, infinity) and the network reduced.

Element counts include every element of the device, the parallel spring
(``k_y``) too. The functions take result objects with the attributes of
:class:`lmopt.io.results.NetworkResult` (``name``, ``expression``,
``element_names``, ``units``, ``lower``, ``upper``, ``best_values``,
``best_cost``, ``status``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from lmopt.devices.containment import Limit, contained_networks, reduce_network
from lmopt.devices.grammar import parse_expression
from lmopt.devices.networks import ELEMENT_KINDS, Element, Network

__all__ = [
    "BOUND_RTOL",
    "COST_RTOL",
    "ComplexityRow",
    "ReductionGroup",
    "UnderConverged",
    "complexity_report",
    "complexity_table",
    "format_complexity",
    "key_expression",
    "network_of",
    "reduced_at_bounds",
    "reduction_groups",
    "under_converged",
]

COST_RTOL = 1e-3
"""A larger network is flagged when its cost exceeds a contained one's by more than this
fraction (0.1 %): the finite bounds let it approach the limit only to about that."""

BOUND_RTOL = 1e-2
"""An element value within 1 % of a bound is taken to be at it."""

_UNIT_KINDS = {u.replace(" ", ""): k for k, u in ELEMENT_KINDS.items()}
_UNRANKED = frozenset({"infeasible", "failed"})


class _Result(Protocol):
    name: str
    expression: str
    element_names: list[str]
    units: list[str]
    lower: np.ndarray
    upper: np.ndarray
    best_values: np.ndarray
    best_cost: float
    status: str


def _cost(r: _Result) -> float:
    c = float(r.best_cost)
    return c if r.status not in _UNRANKED and math.isfinite(c) else math.nan


def network_of(result: _Result) -> Network | None:
    """The series-parallel network of a result (bounds and best values from the result).

    Returns ``None`` for a fixed admittance or an expression that does not parse.
    """
    if result.expression.startswith("Y(s)"):
        return None
    try:
        tree = parse_expression(result.expression)
    except ValueError:
        return None
    elements = []
    for name, unit, lo, hi, v in zip(
        result.element_names,
        result.units,
        result.lower,
        result.upper,
        result.best_values,
        strict=True,
    ):
        kind = _UNIT_KINDS.get(str(unit).replace(" ", ""))
        if kind is None:
            return None
        elements.append(Element(str(name), kind, float(v), float(lo), float(hi)))
    by_name = {e.name: e for e in elements}
    ordered = tuple(by_name[n] for n in tree.element_names())
    return Network(result.name, result.expression, ordered, tree=tree)


def _n_inerters(net: Network) -> int:
    return sum(e.kind == "inerter" for e in net.elements)


@dataclass(frozen=True)
class UnderConverged:
    """A network whose best cost is worse than that of a network it contains.

    ``excess_pct`` is ``100 (cost / contained_cost - 1)``. ``bound_limited`` is
    True when the network's search was warm-started from the contained
    network's optimum and that start point itself cost more than the contained
    optimum by over ``rtol``: the limit lies outside the bounds (e.g. a series
    damper at its upper bound is not yet rigid), so wider bounds, not a larger
    budget, would close the gap.
    """

    network: str
    contained: str
    cost: float
    contained_cost: float
    excess_pct: float
    bound_limited: bool = False


def _warm_cost(result: _Result, source: str) -> float:
    """Lowest cost of the warm starts from ``source`` in ``result`` (NaN if none)."""
    extra = getattr(result, "extra", None) or {}
    if "warm_start_from" not in extra or "warm_start_cost" not in extra:
        return math.nan
    names = [n.decode() if isinstance(n, bytes) else str(n) for n in extra["warm_start_from"]]
    costs = [float(c) for n, c in zip(names, extra["warm_start_cost"], strict=True) if n == source]
    return min(costs) if costs else math.nan


def _parsed(
    results: Sequence[_Result], networks: Sequence[Network | None] | None
) -> Sequence[Network | None]:
    """:func:`network_of` of each result, unless the caller parsed them already."""
    return [network_of(r) for r in results] if networks is None else networks


def under_converged(
    results: Sequence[_Result],
    rtol: float = COST_RTOL,
    *,
    networks: Sequence[Network | None] | None = None,
) -> list[UnderConverged]:
    """Networks worse than a network of the same file they contain, worst excess first.

    ``networks``: :func:`network_of` of each result, when the caller has them.
    """
    parsed = _parsed(results, networks)
    nets = {r.name: n for r, n in zip(results, parsed, strict=True) if n is not None}
    costs = {r.name: _cost(r) for r in results}
    by_name = {r.name: r for r in results}
    flags: dict[str, UnderConverged] = {}
    for name, cs in contained_networks(list(nets.values())).items():
        for c in cs:
            big, small = costs[name], costs[c.smaller]
            if not math.isfinite(small):
                continue
            if math.isfinite(big) and big <= small + rtol * abs(small):
                continue
            excess = 100.0 * (big / small - 1.0) if math.isfinite(big) and small else math.inf
            old = flags.get(name)
            if old is None or excess > old.excess_pct:
                bounded = _warm_cost(by_name[name], c.smaller) > small + rtol * abs(small)
                flags[name] = UnderConverged(name, c.smaller, big, small, excess, bounded)
    return sorted(flags.values(), key=lambda f: (-f.excess_pct, f.network))


@dataclass(frozen=True)
class ComplexityRow:
    """Best network of a complexity class.

    Attributes
    ----------
    n_elements:
        Elements per network (the parallel spring counted).
    n_inerters:
        Inerters per network; ``None`` for all networks of ``n_elements``.
    n_networks:
        Networks in the class (with a finite cost or not).
    best, cost, expression:
        The best network, its cost (cost units) and expression; ``None``/NaN
        when no network of the class has a finite cost.
    worse_than:
        The best network of a simpler class that this row's best is worse than
        (by more than ``rtol``), or ``None``: a flagged row is an under-converged
        search, not a result.
    """

    n_elements: int
    n_inerters: int | None
    n_networks: int
    best: str | None
    cost: float
    expression: str
    worse_than: str | None = None


def _contains_class(n: int, i: int | None, n2: int, i2: int | None) -> bool:
    """Can a network of class (n, i) contain one of (n2, i2)? (one more element at a time)."""
    if n2 >= n:
        return False
    if i is None or i2 is None:
        return i is None and i2 is None
    return i2 <= i and (i - i2) <= (n - n2)


def complexity_table(
    results: Sequence[_Result],
    rtol: float = COST_RTOL,
    *,
    networks: Sequence[Network | None] | None = None,
) -> list[ComplexityRow]:
    """For each number of elements, and of inerters, the best network and its cost.

    Rows by elements, then inerters (``None``, all networks of that size, first).
    A row is flagged (``worse_than``) when its best cost exceeds the best cost of
    a class with fewer elements that its networks can contain. ``networks``:
    :func:`network_of` of each result, when the caller has them.
    """
    classes: dict[tuple[int, int | None], list[tuple[float, str, str]]] = {}
    for r, net in zip(results, _parsed(results, networks), strict=True):
        n = len(r.element_names)
        i = _n_inerters(net) if net is not None else None
        item = (_cost(r), r.name, r.expression)
        classes.setdefault((n, None), []).append(item)
        if i is not None:
            classes.setdefault((n, i), []).append(item)
    rows: list[ComplexityRow] = []
    best_of: dict[tuple[int, int | None], tuple[float, str]] = {}
    for (n, i), items in sorted(
        classes.items(), key=lambda kv: (kv[0][0], -1 if kv[0][1] is None else kv[0][1])
    ):
        finite = [it for it in items if math.isfinite(it[0])]
        if finite:
            cost, name, expr = min(finite)
            best_of[(n, i)] = (cost, name)
        else:
            cost, name, expr = math.nan, None, ""
        worse = None
        if name is not None:
            simpler = [
                best_of[k] for k in best_of if _contains_class(n, i, k[0], k[1]) and k != (n, i)
            ]
            if simpler:
                s_cost, s_name = min(simpler)
                if cost > s_cost + rtol * abs(s_cost):
                    worse = s_name
        rows.append(ComplexityRow(n, i, len(items), name, cost, expr, worse))
    return rows


def reduced_at_bounds(result: _Result, rtol: float = BOUND_RTOL) -> tuple[Any, dict[str, Limit]]:
    """The canonical key of a result's optimum with its elements at a bound taken to the limit.

    Returns ``(key, limits)``: ``limits`` maps each element at a bound to
    ``"zero"`` (lower bound) or ``"infinite"`` (upper bound); ``key`` is
    ``None`` for a network that is not series-parallel or that reduces to an
    open or rigid link.
    """
    net = network_of(result)
    if net is None:
        return None, {}
    red, limits = _at_bounds(net, rtol)
    return red.key, limits


def _at_bounds(net: Network, rtol: float) -> tuple[Any, dict[str, Limit]]:
    """The reduced network with the elements at a bound at their limit, and the limits."""
    limits: dict[str, Limit] = {}
    for e in net.elements:
        if abs(e.value / e.lower - 1.0) <= rtol:
            limits[e.name] = "zero"
        elif abs(e.value / e.upper - 1.0) <= rtol:
            limits[e.name] = "infinite"
    return reduce_network(net, limits), limits


def key_expression(key: Any) -> str:
    """A readable expression of a canonical key (``k``, ``c``, ``b`` for unnamed elements)."""
    _size, code, children = key
    if code < 3:
        return children[0][1:] if code == -1 else "kcb"[code]
    sep = " || " if code == 3 else " -- "
    parts = [key_expression(c) if c[1] < 3 else f"({key_expression(c)})" for c in children]
    return sep.join(parts)


@dataclass(frozen=True)
class ReductionGroup:
    """Networks whose optima reduce to the same simpler network.

    ``reduced`` names a network of the file with that canonical form, or is
    ``None`` when the file has none; ``expression`` is the canonical form
    (:func:`key_expression`); ``n_elements`` counts its elements
    (the parallel spring too); ``members`` are
    (name, cost, limits text) by cost.
    """

    reduced: str | None
    expression: str
    n_elements: int
    members: list[tuple[str, float, str]]


def reduction_groups(
    results: Sequence[_Result],
    rtol: float = BOUND_RTOL,
    *,
    networks: Sequence[Network | None] | None = None,
) -> list[ReductionGroup]:
    """Groups of two or more networks whose optima reduce to the same network, best first.

    ``networks``: :func:`network_of` of each result, when the caller has them.
    """
    parsed = _parsed(results, networks)
    keys: dict[Any, str] = {}
    sizes: dict[Any, int] = {}
    for r, net in zip(results, parsed, strict=True):
        if net is not None:
            keys.setdefault(reduce_network(net, {}).key, r.name)
    groups: dict[Any, list[tuple[str, float, str]]] = {}
    for r, net in zip(results, parsed, strict=True):
        if net is None or not math.isfinite(_cost(r)):
            continue
        red, limits = _at_bounds(net, rtol)
        key = red.key
        if key is None:
            continue
        sizes[key] = red.n_elements
        text = ", ".join(f"{k}->{'0' if v == 'zero' else 'inf'}" for k, v in limits.items())
        groups.setdefault(key, []).append((r.name, _cost(r), text))
    out = [
        ReductionGroup(
            keys.get(k), key_expression(k), sizes[k], sorted(m, key=lambda x: (x[1], x[0]))
        )
        for k, m in groups.items()
        if len(m) > 1
    ]
    return sorted(out, key=lambda g: (g.members[0][1], g.members[0][0]))


def _num(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:.4g}"


def format_complexity(results: Sequence[_Result], cost_unit: str = "", max_members: int = 6) -> str:
    """The complexity table, the under-converged flags and the reduction groups as text.

    Each reduction group lists its ``max_members`` best networks and counts the rest.
    """
    networks = [network_of(r) for r in results]  # parsed once for the three parts
    rows = complexity_table(results, networks=networks)
    unit = f" [{cost_unit}]" if cost_unit else ""
    table = [["elements", "inerters", "networks", "best", f"cost{unit}", "expression", "note"]]
    for row in rows:
        note = f"UNDER-CONVERGED: worse than {row.worse_than}" if row.worse_than else ""
        table.append(
            [
                str(row.n_elements),
                "any" if row.n_inerters is None else str(row.n_inerters),
                str(row.n_networks),
                row.best or "-",
                _num(row.cost),
                row.expression,
                note,
            ]
        )
    widths = [max(len(r[i]) for r in table) for i in range(len(table[0]))]
    right = {0, 1, 2, 4}
    lines = ["best cost against complexity (elements: all of the device's, a parallel k_y too):"]
    for k, r in enumerate(table):
        cells = [
            c.rjust(w) if i in right else c.ljust(w)
            for i, (c, w) in enumerate(zip(r, widths, strict=True))
        ]
        lines.append("  ".join(cells).rstrip())
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
    flags = under_converged(results, networks=networks)
    if flags:
        lines += [
            "",
            f"under-converged searches ({len(flags)}): worse than a network they contain as a "
            "limit (their cost is not a result). 'bounds': the warm start from the contained "
            "optimum already cost more, the limit lies outside the bounds (widen them); "
            "'search': rerun with larger budgets:",
        ]
        for f in flags:
            why = "bounds" if f.bound_limited else "search"
            lines.append(
                f"  {f.network}: {_num(f.cost)} vs {f.contained} {_num(f.contained_cost)} "
                f"({f.excess_pct:+.3g} %, {why})"
            )
    groups = reduction_groups(results, networks=networks)
    if groups:
        lines += [
            "",
            "networks whose optimum reduces to the same simpler one (elements at a bound"
            " taken to their limit):",
        ]
        for g in groups:
            target = f"{g.reduced}: {g.expression}" if g.reduced else f"{g.expression} (not run)"
            members = "; ".join(
                f"{n} {_num(c)}" + (f" [{t}]" if t else "") for n, c, t in g.members[:max_members]
            )
            more = len(g.members) - max_members
            tail = f"; and {more} more" if more > 0 else ""
            lines.append(
                f"  {target} ({g.n_elements} elements), {len(g.members)} networks: {members}{tail}"
            )
    return "\n".join(lines)


def complexity_report(files: Sequence[Any], fmt: str = "table", show: bool | None = None) -> str:
    """The complexity text of each results file, as ``lmopt compare`` prints it after the ranking.

    Parameters
    ----------
    files:
        :class:`lmopt.io.results.ResultsFile` objects.
    fmt:
        ``"table"`` (plain text) or ``"markdown"`` (each file's text in a code
        block); other formats get ``""``.
    show:
        ``True``: for every file; ``False``: never; ``None``: for files that
        hold enumerated networks (names such as ``E4-017``).
    """
    from lmopt.devices.enumeration import is_enumerated_name

    if fmt not in ("table", "markdown") or show is False:
        return ""
    blocks = []
    for f in files:
        nets = list(f.networks.values())
        if not nets or (show is None and not any(is_enumerated_name(n.name) for n in nets)):
            continue
        text = format_complexity(nets, nets[0].cost_unit)
        blocks.append(f"{f.path}: {text}" if fmt == "table" else f"```\n{f.path}: {text}\n```")
    return "\n\n".join(blocks)
