"""Ranking of optimised networks, as printed by ``lmopt compare``.

:func:`rank_records` turns one or more :class:`~lmopt.io.results.ResultsFile` into
records, one per network per file, ranked within each file by optimal cost
(ascending); costs within :data:`~lmopt.optimisation.flags.TIE_RTOL` share a rank,
and within it the simplest network comes first (an optimum flagged ``reduces_to``
counts as the simpler network it is), and a network is never ranked above the
configured network it reduces to. Networks whose status is ``"infeasible"`` or
``"failed"``, or whose cost is not finite, come last and have no rank (``None``).
:mod:`lmopt.optimisation.recommendation` picks the answer from these records.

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

When the file holds the nonlinear check (``/nonlinear``, ``lmopt nonlinear``) of a
network at its optimum, its record also holds ``nonlinear_critical_speed_m_s`` (m/s),
``nonlinear_comfort`` and ``nonlinear_linear_comfort`` (the comfort in the time domain
with the nonlinear and the linear contact on the same seeded track, in
``nonlinear_comfort_unit``), ``nonlinear_comfort_ratio`` (nonlinear / linear) and
``nonlinear_flange_contact``; a check made at other element values is not shown but
flagged ``nonlinear_stale``.

The printed forms (table, markdown, csv, json) are :mod:`lmopt.optimisation.ranking_format`.
"""

from __future__ import annotations

import bisect
import math
import re
from typing import TYPE_CHECKING, Any

import numpy as np

from lmopt.errors import InputError
from lmopt.optimisation.flags import TIE_RTOL

if TYPE_CHECKING:
    from lmopt.io.results import ResultsFile

_UNRANKED_STATUS = frozenset({"infeasible", "failed"})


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
        given; within a file ranked networks by ascending cost (within a tie the
        simplest first, then by cost and name), then the unranked ones
        (infeasible, failed or non-finite cost) by name.
    """
    records: list[dict[str, Any]] = []
    for results in files:
        networks = list(results.networks.values())
        checked = nonlinear_designs(results)

        def key(net: Any) -> tuple[Any, ...]:
            cost = float(net.best_cost)
            ranked = _is_ranked(net.status, cost)
            return (not ranked, cost if ranked else 0.0, _natural_key(net.name))

        by_cost = sorted(networks, key=key)
        ranked = [net for net in by_cost if _is_ranked(net.status, float(net.best_cost))]
        ranked_names = [net.name for net in ranked]
        ranked_costs = [float(net.best_cost) for net in ranked]  # ascending
        cost_index = {name: i for i, name in enumerate(ranked_names)}
        groups = _simplest_first(ranked)
        ordered = [net for g in groups for net in g] + by_cost[len(ranked) :]
        ranks = {}
        position = 1
        for g in groups:
            for net in g:
                ranks[net.name] = position
            position += len(g)
        for net in ordered:
            cost = float(net.best_cost)
            this_rank = ranks.get(net.name)
            flags = _stored_flags(net)
            if this_rank is not None:
                first, n_tied = _tied(ranked_costs, cost_index[net.name])
                if n_tied:
                    more = n_tied - len(first)
                    flags.append(
                        {
                            "flag": "tie",
                            "message": f"cost within {100 * TIE_RTOL:g} % of "
                            + ", ".join(ranked_names[i] for i in first)
                            + (f" and {more} more" if more > 0 else "")
                            + ": tied, not ranked on noise",
                        }
                    )
            values = {
                str(n): float(v) for n, v in zip(net.element_names, net.best_values, strict=True)
            }
            nonlinear = _nonlinear_columns(checked.get(net.name), values, flags)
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
                    "values": values,
                    "units": {
                        str(n): str(u) for n, u in zip(net.element_names, net.units, strict=True)
                    },
                    "status": net.status,
                    "n_evaluations": int(net.n_evaluations),
                    "flags": flags,
                    "file": str(results.path),
                    **quantities(net),
                    **nonlinear,
                }
            )
    return records


def nonlinear_designs(results: ResultsFile) -> dict[str, dict[str, Any]]:
    """The records of the nonlinear check stored in a results file, by design label
    (``baseline`` or a network's name); empty when the file holds none (or cannot be
    opened again, e.g. a results object built in memory)."""
    from lmopt.io.nonlinear_results import read_nonlinear

    try:
        stored = read_nonlinear(results.path, arrays=False)
    except (InputError, OSError, KeyError, RuntimeError, ValueError):  # unreadable: no columns
        return {}
    return {} if stored is None else dict(stored["designs"])


def same_values(checked: dict[str, Any], values: dict[str, float]) -> bool:
    """Whether a nonlinear check's element values are these (to 1e-9 relative)."""
    mine = checked.get("values", {})
    return set(mine) == set(values) and all(
        math.isclose(float(mine[n]), v, rel_tol=1e-9, abs_tol=0.0) for n, v in values.items()
    )


def _nonlinear_columns(
    checked: dict[str, Any] | None, values: dict[str, float], flags: list[dict[str, str]]
) -> dict[str, Any]:
    """The record's nonlinear keys (module docstring); a stale check adds a flag instead."""
    if checked is None:
        return {}
    if not same_values(checked, values):
        flags.append(
            {
                "flag": "nonlinear_stale",
                "message": "the nonlinear check in the file was made at other element values "
                "(the network was optimised again): re-run `lmopt nonlinear`",
            }
        )
        return {}

    def num(key: str) -> float:
        v = checked.get(key)
        return math.nan if v is None else float(v)

    return {
        "nonlinear_critical_speed_m_s": num("nonlinear_critical_speed_m_s"),
        "nonlinear_comfort": num("nonlinear_comfort"),
        "nonlinear_linear_comfort": num("linear_comfort"),
        "nonlinear_comfort_ratio": num("comfort_ratio"),
        "nonlinear_comfort_unit": str(checked.get("comfort_unit", "")),
        "nonlinear_flange_contact": any(
            bool(p.get("flange_contact")) for p in checked.get("operating_points", [])
        ),
    }


def _complexity(net: Any) -> tuple[int, int]:
    """(elements of the network the optimum is, elements of the network): an optimum
    flagged ``reduces_to`` counts as the simpler network it reduces to."""
    own = len(net.element_names)
    expr = net.extra.get("reduced_expression")
    if expr is None or not str(expr):
        return own, own
    from lmopt.devices.grammar import parse_expression

    return len(parse_expression(str(expr)).element_names()), own


def _simplest_first(ranked: list[Any]) -> list[list[Any]]:
    """The ranked networks (ascending cost) in groups of shared rank, simplest first in a group.

    Costs within :data:`TIE_RTOL` of the previous one share its group (1, 1, 3). Within a
    group the network with fewer elements (counted as the network it reduces to) comes
    first. A network that reduces to a configured network ranked in a later group joins
    that group, after it: a network is never ranked above the simpler one it reduces to.
    """
    groups: list[list[Any]] = []
    previous: float | None = None
    for net in ranked:
        cost = float(net.best_cost)
        if previous is None or cost > previous * (1.0 + TIE_RTOL):
            groups.append([])
        groups[-1].append(net)
        previous = cost
    where = {net.name: k for k, g in enumerate(groups) for net in g}
    for k, g in enumerate(groups):
        for net in list(g):
            target = str(net.extra.get("reduced_network", ""))
            if target and where.get(target, -1) > k:
                g.remove(net)
                groups[where[target]].append(net)
                where[net.name] = where[target]
    groups = [g for g in groups if g]
    for g in groups:
        g.sort(key=lambda n: (*_complexity(n), float(n.best_cost), _natural_key(n.name)))
    return groups


_TIE_NAMES = 5
"""A tie flag names at most this many networks and counts the rest."""


_TIE_MARGIN = 1e-9
"""Relative width of the band around the exact tie bounds where the tie test is evaluated."""


def _tied(costs: list[float], index: int) -> tuple[list[int], int]:
    """The networks tied with ``costs[index]``: the first positions and how many there are.

    ``costs`` are the ranked networks' (finite) costs in ranking order (ascending).
    Another cost ``c`` ties with ``x`` when ``|c - x| <= TIE_RTOL max(|c|, |x|)``, that
    is (exactly) for ``c`` between ``x (1 - TIE_RTOL)`` and ``x / (1 - TIE_RTOL)``.
    Bisection finds that interval; only the costs within a relative ``1e-9`` of its
    ends are tested with the rounded formula. O(log n) per network however large the
    tie, where testing every pair is O(n^2) (5,000 equal costs: 25 million pairs).

    Returns
    -------
    positions, count:
        Up to :data:`_TIE_NAMES` positions in ``costs`` in ranking order, and the
        number of networks tied (``index`` itself excluded from both).
    """
    x = costs[index]
    m = abs(x)
    near, far = m * (1.0 - TIE_RTOL), m / (1.0 - TIE_RTOL)
    lo_c, hi_c = (near, far) if x >= 0.0 else (-far, -near)
    d = _TIE_MARGIN * m + 1e-300  # subnormal costs: the whole tiny range is tested
    lo, hi = bisect.bisect_left(costs, lo_c - d), bisect.bisect_right(costs, hi_c + d)
    if lo_c + d <= hi_c - d:  # surely tied in [a, b)
        a, b = bisect.bisect_left(costs, lo_c + d), bisect.bisect_right(costs, hi_c - d)
    else:  # a tiny cost: every candidate is tested
        a = b = lo

    def ties(i: int) -> bool:
        return i != index and abs(costs[i] - x) <= TIE_RTOL * max(abs(costs[i]), m)

    left = [i for i in range(lo, a) if ties(i)]
    right = [i for i in range(b, hi) if ties(i)]
    middle = [i for i in range(a, min(b, a + _TIE_NAMES + 1)) if i != index]
    first = (left + middle + right)[:_TIE_NAMES]
    return first, len(left) + (b - a) - (a <= index < b) + len(right)


def top_records(records: list[dict[str, Any]], k: int) -> list[dict[str, Any]]:
    """The records ranked 1..k within each file (all records for ``k <= 0``)."""
    if k <= 0:
        return list(records)
    return [r for r in records if r.get("rank") is not None and r["rank"] <= k]


def _stored_flags(net: Any) -> list[dict[str, str]]:
    kinds = net.extra.get("flags", ())
    messages = net.extra.get("flag_messages", ())
    return [{"flag": str(k), "message": str(m)} for k, m in zip(kinds, messages, strict=True)]


def quantities(net: Any) -> dict[str, Any]:
    """Everything else the results hold for one network, at the baseline and the optimum.

    Keys (present when computed): ``reports`` and ``baseline_reports`` (report term
    label -> value, e.g. T-gamma on random track in N), ``curving`` and
    ``baseline_curving`` (steady-curving output -> value at each export, e.g. angle of
    attack in rad), ``curving_tgamma`` and ``baseline_curving_tgamma`` (N, per export),
    ``critical_speed_m_s`` and ``baseline_critical_speed_m_s`` (m/s, None when not
    found), ``critical_speed_method``, ``constraints`` (constraint label -> value at
    the optimum, worst export), ``point_names``, ``reduced`` (the simpler network the
    optimum is: ``{"expression", "network", "cost"}``), ``fixed`` (the elements the
    configuration fixes) and ``stability_margin_per_s``
    (``-max Re p`` over the operating points at the optimum, 1/s).
    """
    ex = net.extra
    out: dict[str, Any] = {}
    if "report_names" in ex:
        names = [str(n) for n in ex["report_names"]]
        out["reports"] = dict(zip(names, map(float, ex["report_optimum"]), strict=True))
        out["baseline_reports"] = dict(zip(names, map(float, ex["report_baseline"]), strict=True))
    if "curving_names" in ex:
        names = [str(n) for n in ex["curving_names"]]
        for key, arr in (("curving", "curving_optimum"), ("baseline_curving", "curving_baseline")):
            vals = np.atleast_2d(np.asarray(ex[arr], dtype=float))
            out[key] = {n: vals[:, j].tolist() for j, n in enumerate(names)}
        tg = np.atleast_2d(np.asarray(ex["curving_tgamma"], dtype=float))
        out["baseline_curving_tgamma"] = tg[0].tolist()
        out["curving_tgamma"] = tg[1].tolist()
    if "point_names" in ex:
        out["point_names"] = [str(n) for n in ex["point_names"]]
    if "reduced_expression" in ex:
        out["reduced"] = {
            "expression": str(ex["reduced_expression"]),
            "network": str(ex.get("reduced_network", "")),
            "cost": float(ex["reduced_cost"]),
        }
    if "free" in ex:
        free = np.asarray(ex["free"], dtype=bool)
        out["fixed"] = [str(n) for n, f in zip(net.element_names, free, strict=False) if not f]
    if "stability_margin_per_s" in ex:
        out["stability_margin_per_s"] = float(ex["stability_margin_per_s"])
    elif "point_max_real_per_s" in ex:
        out["stability_margin_per_s"] = -float(np.max(ex["point_max_real_per_s"]))
    if "critical_speed_m_s" in ex:
        cs = np.asarray(ex["critical_speed_m_s"], dtype=float)
        out["baseline_critical_speed_m_s"] = float(cs[0])
        out["critical_speed_m_s"] = float(cs[1])
        if "critical_speed_method" in ex:
            out["critical_speed_method"] = str(ex["critical_speed_method"])
    if "pareto_weight" in ex:
        terms = [str(t) for t in ex["pareto_terms"]]
        names = [str(n) for n in net.element_names]
        out["pareto"] = [
            {
                "weight": float(w),
                "terms": dict(zip(terms, map(float, cost), strict=True)),
                "values": dict(zip(names, map(float, vals), strict=True)),
                "feasible": bool(ok),
            }
            for w, cost, vals, ok in zip(
                ex["pareto_weight"],
                np.atleast_2d(ex["pareto_cost"]),
                np.atleast_2d(ex["pareto_values"]),
                ex["pareto_feasible"],
                strict=True,
            )
        ]
        out["pareto_baseline"] = dict(
            zip(terms, map(float, ex["pareto_baseline_cost"]), strict=True)
        )
    if "constraint_names" in ex:
        names = [str(n) for n in ex["constraint_names"]]
        out["constraints"] = dict(zip(names, map(float, ex["constraint_values"]), strict=True))
        if "constraint_limits" in ex:
            out["constraint_limits"] = dict(
                zip(names, map(float, ex["constraint_limits"]), strict=True)
            )
    return out
