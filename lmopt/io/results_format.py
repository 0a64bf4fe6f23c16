"""The types and the low-level reading of the results file.

The layout of the file is documented in :mod:`lmopt.io.results`. This module holds
what every side of the file shares: its format constants, the dataclasses a read
returns (:class:`NetworkResult`, :class:`StageResult`, :class:`Spectrum`,
:class:`ResultsFile`), opening and checking a file, and reading one network group.
:mod:`lmopt.io.results_summary` builds on it, :mod:`lmopt.io.results` reads whole
files with both, and :mod:`lmopt.io.results_store` writes them. Its public functions
are the internal API of those modules (and of :mod:`lmopt.io.ceiling_results`), not
of the package.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import h5py
import numpy as np

from lmopt._version import __version__ as _lmopt_version
from lmopt.errors import InputError

FORMAT = "lmopt-results"
"""Value of the root attribute ``format``."""

FORMAT_VERSION = 1
"""The ``format_version`` this module writes."""

SUPPORTED_FORMAT_VERSIONS = (1,)
"""The ``format_version`` values this module reads."""

PART_FORMAT = "lmopt-results-part"
"""Value of the root attribute ``format`` of a part file."""

PARTS_SUFFIX = ".parts"
"""The sidecar folder of part files is ``<path>.parts``."""

_EXPECTED = "expected an lmopt results file written by `lmopt optimise`"


@dataclass
class StageResult:
    """The outcome of one optimisation stage (global search or local polish).

    Attributes
    ----------
    name:
        ``"global"`` or ``"local"``.
    algorithm:
        The algorithm's name, e.g. ``"GN_DIRECT_L"``, ``"LN_BOBYQA"`` or
        ``"scipy.differential_evolution"``.
    status:
        ``"converged"``, ``"budget"``, ``"infeasible"`` or ``"failed"``.
    message:
        Human readable detail of the status.
    best_values:
        Best element values found, SI units, shape ``(n_elements,)``.
    best_cost:
        Cost at ``best_values``, in the cost's unit.
    n_evaluations:
        Number of cost evaluations in this stage.
    wall_s:
        Wall-clock time of the stage, s.
    """

    name: str
    algorithm: str
    status: str
    message: str
    best_values: np.ndarray
    best_cost: float
    n_evaluations: int
    wall_s: float


@dataclass
class NetworkResult:
    """Everything the optimisation of one network produced.

    Attributes
    ----------
    name:
        The network's name, e.g. ``"L3"``; the HDF5 group name.
    expression:
        The series-parallel expression of the network.
    cost_name, cost_unit:
        Name and unit of the cost.
    status, message:
        Overall status (``"converged"``, ``"budget"``, ``"infeasible"``,
        ``"failed"``) and its detail.
    element_names, units:
        Names and SI units of the optimised element values.
    lower, upper:
        Bounds of the element values, SI units, shape ``(n_elements,)``.
    best_values, best_cost:
        Optimal element values (SI units) and the cost there.
    baseline_values:
        Element values of the baseline network, SI units, or ``None``; the baseline
        may be another network (named ``baseline_network``) with its own
        ``baseline_element_names``.
    baseline_element_names, baseline_network, baseline_cost:
        See ``baseline_values``; ``baseline_cost`` is in the cost's unit.
    improvement_pct:
        ``100 * (baseline_cost - best_cost) / baseline_cost``, %.
    n_evaluations, wall_s, seed:
        Total cost evaluations, wall-clock time (s) and random seed.
    stages:
        The stages in the order run.
    history_values, history_cost, history_feasible:
        Every evaluated point ``(n_eval, n_elements)`` in SI units, its cost
        ``(n_eval,)`` (infeasible points carry the penalty) and feasibility.
    frequency_hz:
        Frequencies of the responses, Hz, or ``None``.
    response_baseline, response_optimum:
        Complex responses of the cost's output, ``(n_freq,)`` or
        ``(n_freq, n_out)``, or ``None``.
    poles:
        Complex poles at the optimum, rad/s, or ``None``.
    extra:
        Further named arrays, stored under ``/networks/<name>/extra``.
    """

    name: str
    expression: str
    cost_name: str
    cost_unit: str
    status: str
    message: str
    element_names: list[str]
    units: list[str]
    lower: np.ndarray
    upper: np.ndarray
    best_values: np.ndarray
    best_cost: float
    baseline_values: np.ndarray | None
    baseline_element_names: list[str]
    baseline_network: str
    baseline_cost: float
    improvement_pct: float
    n_evaluations: int
    wall_s: float
    seed: int
    stages: list[StageResult]
    history_values: np.ndarray
    history_cost: np.ndarray
    history_feasible: np.ndarray
    frequency_hz: np.ndarray | None
    response_baseline: np.ndarray | None
    response_optimum: np.ndarray | None
    poles: np.ndarray | None
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    extra_units: dict[str, str] = field(default_factory=dict)
    admittance_num: np.ndarray | None = None
    admittance_den: np.ndarray | None = None
    baseline_admittance_num: np.ndarray | None = None
    baseline_admittance_den: np.ndarray | None = None
    baseline_poles: np.ndarray | None = None
    spectrum: Spectrum | None = None

    @classmethod
    def without_history(cls, **fields: Any) -> NetworkResult:
        """A result with no stages, history, responses or poles: a summary read, or a
        network whose search failed. ``fields`` give the rest."""
        n = len(fields["element_names"])
        return cls(
            stages=[],
            history_values=np.zeros((0, n)),
            history_cost=np.zeros(0),
            history_feasible=np.zeros(0, dtype=bool),
            frequency_hz=None,
            response_baseline=None,
            response_optimum=None,
            poles=None,
            **fields,
        )


@dataclass
class Spectrum:
    """The PSD of the cost's first term for the baseline and at the optimum.

    Attributes
    ----------
    frequency_hz:
        Frequencies, Hz, shape ``(n_freq,)``.
    psd_baseline, psd_optimum:
        One-sided PSDs of the term's outputs summed, input spectra and weighting
        included, in ``unit``, shape ``(n_freq,)``. For an RMS term the integral
        over ``frequency_hz`` (trapezoidal rule in ln f) is the term's mean square
        at ``operating_point``; for an ``h2`` term it is the part of it inside the
        band.
    unit:
        Unit of the PSDs, e.g. ``"(m/s^2)^2/Hz"``.
    rms_unit:
        Unit of the root of their integral, e.g. ``"m/s^2"``.
    operating_point:
        Name of the operating point (export) the PSDs belong to.
    description:
        What the PSD is (term, weighting, input spectrum).
    """

    frequency_hz: np.ndarray
    psd_baseline: np.ndarray
    psd_optimum: np.ndarray
    unit: str
    rms_unit: str
    operating_point: str
    description: str


@dataclass
class ResultsFile:
    """The contents of a results file, as returned by :func:`read_results`.

    Attributes
    ----------
    path:
        The file read.
    format_version:
        The file's layout version.
    lmopt_version, created_utc, command_line, config_sha256, seed:
        The root attributes of the same names.
    versions:
        Library versions by library name (``"numpy"``, ``"scipy"``, ``"nlopt"``,
        ``"h5py"``, ...), from the ``<name>_version`` root attributes.
    config_text:
        The YAML configuration the run used.
    networks:
        The completely written networks by name, in the order written.
    incomplete:
        Names of network groups without ``complete = True`` (not in ``networks``).
    checksums:
        ``"verified"`` (every file read is byte for byte as written), ``"absent"`` (some
        file read has no checksums: written by an older lmopt) or ``"damaged"``
        (a salvaging read found damage: see ``damage``).
    damage:
        What a salvaging read (``salvage=True``) found damaged and left out, one line
        each naming the file, the network and the dataset or attribute; empty otherwise.
    """

    path: str
    format_version: int
    lmopt_version: str
    created_utc: str
    command_line: str
    config_sha256: str
    seed: int
    versions: dict[str, str]
    config_text: str
    networks: dict[str, NetworkResult]
    incomplete: list[str] = field(default_factory=list)
    checksums: str = "verified"
    damage: list[str] = field(default_factory=list)


# ----------------------------------------------------------------------------- opening


def open_h5(path: str, mode: str) -> h5py.File:
    """Open with default locking, retrying without locking when locking fails."""
    try:
        return h5py.File(path, mode)
    except OSError as exc:
        if "lock" not in str(exc).lower():
            raise
        return h5py.File(path, mode, locking=False)


def open_results(path: str) -> h5py.File:
    """Open an existing results file read-only and check its format.

    Raises
    ------
    InputError
        Missing file, not HDF5, unreadable, not an lmopt results file or an
        unsupported ``format_version``.
    """
    if not os.path.exists(path):
        raise InputError(f"no such file; {_EXPECTED}", file=path)
    if os.path.isdir(path):
        raise InputError(f"is a folder; {_EXPECTED}", file=path)
    try:
        is_hdf5 = h5py.is_hdf5(path)
    except OSError as exc:
        raise InputError(f"cannot be read ({exc}); {_EXPECTED}", file=path) from exc
    if not is_hdf5:
        raise InputError(f"is not an HDF5 file; {_EXPECTED}", file=path)
    try:
        f = open_h5(path, "r")
    except OSError as exc:
        raise InputError(
            f"is a corrupt or truncated HDF5 file ({exc}); {_EXPECTED}", file=path
        ) from exc
    try:
        _check_format(f, path)
    except BaseException:
        f.close()
        raise
    return f


def _check_format(f: h5py.File, path: str) -> None:
    try:
        fmt = f.attrs.get("format")
        version = f.attrs.get("format_version")
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(f"is a corrupt HDF5 file ({exc}); {_EXPECTED}", file=path) from exc
    if fmt is None or to_str(fmt) != FORMAT:
        found = "no 'format' attribute" if fmt is None else f"format {to_str(fmt)!r}"
        raise InputError(
            f"is an HDF5 file but not an lmopt results file ({found}; expected format "
            f"{FORMAT!r}); {_EXPECTED}",
            file=path,
        )
    if version is None or int(version) not in SUPPORTED_FORMAT_VERSIONS:
        supported = ", ".join(str(v) for v in SUPPORTED_FORMAT_VERSIONS)
        raise InputError(
            f"has format_version {None if version is None else int(version)}, which this "
            f"lmopt {_lmopt_version} cannot read (it reads format_version {supported}); "
            "use the lmopt version that wrote the file",
            file=path,
        )


def check_config(f: h5py.File, path: str, config_sha256: str) -> None:
    stored = to_str(f.attrs.get("config_sha256", ""))
    if stored != config_sha256:
        raise InputError(
            "already exists and holds results of a different configuration "
            f"(config_sha256 {stored[:12] or 'missing'}... in the file, "
            f"{config_sha256[:12]}... now); it was left unchanged. Write to another file, "
            "delete it, or ask to overwrite it",
            file=path,
        )


def complete_names(f: h5py.File) -> tuple[list[str], list[str]]:
    """Names of the complete and the incomplete network groups, in file order."""
    complete, incomplete = network_groups(f)
    return [name for name, _ in complete], incomplete


def network_groups(
    f: h5py.File, skip: frozenset[str] = frozenset()
) -> tuple[list[tuple[str, h5py.Group]], list[str]]:
    """The complete network groups as ``(name, group)`` and the incomplete names, in file
    order; the names in ``skip`` (found damaged) are left out of both."""
    complete: list[tuple[str, h5py.Group]] = []
    incomplete: list[str] = []
    networks = f.get("networks")
    if networks is None:
        return complete, incomplete
    for name in networks.keys():
        if name in skip:
            continue
        try:
            group = networks[name]
            done = isinstance(group, h5py.Group) and bool(read_attr(group, "complete", False))
        except CORRUPT as exc:  # a link to a damaged object: corrupt, not incomplete
            raise InputError(
                f"network {name}: its group is corrupt ({short_h5_error(exc)}); re-run "
                "`lmopt optimise` to write it again",
                file=f.filename,
                key=f"networks/{name}",
            ) from None
        if done:
            complete.append((name, group))
        else:
            incomplete.append(name)
    return complete, incomplete


# ----------------------------------------------------------------------------- reading


_EXTRA_SUFFIX_UNITS = (
    ("_m_s", "m/s"),
    ("_per_s", "1/s"),
    ("_hz", "Hz"),
    ("_pct", "%"),
    ("_weight", "1"),
    ("_feasible", "1"),
    ("free", "1"),
)


def derived_extra_unit(key: str, dataset: h5py.Dataset, cost_unit: str) -> str:
    if h5py.check_string_dtype(dataset.dtype) is not None:
        return ""
    if key in ("point_cost", "baseline_point_cost"):
        return cost_unit
    for suffix, unit in _EXTRA_SUFFIX_UNITS:
        if key.endswith(suffix):
            return unit
    return "see the key's description in docs/results-file.md"


def to_str(value: Any) -> str:
    if isinstance(value, bytes | np.bytes_):
        return value.decode("utf-8")
    if isinstance(value, np.ndarray) and value.shape == ():
        return to_str(value[()])
    return str(value)


def read_attr(obj: Any, name: str, default: Any = None) -> Any:
    """``obj.attrs.get(name, default)`` through h5py's low-level calls (``obj``: a group,
    file or dataset, or its low-level identifier).

    Cheaper than the attribute manager's ``get`` (an existence test and a read
    with its checks): reading the five attributes of every part file is most of
    what a summary read of an unmerged run costs.
    Strings come back as bytes (:func:`to_str` decodes them).
    """
    high_level = isinstance(obj, h5py.HLObject)
    oid = obj.id if high_level else obj  # a high-level object or its low-level identifier
    key = name.encode("utf-8")
    if not h5py.h5a.exists(oid, key):
        return default
    attr = h5py.h5a.open(oid, key)
    if attr.shape is None:  # an empty dataspace: as h5py gives it
        return h5py.AttributeManager(obj if high_level else h5py.Group(oid))[name]
    out = np.empty(attr.shape, dtype=attr.dtype)
    attr.read(out)
    return out[()]


def _read_strings(group: h5py.Group, name: str) -> list[str]:
    if name not in group:
        return []
    return [to_str(v) for v in group[name].asstr()[()]]


def _read_array(dataset: h5py.Dataset) -> np.ndarray:
    if h5py.check_string_dtype(dataset.dtype) is not None:
        return np.asarray(dataset.asstr()[()], dtype=str)
    return np.asarray(dataset[()])


def _optional(group: h5py.Group, name: str) -> np.ndarray | None:
    return _read_array(group[name]) if name in group else None


def _read_stage(group: h5py.Group, full_name: str) -> StageResult:
    a = group.attrs
    return StageResult(
        name=full_name.split("_", 1)[1] if "_" in full_name else full_name,
        algorithm=to_str(a["algorithm"]),
        status=to_str(a["status"]),
        message=to_str(a["message"]),
        best_values=np.asarray(group["best_values"][()]),
        best_cost=float(a["best_cost"]),
        n_evaluations=int(a["n_evaluations"]),
        wall_s=float(a["wall_s"]),
    )


def _stage_index(name: str) -> int:
    head = name.split("_", 1)[0]
    return int(head) if head.isdigit() else 1 << 30


def read_network(name: str, g: h5py.Group, summary: bool = False) -> NetworkResult:
    a = g.attrs
    common = {
        "name": name,
        "expression": to_str(a["expression"]),
        "cost_name": to_str(a["cost_name"]),
        "cost_unit": to_str(a["cost_unit"]),
        "status": to_str(a["status"]),
        "message": to_str(a["message"]),
        "element_names": _read_strings(g, "element_names"),
        "units": _read_strings(g, "units"),
        "lower": np.asarray(g["lower"][()]),
        "upper": np.asarray(g["upper"][()]),
        "best_values": np.asarray(g["best_values"][()]),
        "best_cost": float(a["best_cost"]),
        "baseline_network": to_str(a["baseline_network"]),
        "baseline_cost": float(a["baseline_cost"]),
        "improvement_pct": float(a["improvement_pct"]),
        "n_evaluations": int(a["n_evaluations"]),
        "wall_s": float(a["wall_s"]),
        "seed": int(a["seed"]),
    }
    if summary:  # what a ranking needs: attributes, the optimum's values and the extras
        extra_s = g.get("extra", {})
        return NetworkResult.without_history(
            **common,
            extra={key: _read_array(extra_s[key]) for key in extra_s},
            extra_units=_read_extra_units(extra_s, to_str(a["cost_unit"])),
            baseline_values=None,
            baseline_element_names=[],
        )
    stages_group = g["stages"]  # always written: missing or unreadable is corruption
    stage_names = sorted(stages_group, key=_stage_index)
    if not stage_names and int(a["n_evaluations"]) > 1:  # a search with free elements
        raise KeyError("the 'stages' group lists no stage although the search evaluated designs")
    history = g["history"]
    response = g.get("response", {})
    extra = g.get("extra", {})
    return NetworkResult(
        **common,
        baseline_values=_optional(g, "baseline_values"),
        baseline_element_names=_read_strings(g, "baseline_element_names"),
        stages=[_read_stage(stages_group[s], s) for s in stage_names],
        history_values=np.asarray(history["values"][()]),
        history_cost=np.asarray(history["cost"][()]),
        history_feasible=np.asarray(history["feasible"][()], dtype=bool),
        frequency_hz=_optional(response, "frequency_hz"),
        response_baseline=_optional(response, "baseline"),
        response_optimum=_optional(response, "optimum"),
        poles=_optional(g, "poles"),
        extra={key: _read_array(extra[key]) for key in extra},
        extra_units=_read_extra_units(extra, to_str(a["cost_unit"])),
        admittance_num=_optional(g, "admittance/num"),
        admittance_den=_optional(g, "admittance/den"),
        baseline_admittance_num=_optional(g, "admittance/baseline_num"),
        baseline_admittance_den=_optional(g, "admittance/baseline_den"),
        baseline_poles=_optional(g, "baseline_poles"),
        spectrum=_read_spectrum(g),
    )


def _read_extra_units(extra: Any, cost_unit: str) -> dict[str, str]:
    """The ``units`` of ``extra/*`` that the writer was given (not the ones it derived)."""
    out = {}
    for key in extra:
        unit = extra[key].attrs.get("units")
        if not isinstance(unit, str | bytes):
            continue
        derived = derived_extra_unit(key, extra[key], cost_unit)
        if to_str(unit) != derived:
            out[key] = to_str(unit)
    return out


def _read_spectrum(g: h5py.Group) -> Spectrum | None:
    sp = g.get("spectrum")
    if sp is None:
        return None
    return Spectrum(
        frequency_hz=np.asarray(sp["frequency_hz"][()]),
        psd_baseline=np.asarray(sp["psd_baseline"][()]),
        psd_optimum=np.asarray(sp["psd_optimum"][()]),
        **{k: to_str(sp.attrs.get(k, "")) for k in ("unit", "rms_unit", "operating_point")},
        description=to_str(sp.attrs.get("description", "")),
    )


CORRUPT = (OSError, KeyError, ValueError, RuntimeError, TypeError, IndexError)
"""What h5py raises on corrupt structures (RuntimeError: e.g. a bad symbol table node)."""


def short_h5_error(exc: BaseException) -> str:
    """An h5py error as one short line."""
    return " ".join(str(exc).split())[:200]


def parts_folder(path: str | os.PathLike[str]) -> str:
    """The sidecar folder of a results file's part files: ``<path>.parts``."""
    return os.fspath(path) + PARTS_SUFFIX


def list_parts(path: str | os.PathLike[str]) -> list[tuple[int, str]]:
    """The complete part files of a results file as ``(sequence, path)``, in the order written.

    A part that is not a readable part file (none is ever renamed into place
    half written; this is a foreign or damaged file) is skipped.
    """
    folder = parts_folder(path)
    try:
        entries = [e for e in os.listdir(folder) if e.endswith(".h5") and not e.startswith(".")]
    except (FileNotFoundError, NotADirectoryError):
        return []
    if os.path.islink(folder):
        return []
    out = []
    for entry in entries:
        part = os.path.join(folder, entry)
        try:
            with open_h5(part, "r") as f:
                if to_str(f.attrs.get("format", "")) != PART_FORMAT:
                    continue
                out.append((int(f.attrs.get("sequence", 0)), part))
        except (OSError, KeyError, ValueError):  # vanished (merged) or foreign
            continue
    out.sort()
    return out
