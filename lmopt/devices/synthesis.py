"""Realise a positive-real admittance as a series-parallel network (Bott-Duffin).

Every positive-real (PR) admittance ``Y(s)`` (force / relative velocity, Ns/m) is the
admittance of a network of springs (``k/s``), dampers (``c``) and inerters (``b s``)
without levers or transformers (Bott and Duffin, 1949). The recursion used here, on the
admittance ``Y`` and its impedance ``Z = 1/Y`` alternately:

1. Foster preamble. A pole of ``Y`` at infinity is a parallel inerter, at ``s = 0`` a
   parallel spring, at ``s = +-j w`` a parallel spring--inerter branch (stiffness ``2 r``,
   inertance ``2 r / w^2`` for the residue ``r``). A pole of ``Z`` (a zero of ``Y``) at
   infinity is a series spring, at ``s = 0`` a series inerter, at ``+-j w`` a series
   spring||inerter pair. Each removal leaves a PR remainder of lower degree.
2. Minimum real part. With no poles or zeros on the axis, ``c = min_w Re Y(jw)`` is a
   parallel damper, or ``r = min_w Re Z(jw)`` a series damper (both are tried and the
   network with fewer elements is kept). The remainder has ``Re = 0`` at some ``w1``.
   At ``w1 = 0`` or infinity it has a zero there and step 1 applies.
3. Bott-Duffin step for a minimum function ``F`` (``F = Y`` or ``Z``, whichever has
   ``F(j w1) = j w1 L`` with ``L > 0``): with ``k > 0`` solving ``F(k) = k L``, Richards'
   function ``R = (k F - s F(k)) / (k F(k) - s F)`` is PR, of the same degree, with zeros
   at ``+-j w1``, and

       F = 1 / (1/(F(k) R) + s/(k F(k)))  +  1 / (k/(F(k) s) + R/F(k)),

   two branches each with one reactive element and a PR function (``F(k) R`` with
   zeros, ``F(k)/R`` with poles at ``+-j w1``) of degree ``n - 2`` after step 1.

Bott-Duffin networks are not minimal: the admittance formed from their element values
has pole-zero pairs that cancel, i.e. internal modes the port never sees (they can lie on
the imaginary axis, as lossless internal loops do). Put into a model element by element,
such a network carries those modes, within rounding of the axis; the device it presents
at its port is the target admittance (checked on the grid).

The work is done in normalised units (``s = w0 sigma``, ``Y = g Y~``, ``g`` the geometric
mean of ``|Y(jw)|`` over six decades around ``w0``) and the element values converted back
at the end. :func:`realise` returns a :class:`Realisation` with the
expression in lmopt's grammar (``||`` parallel, ``--`` series), the element values, and
the largest relative deviation of the network's ``Y(s)`` (evaluated by
:class:`lmopt.devices.networks.Network` from the tree, not from these polynomials) from the target
on a wide grid. When that deviation exceeds ``polish_rtol`` the element values are
refined by least squares on the same topology (``polished`` says so); a network still
off by more than ``ACCEPT_RTOL`` is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.devices.networks import Network, network_from_mapping

__all__ = ["Realisation", "realise"]

ZERO_RTOL = 1e-12
"""A normalised coefficient or constant below this is taken as zero."""
CONSTANT_ATOL = 1e-9
"""A constant remainder in ``[-1e-9, 1e-12]`` (normalised: relative to ``|Y(j w0)|``) is
rounding: no damper (the check grid then measures what dropping it costs)."""
AXIS_RTOL = 1e-7
"""A root is on the imaginary axis when ``|Re p| <= AXIS_RTOL |p|``."""
MAX_DEPTH = 40
ACCEPT_RTOL = 1e-6
"""A realisation deviating from the target by more than this (relative) is refused."""


@dataclass(frozen=True)
class _Node:
    op: str  # spring | damper | inerter | parallel | series | open | rigid
    value: float = 0.0
    children: tuple[_Node, ...] = ()

    def count(self) -> int:
        if self.op in ("spring", "damper", "inerter"):
            return 1
        return sum(c.count() for c in self.children)


OPEN = _Node("open")  # Y = 0: the branch carries no force
RIGID = _Node("rigid")  # Z = 0: the branch is a rigid link


def _par(*nodes: _Node) -> _Node:
    if any(n.op == "rigid" for n in nodes):
        return RIGID
    kids = [n for n in nodes if n.op != "open"]
    flat: list[_Node] = []
    for n in kids:
        flat += list(n.children) if n.op == "parallel" else [n]
    if not flat:
        return OPEN
    return flat[0] if len(flat) == 1 else _Node("parallel", children=tuple(flat))


def _ser(*nodes: _Node) -> _Node:
    if any(n.op == "open" for n in nodes):
        return OPEN
    kids = [n for n in nodes if n.op != "rigid"]
    flat: list[_Node] = []
    for n in kids:
        flat += list(n.children) if n.op == "series" else [n]
    if not flat:
        return RIGID
    return flat[0] if len(flat) == 1 else _Node("series", children=tuple(flat))


# ---------------------------------------------------------------------------
# Polynomials (highest power first)
# ---------------------------------------------------------------------------


def _trim(p: np.ndarray, scale: float | None = None) -> np.ndarray:
    p = np.atleast_1d(np.asarray(p, float))
    ref = np.max(np.abs(p), initial=0.0) if scale is None else scale
    p = np.where(np.abs(p) <= ZERO_RTOL * ref, 0.0, p)
    nz = np.flatnonzero(p)
    return p[nz[0] :].copy() if nz.size else np.zeros(1)


def _norm(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Common scaling so that ``den`` has unit largest coefficient; zero-trim both."""
    s = np.max(np.abs(den))
    num, den = np.asarray(num, float) / s, np.asarray(den, float) / s
    ref = max(np.max(np.abs(num)), 1.0)
    return _trim(num, ref), _trim(den, 1.0)


def _deg(p: np.ndarray) -> int:
    return -1 if not np.any(p) else p.size - 1


def _divide_exact(p: np.ndarray, f: np.ndarray) -> np.ndarray:
    q, _ = np.polydiv(p, f)
    return _trim(q)


def _axis_roots(p: np.ndarray) -> list[float]:
    """Distinct ``w > 0`` with ``p(+-j w) = 0`` (roots on the axis, not at 0)."""
    if _deg(p) < 2:
        return []
    r = np.roots(p)
    ws = sorted(abs(z.imag) for z in r if z.imag > 0 and abs(z.real) <= AXIS_RTOL * abs(z))
    out: list[float] = []
    for w in ws:
        if not out or abs(w - out[-1]) > 1e-6 * w:
            out.append(w)
    return out


def _cancel(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cancel common roots (to 1e-7 relative) of num and den."""
    a = Admittance.from_coefficients(num, den, rtol=1e-7)
    return _norm(a.num, a.den)


# ---------------------------------------------------------------------------
# The recursion
# ---------------------------------------------------------------------------


def _preamble(num, den, depth) -> _Node | None:
    """Remove jw-axis poles of Y (parallel) or of Z (series); None when there are none."""
    dn, dd = _deg(num), _deg(den)
    # poles of Y: parallel branches
    parts: list[_Node] = []
    if dn == dd + 1:  # pole at infinity: inerter
        b = num[0] / den[0]
        num = _trim(np.polysub(num, b * np.polymul([1.0, 0.0], den)), np.max(np.abs(num)))
        parts.append(_Node("inerter", b))
    if den[-1] == 0.0 and np.any(den):  # pole at 0: spring
        q = den[:-1]
        k = num[-1] / q[-1]
        num = np.polysub(num, k * q)
        num = _trim(num[:-1] if num.size > 1 else np.zeros(1))
        den = _trim(q)
        parts.append(_Node("spring", k))
    for w in _axis_roots(den):
        f = np.array([1.0, 0.0, w * w])
        q = _divide_exact(den, f)
        two_r = float((np.polyval(num, 1j * w) / (1j * w * np.polyval(q, 1j * w))).real)
        num = _trim(np.polysub(num, two_r * np.polymul([1.0, 0.0], q)))
        num = _divide_exact(num, f)
        den = q
        parts.append(_ser(_Node("spring", two_r), _Node("inerter", two_r / (w * w))))
    if parts:
        return _par(*parts, _realise(*_norm(num, den), depth + 1))
    # poles of Z = den/num: series branches
    zn, zd = den, num
    dn, dd = _deg(zn), _deg(zd)
    if dn == dd + 1:  # Z pole at infinity: series spring k = 1/alpha
        a = zn[0] / zd[0]
        zn = _trim(np.polysub(zn, a * np.polymul([1.0, 0.0], zd)), np.max(np.abs(zn)))
        parts.append(_Node("spring", 1.0 / a))
    if zd[-1] == 0.0 and np.any(zd):  # Z pole at 0: series inerter b = 1/beta
        q = zd[:-1]
        beta = zn[-1] / q[-1]
        zn = np.polysub(zn, beta * q)
        zn = _trim(zn[:-1] if zn.size > 1 else np.zeros(1))
        zd = _trim(q)
        parts.append(_Node("inerter", 1.0 / beta))
    for w in _axis_roots(zd):
        f = np.array([1.0, 0.0, w * w])
        q = _divide_exact(zd, f)
        two_r = float((np.polyval(zn, 1j * w) / (1j * w * np.polyval(q, 1j * w))).real)
        zn = _trim(np.polysub(zn, two_r * np.polymul([1.0, 0.0], q)))
        zn = _divide_exact(zn, f)
        zd = q
        parts.append(_par(_Node("inerter", 1.0 / two_r), _Node("spring", w * w / two_r)))
    if parts:
        if not np.any(zn):  # Z remainder 0: rigid
            return _ser(*parts)
        return _ser(*parts, _realise(*_norm(zd, zn), depth + 1))
    return None


def _min_real_part(num: np.ndarray, den: np.ndarray) -> tuple[float, float]:
    """``(min_w Re F(jw), w at the minimum)`` for ``F = num/den`` with no axis poles.

    ``Re F(jw) = p(x) / q(x)`` with ``x = w^2``, ``p`` the even part of
    ``num(s) den(-s)`` and ``q = |den(jw)|^2``; the minimum is at ``x = 0``, at infinity or
    at a positive root of ``p' q - p q'``.
    """
    from numpy.polynomial import polynomial as P  # noqa: N812

    na, da = num[::-1], den[::-1]
    dm = da * (-1.0) ** np.arange(da.size)

    def in_x(prod: np.ndarray) -> np.ndarray:
        e = prod[0::2]
        return e * (-1.0) ** np.arange(e.size)

    p = P.polytrim(in_x(P.polymul(na, dm)))
    q = P.polytrim(in_x(P.polymul(da, dm)))
    cands = [0.0]
    crit = P.polysub(P.polymul(P.polyder(p), q), P.polymul(p, P.polyder(q)))
    crit = P.polytrim(crit, ZERO_RTOL * np.max(np.abs(crit), initial=0.0))
    if crit.size >= 2:
        for x in P.polyroots(crit):
            if abs(x.imag) <= 1e-9 * abs(x) and x.real > 0:
                cands.append(float(x.real))
    vals = [P.polyval(x, p) / P.polyval(x, q) for x in cands]
    cands.append(np.inf)
    vals.append(p[-1] / q[-1] if p.size == q.size else 0.0)
    i = int(np.argmin(vals))
    return float(vals[i]), float(np.sqrt(cands[i]))


def _bott_duffin(num, den, w1, depth) -> _Node:
    """One Bott-Duffin step on the minimum admittance ``Y = num/den`` (``Re Y(j w1) = 0``)."""
    X = float((np.polyval(num, 1j * w1) / np.polyval(den, 1j * w1)).imag)
    as_admittance = X > 0.0
    fn, fd = (num, den) if as_admittance else (den, num)
    L = abs(X) / w1 if as_admittance else (1.0 / abs(X)) / w1
    # k > 0 with F(k) = k L: a positive real root of fn(s) - L s fd(s)
    g = np.polysub(fn, L * np.polymul([1.0, 0.0], fd))
    roots = [r.real for r in np.roots(_trim(g)) if abs(r.imag) <= 1e-9 * abs(r) and r.real > 0]
    if not roots:
        raise ArithmeticError("Bott-Duffin step: no k > 0 with F(k) = k L")
    k = min(roots, key=lambda r: abs(np.log(r / w1)))
    Fk = k * L
    # R = (k F - s Fk) / (k Fk - s F); both parts vanish at s = k
    rn = np.polysub(k * fn, Fk * np.polymul([1.0, 0.0], fd))
    rd = np.polysub(k * Fk * fd, np.polymul([1.0, 0.0], fn))
    rn = _divide_exact(rn, np.array([1.0, -k]))
    rd = _divide_exact(rd, np.array([1.0, -k]))
    a_num, a_den = _norm(Fk * rn, rd)  # F(k) R
    b_num, b_den = _norm(Fk * rd, rn)  # F(k) / R
    if as_admittance:
        br1 = _ser(_Node("spring", k * Fk), _realise(a_num, a_den, depth + 1))
        br2 = _ser(_Node("inerter", Fk / k), _realise(b_num, b_den, depth + 1))
        return _par(br1, br2)
    # F = Z: branch admittances 1/(Fk R) + s/(k Fk) and k/(Fk s) + R/Fk
    br1 = _par(_Node("inerter", 1.0 / (k * Fk)), _realise(a_den, a_num, depth + 1))
    br2 = _par(_Node("spring", k / Fk), _realise(b_den, b_num, depth + 1))
    return _ser(br1, br2)


def _realise(num: np.ndarray, den: np.ndarray, depth: int = 0) -> _Node:
    """A network of the normalised admittance ``num/den`` (highest power first)."""
    if depth > MAX_DEPTH:
        raise ArithmeticError("synthesis did not terminate")
    if not np.any(num):
        return OPEN
    if not np.any(den):
        return RIGID
    num, den = _cancel(num, den)
    if _deg(num) == 0 and _deg(den) == 0:
        c = num[0] / den[0]
        if c < -CONSTANT_ATOL:
            raise ArithmeticError(f"negative damper {c:g}: the admittance is not PR")
        return _Node("damper", c) if c > ZERO_RTOL else OPEN
    node = _preamble(num, den, depth)
    if node is not None:
        return node
    cy, wy = _min_real_part(num, den)
    cz, wz = _min_real_part(den, num)
    mag = max(np.max(np.abs(num)) / np.max(np.abs(den)), 1e-300)
    if cy < -1e-9 * mag or cz < -1e-9 / mag:
        raise ArithmeticError("the admittance is not positive-real (negative real part)")
    tries = []
    if cy > ZERO_RTOL * mag:
        rest = _trim(np.polysub(num, cy * den), np.max(np.abs(num)))
        tries.append(lambda: _par(_Node("damper", cy), _realise(rest, den, depth + 1)))
    if cz > ZERO_RTOL / mag:
        rest_z = _trim(np.polysub(den, cz * num), np.max(np.abs(den)))
        tries.append(lambda: _ser(_Node("damper", 1.0 / cz), _realise(num, rest_z, depth + 1)))
    if not tries:  # a minimum function: Re Y(j w1) = 0 at 0 < w1 < inf
        w1 = wy if 0 < wy < np.inf else wz
        tries.append(lambda: _bott_duffin(num, den, w1, depth))
    options, errors = [], []
    for t in tries:  # a numerical failure down one route leaves the other
        try:
            options.append(t())
        except ArithmeticError as exc:
            errors.append(exc)
    if not options:
        raise errors[0]
    return min(options, key=_Node.count)


# ---------------------------------------------------------------------------
# Public entry
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Realisation:
    """A series-parallel network of a target admittance.

    Attributes
    ----------
    expression : str
        In lmopt's grammar, e.g. ``"k1 || (c1 -- b1)"``.
    elements : dict
        ``name -> (type, value)`` with type spring (N/m), damper (Ns/m) or inerter (kg).
    network : Network
        The parsed network (``network.admittance(s)`` evaluates the tree).
    max_rel_error : float
        ``max |Y_net(s) - Y(s)| / |Y(s)|`` over the check grid.
    polished : bool
        True when the element values were refined by least squares.
    """

    expression: str
    elements: dict[str, tuple[str, float]]
    network: Network
    max_rel_error: float
    polished: bool

    @property
    def n_elements(self) -> int:
        return len(self.elements)


def check_grid(w0: float) -> np.ndarray:
    """Complex frequencies (rad/s) of the check: the axis from ``1e-4 w0`` to ``1e4 w0`` and
    points off it, shape (1200,)."""
    w = np.logspace(-4, 4, 800) * w0
    off = np.logspace(-3, 3, 400) * w0 * np.exp(1j * np.deg2rad(60.0))
    return np.concatenate([1j * w, off, -1j * w[:0]])


def realise(
    adm: Admittance, *, w0: float | None = None, name: str = "realisation", polish_rtol=1e-11
) -> Realisation:
    """A series-parallel spring/damper/inerter network whose admittance is ``adm``.

    Parameters
    ----------
    adm : Admittance
        A positive-real admittance (Ns/m).
    w0 : float, optional
        Frequency scale (rad/s) of the normalisation and of the check grid; default the
        geometric mean of the magnitudes of the non-zero poles and zeros.
    name : str
        Name of the network.
    polish_rtol : float
        Refine element values by least squares when the check error exceeds this.

    Raises
    ------
    ArithmeticError
        When ``adm`` is not positive-real, the recursion fails numerically, or the
        network deviates from ``adm`` by more than ``ACCEPT_RTOL`` (1e-6) on the grid.
        Admittances whose real part spans more than about nine decades over frequency
        (e.g. ``Re Y(0)`` 1e-9 of ``|Y(j w0)|``) lose digits in the polynomial arithmetic:
        they are realised to about 1e-8 or refused.
    """
    adm = adm.cancelled()
    if w0 is None:
        roots = np.concatenate([np.roots(adm.num), np.roots(adm.den)])
        mags = np.abs(roots[np.abs(roots) > 0])
        w0 = float(np.exp(np.mean(np.log(mags)))) if mags.size else 1.0
    # magnitude scale: the geometric mean of |Y| over six decades around w0 (|Y(j w0)|
    # alone can be near 0 at a lightly damped zero)
    with np.errstate(divide="ignore"):
        mags = np.abs(adm(1j * w0 * np.logspace(-3, 3, 61)))
    g = float(np.exp(np.mean(np.log(mags[mags > 0])))) if np.any(mags > 0) else 1.0
    # normalised: Y~(sigma) = Y(w0 sigma) / g
    num = adm.num * w0 ** np.arange(adm.num.size)[::-1] / g
    den = adm.den * w0 ** np.arange(adm.den.size)[::-1]
    tree = _realise(*_norm(num, den))
    if tree.op in ("open", "rigid"):
        raise ArithmeticError(f"the admittance realises as a {tree.op} link")
    counters = {"spring": 0, "damper": 0, "inerter": 0}
    elements: dict[str, tuple[str, float]] = {}
    to_si = {"spring": g * w0, "damper": g, "inerter": g / w0}
    prefix = {"spring": "k", "damper": "c", "inerter": "b"}

    def expr(node: _Node) -> str:
        if node.op in counters:
            counters[node.op] += 1
            nm = f"{prefix[node.op]}{counters[node.op]}"
            elements[nm] = (node.op, float(node.value * to_si[node.op]))
            return nm
        sep = " || " if node.op == "parallel" else " -- "
        return sep.join(expr(c) if c.op in counters else f"({expr(c)})" for c in node.children)

    expression = expr(tree)
    s = check_grid(w0)
    target = adm(s)
    net = _network(name, expression, elements)
    err = _rel_error(net, s, target, None)
    polished = False
    if err > polish_rtol:
        x0 = np.log(net.defaults)
        from scipy.optimize import least_squares

        def resid(x):
            d = (net.admittance(s, np.exp(x)) - target) / np.abs(target)
            return np.concatenate([d.real, d.imag])

        sol = least_squares(resid, x0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
        err_p = _rel_error(net, s, target, np.exp(sol.x))
        if err_p < err:
            vals = np.exp(sol.x)
            pairs = zip(elements.items(), vals, strict=True)
            elements = {nm: (kind, float(v)) for (nm, (kind, _)), v in pairs}
            net = _network(name, expression, elements)
            err, polished = err_p, True
    if not err <= ACCEPT_RTOL:
        raise ArithmeticError(
            f"the realised network deviates from Y(s) by {err:.2g} (relative) on the check "
            "grid: the admittance is too ill-conditioned for this synthesis"
        )
    return Realisation(expression, elements, net, err, polished)


def _network(name: str, expression: str, elements: dict[str, tuple[str, float]]) -> Network:
    return network_from_mapping(
        {
            "name": name,
            "expression": expression,
            "elements": {nm: {"type": k, "value": v} for nm, (k, v) in elements.items()},
        },
        source="synthesis",
    )


def _rel_error(net: Network, s: np.ndarray, target: np.ndarray, values) -> float:
    y = net.admittance(s, values)
    return float(np.max(np.abs(y - target) / np.abs(target)))
