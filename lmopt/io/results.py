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
    ``format_version = 1``: files without them read with those fields ``None``.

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

Four modules, each importing only those before it: :mod:`lmopt.io.results_format`
(the constants, the dataclasses, opening a file, reading one group),
:mod:`lmopt.io.results_summary` (the summary JSON and the index), this module
(reading a whole file: :func:`read_results`) and :mod:`lmopt.io.results_store`
(writing: :func:`~lmopt.io.results_store.write_network`,
:class:`~lmopt.io.results_store.ResultsWriter`, the lock).
"""

from __future__ import annotations

import os

import h5py

from lmopt.errors import InputError
from lmopt.io.integrity import Findings
from lmopt.io.results_format import (
    CORRUPT,
    FORMAT,
    FORMAT_VERSION,
    PART_FORMAT,
    SUPPORTED_FORMAT_VERSIONS,
    NetworkResult,
    ResultsFile,
    Spectrum,
    StageResult,
    list_parts,
    network_groups,
    open_h5,
    open_results,
    parts_folder,
    read_attr,
    read_network,
    short_h5_error,
    to_str,
)
from lmopt.io.results_summary import read_index, read_summary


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
    found: Findings | None = None,
) -> None:
    folder = parts_folder(path)
    if os.path.islink(folder) or not os.path.isdir(folder):
        return
    read = read_summary if summary else read_network
    parts = []
    for entry in os.listdir(folder):
        if not entry.endswith(".h5") or entry.startswith("."):
            continue
        part = os.path.join(folder, entry)
        try:
            f = open_h5(part, "r")
        except FileNotFoundError:
            raise _PartVanishedError from None
        except OSError as exc:
            if found is not None:
                found.unopenable_part(part, exc)  # lmopt's name: damaged; else foreign
            continue  # not HDF5: not lmopt's
        with f:
            if to_str(read_attr(f, "format", "")) != PART_FORMAT:
                continue
            if to_str(read_attr(f, "config_sha256", "")) != config_sha256:
                continue  # left over from another configuration's file of that name
            skip = found.check_part(f, part) if found is not None else frozenset()
            seq = int(read_attr(f, "sequence", 0))
            for name, group in f.get("networks", {}).items():
                if name in skip:
                    continue
                if bool(read_attr(group, "complete", False)):
                    try:
                        parts.append((seq, name, read(name, group)))
                    except CORRUPT as exc:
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
    with open_results(path) as f:  # opened first: a merge after this point keeps the parts
        found = Findings(path, salvage)
        skip = found.check_main(f)
        try:
            a = f.attrs
            versions = {
                key.removesuffix("_version"): to_str(a[key])
                for key in a
                if key.endswith("_version") and key not in ("format_version", "lmopt_version")
            }
            if "networks" not in f:  # every results file is created with the group
                raise KeyError("the 'networks' group is missing")
            networks, incomplete = _read_main(
                f, path, summary, skip=skip, use_index=not found.damaged, found=found
            )
            sha = to_str(a.get("config_sha256", ""))
            _read_parts(path, sha, networks, incomplete, summary, found)
            if not _still_current(f, path):  # a merge replaced the file and removed parts
                raise _PartVanishedError
            config = f["config"].asstr()[()] if "config" in f else ""
            return ResultsFile(
                path=path,
                format_version=int(a["format_version"]),
                lmopt_version=to_str(a.get("lmopt_version", "")),
                created_utc=to_str(a.get("created_utc", "")),
                command_line=to_str(a.get("command_line", "")),
                config_sha256=to_str(a.get("config_sha256", "")),
                seed=int(a.get("seed", -1)),
                versions=versions,
                config_text=to_str(config),
                networks=networks,
                incomplete=incomplete,
                **found.outcome(),
            )
        except CORRUPT as exc:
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
    found: Findings | None = None,
) -> tuple[dict[str, NetworkResult], list[str]]:
    """The complete networks of the main file by name and the incomplete names, in file order.

    A summary read takes the merge's ``/summary_index`` when it matches the groups,
    else each group's ``summary`` attribute, else its datasets
    (:mod:`lmopt.io.results_summary`). The networks in ``skip`` (found damaged) are left
    out; ``use_index`` is false when the file failed its checksum. A salvaging read
    (``found.salvage``) records a network h5py cannot read and goes on.
    """
    if summary and use_index:
        indexed = read_index(f)
        if indexed is not None:
            return indexed
    read = read_summary if summary else read_network
    complete, incomplete = network_groups(f, skip)
    networks = {}
    for name, group in complete:
        try:
            networks[name] = read(name, group)
        except CORRUPT as exc:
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


__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "PART_FORMAT",
    "SUPPORTED_FORMAT_VERSIONS",
    "NetworkResult",
    "ResultsFile",
    "Spectrum",
    "StageResult",
    "list_parts",
    "parts_folder",
    "read_results",
]
