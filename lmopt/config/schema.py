"""The validated configuration as frozen dataclasses, and the names it accepts."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from lmopt.config.nonlinear import NonlinearConfig
    from lmopt.devices.enumeration import EnumerationSpec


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
    mass_matrix: str = "symmetric"  # or "general": M need only be non-singular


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
    """A network named (looked up in the search path), given as a file, or inline; or the
    networks of an ``{enumerate: {...}}`` item
    (:class:`lmopt.devices.enumeration.EnumerationSpec`)."""

    name: str | None = None
    file: Path | None = None
    inline: Mapping | None = None
    key: str = "networks"
    enumerate: EnumerationSpec | None = None  # ``{enumerate: {...}}``: many networks


@dataclass(frozen=True)
class BaselineConfig:
    network: str | None = None
    values: dict[str, float] = field(default_factory=dict)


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
class StabilityConfig:
    """A design is stable when every physical pole p is in the open left half-plane
    (``Re p < 0``), has ``-Re p >= min_decay_rate`` (1/s) and damping ratio
    ``>= min_damping_ratio``, at every operating point; ``rigid_body_poles`` poles at
    the origin (a free rigid-body motion the model legitimately has) are left out.

    ``exports``: further exports used only for stability and the critical speed (no
    cost there; the baseline may be unstable at them). ``critical_speed_min`` (m/s):
    every candidate must be stable (``max Re p < 0``) at that speed on the
    speed-parametric model (:mod:`lmopt.model.speed_fit`); with the exports' margins
    falling monotonically with speed this is "critical speed >= critical_speed_min".
    """

    min_decay_rate: float = 0.0
    min_damping_ratio: float = 0.0
    exports: tuple[OperatingPointConfig, ...] = ()
    critical_speed_min: float | None = None
    rigid_body_poles: int = 0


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
    warm_start: bool = True  # start each search from the optima of the networks it contains
    # Pareto sweep of every network between the two cost terms: number of weights (0: none)
    pareto_points: int = 0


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

        from lmopt.config.load import config_from_mapping

        text = yaml.safe_dump(dict(data), sort_keys=False)
        return config_from_mapping(dict(data), text, Path(base_dir).resolve() / f"{name}.yaml")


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
    "scipy.minimize.trust-constr",
    "none",
)


COST_TYPES = ("h2", "psd_rms", "time", "track_rms", "track_wear")


AGGREGATES = ("max", "weighted_mean")


SPECTRA = ("erri_b176", "fra", "power_law", "table")


TIME_METRICS = ("rms", "peak", "settling_time")


DEFAULT_GLOBAL = StageConfig("GN_DIRECT_L", max_evaluations=1500, max_time_s=60.0)


DEFAULT_LOCAL = StageConfig("LN_BOBYQA", max_evaluations=800, max_time_s=30.0)
