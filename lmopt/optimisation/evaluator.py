"""Evaluate one candidate design: element values -> stability and cost.

The optimiser calls :meth:`DesignEvaluator.evaluate` (one model) or
:meth:`OperatingPointsEvaluator.evaluate` (several exports: speeds, load
cases) thousands of times per network. A design whose physical poles (the
realisation without spurious states) are not in the open left half-plane by the configured margin is
infeasible: it gets a large finite penalty that grows with the violation, so
the search is pushed back towards stable designs, and is recorded as
infeasible. A constraint (a cost term with an upper limit, e.g. RMS device
deflection) that is exceeded makes the design infeasible in the same way.
NaN or inf never reach the optimiser.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from lmopt.config import StabilityConfig
from lmopt.devices.admittance import Admittance
from lmopt.devices.batch import RationalBatch, rational_batch
from lmopt.devices.group_design import is_grouped
from lmopt.devices.networks import Network
from lmopt.dynamics.engines import LeastDampedPoles, StabilityEngine, StabilityVerdicts
from lmopt.dynamics.statespace import (
    StateSpace,
    assemble,
    at_origin,
    least_damped,
    stability_margin,
    without_rigid_body,
)
from lmopt.optimisation.costs import CostTerm, DesignModel, WeightedCost

PENALTY = 1e12
"""Cost of an infeasible design (plus its violation); far above any real cost."""


@dataclass(frozen=True)
class Evaluation:
    """The outcome of one candidate."""

    cost: float  # in the cost's unit; PENALTY + violation when infeasible
    feasible: bool
    margin: float  # -max Re(pole), 1/s
    min_damping_ratio: float
    poles: np.ndarray
    message: str = ""
    point_costs: dict[str, float] = field(default_factory=dict)
    constraint_values: dict[str, float] = field(default_factory=dict)
    # for constrained search methods: the cost without the constraint penalty (NaN when
    # not stable, where there is no cost) and each constraint as g <= 0 (value / limit - 1;
    # max Re p in 1/s for a stability requirement)
    objective: float = float("nan")
    violations: tuple[float, ...] = ()


CHECK_ASSEMBLY_MAX_DOFS = 500
"""Largest model whose design check assembles the dense realisation even when no term
needs it (it also surfaces a realisation that cannot be formed, at once)."""


class DesignEvaluator:
    """Cost and stability of element values of one network in one model."""

    def __init__(
        self,
        dm: DesignModel,
        network: Network,
        cost: WeightedCost,
        stability: StabilityConfig,
        constraints: Sequence[tuple[CostTerm, float]] = (),
        fast_stability: StabilityEngine | None = None,
        verdict_stability: StabilityVerdicts | None = None,
    ) -> None:
        self.dm = dm
        self.network = network
        self.cost = cost
        self.stability = stability
        self.constraints = tuple(constraints)
        # dynamics.stability.StabilityPrecompute: the certified least-damped pole without dense
        # eigenvalues; only the margin is then known, so a damping-ratio requirement
        # keeps the dense path
        margin_only = stability.min_damping_ratio == 0.0 and stability.rigid_body_poles == 0
        self.fast_stability = fast_stability if margin_only else None
        # the same (or one built for any model size): the shared line's verdict of batches
        # (evaluate_batch(verdict=True)); default the one-at-a-time precompute
        verdict_stability = fast_stability if verdict_stability is None else verdict_stability
        self.verdict_stability = verdict_stability if margin_only else None
        terms = [*cost.terms, *(t for t, _ in constraints)]
        self.needs_state_space = any(t.needs_state_space for t in terms)

    def state_space(self, values: np.ndarray, adm=None) -> StateSpace:
        """The realisation without spurious states, with all declared outputs."""
        dm = self.dm
        adm = self.network.rational(values) if adm is None else adm
        return assemble(
            dm.M, dm.C, dm.K, dm.B, dm.location, adm, dm.outputs, input_columns=dm.input_columns
        )

    def _pair(self, p: complex) -> tuple[np.ndarray, float, float]:
        """The certified least-damped pole ``p`` as (pair, margin, zeta); 0 at the origin."""
        p = complex(p)
        zeta = -p.real / abs(p) if abs(p) > 0 else 0.0
        pair = np.array([p, p.conjugate()])
        margin = 0.0 if at_origin(pair).any() else -p.real  # a pole at 0: not stable
        return pair, min(margin, -p.real), zeta

    def _judge(self, poles: np.ndarray) -> tuple[np.ndarray, float, float]:
        """All poles as (poles, margin, zeta): declared rigid-body poles left out, a pole at
        the origin to rounding giving margin 0 (not the open left half-plane)."""
        if not np.all(np.isfinite(poles)):
            raise ValueError("non-finite poles (the state space overflows)")
        kept = without_rigid_body(poles, self.stability.rigid_body_poles)
        _, zeta = least_damped(kept)
        margin = stability_margin(kept)
        if at_origin(kept).any():
            margin = min(margin, 0.0)
        return poles, margin, zeta

    def _poles(self, adm, ss: StateSpace | None) -> tuple[np.ndarray, float, float]:
        """Poles (all, or the certified least-damped pair), margin (1/s), min damping ratio."""
        if ss is None and self.fast_stability is not None:
            return self._pair(self.fast_stability.least_damped(adm, method="auto")[0])
        if ss is None:
            ss = self.state_space(None, adm)
        return self._judge(ss.poles())

    def check(self, values: np.ndarray) -> None:
        """Raise InputError when the cost cannot be evaluated for this network at all.

        Only terms that need a state space check it (an h2 cost's feedthrough); for a
        large model without them (:data:`CHECK_ASSEMBLY_MAX_DOFS`) the dense realisation,
        seconds at n = 2000, is not assembled for the check.
        """
        ss = None
        if self.needs_state_space or self.dm.M.shape[0] <= CHECK_ASSEMBLY_MAX_DOFS:
            ss = self.state_space(values)
        self.cost.check_design(self.dm, ss, self.network)
        for term, _limit in self.constraints:
            term.check_design(self.dm, ss, self.network)

    def evaluate(self, values: np.ndarray, adm: Admittance | None = None) -> Evaluation:
        """The evaluation of element values ``values`` (p,); ``adm``, when given, is
        ``network.rational(values)`` computed by the caller (e.g. once for several operating
        points)."""
        values = np.asarray(values, dtype=float)
        try:
            adm = self.network.rational(values) if adm is None else adm
            ss = self.state_space(values, adm) if self.needs_state_space else None
            poles, margin, zeta = self._poles(adm, ss)
        except (np.linalg.LinAlgError, ValueError) as exc:
            return Evaluation(PENALTY * 10, False, -np.inf, 0.0, np.array([]), f"failed: {exc}")
        unstable = self._unstable(poles, margin, zeta)
        if unstable is not None:
            return unstable
        try:
            cvals = {
                t.name: float(t.value(self.dm, ss, self.network, values))
                for t, _ in self.constraints
            }
            value = float(self.cost.value(self.dm, ss, self.network, values))
        except (np.linalg.LinAlgError, ValueError) as exc:
            return Evaluation(PENALTY * 10, False, margin, zeta, poles, f"failed: {exc}")
        return self._finish(value, cvals, poles, margin, zeta)

    def _unstable(self, poles: np.ndarray, margin: float, zeta: float) -> Evaluation | None:
        """The penalised evaluation of a design that misses the stability requirement."""
        st = self.stability
        if np.isnan(margin) or margin == -np.inf:  # overflow, not instability
            return Evaluation(PENALTY * 10, False, margin, zeta, poles, "failed: non-finite poles")
        violation = max(st.min_decay_rate - margin, 0.0) + max(st.min_damping_ratio - zeta, 0.0)
        # the open left half-plane: a pole at 0 (margin 0) is not stable
        if margin <= 0.0 or margin < st.min_decay_rate or zeta < st.min_damping_ratio:
            pen = PENALTY * (1.0 + min(violation, 1e6)) if np.isfinite(violation) else PENALTY * 10
            return Evaluation(pen, False, margin, zeta, poles, "unstable")
        return None

    def evaluate_batch(
        self, values: np.ndarray, rational: RationalBatch | None = None, verdict: bool = False
    ) -> list[Evaluation]:
        """:meth:`evaluate` of a batch of element values (Q, p), vectorised across the batch.

        The admittances by :func:`lmopt.devices.batch.rational_batch` (``rational``, when
        given, is that of ``values``, e.g. shared by several operating points), stability by
        :meth:`lmopt.dynamics.stability.StabilityPrecompute.analyse_batch` (or
        stacked dense eigenvalues), the frequency-domain cost and constraint terms by one
        diagonal-form evaluation of the whole batch
        (:meth:`lmopt.optimisation.costs.CostTerm.values_batch`). Terms that need a state
        space (h2, time) keep the one-candidate path. Equal to :meth:`evaluate`
        of each row to rounding.

        With ``verdict``, stability comes from
        :meth:`lmopt.dynamics.stability.StabilityPrecompute.verdict_batch` (one certifying
        line for the whole batch) where the fast check is available: cost, feasibility,
        message and constraint values are still :meth:`evaluate`'s, but a row certified
        stable by the line carries no pole (``poles`` empty, ``min_damping_ratio`` NaN)
        and the line's certified bound as ``margin`` (every pole has ``Re p < -margin``).
        For a population method, which reads only costs and feasibility.
        """
        V = np.atleast_2d(np.asarray(values, dtype=float))
        if self.needs_state_space or V.shape[0] == 0 or is_grouped(self.network):
            return [self.evaluate(v) for v in V]
        rb = rational if rational is not None else rational_batch(self.network, V)
        out: list[Evaluation | None] = [None] * V.shape[0]
        failed = rb.failed()
        for q in failed:
            out[q] = self.evaluate(V[q])  # the same failure, reported the same way
        idx = [q for q in range(V.shape[0]) if out[q] is None]
        try:
            stab = self._poles_batch(rb.take(idx) if failed else rb, verdict)
        except (np.linalg.LinAlgError, ValueError):
            return [o if o is not None else self.evaluate(V[q]) for q, o in enumerate(out)]
        stable = []
        for q, (poles, margin, zeta) in zip(idx, stab, strict=True):
            unstable = self._unstable(poles, margin, zeta)
            if unstable is not None:
                out[q] = unstable
            else:
                stable.append((q, poles, margin, zeta))
        if stable:
            rows = [q for q, *_ in stable]
            Vs, rs = V[rows], rb.take(rows)
            try:
                cv = {
                    t.name: t.values_batch(self.dm, self.network, Vs, rational=rs)
                    for t, _ in self.constraints
                }
                costs = self.cost.values_batch(self.dm, self.network, Vs, rational=rs)
            except (np.linalg.LinAlgError, ValueError):
                for q, *_ in stable:
                    out[q] = self.evaluate(V[q])
                return out  # type: ignore[return-value]
            for j, (q, poles, margin, zeta) in enumerate(stable):
                cvals = {name: float(vals[j]) for name, vals in cv.items()}
                out[q] = self._finish(float(costs[j]), cvals, poles, margin, zeta)
        return out  # type: ignore[return-value]

    def _poles_batch(
        self, rb: RationalBatch, verdict: bool = False
    ) -> list[tuple[np.ndarray, float, float]]:
        """:meth:`_poles` (without a state space) of every row of a batch of admittances;
        with ``verdict`` (see :meth:`evaluate_batch`) a row certified stable by the shared
        line is ``(no poles, the line's margin, NaN)``."""
        fast = self.fast_stability
        if self.verdict_stability is not None and verdict:
            line = self.verdict_stability.certified_stable(rb, self.stability.min_decay_rate)
            rest = [q for q, rep in enumerate(line) if rep is None]
            out: list = [
                None if rep is None else (np.zeros(0, dtype=complex), -rep.sigma_line, np.nan)
                for rep in line
            ]
            if rest:  # as one at a time: the pole path (or every pole) of this evaluator
                for q, res in zip(rest, self._poles_batch(rb.take(rest)), strict=True):
                    out[q] = res
            return out
        if fast is not None:
            reps = fast.analyse_batch(rb, 0.0, "auto")
            return [self._pair(rep.pole) for rep in reps]
        dm = self.dm
        mats = [
            assemble(
                dm.M, dm.C, dm.K, dm.B, dm.location, adm, dm.outputs,
                input_columns=dm.input_columns,
            ).A
            for adm in rb.admittances()
        ]  # fmt: skip
        res: list[tuple[np.ndarray, float, float] | None] = [None] * len(mats)
        by_size: dict[int, list[int]] = {}
        for i, A in enumerate(mats):
            by_size.setdefault(A.shape[0], []).append(i)
        for size, members in by_size.items():
            ev = (
                np.linalg.eigvals(np.stack([mats[i] for i in members]))
                if size
                else np.zeros((len(members), 0), dtype=complex)
            )
            for j, i in enumerate(members):
                lam = ev[j]
                poles = lam[np.lexsort((lam.imag, lam.real))]  # as StateSpace.poles
                res[i] = self._judge(poles)  # ValueError on overflow: rows one by one
        return res  # type: ignore[return-value]

    def _finish(
        self,
        value: float,
        cvals: dict[str, float],
        poles: np.ndarray,
        margin: float,
        zeta: float,
    ) -> Evaluation:
        """The evaluation of a stable design from its cost and constraint values."""
        if not np.isfinite(value) or not all(np.isfinite(v) for v in cvals.values()):
            return Evaluation(PENALTY * 10, False, margin, zeta, poles, "non-finite cost")
        g = tuple(cvals[t.name] / limit - 1.0 for t, limit in self.constraints)
        excess = sum(max(x, 0.0) for x in g)
        if excess > 0:
            broken = [t.name for t, lim in self.constraints if cvals[t.name] > lim]
            return Evaluation(
                PENALTY * (1.0 + min(excess, 1e6)),
                False,
                margin,
                zeta,
                poles,
                "constraint exceeded: " + ", ".join(broken),
                constraint_values=cvals,
                objective=value,
                violations=g,
            )
        return Evaluation(
            value, True, margin, zeta, poles, constraint_values=cvals, objective=value, violations=g
        )


class StabilityRequirement:
    """Stable (``max Re p < 0``) on one more model, with no cost there: e.g. the
    speed-parametric model at ``stability.critical_speed_min``.

    ``M, C, K`` (n x n) and the device ``location``; ``fast`` an optional
    :class:`~lmopt.dynamics.stability.StabilityPrecompute` of the same model.
    """

    def __init__(
        self, name: str, M, C, K, location, network: Network, fast: LeastDampedPoles | None = None
    ) -> None:
        self.name = name
        self.M, self.C, self.K = M, C, K
        self.location = location
        self.network = network
        self.fast = fast

    def max_real(self, values: np.ndarray, adm: Admittance | None = None) -> float:
        """Largest real part (1/s) of the physical poles at ``values`` (``adm``: their
        ``network.rational(values)`` when the caller has it)."""
        from lmopt.dynamics.statespace import physical_poles

        adm = self.network.rational(values) if adm is None else adm
        if self.fast is not None:
            return float(complex(self.fast.least_damped(adm, method="auto")[0]).real)
        return float(np.max(physical_poles(self.M, self.C, self.K, self.location, adm).real))


class OperatingPointsEvaluator:
    """One design at several operating points (exports at several speeds or load cases).

    Feasible only when stable (and within the constraints) at every point; the
    cost is the maximum or the weighted mean over the points.
    """

    def __init__(
        self,
        points: Sequence[tuple[str, float, DesignEvaluator]],
        aggregate: str = "max",
        requirements: Sequence[StabilityRequirement] = (),
    ):
        self.points = tuple(points)
        self.aggregate = aggregate
        self.requirements = tuple(requirements)

    @property
    def network(self) -> Network:
        return self.points[0][2].network

    def check(self, values: np.ndarray) -> None:
        for _, _, ev in self.points:
            ev.check(values)

    def evaluate(self, values: np.ndarray) -> Evaluation:
        """The evaluation at every point; the admittance is formed once for all of them."""
        adm = None
        try:
            adm = self.network.rational(values)
        except (np.linalg.LinAlgError, ValueError):
            pass  # each point reports the failure itself
        outs = [
            (name, w, ev.evaluate(values, adm if ev.network is self.network else None))
            for name, w, ev in self.points
        ]
        return self._combine(outs, values, adm)

    def evaluate_batch(self, values: np.ndarray, verdict: bool = False) -> list[Evaluation]:
        """:meth:`evaluate` of a batch of element values (Q, p); see
        :meth:`DesignEvaluator.evaluate_batch` (also for ``verdict``). The admittances are
        formed once for every point (:func:`lmopt.devices.batch.rational_batch`)."""
        V = np.atleast_2d(np.asarray(values, dtype=float))
        if is_grouped(self.network):  # one candidate at a time (no batched rational form)
            return [self.evaluate(v) for v in V]
        rb = rational_batch(self.network, V) if V.shape[0] else None
        per_point = [
            (name, w, ev.evaluate_batch(V, rb if ev.network is self.network else None, verdict))
            for name, w, ev in self.points
        ]
        failed = set(rb.failed()) if rb is not None else set()
        return [
            self._combine(
                [(name, w, outs[q]) for name, w, outs in per_point],
                V[q],
                None if q in failed or rb is None else rb.admittance(q),
            )
            for q in range(V.shape[0])
        ]

    def _combine(
        self,
        outs: list[tuple[str, float, Evaluation]],
        values: np.ndarray,
        adm: Admittance | None = None,
    ) -> Evaluation:
        """One design's evaluation (element values ``values``, admittance ``adm`` if known)
        from its evaluations at every operating point, with the stability requirements
        checked."""
        worst = min(outs, key=lambda o: o[2].margin)[2]
        bad = [(name, o) for name, _, o in outs if not o.feasible]
        costs = {name: o.cost for name, _, o in outs}
        cons = {f"{name}:{k}": v for name, _, o in outs for k, v in o.constraint_values.items()}
        raw = self._aggregate([(w, o.objective) for _, w, o in outs])
        stable = all(np.isfinite(o.objective) for _, _, o in outs)
        g = ()
        if stable and self.points[0][2].constraints:
            g = tuple(np.max([o.violations for _, _, o in outs], axis=0))
        if bad:
            total = sum(o.cost for _, o in bad)
            msg = "; ".join(f"{name}: {o.message}" for name, o in bad)
            reqs = (
                tuple(self._max_real(r, values, adm) for r in self.requirements) if stable else ()
            )
            return Evaluation(
                total,
                False,
                worst.margin,
                worst.min_damping_ratio,
                worst.poles,
                msg,
                costs,
                cons,
                objective=raw if stable else float("nan"),
                violations=(*g, *reqs) if stable else (),
            )
        value = self._aggregate([(w, o.cost) for _, w, o in outs])
        reqs = []
        for req in self.requirements:
            re = self._max_real(req, values, adm)
            cons[req.name] = re
            reqs.append(re)
            if not re < 0.0:
                return Evaluation(
                    PENALTY * (1.0 + min(re, 1e6)) if np.isfinite(re) else PENALTY * 10,
                    False,
                    worst.margin,
                    worst.min_damping_ratio,
                    worst.poles,
                    f"{req.name}: unstable (max Re p = {re:.4g} 1/s)",
                    costs,
                    cons,
                    objective=value,
                    violations=(
                        *g,
                        *reqs,
                        *(self._max_real(r, values, adm) for r in self.requirements[len(reqs) :]),
                    ),
                )
        return Evaluation(
            value,
            True,
            worst.margin,
            worst.min_damping_ratio,
            worst.poles,
            "",
            costs,
            cons,
            objective=value,
            violations=(*g, *reqs),
        )

    def _max_real(
        self, req: StabilityRequirement, values: np.ndarray, adm: Admittance | None
    ) -> float:
        """``req.max_real`` with the admittance shared when it is of the same network."""
        return req.max_real(values, adm if req.network is self.network else None)

    def _aggregate(self, weighted: list[tuple[float, float]]) -> float:
        """The configured aggregate (max or weighted mean) of per-point costs."""
        if self.aggregate == "max":
            return max(c for _, c in weighted)
        wsum = sum(w for w, _ in weighted)
        return sum(w * c for w, c in weighted) / wsum

    @property
    def n_constraints(self) -> int:
        """Inequality constraints a constrained search method sees (g <= 0 each)."""
        return len(self.points[0][2].constraints) + len(self.requirements)
