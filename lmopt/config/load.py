"""The top level of a configuration: model, location, networks, outputs, points, track, curving.

Every key is checked: an unknown key is rejected naming it and the nearest
valid key; a wrong type or value names the file, the key path (e.g.
``optimisation.global.max_evaluations``) and what was expected. Relative
paths resolve from the folder of the config file. The result is a tree of
frozen dataclasses that the driver turns into models, locations and networks.

Numbers follow YAML 1.2: ``2.55e5`` is a float (PyYAML's YAML 1.1 default
would read it as a string).

See ``configs/two_mass.yaml`` for an annotated example of every section.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lmopt.config.context import Context, join_key
from lmopt.config.cost_keys import cost_keys
from lmopt.config.groups import GroupConfig, check_exclusive, parse_groups
from lmopt.config.limits import MAX_DOFS, MAX_ELEMENT_VALUE, check_nesting
from lmopt.config.names import check_file_name, check_name
from lmopt.config.nonlinear import NonlinearConfig, parse_nonlinear
from lmopt.config.optimisation import parse_optimisation
from lmopt.config.schema import (
    AGGREGATES,
    SPECTRA,
    BaselineConfig,
    CurvingConfig,
    LocationConfig,
    MatrixSource,
    ModelConfig,
    NetworkRef,
    OperatingPointConfig,
    OptimisationConfig,
    OutputConfig,
    StabilityConfig,
    TrackConfig,
)
from lmopt.config.yaml import read_yaml
from lmopt.errors import InputError, shown


@dataclass(frozen=True)
class Config:
    """A validated configuration (:func:`lmopt.load_config` or :meth:`from_dict`)."""

    path: Path
    text: str
    sha256: str
    name: str
    model: ModelConfig
    location: LocationConfig
    networks: list[NetworkRef]
    network_paths: list[Path]
    inputs: list[str | int] | None
    outputs: list[OutputConfig]
    baseline: BaselineConfig
    stability: StabilityConfig
    optimisation: OptimisationConfig | None
    operating_points: list[OperatingPointConfig] = field(default_factory=list)
    aggregate: str = "max"
    track: TrackConfig | None = None
    curving: CurvingConfig | None = None
    nonlinear: NonlinearConfig | None = None  # lmopt.config.nonlinear
    # lmopt.config.groups: several device groups; then ``location`` is the first group's
    # and ``networks`` is empty (each group has its own)
    groups: tuple[GroupConfig, ...] = ()

    @classmethod
    def from_dict(
        cls, data: Mapping[str, Any], base_dir: str | Path = ".", name: str = "config"
    ) -> Config:
        """Validate a configuration given as a mapping (what the YAML file would hold).

        Parameters
        ----------
        data:
            The configuration's top-level mapping, e.g. ``{"model": {...},
            "location": {...}, "networks": ["L1", "L4"], ...}``.
        base_dir:
            The folder relative paths resolve from (as a config file's folder).
        name:
            The default results name (a file's stem otherwise).

        Raises
        ------
        InputError
            As :func:`lmopt.load_config`; messages name ``<base_dir>/<name>.yaml``.
        """
        import yaml

        check_nesting(data, file=str(Path(base_dir).resolve() / f"{name}.yaml"))
        try:
            text = yaml.safe_dump(dict(data), sort_keys=False)
        except (ValueError, yaml.YAMLError) as exc:  # e.g. an integer of 5,000 digits
            raise InputError(
                f"cannot be written as YAML ({' '.join(str(exc).split())[:200]}); expected "
                "plain configuration data (mappings, lists, strings, numbers)",
                file=str(Path(base_dir).resolve() / f"{name}.yaml"),
            ) from None
        return config_from_mapping(dict(data), text, Path(base_dir).resolve() / f"{name}.yaml")


def shipped_networks_dir() -> Path:
    """The ``networks/`` folder shipped with lmopt (source checkout or installed data)."""
    import sys

    here = Path(__file__).resolve().parents[2] / "networks"
    if here.is_dir():
        return here
    return Path(sys.prefix) / "share" / "lmopt" / "networks"


def load_config(path: str | Path) -> Config:
    """Read and validate a configuration file.

    Raises
    ------
    InputError
        For malformed YAML (with the line), unknown keys (with the nearest
        valid key), and wrong types or values (with the key path).
    """
    path = Path(path)
    data, text = read_yaml(path)
    return config_from_mapping(data, text, path)


def config_from_mapping(data: Any, text: str, path: Path) -> Config:
    """Validate already-parsed configuration ``data`` (the YAML's top-level mapping).

    ``text`` is the configuration's text (stored in results files and hashed
    for ``--resume``); ``path`` names it in messages, and relative paths in it
    resolve from ``path``'s folder.
    """
    path = Path(path)
    ctx = Context(path)
    top = ctx.mapping(
        data,
        "",
        {
            "name",
            "model",
            "location",
            "networks",
            "network_paths",
            "inputs",
            "outputs",
            "baseline",
            "stability",
            "optimisation",
            "operating_points",
            "aggregate",
            "track",
            "curving",
            "nonlinear",
            "groups",
        },
        required={"model", "groups"}
        if isinstance(data, Mapping) and "groups" in data
        else {"model", "location", "networks"},
    )
    name = check_file_name(
        ctx.string(top.get("name", path.stem), "name"), file=str(path), key="name"
    )
    model = _model(ctx, top["model"])
    groups: tuple[GroupConfig, ...] = ()
    if "groups" in top:
        check_exclusive(ctx, top)
        groups = parse_groups(
            ctx,
            top["groups"],
            lambda v, key: _location(ctx, v, model, key),
            lambda v, key: _networks(ctx, v, key),
            lambda v, key: _baseline(ctx, v, key),
        )
        location, networks = groups[0].location, []
    else:
        location = _location(ctx, top["location"], model)
        networks = _networks(ctx, top["networks"])
    raw_paths = top.get("network_paths") or []
    if isinstance(raw_paths, str):
        raw_paths = [raw_paths]
    if not isinstance(raw_paths, list):
        raise ctx.fail("network_paths", f"expected a list of folders, got {shown(raw_paths)}")
    paths = [ctx.path(p, f"network_paths[{i}]") for i, p in enumerate(raw_paths)]
    for i, p in enumerate(paths):
        if not p.is_dir():
            raise ctx.fail(
                f"network_paths[{i}]", f"'{p}' is not a folder; expected a folder of network files"
            )
    paths.append(path.parent / "networks")
    paths.append(shipped_networks_dir())
    inputs = None
    if "inputs" in top:
        raw = top["inputs"]
        if not isinstance(raw, list) or not raw:
            raise ctx.fail("inputs", "expected a list of input names or 1-based indices")
        inputs = []
        for i, v in enumerate(raw):
            if isinstance(v, int) and not isinstance(v, bool):
                inputs.append(ctx.integer(v, f"inputs[{i}]", minimum=1))
            else:
                inputs.append(ctx.string(v, f"inputs[{i}]"))
    outputs = _outputs(ctx, top.get("outputs", []))
    baseline = _baseline(ctx, top.get("baseline"))
    stab = ctx.mapping(
        top.get("stability"),
        "stability",
        {
            "min_decay_rate",
            "min_damping_ratio",
            "exports",
            "critical_speed_min",
            "rigid_body_poles",
        },
    )
    cs_min = stab.get("critical_speed_min")
    stability = StabilityConfig(
        min_decay_rate=ctx.number(stab.get("min_decay_rate", 0.0), "stability.min_decay_rate"),
        min_damping_ratio=ctx.number(
            stab.get("min_damping_ratio", 0.0), "stability.min_damping_ratio", minimum=0.0
        ),
        rigid_body_poles=ctx.integer(
            stab.get("rigid_body_poles", 0), "stability.rigid_body_poles", maximum=2 * MAX_DOFS
        ),
        exports=tuple(_stability_exports(ctx, top, model, stab.get("exports"))),
        critical_speed_min=None
        if cs_min is None
        else ctx.number(cs_min, "stability.critical_speed_min", positive=True),
    )
    opt = None
    if top.get("optimisation") is not None:
        opt = parse_optimisation(ctx, top["optimisation"], {o.name for o in outputs})
    track = _track(ctx, top["track"]) if top.get("track") is not None else None
    points = _operating_points(ctx, top, model)
    if track is not None and any(p.speed_m_s is None for p in points):
        raise ctx.fail(
            "operating_points",
            "a track input needs the vehicle speed: give 'speed_m_s' for every operating point",
        )
    sections = {"track": track, "curving": top.get("curving")}
    for c in [] if opt is None else opt.costs + [k.cost for k in opt.constraints] + opt.report:
        for needed in cost_keys(c.type).sections:
            if sections[needed] is None:
                raise ctx.fail(needed, f"a '{c.type}' cost needs a '{needed}' section")
    return Config(
        path=path,
        text=text,
        sha256=hashlib.sha256(text.encode("utf-8")).hexdigest(),
        name=name,
        model=model,
        location=location,
        networks=networks,
        network_paths=paths,
        inputs=inputs,
        outputs=outputs,
        baseline=baseline,
        stability=stability,
        optimisation=opt,
        operating_points=points,
        aggregate=ctx.string(top.get("aggregate", "max"), "aggregate", AGGREGATES),
        track=track,
        curving=_curving(ctx, top["curving"]) if top.get("curving") is not None else None,
        nonlinear=parse_nonlinear(ctx, top["nonlinear"])
        if top.get("nonlinear") is not None
        else None,
        groups=groups,
    )


def _curving(ctx: Context, value: Any) -> CurvingConfig:
    keys = {"radius_m", "unbalanced_acceleration", "forces", "outputs", "tgamma"}
    m = ctx.mapping(value, "curving", keys, required={"radius_m", "forces", "outputs"})
    raw = m["outputs"]
    if not isinstance(raw, list) or not raw:
        raise ctx.fail("curving.outputs", "expected a list of {name, rows, row, curve_terms}")
    terms, plain = {}, []
    for i, item in enumerate(raw):
        key = f"curving.outputs[{i}]"
        if not isinstance(item, Mapping):
            raise ctx.fail(key, "expected {name, rows, row, curve_terms, unit}")
        if "curve_terms" in item:
            terms[str(item.get("name"))] = ctx.string(item["curve_terms"], f"{key}.curve_terms")
        plain.append(
            {**{k: v for k, v in item.items() if k != "curve_terms"}, "kind": "combination"}
        )
    outs = _outputs(ctx, plain, key="curving.outputs")
    tg = ctx.mapping(m.get("tgamma"), "curving.tgamma", {"outputs", "coefficients"})
    if tg and "outputs" not in tg:  # T-gamma is read from its outputs: name them at load
        raise ctx.fail(
            "curving.tgamma.outputs",
            "missing required key 'outputs': the curving outputs T-gamma sums, e.g. "
            "[gamma_x1, gamma_y1], one coefficient (N) each under 'coefficients'",
        )
    tg_out = ctx.string_list(tg["outputs"], "curving.tgamma.outputs") if tg else []
    tg_co = tg.get("coefficients", []) if tg else []
    if tg and (not isinstance(tg_co, list) or len(tg_co) != len(tg_out)):
        raise ctx.fail("curving.tgamma.coefficients", "expected one coefficient (N) per output")
    for o in tg_out:
        if o not in {x.name for x in outs}:
            raise ctx.fail("curving.tgamma.outputs", f"'{o}' is not one of the curving outputs")
    return CurvingConfig(
        radius_m=ctx.number(m["radius_m"], "curving.radius_m", positive=True),
        unbalanced_acceleration=ctx.number(
            m.get("unbalanced_acceleration", 0.0), "curving.unbalanced_acceleration"
        ),
        forces=ctx.string(m["forces"], "curving.forces"),
        outputs=outs,
        curve_terms=terms,
        tgamma_outputs=tg_out,
        tgamma_coefficients=[
            ctx.number(c, f"curving.tgamma.coefficients[{j}]", minimum=0.0)
            for j, c in enumerate(tg_co)
        ],
    )


def _operating_points(ctx: Context, top: Mapping, model: ModelConfig) -> list[OperatingPointConfig]:
    """Each operating point is ``model`` with the keys it overrides (file, M, C, K, B)."""
    raw = top.get("operating_points")
    if raw is None:
        return [OperatingPointConfig(model.name, model, None, 1.0)]
    if not isinstance(raw, list) or not raw:
        raise ctx.fail("operating_points", "expected a list of {name, file, speed_m_s, weight}")
    ctx.count(raw, "operating_points")
    points, seen = [], set()
    for i, item in enumerate(raw):
        key = f"operating_points[{i}]"
        m = ctx.mapping(
            item, key, {"name", "file", "M", "C", "K", "B", "speed_m_s", "weight"}, {"name"}
        )
        name = ctx.string(m["name"], f"{key}.name")
        check_name(name, "operating point", file=str(ctx.file), key=f"{key}.name")
        if name in seen:
            raise ctx.fail(f"{key}.name", f"operating point '{name}' is named twice")
        seen.add(name)
        merged = dict(top["model"])
        merged.update({k: v for k, v in m.items() if k in {"file", "M", "C", "K", "B"}})
        merged["name"] = name
        mc = _model(ctx, merged, key)
        speed = (
            ctx.number(m["speed_m_s"], f"{key}.speed_m_s", positive=True)
            if ("speed_m_s" in m)
            else None
        )
        weight = ctx.number(m.get("weight", 1.0), f"{key}.weight", positive=True)
        points.append(OperatingPointConfig(name, mc, speed, weight))
    return points


def _stability_exports(
    ctx: Context, top: Mapping, model: ModelConfig, raw: Any
) -> list[OperatingPointConfig]:
    """``stability.exports``: ``{name, file, M, C, K, B, speed_m_s}`` each, speed required."""
    if raw is None:
        return []
    if not isinstance(raw, list) or not raw:
        raise ctx.fail("stability.exports", "expected a list of {name, file, speed_m_s}")
    out, seen = [], set()
    for i, item in enumerate(raw):
        key = f"stability.exports[{i}]"
        m = ctx.mapping(
            item, key, {"name", "file", "M", "C", "K", "B", "speed_m_s"}, {"name", "speed_m_s"}
        )
        name = ctx.string(m["name"], f"{key}.name")
        if name in seen:
            raise ctx.fail(f"{key}.name", f"stability export '{name}' is named twice")
        seen.add(name)
        merged = dict(top["model"])
        merged.update({k: v for k, v in m.items() if k in {"file", "M", "C", "K", "B"}})
        merged["name"] = name
        speed = ctx.number(m["speed_m_s"], f"{key}.speed_m_s", positive=True)
        out.append(OperatingPointConfig(name, _model(ctx, merged, key), speed, 0.0))
    return out


def _track(ctx: Context, value: Any) -> TrackConfig:
    keys = {"inputs", "velocity_inputs", "positions_m", "spectrum", "geometry"}
    m = ctx.mapping(value, "track", keys, required={"inputs", "positions_m"})
    inputs = ctx.string_list(m["inputs"], "track.inputs")
    pos = m["positions_m"]
    if not isinstance(pos, list) or len(pos) != len(inputs):
        raise ctx.fail(
            "track.positions_m", f"expected one position (m) per track input ({len(inputs)})"
        )
    positions = [ctx.number(p, f"track.positions_m[{i}]", minimum=0.0) for i, p in enumerate(pos)]
    vel = None
    if m.get("velocity_inputs") is not None:
        vel = ctx.string_list(m["velocity_inputs"], "track.velocity_inputs")
        if len(vel) != len(inputs):
            raise ctx.fail("track.velocity_inputs", "expected one velocity input per wheelset")
    spectrum = None
    if m.get("spectrum") is not None:
        sm = ctx.mapping(
            m["spectrum"],
            "track.spectrum",
            {"type", "level", "class", "A", "cutoff", "file"},
            {"type"},
        )
        st = ctx.string(sm["type"], "track.spectrum.type", SPECTRA)
        spectrum = {"type": st}
        if st == "erri_b176":
            spectrum["level"] = ctx.string(
                sm.get("level", "low"), "track.spectrum.level", ("low", "high")
            )
        elif st == "fra":
            spectrum["class"] = ctx.integer(sm.get("class"), "track.spectrum.class", minimum=1)
            if spectrum["class"] > 6:
                raise ctx.fail("track.spectrum.class", "FRA track classes are 1 to 6")
        elif st == "power_law":
            spectrum["A"] = ctx.number(sm.get("A"), "track.spectrum.A", positive=True)
            spectrum["cutoff"] = ctx.number(
                sm.get("cutoff"), "track.spectrum.cutoff", positive=True
            )
        else:
            spectrum["file"] = ctx.path(sm.get("file"), "track.spectrum.file")
    geometry = ctx.path(m["geometry"], "track.geometry") if m.get("geometry") else None
    if spectrum is None and geometry is None:
        raise ctx.fail("track", "give a 'spectrum' (frequency domain) or a 'geometry' file")
    return TrackConfig(inputs, vel, positions, spectrum, geometry)


def _source(ctx: Context, value: Any, key: str, default_file: Path | None) -> MatrixSource:
    if isinstance(value, str):
        if default_file is None:
            # a bare string is a file of its own
            return MatrixSource(ctx.path(value, key), None, key)
        return MatrixSource(default_file, value, key)
    m = ctx.mapping(value, key, {"file", "variable"})
    file = ctx.path(m["file"], join_key(key, "file")) if "file" in m else default_file
    if file is None:
        raise ctx.fail(key, "no 'file' given here and no model.file to default to")
    var = ctx.string(m["variable"], join_key(key, "variable")) if "variable" in m else None
    return MatrixSource(file, var, key)


def _model(ctx: Context, value: Any, prefix: str = "model") -> ModelConfig:
    keys = {"name", "file", "M", "C", "K", "B", "dof_names", "input_names", "mass_matrix"}
    m = ctx.mapping(value, prefix, keys, required={"M", "C", "K", "B"})
    default = ctx.path(m["file"], f"{prefix}.file") if "file" in m else None
    src = {k: _source(ctx, m[k], f"{prefix}.{k}", default) for k in ("M", "C", "K", "B")}
    names: dict[str, MatrixSource | list[str] | None] = {}
    for k in ("dof_names", "input_names"):
        v = m.get(k)
        if v is None:
            names[k] = None
        elif isinstance(v, list):
            names[k] = ctx.string_list(v, f"model.{k}")
        else:
            names[k] = _source(ctx, v, f"model.{k}", default)
    return ModelConfig(
        name=ctx.string(m.get("name", "model"), "model.name"),
        dof_names=names["dof_names"],
        input_names=names["input_names"],
        file=default,
        mass_matrix=ctx.string(
            m.get("mass_matrix", "symmetric"), f"{prefix}.mass_matrix", ("symmetric", "general")
        ),
        **src,
    )


def _location(
    ctx: Context, value: Any, model: ModelConfig, prefix: str = "location"
) -> LocationConfig:
    keys = {"V", "Lm", "devices", "device_names", "decomposition", "rank_tol"}
    m = ctx.mapping(value, prefix, keys)
    given = [k for k in ("V", "Lm", "devices") if k in m]
    if len(given) != 1:
        raise ctx.fail(
            prefix,
            "give exactly one of 'V' (n x m, a column per device), 'Lm' (n x n) or 'devices' "
            f"(DOF names and coefficients); got {given or 'none'}",
        )
    kind = given[0]
    default = model.M.file if model.M.variable is not None else None
    names = (
        ctx.string_list(m["device_names"], f"{prefix}.device_names")
        if "device_names" in m
        else None
    )
    for i, dname in enumerate(names or []):
        check_name(dname, "device", file=str(ctx.file), key=f"{prefix}.device_names[{i}]")
    if kind == "devices":
        raw = m["devices"]
        if not isinstance(raw, list) or not raw:
            raise ctx.fail(
                f"{prefix}.devices", "expected a list of {name, dofs: {dof: coefficient}}"
            )
        devices = []
        for i, d in enumerate(raw):
            key = f"{prefix}.devices[{i}]"
            dm = ctx.mapping(d, key, {"name", "dofs"}, required={"dofs"})
            terms = ctx.free_mapping(dm["dofs"], f"{key}.dofs", "{dof_name: coefficient}")
            if not terms:
                raise ctx.fail(f"{key}.dofs", "a device needs at least one DOF and coefficient")
            coeffs = {str(k): ctx.number(v, f"{key}.dofs.{k}") for k, v in terms.items()}
            dname = ctx.string(dm.get("name", f"device{i + 1}"), f"{key}.name")
            check_name(dname, "device", file=str(ctx.file), key=f"{key}.name")
            devices.append((dname, coeffs))
        return LocationConfig(kind="devices", devices=devices)
    source = _source(ctx, m[kind], f"{prefix}.{kind}", default)
    return LocationConfig(
        kind=kind,
        source=source,
        decomposition=ctx.string(
            m.get("decomposition", "eig"), f"{prefix}.decomposition", ("eig", "svd")
        ),
        rank_tol=ctx.number(m.get("rank_tol", 1e-9), f"{prefix}.rank_tol", positive=True),
        device_names=names,
    )


def _networks(ctx: Context, value: Any, prefix: str = "networks") -> list[NetworkRef]:
    """Names, files, inline definitions and at most one ``{enumerate: {...}}`` item.

    ``networks: {enumerate: {...}}`` alone is the one-item list.
    """
    from lmopt.devices.enumeration import enumeration_spec

    if isinstance(value, str) or (isinstance(value, Mapping) and set(value) == {"enumerate"}):
        value = [value]
    if not isinstance(value, list) or not value:
        raise ctx.fail(
            prefix,
            "expected a list of network names, files, definitions and {enumerate: {...}}",
        )
    ctx.count(value, prefix)
    refs = []
    for i, v in enumerate(value):
        key = f"{prefix}[{i}]"
        if isinstance(v, Mapping) and "enumerate" in v:
            if set(v) != {"enumerate"}:
                raise ctx.fail(key, "an {enumerate: {...}} item takes no other key")
            if any(r.enumerate is not None for r in refs):
                raise ctx.fail(key, "give at most one {enumerate: {...}} item")
            spec = enumeration_spec(v["enumerate"], file=str(ctx.file), key=f"{key}.enumerate")
            refs.append(NetworkRef(enumerate=spec, key=key))
        elif isinstance(v, Mapping):
            refs.append(NetworkRef(inline=v, key=key))
        elif isinstance(v, str) and v.endswith((".yaml", ".yml")):
            refs.append(NetworkRef(file=ctx.path(v, key), key=key))
        else:
            refs.append(NetworkRef(name=ctx.string(v, key), key=key))
    return refs


def _outputs(ctx: Context, value: Any, key: str = "outputs") -> list[OutputConfig]:
    from lmopt.dynamics.statespace import OUTPUT_KINDS

    prefix = key
    if not isinstance(value, list):
        raise ctx.fail(prefix, "expected a list of {name, kind, dofs | device}")
    ctx.count(value, prefix)
    outs, seen = [], set()
    for i, v in enumerate(value):
        key = f"{prefix}[{i}]"
        m = ctx.mapping(
            v,
            key,
            {"name", "kind", "dofs", "device", "rows", "row", "row_names", "unit"},
            required={"name", "kind"},
        )
        name = ctx.string(m["name"], f"{key}.name")
        check_name(name, "output", file=str(ctx.file), key=f"{key}.name")
        if name in seen:
            raise ctx.fail(f"{key}.name", f"output name '{name}' is used twice")
        seen.add(name)
        kind = ctx.string(m["kind"], f"{key}.kind", tuple(OUTPUT_KINDS))
        if kind.startswith("device_"):
            if "device" not in m:
                raise ctx.fail(f"{key}.device", "a device output needs 'device' (name or index)")
            dev = m["device"]
            if isinstance(dev, int) and not isinstance(dev, bool):
                dev = ctx.integer(dev, f"{key}.device", minimum=1)
            else:
                dev = ctx.string(dev, f"{key}.device")
            outs.append(OutputConfig(name, kind, device=dev))
        elif kind == "combination":
            rows = ctx.mapping(m.get("rows"), f"{key}.rows", {"displacement", "velocity", "input"})
            if not rows:
                raise ctx.fail(
                    f"{key}.rows",
                    "a combination output needs 'rows: {displacement: var, velocity: var, "
                    "input: var}' (matrices in each operating point's model file)",
                )
            if "row" not in m:
                raise ctx.fail(f"{key}.row", "give 'row': a 1-based row number or a row name")
            row = m["row"]
            row = (
                ctx.integer(row, f"{key}.row", minimum=1)
                if isinstance(row, int) and not isinstance(row, bool)
                else ctx.string(row, f"{key}.row")
            )
            outs.append(
                OutputConfig(
                    name,
                    kind,
                    rows={k: ctx.string(v, f"{key}.rows.{k}") for k, v in rows.items()},
                    row=row,
                    row_names=ctx.string(m["row_names"], f"{key}.row_names")
                    if "row_names" in m
                    else None,
                    unit=str(m.get("unit", "-")),
                )
            )
        else:
            if "dofs" not in m:
                raise ctx.fail(f"{key}.dofs", "a DOF output needs 'dofs: {dof_name: coefficient}'")
            dm = m["dofs"]
            if isinstance(dm, str):
                dm = {dm: 1.0}
            if not isinstance(dm, Mapping) or not dm:
                raise ctx.fail(f"{key}.dofs", "expected {dof_name: coefficient}")
            coeffs = {str(k): ctx.number(c, f"{key}.dofs.{k}") for k, c in dm.items()}
            outs.append(OutputConfig(name, kind, dofs=coeffs))
    return outs


def _baseline(ctx: Context, value: Any, prefix: str = "baseline") -> BaselineConfig:
    if value is None:
        return BaselineConfig()
    if isinstance(value, str):
        return BaselineConfig(network=value)
    m = ctx.mapping(value, prefix, {"network", "values"}, required={"network"})
    vals = ctx.free_mapping(m.get("values"), f"{prefix}.values", "{element_name: value}")
    return BaselineConfig(
        network=ctx.string(m["network"], f"{prefix}.network"),
        values={
            k: ctx.number(v, f"{prefix}.values.{k}", positive=True, maximum=MAX_ELEMENT_VALUE)
            for k, v in vals.items()
        },
    )
