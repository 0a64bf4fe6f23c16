"""What each cost type accepts in a configuration: its keys and their validation.

Every cost term of ``optimisation.cost``, ``optimisation.constraints`` and
``optimisation.report`` is a mapping with ``type``, ``weight`` (default 1) and
``outputs`` (declared output names), plus the keys of its type. A cost type
declares those keys once, as a :class:`CostKeys`, in its own module
(:mod:`lmopt.optimisation.cost_terms`), which registers it here with
:func:`register_cost_keys`; :mod:`lmopt.config.optimisation` asks
:func:`cost_keys` for the type a term names. The registry lives in the config
layer so that the config imports nothing above it: the cost modules, above,
fill it when :mod:`lmopt.optimisation.cost_terms` is imported (``import lmopt``
does that).

The readers below are the pieces several types share: a frequency band and its
grid, input spectra, a time signal and a mapping of inputs.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from lmopt.config.context import Context
from lmopt.config.limits import MAX_FREQUENCIES

CostParser = Callable[[Context, Mapping, str, list[str]], dict[str, Any]]
"""``parse(ctx, m, key, outputs)``: the validated parameters of a term beyond ``outputs``
(``m`` its mapping, keys already checked; ``key`` its key path; ``outputs`` its output
names), raising ``ctx.fail(...)`` on a bad value."""


@dataclass(frozen=True)
class CostKeys:
    """One cost type's configuration: the keys it takes beyond ``type``, ``weight`` and
    ``outputs``, those it requires, its parser, and the configuration sections it needs
    (e.g. ``("track",)``)."""

    name: str
    keys: frozenset[str]
    required: frozenset[str]
    parse: CostParser
    sections: tuple[str, ...] = ()


_COST_KEYS: dict[str, CostKeys] = {}


def register_cost_keys(spec: CostKeys) -> CostKeys:
    """Make ``spec.name`` a valid cost ``type`` (a name registered twice is an error)."""
    if spec.name in _COST_KEYS and _COST_KEYS[spec.name] is not spec:
        raise ValueError(f"cost type {spec.name!r} is registered twice")
    _COST_KEYS[spec.name] = spec
    return spec


def cost_type_names() -> tuple[str, ...]:
    """The registered cost types, sorted."""
    return tuple(sorted(_COST_KEYS))


def cost_keys(name: str) -> CostKeys:
    """The configuration of cost type ``name`` (KeyError when not registered)."""
    return _COST_KEYS[name]


GRIDS = ("log", "linear")
QUADRATURES = ("trapezoid_ln_f", "trapezoid_f")
BAND_KEYS = frozenset({"f_min_hz", "f_max_hz", "n_frequencies", "grid", "quadrature"})


def band(ctx: Context, m: Mapping, key: str, *, f_max_default: float) -> dict[str, Any]:
    """A frequency-domain term's band: f_min_hz, f_max_hz (Hz), n_frequencies and its grid."""
    out = {
        "f_min_hz": ctx.number(m.get("f_min_hz", 0.1), f"{key}.f_min_hz", positive=True),
        "f_max_hz": ctx.number(m.get("f_max_hz", f_max_default), f"{key}.f_max_hz", positive=True),
    }
    if out["f_max_hz"] <= out["f_min_hz"]:
        raise ctx.fail(f"{key}.f_max_hz", "f_max_hz must exceed f_min_hz")
    out["n_frequencies"] = ctx.integer(
        m.get("n_frequencies", 1000),
        f"{key}.n_frequencies",
        minimum=16,
        maximum=MAX_FREQUENCIES,
    )
    out.update(grid(ctx, m, key))
    return out


def grid(ctx: Context, m: Mapping, key: str) -> dict[str, Any]:
    """``grid``: ``log`` (default) | ``linear`` spacing of ``n_frequencies`` points from
    ``f_min_hz`` to ``f_max_hz``, or ``{file: grid.csv}`` (one column ``f_hz``, increasing);
    ``quadrature``: ``trapezoid_ln_f`` (default) | ``trapezoid_f``."""
    g = m.get("grid", "log")
    if isinstance(g, Mapping):
        gm = ctx.mapping(g, f"{key}.grid", {"file"}, required={"file"})
        path = ctx.path(gm["file"], f"{key}.grid.file")
        out: dict[str, Any] = {"grid": "file", "grid_file": path}
    else:
        out = {"grid": ctx.string(g, f"{key}.grid", GRIDS)}
    out["quadrature"] = ctx.string(
        m.get("quadrature", "trapezoid_ln_f"), f"{key}.quadrature", QUADRATURES
    )
    return out


def input_mapping(ctx: Context, m: Mapping, key: str) -> Mapping:
    """``inputs``: ``{input_name: value}`` (a bare name is ``{name: 1.0}``), not empty."""
    inputs = m["inputs"]
    if isinstance(inputs, str):
        inputs = {inputs: 1.0}
    if not isinstance(inputs, Mapping) or not inputs:
        raise ctx.fail(f"{key}.inputs", "expected {input_name: intensity or spectrum}")
    return inputs


def spectrum(ctx: Context, value: Any, key: str) -> dict[str, Any]:
    """A one-sided input PSD: a constant (units^2/Hz) or a table file (f_hz, psd)."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return {"constant": ctx.number(value, key, positive=True)}
    m = ctx.mapping(value, key, {"constant", "table"})
    if ("constant" in m) == ("table" in m):
        raise ctx.fail(key, "give one of 'constant' (units^2/Hz) or 'table' (CSV: f_hz, psd)")
    if "constant" in m:
        return {"constant": ctx.number(m["constant"], f"{key}.constant", positive=True)}
    return {"table": ctx.path(m["table"], f"{key}.table")}


def signal(ctx: Context, value: Any, key: str) -> dict[str, Any]:
    """A time input: ``step``, ``{harmonic: {f_hz, phase_rad}}`` or ``{file: path}``."""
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
