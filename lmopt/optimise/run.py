"""``lmopt optimise``: global then local search of every network, results to HDF5.

For each configuration: prepare the setup (:func:`lmopt.model.setup.prepare`),
build the cost, evaluate the baseline design (it must be stable: an unstable
baseline is an input error), then optimise each network independently, in
parallel processes when ``jobs > 1``. Only this (parent) process writes the
results file, one network at a time, atomically, as each finishes; an
interrupted run keeps every finished network and ``resume`` skips them.

Seeds are derived per network from the master seed and the network's name,
so results do not depend on ``jobs`` or on the order of networks (budgets by
evaluation count are deterministic; ``max_time_s`` is a safety net whose
cut-off can depend on machine load).
"""

from __future__ import annotations

import hashlib
import os
import shlex
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from lmopt.config.load import Config, CostConfig, StageConfig, load_config
from lmopt.devices.networks import Network
from lmopt.dynamics.laplace import transfer
from lmopt.dynamics.statespace import physical_poles
from lmopt.errors import InputError
from lmopt.io import results as res
from lmopt.model.setup import OperatingPoint, Setup, prepare, steady_curving
from lmopt.optimise.algorithms import SearchProblem, run_stage
from lmopt.optimise.costs import (
    CostTerm,
    DesignModel,
    H2Cost,
    PsdRmsCost,
    TimeCost,
    TrackRmsCost,
    TrackWearCost,
    WeightedCost,
)
from lmopt.optimise.problem import DesignEvaluator, OperatingPointsEvaluator

QUICK_EVALS = (80, 60)
QUICK_TIME_S = 10.0
RESPONSE_F_HZ = np.logspace(-1, 2, 300)


# ---------------------------------------------------------------------------
# Building the problem
# ---------------------------------------------------------------------------


def design_model(setup: Setup, point: OperatingPoint | None = None) -> DesignModel:
    """The fixed part of the evaluation at one operating point (default: the first)."""
    point = point or setup.points[0]
    m = point.model
    outputs = setup.point_outputs[setup.points.index(point)]
    B = m.B[:, setup.input_indices]
    return DesignModel(
        m.M,
        m.C,
        m.K,
        B,
        setup.location,
        outputs,
        tuple(setup.input_names),
        tuple(setup.input_indices),
    )


def _input(setup: Setup, name: str, cc: CostConfig) -> int:
    names = setup.input_names
    if name not in names:
        raise InputError(
            f"cost input '{name}' is not one of the selected inputs {names}",
            file=str(setup.config.path),
            key=f"{cc.key}.inputs",
        )
    return names.index(name)


def _psd_table(path: Path, key: str, f: np.ndarray) -> np.ndarray:
    from lmopt.io.matrices import read_matrix

    tab = read_matrix(path, None, key=key)
    if tab.shape[1] != 2 or tab.shape[0] < 2:
        raise InputError("expected two columns: f_hz, psd", file=str(path), key=key)
    fh, S = tab[:, 0], tab[:, 1]
    if np.any(np.diff(fh) <= 0) or np.any(fh <= 0) or np.any(S < 0):
        raise InputError(
            "expected increasing positive frequencies and non-negative PSD values",
            file=str(path),
            key=key,
        )
    if f[0] < fh[0] or f[-1] > fh[-1]:
        raise InputError(
            f"the table covers {fh[0]:g}-{fh[-1]:g} Hz but the cost needs {f[0]:g}-{f[-1]:g} Hz",
            file=str(path),
            key=key,
        )
    return np.exp(np.interp(np.log(f), np.log(fh), np.log(np.maximum(S, 1e-300))))


def _spatial_psd(setup: Setup):
    """The configured spatial alignment PSD, a function of wavenumber (rad/m)."""
    from lmopt.railway import track as trk

    spec = setup.config.track.spectrum
    if spec is None:
        return None
    if spec["type"] == "erri_b176":
        return lambda om: trk.erri_b176(om, spec["level"])
    if spec["type"] == "fra":
        return lambda om: trk.fra_alignment(om, spec["class"])
    if spec["type"] == "power_law":
        return lambda om: trk.power_law(om, spec["A"], spec["cutoff"])
    try:
        return trk.psd_table(spec["file"])
    except InputError as exc:
        raise exc.located(file=str(spec["file"]), key="track.spectrum.file") from None


def _engine(setup: Setup) -> dict:
    """How frequency-domain terms solve: the configured method, the baseline as reference."""
    return {
        "method": setup.config.optimisation.frequency_method,
        "Y_ref": setup.baseline.rational(setup.baseline_values),
    }


FAST_STABILITY_MIN_DOFS = 50
"""Models with at least this many DOFs get the fast stability precompute (below it dense
eigenvalues per candidate are cheaper than any precompute)."""


def fast_stability(setup: Setup, point: OperatingPoint):
    """The certified fast stability precompute of one export (None for small models)."""
    key = ("stability", point.name)
    if key not in setup.cache:
        m = point.model
        sp = None
        if m.n >= FAST_STABILITY_MIN_DOFS:
            from lmopt.dynamics.stability import StabilityPrecompute

            sp = StabilityPrecompute(m.M, m.C, m.K, setup.location)
        setup.cache[key] = sp
    return setup.cache[key]


def build_term(setup: Setup, point: OperatingPoint, cc: CostConfig) -> CostTerm:
    """One cost term at one operating point (built once per setup: terms do not depend on
    the network, and their frequency precomputes are reused by every network)."""
    key = ("term", point.name, cc.key, setup.config.optimisation.frequency_method)
    if key not in setup.cache:
        setup.cache[key] = _build_term(setup, point, cc)
    return setup.cache[key]


def _build_term(setup: Setup, point: OperatingPoint, cc: CostConfig) -> CostTerm:
    dm = design_model(setup, point)
    out_index = {o.name: i for i, o in enumerate(setup.outputs)}
    p = cc.params
    outs = [out_index[o] for o in p["outputs"]]
    if cc.type == "h2":
        W = {_input(setup, k, cc): v for k, v in p["inputs"].items()}
        return H2Cost(dm, outs, W)
    if cc.type == "psd_rms":
        f = np.logspace(np.log10(p["f_min_hz"]), np.log10(p["f_max_hz"]), p["n_frequencies"])
        spectra = {}
        for k, spec in p["inputs"].items():
            j = _input(setup, k, cc)
            if "constant" in spec:
                spectra[j] = np.full(f.size, spec["constant"])
            else:
                spectra[j] = _psd_table(spec["table"], f"{cc.key}.inputs.{k}.table", f)
        return PsdRmsCost(dm, outs, spectra, f, **_engine(setup))
    if cc.type in ("track_rms", "track_wear"):
        from lmopt.railway.track import read_track_csv

        tc = setup.config.track
        f = np.logspace(np.log10(p["f_min_hz"]), np.log10(p["f_max_hz"]), p["n_frequencies"])
        geometry = None
        if p["domain"] == "time":
            if tc.geometry is None:
                raise InputError(
                    "a time-domain track cost needs 'track.geometry' (a CSV of distance_m, "
                    "alignment_m)",
                    file=str(setup.config.path),
                    key=f"{cc.key}.domain",
                )
            try:
                geometry = read_track_csv(tc.geometry)
            except InputError as exc:
                raise exc.located(file=str(tc.geometry), key="track.geometry") from None
        elif tc.spectrum is None:
            raise InputError(
                "a frequency-domain track cost needs 'track.spectrum'",
                file=str(setup.config.path),
                key=f"{cc.key}.domain",
            )
        cls, head = TrackRmsCost, (dm, outs)
        if cc.type == "track_wear":
            cls, head = TrackWearCost, (dm, outs, p["coefficients"])
        return cls(
            *head,
            point.model.B,
            setup.track_inputs,
            setup.track_velocity_inputs,
            tc.positions_m,
            point.speed_m_s,
            weighting=p["weighting"],
            spectrum=_spatial_psd(setup) if geometry is None else None,
            f_hz=f,
            geometry=geometry,
            dt_s=p["dt_s"],
            **_engine(setup),
        )
    ((k, amp),) = p["inputs"].items()
    samples = None
    if p["signal"]["kind"] == "file":
        samples = _signal_file(p["signal"]["path"], f"{cc.key}.signal.file")
    return TimeCost(
        dm,
        outs,
        _input(setup, k, cc),
        amp,
        p["signal"],
        p["metric"],
        p["duration_s"],
        p["dt_s"],
        p["settling_band"],
        samples,
    )


def build_cost(
    setup: Setup,
    point: OperatingPoint | None = None,
    term_weights: tuple[float, ...] | None = None,
) -> WeightedCost:
    """The weighted cost the configuration describes, at one operating point (default: first)."""
    opt = setup.config.optimisation
    if opt is None:
        raise InputError(
            "the configuration has no 'optimisation' section", file=str(setup.config.path)
        )
    point = point or setup.points[0]
    terms = tuple(build_term(setup, point, cc) for cc in opt.costs)
    weights = term_weights if term_weights is not None else tuple(c.weight for c in opt.costs)
    return WeightedCost(terms, tuple(weights))


def build_all_terms(setup: Setup) -> None:
    """Build every cost, constraint and report term at every operating point (bad input
    such as a missing spectrum table or geometry file is reported now, not mid-run)."""
    opt = setup.config.optimisation
    if opt is None:
        return
    for point in setup.points:
        for cc in [*opt.costs, *(k.cost for k in opt.constraints), *opt.report]:
            build_term(setup, point, cc)


def make_evaluator(
    setup: Setup,
    network: Network,
    *,
    constraints: bool = True,
    term_weights: tuple[float, ...] | None = None,
    cost_terms: list[CostConfig] | None = None,
) -> OperatingPointsEvaluator:
    """Cost, constraints and stability of ``network`` at every operating point.

    ``term_weights`` replaces the configured weights of the cost terms (Pareto
    sweeps); ``cost_terms`` replaces the terms themselves (reported quantities).
    """
    opt = setup.config.optimisation
    if opt is None:
        raise InputError(
            "the configuration has no 'optimisation' section", file=str(setup.config.path)
        )
    points = []
    for point in setup.points:
        cons = [(build_term(setup, point, k.cost), k.max) for k in opt.constraints]
        if not constraints:
            cons = []
        ev = DesignEvaluator(
            design_model(setup, point),
            network,
            build_cost(setup, point, term_weights)
            if cost_terms is None
            else WeightedCost(
                tuple(build_term(setup, point, cc) for cc in cost_terms),
                tuple(1.0 for _ in cost_terms),
            ),
            setup.config.stability,
            cons,
            fast_stability(setup, point),
        )
        points.append((point.name, point.weight, ev))
    return OperatingPointsEvaluator(points, setup.config.aggregate)


def _signal_file(path: Path, key: str) -> tuple[np.ndarray, np.ndarray]:
    from lmopt.io.matrices import read_matrix

    tab = read_matrix(path, None, key=key)
    if tab.shape[1] != 2 or tab.shape[0] < 2 or np.any(np.diff(tab[:, 0]) <= 0):
        raise InputError(
            "expected two columns t_s, u with increasing times", file=str(path), key=key
        )
    return tab[:, 0], tab[:, 1]


@dataclass(frozen=True)
class ElementPlan:
    """Which elements are free, their bounds, and the values of the fixed ones."""

    start: np.ndarray  # full value vector: defaults, fixed values in place
    free: np.ndarray  # indices of free elements
    lower: np.ndarray  # bounds of all elements (SI units)
    upper: np.ndarray


def element_plan(config: Config, network: Network) -> ElementPlan:
    """Free/fixed elements and bounds for one network (network file, then config overrides)."""
    opt = config.optimisation
    names = network.element_names
    start = network.defaults
    lower = np.array([e.lower for e in network.elements])
    upper = np.array([e.upper for e in network.elements])
    fixed = np.zeros(len(names), dtype=bool)
    layers = [("optimisation", opt.common)]
    if network.name in opt.per_network:
        layers.append((f"optimisation.per_network.{network.name}", opt.per_network[network.name]))
    for key, ov in layers:
        for nm, val in ov.fixed.items():
            if nm not in names:
                if key == "optimisation":
                    continue  # common settings apply to the networks that have the element
                raise InputError(
                    f"network {network.name} has no element '{nm}'; elements: {names}",
                    file=str(config.path),
                    key=f"{key}.fixed",
                )
            i = names.index(nm)
            fixed[i] = True
            if val is not None:
                start[i] = val
        for nm, (lo, hi) in ov.bounds.items():
            if nm not in names:
                if key == "optimisation":
                    continue
                raise InputError(
                    f"network {network.name} has no element '{nm}'; elements: {names}",
                    file=str(config.path),
                    key=f"{key}.bounds",
                )
            i = names.index(nm)
            lower[i], upper[i] = lo, hi
    return ElementPlan(start, np.flatnonzero(~fixed), lower, upper)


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


# ---------------------------------------------------------------------------
# One network
# ---------------------------------------------------------------------------


def response_of(setup: Setup, cost: WeightedCost, network: Network, values: np.ndarray):
    """Frequencies (Hz) and the complex response of the cost's first output to its first input."""
    term = cost.terms[0]
    f = getattr(term, "f_hz", None)
    f = RESPONSE_F_HZ if f is None or isinstance(term, TimeCost) else f
    if isinstance(term, TrackRmsCost):
        H = term.response_on(design_model(setup), network, values, f)
        return f, H[:, 0, 0]
    s = 2j * np.pi * f
    m = setup.model
    out = setup.outputs[term.outputs[0]]
    H = transfer(
        m.M,
        m.C,
        m.K,
        setup.B[:, [term.inputs[0]]],
        setup.location.U,
        network.admittance(s, values),
        s,
        [out],
    )
    return f, H[:, 0, 0]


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
            f"the baseline design {setup.baseline.name} ({vals}) is {out.message}: stability "
            f"margin {out.margin:.4g} 1/s, min damping ratio {out.min_damping_ratio:.4g} "
            f"(required {setup.config.stability.min_decay_rate:g} 1/s and "
            f"{setup.config.stability.min_damping_ratio:g}); improvements cannot be measured "
            "against it. Choose a stable baseline or check the base model",
            file=str(setup.config.path),
            key="baseline",
        )
    return out.cost


@dataclass
class SearchOutcome:
    """Every evaluation of one search, the stages run and the final status."""

    values: list[np.ndarray]
    costs: np.ndarray
    feasible: np.ndarray
    stages: list[res.StageResult]
    status: str
    message: str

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
) -> SearchOutcome:
    """The configured global then local stages over ``plan``'s free elements, in log10."""
    opt = setup.config.optimisation
    hist_v: list[np.ndarray] = []
    hist_c: list[float] = []
    hist_f: list[bool] = []

    def values_of(z: np.ndarray) -> np.ndarray:
        v = plan.start.copy()
        v[plan.free] = 10.0 ** np.asarray(z)
        return v

    def objective(z: np.ndarray) -> float:
        v = values_of(z)
        ev = evaluator.evaluate(v)
        hist_v.append(v)
        hist_c.append(ev.cost)
        hist_f.append(ev.feasible)
        return ev.cost

    stages: list[res.StageResult] = []
    if plan.free.size == 0:
        objective(np.zeros(0))
        status, message = "converged", "no free elements: evaluated at the given values"
    else:
        lo = np.log10(plan.lower[plan.free])
        hi = np.log10(plan.upper[plan.free])
        problem = SearchProblem(objective, lo, hi)
        z = np.clip(np.log10(plan.start[plan.free]), lo, hi)
        g = opt.global_stage
        loc = opt.local_stage
        if quick:
            g, loc = _quick(g, QUICK_EVALS[0]), _quick(loc, QUICK_EVALS[1])
        status, message = "converged", ""
        for label, stage in (("global", g), ("local", loc)):
            if stage is None:
                continue
            out = run_stage(stage, problem, z, seed)
            z = out.best_z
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
    out = SearchOutcome(
        hist_v, np.array(hist_c), np.array(hist_f, dtype=bool), stages, status, message
    )
    if not out.feasible[out.best]:
        out.status = "infeasible"
        out.message = "no stable design found within the bounds: " + message
    return out


def pareto_sweep(
    setup: Setup, network: Network, n_points: int, *, quick: bool = False
) -> dict[str, np.ndarray]:
    """Optimise ``(1 - w) J1 / J1_base + w J2 / J2_base`` for ``n_points`` weights w in [0, 1].

    ``J1``, ``J2`` are the config's two cost terms (e.g. comfort and wear),
    each aggregated over the operating points and normalised by its value for
    the baseline design. Returns the front: weights, the two term values (in
    their units) and the element values of each optimum, and feasibility.
    """
    opt = setup.config.optimisation
    if len(opt.costs) != 2:
        raise InputError(
            f"--pareto needs exactly two cost terms (e.g. comfort and wear); the config has "
            f"{len(opt.costs)}",
            file=str(setup.config.path),
            key="optimisation.cost",
        )
    term_evals = [
        make_evaluator(setup, network, term_weights=w, constraints=False)
        for w in ((1.0, 0.0), (0.0, 1.0))
    ]
    base_terms = [
        make_evaluator(setup, setup.baseline, term_weights=w, constraints=False)
        .evaluate(setup.baseline_values)
        .cost
        for w in ((1.0, 0.0), (0.0, 1.0))
    ]
    plan = element_plan(setup.config, network)
    seed = network_seed(opt.seed, network.name)
    weights = np.linspace(0.0, 1.0, n_points)
    front, vals, feas = [], [], []
    for w in weights:
        ev = make_evaluator(
            setup, network, term_weights=((1 - w) / base_terms[0], w / base_terms[1])
        )
        out = search(setup, ev, plan, seed, quick=quick)
        best = out.values[out.best]
        front.append([te.evaluate(best).cost for te in term_evals])
        vals.append(best)
        feas.append(bool(out.feasible[out.best]))
    return {
        "pareto_weight": weights,
        "pareto_terms": np.array([t.name for t in build_cost(setup).terms]),
        "pareto_cost": np.array(front),
        "pareto_baseline_cost": np.array(base_terms),
        "pareto_values": np.array(vals),
        "pareto_feasible": np.array(feas),
    }


def optimise_network(
    setup: Setup, network: Network, *, quick: bool = False, pareto: int = 0
) -> res.NetworkResult:
    """Global then local search over one network's free element values (in log10).

    With ``pareto > 1`` a sweep of that many weights between the config's two
    cost terms is run too and stored under ``extra/pareto_*``.
    """
    config = setup.config
    opt = config.optimisation
    cost = build_cost(setup)
    base_cost = baseline_cost(setup)
    plan = element_plan(config, network)
    evaluator = make_evaluator(setup, network)
    evaluator.check(plan.start)
    seed = network_seed(opt.seed, network.name)
    t0 = time.perf_counter()
    found = search(setup, evaluator, plan, seed, quick=quick)
    hist_v, costs, feas = found.values, found.costs, found.feasible
    stages, status, message = found.stages, found.status, found.message
    best = found.best
    best_values = hist_v[best]
    f, r_base = response_of(setup, cost, setup.baseline, setup.baseline_values)
    _, r_opt = response_of(setup, cost, network, best_values)
    # every physical pole at the optimum (first export), by dense eigenvalues once: the
    # evaluator of a large model only certifies the least damped one
    m0 = setup.points[0].model
    best_poles = physical_poles(m0.M, m0.C, m0.K, setup.location, network.rational(best_values))
    # an infeasible network has no cost: its penalty stays in the history only
    best_cost = float(costs[best]) if feas[best] else float("nan")
    extra = {"free": np.isin(np.arange(len(network.elements)), plan.free)}
    if opt.report:
        names, base_r, opt_r = [], [], []
        for cc in opt.report:
            names.append(build_term(setup, setup.points[0], cc).name)
            for who, v, acc in (
                (setup.baseline, setup.baseline_values, base_r),
                (network, best_values, opt_r),
            ):
                out = make_evaluator(setup, who, constraints=False, cost_terms=[cc]).evaluate(v)
                acc.append(out.cost if out.feasible else np.nan)
        extra["report_names"] = np.array(names)
        extra["report_baseline"] = np.array(base_r)
        extra["report_optimum"] = np.array(opt_r)
    if setup.curving:
        cb = steady_curving(setup, setup.baseline, setup.baseline_values)
        co = steady_curving(setup, network, best_values)
        extra["curving_names"] = np.array([o.name for o in setup.curving[0].outputs])
        extra["curving_baseline"] = cb["values"]  # (n_points, n_outputs)
        extra["curving_optimum"] = co["values"]
        extra["curving_tgamma"] = np.array([cb["tgamma"], co["tgamma"]])  # N, (2, n_points)
    if len(setup.points) > 1:
        rep_opt = point_report(setup, network, best_values)
        rep_base = point_report(setup, setup.baseline, setup.baseline_values)
        extra.update(rep_opt)
        extra["baseline_point_max_real_per_s"] = rep_base["point_max_real_per_s"]
        extra["baseline_point_cost"] = rep_base["point_cost"]
        extra["point_names"] = np.array([p.name for p in setup.points])
        sp = rep_opt["point_speed_m_s"]
        if np.all(np.isfinite(sp)):
            extra["critical_speed_m_s"] = np.array(
                [
                    critical_speed(sp, rep_base["point_max_real_per_s"]),
                    critical_speed(sp, rep_opt["point_max_real_per_s"]),
                ]
            )
    return res.NetworkResult(
        name=network.name,
        expression=network.expression,
        cost_name=cost.name,
        cost_unit=cost.unit,
        status=status,
        message=message,
        element_names=network.element_names,
        units=[e.unit for e in network.elements],
        lower=plan.lower,
        upper=plan.upper,
        best_values=best_values,
        best_cost=best_cost,
        baseline_values=setup.baseline_values,
        baseline_element_names=setup.baseline.element_names,
        baseline_network=setup.baseline.name,
        baseline_cost=base_cost,
        improvement_pct=100.0 * (base_cost - best_cost) / base_cost if feas[best] else float("nan"),
        n_evaluations=len(costs),
        wall_s=time.perf_counter() - t0,
        seed=seed,
        stages=stages,
        history_values=np.array(hist_v).reshape(len(hist_v), len(network.elements)),
        history_cost=costs,
        history_feasible=feas,
        frequency_hz=f,
        response_baseline=r_base,
        response_optimum=r_opt,
        poles=best_poles,
        extra={
            **extra,
            **(pareto_sweep(setup, network, pareto, quick=quick) if pareto > 1 else {}),
        },
    )


def critical_speed(speeds: np.ndarray, max_real: np.ndarray) -> float:
    """Speed (m/s) where the least damped pole's real part crosses 0, between exports.

    Linear interpolation of ``max Re(pole)`` (1/s) against speed between the two
    adjacent exports (sorted by speed) where it changes sign from negative to
    non-negative. NaN when it does not cross within the exports' speed range
    (stable at every export, or unstable already at the slowest).
    """
    order = np.argsort(speeds)
    v, r = np.asarray(speeds, float)[order], np.asarray(max_real, float)[order]
    for i in range(v.size - 1):
        if r[i] < 0.0 <= r[i + 1]:
            return float(v[i] + (0.0 - r[i]) * (v[i + 1] - v[i]) / (r[i + 1] - r[i]))
    return float("nan")


def point_report(setup: Setup, network: Network, values: np.ndarray) -> dict[str, np.ndarray]:
    """Per operating point: speed, least damped real part (1/s) and cost, for the results."""
    ev = make_evaluator(setup, network)
    speeds, max_real, costs = [], [], []
    for point, (_, _, pev) in zip(setup.points, ev.points, strict=True):
        out = pev.evaluate(values)
        speeds.append(np.nan if point.speed_m_s is None else point.speed_m_s)
        max_real.append(-out.margin)
        costs.append(out.cost if out.feasible else np.nan)
    return {
        "point_speed_m_s": np.array(speeds),
        "point_max_real_per_s": np.array(max_real),
        "point_cost": np.array(costs),
    }


_WORKER_SETUPS: dict[str, Setup] = {}


def _worker(
    config_path: str,
    network_name: str,
    quick: bool,
    config_sha256: str | None = None,
    pareto: int = 0,
) -> res.NetworkResult:
    config = load_config(config_path)
    if config.sha256 not in _WORKER_SETUPS:  # tasks in one worker share the precomputes
        _WORKER_SETUPS.clear()
        _WORKER_SETUPS[config.sha256] = prepare(config)
    setup = _WORKER_SETUPS[config.sha256]
    if config_sha256 is not None and setup.config.sha256 != config_sha256:
        # the file was edited after the run started: never mix two configurations
        raise InputError(
            "the configuration file changed while lmopt optimise was running; the networks "
            "finished before the change are kept. Restore the file and run again with "
            "--resume, or start afresh with --overwrite",
            file=config_path,
        )
    net = next(n for n in setup.networks if n.name == network_name)
    return optimise_network(setup, net, quick=quick, pareto=pareto)


# ---------------------------------------------------------------------------
# A whole run
# ---------------------------------------------------------------------------


@dataclass
class RunSummary:
    config: str
    results_file: str
    networks: list[dict]
    skipped: list[str]

    @property
    def ok(self) -> bool:
        return all(n["status"] in ("converged", "budget") for n in self.networks)


def _versions() -> dict[str, str]:
    import h5py
    import nlopt
    import scipy

    return {
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "nlopt": getattr(nlopt, "__version__", "unknown"),
        "h5py": h5py.__version__,
    }


def results_path(config: Config, output_dir: Path) -> Path:
    return Path(output_dir) / f"{config.name}.h5"


def _record(r: res.NetworkResult) -> dict:
    return {
        "network": r.name,
        "expression": r.expression,
        "status": r.status,
        "message": r.message,
        "cost": r.best_cost,
        "cost_unit": r.cost_unit,
        "baseline_cost": r.baseline_cost,
        "improvement_pct": r.improvement_pct,
        "values": dict(zip(r.element_names, map(float, r.best_values), strict=True)),
        "units": dict(zip(r.element_names, r.units, strict=True)),
        "n_evaluations": r.n_evaluations,
        "wall_s": r.wall_s,
    }


def validate(configs: list[Path]) -> list[Setup]:
    """Load and check every configuration before anything runs (bad input: exit 2)."""
    setups = []
    for p in configs:
        setup = prepare(load_config(p))
        try:
            baseline_cost(setup)
            for net in setup.networks:
                plan = element_plan(setup.config, net)
                make_evaluator(setup, net).check(plan.start)
        except InputError as exc:  # e.g. feedthrough: name the config it came from
            raise exc.located(file=str(setup.config.path)) from None
        setups.append(setup)
    names = [s.config.name for s in setups]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        files = ", ".join(str(s.config.path) for s in setups if s.config.name in dup)
        raise InputError(
            f"several configurations ({files}) are named {sorted(dup)}: their results files "
            "would collide; give each a distinct top-level 'name'"
        )
    return setups


def check_results_file(
    setup: Setup, output_dir: Path, *, resume: bool, overwrite: bool
) -> set[str]:
    """Refuse to touch an existing results file unless resuming (same config) or overwriting.

    Returns the networks already complete when resuming (empty otherwise).
    """
    path = results_path(setup.config, output_dir)
    if not path.exists():
        return set()
    if not (resume or overwrite):
        raise InputError(
            "the results file already exists; pass --resume to finish it or --overwrite to "
            "replace it",
            file=str(path),
        )
    return res.open_for_resume(path, setup.config.sha256) if resume else set()


def run(
    setup: Setup,
    output_dir: Path,
    *,
    jobs: int = 1,
    quick: bool = False,
    resume: bool = False,
    overwrite: bool = False,
    log: Callable[[str], None] = lambda _m: None,
    pareto: tuple[str, int] | None = None,
) -> RunSummary:
    """Optimise every network of one configuration and write the results file.

    ``pareto = (network name, N)`` adds an N-point comfort/wear sweep for that network.
    """

    def sweep(name: str) -> int:
        return pareto[1] if pareto is not None and pareto[0] == name else 0

    config = setup.config
    path = results_path(config, output_dir)
    Path(output_dir).mkdir(parents=True, exist_ok=True)
    skipped = check_results_file(setup, output_dir, resume=resume, overwrite=overwrite)
    if path.exists() and resume:
        # a crash can leave the copy being written; only this process writes the file
        Path(str(path) + ".tmp").unlink(missing_ok=True)
    else:
        res.create_results_file(
            path,
            config_text=config.text,
            config_sha256=config.sha256,
            seed=config.optimisation.seed,
            command_line=shlex.join(sys.argv),
            versions=_versions(),
            overwrite=True,
        )
    todo = [n for n in setup.networks if n.name not in skipped]
    for name in sorted(skipped):
        log(f"{config.name} {name}: already complete in {path.name}, skipped")
    done: list[dict] = []

    def finish(r: res.NetworkResult) -> None:
        res.write_network(path, r)
        done.append(_record(r))
        imp = (
            ""
            if not np.isfinite(r.improvement_pct)
            else f" ({r.improvement_pct:+.2f}% vs baseline)"
        )
        log(
            f"{config.name} {r.name}: {r.status}, cost {r.best_cost:.6g} {r.cost_unit}{imp}, "
            f"{r.n_evaluations} evaluations, {r.wall_s:.1f} s"
        )

    if jobs <= 1 or len(todo) <= 1:
        for net in todo:
            log(f"{config.name} {net.name}: running")
            finish(optimise_network(setup, net, quick=quick, pareto=sweep(net.name)))
    else:
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")
        import multiprocessing as mp
        import signal

        # workers ignore Ctrl-C (it reaches the whole process group): the parent handles it
        # and ends them, so they neither print tracebacks nor finish their networks first
        with ProcessPoolExecutor(
            max_workers=jobs,
            mp_context=mp.get_context("spawn"),
            initializer=signal.signal,
            initargs=(signal.SIGINT, signal.SIG_IGN),
        ) as pool:
            pending = {}
            for net in todo:
                fut = pool.submit(
                    _worker, str(config.path), net.name, quick, config.sha256, sweep(net.name)
                )
                pending[fut] = net.name
                log(f"{config.name} {net.name}: queued")
            try:
                while pending:
                    finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        pending.pop(fut)
                        finish(fut.result())
            except BaseException:
                for fut in pending:
                    fut.cancel()
                for proc in list((getattr(pool, "_processes", None) or {}).values()):
                    proc.terminate()  # the results of running networks are not wanted
                pool.shutdown(wait=False, cancel_futures=True)
                raise
    order = {n.name: i for i, n in enumerate(setup.networks)}
    done.sort(key=lambda d: order[d["network"]])
    return RunSummary(str(config.path), str(path), done, sorted(skipped))
