"""The optimisation section: stages, fixed elements and bounds, cost terms, constraints, reports."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from lmopt.config.context import Context
from lmopt.config.limits import (
    MAX_ELEMENT_VALUE,
    MAX_EVALUATIONS,
    MAX_FREQUENCIES,
    MAX_POPULATION,
    MAX_SEED,
    MAX_TIME_S,
    MAX_TIME_SAMPLES,
)
from lmopt.config.schema import (
    COST_TYPES,
    DEFAULT_GLOBAL,
    DEFAULT_LOCAL,
    GLOBAL_ALGORITHMS,
    LOCAL_ALGORITHMS,
    TIME_METRICS,
    ConstraintConfig,
    CostConfig,
    ElementOverrides,
    OptimisationConfig,
    StageConfig,
)
from lmopt.errors import did_you_mean, shown


def _overrides(ctx: Context, m: Mapping, key: str) -> ElementOverrides:
    fixed: dict[str, float | None] = {}
    raw = m.get("fixed")
    if isinstance(raw, list):
        fixed = {ctx.string(v, f"{key}.fixed[{i}]"): None for i, v in enumerate(raw)}
    elif raw is not None:
        fm = ctx.free_mapping(raw, f"{key}.fixed", "a list of element names or {element: value}")
        fixed = {
            k: ctx.number(v, f"{key}.fixed.{k}", positive=True, maximum=MAX_ELEMENT_VALUE)
            for k, v in fm.items()
        }
    braw = m.get("bounds")
    bm = ctx.free_mapping(braw, f"{key}.bounds", "{element_name: [lower, upper]}")
    bounds = {k: ctx.bounds(v, f"{key}.bounds.{k}") for k, v in bm.items()}
    sm = ctx.free_mapping(m.get("start"), f"{key}.start", "{element_name: value}")
    start = {
        k: ctx.number(v, f"{key}.start.{k}", positive=True, maximum=MAX_ELEMENT_VALUE)
        for k, v in sm.items()
    }
    return ElementOverrides(fixed=fixed, bounds=bounds, start=start)


def _stage(ctx: Context, value: Any, key: str, default: StageConfig, choices) -> StageConfig | None:
    if value is None:
        return default
    if value == "none" or value is False:
        return None
    allowed = {"algorithm", "max_evaluations", "max_time_s", "xtol_rel", "ftol_rel", "population"}
    m = ctx.mapping(value, key, allowed)
    algo = ctx.string(m.get("algorithm", default.algorithm), f"{key}.algorithm", choices)
    if algo == "none":
        return None
    return StageConfig(
        algorithm=algo,
        max_evaluations=ctx.integer(
            m.get("max_evaluations", default.max_evaluations),
            f"{key}.max_evaluations",
            minimum=1,
            maximum=MAX_EVALUATIONS,
        ),
        max_time_s=ctx.number(
            m.get("max_time_s", default.max_time_s),
            f"{key}.max_time_s",
            positive=True,
            maximum=MAX_TIME_S,
        ),
        xtol_rel=ctx.number(m.get("xtol_rel", default.xtol_rel), f"{key}.xtol_rel", positive=True),
        ftol_rel=ctx.number(m.get("ftol_rel", default.ftol_rel), f"{key}.ftol_rel", positive=True),
        population=ctx.integer(
            m.get("population", default.population), f"{key}.population", maximum=MAX_POPULATION
        ),
    )


def parse_optimisation(ctx: Context, value: Any, output_names: set[str]) -> OptimisationConfig:
    keys = {
        "cost",
        "global",
        "local",
        "seed",
        "fixed",
        "bounds",
        "start",
        "per_network",
        "constraints",
        "report",
        "frequency_method",
        "warm_start",
        "pareto_points",
    }
    m = ctx.mapping(value, "optimisation", keys, required={"cost"})
    warm = m.get("warm_start", True)
    if not isinstance(warm, bool):
        raise ctx.fail("optimisation.warm_start", f"expected true or false, got {shown(warm)}")
    raw_costs = ctx.count(
        m["cost"] if isinstance(m["cost"], list) else [m["cost"]], "optimisation.cost"
    )
    costs = [
        _cost(ctx, c, f"optimisation.cost[{i}]", output_names) for i, c in enumerate(raw_costs)
    ]
    if not costs:
        raise ctx.fail("optimisation.cost", "give at least one cost")
    if all(c.weight == 0.0 for c in costs):
        raise ctx.fail(
            "optimisation.cost",
            "every cost term has weight 0; give one a positive weight (a weight-0 term is "
            "only swept by optimisation.pareto_points)",
        )
    per = {}
    pn = m.get("per_network") or {}
    if not isinstance(pn, Mapping):
        raise ctx.fail("optimisation.per_network", "expected {network: {fixed, bounds, start}}")
    for net, spec in pn.items():
        key = f"optimisation.per_network.{net}"
        per[str(net)] = _overrides(ctx, ctx.mapping(spec, key, {"fixed", "bounds", "start"}), key)
    return OptimisationConfig(
        costs=costs,
        global_stage=_stage(
            ctx, m.get("global"), "optimisation.global", DEFAULT_GLOBAL, GLOBAL_ALGORITHMS
        ),
        local_stage=_stage(
            ctx, m.get("local"), "optimisation.local", DEFAULT_LOCAL, LOCAL_ALGORITHMS
        ),
        seed=ctx.integer(m.get("seed", 0), "optimisation.seed", maximum=MAX_SEED),
        common=_overrides(ctx, m, "optimisation"),
        per_network=per,
        constraints=_constraints(ctx, m.get("constraints"), output_names),
        report=_report(ctx, m.get("report"), output_names),
        pareto_points=ctx.integer(
            m.get("pareto_points", 0), "optimisation.pareto_points", minimum=0
        ),
        frequency_method=ctx.string(
            m.get("frequency_method", "auto"),
            "optimisation.frequency_method",
            ("auto", "modal", "schur", "direct"),
        ),
        warm_start=warm,
    )


def _report(ctx: Context, value: Any, output_names: set[str]) -> list[CostConfig]:
    """Cost terms evaluated for the baseline and each optimum, stored, not optimised."""
    if value is None:
        return []
    if not isinstance(value, list):
        raise ctx.fail("optimisation.report", "expected a list of cost terms")
    return [_cost(ctx, c, f"optimisation.report[{i}]", output_names) for i, c in enumerate(value)]


def _constraints(ctx: Context, value: Any, output_names: set[str]) -> list[ConstraintConfig]:
    if value is None:
        return []
    if not isinstance(value, list):
        raise ctx.fail("optimisation.constraints", "expected a list of {type, outputs, ..., max}")
    out = []
    for i, item in enumerate(value):
        key = f"optimisation.constraints[{i}]"
        if not isinstance(item, Mapping) or "max" not in item:
            raise ctx.fail(key, "a constraint is a cost term with 'max' (its upper limit)")
        limit = ctx.number(item["max"], f"{key}.max", positive=True)
        body = {k: v for k, v in item.items() if k != "max"}
        out.append(ConstraintConfig(_cost(ctx, body, key, output_names), limit))
    return out


def _cost(ctx: Context, value: Any, key: str, output_names: set[str]) -> CostConfig:
    if not isinstance(value, Mapping) or "type" not in value:
        raise ctx.fail(key, f"expected a mapping with 'type' (one of {list(COST_TYPES)})")
    ctype = ctx.string(value["type"], f"{key}.type", COST_TYPES)
    common = {"type", "weight", "outputs", "inputs"}
    extra = {
        "h2": set(),
        "psd_rms": {"f_min_hz", "f_max_hz", "n_frequencies", "grid", "quadrature"},
        "time": {"signal", "metric", "duration_s", "dt_s", "settling_band"},
        "track_rms": {"f_min_hz", "f_max_hz", "n_frequencies", "weighting", "domain", "dt_s"}
        | {"grid", "quadrature"},
        "track_wear": {"f_min_hz", "f_max_hz", "n_frequencies", "coefficients", "domain", "dt_s"}
        | {"grid", "quadrature"},
    }[ctype]
    track = ctype in ("track_rms", "track_wear")
    if track:
        common = common - {"inputs"}
    required = (
        {"outputs", "coefficients"}
        if ctype == "track_wear"
        else ({"outputs"} if track else {"outputs", "inputs"})
    )
    m = ctx.mapping(value, key, common | extra, required=required)
    outs = ctx.string_list(m["outputs"], f"{key}.outputs")
    for o in outs:
        if o not in output_names:
            hint = did_you_mean(o, sorted(output_names))
            raise ctx.fail(
                f"{key}.outputs",
                f"'{o}' is not a declared output{hint}; expected one of {sorted(output_names)} "
                "(the names under 'outputs')",
            )
    params: dict[str, Any] = {"outputs": outs}
    if track:
        if ctype == "track_wear":
            co = m["coefficients"]
            if not isinstance(co, list) or len(co) != len(outs):
                raise ctx.fail(
                    f"{key}.coefficients",
                    f"expected one coefficient (N) per output ({len(outs)}), e.g. 2 f11 and "
                    "2 f22 for longitudinal and lateral creepages",
                )
            params["coefficients"] = [
                ctx.number(c, f"{key}.coefficients[{j}]", minimum=0.0) for j, c in enumerate(co)
            ]
        params["weighting"] = ctx.string(
            m.get("weighting", "none"), f"{key}.weighting", ("none", "wd")
        )
        params["domain"] = ctx.string(
            m.get("domain", "frequency"), f"{key}.domain", ("frequency", "time")
        )
        params.update(_band(ctx, m, key, f_max_default=30.0))
        params["dt_s"] = ctx.number(m.get("dt_s", 0.002), f"{key}.dt_s", positive=True)
        weight = ctx.number(m.get("weight", 1.0), f"{key}.weight", minimum=0.0)
        return CostConfig(type=ctype, weight=weight, params=params, key=key)
    inputs = m["inputs"]
    if isinstance(inputs, str):
        inputs = {inputs: 1.0}
    if not isinstance(inputs, Mapping) or not inputs:
        raise ctx.fail(f"{key}.inputs", "expected {input_name: intensity or spectrum}")
    if ctype == "h2":
        params["inputs"] = {
            str(k): ctx.number(v, f"{key}.inputs.{k}", positive=True) for k, v in inputs.items()
        }
    elif ctype == "psd_rms":
        params["inputs"] = {
            str(k): _spectrum(ctx, v, f"{key}.inputs.{k}") for k, v in inputs.items()
        }
        params.update(_band(ctx, m, key, f_max_default=100.0))
    else:
        if len(inputs) != 1:
            raise ctx.fail(f"{key}.inputs", "a time cost takes one input: {input_name: amplitude}")
        ((iname, amp),) = inputs.items()
        params["inputs"] = {str(iname): ctx.number(amp, f"{key}.inputs.{iname}")}
        params["signal"] = _signal(ctx, m.get("signal", "step"), f"{key}.signal")
        params["metric"] = ctx.string(m.get("metric", "rms"), f"{key}.metric", TIME_METRICS)
        params["duration_s"] = ctx.number(
            m.get("duration_s", 10.0), f"{key}.duration_s", positive=True
        )
        params["dt_s"] = ctx.number(m.get("dt_s", 0.005), f"{key}.dt_s", positive=True)
        steps = params["duration_s"] / params["dt_s"]
        if steps > MAX_TIME_SAMPLES:
            raise ctx.fail(
                f"{key}.duration_s",
                f"duration_s / dt_s = {steps:.3g} time steps is beyond the limit "
                f"{MAX_TIME_SAMPLES} (the README lists limits); shorten the duration or "
                "lengthen dt_s",
            )
        params["settling_band"] = ctx.number(
            m.get("settling_band", 0.02), f"{key}.settling_band", positive=True
        )
    weight = ctx.number(m.get("weight", 1.0), f"{key}.weight", minimum=0.0)
    return CostConfig(type=ctype, weight=weight, params=params, key=key)


GRIDS = ("log", "linear")
QUADRATURES = ("trapezoid_ln_f", "trapezoid_f")


def _band(ctx: Context, m: Mapping, key: str, *, f_max_default: float) -> dict[str, Any]:
    """A frequency-domain term's band: f_min_hz, f_max_hz (Hz), n_frequencies and its grid."""
    band = {
        "f_min_hz": ctx.number(m.get("f_min_hz", 0.1), f"{key}.f_min_hz", positive=True),
        "f_max_hz": ctx.number(m.get("f_max_hz", f_max_default), f"{key}.f_max_hz", positive=True),
    }
    if band["f_max_hz"] <= band["f_min_hz"]:
        raise ctx.fail(f"{key}.f_max_hz", "f_max_hz must exceed f_min_hz")
    band["n_frequencies"] = ctx.integer(
        m.get("n_frequencies", 1000),
        f"{key}.n_frequencies",
        minimum=16,
        maximum=MAX_FREQUENCIES,
    )
    band.update(_grid(ctx, m, key))
    return band


def _grid(ctx: Context, m: Mapping, key: str) -> dict[str, Any]:
    """``grid``: ``log`` (default) | ``linear`` spacing of ``n_frequencies`` points from
    ``f_min_hz`` to ``f_max_hz``, or ``{file: grid.csv}`` (one column ``f_hz``, increasing);
    ``quadrature``: ``trapezoid_ln_f`` (default) | ``trapezoid_f``."""
    grid = m.get("grid", "log")
    if isinstance(grid, Mapping):
        g = ctx.mapping(grid, f"{key}.grid", {"file"}, required={"file"})
        out: dict[str, Any] = {"grid": "file", "grid_file": ctx.path(g["file"], f"{key}.grid.file")}
    else:
        out = {"grid": ctx.string(grid, f"{key}.grid", GRIDS)}
    out["quadrature"] = ctx.string(
        m.get("quadrature", "trapezoid_ln_f"), f"{key}.quadrature", QUADRATURES
    )
    return out


def _spectrum(ctx: Context, value: Any, key: str) -> dict[str, Any]:
    """A one-sided input PSD: a constant (units^2/Hz) or a table file (f_hz, psd)."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return {"constant": ctx.number(value, key, positive=True)}
    m = ctx.mapping(value, key, {"constant", "table"})
    if ("constant" in m) == ("table" in m):
        raise ctx.fail(key, "give one of 'constant' (units^2/Hz) or 'table' (CSV: f_hz, psd)")
    if "constant" in m:
        return {"constant": ctx.number(m["constant"], f"{key}.constant", positive=True)}
    return {"table": ctx.path(m["table"], f"{key}.table")}


def _signal(ctx: Context, value: Any, key: str) -> dict[str, Any]:
    if value == "step":
        return {"kind": "step"}
    m = ctx.mapping(value, key, {"step", "harmonic", "file"})
    if len(m) != 1:
        raise ctx.fail(key, "give one of step, harmonic: {f_hz}, file: path (CSV t_s, u)")
    ((kind, spec),) = m.items()
    if kind == "step":
        return {"kind": "step"}
    if kind == "harmonic":
        hm = ctx.mapping(spec, f"{key}.harmonic", {"f_hz", "phase_rad"}, required={"f_hz"})
        return {
            "kind": "harmonic",
            "f_hz": ctx.number(hm["f_hz"], f"{key}.harmonic.f_hz", positive=True),
            "phase_rad": ctx.number(hm.get("phase_rad", 0.0), f"{key}.harmonic.phase_rad"),
        }
    return {"kind": "file", "path": ctx.path(spec, f"{key}.file")}
