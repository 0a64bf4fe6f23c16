"""The YAML configuration: read, validate, resolve paths. Nothing is loaded here.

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
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from lmopt.errors import InputError, did_you_mean

# ---------------------------------------------------------------------------
# YAML reading
# ---------------------------------------------------------------------------


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats (``1e5``, ``2.55e5``)."""


_FLOAT_12 = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)?
    |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)
_Loader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:float"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))
# integers still win where they match (resolvers are tried in order: int was added first)


def read_yaml(path: Path, *, what: str = "configuration") -> Any:
    """Parse a YAML file, turning every problem into an InputError with the line number."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"this is a folder; expected a {what} file (YAML)", file=str(path))
    if not path.is_file():
        raise InputError(f"{what} file not found", file=str(path))
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the {what} file: {exc}", file=str(path)) from None
    try:
        return yaml.load(text, Loader=_Loader), text
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(f"malformed YAML{where}: {problem}", file=str(path)) from None


# ---------------------------------------------------------------------------
# Small validation toolkit
# ---------------------------------------------------------------------------


class _Ctx:
    """Where we are: the file and the key path, for error messages."""

    def __init__(self, file: Path):
        self.file = file

    def fail(self, key: str, msg: str) -> InputError:
        return InputError(msg, file=str(self.file), key=key)

    def mapping(self, value: Any, key: str, allowed: set[str], required: set[str] = frozenset()):
        if value is None:
            value = {}
        if not isinstance(value, Mapping):
            raise self.fail(key, f"expected a mapping with keys {sorted(allowed)}, got {value!r}")
        for k in value:
            if k not in allowed:
                hint = did_you_mean(str(k), sorted(allowed), cutoff=0.5)
                raise self.fail(
                    _join(key, str(k)), f"unknown key '{k}'{hint}; valid keys: {sorted(allowed)}"
                )
        for k in required:
            if k not in value:
                raise self.fail(_join(key, k), f"missing required key '{k}'")
        return value

    def free_mapping(self, value: Any, key: str, expected: str) -> Mapping:
        """A mapping whose keys are user names (DOFs, elements): ``{}`` for None."""
        if value is None:
            return {}
        if not isinstance(value, Mapping):
            raise self.fail(key, f"expected {expected}, got {value!r}")
        return value

    def number(
        self, value: Any, key: str, *, positive: bool = False, minimum: float | None = None
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(key, f"expected a number, got {value!r}")
        v = float(value)
        if not math.isfinite(v):
            raise self.fail(key, f"expected a finite number, got {value!r}")
        if positive and v <= 0:
            raise self.fail(key, f"expected a positive number, got {value!r}")
        if minimum is not None and v < minimum:
            raise self.fail(key, f"expected a number >= {minimum:g}, got {value!r}")
        return v

    def integer(self, value: Any, key: str, *, minimum: int = 0) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.fail(key, f"expected a whole number >= {minimum}, got {value!r}")
        return int(value)

    def string(self, value: Any, key: str, choices: tuple[str, ...] | None = None) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"expected a non-empty string, got {value!r}")
        if choices is not None and value not in choices:
            hint = did_you_mean(value, choices)
            raise self.fail(key, f"'{value}' is not one of {list(choices)}{hint}")
        return value

    def path(self, value: Any, key: str) -> Path:
        s = self.string(value, key)
        p = Path(s).expanduser()
        return p if p.is_absolute() else (self.file.parent / p)

    def string_list(self, value: Any, key: str) -> list[str]:
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list) or not value:
            raise self.fail(key, f"expected a list of names, got {value!r}")
        return [self.string(v, f"{key}[{i}]") for i, v in enumerate(value)]

    def bounds(self, value: Any, key: str) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) != 2:
            raise self.fail(key, f"expected [lower, upper], got {value!r}")
        lo = self.number(value[0], key, positive=True)
        hi = self.number(value[1], key, positive=True)
        if not lo < hi:
            raise self.fail(key, f"bounds [{lo:g}, {hi:g}] are empty: need 0 < lower < upper")
        return lo, hi


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


# ---------------------------------------------------------------------------
# The configuration tree
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class MatrixSource:
    """Where one array lives: a file and (for .mat/.npz) a variable; ``key`` for messages."""

    file: Path
    variable: str | None
    key: str


@dataclass(frozen=True)
class ModelConfig:
    """The exported base model (no device in it)."""

    name: str
    M: MatrixSource
    C: MatrixSource
    K: MatrixSource
    B: MatrixSource
    dof_names: MatrixSource | list[str] | None = None
    input_names: MatrixSource | list[str] | None = None
    file: Path | None = None  # the default file: where exported output rows are read


@dataclass(frozen=True)
class LocationConfig:
    """One of: ``V`` (source), ``Lm`` (source + decomposition), ``devices``."""

    kind: str
    source: MatrixSource | None = None
    decomposition: str = "eig"
    rank_tol: float = 1e-9
    device_names: list[str] | None = None
    devices: list[tuple[str, dict[str, float]]] = field(default_factory=list)


@dataclass(frozen=True)
class OutputConfig:
    """An output. ``combination`` outputs take row ``row`` of exported matrices
    ``rows`` (keys displacement, velocity, input: variable names in each
    operating point's model file); ``row`` may be a name from ``row_names``."""

    name: str
    kind: str
    dofs: dict[str, float] | None = None
    device: str | int | None = None
    rows: dict[str, str] | None = None
    row: int | str | None = None
    row_names: str | None = None
    unit: str = ""


@dataclass(frozen=True)
class NetworkRef:
    """A network named (looked up in the search path), given as a file, or inline."""

    name: str | None = None
    file: Path | None = None
    inline: Mapping | None = None
    key: str = "networks"


@dataclass(frozen=True)
class BaselineConfig:
    network: str | None = None
    values: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class StabilityConfig:
    """A design is stable when every physical pole p has ``-Re p >= min_decay_rate`` (1/s)
    and damping ratio ``>= min_damping_ratio``."""

    min_decay_rate: float = 0.0
    min_damping_ratio: float = 0.0


@dataclass(frozen=True)
class CostConfig:
    """One cost term: ``type`` is h2, psd_rms or time; ``params`` its validated keys."""

    type: str
    weight: float
    params: dict[str, Any]
    key: str


@dataclass(frozen=True)
class StageConfig:
    algorithm: str
    max_evaluations: int
    max_time_s: float
    xtol_rel: float = 1e-6
    ftol_rel: float = 1e-9
    population: int = 0


@dataclass(frozen=True)
class ElementOverrides:
    """Per-network (or all-network) element settings: fixed values and bounds."""

    fixed: dict[str, float | None] = field(default_factory=dict)  # None: fix at default
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)


@dataclass(frozen=True)
class ConstraintConfig:
    """A cost term that must not exceed ``max`` (in its unit) at any operating point."""

    cost: CostConfig
    max: float


@dataclass(frozen=True)
class OperatingPointConfig:
    """One export of the model (a speed, a load case, a linearisation state)."""

    name: str
    model: ModelConfig
    speed_m_s: float | None
    weight: float


@dataclass(frozen=True)
class TrackConfig:
    """Lateral track alignment reaching each wheelset, delayed by position / speed.

    ``inputs`` are the columns of B that carry each wheelset's alignment
    displacement (m); ``velocity_inputs`` optionally those carrying its
    rate (m/s). ``positions_m`` is each wheelset's distance behind the first.
    ``spectrum`` is the spatial alignment PSD (m^2/(rad/m)); ``geometry`` a
    CSV of distance_m, alignment_m for time-domain costs.
    """

    inputs: list[str]
    velocity_inputs: list[str] | None
    positions_m: list[float]
    spectrum: dict[str, Any] | None
    geometry: Path | None


@dataclass(frozen=True)
class CurvingConfig:
    """Steady curving on radius ``radius_m`` with unbalanced lateral acceleration
    ``unbalanced_acceleration`` (m/s^2): a static solve with the network's static
    stiffness, ``(K0 + k0 Lm) x = F [1/R, a]`` (``forces``: an n x 2 variable in each
    export), reported through ``outputs`` (exported rows on x plus ``curve_terms``
    rows on [1/R, a]) and, optionally, T-gamma = sum c_o y_o^2."""

    radius_m: float
    unbalanced_acceleration: float
    forces: str
    outputs: list[OutputConfig]
    curve_terms: dict[str, str]
    tgamma_outputs: list[str]
    tgamma_coefficients: list[float]


@dataclass(frozen=True)
class OptimisationConfig:
    costs: list[CostConfig]
    global_stage: StageConfig | None
    local_stage: StageConfig | None
    seed: int
    common: ElementOverrides
    per_network: dict[str, ElementOverrides]
    constraints: list[ConstraintConfig] = field(default_factory=list)
    report: list[CostConfig] = field(default_factory=list)
    frequency_method: str = "auto"


@dataclass(frozen=True)
class Config:
    """A validated configuration file."""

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


GLOBAL_ALGORITHMS = (
    "GN_DIRECT_L",
    "GN_DIRECT",
    "GN_CRS2_LM",
    "GN_ISRES",
    "GN_ESCH",
    "GN_MLSL_LDS",
    "scipy.differential_evolution",
    "none",
)
LOCAL_ALGORITHMS = (
    "LN_BOBYQA",
    "LN_SBPLX",
    "LN_COBYLA",
    "LN_NELDERMEAD",
    "LN_PRAXIS",
    "scipy.minimize.Nelder-Mead",
    "scipy.minimize.Powell",
    "scipy.minimize.L-BFGS-B",
    "none",
)
COST_TYPES = ("h2", "psd_rms", "time", "track_rms", "track_wear")
AGGREGATES = ("max", "weighted_mean")
SPECTRA = ("erri_b176", "fra", "power_law", "table")
TIME_METRICS = ("rms", "peak", "settling_time")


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
    ctx = _Ctx(path)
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
        },
        required={"model", "location", "networks"},
    )
    name = ctx.string(top.get("name", path.stem), "name")
    model = _model(ctx, top["model"])
    location = _location(ctx, top["location"], model)
    networks = _networks(ctx, top["networks"])
    raw_paths = top.get("network_paths") or []
    if isinstance(raw_paths, str):
        raw_paths = [raw_paths]
    if not isinstance(raw_paths, list):
        raise ctx.fail("network_paths", f"expected a list of folders, got {raw_paths!r}")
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
    stab = ctx.mapping(top.get("stability"), "stability", {"min_decay_rate", "min_damping_ratio"})
    stability = StabilityConfig(
        min_decay_rate=ctx.number(stab.get("min_decay_rate", 0.0), "stability.min_decay_rate"),
        min_damping_ratio=ctx.number(
            stab.get("min_damping_ratio", 0.0), "stability.min_damping_ratio", minimum=0.0
        ),
    )
    opt = None
    if top.get("optimisation") is not None:
        opt = _optimisation(ctx, top["optimisation"], {o.name for o in outputs})
    track = _track(ctx, top["track"]) if top.get("track") is not None else None
    points = _operating_points(ctx, top, model)
    if track is not None and any(p.speed_m_s is None for p in points):
        raise ctx.fail(
            "operating_points",
            "a track input needs the vehicle speed: give 'speed_m_s' for every operating point",
        )
    uses_track = opt is not None and any(
        c.type in ("track_rms", "track_wear")
        for c in opt.costs + [k.cost for k in opt.constraints] + opt.report
    )
    if uses_track and track is None:
        raise ctx.fail("track", "a 'track_rms' or 'track_wear' cost needs a 'track' section")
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
    )


def _curving(ctx: _Ctx, value: Any) -> CurvingConfig:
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


def _operating_points(ctx: _Ctx, top: Mapping, model: ModelConfig) -> list[OperatingPointConfig]:
    """Each operating point is ``model`` with the keys it overrides (file, M, C, K, B)."""
    raw = top.get("operating_points")
    if raw is None:
        return [OperatingPointConfig(model.name, model, None, 1.0)]
    if not isinstance(raw, list) or not raw:
        raise ctx.fail("operating_points", "expected a list of {name, file, speed_m_s, weight}")
    points, seen = [], set()
    for i, item in enumerate(raw):
        key = f"operating_points[{i}]"
        m = ctx.mapping(
            item, key, {"name", "file", "M", "C", "K", "B", "speed_m_s", "weight"}, {"name"}
        )
        name = ctx.string(m["name"], f"{key}.name")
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


def _track(ctx: _Ctx, value: Any) -> TrackConfig:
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


def _source(ctx: _Ctx, value: Any, key: str, default_file: Path | None) -> MatrixSource:
    if isinstance(value, str):
        if default_file is None:
            # a bare string is a file of its own
            return MatrixSource(ctx.path(value, key), None, key)
        return MatrixSource(default_file, value, key)
    m = ctx.mapping(value, key, {"file", "variable"})
    file = ctx.path(m["file"], _join(key, "file")) if "file" in m else default_file
    if file is None:
        raise ctx.fail(key, "no 'file' given here and no model.file to default to")
    var = ctx.string(m["variable"], _join(key, "variable")) if "variable" in m else None
    return MatrixSource(file, var, key)


def _model(ctx: _Ctx, value: Any, prefix: str = "model") -> ModelConfig:
    keys = {"name", "file", "M", "C", "K", "B", "dof_names", "input_names"}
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
        **src,
    )


def _location(ctx: _Ctx, value: Any, model: ModelConfig) -> LocationConfig:
    keys = {"V", "Lm", "devices", "device_names", "decomposition", "rank_tol"}
    m = ctx.mapping(value, "location", keys)
    given = [k for k in ("V", "Lm", "devices") if k in m]
    if len(given) != 1:
        raise ctx.fail(
            "location",
            "give exactly one of 'V' (n x m, a column per device), 'Lm' (n x n) or 'devices' "
            f"(DOF names and coefficients); got {given or 'none'}",
        )
    kind = given[0]
    default = model.M.file if model.M.variable is not None else None
    names = (
        ctx.string_list(m["device_names"], "location.device_names") if "device_names" in m else None
    )
    if kind == "devices":
        raw = m["devices"]
        if not isinstance(raw, list) or not raw:
            raise ctx.fail(
                "location.devices", "expected a list of {name, dofs: {dof: coefficient}}"
            )
        devices = []
        for i, d in enumerate(raw):
            key = f"location.devices[{i}]"
            dm = ctx.mapping(d, key, {"name", "dofs"}, required={"dofs"})
            terms = ctx.free_mapping(dm["dofs"], f"{key}.dofs", "{dof_name: coefficient}")
            if not terms:
                raise ctx.fail(f"{key}.dofs", "a device needs at least one DOF and coefficient")
            coeffs = {str(k): ctx.number(v, f"{key}.dofs.{k}") for k, v in terms.items()}
            devices.append((ctx.string(dm.get("name", f"device{i + 1}"), f"{key}.name"), coeffs))
        return LocationConfig(kind="devices", devices=devices)
    source = _source(ctx, m[kind], f"location.{kind}", default)
    return LocationConfig(
        kind=kind,
        source=source,
        decomposition=ctx.string(
            m.get("decomposition", "eig"), "location.decomposition", ("eig", "svd")
        ),
        rank_tol=ctx.number(m.get("rank_tol", 1e-9), "location.rank_tol", positive=True),
        device_names=names,
    )


def _networks(ctx: _Ctx, value: Any) -> list[NetworkRef]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise ctx.fail("networks", "expected a list of network names, files or definitions")
    refs = []
    for i, v in enumerate(value):
        key = f"networks[{i}]"
        if isinstance(v, Mapping):
            refs.append(NetworkRef(inline=v, key=key))
        elif isinstance(v, str) and v.endswith((".yaml", ".yml")):
            refs.append(NetworkRef(file=ctx.path(v, key), key=key))
        else:
            refs.append(NetworkRef(name=ctx.string(v, key), key=key))
    return refs


def _outputs(ctx: _Ctx, value: Any, key: str = "outputs") -> list[OutputConfig]:
    from lmopt.dynamics.statespace import OUTPUT_KINDS

    prefix = key
    if not isinstance(value, list):
        raise ctx.fail(prefix, "expected a list of {name, kind, dofs | device}")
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


def _baseline(ctx: _Ctx, value: Any) -> BaselineConfig:
    if value is None:
        return BaselineConfig()
    if isinstance(value, str):
        return BaselineConfig(network=value)
    m = ctx.mapping(value, "baseline", {"network", "values"}, required={"network"})
    vals = ctx.free_mapping(m.get("values"), "baseline.values", "{element_name: value}")
    return BaselineConfig(
        network=ctx.string(m["network"], "baseline.network"),
        values={k: ctx.number(v, f"baseline.values.{k}", positive=True) for k, v in vals.items()},
    )


def _overrides(ctx: _Ctx, m: Mapping, key: str) -> ElementOverrides:
    fixed: dict[str, float | None] = {}
    raw = m.get("fixed")
    if isinstance(raw, list):
        fixed = {ctx.string(v, f"{key}.fixed[{i}]"): None for i, v in enumerate(raw)}
    elif raw is not None:
        fm = ctx.free_mapping(raw, f"{key}.fixed", "a list of element names or {element: value}")
        fixed = {k: ctx.number(v, f"{key}.fixed.{k}", positive=True) for k, v in fm.items()}
    braw = m.get("bounds")
    bm = ctx.free_mapping(braw, f"{key}.bounds", "{element_name: [lower, upper]}")
    bounds = {k: ctx.bounds(v, f"{key}.bounds.{k}") for k, v in bm.items()}
    return ElementOverrides(fixed=fixed, bounds=bounds)


def _stage(ctx: _Ctx, value: Any, key: str, default: StageConfig, choices) -> StageConfig | None:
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
            m.get("max_evaluations", default.max_evaluations), f"{key}.max_evaluations", minimum=1
        ),
        max_time_s=ctx.number(
            m.get("max_time_s", default.max_time_s), f"{key}.max_time_s", positive=True
        ),
        xtol_rel=ctx.number(m.get("xtol_rel", default.xtol_rel), f"{key}.xtol_rel", positive=True),
        ftol_rel=ctx.number(m.get("ftol_rel", default.ftol_rel), f"{key}.ftol_rel", positive=True),
        population=ctx.integer(m.get("population", default.population), f"{key}.population"),
    )


DEFAULT_GLOBAL = StageConfig("GN_DIRECT_L", max_evaluations=1500, max_time_s=60.0)
DEFAULT_LOCAL = StageConfig("LN_BOBYQA", max_evaluations=800, max_time_s=30.0)


def _optimisation(ctx: _Ctx, value: Any, output_names: set[str]) -> OptimisationConfig:
    keys = {
        "cost",
        "global",
        "local",
        "seed",
        "fixed",
        "bounds",
        "per_network",
        "constraints",
        "report",
        "frequency_method",
    }
    m = ctx.mapping(value, "optimisation", keys, required={"cost"})
    raw_costs = m["cost"] if isinstance(m["cost"], list) else [m["cost"]]
    costs = [
        _cost(ctx, c, f"optimisation.cost[{i}]", output_names) for i, c in enumerate(raw_costs)
    ]
    if not costs:
        raise ctx.fail("optimisation.cost", "give at least one cost")
    per = {}
    pn = m.get("per_network") or {}
    if not isinstance(pn, Mapping):
        raise ctx.fail("optimisation.per_network", "expected {network: {fixed, bounds}}")
    for net, spec in pn.items():
        key = f"optimisation.per_network.{net}"
        per[str(net)] = _overrides(ctx, ctx.mapping(spec, key, {"fixed", "bounds"}), key)
    return OptimisationConfig(
        costs=costs,
        global_stage=_stage(
            ctx, m.get("global"), "optimisation.global", DEFAULT_GLOBAL, GLOBAL_ALGORITHMS
        ),
        local_stage=_stage(
            ctx, m.get("local"), "optimisation.local", DEFAULT_LOCAL, LOCAL_ALGORITHMS
        ),
        seed=ctx.integer(m.get("seed", 0), "optimisation.seed"),
        common=_overrides(ctx, m, "optimisation"),
        per_network=per,
        constraints=_constraints(ctx, m.get("constraints"), output_names),
        report=_report(ctx, m.get("report"), output_names),
        frequency_method=ctx.string(
            m.get("frequency_method", "auto"),
            "optimisation.frequency_method",
            ("auto", "modal", "schur", "direct"),
        ),
    )


def _report(ctx: _Ctx, value: Any, output_names: set[str]) -> list[CostConfig]:
    """Cost terms evaluated for the baseline and each optimum, stored, not optimised."""
    if value is None:
        return []
    if not isinstance(value, list):
        raise ctx.fail("optimisation.report", "expected a list of cost terms")
    return [_cost(ctx, c, f"optimisation.report[{i}]", output_names) for i, c in enumerate(value)]


def _constraints(ctx: _Ctx, value: Any, output_names: set[str]) -> list[ConstraintConfig]:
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


def _cost(ctx: _Ctx, value: Any, key: str, output_names: set[str]) -> CostConfig:
    if not isinstance(value, Mapping) or "type" not in value:
        raise ctx.fail(key, f"expected a mapping with 'type' (one of {list(COST_TYPES)})")
    ctype = ctx.string(value["type"], f"{key}.type", COST_TYPES)
    common = {"type", "weight", "outputs", "inputs"}
    extra = {
        "h2": set(),
        "psd_rms": {"f_min_hz", "f_max_hz", "n_frequencies"},
        "time": {"signal", "metric", "duration_s", "dt_s", "settling_band"},
        "track_rms": {"f_min_hz", "f_max_hz", "n_frequencies", "weighting", "domain", "dt_s"},
        "track_wear": {"f_min_hz", "f_max_hz", "n_frequencies", "coefficients", "domain", "dt_s"},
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
        params["f_min_hz"] = ctx.number(m.get("f_min_hz", 0.1), f"{key}.f_min_hz", positive=True)
        params["f_max_hz"] = ctx.number(m.get("f_max_hz", 30.0), f"{key}.f_max_hz", positive=True)
        if params["f_max_hz"] <= params["f_min_hz"]:
            raise ctx.fail(f"{key}.f_max_hz", "f_max_hz must exceed f_min_hz")
        params["n_frequencies"] = ctx.integer(
            m.get("n_frequencies", 1000), f"{key}.n_frequencies", minimum=16
        )
        params["dt_s"] = ctx.number(m.get("dt_s", 0.002), f"{key}.dt_s", positive=True)
        weight = ctx.number(m.get("weight", 1.0), f"{key}.weight", positive=True)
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
        params["f_min_hz"] = ctx.number(m.get("f_min_hz", 0.1), f"{key}.f_min_hz", positive=True)
        params["f_max_hz"] = ctx.number(m.get("f_max_hz", 100.0), f"{key}.f_max_hz", positive=True)
        if params["f_max_hz"] <= params["f_min_hz"]:
            raise ctx.fail(f"{key}.f_max_hz", "f_max_hz must exceed f_min_hz")
        params["n_frequencies"] = ctx.integer(
            m.get("n_frequencies", 1000), f"{key}.n_frequencies", minimum=16
        )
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
        params["settling_band"] = ctx.number(
            m.get("settling_band", 0.02), f"{key}.settling_band", positive=True
        )
    weight = ctx.number(m.get("weight", 1.0), f"{key}.weight", positive=True)
    return CostConfig(type=ctype, weight=weight, params=params, key=key)


def _spectrum(ctx: _Ctx, value: Any, key: str) -> dict[str, Any]:
    """A one-sided input PSD: a constant (units^2/Hz) or a table file (f_hz, psd)."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return {"constant": ctx.number(value, key, positive=True)}
    m = ctx.mapping(value, key, {"constant", "table"})
    if ("constant" in m) == ("table" in m):
        raise ctx.fail(key, "give one of 'constant' (units^2/Hz) or 'table' (CSV: f_hz, psd)")
    if "constant" in m:
        return {"constant": ctx.number(m["constant"], f"{key}.constant", positive=True)}
    return {"table": ctx.path(m["table"], f"{key}.table")}


def _signal(ctx: _Ctx, value: Any, key: str) -> dict[str, Any]:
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
