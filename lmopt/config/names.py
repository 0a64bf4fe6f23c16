"""Names that become file names or HDF5 group and dataset names, and the rules they follow.

A results name (the top-level ``name``, by default the config file's stem) becomes
``<output-dir>/<name>.h5``: it must be a plain file name, so the results file can never
land outside the output folder. Network, element, output, operating point and device
names become group or dataset names inside the results file (and column names in
reports): they must be names HDF5 can hold as one path component.
"""

from __future__ import annotations

import unicodedata

from lmopt.errors import InputError, shown

__all__ = ["MAX_NAME_LENGTH", "check_file_name", "check_name"]

MAX_NAME_LENGTH = 100
"""The longest accepted name (characters)."""


def _problem(name: object) -> str | None:
    """Why ``name`` cannot be a name, or None when it can."""
    if not isinstance(name, str) or not name:
        return "a name must be a non-empty string"
    if len(name) > MAX_NAME_LENGTH:
        return f"a name has at most {MAX_NAME_LENGTH} characters (this one has {len(name)})"
    if name in (".", ".."):
        return "'.' and '..' name folders, not results"
    if "/" in name or "\\" in name:
        return "a name cannot contain '/' or '\\' (they separate folders and HDF5 groups)"
    if name != name.strip():
        return "a name cannot start or end with white space"
    bad = [c for c in name if unicodedata.category(c).startswith("C")]
    if bad:
        return f"a name cannot contain control characters (found {shown(bad[0])})"
    return None


def check_name(name: object, what: str, *, file: str | None = None, key: str | None = None) -> str:
    """Return ``name`` if it can be an HDF5 group or dataset name, else raise InputError.

    Parameters
    ----------
    name:
        The name given (a network, element, output, operating point or device name).
    what:
        What it names, for the message (e.g. ``"network"``).
    file, key:
        Where it came from.

    Raises
    ------
    InputError
        If it is empty, longer than :data:`MAX_NAME_LENGTH`, ``.`` or ``..``, holds ``/``,
        ``\\`` or a control character, or has white space at either end.
    """
    problem = _problem(name)
    if problem is not None:
        raise InputError(
            f"the {what} name {shown(name)} is not usable: {problem}; expected a plain name "
            "such as 'L4' or 'secondary_lateral'",
            file=file,
            key=key,
        )
    return name  # type: ignore[return-value]


def check_file_name(name: object, *, file: str | None = None, key: str | None = None) -> str:
    """Return ``name`` if ``<name>.h5`` is a plain file name in the output folder.

    Besides the rules of :func:`check_name`, a results name cannot start with ``.``
    (hidden files) or ``-`` (read as an option by other tools).

    Raises
    ------
    InputError
        Naming the key (``name``) and the file.
    """
    problem = _problem(name)
    if problem is None and str(name)[0] in ".-":
        problem = "a results name cannot start with '.' or '-'"
    if problem is not None:
        raise InputError(
            f"the results name {shown(name)} is not a plain file name: {problem}. The results "
            "are written to <output-dir>/<name>.h5, never elsewhere; expected a name such as "
            "'two_mass' (the output folder is chosen with -o)",
            file=file,
            key=key,
        )
    return name  # type: ignore[return-value]
