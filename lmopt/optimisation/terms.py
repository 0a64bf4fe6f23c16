"""Cost terms and evaluators built from the configuration, per operating point."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from lmopt.config import Config, CostConfig
from lmopt.devices.networks import Network
from lmopt.errors import InputError
from lmopt.io.tables import frequency_psd_table, read_track_csv, signal_table, spatial_psd_table
from lmopt.model.setup import OperatingPoint, Setup
from lmopt.optimisation.costs import (
    CostTerm,
    DesignModel,
    H2Cost,
    PsdRmsCost,
    TimeCost,
    TrackRmsCost,
    TrackWearCost,
    WeightedCost,
)
from lmopt.optimisation.problem import (
    DesignEvaluator,
    OperatingPointsEvaluator,
    StabilityRequirement,
)

RESPONSE_F_HZ = np.logspace(-1, 2, 300)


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
        return spatial_psd_table(spec["file"])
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
    """The certified fast stability precompute of one export for one candidate at a time
    (None for small models: dense eigenvalues are cheaper there); see
    :func:`stability_precompute`."""
    return stability_precompute(setup, point) if point.model.n >= FAST_STABILITY_MIN_DOFS else None


def stability_precompute(setup: Setup, point: OperatingPoint):
    """The certified stability precompute of one export, any size: one candidate at a time
    above :data:`FAST_STABILITY_MIN_DOFS` (:func:`fast_stability`), and the shared line's
    verdict of a population's batches at every size
    (:meth:`lmopt.dynamics.stability.StabilityPrecompute.verdict_batch`).

    With the baseline as reference and the operating point's shared eigendecomposition
    (:func:`prepare_point`) when that is usable, else with its own default reference.
    """
    key = ("stability", point.name)
    if key not in setup.cache:
        from lmopt.dynamics.stability import StabilityPrecompute

        m = point.model
        sp = None
        basis = setup.cache.get(("basis", point.name))
        modes = basis.modes(setup.location.U) if basis is not None else None
        try:
            if modes is not None:
                sp = StabilityPrecompute(
                    m.M, m.C, m.K, setup.location, _engine(setup)["Y_ref"], modes=modes
                )
            if sp is None or not sp.available:
                sp = StabilityPrecompute(m.M, m.C, m.K, setup.location)
        except (ValueError, np.linalg.LinAlgError):
            if m.n >= FAST_STABILITY_MIN_DOFS:
                raise
            sp = None  # a small model keeps dense eigenvalues in batches too
        setup.cache[key] = sp
    return setup.cache[key]


def prepare_point(setup: Setup, point: OperatingPoint) -> None:
    """Every precompute of one operating point, once, from one eigendecomposition.

    One :class:`lmopt.dynamics.frequency.ModalBasis` of the point's model and the baseline
    reference (its shift chosen for all the point's frequency grids together) serves the
    frequency precompute of every cost, constraint and report term and the stability
    precompute; it is dropped afterwards (it holds about ``(2n)^2`` complex numbers).
    Networks only change the admittance, so nothing here is repeated per network.
    """
    key = ("prepared", point.name)
    opt = setup.config.optimisation
    if key in setup.cache or opt is None:
        return
    ccs = [*opt.costs, *(k.cost for k in opt.constraints), *opt.report]
    grids = [
        2j * np.pi * np.logspace(np.log10(c.params["f_min_hz"]),
                                 np.log10(c.params["f_max_hz"]), c.params["n_frequencies"])
        for c in ccs
        if c.type in ("psd_rms", "track_rms", "track_wear") and c.params.get("domain") != "time"
    ]  # fmt: skip
    eng = _engine(setup)
    basis = None
    if grids and eng["method"] in ("auto", "modal"):
        from lmopt.dynamics.frequency import ModalBasis

        m = point.model
        basis = ModalBasis.compute(
            m.M, m.C, m.K, setup.location.U, np.concatenate(grids), eng["Y_ref"]
        )
    setup.cache[("basis", point.name)] = basis
    try:
        for cc in ccs:
            engine = getattr(build_term(setup, point, cc), "engine", None)
            if engine is not None:
                engine.build(basis)
        stability_precompute(setup, point)
    finally:
        del setup.cache[("basis", point.name)]
    setup.cache[key] = True


PARALLEL_PREPARE_MIN_DOFS = 200
"""Models with at least this many DOFs prepare their operating points in parallel threads
(:func:`prepare_points`); below, one after the other (each takes milliseconds)."""


PARALLEL_PREPARE_THREADS = 4
"""Points prepared at once by default, even on fewer cores: three points on two cores
finish in about 1.5 eigendecompositions' time instead of two (each holds about 1 GB at
n = 2000 meanwhile)."""


def prepare_points(setup: Setup, threads: int | None = None) -> None:
    """:func:`prepare_point` of every operating point, up to ``threads`` at once.

    Each point's precompute is one eigendecomposition (LAPACK, which releases the GIL)
    and what is built from it, independent of the other points', so threads overlap
    them: at n = 2000 each takes about 40 s on one core. The results are those of
    one point after the other (``threads`` default: the CPU count, at least
    :data:`PARALLEL_PREPARE_THREADS`).
    """
    todo = [p for p in setup.points if ("prepared", p.name) not in setup.cache]
    n = min(len(todo), threads or max(os.cpu_count() or 1, PARALLEL_PREPARE_THREADS))
    if n <= 1 or setup.model.n < PARALLEL_PREPARE_MIN_DOFS:
        for point in todo:
            prepare_point(setup, point)
        return
    with ThreadPoolExecutor(n, thread_name_prefix="lmopt-prepare") as pool:
        list(pool.map(lambda point: prepare_point(setup, point), todo))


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
        f = frequency_grid(cc)
        spectra = {}
        for k, spec in p["inputs"].items():
            j = _input(setup, k, cc)
            if "constant" in spec:
                spectra[j] = np.full(f.size, spec["constant"])
            else:
                spectra[j] = frequency_psd_table(spec["table"], f"{cc.key}.inputs.{k}.table", f)
        return PsdRmsCost(
            dm, outs, spectra, f, quadrature=p.get("quadrature", "trapezoid_ln_f"), **_engine(setup)
        )
    if cc.type in ("track_rms", "track_wear"):
        tc = setup.config.track
        f = frequency_grid(cc)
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
            quadrature=p.get("quadrature", "trapezoid_ln_f"),
            **_engine(setup),
        )
    ((k, amp),) = p["inputs"].items()
    samples = None
    if p["signal"]["kind"] == "file":
        samples = signal_table(p["signal"]["path"], f"{cc.key}.signal.file")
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


def frequency_grid(cc: CostConfig) -> np.ndarray:
    """The cost term's frequency grid (Hz): ``log`` or ``linear`` spacing of
    ``n_frequencies`` points over ``[f_min_hz, f_max_hz]``, or the grid file's ``f_hz``
    column (strictly increasing, positive)."""
    p = cc.params
    if p.get("grid") == "file":
        path = p["grid_file"]
        key = f"{cc.key}.grid.file"
        try:
            f = np.loadtxt(path, delimiter=",", ndmin=2, comments="#")
        except ValueError:
            try:  # a header line such as "f_hz"
                f = np.loadtxt(path, delimiter=",", ndmin=2, comments="#", skiprows=1)
            except ValueError as exc:
                raise InputError(
                    f"cannot read a frequency grid: {exc}; expected one column f_hz (Hz)",
                    file=str(path),
                    key=key,
                ) from None
        except OSError as exc:
            raise InputError(f"cannot read: {exc}", file=str(path), key=key) from None
        f = f[:, 0]
        if f.size < 2 or not np.all(np.isfinite(f)) or np.any(f <= 0) or np.any(np.diff(f) <= 0):
            raise InputError(
                "expected at least two positive, strictly increasing frequencies (Hz)",
                file=str(path),
                key=key,
            )
        return f
    if p.get("grid") == "linear":
        return np.linspace(p["f_min_hz"], p["f_max_hz"], p["n_frequencies"])
    return np.logspace(np.log10(p["f_min_hz"]), np.log10(p["f_max_hz"]), p["n_frequencies"])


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
        prepare_point(setup, point)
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
            stability_precompute(setup, point),
        )
        points.append((point.name, point.weight, ev))
    reqs = [critical_speed_requirement(setup, network)] if constraints else []
    return OperatingPointsEvaluator(
        points, setup.config.aggregate, [r for r in reqs if r is not None]
    )


def critical_speed_requirement(setup: Setup, network: Network) -> StabilityRequirement | None:
    """Stable at ``stability.critical_speed_min`` on the speed-parametric model (None when
    not configured).

    Raises
    ------
    InputError
        The exports do not give a speed-parametric model (the hold-out check failed or
        fewer than three speeds) and none is at that speed.
    """
    v_min = setup.config.stability.critical_speed_min
    if v_min is None:
        return None
    key = ("critical_speed_model", v_min)
    if key not in setup.cache:
        from lmopt.optimisation.reports import speed_exports, speed_model

        exact = [p for p in speed_exports(setup) if p.speed_m_s == v_min]
        sm = speed_model(setup)
        if exact:
            m = exact[0].model
            M, C, K = m.M, m.C, m.K
        elif sm is not None and sm.ok:
            M, C, K = sm.matrices(v_min)
        else:
            why = "fewer than two exports give a speed" if sm is None else sm.describe()
            raise InputError(
                f"stability.critical_speed_min = {v_min:g} m/s needs a speed-parametric model "
                f"from the exports or an export at that speed; the exports are: {why}. Add "
                "exports (operating_points or stability.exports) at more speeds, or one at "
                f"{v_min:g} m/s",
                file=str(setup.config.path),
                key="stability.critical_speed_min",
            )
        fast = None
        if M.shape[0] >= FAST_STABILITY_MIN_DOFS:
            from lmopt.dynamics.stability import StabilityPrecompute

            fast = StabilityPrecompute(M, C, K, setup.location)
        setup.cache[key] = (M, C, K, fast)
    M, C, K, fast = setup.cache[key]
    return StabilityRequirement(f"stable at {v_min:g} m/s", M, C, K, setup.location, network, fast)


@dataclass(frozen=True)
class ElementPlan:
    """Which elements are free, their bounds, and where the search starts.

    ``start`` holds the fixed elements' values (given, or the network's defaults) and
    the free elements' start values: the configuration's ``start`` when it gives one
    (inside the bounds), else the geometric mean of the element's bounds, so a search
    never starts outside the bounds it searches.
    """

    start: np.ndarray  # full value vector: fixed values and start values in place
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
    given: dict[str, tuple[str, float]] = {}  # element -> (key, start value)
    for key, ov in layers:
        for nm, val in ov.start.items():
            if nm not in names:
                if key == "optimisation":
                    continue
                raise InputError(
                    f"network {network.name} has no element '{nm}'; elements: {names}",
                    file=str(config.path),
                    key=f"{key}.start",
                )
            given[nm] = (key, float(val))
    for i in np.flatnonzero(~fixed):
        nm = names[i]
        if nm not in given:
            start[i] = float(np.sqrt(lower[i] * upper[i]))
            continue
        key, val = given[nm]
        if not lower[i] <= val <= upper[i]:
            raise InputError(
                f"the start value {val:.6g} of {nm} ({network.name}) is outside its bounds "
                f"[{lower[i]:.6g}, {upper[i]:.6g}]; give a start inside the bounds",
                file=str(config.path),
                key=f"{key}.start.{nm}",
            )
        start[i] = val
    return ElementPlan(start, np.flatnonzero(~fixed), lower, upper)
