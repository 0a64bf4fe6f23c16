"""Limits of series-parallel networks: reduction, canonical forms and containment.

A network contains a smaller one as a limit of its element values. An element
going to 0 removes it (an open circuit: it opens a series group it is in);
going to infinity makes it rigid (it shorts a parallel group it is in). After a
limit, same-type elements now directly in series or parallel merge into one.

* :func:`reduce_network` applies limits to some elements and reduces the
  result to its canonical form, saying for every element whether it is kept or
  which bound approaches its limit;
* :func:`canonical_key` is the canonical form of a network (series and parallel
  order ignored);
* :func:`contained_networks` finds, for each network of a list, the smaller
  networks of the list it reduces to with one element at a limit, and
  :meth:`Containment.map_values` maps a smaller network's element values into
  the larger one's vector (the extra elements at the bound that approaches
  their limit) to warm-start the larger network's search.

Elements not named like enumerated ones (``k1``, ``c1``, ``b1``, see
:mod:`lmopt.devices.enumeration`) are distinguished by name: ``k_y || c1`` and
``k1 || c1`` differ, and ``L2 = k_y || c_s || b_s`` contains
``L1 = k_y || c_s`` (``b_s -> 0``).

The limits hold only as far as the bounds allow: a spring at 1e8 N/m in series
with an inerter of b kg is a rigid link only well below sqrt(1e8 / b) rad/s.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from lmopt.devices.enumeration import ENUMERATED_ELEMENT, KIND_LETTERS, LEAF_ORDER
from lmopt.devices.grammar import Node
from lmopt.devices.networks import Network

__all__ = [
    "Containment",
    "Limit",
    "Reduction",
    "canonical_key",
    "contained_networks",
    "reduce_network",
]

Limit = Literal["zero", "infinite"]
_ZERO, _INF = "<zero>", "<infinite>"  # sentinels: admittance 0 (open) and infinite (rigid)


@dataclass(frozen=True)
class Reduction:
    """A network with some elements at limits, reduced to an irreducible tree.

    Attributes
    ----------
    key:
        Canonical key of the reduced tree (:func:`canonical_key`); ``None`` when
        the whole network is open (Y = 0) or rigid (Y infinite).
    order:
        The surviving elements of the original network, in the canonical leaf
        order of the reduced tree (pair them with another network of the same
        key in its canonical order).
    fate:
        For every element of the original network: ``"kept"``, or the bound it
        takes to approach the limit, ``"lower"`` or ``"upper"``.
    n_elements:
        Elements of the reduced network (distinguished ones such as the
        parallel spring counted too).
    """

    key: tuple | None
    order: tuple[str, ...]
    fate: dict[str, str]
    n_elements: int


def _to_tree(node: Node) -> str | tuple:
    """A labelled tree: leaves are element names, groups (op, [children])."""
    if node.op == "element":
        return node.name
    return ("P" if node.op == "parallel" else "S", [_to_tree(c) for c in node.children])


def _leaf_names(t) -> list[str]:
    if isinstance(t, str):
        return [t]
    return [n for c in t[1] for n in _leaf_names(c)]


def _apply_limits(t, limits: Mapping[str, Limit], fate: dict[str, str]):
    """Replace limit elements by open/rigid sentinels and propagate them up."""
    if isinstance(t, str):
        if t in limits:
            fate[t] = "lower" if limits[t] == "zero" else "upper"
            return _ZERO if limits[t] == "zero" else _INF
        return t
    op, children = t
    done = [_apply_limits(c, limits, fate) for c in children]
    kill, drop = (_INF, _ZERO) if op == "P" else (_ZERO, _INF)
    if kill in done:  # a rigid branch shorts a parallel group; an open one opens a series
        for c in done:
            if c not in (_ZERO, _INF):
                for nm in _leaf_names(c):
                    fate[nm] = "upper" if kill == _INF else "lower"
        return kill
    done = [c for c in done if c != drop]
    if not done:
        return drop
    if len(done) == 1:
        return done[0]
    flat = []
    for c in done:
        flat += c[1] if not isinstance(c, str) and c[0] == op else [c]
    return (op, flat)


def _merge(t, kinds: Mapping[str, str], distinguished: set[str], fate: dict[str, str]):
    """Merge same-type leaves directly in one group (repeatedly); returns the new tree."""
    if isinstance(t, str):
        return t
    op, children = t
    children = [_merge(c, kinds, distinguished, fate) for c in children]
    flat = []
    for c in children:
        flat += c[1] if not isinstance(c, str) and c[0] == op else [c]
    kept: list = []
    first: dict[str, int] = {}
    for c in flat:
        if isinstance(c, str):
            kd = kinds[c]
            if kd in first:
                j = first[kd]
                primary, other = (c, kept[j]) if c in distinguished else (kept[j], c)
                kept[j] = primary
                # the merged-away element approaches its limit: parallel -> 0, series -> inf
                fate[other] = "lower" if op == "P" else "upper"
                continue
            first[kd] = len(kept)
        kept.append(c)
    if len(kept) == 1:
        return kept[0]
    return (op, kept)


def _canonical(t, kinds: Mapping[str, str], distinguished: set[str]) -> tuple[tuple, list[str]]:
    """Canonical key and the leaf names in canonical order."""
    if isinstance(t, str):
        if t in distinguished:
            return (1, -1, ("=" + t,)), [t]
        return (1, LEAF_ORDER.index(KIND_LETTERS[kinds[t]]), ()), [t]
    op, children = t
    parts = sorted((_canonical(c, kinds, distinguished) for c in children), key=lambda p: p[0])
    size = sum(p[0][0] for p in parts)
    key = (size, 3 if op == "P" else 4, tuple(p[0] for p in parts))
    return key, [nm for p in parts for nm in p[1]]


def _distinguished(network: Network) -> set[str]:
    """Elements kept by name in canonical forms: those not named like k1, c1, b1."""
    return {e.name for e in network.elements if not ENUMERATED_ELEMENT.match(e.name)}


def reduce_network(network: Network, limits: Mapping[str, Limit]) -> Reduction:
    """Reduce ``network`` with the elements in ``limits`` at 0 or at infinity.

    Parameters
    ----------
    network:
        A series-parallel network (not a fixed admittance).
    limits:
        Element name -> ``"zero"`` (removed: open circuit) or ``"infinite"``
        (rigid link).

    Returns
    -------
    Reduction
        The reduced canonical form and, per element, whether it is kept or
        which bound approaches its limit (elements of an opened branch at their
        lower bound, of a shorted branch at their upper bound, an element
        merged into another of its type at lower (parallel) or upper (series)).
    """
    if network.tree is None:
        raise ValueError(f"network {network.name} is a fixed admittance: no elements to limit")
    kinds = {e.name: e.kind for e in network.elements}
    distinguished = _distinguished(network)
    fate: dict[str, str] = {}
    t = _apply_limits(_to_tree(network.tree), limits, fate)
    if t in (_ZERO, _INF):
        for nm in kinds:
            fate.setdefault(nm, "lower" if t == _ZERO else "upper")
        return Reduction(None, (), fate, 0)
    t = _merge(t, kinds, distinguished, fate)
    key, order = _canonical(t, kinds, distinguished)
    for nm in order:
        fate[nm] = "kept"
    return Reduction(key, tuple(order), fate, len(order))


def canonical_key(network: Network) -> tuple:
    """Canonical key of a series-parallel network (series/parallel order ignored).

    Elements not named like enumerated ones (``k1``, ``c1``, ``b1``) are
    distinguished by name, so ``k_y || c1`` and ``k1 || c1`` differ.
    """
    red = reduce_network(network, {})
    assert red.key is not None
    return red.key


@dataclass(frozen=True)
class Containment:
    """A smaller network contained in a larger one as a limit of one element.

    Attributes
    ----------
    larger, smaller:
        Network names.
    element:
        The larger network's element that goes to its limit.
    limit:
        ``"zero"`` (removed) or ``"infinite"`` (rigid).
    source:
        For each element of the larger network (its order), the index of the
        smaller network's element whose value it takes, or ``None``.
    fate:
        For each element of the larger network: ``"kept"``, ``"lower"`` or
        ``"upper"`` (the bound it takes in :meth:`map_values`).
    """

    larger: str
    smaller: str
    element: str
    limit: Limit
    source: tuple[int | None, ...]
    fate: tuple[str, ...]

    def map_values(
        self, smaller_values: Sequence[float], lower: Sequence[float], upper: Sequence[float]
    ) -> np.ndarray:
        """The larger network's element vector for the smaller one's element values.

        Parameters
        ----------
        smaller_values:
            Element values of the smaller network, its element order, SI units.
        lower, upper:
            Bounds of the larger network's elements (its order, SI units).

        Returns
        -------
        numpy.ndarray
            Shape ``(n_larger,)``: kept elements take the smaller network's
            value (clipped into the larger's bounds), the others the bound
            that approaches the limit.
        """
        sv = np.asarray(smaller_values, dtype=float)
        lo = np.asarray(lower, dtype=float)
        hi = np.asarray(upper, dtype=float)
        out = np.empty(len(self.source))
        for i, (j, f) in enumerate(zip(self.source, self.fate, strict=True)):
            if j is not None:
                out[i] = min(max(sv[j], lo[i]), hi[i])
            else:
                out[i] = lo[i] if f == "lower" else hi[i]
        return out


def contained_networks(networks: Sequence[Network]) -> dict[str, list[Containment]]:
    """For each network, the smaller networks of the list it contains (one element at a limit).

    Parameters
    ----------
    networks:
        Series-parallel networks, e.g. from :func:`enumerate_networks`.

    Returns
    -------
    dict
        Network name -> its containments, one per (smaller network, element,
        limit), by element order then limit; networks not in the list (e.g.
        the parallel spring alone) are skipped.
    """
    by_key: dict[tuple, Network] = {}
    for net in networks:
        if net.tree is not None:
            by_key.setdefault(canonical_key(net), net)
    out: dict[str, list[Containment]] = {}
    for net in networks:
        found: list[Containment] = []
        if net.tree is None:
            out[net.name] = found
            continue
        for el in net.elements:
            for limit in ("zero", "infinite"):
                red = reduce_network(net, {el.name: limit})
                small = by_key.get(red.key) if red.key is not None else None
                if small is None or small.name == net.name:
                    continue
                small_red = reduce_network(small, {})
                pos = {nm: small.element_names.index(nm) for nm in small_red.order}
                pair = dict(zip(red.order, (pos[nm] for nm in small_red.order), strict=True))
                found.append(
                    Containment(
                        larger=net.name,
                        smaller=small.name,
                        element=el.name,
                        limit=limit,  # type: ignore[arg-type]
                        source=tuple(pair.get(nm) for nm in net.element_names),
                        fate=tuple(red.fate[nm] for nm in net.element_names),
                    )
                )
        out[net.name] = found
    return out
