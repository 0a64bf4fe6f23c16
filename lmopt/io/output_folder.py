"""The output folder: checked writable (with room to write) before anything runs.

A read-only folder or a full disk found at the start is bad input (exit 2, nothing
written); found midway, the run stops with exit 1 and the networks finished before
are kept (each is written to a copy that replaces the results file only when complete).
"""

from __future__ import annotations

import errno
import os
import tempfile
from pathlib import Path

from lmopt.errors import InputError

__all__ = [
    "PROBE_BYTES",
    "check_not_a_file",
    "check_output_folder",
    "check_parent_folder",
    "write_failure",
]

PROBE_BYTES = 64 * 1024
"""How much the start-up probe writes (and removes) in the output folder (bytes)."""

_WHY = {
    errno.EROFS: "the file system is read-only",
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
    errno.ENOSPC: "the disk is full",
    errno.EDQUOT: "the disk quota is exhausted",
}


def _reason(exc: OSError) -> str:
    return _WHY.get(exc.errno or 0, exc.strerror or str(exc))


def check_output_folder(folder: str | os.PathLike[str]) -> Path:
    """Create ``folder`` if needed and prove that files can be written there.

    A probe file of :data:`PROBE_BYTES` is created exclusively (random name), written,
    synced and removed.

    Returns
    -------
    pathlib.Path
        The folder.

    Raises
    ------
    InputError
        If the folder cannot be created or written (read-only, permission, full disk),
        naming the folder and the reason.
    """
    path = Path(folder)
    existed = path.exists()
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".lmopt-probe-", dir=path)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(b"\0" * PROBE_BYTES)
                f.flush()
                os.fsync(f.fileno())
        finally:
            os.unlink(probe)
    except OSError as exc:
        if not existed:
            try:
                path.rmdir()
            except OSError:
                pass
        raise InputError(
            f"cannot write results in this folder: {_reason(exc)}. Nothing was written; "
            "choose a writable folder with room for the results (-o) or free some space",
            file=str(path),
            key="--output-dir",
        ) from None
    return path


def write_failure(exc: BaseException) -> str | None:
    """A one-paragraph reason when ``exc`` (or its cause) is a failed write, else None."""
    seen: list[BaseException] = []
    cur: BaseException | None = exc
    while cur is not None and cur not in seen:
        seen.append(cur)
        if isinstance(cur, OSError) and cur.errno in _WHY:
            return _reason(cur)
        text = str(cur).lower()
        if isinstance(cur, OSError) and ("write" in text or "space" in text or "read-only" in text):
            return cur.strerror or str(cur).splitlines()[0][:200]
        cur = cur.__cause__ or cur.__context__
    return None


def check_parent_folder(output: str | os.PathLike[str]) -> None:
    """Raise InputError when the folder that is to hold the file ``output`` does not exist."""
    folder = Path(output).resolve().parent
    if not folder.is_dir():
        raise InputError(f"cannot write: no folder {folder}", file=str(output))


def check_not_a_file(folder: str | os.PathLike[str], holds: str) -> None:
    """Raise InputError when ``folder`` exists but is not a folder (``holds``: what it is for,
    e.g. ``"the results files"``)."""
    if Path(folder).exists() and not Path(folder).is_dir():
        raise InputError(
            f"is not a folder; expected the folder for {holds}",
            file=str(folder),
            key="--output-dir",
        )
