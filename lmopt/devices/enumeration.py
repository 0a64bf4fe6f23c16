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
Ns/m (c_s 5.2e4), inerters 1e0..1e5 kg (b_s 6.67e3): the ranges of
:data:`lmopt.devices.networks.ELEMENT_DEFAULTS`, whose values (1e5 N/m, 1e4
Ns/m, 1e2 kg) are the default values too (the geometric mean of per-type
bounds that exclude them). The wide bounds let an element approach its two
limits (removed, rigid) closely, which the containment relies on; they do so
only as far as they reach: a spring at 1e8 N/m in series with an inerter of
b kg is rigid only well below sqrt(1e8 / b) rad/s, a damper at 1e6 Ns/m in
series with b kg only well below 1e6 / b rad/s.

Limits, containment and the value mapping used to warm-start a search live in
:mod:`lmopt.devices.containment`.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Union

from lmopt.devices.grammar import Node
from lmopt.devices.networks import ELEMENT_DEFAULTS, Element, Network
from lmopt.errors import InputError, shown

__all__ = [
    "DEFAULT_BOUNDS",
    "ENUMERATED_ELEMENT",
    "KIND_LETTERS",
    "LEAF_ORDER",
    "MAX_ELEMENTS",
    "EnumerationSpec",
    "count_networks",
    "default_value",
    "enumerate_networks",
    "enumeration_listing",
    "enumeration_spec",
    "enumeration_text",
    "is_enumerated_name",
    "parse_per_type",
]

DEFAULT_BOUNDS: dict[str, tuple[float, float]] = {
    kind: (lower, upper) for kind, (_value, lower, upper) in ELEMENT_DEFAULTS.items()
}
"""Default optimisation bounds of an enumerated element, per type, SI units: springs
1e3..1e8 N/m, dampers 1e1..1e6 Ns/m, inerters 1e0..1e5 kg."""


def default_value(kind: str, lower: float, upper: float) -> float:
    """The default value of an element of ``kind`` with bounds ``[lower, upper]``.

    :data:`lmopt.devices.networks.ELEMENT_DEFAULTS`' value when inside the bounds,
    else their geometric mean.
    """
    value = ELEMENT_DEFAULTS[kind][0]
    return value if lower <= value <= upper else math.sqrt(lower * upper)


KIND_LETTERS: dict[str, str] = {"spring": "k", "damper": "c", "inerter": "b"}
"""The letter that names an enumerated element of each type (``k1``, ``c1``, ``b1``)."""

MAX_ELEMENTS = 7
"""Largest ``max_elements`` accepted (7 elements: about 12 000 irreducible networks)."""

_KINDS = tuple(KIND_LETTERS.values())  # ("k", "c", "b"): the leaf order
_LETTER_KIND = {v: k for k, v in KIND_LETTERS.items()}
ENUMERATED_ELEMENT = re.compile(r"^[kcb][0-9]+$")
"""Names of enumerated elements; other names (the parallel spring) are kept by name."""
LEAF_ORDER = _KINDS
"""Leaf letters in canonical order: spring, damper, inerter."""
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
    return Element(name, "spring", default_value("spring", lo, hi), lo, hi, "parallel spring")


def _parallel_element(parallel_with: str | Element | None) -> Element | None:
    if parallel_with is None:
        return None
    el = _spring(parallel_with) if isinstance(parallel_with, str) else parallel_with
    if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", el.name) or ENUMERATED_ELEMENT.match(el.name):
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
                f"max_per_type: expected a whole number >= 0 of {kind}s, got {shown(v)}",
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
    bounds: Mapping[str, tuple[float, float]] | None = None,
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
        and bounds from :data:`DEFAULT_BOUNDS`) or an :class:`~lmopt.devices.networks.Element`.
    irreducible:
        Leave out reducible networks (the default). With ``False`` they are listed
        too and named ``R<n>-<index>`` (index within this list, not stable).
    min_elements:
        Fewest elements per network.
    bounds:
        Type -> ``(lower, upper)`` replacing :data:`DEFAULT_BOUNDS` for that
        type (SI units); default values from :func:`default_value`.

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
            f"max_elements: expected a whole number, got {shown(max_elements)}", key="max_elements"
        )
    if not 1 <= max_elements <= MAX_ELEMENTS:
        raise InputError(
            f"max_elements: expected 1..{MAX_ELEMENTS}, got {max_elements} (networks of "
            f"{MAX_ELEMENTS + 1} elements number tens of thousands)",
            key="max_elements",
        )
    limits = _limits(max_per_type, max_elements)
    pel = _parallel_element(parallel_with)
    type_bounds = _type_bounds(bounds)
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
            out.append(_network(name, t, pel, type_bounds))
    return out


def _type_bounds(bounds: Mapping[str, tuple[float, float]] | None) -> dict:
    out = dict(DEFAULT_BOUNDS)
    for kind, pair in (bounds or {}).items():
        if kind not in KIND_LETTERS:
            raise InputError(
                f"bounds: '{kind}' is not one of spring, damper, inerter", key=f"bounds.{kind}"
            )
        try:
            lo, hi = (float(x) for x in pair)
        except (TypeError, ValueError, OverflowError):
            raise InputError(
                f"bounds: expected [lower, upper] for {kind} (numbers within double precision), "
                f"got {shown(pair)}",
                key=f"bounds.{kind}",
            ) from None
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
            raise InputError(
                f"bounds: need 0 < lower < upper (finite) for {kind}, got [{lo:g}, {hi:g}]",
                key=f"bounds.{kind}",
            )
        out[kind] = (lo, hi)
    return out


@dataclass(frozen=True)
class EnumerationSpec:
    """What to enumerate, as a configuration gives it (see :func:`enumeration_spec`).

    ``parallel_with`` is the parallel spring's name (its value and bounds then
    come from where the caller finds that element) or a full
    :class:`~lmopt.devices.networks.Element`.
    """

    max_elements: int
    max_per_type: dict[str, int] | None = None
    parallel_with: str | Element | None = None
    bounds: dict[str, tuple[float, float]] | None = None

    def networks(self, parallel_element: Element | None = None) -> list[Network]:
        """The enumerated networks; ``parallel_element`` replaces a ``parallel_with`` name."""
        pw = self.parallel_with
        if isinstance(pw, str) and parallel_element is not None:
            if parallel_element.name != pw:
                raise ValueError(f"parallel element {parallel_element.name} is not {pw}")
            pw = parallel_element
        return enumerate_networks(self.max_elements, self.max_per_type, pw, bounds=self.bounds)


_SPEC_KEYS = ("max_elements", "max_per_type", "parallel_with", "bounds")


def enumeration_spec(data: object, *, file: str | None = None, key: str = "enumerate"):
    """Check the plain data of ``{enumerate: {...}}`` and return an :class:`EnumerationSpec`.

    Keys: ``max_elements`` (required, 1..:data:`MAX_ELEMENTS`), ``max_per_type``
    (``{spring: 2, damper: 2, inerter: 2}``), ``parallel_with`` (a spring's
    name, or ``{name, value, bounds: [lower, upper]}`` in N/m) and ``bounds``
    (``{spring: [lower, upper], ...}`` replacing :data:`DEFAULT_BOUNDS`).

    Raises
    ------
    InputError
        Naming ``file`` and the key at fault.
    """

    def fail(msg: str, sub: str = "") -> InputError:
        return InputError(msg, file=file, key=f"{key}.{sub}" if sub else key)

    if not isinstance(data, Mapping):
        raise fail("expected a mapping {max_elements, max_per_type, parallel_with, bounds}")
    for k in data:
        if k not in _SPEC_KEYS:
            near = difflib.get_close_matches(str(k), _SPEC_KEYS, n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise fail(f"unknown key '{k}'{hint}; expected one of {list(_SPEC_KEYS)}", str(k))
    if "max_elements" not in data:
        raise fail("give 'max_elements', the most elements per network (e.g. 4)", "max_elements")
    n = data["max_elements"]
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_ELEMENTS:
        raise fail(f"expected a whole number 1..{MAX_ELEMENTS}, got {shown(n)}", "max_elements")
    mpt = data.get("max_per_type")
    if mpt is not None and not isinstance(mpt, Mapping):
        raise fail("expected {spring: N, damper: N, inerter: N}", "max_per_type")
    pw = data.get("parallel_with")
    if isinstance(pw, Mapping):
        pw = _parallel_spec(pw, fail)
    elif pw is not None and not isinstance(pw, str):
        raise fail(
            f"expected a spring's name (e.g. k_y) or {{name, value, bounds}}, got {shown(pw)}",
            "parallel_with",
        )
    bounds = data.get("bounds")
    if bounds is not None and not isinstance(bounds, Mapping):
        raise fail("expected {spring: [lower, upper], damper: [...], inerter: [...]}", "bounds")
    try:
        _limits(mpt, n)
        _parallel_element(pw)
        _type_bounds(bounds)
    except InputError as exc:
        raise InputError(exc.message, file=file, key=f"{key}.{exc.key}") from None
    return EnumerationSpec(
        n,
        dict(mpt) if mpt is not None else None,
        pw,
        {k: tuple(v) for k, v in bounds.items()} if bounds is not None else None,
    )


def _parallel_spec(data: Mapping, fail) -> Element:
    allowed = ("name", "value", "bounds")
    for k in data:
        if k not in allowed:
            raise fail(f"unknown key '{k}'; expected {list(allowed)}", f"parallel_with.{k}")
    name = data.get("name")
    if not isinstance(name, str):
        raise fail("give the spring's 'name', e.g. k_y", "parallel_with.name")
    lo, hi = DEFAULT_BOUNDS["spring"]
    if "bounds" in data:
        b = data["bounds"]
        ok = isinstance(b, Sequence) and not isinstance(b, str) and len(b) == 2
        try:
            lo, hi = (float(x) for x in b) if ok else (math.nan, math.nan)
        except (TypeError, ValueError, OverflowError):
            lo = hi = math.nan
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
            raise fail(
                f"expected [lower, upper] with 0 < lower < upper, got {shown(b)}",
                "parallel_with.bounds",
            )
    value = data.get("value", default_value("spring", lo, hi))
    try:
        value = float(value)
    except (TypeError, ValueError, OverflowError):
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise fail(
            f"expected a positive value in N/m, got {shown(data.get('value'))}",
            "parallel_with.value",
        )
    return Element(name, "spring", value, lo, hi, "parallel spring")


def _labelled(
    t: Tree, pel: Element | None, bounds: Mapping[str, tuple[float, float]]
) -> tuple[Node, list[Element]]:
    """Node tree and elements (named k1, c1, b1, ... in order of appearance)."""
    counter = dict.fromkeys(_KINDS, 0)
    elements: list[Element] = []

    def build(t: Tree) -> Node:
        if isinstance(t, str):
            counter[t] += 1
            kind = _LETTER_KIND[t]
            lo, hi = bounds[kind]
            el = Element(f"{t}{counter[t]}", kind, default_value(kind, lo, hi), lo, hi)
            elements.append(el)
            return Node("element", name=el.name)
        return Node("parallel" if t[0] == "P" else "series", children=tuple(build(c) for c in t[1]))

    node = build(t)
    if pel is not None:
        inner = list(node.children) if node.op == "parallel" else [node]
        node = Node("parallel", children=(Node("element", name=pel.name), *inner))
        elements.insert(0, pel)
    return node, elements


def _network(name: str, t: Tree, pel: Element | None, bounds: Mapping) -> Network:
    node, elements = _labelled(t, pel, bounds)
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


def parse_per_type(text: str | None) -> dict[str, int] | None:
    """``"spring=2,damper=2,inerter=2"`` as a mapping (``None`` for ``None`` or empty).

    Raises
    ------
    InputError
        For a part that is not ``type=N`` with a whole N >= 0.
    """
    if not text:
        return None
    out: dict[str, int] = {}
    for part in text.split(","):
        kind, sep, num = part.strip().partition("=")
        if not sep or not num.strip().isdigit():
            raise InputError(
                f"expected type=N pairs such as spring=2,damper=2,inerter=2; got '{part}'",
                key="--max-per-type",
            )
        out[kind.strip()] = int(num)
    _limits(out, MAX_ELEMENTS)
    return out


def enumeration_listing(
    max_elements: int,
    max_per_type: Mapping[str, int] | None = None,
    parallel_with: str | Element | None = None,
) -> dict:
    """The enumerated networks as plain data: ``{count, networks: [{name, expression,
    description, elements: [{name, type, unit, value, lower, upper}]}]}``."""
    nets = enumerate_networks(max_elements, max_per_type, parallel_with)
    return {
        "count": len(nets),
        "networks": [
            {
                "name": n.name,
                "expression": n.expression,
                "description": n.description,
                "elements": [
                    {
                        "name": e.name,
                        "type": e.kind,
                        "unit": e.unit,
                        "value": e.value,
                        "lower": e.lower,
                        "upper": e.upper,
                    }
                    for e in n.elements
                ],
            }
            for n in nets
        ],
    }


def enumeration_text(listing: Mapping) -> str:
    """:func:`enumeration_listing` as lines: the count, then ``name: expression (elements)``."""
    lines = [f"{listing['count']} networks"]
    for net in listing["networks"]:
        elements = ", ".join(
            f"{e['name']} [{e['lower']:.4g}, {e['upper']:.4g}] {e['unit']}" for e in net["elements"]
        )
        lines.append(f"{net['name']}: {net['expression']}    ({elements})")
    return "\n".join(lines)
