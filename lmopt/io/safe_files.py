"""Safe files: temporaries created exclusively beside their target, synced and renamed.

A results file is only ever replaced whole. :func:`safe_temporary` creates a temporary
file with :func:`tempfile.mkstemp` (exclusive create, random name, never through a symbolic
link) in the folder of its target; :func:`written_from_memory` builds an HDF5 file in memory,
stamps its checksums (:mod:`lmopt.io.integrity`) and writes the image through the
temporary's own descriptor, so HDF5 never opens a file for writing on the disk (a full or
read-only disk is a plain ``OSError``); :func:`publish` syncs it and renames it onto the
target; :func:`remove_stale_temporaries` removes what a killed writer left.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator

import h5py

from lmopt.errors import InputError
from lmopt.io import integrity
from lmopt.io.results_format import (
    parts_folder,
)

__all__ = [
    "TMP_SUFFIX",
    "fsync_dir",
    "fsync_fd",
    "publish",
    "remove_file",
    "remove_stale_temporaries",
    "require_intact",
    "safe_temporary",
    "written_from_memory",
]

TMP_SUFFIX = ".lmopt-tmp"
"""The suffix of every temporary file lmopt writes."""


def fsync_fd(fd: int) -> None:
    with contextlib.suppress(OSError):
        os.fsync(fd)


def fsync_dir(folder: str) -> None:
    """Make a rename durable (POSIX); ignored where folders cannot be opened."""
    try:
        fd = os.open(folder or ".", os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        fsync_fd(fd)
    finally:
        os.close(fd)


def remove_file(path: str) -> None:
    with contextlib.suppress(OSError):
        os.unlink(path)


@contextlib.contextmanager
def safe_temporary(target: str) -> Iterator[tuple[str, int]]:
    """A new, empty temporary file next to ``target``: ``(path, fd)``, removed on error.

    The name is random (``.<target name>.<random>.lmopt-tmp``), created exclusively
    (``O_CREAT | O_EXCL``, so never through an existing file or symbolic link),
    with the permissions open() gives (0666 less the umask), in ``target``'s folder (so the
    final ``os.replace`` is a rename within one file system). The caller renames it onto
    ``target`` or it is removed when the block raises.
    """
    folder = os.path.dirname(os.path.abspath(target))
    fd, tmp = tempfile.mkstemp(
        prefix=f".{os.path.basename(target)}.", suffix=TMP_SUFFIX, dir=folder
    )
    try:
        mask = os.umask(0o022)  # read and restored at once: a file as open() would create it
        os.umask(mask)
        os.fchmod(fd, 0o666 & ~mask)
        yield tmp, fd
    except BaseException:
        remove_file(tmp)
        raise
    finally:
        with contextlib.suppress(OSError):
            os.close(fd)


@contextlib.contextmanager
def written_from_memory(target: str, source: str | None = None) -> Iterator[h5py.File]:
    """An HDF5 file built in memory and written onto ``target`` at the end of the block.

    HDF5 never writes to the disk itself: the file lives in HDF5's in-memory (core)
    driver, a copy of ``source`` when given (opened read and write, the original left
    unchanged), else empty. When the block ends without an exception its image is
    written to a :func:`safe_temporary` beside ``target`` with plain ``os.write``,
    synced and renamed onto ``target``; when the block raises, nothing is written. A
    full or read-only disk is therefore an ``OSError`` of that write, the rename or the
    sync, with no HDF5 handle left on a file whose write failed (such a handle crashes
    the interpreter at exit, status -11, after the error is reported).

    Memory: the file and its image at once (benchmarks/README.md has the figures).

    Checksums (:mod:`lmopt.io.integrity`): the root's attributes and ``/config`` are
    stamped before the image is taken, and the file on the disk is a 512-byte header
    holding the image's CRC-32 (an HDF5 user block) followed by the image. A ``source``
    that fails its own checksum is refused (``InputError``), never copied.
    """
    kind = "r+" if source is not None else "w"
    if source is not None:
        require_intact(source)  # a copy would carry the damage under a new checksum
    name = source if source is not None else f"{target}.{os.urandom(8).hex()}.in-memory"
    f = h5py.File(name, kind, driver="core", backing_store=False, locking=False)
    try:
        yield f
        integrity.stamp(f, root=True)  # the root's attributes and /config
        f.flush()  # the image is complete only after a flush
        image = memoryview(f.id.get_file_image())  # without a user block, wherever read from
    finally:
        f.close()
    header = integrity.file_header(image)  # the file's checksum, in its HDF5 user block
    with safe_temporary(target) as (tmp, fd):
        for data in (memoryview(header), image):
            while data:
                data = data[os.write(fd, data) :]
        publish(tmp, fd, target)


def require_intact(path: str) -> None:
    """Refuse to copy a file that fails its checksum (an older lmopt's file passes)."""
    check = integrity.check_file(path)
    if check.status == "damaged":
        raise InputError(
            f"the results file is damaged ({check.problem}); it was left unchanged. "
            "`lmopt compare --salvage` names the damage and reads the intact networks",
            file=path,
        )


def publish(tmp: str, fd: int, target: str) -> None:
    """Sync ``tmp``, rename it onto ``target`` (a link there is replaced, not followed)."""
    os.fsync(fd)
    os.replace(tmp, target)
    fsync_dir(os.path.dirname(os.path.abspath(target)))


def remove_stale_temporaries(path: str | os.PathLike[str]) -> list[str]:
    """Delete the temporary files a killed writer of ``path`` left; returns their paths.

    Only this results file's own temporaries are touched: regular files named
    ``.<name>.h5.<random>.lmopt-tmp`` beside it (:func:`safe_temporary`) and
    ``.<part>.h5.<random>.lmopt-tmp`` in its part folder. The caller holds the
    results file's :class:`ResultsLock`, so no live writer owns them.
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    prefix = f".{os.path.basename(path)}."
    removed = []
    places = [(folder, prefix)]
    parts = parts_folder(path)
    if os.path.isdir(parts) and not os.path.islink(parts):
        places.append((parts, "."))
    for where, start in places:
        try:
            entries = os.listdir(where)
        except OSError:
            continue
        for entry in entries:
            if not (entry.startswith(start) and entry.endswith(TMP_SUFFIX)):
                continue
            full = os.path.join(where, entry)
            try:
                if not stat.S_ISREG(os.lstat(full).st_mode):
                    continue  # a link or a folder of that name is not lmopt's temporary
                os.unlink(full)
            except OSError:
                continue
            removed.append(full)
    if removed and len(places) > 1:
        with contextlib.suppress(OSError):
            os.rmdir(parts)  # only when empty: nothing else was there
    return removed
