"""The ceiling: the best cost any passive device of a given order can reach.

The networks of a configuration (L1..L6, or an enumeration of series-parallel networks)
are each a small corner of the positive-real (PR) admittances. The ceiling of order ``d``
is the minimum of the configured cost over every device

    Y(s) = k_y / s + Y_r(s),      Y_r PR, no pole at s = 0, McMillan degree of Y_r <= d,

so the total admittance has McMillan degree ``d + 1`` (the pole of ``k_y`` at ``s = 0``
counted). ``k_y`` is the static stiffness of the configured networks (element ``k_y``):
fixed at the configured value when ``optimisation.fixed`` names it, as the L networks have
it, or free within its bounds otherwise. A network ``k_y || <rest>`` whose admittance has
McMillan degree ``D`` (its rest has no spring path, so no extra pole at 0) is therefore
compared with the ceiling of order ``d = D - 1``; its cost can never be below that ceiling.

``Y_r`` is searched over the two families of :class:`lmopt.devices.pr_admittance.PRFamily`
that make up degree ``<= d``: ``d`` finite poles, or ``d - 1`` finite poles and an inerter
term. Every candidate is PR by construction; the optimum's KYP certificate is checked with
:func:`lmopt.devices.passivity.check_positive_real` afterwards. Each candidate is evaluated by the
same evaluator as a network (:func:`lmopt.optimisation.term_builder.make_evaluator`: cost,
constraints and stability at every operating point) through :class:`CandidateDevice`, which
offers the two methods the evaluator asks of a network (``rational`` and ``admittance``).

With device groups the candidate is one group's admittance ``Y_g``, the other groups
held at given admittances (:class:`HeldGroups`, :class:`HeldGroupsDevice`; which design
is held is :mod:`lmopt.optimisation.group_ceiling`'s choice).

Search: the configured global stage (budget scaled by the dimension), then the configured
local stage from its best point and from each warm start (the optimised networks' own
admittances mapped into the family, so the ceiling is never worse than a network it
contains), then a final local polish of the best.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.devices.group_design import GroupedAdmittance, qualified
from lmopt.devices.passivity import check_positive_real
from lmopt.devices.pr_admittance import PRFamily
from lmopt.dynamics.statespace import physical_poles
from lmopt.errors import InputError
from lmopt.model.setup import Setup
from lmopt.optimisation.algorithms import SearchProblem, run_stage
from lmopt.optimisation.search import QUICK_EVALS, QUICK_TIME_S
from lmopt.optimisation.term_builder import element_plan, make_evaluator

LOG = logging.getLogger("lmopt")

__all__ = [
    "CandidateDevice",
    "CeilingResult",
    "HeldGroups",
    "HeldGroupsDevice",
    "StaticStiffness",
    "ceiling",
    "ceilings",
    "families",
    "reference_scales",
    "static_stiffness",
]

STATIC_ELEMENT = "k_y"
"""The element that carries the static stiffness in the configured networks."""
SAME_COST_RTOL = 1e-9
"""A lower order whose optimum is within this (relative) of a higher order's best is the
device reported for the higher order too."""
GLOBAL_EVALS_PER_DIM = 0.5
"""The global stage's evaluation budget is scaled by ``max(1, 0.5 dim)``."""


@dataclass(frozen=True)
class StaticStiffness:
    """The static stiffness ``k_y / s`` of every candidate.

    Attributes
    ----------
    value : float
        Configured (or default) value, N/m.
    fixed : bool
        True when ``optimisation.fixed`` names the element.
    lower, upper : float
        Bounds when free, N/m.
    """

    value: float
    fixed: bool
    lower: float
    upper: float


def static_stiffness(
    setup: Setup, name: str = STATIC_ELEMENT, group: str | None = None
) -> StaticStiffness:
    """The static stiffness of the configured networks: value, fixed or free, bounds.

    Taken from the baseline network, else the first configured network with element
    ``name``, through the same plan (fixed values, bounds) their optimisation uses. With
    ``group`` (a configuration with device groups) the element is that group's,
    ``<group>.<name>``, with the group's own settings.

    Raises
    ------
    InputError
        When no configured network has the element.
    """
    if group is not None:
        name = qualified(group, name)
    for net in (setup.baseline, *setup.networks):
        if name in net.element_names:
            plan = element_plan(setup.config, net)
            i = net.element_names.index(name)
            return StaticStiffness(
                float(plan.start[i]), i not in plan.free, float(plan.lower[i]), float(plan.upper[i])
            )
    key = "networks"
    if group is not None:
        key = next(g.key for g in setup.config.groups if g.name == group) + ".networks"
    raise InputError(
        f"the ceiling keeps the static stiffness of the configured networks, but neither the "
        f"baseline nor any listed network has an element '{name}'",
        file=str(setup.config.path),
        key=key,
    )


def reference_scales(setup: Setup, group: str | None = None) -> tuple[float, float]:
    """``(w0, Y0)``: reference frequency (rad/s) and admittance (Ns/m) of the coordinates.

    ``w0`` is the geometric mean of the magnitudes of the baseline design's physical poles
    at the first operating point; ``Y0 = |Y_baseline(j w0)|``, with ``group`` that
    group's baseline ``Y_g``.
    """
    m = setup.points[0].model
    adm = setup.baseline.rational(setup.baseline_values)
    poles = physical_poles(m.M, m.C, m.K, setup.location, adm)
    mags = np.abs(poles[np.abs(poles) > 0])
    w0 = float(np.exp(np.mean(np.log(mags)))) if mags.size else 1.0
    if group is not None:
        adm = adm.parts[setup.location.groups.index(group)]
    return w0, float(abs(adm(1j * w0)))


def families(degree: int, w0: float, y0: float) -> list[PRFamily]:
    """The families whose union is every PR ``Y_r`` of McMillan degree ``<= degree``."""
    if degree < 0:
        raise ValueError("degree must be >= 0")
    out = [PRFamily(degree, False, w0, y0)]
    if degree >= 1:
        out.append(PRFamily(degree - 1, True, w0, y0))
    return out


class CandidateDevice:
    """``Y(s) = k_y/s + Y_r(s)`` for a point of a :class:`PRFamily`, as the evaluator sees it.

    The value vector the evaluator passes is the family's coordinates ``z``, followed by
    ``log10 k_y`` when the static stiffness is free. Offers the parts of the
    :class:`lmopt.devices.networks.Network` interface the evaluation uses: ``name``,
    ``expression``, ``elements``, ``rational(values)`` and ``admittance(s, values)``.
    """

    def __init__(self, family: PRFamily, static: StaticStiffness):
        self.family = family
        self.static = static
        self.name = f"ceiling-{family.label}"
        self.expression = f"k_y || Y_r (PR, {family.label})"
        self.elements = ()
        self._last: tuple[bytes, Admittance, Admittance] | None = None

    @property
    def dim(self) -> int:
        return self.family.dim + int(not self.static.fixed)

    @property
    def lower(self) -> np.ndarray:
        extra = [] if self.static.fixed else [np.log10(self.static.lower)]
        return np.concatenate([self.family.lower, extra])

    @property
    def upper(self) -> np.ndarray:
        extra = [] if self.static.fixed else [np.log10(self.static.upper)]
        return np.concatenate([self.family.upper, extra])

    def k_y(self, values: np.ndarray) -> float:
        """The static stiffness (N/m) of a value vector."""
        return self.static.value if self.static.fixed else float(10.0 ** values[-1])

    def parts(self, values: np.ndarray) -> tuple[Admittance, Admittance]:
        """``(Y, Y_r)``: the whole device and its PR remainder, as polynomial ratios."""
        values = np.asarray(values, dtype=float)
        key = values.tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1], self._last[2]
        yr = self.family.admittance(values[: self.family.dim])
        spring = Admittance(np.array([self.k_y(values)]), np.array([1.0, 0.0]))
        y = spring.parallel(yr)
        self._last = (key, y, yr)
        return y, yr

    def rational(self, values: np.ndarray) -> Admittance:
        return self.parts(values)[0]

    def admittance(self, s: complex | np.ndarray, values: np.ndarray) -> np.ndarray:
        return self.rational(values)(s)


@dataclass(frozen=True)
class HeldGroups:
    """The other device groups of a ceiling, held at one stored design's optimum.

    Attributes
    ----------
    group : str
        The group whose ceiling is sought.
    design : str
        The design (its name in the results file) whose optimised element values the
        other groups keep.
    basis : str
        Why that design: ``"recommended"`` (the recommendation ``lmopt compare`` leads
        with) or ``"best"`` (the lowest stored cost, when nothing is recommended).
    admittances : tuple of Admittance
        Every group's ``Y_g(s)`` (Ns/m) at that optimum, in the groups' order; the
        searched group's own entry is only a warm start.
    values : dict of str -> float
        The held groups' element values (qualified names, SI units).
    cost : float
        The design's optimised cost.
    """

    group: str
    design: str
    basis: str
    admittances: tuple[Admittance, ...]
    values: dict[str, float]
    cost: float


class HeldGroupsDevice:
    """A :class:`CandidateDevice` on one group's columns, the other groups held fixed.

    As the evaluator sees it, a design of several groups: ``rational`` gives every group's
    admittance (:class:`~lmopt.devices.group_design.GroupedAdmittance`, the candidate's
    ``Y`` on its group, the held ``Y_g`` on the others) and ``admittance`` the ``(n_f, r)``
    values of every device column, which the frequency engines, the state-space assembly
    and the stability check take as they take any grouped design. A held group may have
    internal states (an inerter-damper in series, say): nothing is folded into the base.
    """

    def __init__(
        self,
        inner: CandidateDevice,
        index: int,
        held: Sequence[Admittance],
        columns: Sequence[int],
        groups: Sequence[str],
    ):
        self.inner = inner
        self.index = index
        self.held = tuple(held)
        self.columns = tuple(columns)
        self.groups = tuple(groups)
        self.name = f"{groups[index]}.{inner.name}"
        self.expression = inner.expression
        self.elements = ()
        self._last: tuple[bytes, GroupedAdmittance] | None = None

    @property
    def dim(self) -> int:
        return self.inner.dim

    @property
    def lower(self) -> np.ndarray:
        return self.inner.lower

    @property
    def upper(self) -> np.ndarray:
        return self.inner.upper

    def rational(self, values: np.ndarray) -> GroupedAdmittance:
        key = np.asarray(values, dtype=float).tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        parts = list(self.held)
        parts[self.index] = self.inner.rational(values)
        out = GroupedAdmittance(tuple(parts), self.columns)
        self._last = (key, out)
        return out

    def admittance(self, s: complex | np.ndarray, values: np.ndarray) -> np.ndarray:
        return self.rational(values).column_values(s)


@dataclass
class CeilingResult:
    """The best PR device of one order, and how it was found.

    Attributes
    ----------
    degree : int
        ``d``: McMillan degree bound of ``Y_r``; the whole ``Y`` has degree ``<= d + 1``.
    family : str
        The family of the optimum (e.g. ``"n2+b"``, see :class:`PRFamily`).
    cost : float
        The configured cost of the optimum (NaN if no feasible point was found).
    cost_name, cost_unit : str
    feasible : bool
    k_y : float
        Static stiffness, N/m; ``k_y_fixed`` whether it was fixed.
    admittance, remainder : Admittance
        ``Y`` and ``Y_r`` at the optimum (Ns/m).
    coordinates : ndarray
        The optimum's coordinates in its family (and ``log10 k_y`` when free).
    passive : bool
        Verdict of :func:`check_positive_real` on ``Y``; ``certificate`` its KYP text.
    n_evaluations : int
    wall_s : float
    starts : list of str
        Where the local stages started: ``"global"`` and the warm starts' names.
    family_costs : dict
        The best cost of each family.
    device_order : int
        The order whose optimum is reported: ``degree``, or a lower order whose optimum
        is within ``SAME_COST_RTOL`` of this order's best (the extra poles then buy
        nothing, and the simpler device is kept; see :func:`ceilings`).
    """

    degree: int
    family: str
    cost: float
    cost_name: str
    cost_unit: str
    feasible: bool
    k_y: float
    k_y_fixed: bool
    admittance: Admittance
    remainder: Admittance
    coordinates: np.ndarray
    passive: bool
    certificate: str
    passivity_reason: str
    n_evaluations: int
    wall_s: float
    starts: list[str] = field(default_factory=list)
    family_costs: dict[str, float] = field(default_factory=dict)
    device_order: int = -1

    def __post_init__(self) -> None:
        if self.device_order < 0:
            self.device_order = self.degree

    @property
    def total_degree(self) -> int:
        """McMillan degree of ``Y`` (poles at 0 and infinity counted)."""
        return self.admittance.degree


def _scaled(stage, quick: bool, evals: int):
    """The stage, with ``--quick`` budgets when asked."""
    if stage is None:
        return None
    if quick:
        return replace(
            stage,
            max_evaluations=min(stage.max_evaluations, evals),
            max_time_s=min(stage.max_time_s, QUICK_TIME_S),
        )
    return stage


def ceiling(
    setup: Setup,
    degree: int,
    *,
    warm_starts: Sequence[tuple[str, Admittance]] = (),
    quick: bool = False,
    global_scale: float | None = None,
    log: Callable[[str], None] | None = None,
    held: HeldGroups | None = None,
) -> CeilingResult:
    """The best configured cost over ``k_y/s + Y_r``, ``Y_r`` PR of degree ``<= degree``.

    With device groups (``held``) the candidate is group ``held.group``'s admittance, on
    every device of that group, and the other groups keep ``held``'s admittances; ``k_y``
    is that group's element.

    Parameters
    ----------
    setup : Setup
        The prepared configuration (:func:`lmopt.model.setup.prepare`).
    degree : int
        ``d >= 0``, the McMillan degree bound of ``Y_r``.
    warm_starts : sequence of (name, Admittance)
        Whole-device admittances ``Y`` (Ns/m), e.g. the optimised networks; each one whose
        ``Y - k_y/s`` fits a family of this degree is a start of the local stage.
    quick : bool
        Small budgets, as ``lmopt optimise --quick``.
    global_scale : float, optional
        Multiplier of the global stage's evaluation budget (default ``max(1, dim / 2)``).
    log : callable, optional
        Receives one line per family (default: the ``lmopt`` logger at INFO).
    held : HeldGroups, optional
        Required for a configuration with ``groups``: the group searched and the values
        the others keep.
    """
    log = log or LOG.info
    opt = setup.config.optimisation
    if opt is None:
        raise InputError(
            "the configuration has no 'optimisation' section", file=str(setup.config.path)
        )
    group = None
    if setup.config.groups:
        if held is None:
            raise ValueError("a configuration with device groups needs the held groups")
        group = held.group
    static = static_stiffness(setup, group=group)
    w0, y0 = reference_scales(setup, group)
    t0 = time.perf_counter()
    best = None
    n_evals = 0
    family_costs: dict[str, float] = {}
    for fam in families(degree, w0, y0):
        dev = CandidateDevice(fam, static)
        evaluator = make_evaluator(setup, dev if group is None else _held_device(setup, dev, held))
        problem = SearchProblem(lambda z, ev=evaluator: ev.evaluate(z).cost, dev.lower, dev.upper)
        z_centre = fam.centre
        if not static.fixed:
            z_centre = np.append(z_centre, np.log10(static.value))
        evaluator.check(np.clip(z_centre, dev.lower, dev.upper))
        starts = [("global", None)]
        for name, adm in warm_starts:
            z = _warm_coordinates(dev, adm)
            if z is not None:
                starts.append((name, z))
        seed = opt.seed + 7919 * degree + fam.n
        g, loc = opt.global_stage, opt.local_stage
        if g is not None and not quick:
            scale = (
                global_scale
                if global_scale is not None
                else max(1.0, GLOBAL_EVALS_PER_DIM * dev.dim)
            )
            g = replace(g, max_evaluations=int(g.max_evaluations * scale))
        g = _scaled(g, quick, QUICK_EVALS[0])
        loc = _scaled(loc, quick, QUICK_EVALS[1])
        fam_best: tuple[float, np.ndarray] | None = None
        fam_starts = []
        for name, z in starts:
            if z is None:
                z = z_centre
                if g is not None:
                    out = run_stage(g, problem, z, seed)
                    n_evals += out.n_evaluations
                    z = out.best_z
            if loc is not None:
                out = run_stage(loc, problem, z, seed)
                n_evals += out.n_evaluations
                f, z = out.best_f, out.best_z
            else:
                f = problem.objective(z)
                n_evals += 1
            fam_starts.append(name)
            if fam_best is None or f < fam_best[0]:
                fam_best = (f, z)
        if loc is not None:  # polish the best once more
            out = run_stage(loc, problem, fam_best[1], seed + 1)
            n_evals += out.n_evaluations
            if out.best_f < fam_best[0]:
                fam_best = (out.best_f, out.best_z)
        ev = evaluator.evaluate(fam_best[1])
        family_costs[fam.label] = ev.cost if ev.feasible else float("nan")
        log(
            f"ceiling d={degree} {fam.label}: cost {ev.cost:.6g}"
            + ("" if ev.feasible else f" (infeasible: {ev.message})")
            + f", starts: {', '.join(fam_starts)}"
        )
        key = (not ev.feasible, ev.cost)
        if best is None or key < best[0]:
            best = (key, dev, fam_best[1], ev, fam_starts)
    _, dev, z, ev, fam_starts = best
    y, yr = dev.parts(z)
    report = check_positive_real(y.num, y.den)
    cost = setup_cost_name(setup)
    return CeilingResult(
        degree=degree,
        family=dev.family.label,
        cost=float(ev.cost) if ev.feasible else float("nan"),
        cost_name=cost[0],
        cost_unit=cost[1],
        feasible=bool(ev.feasible),
        k_y=dev.k_y(z),
        k_y_fixed=static.fixed,
        admittance=y,
        remainder=yr,
        coordinates=np.asarray(z, float),
        passive=report.passive,
        certificate=report.certificate,
        passivity_reason=report.reason,
        n_evaluations=n_evals,
        wall_s=time.perf_counter() - t0,
        starts=fam_starts,
        family_costs=family_costs,
    )


def ceilings(
    setup: Setup,
    degrees: Sequence[int],
    *,
    warm_starts: Sequence[tuple[str, Admittance]] = (),
    quick: bool = False,
    log: Callable[[str], None] | None = None,
    held: HeldGroups | None = None,
) -> list[CeilingResult]:
    """:func:`ceiling` for each degree, in increasing order, each search also started from
    the optima of the lower orders computed before it (the families are nested, so a
    higher order is never worse than a computed lower one for want of a start); ``held``
    as :func:`ceiling`'s."""
    out: list[CeilingResult] = []
    for d in sorted(set(int(d) for d in degrees)):
        below = [(f"ceiling d={c.degree}", c.admittance) for c in out if c.feasible]
        found = ceiling(
            setup, d, warm_starts=[*warm_starts, *below], quick=quick, log=log, held=held
        )
        simpler = [c for c in out if c.feasible and c.cost <= found.cost * (1 + SAME_COST_RTOL)]
        if found.feasible and simpler:
            # the higher order buys nothing: report the simplest device reaching the cost
            low = min(simpler, key=lambda c: c.device_order)
            kept = ("degree", "n_evaluations", "wall_s", "starts", "family_costs")
            found = replace(low, **{k: getattr(found, k) for k in kept})
        out.append(found)
    return out


def setup_cost_name(setup: Setup) -> tuple[str, str]:
    """Name and unit of the configured cost."""
    from lmopt.optimisation.term_builder import build_cost

    c = build_cost(setup)
    return c.name, c.unit


def _held_device(setup: Setup, dev: CandidateDevice, held: HeldGroups) -> HeldGroupsDevice:
    """``dev`` on group ``held.group``'s columns, the other groups at ``held``'s admittances."""
    loc = setup.location
    return HeldGroupsDevice(dev, loc.groups.index(held.group), held.admittances, loc.columns,
                            loc.groups)  # fmt: skip


def _warm_coordinates(dev: CandidateDevice, adm: Admittance) -> np.ndarray | None:
    """Coordinates of ``adm - k_y/s`` in ``dev``'s family, or None when it does not fit."""
    k0 = adm.split().k0
    if dev.static.fixed and not np.isclose(k0, dev.static.value, rtol=1e-9):
        return None
    spring = Admittance(np.array([-k0]), np.array([1.0, 0.0]))
    rest = adm.parallel(spring)
    rest = Admittance.from_coefficients(rest.num, rest.den)
    if abs(rest.split().k0) > 1e-9 * max(k0, 1.0):
        return None
    rest = _without_pole_at_zero(rest)
    z = dev.family.coordinates(rest)
    if z is None:
        return None
    if not dev.static.fixed:
        z = np.append(z, np.log10(np.clip(k0, dev.static.lower, dev.static.upper)))
    return np.clip(z, dev.lower, dev.upper)


def _without_pole_at_zero(adm: Admittance) -> Admittance:
    """``adm`` with a rounding-level residue at ``s = 0`` dropped (after removing ``k_y/s``)."""
    sp = adm.split()
    if sp.k0 == 0.0:
        return adm
    direct = Admittance(np.array([sp.b_inf, sp.d]), np.ones(1))
    if not np.any(sp.num_sp):
        return Admittance.from_coefficients(direct.num, direct.den)
    return direct.parallel(Admittance.from_coefficients(sp.num_sp, sp.den_sp))
