"""The HDF5 results file written by ``lmopt optimise`` and read by ``lmopt compare``.

One file holds the whole run: the configuration, the versions of the software, and
one group per optimised network. The layout below is stable; any change to it that
an older reader could misread raises ``format_version``.

File layout (``format_version = 1``)
------------------------------------
Root attributes

=================  ==========================================================
``format``         always ``"lmopt-results"``
``format_version`` integer, ``1``
``lmopt_version``  version of lmopt that created the file
``created_utc``    creation time, ISO 8601 with time zone (``2024-05-01T12:00:00+00:00``)
``command_line``   the command line that created the file
``config_sha256``  SHA-256 (hex) of the configuration text
``seed``           the run's random seed (integer)
``numpy_version``, ``scipy_version``, ``nlopt_version``, ``h5py_version``
                   versions of the numerical libraries (strings; further
                   ``<name>_version`` attributes may follow)
=================  ==========================================================

``/config``
    scalar dataset, the YAML configuration text as a variable-length UTF-8 string
    (a dataset rather than an attribute, so its size is not limited).

``/networks/<name>/`` (one group per network, in the order written)
    attributes ``expression``, ``status``, ``message``, ``cost_name``, ``cost_unit``
    (strings); ``best_cost``, ``baseline_cost`` (cost units), ``improvement_pct`` (%),
    ``wall_s`` (s) (floats, NaN when unknown); ``baseline_network`` (string);
    ``n_evaluations``, ``seed`` (integers); ``summary`` (a JSON copy of what a
    summary read returns, :mod:`lmopt.io.results_summary`; absent in older files);
    ``complete`` (bool, written last: a group without ``complete = True`` is
    ignored by readers).

    datasets

    ===========================  =================================================
    ``element_names``, ``units`` UTF-8 strings, shape ``(n_elements,)``
    ``lower``, ``upper``         bounds of the element values, SI units, float64
    ``best_values``              optimal element values, SI units, float64
    ``baseline_values``          element values of the baseline network, SI units
                                 (absent when there is no baseline)
    ``baseline_element_names``   UTF-8 strings naming ``baseline_values``
    ``stages/<i>_<name>``        one group per optimisation stage, ``i = 0, 1, ...``
                                 in the order run; attributes ``algorithm`` (name,
                                 e.g. ``"LN_BOBYQA"``), ``status``, ``message``,
                                 ``best_cost``, ``n_evaluations``, ``wall_s`` (s);
                                 dataset ``best_values`` (SI units)
    ``history/values``           every evaluated point, ``(n_eval, n_elements)``,
                                 SI units
    ``history/cost``             cost of each point, ``(n_eval,)``; infeasible
                                 points carry the penalty
    ``history/feasible``         bool, ``(n_eval,)``
    ``response/frequency_hz``    frequencies, Hz, ``(n_freq,)``
    ``response/baseline``        complex response of the cost's output for the
                                 baseline, ``(n_freq,)`` or ``(n_freq, n_out)``
    ``response/optimum``         the same at the optimum
    ``poles``                    complex poles at the optimum, rad/s
    ``baseline_poles``           complex poles of the baseline design, rad/s
    ``admittance/num``, ``den``  ``Y(s) = num(s) / den(s)`` at the optimum
                                 (force / relative velocity, Ns/m, s in rad/s),
                                 coefficients highest power first, ``den`` monic
    ``admittance/baseline_num``, ``baseline_den``   the same for the baseline
    ``spectrum/frequency_hz``    frequencies, Hz, of the PSDs below
    ``spectrum/psd_baseline``    one-sided PSD of the cost's first term (its
                                 outputs summed, input spectra and weighting
                                 included; unit in the group's ``unit`` attribute),
                                 baseline design, at the operating point named by
                                 the attribute ``operating_point``
    ``spectrum/psd_optimum``     the same at the optimum
    ``extra/<key>``              further datasets
    ===========================  =================================================

    Every dataset carries a ``units`` attribute: an SI unit string (``"Hz"``,
    ``"rad/s"``, ``"m/s^2"``, ``"1"`` for dimensionless numbers, ``""`` for text),
    or, for datasets holding one value per element (``lower``, ``upper``,
    ``best_values``, ``history/values``, ``baseline_values``, stage values), the
    per-element units as an array of strings. The ``admittance``, ``baseline_poles``
    and ``spectrum`` entries and the ``units`` attributes were added within
    ``format_version = 1``: files without them read as before (the fields are
    ``None``).

    The history datasets are chunked, gzip compressed and resizable
    (``maxshape = None``). Optional datasets (baseline values, response, poles)
    are absent when the value is ``None``.

``/summary_index`` (written by the merge; absent in older files)
    one row per group of ``/networks``: its name, link creation order and
    ``summary`` JSON (see :mod:`lmopt.io.results_summary`); ignored when it no
    longer names exactly the links of ``/networks``.

Writing is crash safe and scales (:mod:`lmopt.io.results_store`): each finished
network is first written as its own small *part file* in the sidecar folder
``<path>.parts/`` (``<sha>.h5``: root attributes ``format = "lmopt-results-part"``,
``format_version``, ``config_sha256``, ``sequence`` (the order written) and one
``/networks/<name>`` group as above), through a temporary file renamed into place.
At the end of a run the parts are merged into the main file, which is replaced
whole (``os.replace``), and deleted. :func:`read_results` reads the main file and
then the part files (a part replaces a network of the same name), so a run's
results are complete at every instant, before and after the merge. An
interruption at any point leaves readable files. Only one process writes a
results file at a time: a run holds an exclusive lock on ``<path>.lock``.

Checksums (:mod:`lmopt.io.integrity`): every file begins with a 512-byte header (an
HDF5 user block) holding the CRC-32 of the rest; each network group and the root carry
a ``checksums`` attribute (a CRC-32 per dataset and attribute) and ``/summary_index`` a
``checksum`` attribute. :func:`read_results` checks the file, names what is damaged and
refuses it, or (``salvage=True``) leaves the damaged networks out.

Files are opened with HDF5's default file locking (which honours the environment
variable ``HDF5_USE_FILE_LOCKING``); when locking fails, e.g. on a network file
system without lock support, the open is retried without locking.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import h5py
import numpy as np

from lmopt import __version__ as _lmopt_version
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


def _open_h5(path: str, mode: str) -> h5py.File:
    """Open with default locking, retrying without locking when locking fails."""
    try:
        return h5py.File(path, mode)
    except OSError as exc:
        if "lock" not in str(exc).lower():
            raise
        return h5py.File(path, mode, locking=False)


def _open_results(path: str) -> h5py.File:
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
        f = _open_h5(path, "r")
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
    if fmt is None or _to_str(fmt) != FORMAT:
        found = "no 'format' attribute" if fmt is None else f"format {_to_str(fmt)!r}"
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


def _check_config(f: h5py.File, path: str, config_sha256: str) -> None:
    stored = _to_str(f.attrs.get("config_sha256", ""))
    if stored != config_sha256:
        raise InputError(
            "already exists and holds results of a different configuration "
            f"(config_sha256 {stored[:12] or 'missing'}... in the file, "
            f"{config_sha256[:12]}... now); it was left unchanged. Write to another file, "
            "delete it, or ask to overwrite it",
            file=path,
        )


def _complete_names(f: h5py.File) -> tuple[list[str], list[str]]:
    """Names of the complete and the incomplete network groups, in file order."""
    complete, incomplete = _network_groups(f)
    return [name for name, _ in complete], incomplete


def _network_groups(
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
            done = isinstance(group, h5py.Group) and bool(_attr(group, "complete", False))
        except _CORRUPT as exc:  # a link to a damaged object: corrupt, not incomplete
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


def _derived_extra_unit(key: str, dataset: h5py.Dataset, cost_unit: str) -> str:
    if h5py.check_string_dtype(dataset.dtype) is not None:
        return ""
    if key in ("point_cost", "baseline_point_cost"):
        return cost_unit
    for suffix, unit in _EXTRA_SUFFIX_UNITS:
        if key.endswith(suffix):
            return unit
    return "see the key's description in the README"


def _to_str(value: Any) -> str:
    if isinstance(value, bytes | np.bytes_):
        return value.decode("utf-8")
    if isinstance(value, np.ndarray) and value.shape == ():
        return _to_str(value[()])
    return str(value)


def _attr(obj: Any, name: str, default: Any = None) -> Any:
    """``obj.attrs.get(name, default)`` through h5py's low-level calls (``obj``: a group,
    file or dataset, or its low-level identifier).

    Two to three times faster than the attribute manager's ``get`` (an existence
    test and a read with its checks): reading the five attributes of each of
    5,000 part files is most of what a summary read of an unmerged run costs.
    Strings come back as bytes (:func:`_to_str` decodes them).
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
    return [_to_str(v) for v in group[name].asstr()[()]]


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
        algorithm=_to_str(a["algorithm"]),
        status=_to_str(a["status"]),
        message=_to_str(a["message"]),
        best_values=np.asarray(group["best_values"][()]),
        best_cost=float(a["best_cost"]),
        n_evaluations=int(a["n_evaluations"]),
        wall_s=float(a["wall_s"]),
    )


def _stage_index(name: str) -> int:
    head = name.split("_", 1)[0]
    return int(head) if head.isdigit() else 1 << 30


def _read_network(name: str, g: h5py.Group, summary: bool = False) -> NetworkResult:
    a = g.attrs
    common = {
        "name": name,
        "expression": _to_str(a["expression"]),
        "cost_name": _to_str(a["cost_name"]),
        "cost_unit": _to_str(a["cost_unit"]),
        "status": _to_str(a["status"]),
        "message": _to_str(a["message"]),
        "element_names": _read_strings(g, "element_names"),
        "units": _read_strings(g, "units"),
        "lower": np.asarray(g["lower"][()]),
        "upper": np.asarray(g["upper"][()]),
        "best_values": np.asarray(g["best_values"][()]),
        "best_cost": float(a["best_cost"]),
        "baseline_network": _to_str(a["baseline_network"]),
        "baseline_cost": float(a["baseline_cost"]),
        "improvement_pct": float(a["improvement_pct"]),
        "n_evaluations": int(a["n_evaluations"]),
        "wall_s": float(a["wall_s"]),
        "seed": int(a["seed"]),
    }
    if summary:  # what a ranking needs: attributes, the optimum's values and the extras
        n_el = len(common["element_names"])
        extra_s = g.get("extra", {})
        return NetworkResult(
            **common,
            extra={key: _read_array(extra_s[key]) for key in extra_s},
            extra_units=_read_extra_units(extra_s, _to_str(a["cost_unit"])),
            baseline_values=None,
            baseline_element_names=[],
            stages=[],
            history_values=np.zeros((0, n_el)),
            history_cost=np.zeros(0),
            history_feasible=np.zeros(0, dtype=bool),
            frequency_hz=None,
            response_baseline=None,
            response_optimum=None,
            poles=None,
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
        extra_units=_read_extra_units(extra, _to_str(a["cost_unit"])),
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
        derived = _derived_extra_unit(key, extra[key], cost_unit)
        if _to_str(unit) != derived:
            out[key] = _to_str(unit)
    return out


def _read_spectrum(g: h5py.Group) -> Spectrum | None:
    sp = g.get("spectrum")
    if sp is None:
        return None
    return Spectrum(
        frequency_hz=np.asarray(sp["frequency_hz"][()]),
        psd_baseline=np.asarray(sp["psd_baseline"][()]),
        psd_optimum=np.asarray(sp["psd_optimum"][()]),
        **{k: _to_str(sp.attrs.get(k, "")) for k in ("unit", "rms_unit", "operating_point")},
        description=_to_str(sp.attrs.get("description", "")),
    )


_CORRUPT = (OSError, KeyError, ValueError, RuntimeError, TypeError, IndexError)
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
            with _open_h5(part, "r") as f:
                if _to_str(f.attrs.get("format", "")) != PART_FORMAT:
                    continue
                out.append((int(f.attrs.get("sequence", 0)), part))
        except (OSError, KeyError, ValueError):  # vanished (merged) or foreign
            continue
    out.sort()
    return out


class _PartVanishedError(Exception):
    """A merge replaced the main file and deleted parts while they were read: read again."""


def _still_current(f: h5py.File, path: str) -> bool:
    """Whether ``path`` still names the file ``f`` holds open (no merge replaced it)."""
    try:
        return os.path.samestat(os.fstat(int(f.id.get_vfd_handle())), os.stat(path))
    except (OSError, ValueError, TypeError):
        return True  # cannot tell (another file driver): the parts read are still valid


def _read_parts(
    path: str,
    config_sha256: str,
    networks: dict[str, NetworkResult],
    incomplete: list[str],
    summary: bool = False,
    found: Any = None,
) -> None:
    from lmopt.io.results_summary import read_summary

    folder = parts_folder(path)
    if os.path.islink(folder) or not os.path.isdir(folder):
        return
    read = read_summary if summary else _read_network
    parts = []
    for entry in os.listdir(folder):
        if not entry.endswith(".h5") or entry.startswith("."):
            continue
        part = os.path.join(folder, entry)
        try:
            f = _open_h5(part, "r")
        except FileNotFoundError:
            raise _PartVanishedError from None
        except OSError as exc:
            if found is not None:
                found.unopenable_part(part, exc)  # lmopt's name: damaged; else foreign
            continue  # not HDF5: not lmopt's
        with f:
            if _to_str(_attr(f, "format", "")) != PART_FORMAT:
                continue
            if _to_str(_attr(f, "config_sha256", "")) != config_sha256:
                continue  # left over from another configuration's file of that name
            skip = found.check_part(f, part) if found is not None else frozenset()
            seq = int(_attr(f, "sequence", 0))
            for name, group in f.get("networks", {}).items():
                if name in skip:
                    continue
                if bool(_attr(group, "complete", False)):
                    try:
                        parts.append((seq, name, read(name, group)))
                    except _CORRUPT as exc:
                        if found is None or not found.salvage:
                            raise
                        found.unreadable(name, exc, part)
    for _seq, name, net in sorted(parts, key=lambda t: t[0]):
        networks[name] = net
        if name in incomplete:
            incomplete.remove(name)


def read_results(
    path: str | os.PathLike[str], *, summary: bool = False, salvage: bool = False
) -> ResultsFile:
    """Read a results file, verifying its checksums (:mod:`lmopt.io.integrity`).

    Parameters
    ----------
    path:
        The results file.
    summary:
        Read only what a ranking needs (``lmopt compare``): each network's
        attributes, element names, units, bounds, best values and extra
        datasets. Its stages, history, responses, poles and baseline values are
        then left empty (``[]``, zero-length arrays, ``None``). From the merged
        file's ``/summary_index`` when it matches the groups (one read), else
        from each group's ``summary`` attribute, else from its datasets
        (:mod:`lmopt.io.results_summary`); the same result from each.
    salvage:
        Read what is intact of a damaged file: the networks whose data fails its
        checksums are left out and listed in ``damage`` (``checksums = "damaged"``)
        instead of raising.

    Returns
    -------
    ResultsFile
        Root attributes, configuration text, the complete networks and the names
        of incomplete ones.

    Raises
    ------
    InputError
        Missing file, not HDF5, corrupt or truncated, not an lmopt results file,
        or an unsupported ``format_version``; the message names the file. Damage
        found by the checksums (unless ``salvage``): the message names the file, the
        network and the dataset or attribute.
    """
    path = os.fspath(path)
    for _attempt in range(10):
        try:
            return _read_once(path, summary, salvage)
        except _PartVanishedError:
            continue  # a merge replaced the main file meanwhile: it now holds that part
    return _read_once(path, summary, salvage)


def _read_once(path: str, summary: bool, salvage: bool = False) -> ResultsFile:
    from lmopt.io.integrity import Findings

    with _open_results(path) as f:  # opened first: a merge after this point keeps the parts
        found = Findings(path, salvage)
        skip = found.check_main(f)
        try:
            a = f.attrs
            versions = {
                key.removesuffix("_version"): _to_str(a[key])
                for key in a
                if key.endswith("_version") and key not in ("format_version", "lmopt_version")
            }
            if "networks" not in f:  # every results file is created with the group
                raise KeyError("the 'networks' group is missing")
            networks, incomplete = _read_main(
                f, path, summary, skip=skip, use_index=not found.damaged, found=found
            )
            sha = _to_str(a.get("config_sha256", ""))
            _read_parts(path, sha, networks, incomplete, summary, found)
            if not _still_current(f, path):  # a merge replaced the file and removed parts
                raise _PartVanishedError
            config = f["config"].asstr()[()] if "config" in f else ""
            return ResultsFile(
                path=path,
                format_version=int(a["format_version"]),
                lmopt_version=_to_str(a.get("lmopt_version", "")),
                created_utc=_to_str(a.get("created_utc", "")),
                command_line=_to_str(a.get("command_line", "")),
                config_sha256=_to_str(a.get("config_sha256", "")),
                seed=int(a.get("seed", -1)),
                versions=versions,
                config_text=_to_str(config),
                networks=networks,
                incomplete=incomplete,
                **found.outcome(),
            )
        except _CORRUPT as exc:
            raise InputError(
                f"is a corrupt or incompletely written lmopt results file "
                f"({short_h5_error(exc)}); "
                "re-run `lmopt optimise` to write it again",
                file=path,
            ) from exc


def _read_main(
    f: h5py.File,
    path: str,
    summary: bool,
    *,
    skip: frozenset[str] = frozenset(),
    use_index: bool = True,
    found: Any = None,
) -> tuple[dict[str, NetworkResult], list[str]]:
    """The complete networks of the main file by name and the incomplete names, in file order.

    A summary read takes the merge's ``/summary_index`` when it matches the groups,
    else each group's ``summary`` attribute, else its datasets
    (:mod:`lmopt.io.results_summary`). The networks in ``skip`` (found damaged) are left
    out; ``use_index`` is false when the file failed its checksum. A salvaging read
    (``found.salvage``) records a network h5py cannot read and goes on.
    """
    from lmopt.io.results_summary import read_index, read_summary

    if summary and use_index:
        indexed = read_index(f)
        if indexed is not None:
            return indexed
    read = read_summary if summary else _read_network
    complete, incomplete = _network_groups(f, skip)
    networks = {}
    for name, group in complete:
        try:
            networks[name] = read(name, group)
        except _CORRUPT as exc:
            if found is not None and found.salvage:
                found.unreadable(name, exc)
                continue
            raise InputError(
                f"network {name}: its data is corrupt ({short_h5_error(exc)}); "
                "re-run `lmopt optimise` (with --resume after removing the network, "
                "or --overwrite) to write it again",
                file=path,
                key=f"networks/{name}",
            ) from None
    return networks, incomplete


# the writing side, kept importable from here (lmopt.io.results.write_network, ...)
from lmopt.io.results_store import (  # noqa: E402
    ResultsLock,
    ResultsWriter,
    create_results_file,
    open_for_resume,
    write_network,
)

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "PART_FORMAT",
    "SUPPORTED_FORMAT_VERSIONS",
    "NetworkResult",
    "ResultsFile",
    "ResultsLock",
    "ResultsWriter",
    "StageResult",
    "create_results_file",
    "list_parts",
    "open_for_resume",
    "parts_folder",
    "read_results",
    "write_network",
]
