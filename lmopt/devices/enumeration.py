"""Enumeration of series-parallel networks of springs, dampers and inerters.

:func:`enumerate_networks` lists every series-parallel network of at most
``max_elements`` springs, dampers and inerters, each once in a canonical form:

* series and parallel order is ignored (``k1 || c1`` is ``c1 || k1``);
* reducible networks are left out: two elements of the same type directly in
  series or directly in parallel are one element of that type (``k1 || k2`` is a
  spring ``k1 + k2``), so the search over element values already covers them;
* optional per-type limits (``max_per_type={"spring": 2, ...}``);
* optionally every network is placed in parallel with one more spring
  (``parallel_with="k_y"``, the bush's static stiffness of L1..L6). That spring
  does not count towards ``max_elements`` or ``max_per_type``, and a network
  with a spring directly in parallel with it is reducible and left out.

The number of networks of exactly ``n`` elements matches
``/work/shared/domain-notes.md`` section 2: 3, 12, 56, 312, 1896, 12412 for
n = 1..6, 3, 6, 20, 90, 432, 2202 irreducible, and OEIS A000084 with one type.

Names are stable: ``E4-017`` is the 17th irreducible network of 4 elements in
the canonical order, whatever the per-type limits or the parallel spring (they
only leave gaps). The canonical order sorts children by (number of elements,
spring < damper < inerter < parallel group < series group, their children in
turn); networks of one size are listed in that order. Elements are named by type
and index in order of appearance in the canonical expression: ``k1, k2`` springs
(N/m), ``c1`` dampers (Ns/m), ``b1`` inerters (kg).

Default bounds (:data:`DEFAULT_BOUNDS`) span the devices of railway suspensions
and of the two-mass system of Lewis et al. with margin, five decades per type:
springs 1e3..1e8 N/m (the paper's k_y 2.55e5, k_s 2.99e5), dampers 1e1..1e6
Ns/m (c_s 5.2e4), inerters 1e0..1e5 kg (b_s 6.67e3). The default value is the
geometric mean of the bounds. The wide bounds let an element approach its two
limits (removed, rigid) closely, which the containment below relies on.

Containment: a network contains a smaller one as a limit of element values. An
element going to 0 removes it (and opens a series group it is in); going to
infinity makes it rigid (and shorts a parallel group it is in). After a limit,
same-type elements now directly in series or parallel merge.
:func:`contained_networks` finds, for each network, the smaller listed networks
it reduces to with one element at a limit, and :meth:`Containment.map_values`
maps the smaller network's element values into the larger one's vector, the
extra elements at a bound (lower for "0", upper for "infinity"), to warm-start
the larger network's search. :func:`reduce_network` applies several limits at
once, e.g. for elements that an optimum left at a bound.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Literal, Union

import numpy as np

from lmopt.errors import InputError
from lmopt.networks import Element, Network, Node

__all__ = [
    "DEFAULT_BOUNDS",
    "KIND_LETTERS",
    "MAX_ELEMENTS",
    "Containment",
    "Reduction",
    "canonical_key",
    "contained_networks",
    "count_networks",
    "enumerate_networks",
    "is_enumerated_name",
    "reduce_network",
]

DEFAULT_BOUNDS: dict[str, tuple[float, float]] = {
    "spring": (1.0e3, 1.0e8),  # N/m
    "damper": (1.0e1, 1.0e6),  # Ns/m
    "inerter": (1.0e0, 1.0e5),  # kg
}
"""Default optimisation bounds of an enumerated element, per type, SI units."""

KIND_LETTERS: dict[str, str] = {"spring": "k", "damper": "c", "inerter": "b"}
"""The letter that names an enumerated element of each type (``k1``, ``c1``, ``b1``)."""

MAX_ELEMENTS = 7
"""Largest ``max_elements`` accepted (7 elements: about 12 000 irreducible networks)."""

_KINDS = tuple(KIND_LETTERS.values())  # ("k", "c", "b"): the leaf order
_LETTER_KIND = {v: k for k, v in KIND_LETTERS.items()}
_ENUMERATED_ELEMENT = re.compile(r"^[kcb][0-9]+$")
_ENUMERATED_NAME = re.compile(r"^[ER][0-9]+-[0-9]+$")

# A canonical tree is a leaf letter ("k", "c", "b") or (op, children) with op "P"
# (parallel) or "S" (series), children sorted by _key and never of the same op.
Tree = Union[str, tuple[str, tuple["Tree", ...]]]  # noqa: UP007 (recursive alias)


def is_enumerated_name(name: str) -> bool:
    """True for a name that :func:`enumerate_networks` gives (``E4-017``, ``R3-002``)."""
    return bool(_ENUMERATED_NAME.match(name))


# ---------------------------------------------------------------------------
# Canonical trees
# ---------------------------------------------------------------------------


def _size(t: Tree) -> int:
    return 1 if isinstance(t, str) else sum(_size(c) for c in t[1])


def _key(t: Tree) -> tuple:
    """Sort key: size, then leaf type / group type, then the children's keys."""
    if isinstance(t, str):
        if t in _KINDS:
            return (1, _KINDS.index(t), ())
        return (1, -1, (t,))  # a distinguished element (e.g. "=k_y") sorts first
    return (_size(t), 3 if t[0] == "P" else 4, tuple(_key(c) for c in t[1]))


def _node(op: str, children: Sequence[Tree]) -> Tree:
    return (op, tuple(sorted(children, key=_key)))


def _irreducible_group(children: Sequence[Tree]) -> bool:
    leaves = [c for c in children if isinstance(c, str)]
    return len(leaves) == len(set(leaves))


@cache
def _trees(n: int, kinds: tuple[str, ...], irreducible: bool) -> tuple[Tree, ...]:
    """Every canonical tree of exactly ``n`` leaves, sorted by :func:`_key`."""
    if n == 1:
        return kinds
    out = list(_groups(n, "P", kinds, irreducible)) + list(_groups(n, "S", kinds, irreducible))
    return tuple(sorted(out, key=_key))


@cache
def _groups(n: int, op: str, kinds: tuple[str, ...], irreducible: bool) -> tuple[Tree, ...]:
    """Trees of ``n`` leaves whose root is ``op``: multisets of >= 2 children not of ``op``."""
    other = "S" if op == "P" else "P"
    cands: list[Tree] = []
    for m in range(1, n):
        cands += [t for t in _trees(m, kinds, irreducible) if isinstance(t, str) or t[0] == other]
    sizes = [_size(t) for t in cands]
    out: list[Tree] = []

    def pick(start: int, left: int, chosen: list[Tree]) -> None:
        if left == 0:
            if len(chosen) >= 2:
                out.append((op, tuple(chosen)))
            return
        for j in range(start, len(cands)):
            if sizes[j] > left:
                continue
            leaf = isinstance(cands[j], str)
            if irreducible and leaf and chosen and chosen[-1] == cands[j]:
                continue  # two same-type elements directly in this group
            chosen.append(cands[j])
            pick(j, left - sizes[j], chosen)
            chosen.pop()

    pick(0, n, [])
    # children were picked in cands order (sorted by size then key): already canonical
    return tuple(out)


def _counts(t: Tree) -> dict[str, int]:
    if isinstance(t, str):
        return {t: 1} if t in _KINDS else {}
    out: dict[str, int] = {}
    for c in t[1]:
        for k, v in _counts(c).items():
            out[k] = out.get(k, 0) + v
    return out


@cache
def _stable_index(n: int) -> dict[tuple, int]:
    """Position (1-based) of each irreducible tree of ``n`` elements of all types."""
    return {_key(t): i + 1 for i, t in enumerate(_trees(n, _KINDS, True))}


def count_networks(n: int, *, kinds: int = 3, irreducible: bool = True) -> int:
    """Number of series-parallel networks of exactly ``n`` elements of ``kinds`` types.

    Parameters
    ----------
    n:
        Number of elements, >= 1.
    kinds:
        Number of element types (1: identical elements, OEIS A000084; 3:
        springs, dampers and inerters).
    irreducible:
        Leave out networks with two same-type elements directly in series or in
        parallel.
    """
    return len(_trees(n, _KINDS[:kinds], irreducible))


# ---------------------------------------------------------------------------
# Enumeration
# ---------------------------------------------------------------------------


def _spring(name: str) -> Element:
    lo, hi = DEFAULT_BOUNDS["spring"]
    return Element(name, "spring", math.sqrt(lo * hi), lo, hi, "parallel spring")


def _parallel_element(parallel_with: str | Element | None) -> Element | None:
    if parallel_with is None:
        return None
    el = _spring(parallel_with) if isinstance(parallel_with, str) else parallel_with
    if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", el.name) or _ENUMERATED_ELEMENT.match(el.name):
        raise InputError(
            f"parallel_with: '{el.name}' cannot name the parallel spring: use a name such as "
            "k_y that is not an enumerated element's name (k1, c1, b1, ...)",
            key="parallel_with",
        )
    if el.kind != "spring":
        raise InputError(
            f"parallel_with: '{el.name}' is a {el.kind}; the parallel element must be a spring",
            key="parallel_with",
        )
    return el


def _limits(max_per_type: Mapping[str, int] | None, max_elements: int) -> dict[str, int]:
    limits = {k: max_elements for k in KIND_LETTERS}
    for kind, v in (max_per_type or {}).items():
        if kind not in KIND_LETTERS:
            raise InputError(
                f"max_per_type: '{kind}' is not one of spring, damper, inerter",
                key=f"max_per_type.{kind}",
            )
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise InputError(
                f"max_per_type: expected a whole number >= 0 of {kind}s, got {v!r}",
                key=f"max_per_type.{kind}",
            )
        limits[kind] = v
    return limits


def enumerate_networks(
    max_elements: int,
    max_per_type: Mapping[str, int] | None = None,
    parallel_with: str | Element | None = None,
    *,
    irreducible: bool = True,
    min_elements: int = 1,
) -> list[Network]:
    """Every series-parallel network of ``min_elements``..``max_elements`` elements.

    Parameters
    ----------
    max_elements:
        Most elements per network (not counting ``parallel_with``), 1..:data:`MAX_ELEMENTS`.
    max_per_type:
        Most elements of each type, e.g. ``{"spring": 2, "damper": 2, "inerter": 2}``;
        a type not named is limited by ``max_elements`` only.
    parallel_with:
        A spring placed in parallel with every network: its name (default value
        and bounds from :data:`DEFAULT_BOUNDS`) or an :class:`~lmopt.networks.Element`.
    irreducible:
        Leave out reducible networks (the default). With ``False`` they are listed
        too and named ``R<n>-<index>`` (index within this list, not stable).
    min_elements:
        Fewest elements per network.

    Returns
    -------
    list of Network
        By increasing number of elements, then in canonical order. Each has the
        name ``E<n>-<index>``, ``expression``, ``tree``, elements with
        :data:`DEFAULT_BOUNDS`, ``source="enumerated"`` and a description
        counting its elements by type.

    Raises
    ------
    InputError
        For a limit out of range or a bad ``parallel_with``.
    """
    if isinstance(max_elements, bool) or not isinstance(max_elements, int):
        raise InputError(
            f"max_elements: expected a whole number, got {max_elements!r}", key="max_elements"
        )
    if not 1 <= max_elements <= MAX_ELEMENTS:
        raise InputError(
            f"max_elements: expected 1..{MAX_ELEMENTS}, got {max_elements} (networks of "
            f"{MAX_ELEMENTS + 1} elements number tens of thousands)",
            key="max_elements",
        )
    limits = _limits(max_per_type, max_elements)
    pel = _parallel_element(parallel_with)
    kinds = tuple(KIND_LETTERS[k] for k in KIND_LETTERS if limits[k] > 0)
    out: list[Network] = []
    for n in range(max(1, min_elements), max_elements + 1):
        if not kinds:
            break
        stable = _stable_index(n)
        width = max(3, len(str(len(stable))))
        n_reducible = 0
        for t in _trees(n, kinds, irreducible):
            counts = _counts(t)
            if any(counts.get(KIND_LETTERS[k], 0) > limits[k] for k in KIND_LETTERS):
                continue
            top = t[1] if not isinstance(t, str) and t[0] == "P" else (t,)
            if pel is not None and irreducible and "k" in top:
                continue  # a spring directly in parallel with the parallel spring: reducible
            idx = stable.get(_key(t))
            if idx is not None:
                name = f"E{n}-{idx:0{width}d}"
            else:
                n_reducible += 1
                name = f"R{n}-{n_reducible:0{width}d}"
            out.append(_network(name, t, pel))
    return out


def _labelled(t: Tree, pel: Element | None) -> tuple[Node, list[Element]]:
    """Node tree and elements (named k1, c1, b1, ... in order of appearance)."""
    counter = dict.fromkeys(_KINDS, 0)
    elements: list[Element] = []

    def build(t: Tree) -> Node:
        if isinstance(t, str):
            counter[t] += 1
            kind = _LETTER_KIND[t]
            lo, hi = DEFAULT_BOUNDS[kind]
            el = Element(f"{t}{counter[t]}", kind, math.sqrt(lo * hi), lo, hi)
            elements.append(el)
            return Node("element", name=el.name)
        return Node("parallel" if t[0] == "P" else "series", children=tuple(build(c) for c in t[1]))

    node = build(t)
    if pel is not None:
        inner = list(node.children) if node.op == "parallel" else [node]
        node = Node("parallel", children=(Node("element", name=pel.name), *inner))
        elements.insert(0, pel)
    return node, elements


def _network(name: str, t: Tree, pel: Element | None) -> Network:
    node, elements = _labelled(t, pel)
    counts = _counts(t)
    parts = [
        f"{counts[KIND_LETTERS[k]]} {k}{'s' if counts[KIND_LETTERS[k]] > 1 else ''}"
        for k in KIND_LETTERS
        if counts.get(KIND_LETTERS[k])
    ]
    extra = f", in parallel with {pel.name}" if pel is not None else ""
    return Network(
        name=name,
        expression=str(node),
        elements=tuple(elements),
        tree=node,
        description=f"enumerated: {', '.join(parts)}{extra}",
        source="enumerated",
    )


# ---------------------------------------------------------------------------
# Limits, reduction and containment
# ---------------------------------------------------------------------------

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


def _to_tree(node: Node) -> Tree | tuple:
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
        return (1, _KINDS.index(KIND_LETTERS[kinds[t]]), ()), [t]
    op, children = t
    parts = sorted((_canonical(c, kinds, distinguished) for c in children), key=lambda p: p[0])
    size = sum(p[0][0] for p in parts)
    key = (size, 3 if op == "P" else 4, tuple(p[0] for p in parts))
    return key, [nm for p in parts for nm in p[1]]


def _distinguished(network: Network) -> set[str]:
    """Elements kept by name in canonical forms: those not named like k1, c1, b1."""
    return {e.name for e in network.elements if not _ENUMERATED_ELEMENT.match(e.name)}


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
