"""The optimisation section: stages, fixed elements and bounds, cost terms, constraints, reports."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from lmopt.config.context import Context
from lmopt.config.cost_keys import cost_keys, cost_type_names
from lmopt.config.limits import (
    MAX_ELEMENT_VALUE,
    MAX_EVALUATIONS,
    MAX_POPULATION,
    MAX_SEED,
    MAX_TIME_S,
)
from lmopt.config.schema import (
    DEFAULT_GLOBAL,
    DEFAULT_LOCAL,
    GLOBAL_ALGORITHMS,
    LOCAL_ALGORITHMS,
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
    """One cost term: ``type`` (a registered cost type, :mod:`lmopt.config.cost_keys`),
    ``weight``, ``outputs`` and the keys of its type."""
    types = cost_type_names()
    if not isinstance(value, Mapping) or "type" not in value:
        raise ctx.fail(key, f"expected a mapping with 'type' (one of {list(types)})")
    spec = cost_keys(ctx.string(value["type"], f"{key}.type", types))
    m = ctx.mapping(
        value, key, {"type", "weight", "outputs"} | spec.keys, required={"outputs"} | spec.required
    )
    outs = ctx.string_list(m["outputs"], f"{key}.outputs")
    for o in outs:
        if o not in output_names:
            hint = did_you_mean(o, sorted(output_names))
            raise ctx.fail(
                f"{key}.outputs",
                f"'{o}' is not a declared output{hint}; expected one of {sorted(output_names)} "
                "(the names under 'outputs')",
            )
    params: dict[str, Any] = {"outputs": outs, **spec.parse(ctx, m, key, outs)}
    weight = ctx.number(m.get("weight", 1.0), f"{key}.weight", minimum=0.0)
    return CostConfig(type=spec.name, weight=weight, params=params, key=key)
