"""Global and local search over element values, in log10 of the values.

Split after pymoo: a :class:`SearchProblem` (dimension, bounds, objective),
an algorithm named by a string (NLopt's ``GN_DIRECT_L``, ``LN_BOBYQA``, ...,
or ``scipy.differential_evolution``, ``scipy.minimize.<method>``), and a
termination given by the stage's budgets (maximum evaluations and maximum
wall time; NLopt's global algorithms ignore tolerances, so budgets always
apply).

NLopt facts followed here: failures are raised and the best point is then
lost, so the objective wrapper tracks the best point itself;
``RoundoffLimited`` is treated as converged; ``BOBYQA`` may return a point a
rounding error outside the bounds, so points are clipped; algorithms are
stored by name, never by integer code; the seed is set with ``nlopt.srand``
before each stage (it is per thread).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from lmopt.config import StageConfig

NLOPT_SUCCESS = {1: "converged", 2: "converged", 3: "converged", 4: "converged"}
NLOPT_BUDGET = {5: "budget", 6: "budget"}


class _BudgetSpentError(Exception):
    """Raised inside the objective when the stage's evaluation or time budget is spent."""


CONSTRAINED_ALGORITHMS = frozenset({"LN_COBYLA", "GN_ISRES", "scipy.minimize.trust-constr"})
"""Algorithms that take the inequality constraints themselves (NLopt's COBYLA and ISRES,
SciPy's trust-constr); every other algorithm sees them as a penalty in the objective."""


@dataclass
class SearchProblem:
    """Minimise ``objective(z)`` over ``lower <= z <= upper`` (z = log10 of values).

    ``objective`` is the penalised cost (a design that breaks a constraint or is not
    stable costs more than any feasible one), the one every algorithm can use. With
    ``n_constraints > 0``, ``raw_objective(z)`` is the cost without the constraint
    penalty at a point just evaluated (NaN where there is no cost: not stable) and
    ``constraints(z)`` the ``n_constraints`` values ``g(z) <= 0``; the algorithms of
    :data:`CONSTRAINED_ALGORITHMS` use these.
    ``objective_batch`` (optional) evaluates a batch: points (Q, dim) -> costs (Q,), equal to
    ``objective`` row by row; population methods (``scipy.differential_evolution``) then
    pass whole generations at once.
    """

    objective: Callable[[np.ndarray], float]
    lower: np.ndarray
    upper: np.ndarray
    objective_batch: Callable[[np.ndarray], np.ndarray] | None = None
    n_constraints: int = 0
    raw_objective: Callable[[np.ndarray], float] | None = None
    constraints: Callable[[np.ndarray], np.ndarray] | None = None

    @property
    def dim(self) -> int:
        return int(self.lower.size)

    def constrained(self, algorithm: str) -> bool:
        """Whether ``algorithm`` takes the constraints itself (else: the penalty)."""
        return self.n_constraints > 0 and algorithm in CONSTRAINED_ALGORITHMS


@dataclass
class StageOutcome:
    """Result of one stage."""

    algorithm: str
    status: str  # converged | budget | failed
    message: str
    best_z: np.ndarray
    best_f: float
    n_evaluations: int
    wall_s: float


@dataclass
class _Tracker:
    """Counts evaluations, keeps the best point and enforces the budgets."""

    problem: SearchProblem
    max_evals: int
    max_time_s: float
    progress: Callable[[int, float, bool], None] | None = None
    start: float = field(default_factory=time.perf_counter)
    n: int = 0
    best_f: float = np.inf
    best_z: np.ndarray | None = None

    def __call__(self, z: np.ndarray) -> float:
        if self.n >= self.max_evals or time.perf_counter() - self.start > self.max_time_s:
            raise _BudgetSpentError
        z = np.clip(np.asarray(z, dtype=float), self.problem.lower, self.problem.upper)
        f = float(self.problem.objective(z))
        self.n += 1
        if f < self.best_f:
            self.best_f, self.best_z = f, z.copy()
        if self.progress is not None:
            self.progress(self.n, self.best_f, False)
        return f

    def batch(self, Z: np.ndarray) -> np.ndarray:
        """Costs of the points ``Z`` (Q, dim) through ``objective_batch``, within the budgets:
        when fewer evaluations remain than points, the first ones are evaluated (and the best
        kept) before the budget is declared spent, as one at a time would."""
        if self.n >= self.max_evals or time.perf_counter() - self.start > self.max_time_s:
            raise _BudgetSpentError
        Z = np.clip(np.atleast_2d(np.asarray(Z, dtype=float)), self.problem.lower,
                    self.problem.upper)  # fmt: skip
        room = self.max_evals - self.n
        take = Z[:room]
        f = np.asarray(self.problem.objective_batch(take), dtype=float).reshape(take.shape[0])
        self.n += take.shape[0]
        if f.size:
            i = int(np.argmin(f))
            if f[i] < self.best_f:
                self.best_f, self.best_z = float(f[i]), take[i].copy()
        if take.shape[0] < Z.shape[0]:
            raise _BudgetSpentError
        return f


def run_stage(
    stage: StageConfig,
    problem: SearchProblem,
    z0: np.ndarray,
    seed: int,
    progress: Callable[[int, float, bool], None] | None = None,
    starts: Sequence[np.ndarray] = (),
) -> StageOutcome:
    """Run one stage from ``z0`` with the stage's algorithm and budgets.

    ``starts``: points evaluated first, within this stage's budget; the algorithm then
    starts from the best of them (and ``z0``'s place is taken by it).

    ``progress(n_evaluations, best_f, final)``, when given, is called after every
    evaluation and once at the end (``final=True``); it must be cheap (see
    :func:`lmopt.optimisation.progress.stage_reporter`, which throttles).
    """
    tr = _Tracker(problem, stage.max_evaluations, stage.max_time_s, progress)
    z0 = np.clip(np.asarray(z0, dtype=float), problem.lower, problem.upper)
    algo = stage.algorithm
    try:
        for z in starts:
            tr(np.asarray(z, dtype=float))
        if tr.best_z is not None:
            z0 = tr.best_z.copy()
        if algo.startswith("scipy."):
            status, msg = _run_scipy(algo, stage, problem, tr, z0, seed)
        else:
            status, msg = _run_nlopt(algo, stage, problem, tr, z0, seed)
    except _BudgetSpentError:
        status, msg = "budget", "evaluation or time budget spent"
    if tr.best_z is None:  # not even one evaluation
        f = float(problem.objective(z0))
        tr.n += 1
        tr.best_f, tr.best_z = f, z0
    if progress is not None:
        progress(tr.n, tr.best_f, True)
    return StageOutcome(
        algorithm=algo,
        status=status,
        message=msg,
        best_z=tr.best_z,
        best_f=tr.best_f,
        n_evaluations=tr.n,
        wall_s=time.perf_counter() - tr.start,
    )


def _run_nlopt(algo, stage, problem, tr, z0, seed) -> tuple[str, str]:
    import nlopt

    code = getattr(nlopt, algo, None)
    if code is None:
        raise ValueError(f"NLopt has no algorithm {algo}")
    nlopt.srand(int(seed))
    opt = nlopt.opt(code, problem.dim)
    opt.set_lower_bounds(problem.lower.tolist())
    opt.set_upper_bounds(problem.upper.tolist())
    raised: list[BaseException] = []

    constrained = problem.constrained(algo)

    def objective(z, grad):
        # An exception escaping into NLopt's C code is lost or mangled (a Ctrl-C
        # arrives as SystemError): keep it, stop NLopt cleanly, re-raise afterwards.
        if raised:
            return float(tr.best_f) if np.isfinite(tr.best_f) else 0.0
        try:
            f = tr(np.asarray(z))
            if constrained:  # the constraints go to NLopt, not into the objective
                raw = problem.raw_objective(_clip(problem, z))
                return float(raw) if np.isfinite(raw) else f
            return f
        except BaseException as exc:
            raised.append(exc)
            opt.force_stop()
            return float(tr.best_f) if np.isfinite(tr.best_f) else 0.0

    def constraint(result, z, grad):
        if raised:
            result[:] = 0.0
            return
        try:
            result[:] = problem.constraints(_clip(problem, z))
        except BaseException as exc:
            raised.append(exc)
            opt.force_stop()
            result[:] = 0.0

    opt.set_min_objective(objective)
    if constrained:
        opt.add_inequality_mconstraint(constraint, [0.0] * problem.n_constraints)
    opt.set_maxeval(int(stage.max_evaluations))
    opt.set_maxtime(float(stage.max_time_s))
    if algo.startswith("LN_"):
        opt.set_xtol_rel(stage.xtol_rel)
        opt.set_ftol_rel(stage.ftol_rel)
    if stage.population and algo in ("GN_CRS2_LM", "GN_ISRES", "GN_ESCH"):
        opt.set_population(int(stage.population))
    if algo == "GN_MLSL_LDS":
        local = nlopt.opt(nlopt.LN_BOBYQA if problem.dim > 1 else nlopt.LN_COBYLA, problem.dim)
        local.set_xtol_rel(1e-4)
        local.set_maxeval(max(20, stage.max_evaluations // 20))
        opt.set_local_optimizer(local)
    try:
        opt.optimize(z0.tolist())
        code = opt.last_optimize_result()
    except nlopt.RoundoffLimited:
        if raised:
            raise raised[0] from None
        return "converged", "NLopt stopped at the rounding-error limit (treated as converged)"
    except nlopt.ForcedStop:
        if raised:
            raise raised[0] from None
        return "failed", "NLopt was stopped"
    if raised:
        raise raised[0]
    if code == -5:  # FORCED_STOP without an exception of ours
        return "failed", "NLopt was stopped"
    if code in NLOPT_SUCCESS:
        return "converged", f"NLopt result {_nlopt_result_name(code)}"
    if code in NLOPT_BUDGET:
        return "budget", f"NLopt result {_nlopt_result_name(code)}"
    return "failed", f"NLopt result {_nlopt_result_name(code)}"


def _clip(problem: SearchProblem, z) -> np.ndarray:
    return np.clip(np.asarray(z, dtype=float), problem.lower, problem.upper)


def _nlopt_result_name(code: int) -> str:
    names = {
        1: "SUCCESS",
        2: "STOPVAL_REACHED",
        3: "FTOL_REACHED",
        4: "XTOL_REACHED",
        5: "MAXEVAL_REACHED",
        6: "MAXTIME_REACHED",
    }
    return names.get(code, str(code))


def _de_seed(seed: int) -> dict:
    """The seed keyword of ``differential_evolution``: ``rng=`` (SciPy >= 1.15), else
    ``seed=`` (a Generator is accepted by both)."""
    import inspect

    from scipy import optimize

    params = inspect.signature(optimize.differential_evolution).parameters
    key = "rng" if "rng" in params else "seed"
    return {key: np.random.default_rng(seed)}


def _run_scipy(algo, stage, problem, tr, z0, seed) -> tuple[str, str]:
    from scipy import optimize

    bounds = list(zip(problem.lower, problem.upper, strict=True))
    if algo == "scipy.differential_evolution":
        pop = stage.population or 15
        maxiter = max(1, stage.max_evaluations // (pop * problem.dim) - 1)
        kw = {}
        if problem.objective_batch is not None:
            # a whole generation per call (SciPy >= 1.9; implies updating="deferred"); the
            # function gets x of shape (dim, S) and returns S costs
            kw = {"vectorized": True, "updating": "deferred"}

            def func(x: np.ndarray) -> np.ndarray:
                return tr.batch(np.asarray(x).T) if np.ndim(x) == 2 else tr(x)
        else:
            func = tr
        res = optimize.differential_evolution(
            func,
            bounds,
            popsize=pop,
            maxiter=maxiter,
            tol=stage.ftol_rel,
            polish=False,
            x0=z0,
            init="sobol" if problem.dim > 1 else "latinhypercube",
            **_de_seed(seed),
            **kw,
        )
        return ("converged" if res.success else "budget"), str(res.message)
    method = algo.split(".", 2)[2]
    opts = {"maxiter": stage.max_evaluations}
    if method in ("Nelder-Mead", "Powell"):
        opts.update(maxfev=stage.max_evaluations, xatol=stage.xtol_rel, fatol=stage.ftol_rel)
        if method == "Powell":
            opts = {"maxfev": stage.max_evaluations, "xtol": stage.xtol_rel, "ftol": stage.ftol_rel}
    elif method == "trust-constr":
        opts = {"maxiter": stage.max_evaluations, "xtol": stage.xtol_rel}
    else:
        opts = {"maxfun": stage.max_evaluations, "ftol": stage.ftol_rel}
    if problem.constrained(algo):

        def fun(z):
            f = tr(z)
            raw = problem.raw_objective(_clip(problem, z))
            return float(raw) if np.isfinite(raw) else f

        cons = optimize.NonlinearConstraint(
            lambda z: problem.constraints(_clip(problem, z)), -np.inf, 0.0
        )
        res = optimize.minimize(
            fun, z0, method=method, bounds=bounds, options=opts, constraints=[cons]
        )
        return ("converged" if res.success else "budget"), str(res.message)
    # SciPy's tolerances (L-BFGS-B's gradient norm, Nelder-Mead's fatol) are absolute:
    # on a cost of 1e-5 m they stop at the start. Minimise the cost relative to its start.
    f0 = tr(z0)
    scale = abs(f0) if np.isfinite(f0) and f0 != 0.0 else 1.0
    res = optimize.minimize(lambda z: tr(z) / scale, z0, method=method, bounds=bounds, options=opts)
    return ("converged" if res.success else "budget"), str(res.message)
