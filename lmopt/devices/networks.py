"""Series-parallel networks of springs, dampers and inerters, and their admittances.

A network is written as an expression over element names::

    k_y || (k_s -- (c_s || b_s))

``||`` joins branches in parallel (admittances add) and ``--`` joins them in
series (reciprocals of admittances add). Mixing the two at one level without
parentheses is rejected as ambiguous. Each element is declared with its type:

=========  ==============  ==========  =======
type       admittance      value unit  symbol
=========  ==============  ==========  =======
spring     k / s           N/m         k
damper     c               Ns/m        c
inerter    b s             kg          b
=========  ==============  ==========  =======

The admittance ``Y(s)`` of one device is force / relative velocity (Ns/m).
:class:`~lmopt.devices.admittance.Admittance` holds it as an exact ratio of polynomials
(common factors cancelled to rounding) and splits it for the Location Matrix state space as::

    Y(s) = b_inf s + d + k0 / s + Y_sp(s)

with ``b_inf`` the inertance seen at high frequency (kg), ``d`` the direct
damping (Ns/m), ``k0`` the static stiffness ``lim_{s->0} s Y(s)`` (N/m) and
``Y_sp`` strictly proper with no pole at ``s = 0``. Realising only ``Y_sp``
gives a state space without the spurious zero eigenvalues that the paper's
realisation of ``Y'(s) = Y(s)/s`` carries (see :mod:`lmopt.dynamics.statespace`).

This module knows nothing of files: :func:`network_from_mapping` takes the
plain data a network file holds.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.devices.grammar import Node, parse_expression
from lmopt.devices.polynomials import (
    format_polynomial,
)
from lmopt.errors import InputError, did_you_mean, shown

ELEMENT_KINDS: dict[str, str] = {"spring": "N/m", "damper": "Ns/m", "inerter": "kg"}
"""Element types and the unit of their value."""

MAX_ELEMENT_VALUE = 1.0e12
"""Largest element value or bound accepted from a user (N/m, Ns/m or kg; checked where
network files and configs are read): beyond it a device is rigid to double precision
next to any vehicle's masses and the state space overflows. Networks built by lmopt
itself (e.g. a Bott-Duffin synthesis) may exceed it."""

ELEMENT_DEFAULTS: dict[str, tuple[float, float, float]] = {
    "spring": (1.0e5, 1.0e3, 1.0e8),
    "damper": (1.0e4, 1.0e1, 1.0e6),
    "inerter": (1.0e2, 1.0e0, 1.0e5),
}
"""Default ``(value, lower, upper)`` per element type, in N/m, Ns/m and kg.

The ranges span what railway and road suspension devices use: springs from a
soft secondary (1e3 N/m) to a near-rigid bush (1e8 N/m), dampers from light
(10 Ns/m) to very heavy (1e6 Ns/m), inerters from 1 kg to 1e5 kg (inertance
well above the bodies' masses, where a device would dominate them)."""

_KIND_ALIASES = {
    "spring": "spring",
    "k": "spring",
    "stiffness": "spring",
    "damper": "damper",
    "c": "damper",
    "damping": "damper",
    "inerter": "inerter",
    "b": "inerter",
    "inertance": "inerter",
}

# ---------------------------------------------------------------------------
# Polynomial helpers (coefficients highest power first, numpy.polyval order)
# ---------------------------------------------------------------------------


# ---------------------------------------------------------------------------
# Expression grammar
# ---------------------------------------------------------------------------


# ---------------------------------------------------------------------------
# Networks
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Element:
    """One spring, damper or inerter of a network.

    ``value`` is the default value and ``lower``/``upper`` the default
    optimisation bounds, all in the element's unit (:attr:`unit`).
    """

    name: str
    kind: str
    value: float
    lower: float
    upper: float
    description: str = ""

    @property
    def unit(self) -> str:
        """N/m for a spring, Ns/m for a damper, kg for an inerter."""
        return ELEMENT_KINDS[self.kind]

    def admittance(self, value: float) -> Admittance:
        """The element's own admittance as a polynomial ratio."""
        if self.kind == "spring":
            return Admittance(np.array([value]), np.array([1.0, 0.0]))
        if self.kind == "damper":
            return Admittance(np.array([value]), np.array([1.0]))
        return Admittance(np.array([value, 0.0]), np.array([1.0]))


@dataclass(frozen=True)
class Network:
    """A candidate device: a series-parallel network or a fixed rational admittance.

    Attributes
    ----------
    name: short name, e.g. ``L4``.
    expression: the network expression (or ``"Y(s) = ..."`` for a fixed admittance).
    elements: the elements, in declaration order; the order of every value vector.
    tree: the parsed expression, or None for a fixed admittance.
    fixed: the fixed admittance of a polynomial network, else None.
    """

    name: str
    expression: str
    elements: tuple[Element, ...]
    tree: Node | None = None
    fixed: Admittance | None = None
    description: str = ""
    source: str = ""
    _index: dict[str, int] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        self._index.update({e.name: i for i, e in enumerate(self.elements)})

    @property
    def element_names(self) -> list[str]:
        return [e.name for e in self.elements]

    @property
    def defaults(self) -> np.ndarray:
        """Default element values, in element order and units."""
        return np.array([e.value for e in self.elements], dtype=float)

    def values_vector(self, values: Mapping[str, float] | Sequence[float] | None) -> np.ndarray:
        """Element values as a vector in element order (defaults where a mapping is silent)."""
        if values is None:
            return self.defaults
        if isinstance(values, Mapping):
            vec = self.defaults
            for k, v in values.items():
                if k not in self._index:
                    raise KeyError(k)
                vec[self._index[k]] = float(v)
            return vec
        vec = np.asarray(values, dtype=float)
        if vec.shape != (len(self.elements),):
            raise ValueError(
                f"network {self.name} takes {len(self.elements)} element values, got {vec.shape}"
            )
        return vec

    @classmethod
    def from_expression(
        cls,
        expression: str,
        elements: Mapping[str, str | Mapping[str, object]] | None = None,
        *,
        name: str = "network",
        description: str = "",
    ) -> Network:
        """A network from an expression such as ``"k || (c -- b)"``.

        Parameters
        ----------
        expression:
            Element names joined by ``||`` (parallel) and ``--`` (series).
        elements:
            Per element name either its type (``"spring"``, ``"damper"``,
            ``"inerter"``) or a full definition ``{type, value, bounds}`` as in a
            network file (value in N/m, Ns/m or kg). Left out, or for a name it
            does not list, the type comes from the name's first letter (``k``
            spring, ``c`` damper, ``b`` inerter) and the value and bounds from
            :data:`ELEMENT_DEFAULTS`.
        name, description:
            As in a network file.

        Raises
        ------
        InputError
            An expression that does not parse, or an element whose type is unknown.
        """
        decl: dict[str, object] = {}
        given = dict(elements or {})
        try:
            used = parse_expression(expression).element_names()
        except ValueError as exc:
            raise InputError(f"cannot parse {shown(expression)}: {exc}", key="expression") from None
        for el in used:
            spec = given.pop(el, None)
            if isinstance(spec, Mapping):
                decl[el] = dict(spec)
                continue
            kind = _KIND_ALIASES.get(str(spec).lower()) if spec is not None else None
            if kind is None and spec is None:
                kind = {"k": "spring", "c": "damper", "b": "inerter"}.get(el[:1].lower())
            if kind is None:
                raise InputError(
                    f"element '{el}': give its type (spring, damper or inerter)"
                    + ("" if spec is None else f", not '{spec}'"),
                    key=f"elements.{el}",
                )
            value, lower, upper = ELEMENT_DEFAULTS[kind]
            decl[el] = {"type": kind, "value": value, "bounds": [lower, upper]}
        if given:
            raise InputError(
                f"elements {sorted(given)} are not in the expression {shown(expression)}",
                key="elements",
            )
        data = {"name": name, "description": description, "expression": expression}
        return network_from_mapping({**data, "elements": decl}, source="")

    def rational(self, values: Mapping[str, float] | Sequence[float] | None = None) -> Admittance:
        """``Y(s)`` as an exact polynomial ratio for the given element values."""
        if self.fixed is not None:
            return self.fixed
        vec = self.values_vector(values)
        assert self.tree is not None

        def build(node: Node) -> Admittance:
            if node.op == "element":
                i = self._index[node.name]
                return self.elements[i].admittance(vec[i])
            parts = [build(c) for c in node.children]
            acc = parts[0]
            for p in parts[1:]:
                if node.op == "parallel":
                    acc = acc.parallel(p, cancel=False)
                else:
                    acc = acc.series(p, cancel=False)
            return acc

        # intermediate results cancel powers of s only; common roots once, at the end
        return build(self.tree).cancelled()

    def admittance(
        self, s: complex | np.ndarray, values: Mapping[str, float] | Sequence[float] | None = None
    ) -> np.ndarray:
        """Evaluate ``Y(s)`` (Ns/m) directly from the tree at complex ``s`` (rad/s).

        This is the cheap path used per candidate: no polynomials are formed.
        ``s`` must avoid 0 when the network has a spring path.
        """
        s = np.asarray(s, dtype=complex)
        if self.fixed is not None:
            return self.fixed(s)
        vec = self.values_vector(values)
        assert self.tree is not None

        def ev(node: Node) -> np.ndarray:
            if node.op == "element":
                i = self._index[node.name]
                kind, v = self.elements[i].kind, vec[i]
                if kind == "spring":
                    return v / s
                if kind == "damper":
                    return np.full(s.shape, v, dtype=complex)
                return v * s
            parts = [ev(c) for c in node.children]
            if node.op == "parallel":
                return sum(parts[1:], parts[0])
            return 1.0 / sum((1.0 / p for p in parts[1:]), 1.0 / parts[0])

        with np.errstate(divide="ignore", invalid="ignore"):
            return ev(self.tree)

    def static_stiffness(
        self, values: Mapping[str, float] | Sequence[float] | None = None
    ) -> float:
        """``lim_{s->0} s Y(s)``, N/m."""
        return self.rational(values).static_stiffness

    def n_states(self, values: Mapping[str, float] | Sequence[float] | None = None) -> int:
        """Internal states per device of the realisation without spurious states."""
        return self.rational(values).split().n_states


def network_from_mapping(data: Mapping, *, source: str = "", name: str | None = None) -> Network:
    """Build a :class:`Network` from the plain data of a network file.

    Expected keys: ``name``, ``description`` (optional), and either
    ``expression`` with ``elements`` (a mapping of element name to
    ``{type, value, bounds: [lower, upper], description}``) or ``admittance``
    with ``num`` and ``den`` coefficient lists (highest power first, Y(s) in
    Ns/m), checked to be positive-real.

    Raises
    ------
    InputError
        Naming ``source`` and the key at fault.
    """

    def fail(msg: str, key: str) -> InputError:
        return InputError(msg, file=source or None, key=key)

    if not isinstance(data, Mapping):
        raise fail(
            "a network definition must be a mapping with 'name' and 'expression' + 'elements' "
            f"(or 'admittance'), got {type(data).__name__}",
            "network",
        )
    allowed = {"name", "description", "expression", "elements", "admittance"}
    for k in data:
        if k not in allowed:
            hint = did_you_mean(str(k), sorted(allowed))
            raise fail(f"unknown key '{k}'{hint}; expected one of {sorted(allowed)}", str(k))
    net_name = str(data.get("name") or name or "")
    if not net_name:
        raise fail("the network has no 'name'", "name")
    description = str(data.get("description", ""))
    if "admittance" in data:
        return _polynomial_network(data, net_name, description, source, fail)
    if "expression" not in data:
        raise fail("give either 'expression' with 'elements' or 'admittance'", "expression")
    expression = str(data["expression"])
    try:
        tree = parse_expression(expression)
    except ValueError as exc:
        raise fail(f"cannot parse {shown(expression)}: {exc}", "expression") from None
    decl = data.get("elements") or {}
    if not isinstance(decl, Mapping):
        raise fail("'elements' must map element names to {type, value, bounds}", "elements")
    used = tree.element_names()
    for nm in used:
        if nm not in decl:
            hint = did_you_mean(nm, list(decl))
            raise fail(
                f"element '{nm}' in expression {shown(expression)} is not declared under "
                f"'elements'{hint}; declared: {sorted(decl)}",
                f"elements.{nm}",
            )
    for nm in decl:
        if nm not in used:
            raise fail(
                f"element '{nm}' is declared but not used in expression {shown(expression)}",
                f"elements.{nm}",
            )
    elements = tuple(_element(nm, decl[nm], fail) for nm in used)
    return Network(
        name=net_name,
        expression=str(tree),
        elements=elements,
        tree=tree,
        description=description,
        source=source,
    )


def _element(name: str, spec: object, fail) -> Element:
    key = f"elements.{name}"
    if not isinstance(spec, Mapping):
        raise fail("an element is a mapping {type, value, bounds}", key)
    for k in spec:
        if k not in {"type", "value", "bounds", "description"}:
            raise fail(f"unknown key '{k}'; expected type, value, bounds, description", key)
    kind = _KIND_ALIASES.get(str(spec.get("type", "")).lower())
    if kind is None:
        raise fail(
            f"type '{spec.get('type')}' is not one of spring, damper, inerter", f"{key}.type"
        )
    value = _positive(spec.get("value"), f"{key}.value", fail)
    bounds = spec.get("bounds")
    if bounds is None:
        lower, upper = value / 100.0, value * 100.0
    else:
        if not isinstance(bounds, Sequence) or isinstance(bounds, str) or len(bounds) != 2:
            raise fail("bounds must be [lower, upper]", f"{key}.bounds")
        lower = _positive(bounds[0], f"{key}.bounds", fail)
        upper = _positive(bounds[1], f"{key}.bounds", fail)
        if not lower < upper:
            raise fail(
                f"bounds [{lower:g}, {upper:g}] are empty: need lower < upper", f"{key}.bounds"
            )
    return Element(name, kind, value, lower, upper, str(spec.get("description", "")))


def _positive(x: object, key: str, fail) -> float:
    try:
        v = float(x)  # type: ignore[arg-type]
    except OverflowError:  # an integer of 309 digits or more
        raise fail(
            f"number out of range: {shown(x)} is beyond what a double-precision number holds "
            f"(element values are limited to {MAX_ELEMENT_VALUE:g})",
            key,
        ) from None
    except (TypeError, ValueError):
        raise fail(f"expected a positive number, got {shown(x)}", key) from None
    if not math.isfinite(v) or v <= 0.0:
        raise fail(f"expected a positive finite number, got {shown(x)}", key)
    return v


def _polynomial_network(data: Mapping, name: str, description: str, source: str, fail) -> Network:
    from lmopt.devices.passivity import check_positive_real

    spec = data["admittance"]
    if not isinstance(spec, Mapping) or "num" not in spec or "den" not in spec:
        raise fail("'admittance' needs 'num' and 'den' coefficient lists", "admittance")
    coeffs = {}
    for k in ("num", "den"):
        seq = spec[k]
        if not isinstance(seq, Sequence) or isinstance(seq, str) or not seq:
            raise fail("expected a list of coefficients, highest power first", f"admittance.{k}")
        try:
            arr = np.asarray([float(v) for v in seq])
        except (TypeError, ValueError, OverflowError):
            raise fail(
                f"non-numeric coefficient in {shown(list(seq))}", f"admittance.{k}"
            ) from None
        if not np.all(np.isfinite(arr)):
            raise fail("coefficients must be finite", f"admittance.{k}")
        coeffs[k] = arr
    if not np.any(coeffs["den"]):
        raise fail("the denominator is zero", "admittance.den")
    report = check_positive_real(coeffs["num"], coeffs["den"])
    if not report.passive:
        raise fail(
            f"Y(s) = ({format_polynomial(coeffs['num'])}) / ({format_polynomial(coeffs['den'])}) "
            f"cannot be realised by a passive network: {report.reason}",
            "admittance",
        )
    adm = Admittance.from_coefficients(coeffs["num"], coeffs["den"])
    return Network(
        name=name,
        expression=f"Y(s) = {adm}",
        elements=(),
        fixed=adm,
        description=description,
        source=source,
    )
