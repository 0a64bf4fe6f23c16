"""The jobs the command line runs, from a validated configuration to results.

Flow: :func:`lmopt.config.load.load_config` -> :func:`prepare` (load the model,
build the location matrix, resolve networks, outputs and inputs) -> the job
(:func:`check_summary`, :mod:`lmopt.optimisation.run`) -> a writer. Nothing here
parses command-line arguments or prints; the CLI does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from lmopt.config import (
    Config,
    MatrixSource,
    ModelConfig,
    OperatingPointConfig,
)
from lmopt.devices.networks import Network
from lmopt.dynamics.location import LocationMatrix
from lmopt.dynamics.statespace import (
    Output,
    check_outputs,
)
from lmopt.errors import InputError, one_of
from lmopt.io.matrices import read_matrix, read_names
from lmopt.io.network_files import resolve_networks
from lmopt.model.exported import ExportedModel, make_model
from lmopt.model.group_setup import build_group_location, group_designs
from lmopt.model.one_group import baseline_design, build_location


@dataclass(frozen=True)
class OperatingPoint:
    """One export of the model: its name, vehicle speed (m/s, if given) and cost weight."""

    name: str
    speed_m_s: float | None
    weight: float
    model: ExportedModel


@dataclass(frozen=True)
class CurvingData:
    """Steady-curving data of one export: forces per [1/R, a] and the static outputs."""

    forces: np.ndarray  # n x 2
    outputs: tuple[Output, ...]
    curve_terms: np.ndarray  # n_out x 2: each output's direct terms on [1/R, a]


@dataclass(frozen=True)
class Setup:
    """Everything a job needs, loaded and checked.

    ``model`` is the first operating point's export; ``points`` holds all of
    them (the same DOFs and inputs, checked).
    """

    config: Config
    model: ExportedModel
    location: LocationMatrix
    networks: list[Network]
    outputs: list[Output]
    input_indices: list[int]
    baseline: Network
    baseline_values: np.ndarray
    points: tuple[OperatingPoint, ...] = ()
    point_outputs: tuple[tuple[Output, ...], ...] = ()  # outputs per operating point
    curving: tuple[CurvingData, ...] = ()  # per operating point, when configured
    track_inputs: tuple[int, ...] = ()  # columns of B carrying each wheelset's alignment
    track_velocity_inputs: tuple[int, ...] | None = None
    # network-independent precomputes (cost terms, stability), built once per setup
    cache: dict = field(default_factory=dict, compare=False, repr=False)
    # exports used only for stability and the critical speed (``stability.exports``)
    stability_points: tuple[OperatingPoint, ...] = ()

    @property
    def B(self) -> np.ndarray:
        """The selected input columns of B (n x len(input_indices))."""
        return self.model.B[:, self.input_indices]

    @property
    def input_names(self) -> list[str]:
        return [self.model.input_names[i] for i in self.input_indices]


# ---------------------------------------------------------------------------
# Networks
# ---------------------------------------------------------------------------


# ---------------------------------------------------------------------------
# Model, location, outputs
# ---------------------------------------------------------------------------


def _read(src: MatrixSource) -> np.ndarray:
    return read_matrix(src.file, src.variable, key=src.key)


def load_model(config: Config, mc: ModelConfig | None = None) -> ExportedModel:
    """Read and validate the exported matrices named by ``mc`` (default ``config.model``)."""
    mc = mc or config.model
    arrays = {k: _read(getattr(mc, k)) for k in ("M", "C", "K", "B")}
    names = {}
    for k in ("dof_names", "input_names"):
        v = getattr(mc, k)
        if isinstance(v, MatrixSource):
            names[k] = read_names(v.file, v.variable, key=v.key)
        else:
            names[k] = v
    return make_model(
        arrays["M"],
        arrays["C"],
        arrays["K"],
        arrays["B"],
        dof_names=names["dof_names"],
        input_names=names["input_names"],
        source=mc.name,
        mass_matrix=mc.mass_matrix,
        files={
            **{k: str(getattr(mc, k).file) for k in ("M", "C", "K", "B")},
            **{
                k: str(v.file if isinstance(v, MatrixSource) else config.path)
                for k in ("dof_names", "input_names")
                if (v := getattr(mc, k)) is not None
            },
        },
        keys={
            **{k: getattr(mc, k).key for k in ("M", "C", "K", "B")},
            "dof_names": "model.dof_names",
            "input_names": "model.input_names",
        },
    )


def _dof(model: ExportedModel, name: str, file: str, key: str) -> int:
    idx, low = model.dof_index, model.dof_index_lower
    if name in idx:
        return idx[name]
    if name.lower() in low:
        return low[name.lower()]
    raise InputError(
        f"unknown DOF '{name}'; expected a DOF name of the model, {one_of(name, model.dof_names)}",
        file=file,
        key=key,
    )


def _combination(config: Config, oc, model: ExportedModel, mc: ModelConfig, key: str) -> Output:
    """A combination output: row ``oc.row`` of the exported matrices in ``mc.file``."""
    if mc.file is None:
        raise InputError(
            "combination outputs read their rows from the model file: give 'model.file' (and "
            "'file' for each operating point)",
            file=str(config.path),
            key=f"{key}.rows",
        )
    arrays = {}
    for part, var in oc.rows.items():
        arrays[part] = read_matrix(mc.file, var, key=f"{key}.rows.{part}")
    nrows = {a.shape[0] for a in arrays.values()}
    if len(nrows) != 1:
        raise InputError(
            f"the matrices {sorted(oc.rows.values())} have different numbers of rows "
            f"{sorted(nrows)}",
            file=str(mc.file),
            key=f"{key}.rows",
        )
    j = _row_index(config, oc, mc, nrows.pop(), key)
    expect = {"displacement": model.n, "velocity": model.n, "input": model.n_inputs}
    for part, a in arrays.items():
        if a.shape[1] != expect[part]:
            raise InputError(
                f"has {a.shape[1]} columns; expected {expect[part]} (one per "
                f"{'input' if part == 'input' else 'DOF'})",
                file=str(mc.file),
                key=f"{key}.rows.{part}",
            )
    row = {part: a[j].copy() for part, a in arrays.items()}
    return Output(
        oc.name,
        "combination",
        weights=row.get("displacement"),
        rates=row.get("velocity"),
        input_weights=row.get("input"),
        unit_label=oc.unit,
    )


def _row_index(config: Config, oc, mc: ModelConfig, nrow: int, key: str) -> int:
    """0-based row of an exported matrix: ``oc.row`` as a 1-based number or a row name."""
    if isinstance(oc.row, int):
        if oc.row > nrow:
            raise InputError(
                f"row {oc.row} does not exist: the matrices have {nrow} rows",
                file=str(config.path),
                key=f"{key}.row",
            )
        return oc.row - 1
    if oc.row_names is None:
        raise InputError(
            "a row given by name needs 'row_names' (a variable listing the row names)",
            file=str(config.path),
            key=f"{key}.row_names",
        )
    names = read_names(mc.file, oc.row_names, key=f"{key}.row_names")
    if oc.row not in names:
        raise InputError(
            f"unknown row '{oc.row}'; expected {one_of(oc.row, names)}",
            file=str(mc.file),
            key=f"{key}.row",
        )
    return names.index(oc.row)


def build_outputs(
    config: Config, model: ExportedModel, location: LocationMatrix, mc: ModelConfig | None = None
) -> list[Output]:
    """The configured outputs for one export (``mc``: its model config, default config.model)."""
    mc = mc or config.model
    outs = []
    f = str(config.path)
    for i, oc in enumerate(config.outputs):
        key = f"outputs[{i}]"
        if oc.kind == "combination":
            outs.append(_combination(config, oc, model, mc, key))
        elif oc.dofs is not None:
            w = np.zeros(model.n)
            for dof, c in oc.dofs.items():
                w[_dof(model, dof, f, f"{key}.dofs.{dof}")] += c
            outs.append(Output(oc.name, oc.kind, weights=w))
        else:
            dev = oc.device
            names = ", ".join(location.device_names)
            if isinstance(dev, int):
                if not 1 <= dev <= location.r:
                    raise InputError(
                        f"device {dev} does not exist; expected a 1-based index from 1 to "
                        f"{location.r} or a device name ({names})",
                        file=f,
                        key=f"{key}.device",
                    )
                j = dev - 1
            elif dev in location.device_names:
                j = location.device_names.index(dev)
            else:
                raise InputError(
                    f"unknown device '{dev}'; expected a device name, "
                    f"{one_of(dev, location.device_names)}, or a 1-based index",
                    file=f,
                    key=f"{key}.device",
                )
            outs.append(Output(oc.name, oc.kind, device=j))
    for i, out in enumerate(outs):
        try:
            check_outputs([out], model.n, location)
        except InputError as exc:
            raise exc.located(file=f, key=f"outputs[{i}]") from None
    return outs


def build_inputs(config: Config, model: ExportedModel) -> list[int]:
    if config.inputs is None:
        return list(range(model.n_inputs))
    out = []
    for i, v in enumerate(config.inputs):
        key = f"inputs[{i}]"
        if isinstance(v, int):
            if v > model.n_inputs:
                raise InputError(
                    f"input {v} does not exist: B has {model.n_inputs} columns",
                    file=str(config.path),
                    key=key,
                )
            out.append(v - 1)
        elif v in model.input_names:
            out.append(model.input_names.index(v))
        else:
            raise InputError(
                f"unknown input '{v}'; expected {one_of(v, model.input_names)}, or a "
                "1-based column of B",
                file=str(config.path),
                key=key,
            )
    return out


def check_cost_inputs(config: Config, input_names: Sequence[str]) -> None:
    """Every input a cost names must be one of the selected inputs."""
    if config.optimisation is None:
        return
    for cost in config.optimisation.costs:
        for name in cost.params.get("inputs", {}):
            if name not in input_names:
                raise InputError(
                    f"unknown input '{name}'; expected {one_of(name, input_names)} "
                    "(the inputs selected under 'inputs', or all columns of B)",
                    file=str(config.path),
                    key=f"{cost.key}.inputs.{name}",
                )


def prepare(config: Config) -> Setup:
    """Load and check everything the configuration names."""
    points = load_operating_points(config)
    model = points[0].model
    if config.groups:
        location = build_group_location(config, model)
        networks, base_net, base_vals = group_designs(config, location)
    else:
        location = build_location(config, model)
        networks = resolve_networks(config.networks, config.network_paths, config.path)
    outputs = build_outputs(config, model, location, config.operating_points[0].model)
    inputs = build_inputs(config, model)
    check_cost_inputs(config, [model.input_names[i] for i in inputs])
    if not config.groups:
        base_net, base_vals = baseline_design(config, networks)
    track, track_vel = build_track_inputs(config, model)
    point_outputs = [tuple(outputs)]
    for op, pc in zip(points[1:], config.operating_points[1:], strict=True):
        point_outputs.append(tuple(build_outputs(config, op.model, location, pc.model)))
    curving = (
        tuple(
            build_curving(config, op.model, pc.model)
            for op, pc in zip(points, config.operating_points, strict=True)
        )
        if config.curving is not None
        else ()
    )
    stability_points = load_operating_points(config, config.stability.exports, first=points[0])
    return Setup(
        config,
        model,
        location,
        networks,
        outputs,
        inputs,
        base_net,
        base_vals,
        tuple(points),
        tuple(point_outputs),
        curving,
        track,
        track_vel,
        stability_points=tuple(stability_points),
    )


def build_curving(config: Config, model: ExportedModel, mc: ModelConfig) -> CurvingData:
    """The curving forces and static outputs of one export (rows read from ``mc.file``)."""
    cc = config.curving
    if mc.file is None:
        raise InputError(
            "curving reads its matrices from the model file: give 'model.file'",
            file=str(config.path),
            key="curving",
        )
    F = read_matrix(mc.file, cc.forces, key="curving.forces")
    if F.shape != (model.n, 2):
        raise InputError(
            f"has shape {F.shape}; expected {model.n} x 2 (generalised force per unit "
            "curvature 1/R and per unit unbalanced acceleration)",
            file=str(mc.file),
            key="curving.forces",
        )
    outs, terms = [], []
    for i, oc in enumerate(cc.outputs):
        key = f"curving.outputs[{i}]"
        outs.append(_combination(config, oc, model, mc, key))
        var = cc.curve_terms.get(oc.name)
        if var is None:
            terms.append(np.zeros(2))
            continue
        T = read_matrix(mc.file, var, key=f"{key}.curve_terms")
        j = _row_index(config, oc, mc, T.shape[0], key)
        if T.shape[1] != 2:
            raise InputError(
                f"has {T.shape[1]} columns; expected 2 (terms on 1/R and on a)",
                file=str(mc.file),
                key=f"{key}.curve_terms",
            )
        terms.append(T[j])
    return CurvingData(F, tuple(outs), np.array(terms))


def load_operating_points(
    config: Config,
    exports: Sequence[OperatingPointConfig] | None = None,
    *,
    first: OperatingPoint | None = None,
) -> list[OperatingPoint]:
    """Every export (default: the operating points); all must have the DOFs and inputs of
    ``first`` (default: the first of them)."""
    points: list[OperatingPoint] = []
    for op in config.operating_points if exports is None else exports:
        m = load_model(config, op.model)
        ref = first if first is not None else (points[0] if points else None)
        if ref is not None:
            if m.n != ref.model.n or m.dof_names != ref.model.dof_names:
                raise InputError(
                    f"export '{op.name}' has {m.n} DOFs {list(m.dof_names)[:4]}...; "
                    f"expected the {ref.model.n} DOFs of '{ref.name}' in the same order",
                    file=str(op.model.M.file),
                    key=op.model.M.key,
                )
            if m.input_names != ref.model.input_names:
                raise InputError(
                    f"export '{op.name}' has inputs {list(m.input_names)}; expected "
                    f"{list(ref.model.input_names)} as in '{ref.name}'",
                    file=str(op.model.B.file),
                    key=op.model.B.key,
                )
        points.append(OperatingPoint(op.name, op.speed_m_s, op.weight, m))
    return points


def build_track_inputs(
    config: Config, model: ExportedModel
) -> tuple[tuple[int, ...], tuple[int, ...] | None]:
    """Columns of B named by ``track.inputs`` (and ``track.velocity_inputs``)."""
    tc = config.track
    if tc is None:
        return (), None

    def idx(names: list[str], key: str) -> tuple[int, ...]:
        out = []
        for i, nm in enumerate(names):
            if nm not in model.input_names:
                raise InputError(
                    f"unknown input '{nm}'; expected {one_of(nm, model.input_names)}",
                    file=str(config.path),
                    key=f"{key}[{i}]",
                )
            out.append(model.input_names.index(nm))
        return tuple(out)

    vel = idx(tc.velocity_inputs, "track.velocity_inputs") if tc.velocity_inputs else None
    return idx(tc.inputs, "track.inputs"), vel


# ---------------------------------------------------------------------------
# lmopt check
# ---------------------------------------------------------------------------


# ---------------------------------------------------------------------------
# lmopt locate
# ---------------------------------------------------------------------------
