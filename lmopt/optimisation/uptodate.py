"""Whether a results file is up to date with its configuration, as ``make`` would judge it.

``lmopt optimise`` run again on an unchanged configuration whose results file is
complete has nothing to do: it says so and exits 0. "Unchanged" means the same
configuration text, the same content of every file it names (model exports,
network files, track geometry: :func:`inputs_sha256`) and the same run options
(``--quick``, ``--pareto``: :func:`run_options`), all stored as root attributes of
the results file when it is created. "Complete" means every network of the
configuration written completely and none ``failed``. A changed configuration or
input still needs ``--overwrite`` (or ``--resume``, or another output folder).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from pathlib import Path
from typing import Any

import h5py

__all__ = ["INPUTS_ATTR", "OPTIONS_ATTR", "inputs_sha256", "run_options", "stamp", "up_to_date"]

INPUTS_ATTR = "inputs_sha256"
"""Root attribute: :func:`inputs_sha256` of the run that created the file."""

OPTIONS_ATTR = "run_options"
"""Root attribute: :func:`run_options` (JSON) of the run that created the file."""


def _paths(value: Any, out: set[Path]) -> None:
    """Every :class:`~pathlib.Path` held anywhere in a configuration's dataclasses."""
    if isinstance(value, Path):
        out.add(value)
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            if f.name != "path":  # the configuration file itself: its text is hashed
                _paths(getattr(value, f.name), out)
    elif isinstance(value, dict):
        for v in value.values():
            _paths(v, out)
    elif isinstance(value, list | tuple | set | frozenset):
        for v in value:
            _paths(v, out)


def inputs_sha256(config: Any, networks: Any = ()) -> str:
    """SHA-256 of the configuration text and of every file it names (folders skipped),
    plus the source files of ``networks`` (:class:`~lmopt.Network` objects)."""
    paths: set[Path] = set()
    _paths(config, paths)
    for net in networks:
        if getattr(net, "source", ""):
            paths.add(Path(net.source))
    h = hashlib.sha256(str(config.text).encode("utf-8"))
    for p in sorted(paths, key=str):
        h.update(str(p).encode("utf-8") + b"\0")
        if p.is_file():
            with open(p, "rb") as fh:
                for chunk in iter(lambda: fh.read(1 << 20), b""):
                    h.update(chunk)
        h.update(b"\0")
    return h.hexdigest()


def run_options(quick: bool, pareto: tuple[str, int] | None) -> str:
    """The options that change a run's results, as stored (JSON)."""
    return json.dumps({"quick": bool(quick), "pareto": None if pareto is None else list(pareto)})


def stamp(inputs: str, options: str) -> dict[str, str]:
    """The root attributes of a new results file that :func:`up_to_date` compares."""
    return {INPUTS_ATTR: inputs, OPTIONS_ATTR: options}


def up_to_date(path: str | os.PathLike[str], names: list[str], inputs: str, options: str) -> bool:
    """The results file holds every network of ``names`` complete (none ``failed``),
    written from the same inputs and options. False when anything differs or the
    file cannot be read (the caller then refuses to touch it without ``--overwrite``)."""
    from lmopt.io.results import read_results

    try:
        with h5py.File(path, "r") as f:
            same = (
                str(f.attrs.get(INPUTS_ATTR, "")) == inputs
                and str(f.attrs.get(OPTIONS_ATTR, "")) == options
            )
        if not same:
            return False
        stored = read_results(path, summary=True)
    except Exception:
        return False
    if stored.incomplete:
        return False
    return all(n in stored.networks and stored.networks[n].status != "failed" for n in names)
