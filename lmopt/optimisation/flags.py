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
* ``negligible``: an element too small or too large to matter physically. Taking it to
  the limit it approaches (0, or rigid) changes the device's admittance ``Y(jw)`` by
  less than :data:`NEGLIGIBLE_RTOL` (relative) anywhere in the cost's frequency band:
  an inerter of a few kg next to a tonne-scale body, a series spring that is rigid
  within the band. The message gives the network it acts as, and for an inerter the
  mass the device moves (``1 / (u^T M^-1 u)``).
* ``device_mode_outside_band``: a pole of the device's own admittance ``Y(s)`` (its
  internal mode with the terminals held, e.g. ``sqrt(k_s / b_s)`` or ``k_s / c_s``)
  whose frequency ``|p| / 2 pi`` lies outside the cost's band: the cost cannot judge it.
* ``tie`` is a property of a ranking, not of one optimum: see
  :func:`lmopt.optimisation.ranking.rank_records` (costs within :data:`TIE_RTOL`).

Taking an element to 0 or infinity in the expression tree: a vanishing (zero
admittance) element drops out of a parallel group and opens a series chain (the
whole chain carries no force, so it drops out of its parent); a rigid (infinite
admittance) element drops out of a series chain and makes a parallel group rigid.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from lmopt.devices.grammar import Node, parse_expression
from lmopt.devices.networks import Network

__all__ = [
    "AT_BOUND_FRACTION",
    "NEGLIGIBLE_RTOL",
    "REDUCES_RTOL",
    "TIE_RTOL",
    "Flag",
    "at_bound_flags",
    "device_mass",
    "device_mode_flags",
    "negligible_flags",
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

NEGLIGIBLE_RTOL = 1e-2
"""An element whose limit changes ``Y(jw)`` by less than 1 % over the band is negligible."""

BAND_POINTS = 200
"""Frequencies (log-spaced) on which the band's admittances are compared."""

_ZERO, _RIGID = "zero", "rigid"


@dataclass(frozen=True)
class Flag:
    """One finding at an optimum.

    Attributes
    ----------
    kind: ``at_bound``, ``reduces_to``, ``worse_than_baseline``, ``negligible``,
        ``device_mode_outside_band`` or ``tie``.
    message: one sentence for the engineer, with the advice.
    """

    kind: str
    message: str
    data: dict = field(default_factory=dict, compare=False)  # e.g. the reduced network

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
        data={"expression": expr, "cost": red_cost, "network": same[0] if same else ""},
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


def _band_text(band: tuple[float, float]) -> str:
    return f"{band[0]:.3g}-{band[1]:.3g} Hz"


def device_mass(M: np.ndarray, U: np.ndarray) -> float:
    """The mass one device moves, ``1 / (u^T M^-1 u)`` for the first column ``u`` of ``U``
    (kg; NaN when ``M`` is singular): the inertia a force along the device meets."""
    u = np.asarray(U, dtype=float)[:, 0]
    try:
        w = np.linalg.solve(np.asarray(M, dtype=float), u)
    except np.linalg.LinAlgError:
        return float("nan")
    q = float(u @ w)
    return 1.0 / q if q > 0 and np.isfinite(q) else float("nan")


def _limit_change(
    network: Network, values: np.ndarray, name: str, limit: str, s: np.ndarray
) -> tuple[float, str] | None:
    """(max relative change of Y over ``s``, reduced expression) with element ``name`` at
    ``limit``; None when nothing finite is left or the element cannot be removed."""
    expr = reduce_expression(network.expression, {name: limit})
    if expr is None or expr == network.expression:
        return None
    kinds = {e.name: e.kind for e in network.elements}
    used = parse_expression(expr).element_names()
    reduced = Network.from_expression(expr, {n: kinds[n] for n in used}, name="reduced")
    keep = {n: float(values[network.element_names.index(n)]) for n in used}
    with np.errstate(all="ignore"):
        y = network.admittance(s, values)
        y_red = reduced.admittance(s, reduced.values_vector(keep))
        change = np.abs(y_red - y) / np.abs(y)
    if not np.all(np.isfinite(change)):
        return None
    return float(np.max(change)), expr


def _element_admittance(kind: str, value: float, s: np.ndarray) -> np.ndarray:
    """One element's admittance at ``s`` (Ns/m): ``k / s``, ``c`` or ``b s``."""
    if kind == "spring":
        return value / s
    if kind == "damper":
        return np.full(s.shape, value, dtype=complex)
    return value * s


def negligible_flags(
    network: Network,
    values: np.ndarray,
    band: tuple[float, float],
    mass_kg: float = float("nan"),
    label: str = "the cost's band",
) -> list[Flag]:
    """``negligible`` flags: elements whose limit (0 or rigid) changes ``Y(jw)`` by less than
    :data:`NEGLIGIBLE_RTOL` anywhere in ``band`` (Hz). ``mass_kg``: the mass the device
    moves (:func:`device_mass`), named beside a negligible inerter."""
    if network.tree is None or len(network.elements) < 2:
        return []
    f = np.geomspace(band[0], band[1], BAND_POINTS)
    s = 2j * np.pi * f
    flags = []
    with np.errstate(all="ignore"):
        y = np.abs(network.admittance(s, values))
    for i, el in enumerate(network.elements):
        own = np.abs(_element_admittance(el.kind, values[i], s))
        for limit, word in ((_ZERO, "too small"), (_RIGID, "too large")):
            # the element itself must be weaker (stronger) than the whole device across the
            # band: a large damper in series with a tiny inerter is not "too small", though
            # opening it removes the branch as well
            if not (np.all(own < y) if limit == _ZERO else np.all(own > y)):
                continue
            got = _limit_change(network, values, el.name, limit, s)
            if got is None or got[0] >= NEGLIGIBLE_RTOL:
                continue
            change, expr = got
            what = (
                "removing it" if limit == _ZERO else "making it rigid"
            )
            scale = ""
            if el.kind == "inerter" and limit == _ZERO and np.isfinite(mass_kg):
                scale = f" (the device moves {mass_kg:.4g} kg: {values[i] / mass_kg:.2g} of it)"
            elif el.kind == "spring" and limit == _RIGID:
                scale = " (rigid within the band)"
            flags.append(
                Flag(
                    "negligible",
                    f"{el.name} = {values[i]:.4g} {el.unit} is {word} to matter{scale}: "
                    f"{what} changes the device's admittance by at most {100 * change:.2g} % "
                    f"over {label} {_band_text(band)}, so the device acts as '{expr}'; "
                    "use that network, or bound the element to a value that does something",
                )
            )
            break
    return flags


def device_mode_flags(
    network: Network, values: np.ndarray, band: tuple[float, float], label: str = "the cost's band"
) -> list[Flag]:
    """``device_mode_outside_band`` for each pole of ``Y(s)`` (not at 0) whose frequency
    ``|p| / 2 pi`` lies outside ``band`` (Hz); a complex pair is one mode."""
    den = np.asarray(network.rational(values).den, dtype=float)
    if den.size < 2:
        return []
    poles = np.roots(den)
    scale = max(float(np.max(np.abs(poles))), 1e-300) if poles.size else 1.0
    flags = []
    for p in poles:
        if abs(p) <= 1e-9 * scale or p.imag < 0:  # the spring's pole at 0; a pair once
            continue
        f = abs(p) / (2.0 * np.pi)
        if band[0] <= f <= band[1]:
            continue
        side = "above" if f > band[1] else "below"
        kind = "mode" if abs(p.imag) > 0 else "relaxation (real pole)"
        why = (
            "the cost cannot see it, and the model may not hold that high; check the design "
            "with a wider band, or bound the elements that set it"
            if side == "above"
            else "a slow internal creep the cost's band does not resolve; check the design "
            "with a lower f_min_hz, or bound the elements that set it"
        )
        flags.append(
            Flag(
                "device_mode_outside_band",
                f"the device's own {kind} at {f:.4g} Hz (pole {p.real:.4g}"
                + (f" +/- {abs(p.imag):.4g}j" if p.imag else "")
                + f" 1/s) is {side} {label} {_band_text(band)}: {why}",
            )
        )
    return flags
