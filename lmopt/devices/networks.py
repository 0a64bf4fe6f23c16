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
:class:`Admittance` holds it as an exact ratio of polynomials (common factors
cancelled to rounding) and splits it for the Location Matrix state space as::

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

import difflib
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from lmopt.errors import InputError

ELEMENT_KINDS: dict[str, str] = {"spring": "N/m", "damper": "Ns/m", "inerter": "kg"}
"""Element types and the unit of their value."""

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


def _trim(p: np.ndarray) -> np.ndarray:
    """Strip leading zeros; the zero polynomial is ``[0.0]``."""
    p = np.atleast_1d(np.asarray(p, dtype=float))
    nz = np.flatnonzero(p != 0.0)
    return p[nz[0] :].copy() if nz.size else np.zeros(1)


def _pmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Product of two polynomials (``numpy.polymul`` without its poly1d detour)."""
    return np.convolve(a, b)


def _padd(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sum of two polynomials, highest power first."""
    if a.size < b.size:
        a, b = b, a
    out = a.astype(float, copy=True)
    out[a.size - b.size :] += b
    return out


def _strip_s(p: np.ndarray) -> tuple[np.ndarray, int]:
    """Split ``p(s) = s^m q(s)`` with ``q(0) != 0``; returns ``(q, m)``."""
    p = _trim(p)
    m = 0
    while p.size > 1 and p[-1] == 0.0:
        p = p[:-1]
        m += 1
    return p, m


def _cancel_common_roots(num: np.ndarray, den: np.ndarray, rtol: float) -> tuple[np.ndarray, ...]:
    """Divide out roots (other than 0) that num and den share to within ``rtol``."""
    if num.size < 2 or den.size < 2:
        return num, den
    rn = list(np.roots(num))
    rd = list(np.roots(den))
    common: list[complex] = []
    for z in list(rn):
        if not rd:
            break
        dist = [abs(z - p) for p in rd]
        j = int(np.argmin(dist))
        if dist[j] <= rtol * max(1.0, abs(z)):
            common.append(0.5 * (z + rd[j]))
            rd.pop(j)
    if not common:
        return num, den
    g = np.real_if_close(np.poly(common), tol=1e6).real
    qn, rem_n = np.polydiv(num, g)
    qd, rem_d = np.polydiv(den, g)
    scale_n = np.max(np.abs(num))
    scale_d = np.max(np.abs(den))
    if np.max(np.abs(rem_n), initial=0.0) > 1e-6 * scale_n or (
        np.max(np.abs(rem_d), initial=0.0) > 1e-6 * scale_d
    ):
        return num, den  # not a clean common factor after all
    return _trim(qn), _trim(qd)


@dataclass(frozen=True)
class Admittance:
    """A rational admittance ``Y(s) = num(s) / den(s)`` in Ns/m.

    ``num`` and ``den`` are real coefficients, highest power first; ``den`` is
    monic after :meth:`cancelled`. Construct through :meth:`from_coefficients`
    to get the normalised form.
    """

    num: np.ndarray
    den: np.ndarray

    @classmethod
    def from_coefficients(
        cls, num: Sequence[float], den: Sequence[float], *, rtol: float = 1e-8
    ) -> Admittance:
        """Normalised ratio with common factors cancelled and a monic denominator."""
        return cls(_trim(np.asarray(num, float)), _trim(np.asarray(den, float))).cancelled(rtol)

    def cancelled(self, rtol: float = 1e-8) -> Admittance:
        """Cancel common powers of s exactly and other common roots to ``rtol``."""
        num, mn = _strip_s(self.num)
        den, md = _strip_s(self.den)
        if not np.any(den):
            raise ValueError("admittance denominator is zero")
        if not np.any(num):
            return Admittance(np.zeros(1), np.ones(1))
        m = min(mn, md)
        num = np.concatenate([num, np.zeros(mn - m)])
        den = np.concatenate([den, np.zeros(md - m)])
        num, den = _cancel_common_roots(num, den, rtol)
        lead = den[0]
        return Admittance(num / lead, den / lead)

    # -- arithmetic for series-parallel composition --------------------------
    def parallel(self, other: Admittance, *, cancel: bool = True) -> Admittance:
        """Admittances in parallel add (``cancel=False``: only common powers of s cancelled)."""
        num = _padd(_pmul(self.num, other.den), _pmul(other.num, self.den))
        out = Admittance(_trim(num), _trim(_pmul(self.den, other.den)))
        return out.cancelled() if cancel else out._s_cancelled()

    def series(self, other: Admittance, *, cancel: bool = True) -> Admittance:
        """In series the reciprocals add: Y = Y1 Y2 / (Y1 + Y2)."""
        num = _pmul(self.num, other.num)
        den = _padd(_pmul(self.den, other.num), _pmul(other.den, self.num))
        out = Admittance(_trim(num), _trim(den))
        return out.cancelled() if cancel else out._s_cancelled()

    def _s_cancelled(self) -> Admittance:
        """Common powers of s cancelled exactly (no root finding); not normalised."""
        num, mn = _strip_s(self.num)
        den, md = _strip_s(self.den)
        if not np.any(den):
            raise ValueError("admittance denominator is zero")
        m = min(mn, md)
        return Admittance(
            np.concatenate([num, np.zeros(mn - m)]), np.concatenate([den, np.zeros(md - m)])
        )

    def over_s(self) -> Admittance:
        """``Y'(s) = Y(s) / s``: force per relative acceleration (kg)."""
        return Admittance(self.num, np.concatenate([self.den, [0.0]])).cancelled()

    # -- evaluation ----------------------------------------------------------
    def __call__(self, s: complex | np.ndarray) -> np.ndarray:
        """Evaluate ``Y(s)`` (Ns/m) at complex frequencies ``s`` (rad/s)."""
        s = np.asarray(s, dtype=complex)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    @property
    def degree(self) -> int:
        """McMillan degree: the number of states of a minimal realisation."""
        return max(self.num.size, self.den.size) - 1

    @property
    def static_stiffness(self) -> float:
        """``lim_{s->0} s Y(s)`` in N/m (0 when there is no spring path)."""
        return self.split().k0

    def split(self) -> AdmittanceSplit:
        """Split into ``b_inf s + d + k0/s + Y_sp(s)``; see :class:`AdmittanceSplit`."""
        num, den = self.num, self.den
        if num.size - den.size > 1:
            raise ValueError(
                "admittance has a pole of order > 1 at infinity (relative degree "
                f"{den.size - num.size}); a passive network has at most an inerter's s term"
            )
        quotient, rem = np.polydiv(num, den) if num.size >= den.size else (np.zeros(1), num)
        quotient = np.concatenate([np.zeros(2 - quotient.size), quotient])
        b_inf, d = float(quotient[-2]), float(quotient[-1])
        rem = _trim(rem)
        q, m = _strip_s(den)
        if m > 1:
            raise ValueError(
                f"admittance has a pole of order {m} at s = 0; a passive network has 1"
            )
        k0 = 0.0
        if m == 1:
            k0 = float(np.polyval(rem, 0.0) / q[-1])
            r2 = _trim(np.polysub(rem, k0 * q))
            # r2(0) is zero up to rounding: divide by s
            r2 = r2[:-1] if r2.size > 1 else np.zeros(1)
            rem = _trim(r2)
        return AdmittanceSplit(b_inf=b_inf, d=d, k0=k0, num_sp=rem, den_sp=q)

    def __str__(self) -> str:
        return f"({format_polynomial(self.num)}) / ({format_polynomial(self.den)})"


@dataclass(frozen=True)
class AdmittanceSplit:
    """``Y(s) = b_inf s + d + k0 / s + num_sp(s) / den_sp(s)``.

    Attributes
    ----------
    b_inf: inertance at high frequency, kg.
    d: direct damping, Ns/m.
    k0: static stiffness, N/m.
    num_sp, den_sp: the strictly proper remainder, ``den_sp`` monic with
        ``den_sp(0) != 0``; ``deg den_sp`` device states per device.
    """

    b_inf: float
    d: float
    k0: float
    num_sp: np.ndarray
    den_sp: np.ndarray

    @property
    def n_states(self) -> int:
        """Internal states of one device in the realisation without spurious states."""
        return 0 if not np.any(self.num_sp) else self.den_sp.size - 1

    def realisation(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A balanced realisation ``(A, b, c)`` of ``Y_sp(s) = c (sI - A)^-1 b``.

        ``A`` is q x q, ``b`` is q x 1 and ``c`` is 1 x q (q = :attr:`n_states`).
        """
        q = self.n_states
        if q == 0:
            return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0))
        den = self.den_sp
        num = np.concatenate([np.zeros(q - self.num_sp.size), self.num_sp])
        A = np.zeros((q, q))
        A[:-1, 1:] = np.eye(q - 1)
        A[-1, :] = -den[:0:-1]
        b = np.zeros((q, 1))
        b[-1, 0] = 1.0
        c = num[::-1].reshape(1, q)
        # diagonal similarity that balances the companion matrix
        from scipy.linalg import matrix_balance

        _, (scale, _perm) = matrix_balance(A, permute=False, separate=True)
        T = np.diag(scale)
        Ti = np.diag(1.0 / scale)
        return Ti @ A @ T, Ti @ b, c @ T


def format_polynomial(p: np.ndarray, var: str = "s") -> str:
    """Human-readable polynomial, e.g. ``5.2e+04 s + 2.55e+05``."""
    p = _trim(p)
    deg = p.size - 1
    terms = []
    for i, a in enumerate(p):
        k = deg - i
        if a == 0.0 and p.size > 1:
            continue
        mag = f"{abs(a):.4g}"
        pw = "" if k == 0 else (f" {var}" if k == 1 else f" {var}^{k}")
        if k > 0 and mag == "1":
            mag, pw = "", pw.strip()
        sign = "-" if a < 0 else "+"
        terms.append((sign, f"{mag}{pw}"))
    if not terms:
        return "0"
    first = ("-" if terms[0][0] == "-" else "") + terms[0][1]
    return " ".join([first] + [f"{sg} {t}" for sg, t in terms[1:]])


# ---------------------------------------------------------------------------
# Expression grammar
# ---------------------------------------------------------------------------

_TOKEN = re.compile(r"\s*(?:(\|\|)|(--)|(\()|(\))|([A-Za-z_][A-Za-z0-9_]*)|(\S))")


@dataclass(frozen=True)
class Node:
    """A node of the network tree: an element, or a parallel/series group."""

    op: str  # "element", "parallel" or "series"
    name: str = ""
    children: tuple[Node, ...] = ()

    def element_names(self) -> list[str]:
        """Element names in order of first appearance."""
        if self.op == "element":
            return [self.name]
        out: list[str] = []
        for ch in self.children:
            out += [n for n in ch.element_names() if n not in out]
        return out

    def __str__(self) -> str:
        if self.op == "element":
            return self.name
        sep = " || " if self.op == "parallel" else " -- "
        return sep.join(str(c) if c.op == "element" else f"({c})" for c in self.children)


def parse_expression(text: str) -> Node:
    """Parse a network expression into a :class:`Node` tree.

    Raises
    ------
    ValueError
        With a message pointing at the column of the problem.
    """
    tokens: list[tuple[str, str, int]] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            break
        if m.group(0).strip() == "":
            break
        kind = ("par", "ser", "lp", "rp", "name", "bad")[m.lastindex - 1]
        col = m.start(m.lastindex) + 1
        tokens.append((kind, m.group(m.lastindex), col))
        pos = m.end()
    if not tokens:
        raise ValueError("empty network expression")
    for kind, tok, col in tokens:
        if kind == "bad":
            raise ValueError(
                f"unexpected character {tok!r} at column {col}: use element names, "
                "'||' (parallel), '--' (series) and parentheses"
            )
    i = 0

    def peek() -> tuple[str, str, int] | None:
        return tokens[i] if i < len(tokens) else None

    def group() -> Node:
        nonlocal i
        items = [atom()]
        op = None
        while (t := peek()) is not None and t[0] in ("par", "ser"):
            this = "parallel" if t[0] == "par" else "series"
            if op is not None and this != op:
                raise ValueError(
                    f"'||' and '--' mixed at one level at column {t[2]}: add parentheses "
                    "to say which binds first"
                )
            op = this
            i += 1
            items.append(atom())
        if op is None:
            return items[0]
        flat: list[Node] = []
        for it in items:  # (a || b) || c is a || b || c
            flat += list(it.children) if it.op == op else [it]
        return Node(op, children=tuple(flat))

    def atom() -> Node:
        nonlocal i
        t = peek()
        if t is None:
            raise ValueError("expression ends where an element or '(' was expected")
        kind, tok, col = t
        if kind == "name":
            i += 1
            return Node("element", name=tok)
        if kind == "lp":
            i += 1
            node = group()
            t2 = peek()
            if t2 is None or t2[0] != "rp":
                raise ValueError(
                    f"unbalanced parentheses: '(' at column {col} is never closed; expected ')'"
                )
            i += 1
            return node
        if kind == "rp":
            raise ValueError(f"unbalanced parentheses: ')' at column {col} has no matching '('")
        raise ValueError(f"{tok!r} at column {col} where an element or '(' was expected")

    node = group()
    if i < len(tokens):
        kind, tok, col = tokens[i]
        if kind == "rp":
            raise ValueError(f"unbalanced parentheses: ')' at column {col} has no matching '('")
        raise ValueError(f"unexpected {tok!r} at column {col}: expected '||' or '--'")
    return node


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
            near = difflib.get_close_matches(str(k), sorted(allowed), n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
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
        raise fail(f"cannot parse '{expression}': {exc}", "expression") from None
    decl = data.get("elements") or {}
    if not isinstance(decl, Mapping):
        raise fail("'elements' must map element names to {type, value, bounds}", "elements")
    used = tree.element_names()
    for nm in used:
        if nm not in decl:
            near = difflib.get_close_matches(nm, list(decl), n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise fail(
                f"element '{nm}' in expression '{expression}' is not declared under "
                f"'elements'{hint}; declared: {sorted(decl)}",
                f"elements.{nm}",
            )
    for nm in decl:
        if nm not in used:
            raise fail(
                f"element '{nm}' is declared but not used in expression '{expression}'",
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
    except (TypeError, ValueError):
        raise fail(f"expected a positive number, got {x!r}", key) from None
    if not math.isfinite(v) or v <= 0.0:
        raise fail(f"expected a positive finite number, got {x!r}", key)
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
        except (TypeError, ValueError):
            raise fail(f"non-numeric coefficient in {list(seq)!r}", f"admittance.{k}") from None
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
