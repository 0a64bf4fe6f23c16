"""Search of one network: global then local stages from the baseline, and its record."""

from __future__ import annotations

import hashlib
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from lmopt.config import StageConfig
from lmopt.devices.networks import Network
from lmopt.errors import InputError
from lmopt.io import results as res
from lmopt.model.setup import Setup
from lmopt.optimisation.algorithms import SearchProblem, run_stage
from lmopt.optimisation.costs import WeightedCost
from lmopt.optimisation.evaluator import OperatingPointsEvaluator
from lmopt.optimisation.progress import stage_reporter
from lmopt.optimisation.term_builder import (
    ElementPlan,
    design_model,
    make_evaluator,
)

QUICK_EVALS = (80, 60)


QUICK_TIME_S = 10.0


def network_seed(master: int, name: str) -> int:
    """A per-network seed from the master seed and the network's name (order independent)."""
    digest = hashlib.sha256(f"{master}:{name}".encode()).digest()
    return int.from_bytes(digest[:4], "little")


def _quick(stage: StageConfig | None, evals: int) -> StageConfig | None:
    if stage is None:
        return None
    return replace(
        stage,
        max_evaluations=min(stage.max_evaluations, evals),
        max_time_s=min(stage.max_time_s, QUICK_TIME_S),
    )


def response_of(setup: Setup, cost: WeightedCost, network: Network, values: np.ndarray):
    """Frequencies (Hz) and the complex response of the cost's first output to its first input
    (:meth:`lmopt.optimisation.costs.CostTerm.report_response` of its first term, at the
    first operating point)."""
    return cost.terms[0].report_response(design_model(setup), network, values)


def baseline_cost(setup: Setup) -> float:
    """Cost of the baseline design (aggregated over the operating points).

    Raises InputError if the baseline is not stable at every operating point:
    improvements cannot be measured against it. Constraints are not applied to
    the baseline (a baseline may well exceed a deflection limit the optimum must meet).
    """
    ev = make_evaluator(setup, setup.baseline, constraints=False)
    ev.check(setup.baseline_values)
    out = ev.evaluate(setup.baseline_values)
    if not out.feasible:
        vals = ", ".join(
            f"{n}={v:.4g}"
            for n, v in zip(setup.baseline.element_names, setup.baseline_values, strict=True)
        )
        raise InputError(
            f"the baseline design {setup.baseline.name} ({vals}) is not usable "
            f"({out.message}): stability "
            f"margin {out.margin:.4g} 1/s, min damping ratio {out.min_damping_ratio:.4g} "
            f"(required {setup.config.stability.min_decay_rate:g} 1/s and "
            f"{setup.config.stability.min_damping_ratio:g}); improvements cannot be measured "
            "against it. Choose a stable baseline or check the base model",
            file=str(setup.config.path),
            key="baseline",
        )
    return out.cost


def _incumbent(costs: Sequence[float], feasible: Sequence[bool]) -> float:
    """The best feasible cost evaluated so far (inf when none is)."""
    return min((c for c, ok in zip(costs, feasible, strict=True) if ok), default=np.inf)


def _with_incumbent(report, incumbent: float):
    """A stage's progress callback whose best is never above ``incumbent``, the best
    feasible cost the search had before the stage (e.g. a feasible warm start): the
    incumbent from the stage's first evaluation on."""
    if not np.isfinite(incumbent):
        return report

    def with_incumbent(n: int, best: float, final: bool = False) -> None:
        report(n, min(best, incumbent), final)

    return with_incumbent


@dataclass
class SearchOutcome:
    """Every evaluation of one search, the stages run and the final status."""

    values: list[np.ndarray]
    costs: np.ndarray
    feasible: np.ndarray
    stages: list[res.StageResult]
    status: str
    message: str
    start_costs: list[float] = field(default_factory=list)  # cost at each warm start

    @property
    def best(self) -> int:
        return int(np.argmin(self.costs))


def search(
    setup: Setup,
    evaluator: OperatingPointsEvaluator,
    plan: ElementPlan,
    seed: int,
    *,
    quick: bool = False,
    name: str = "",
    starts: Sequence[np.ndarray] = (),
    baseline_start: np.ndarray | None = None,
) -> SearchOutcome:
    """The configured global then local stages over ``plan``'s free elements, in log10.

    The start values (``plan.start``, and ``baseline_start`` when given: the baseline's
    values for the baseline's own network) are evaluated before any stage, and every
    stage starts from the best point seen so far; the reported optimum
    (:attr:`SearchOutcome.best`) is the best feasible point of the whole history.
    ``name`` (the network's) labels the progress records (:mod:`lmopt.optimisation.progress`).
    ``starts`` are element vectors (SI units, element order) evaluated first (stage
    ``"start"``), e.g. the optima of contained networks
    (:mod:`lmopt.optimisation.warmstart`); fixed elements keep their planned values. The
    global and local stages then run as without them; when the best start beats their
    result, a further stage (``"warm"``, the local algorithm and budget) refines that
    start. The best point seen is the optimum either way.
    """
    opt = setup.config.optimisation
    started = time.perf_counter()
    hist_v: list[np.ndarray] = []
    hist_c: list[float] = []
    hist_f: list[bool] = []
    start_costs: list[float] = []

    def values_of(z: np.ndarray) -> np.ndarray:
        v = plan.start.copy()
        v[plan.free] = 10.0 ** np.asarray(z)
        return v

    recent: dict[bytes, object] = {}  # evaluations by z, for the constraint callbacks
    n_cons = evaluator.n_constraints

    def objective(z: np.ndarray) -> float:
        v = values_of(z)
        ev = evaluator.evaluate(v)
        hist_v.append(v)
        hist_c.append(ev.cost)
        hist_f.append(ev.feasible)
        if len(recent) > 16:
            recent.clear()
        recent[np.asarray(z, dtype=float).tobytes()] = ev
        return ev.cost

    def evaluated(z: np.ndarray):
        key = np.asarray(z, dtype=float).tobytes()
        if key not in recent:
            objective(z)
        return recent[key]

    def raw_objective(z: np.ndarray) -> float:
        return float(evaluated(z).objective)

    def constraints(z: np.ndarray) -> np.ndarray:
        g = evaluated(z).violations
        # not stable: no constraint value; every constraint counts as broken
        return np.asarray(g, dtype=float) if len(g) == n_cons else np.ones(n_cons)

    def objective_batch(Z: np.ndarray) -> np.ndarray:
        # a generation of a population method at once (DesignEvaluator.evaluate_batch);
        # only costs and feasibility are read, so stability is the shared line's verdict
        V = np.array([values_of(z) for z in np.atleast_2d(Z)])
        evs = evaluator.evaluate_batch(V, verdict=True)
        hist_v.extend(V)
        hist_c.extend(e.cost for e in evs)
        hist_f.extend(e.feasible for e in evs)
        return np.array([e.cost for e in evs], dtype=float)

    stages: list[res.StageResult] = []
    if plan.free.size == 0:
        objective(np.zeros(0))
        status, message = "converged", "no free elements: evaluated at the given values"
    else:
        lo = np.log10(plan.lower[plan.free])
        hi = np.log10(plan.upper[plan.free])
        problem = SearchProblem(
            objective,
            lo,
            hi,
            n_constraints=n_cons,
            raw_objective=raw_objective,
            constraints=constraints,
            objective_batch=objective_batch,
        )
        warm = list(starts)  # the contained networks' optima (warmstart), first of all
        best_start = (np.inf, np.clip(np.log10(plan.start[plan.free]), lo, hi))
        t_start = time.perf_counter()
        for v0 in warm:
            z0 = np.clip(np.log10(np.asarray(v0, dtype=float)[plan.free]), lo, hi)
            f0 = objective(z0)
            start_costs.append(f0)
            if hist_f[-1] and f0 < best_start[0]:
                best_start = (f0, z0)
        if warm:  # the history's first evaluations: a stage of their own
            k = int(np.argmin(start_costs))
            stages.append(
                res.StageResult(
                    "start",
                    "warm_start",
                    "converged",
                    f"{len(warm)} warm starts from contained networks' optima",
                    hist_v[-len(warm) + k],
                    float(start_costs[k]),
                    len(warm),
                    time.perf_counter() - t_start,
                )
            )
        # the search's own starts, evaluated first: the default / fixed values and, for
        # the baseline's own network, the baseline (so the optimum is never worse than a
        # point the search was given); later stages start from the best point seen
        own = [np.clip(np.log10(plan.start[plan.free]), lo, hi)]
        if baseline_start is not None:
            own.append(np.clip(np.log10(baseline_start[plan.free]), lo, hi))

        def best_z() -> np.ndarray:
            return np.log10(hist_v[int(np.argmin(hist_c))][plan.free])

        z = own[0]
        g = opt.global_stage
        loc = opt.local_stage
        if quick:
            g, loc = _quick(g, QUICK_EVALS[0]), _quick(loc, QUICK_EVALS[1])
        status, message = "converged", ""
        runs = [("global", g), ("local", loc)]
        while runs:
            label, stage = runs.pop(0)
            if stage is None:
                continue
            report = _with_incumbent(
                stage_reporter(
                    setup.config.name,
                    name,
                    f"{label} {stage.algorithm}",
                    stage.max_evaluations,
                    started,
                ),
                _incumbent(hist_c, hist_f),
            )
            # the first stage evaluates the starts before its algorithm runs (they count
            # in its budget) and starts from the best of them
            first = not any(st.name in ("global", "local") for st in stages)
            out = run_stage(stage, problem, z, seed, report, starts=own if first else ())
            z = np.clip(best_z(), lo, hi)
            stages.append(
                res.StageResult(
                    label,
                    out.algorithm,
                    out.status,
                    out.message,
                    values_of(out.best_z),
                    out.best_f,
                    out.n_evaluations,
                    out.wall_s,
                )
            )
            status, message = out.status, f"{label} {out.algorithm}: {out.message}"
            if label == "local" and best_start[0] < min(
                st.best_cost for st in stages if st.name != "start"
            ):
                # the best warm start beats the search's own result: refine it too
                runs.append(("warm", stage))
                z = best_start[1]
        if not any(
            st.name in ("global", "local") for st in stages
        ):  # no stage: the starts are the search
            for z0 in own:
                objective(z0)
    out = SearchOutcome(
        hist_v,
        np.array(hist_c),
        np.array(hist_f, dtype=bool),
        stages,
        status,
        message,
        start_costs,
    )
    if not out.feasible[out.best]:
        out.status = "infeasible"
        out.message = "no stable design found within the bounds: " + message
    return out
