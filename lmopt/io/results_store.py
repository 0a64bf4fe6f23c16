"""Writing results files: the file, per-network part files, the merge.

Safe temporary files are :mod:`lmopt.io.safe_files`, the run lock
:mod:`lmopt.io.results_lock` (both re-exported here).

The layout of a results file is documented in :mod:`lmopt.io.results`; this module
writes it. Three promises hold at every instant, whatever kills the writer:

* the results file is readable (it is only ever replaced whole, by ``os.replace``);
* no finished network is lost;
* a reader (``lmopt compare``) can read the results while a run writes them.

Design: part files in a sidecar folder
--------------------------------------
A finished network is written as one small HDF5 *part file*,
``<path>.parts/<sha>.h5``, laid out as a results file with a single network
(root attribute ``format = "lmopt-results-part"``): written to a fresh
temporary file in that folder, synced, and renamed into place. Its cost depends
on that network alone, not on how many networks the run already holds (copying
the whole file per network would write O(N^2) bytes for N networks).
:func:`lmopt.io.results.read_results` reads the main file and then the part
files, so every finished network is visible the moment its part is renamed into
place. At the end of a run (also after a failure or Ctrl-C, and at
the start of ``--resume``) :meth:`ResultsWriter.merge` copies the main file
once, adds every part's group, renames the copy onto the main file and only
then deletes the parts, so the main file alone holds the whole run again, as
older readers (h5py or MATLAB on the main file) expect. A kill between the
rename and the deletion leaves parts that repeat networks already in the main
file; the reader takes the part (the same data), the next merge removes them.

Why not the alternatives: HDF5 single-writer/multiple-reader mode appends in
place, so a kill in the middle of a metadata update can corrupt the file (SWMR
guards readers, not crashes of the writer) and it needs the latest file format
everywhere; an append-only journal needs its own reader in every language,
where part files are plain HDF5 that h5py and MATLAB open.

Safety of the names
-------------------
Temporary files are created by :func:`tempfile.mkstemp` (exclusive create,
random name, never through a symbolic link) in the folder of their
target. HDF5 builds each file in memory (:func:`written_from_memory`) and lmopt writes
the image through the temporary's own descriptor, so HDF5 never opens a file for
writing on the disk: a full or read-only disk is a plain ``OSError`` and leaves no
HDF5 handle on a half-written file. The sidecar folder
must be a real folder (not a link). A run holds :class:`ResultsLock`, an
exclusive ``flock`` on ``<path>.lock`` that names the run (pid, host, start,
command line), for its whole duration; a second writer gets an
:class:`~lmopt.errors.InputError` naming the first. Readers take no lock.
"""

from __future__ import annotations

import contextlib
import datetime
import hashlib
import importlib.metadata
import os
import stat
from typing import Any

import h5py
import numpy as np

from lmopt._version import __version__ as _lmopt_version
from lmopt.errors import InputError
from lmopt.io import integrity
from lmopt.io.results import read_results
from lmopt.io.results_format import (
    FORMAT,
    FORMAT_VERSION,
    PART_FORMAT,
    NetworkResult,
    check_config,
    complete_names,
    derived_extra_unit,
    list_parts,
    open_h5,
    open_results,
    parts_folder,
)
from lmopt.io.results_lock import ResultsLock, lock_path
from lmopt.io.results_summary import (
    SUMMARY_ATTR,
    SUMMARY_INDEX,
    result_summary_text,
    summary_text,
    write_index,
)
from lmopt.io.safe_files import (
    TMP_SUFFIX,
    fsync_dir,
    remove_file,
    remove_stale_temporaries,
    safe_temporary,
    written_from_memory,
)

__all__ = [
    "ResultsLock",
    "ResultsWriter",
    "create_results_file",
    "lock_path",
    "open_for_resume",
    "remove_stale_temporaries",
    "safe_temporary",
    "write_network",
    "written_from_memory",
]

_VERSION_KEYS = ("numpy", "scipy", "nlopt", "h5py")
_STR = h5py.string_dtype("utf-8")


# ----------------------------------------------------------------------------- creating


def _library_versions(versions: dict[str, str]) -> dict[str, str]:
    """Versions by library name; missing ones are looked up without importing."""
    out: dict[str, str] = {}
    for key, value in versions.items():
        name = key.removesuffix("_version")
        if name != "lmopt":
            out[name] = str(value)
    for name in _VERSION_KEYS:
        if name not in out:
            try:
                out[name] = importlib.metadata.version(name)
            except importlib.metadata.PackageNotFoundError:
                out[name] = "not installed"
    return out


def create_results_file(
    path: str | os.PathLike[str],
    *,
    config_text: str,
    config_sha256: str,
    seed: int,
    command_line: str,
    versions: dict[str, str],
    overwrite: bool = False,
    attributes: dict[str, str] | None = None,
) -> None:
    """Create an empty results file, or check an existing one for resuming.

    Parameters
    ----------
    path:
        The results file.
    config_text:
        The YAML configuration text, stored as the dataset ``/config``.
    config_sha256:
        SHA-256 (hex) of the configuration, stored as a root attribute and compared
        when the file exists.
    seed:
        The run's random seed.
    command_line:
        The command line of the run.
    versions:
        Library versions by name, e.g. ``{"numpy": "2.0.1", "nlopt": "2.7.1"}``
        (keys may also be spelt ``"numpy_version"``); ``lmopt`` is taken from the
        package. Missing entries among numpy, scipy, nlopt and h5py are read from
        the installed package metadata.
    overwrite:
        Replace an existing file (and drop its part files). When ``False`` an
        existing file is left unchanged (the resume case) after checking it is a
        results file of the same configuration.
    attributes:
        Further root attributes (text), written and checksummed with the others, e.g.
        what :mod:`lmopt.optimisation.uptodate` compares.

    Raises
    ------
    InputError
        The folder does not exist, or (``overwrite=False``) the existing file is
        not a readable lmopt results file or has a different ``config_sha256``.
    """
    path = os.fspath(path)
    if os.path.exists(path) and not overwrite:
        with open_results(path) as f:
            check_config(f, path, config_sha256)
        return
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise InputError(f"cannot create the results file: no folder {folder}", file=path)
    if os.path.isdir(path) and not os.path.islink(path):
        raise InputError("cannot create the results file: a folder of that name exists", file=path)
    with written_from_memory(path) as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = np.int64(FORMAT_VERSION)
        f.attrs["lmopt_version"] = _lmopt_version
        f.attrs["created_utc"] = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
        f.attrs["command_line"] = str(command_line)
        f.attrs["config_sha256"] = str(config_sha256)
        f.attrs["seed"] = np.int64(seed)
        for name, version in _library_versions(versions).items():
            f.attrs[f"{name}_version"] = version
        for name, text in (attributes or {}).items():
            f.attrs[name] = str(text)
        f.create_dataset("config", data=str(config_text), dtype=_STR)
        f.create_group("networks", track_order=True)
    _drop_parts(path)  # parts of a replaced file must not be read as its networks


def open_for_resume(path: str | os.PathLike[str], config_sha256: str) -> set[str]:
    """Names of the networks already completely written (main file and part files).

    Parameters
    ----------
    path:
        The results file.
    config_sha256:
        SHA-256 (hex) of the current configuration; it must match the file's.

    Returns
    -------
    set of str
        Names of the complete networks (to be skipped when resuming).

    Raises
    ------
    InputError
        The file is missing, not a readable lmopt results file, or was written
        for a different configuration.
    """
    path = os.fspath(path)
    with open_results(path) as f:
        check_config(f, path, config_sha256)
        complete, _ = complete_names(f)
    names = set(complete)
    names.update(read_results(path).networks)
    return names


# ----------------------------------------------------------------------------- one network


def _check_link_name(name: str, what: str) -> None:
    if not name or "/" in name or name in (".", ".."):
        raise ValueError(f"{what} {name!r} cannot be an HDF5 group name (empty, '/', '.')")


def _validate(result: NetworkResult) -> None:
    """Catch inconsistent results before touching the file (driver bugs)."""
    _check_link_name(result.name, "network name")
    n = len(result.element_names)
    for label in ("units", "lower", "upper", "best_values"):
        if len(getattr(result, label)) != n:
            raise ValueError(
                f"network {result.name}: {label} has {len(getattr(result, label))} entries, "
                f"element_names has {n}"
            )
    if result.baseline_values is not None and len(result.baseline_values) != len(
        result.baseline_element_names
    ):
        raise ValueError(
            f"network {result.name}: baseline_values and baseline_element_names differ in length"
        )
    n_eval = len(result.history_cost)
    if len(result.history_feasible) != n_eval or len(result.history_values) != n_eval:
        raise ValueError(
            f"network {result.name}: history_values, history_cost and history_feasible "
            "differ in length"
        )
    for stage in result.stages:
        _check_link_name(stage.name, "stage name")
    for key in result.extra:
        _check_link_name(key, "extra dataset name")


def _write_strings(group: h5py.Group, name: str, values: list[str]) -> None:
    group.create_dataset(name, data=np.array([str(v) for v in values], dtype=object), dtype=_STR)


def _write_array(group: h5py.Group, name: str, value: Any) -> None:
    array = np.asarray(value)
    if array.dtype.kind in "USO":
        group.create_dataset(name, data=array.astype(str).astype(object), dtype=_STR)
    else:
        group.create_dataset(name, data=array)


def _write_history(group: h5py.Group, result: NetworkResult) -> None:
    history = group.create_group("history")
    n_el = len(result.element_names)
    cost = np.asarray(result.history_cost, dtype=np.float64).reshape(-1)
    values = np.asarray(result.history_values, dtype=np.float64).reshape(len(cost), n_el)
    feasible = np.asarray(result.history_feasible, dtype=bool).reshape(-1)
    rows = max(1, min(len(cost), max(1, 65536 // max(1, n_el))))
    for name, data, chunks in (
        ("values", values, (rows, max(1, n_el))),
        ("cost", cost, (rows,)),
        ("feasible", feasible, (rows,)),
    ):
        history.create_dataset(
            name,
            data=data,
            maxshape=(None,) * data.ndim,
            chunks=chunks,
            compression="gzip",
            shuffle=True,
        )


def _write_stages(group: h5py.Group, result: NetworkResult) -> None:
    stages = group.create_group("stages", track_order=True)
    for index, stage in enumerate(result.stages):
        g = stages.create_group(f"{index}_{stage.name}")
        g.create_dataset("best_values", data=np.asarray(stage.best_values, dtype=np.float64))
        g.attrs["algorithm"] = str(stage.algorithm)
        g.attrs["status"] = str(stage.status)
        g.attrs["message"] = str(stage.message)
        g.attrs["best_cost"] = float(stage.best_cost)
        g.attrs["n_evaluations"] = np.int64(stage.n_evaluations)
        g.attrs["wall_s"] = float(stage.wall_s)


def _write_network_group(group: h5py.Group, result: NetworkResult) -> None:
    """Write all of a network except the ``complete`` attribute."""
    _write_strings(group, "element_names", result.element_names)
    _write_strings(group, "units", result.units)
    for name in ("lower", "upper", "best_values"):
        group.create_dataset(name, data=np.asarray(getattr(result, name), dtype=np.float64))
    if result.baseline_values is not None:
        group.create_dataset(
            "baseline_values", data=np.asarray(result.baseline_values, dtype=np.float64)
        )
    _write_strings(group, "baseline_element_names", result.baseline_element_names)
    _write_stages(group, result)
    _write_history(group, result)
    response = group.create_group("response")
    if result.frequency_hz is not None:
        response.create_dataset(
            "frequency_hz", data=np.asarray(result.frequency_hz, dtype=np.float64)
        )
    for name, value in (
        ("baseline", result.response_baseline),
        ("optimum", result.response_optimum),
    ):
        if value is not None:
            response.create_dataset(name, data=np.asarray(value, dtype=np.complex128))
    if result.poles is not None:
        group.create_dataset("poles", data=np.asarray(result.poles, dtype=np.complex128))
    if result.baseline_poles is not None:
        group.create_dataset(
            "baseline_poles", data=np.asarray(result.baseline_poles, dtype=np.complex128)
        )
    if result.admittance_num is not None:
        adm = group.create_group("admittance")
        adm.attrs["description"] = (
            "Y(s) = num(s) / den(s): force (N) / relative velocity (m/s), s in rad/s, "
            "coefficients highest power first"
        )
        for name in ("num", "den", "baseline_num", "baseline_den"):
            attr = ("baseline_" if name.startswith("baseline") else "") + "admittance_"
            value = getattr(result, attr + name.removeprefix("baseline_"))
            if value is not None:
                adm.create_dataset(name, data=np.asarray(value, dtype=np.float64))
    if result.spectrum is not None:
        sp = result.spectrum
        g = group.create_group("spectrum")
        for name in ("unit", "rms_unit", "operating_point", "description"):
            g.attrs[name] = str(getattr(sp, name))
        g.create_dataset("frequency_hz", data=np.asarray(sp.frequency_hz, dtype=np.float64))
        g.create_dataset("psd_baseline", data=np.asarray(sp.psd_baseline, dtype=np.float64))
        g.create_dataset("psd_optimum", data=np.asarray(sp.psd_optimum, dtype=np.float64))
    extra = group.create_group("extra", track_order=True)
    for key, value in result.extra.items():
        _write_array(extra, key, value)
    if "group_names" in result.extra:  # device groups: which network each group holds
        group.attrs["groups"] = [str(g) for g in result.extra["group_names"]]
        group.attrs["group_networks"] = [str(g) for g in result.extra["group_networks"]]
    _write_units(group, result)
    for name in ("expression", "status", "message", "cost_name", "cost_unit", "baseline_network"):
        group.attrs[name] = str(getattr(result, name))
    for name in ("best_cost", "baseline_cost", "improvement_pct", "wall_s"):
        group.attrs[name] = float(getattr(result, name))
    group.attrs["n_evaluations"] = np.int64(result.n_evaluations)
    group.attrs["seed"] = np.int64(result.seed)
    # what a summary read of the group gives: from memory, else read back (an unusual dtype)
    text = result_summary_text(result) or summary_text(result.name, group)
    if text is not None:
        group.attrs.create(SUMMARY_ATTR, text, dtype=_STR)


def _extra_unit(result: NetworkResult, key: str, dataset: h5py.Dataset) -> str:
    """The unit of ``extra/<key>``: given by the result, else from the name's suffix."""
    if key in result.extra_units:
        return result.extra_units[key]
    return derived_extra_unit(key, dataset, result.cost_unit)


def _write_units(group: h5py.Group, result: NetworkResult) -> None:
    """A ``units`` attribute on every dataset of a network group."""
    per_element = np.array([str(u) for u in result.units], dtype=object)
    baseline_units = np.array(
        [_unit_of_name(result, n) for n in result.baseline_element_names], dtype=object
    )
    fixed = {
        "element_names": "",
        "units": "",
        "baseline_element_names": "",
        "history/cost": result.cost_unit,
        "history/feasible": "1",
        "response/frequency_hz": "Hz",
        "poles": "rad/s",
        "baseline_poles": "rad/s",
        "admittance/num": "Ns/m (Y = num/den, s in rad/s)",
        "admittance/den": "1 (Y = num/den, s in rad/s)",
        "admittance/baseline_num": "Ns/m (Y = num/den, s in rad/s)",
        "admittance/baseline_den": "1 (Y = num/den, s in rad/s)",
        "spectrum/frequency_hz": "Hz",
    }
    if result.spectrum is not None:
        fixed["spectrum/psd_baseline"] = result.spectrum.unit
        fixed["spectrum/psd_optimum"] = result.spectrum.unit
    response_unit = result.extra_units.get("response", f"{result.cost_unit} per unit input")
    fixed["response/baseline"] = response_unit
    fixed["response/optimum"] = response_unit

    def visit(name: str, obj: Any) -> None:
        if not isinstance(obj, h5py.Dataset):
            return
        _str_dt = h5py.string_dtype("utf-8")
        if name in fixed:
            obj.attrs.create("units", fixed[name], dtype=_str_dt)
        elif name in ("lower", "upper", "best_values", "history/values") or (
            name.startswith("stages/") and name.endswith("/best_values")
        ):
            obj.attrs.create("units", per_element, dtype=_str_dt)
        elif name == "baseline_values":
            obj.attrs.create("units", baseline_units, dtype=_str_dt)
        elif name.startswith("extra/"):
            obj.attrs.create("units", _extra_unit(result, name[6:], obj), dtype=_str_dt)
        else:
            obj.attrs.create("units", "", dtype=_str_dt)

    group.visititems(visit)


def _unit_of_name(result: NetworkResult, name: str) -> str:
    """SI unit of a baseline element from its name's type letter (k, c, b)."""
    if name in result.element_names:
        return str(result.units[result.element_names.index(name)])
    return {"k": "N/m", "c": "Ns/m", "b": "kg"}.get(name[:1], "")


# ----------------------------------------------------------------------------- part files


def part_name(network: str) -> str:
    """The part file of a network: a hash of its name (any name, any file system)."""
    return hashlib.sha256(network.encode("utf-8")).hexdigest()[:24] + ".h5"


def _ensure_parts_folder(path: str) -> str:
    folder = parts_folder(path)
    try:
        os.mkdir(folder, 0o755)
    except FileExistsError:
        pass
    st = os.lstat(folder)
    if not stat.S_ISDIR(st.st_mode):
        raise InputError(
            f"{folder} exists and is not a folder (a link or a file); expected lmopt's own "
            "folder of part files there. Remove it",
            file=path,
        )
    return folder


def _drop_parts(path: str) -> None:
    """Delete the part files of ``path`` and their folder (after a merge or an overwrite)."""
    folder = parts_folder(path)
    try:
        st = os.lstat(folder)
    except FileNotFoundError:
        return
    if not stat.S_ISDIR(st.st_mode):
        return
    for entry in os.listdir(folder):
        if entry.endswith(".h5") or entry.endswith(TMP_SUFFIX):
            remove_file(os.path.join(folder, entry))
    with contextlib.suppress(OSError):
        os.rmdir(folder)
    fsync_dir(os.path.dirname(os.path.abspath(path)))


class ResultsWriter:
    """Adds finished networks to a results file at a cost independent of its size.

    Parameters
    ----------
    path:
        An existing results file (see :func:`create_results_file`); the caller
        holds its :class:`ResultsLock`.
    config_sha256:
        The configuration hash, stored in every part file.
    """

    def __init__(self, path: str | os.PathLike[str], config_sha256: str | None = None) -> None:
        self.path = os.fspath(path)
        if config_sha256 is None:
            with open_results(self.path) as f:
                config_sha256 = str(f.attrs.get("config_sha256", ""))
        self.config_sha256 = config_sha256
        parts = list_parts(self.path)
        self._sequence = 1 + max((seq for seq, _ in parts), default=0)

    def add(self, result: NetworkResult) -> str:
        """Write one network as a part file (replacing an earlier one of the same name).

        Returns the part file's path. Raises ``ValueError`` for an inconsistent
        result (nothing is written) and ``OSError`` when the disk refuses.
        """
        _validate(result)
        folder = _ensure_parts_folder(self.path)
        target = os.path.join(folder, part_name(result.name))
        try:
            self._write_part(target, result)
        except BaseException:
            with contextlib.suppress(OSError):
                os.rmdir(folder)  # only when empty: nothing else was written
            raise
        self._sequence += 1
        return target

    def _write_part(self, target: str, result: NetworkResult) -> None:
        with written_from_memory(target) as f:
            f.attrs["format"] = PART_FORMAT
            f.attrs["format_version"] = np.int64(FORMAT_VERSION)
            f.attrs["config_sha256"] = self.config_sha256
            f.attrs["sequence"] = np.int64(self._sequence)
            group = f.create_group("networks").create_group(result.name)
            _write_network_group(group, result)
            group.attrs["complete"] = True
            integrity.stamp(group)  # every dataset and attribute, read back

    def merge(self) -> int:
        """Fold every part file into the main file (one copy of it); returns how many.

        The main file is copied to a safe temporary file, the parts' groups are
        added in the order written, the copy replaces the main file, and only then
        are the parts deleted.
        """
        damaged = integrity.damaged_parts(parts_folder(self.path))
        if damaged:  # a damaged part stays where it is, named; nothing is merged or deleted
            raise InputError(
                f"a part file is damaged ({damaged[0]}); the parts were not merged. `lmopt "
                "compare --salvage` names the damage and reads the intact networks",
                file=self.path,
            )
        parts = list_parts(self.path)
        if not parts:
            _drop_parts(self.path)
            return 0
        with written_from_memory(self.path, source=self.path) as f:
            networks = f.get("networks")
            if networks is None:
                networks = f.create_group("networks", track_order=True)
            for _seq, part in parts:
                with open_h5(part, "r") as p:
                    for name in p["networks"]:
                        if name in networks:
                            del networks[name]
                        p.copy(p["networks"][name], networks, name=name)
            _write_index(f)
        _drop_parts(self.path)
        return len(parts)


def _write_index(f: h5py.File) -> None:
    """The merged file's ``/summary_index``; none when a group cannot be summarised.

    A group the index cannot read (a damaged group of an older run) leaves the
    file without an index: the merge still succeeds and readers read the groups
    one by one, where the damage is reported.
    """
    try:
        write_index(f)
    except (OSError, KeyError, ValueError, RuntimeError, TypeError, IndexError):
        if SUMMARY_INDEX in f:
            del f[SUMMARY_INDEX]


def write_network(path: str | os.PathLike[str], result: NetworkResult) -> None:
    """Add one network to a results file, replacing a network of the same name.

    A convenience for single writes: the network is written as a part file and
    merged at once, so afterwards the main file alone holds it (a copy of the whole
    file: use :class:`ResultsWriter` for many networks). An exception at any
    point leaves the file as it was or with the network added, never unreadable.

    Raises
    ------
    InputError
        ``path`` is not a readable lmopt results file.
    ValueError
        ``result`` is inconsistent (lengths differ, a name cannot be a group name).
    """
    path = os.fspath(path)
    _validate(result)
    with open_results(path):
        pass
    writer = ResultsWriter(path)
    writer.add(result)
    writer.merge()
