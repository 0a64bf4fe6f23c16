"""Warm starts of a network's search from the optima of the simpler networks it contains.

A larger network contains a smaller one as a limit of element values (an
element in series going to infinity is a rigid link, one in parallel going to 0
is removed; see :mod:`lmopt.devices.containment`). So the smaller network's
optimum, mapped into the larger network's element vector with the extra
elements at the bound that approaches their limit, is a point of the larger
search whose cost is close to the smaller optimum's (exactly equal only in the
limit: the bounds are finite). The search evaluates these points first and
reports the best feasible point it has seen, so it can never end worse than
the best warm start.

That needs an order: a network is searched after the networks it contains.
:func:`dependencies` gives, for each network of a run, the networks of the same
run it contains, and :func:`search_order` sorts a run by element count so that
they come first. With device groups a design contains another through one group's
network (:mod:`lmopt.optimisation.group_warmstart`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from lmopt.devices.containment import Containment, contained_networks
from lmopt.devices.group_design import GroupDesign
from lmopt.devices.networks import Network

__all__ = ["WarmStart", "dependencies", "search_order", "warm_starts"]


@dataclass(frozen=True)
class WarmStart:
    """One start point of a larger network's search.

    Attributes
    ----------
    source:
        The smaller network whose optimum it is.
    element, limit:
        The larger network's element at a limit (``"zero"`` or ``"infinite"``).
    values:
        The larger network's element vector, SI units, shape ``(n_elements,)``.
    source_cost:
        The smaller network's best cost (the cost this point approaches).
    """

    source: str
    element: str
    limit: str
    values: np.ndarray
    source_cost: float


def dependencies(networks: Sequence[Network]) -> dict[str, list[Containment]]:
    """For each series-parallel network, its containments of other networks of the list.

    Fixed admittances (polynomial networks) contain nothing and are contained
    in nothing.
    """
    if networks and isinstance(networks[0], GroupDesign):  # across the groups' product
        from lmopt.optimisation.group_warmstart import group_dependencies

        return group_dependencies(networks)
    sp = [n for n in networks if n.tree is not None]
    found = contained_networks(sp)
    return {n.name: found.get(n.name, []) for n in networks}


def search_order(networks: Sequence[Network]) -> list[Network]:
    """The networks by increasing element count (stable: ties keep the given order).

    Every network then follows the networks it contains, which have fewer
    elements.
    """
    return sorted(networks, key=lambda n: len(n.elements))


def warm_starts(
    containments: Sequence[Containment],
    finished: Mapping[str, tuple[np.ndarray, float]],
    lower: np.ndarray,
    upper: np.ndarray,
    fixed: Mapping[int, float] | None = None,
) -> list[WarmStart]:
    """Start points of one network's search from the finished networks it contains.

    Parameters
    ----------
    containments:
        The network's containments (:func:`dependencies`).
    finished:
        Network name -> (best element values in its own order, SI units; best
        cost). Networks without a finite cost (infeasible, failed) are skipped.
    lower, upper:
        The network's element bounds, SI units, shape ``(n_elements,)``.
    fixed:
        Element index -> value for the elements the search keeps fixed; the
        start points carry these values.

    Returns
    -------
    list of WarmStart
        Distinct start points, best source cost first.
    """
    out: list[WarmStart] = []
    seen: set[bytes] = set()
    for c in containments:
        got = finished.get(c.smaller)
        if got is None or not np.isfinite(got[1]):
            continue
        values = c.map_values(got[0], lower, upper)
        for i, v in (fixed or {}).items():
            values[i] = v
        tag = values.tobytes()
        if tag in seen:
            continue
        seen.add(tag)
        out.append(WarmStart(c.smaller, c.element, c.limit, values, float(got[1])))
    out.sort(key=lambda w: w.source_cost)
    return out
