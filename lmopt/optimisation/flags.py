"""Flags at an optimum: findings an engineer must read before trusting a ranking.

* ``at_bound``: a free element within 1 % of its bounds' width in log10 of a bound
  (``|log10 v - log10 bound| <= 0.01 (log10 upper - log10 lower)``). The optimiser
  wanted to go further: widen the bound, or the element is vanishing (going to 0,
  or becoming rigid, i.e. going to infinity).
* ``reduces_to``: the optimum is, to the optimiser's tolerance, a simpler network:
  with every at-bound element taken to its limit (0 at a lower bound, infinity at an
  upper one) the reduced network's cost is at most :data:`REDUCES_RTOL` above the
  optimum's (both evaluated exactly as the search evaluates them; below it when the
  bound stopped the search short of the limit). The message names
  the network of the configuration with that layout, e.g. ``L4 reduces to L1``.
* ``worse_than_baseline``: the optimum costs more than the baseline. The search
  starts at the baseline values when the network is the baseline's, so this cannot
  come from the search there; for another network it says the network cannot reach
  the baseline's performance within its bounds (or the baseline breaks a constraint
  the optimum must meet).
* ``tie`` is a property of a ranking, not of one optimum: see
  :func:`lmopt.optimisation.ranking.rank_records` (costs within :data:`TIE_RTOL`).

Taking an element to 0 or infinity in the expression tree: a vanishing (zero
admittance) element drops out of a parallel group and opens a series chain (the
whole chain carries no force, so it drops out of its parent); a rigid (infinite
admittance) element drops out of a series chain and makes a parallel group rigid.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from lmopt.devices.grammar import Node, parse_expression
from lmopt.devices.networks import Network

__all__ = [
    "AT_BOUND_FRACTION",
    "REDUCES_RTOL",
    "TIE_RTOL",
    "Flag",
    "at_bound_flags",
    "reduce_expression",
    "reduces_to_flag",
    "worse_than_baseline_flag",
]

AT_BOUND_FRACTION = 0.01
"""An element is at a bound within this fraction of its bounds' width in log10."""

REDUCES_RTOL = 1e-3
"""The reduced network's cost must be within 0.1 % of the optimum's."""

TIE_RTOL = 1e-3
"""Costs within 0.1 % (relative) are tied in a ranking."""

_ZERO, _RIGID = "zero", "rigid"


@dataclass(frozen=True)
class Flag:
    """One finding at an optimum.

    Attributes
    ----------
    kind: ``at_bound``, ``reduces_to``, ``worse_than_baseline`` or ``tie``.
    message: one sentence for the engineer, with the advice.
    """

    kind: str
    message: str

    def __str__(self) -> str:
        return f"{self.kind}: {self.message}"


def _at_bounds(
    network: Network, values: np.ndarray, lower: np.ndarray, upper: np.ndarray, free: np.ndarray
) -> list[tuple[int, str]]:
    """(element index, "lower" | "upper") for every free element at a bound."""
    out = []
    for i in np.asarray(free, dtype=int):
        lo, hi, v = np.log10(lower[i]), np.log10(upper[i]), np.log10(values[i])
        tol = AT_BOUND_FRACTION * max(hi - lo, 0.0)
        if v - lo <= tol:
            out.append((int(i), "lower"))
        elif hi - v <= tol:
            out.append((int(i), "upper"))
    return out


def at_bound_flags(
    network: Network, values: np.ndarray, lower: np.ndarray, upper: np.ndarray, free: np.ndarray
) -> list[Flag]:
    """``at_bound`` flags for the free elements of ``network`` at ``values`` (SI units)."""
    flags = []
    for i, side in _at_bounds(network, values, lower, upper, free):
        el = network.elements[i]
        bound = lower[i] if side == "lower" else upper[i]
        limit = "vanishing (-> 0)" if side == "lower" else "becoming rigid (-> infinity)"
        widen = "lower" if side == "lower" else "raise"
        flags.append(
            Flag(
                "at_bound",
                f"{el.name} = {values[i]:.4g} {el.unit} is at its {side} bound {bound:.4g}: "
                f"{widen} the bound, or the element is {limit}",
            )
        )
    return flags


def _reduce(node: Node, limits: dict[str, str]) -> Node | str:
    """The tree with elements taken to their limits; ``"zero"`` / ``"rigid"`` for a whole
    subtree that carries no force / is rigid."""
    if node.op == "element":
        return limits.get(node.name, node)
    parts = [_reduce(c, limits) for c in node.children]
    if node.op == "parallel":
        if _RIGID in parts:
            return _RIGID
        kept = [p for p in parts if p != _ZERO]
        if not kept:
            return _ZERO
    else:
        if _ZERO in parts:
            return _ZERO
        kept = [p for p in parts if p != _RIGID]
        if not kept:
            return _RIGID
    if len(kept) == 1:
        return kept[0]
    flat: list[Node] = []
    for p in kept:
        assert isinstance(p, Node)
        flat += list(p.children) if p.op == node.op else [p]
    return Node(node.op, children=tuple(flat))


def reduce_expression(expression: str, limits: dict[str, str]) -> str | None:
    """The expression with elements taken to ``"zero"`` or ``"rigid"``; None when the whole
    network vanishes or becomes rigid (no finite network is left)."""
    out = _reduce(parse_expression(expression), limits)
    return None if isinstance(out, str) else str(out)


def _shape(node: Node, kinds: dict[str, str]) -> str:
    """A name-free canonical form: element kinds, children sorted."""
    if node.op == "element":
        return kinds[node.name]
    inner = sorted(_shape(c, kinds) for c in node.children)
    return ("P(" if node.op == "parallel" else "S(") + ",".join(inner) + ")"


def reduces_to_flag(
    network: Network,
    values: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    free: np.ndarray,
    cost: float,
    cost_of: Callable[[Network, np.ndarray], float],
    catalogue: Sequence[Network] = (),
) -> Flag | None:
    """``reduces_to`` when the network with its at-bound elements at their limits costs the
    same as the optimum (to :data:`REDUCES_RTOL`).

    ``cost_of(network, values)`` evaluates a design as the search does (NaN or the
    penalty when infeasible). ``catalogue``: networks to name the reduced layout by.
    """
    hits = _at_bounds(network, values, lower, upper, free)
    if not hits or not np.isfinite(cost):
        return None
    limits = {network.elements[i].name: (_ZERO if s == "lower" else _RIGID) for i, s in hits}
    expr = reduce_expression(network.expression, limits)
    if expr is None or expr == network.expression:
        return None
    kinds = {e.name: e.kind for e in network.elements}
    used = parse_expression(expr).element_names()
    reduced = Network.from_expression(
        expr, {n: kinds[n] for n in used}, name=f"{network.name}_reduced"
    )
    keep = {e.name: float(values[network.element_names.index(e.name)]) for e in reduced.elements}
    red_cost = float(cost_of(reduced, reduced.values_vector(keep)))
    if not np.isfinite(red_cost) or red_cost > cost + REDUCES_RTOL * abs(cost):
        return None
    shape = _shape(parse_expression(expr), kinds)
    same = [
        n.name
        for n in catalogue
        if n.name != network.name
        and n.tree is not None
        and _shape(n.tree, {e.name: e.kind for e in n.elements}) == shape
    ]
    target = same[0] if same else f"'{expr}'"
    gone = ", ".join(f"{n} -> {'0' if lim == _ZERO else 'infinity'}" for n, lim in limits.items())
    return Flag(
        "reduces_to",
        f"{network.name} reduces to {target} ({expr}): with {gone} the cost is "
        f"{red_cost:.6g}, "
        + (
            f"within {100 * REDUCES_RTOL:g} % of the optimum's {cost:.6g}"
            if red_cost >= cost - REDUCES_RTOL * abs(cost)
            else f"below the optimum's {cost:.6g} (the bound stopped the search)"
        )
        + "; the extra elements buy nothing here",
    )


def worse_than_baseline_flag(cost: float, baseline_cost: float, same_network: bool) -> Flag | None:
    """``worse_than_baseline`` when the optimum costs more than the baseline (beyond ties)."""
    if not (np.isfinite(cost) and np.isfinite(baseline_cost)):
        return None
    if cost <= baseline_cost * (1.0 + TIE_RTOL):
        return None
    why = (
        "the baseline breaks a constraint or the stability requirement the optimum must meet"
        if same_network
        else "this network cannot reach the baseline's performance within its bounds "
        "(or the baseline breaks a constraint the optimum must meet)"
    )
    return Flag(
        "worse_than_baseline",
        f"cost {cost:.6g} is above the baseline's {baseline_cost:.6g}: {why}",
    )
