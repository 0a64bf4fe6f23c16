"""The run lock of a results file: an exclusive ``flock`` on ``<path>.lock``.

A run holds :class:`ResultsLock` for its whole duration; the lock file names the run
(pid, host, start, command line), so a second writer gets an
:class:`~lmopt.errors.InputError` naming the first. Readers take no lock.
"""

from __future__ import annotations

import contextlib
import datetime
import errno
import json
import os
import socket

from lmopt.errors import InputError

try:  # POSIX; elsewhere the lock is advisory only through the lock file's content
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

__all__ = ["ResultsLock", "lock_path"]


def lock_path(path: str | os.PathLike[str]) -> str:
    """The lock file of a results file: ``<path>.lock``."""
    return os.fspath(path) + ".lock"


class ResultsLock:
    """An exclusive lock on a results file for a whole run (``<path>.lock``, ``flock``).

    The lock file holds who took it (JSON: ``pid``, ``host``, ``started_utc``,
    ``command_line``), so a second writer's error names the run holding it. The
    kernel releases the lock when the holder dies, however it dies; a stale lock
    file is simply taken over. The file is opened without following a link.

    Parameters
    ----------
    path:
        The results file.
    command_line:
        Recorded in the lock file.

    Raises
    ------
    InputError
        Another run holds the lock, or the lock file cannot be created (e.g. a
        read-only folder; exit 2 before anything is written).
    """

    def __init__(self, path: str | os.PathLike[str], command_line: str = "") -> None:
        self.path = os.fspath(path)
        self.lock_file = lock_path(path)
        self._fd: int | None = None
        self._acquire(command_line)

    def _acquire(self, command_line: str) -> None:
        flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
        for _attempt in range(20):
            try:
                fd = os.open(self.lock_file, flags, 0o644)
            except OSError as exc:
                what = "is a symbolic link" if exc.errno == errno.ELOOP else f"({exc.strerror})"
                raise InputError(
                    f"cannot create the lock file {self.lock_file} {what}; expected a writable "
                    "output folder where lmopt may create <name>.h5.lock",
                    file=self.path,
                    key="--output-dir",
                ) from exc
            try:
                if fcntl is not None:
                    try:
                        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    except BlockingIOError:
                        holder = _describe_holder(fd)
                        raise InputError(
                            f"another lmopt run ({holder}) is writing this results file; "
                            "wait for it to finish, or write to another --output-dir "
                            "(`lmopt compare` can read the file meanwhile)",
                            file=self.path,
                        ) from None
                    except OSError as exc:
                        if exc.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS):
                            raise
                        # a file system without locks: the content still names the run
                # the holder before us may have removed the file after we opened it
                try:
                    same = os.path.samestat(os.fstat(fd), os.lstat(self.lock_file))
                except FileNotFoundError:
                    same = False
                if not same:
                    os.close(fd)
                    continue
                info = {
                    "pid": os.getpid(),
                    "host": socket.gethostname(),
                    "started_utc": datetime.datetime.now(datetime.UTC).isoformat(
                        timespec="seconds"
                    ),
                    "command_line": command_line,
                }
                os.ftruncate(fd, 0)
                os.pwrite(fd, (json.dumps(info) + "\n").encode("utf-8"), 0)
                self._fd = fd
                return
            except BaseException:
                with contextlib.suppress(OSError):
                    os.close(fd)
                raise
        raise InputError("could not take the lock file (it keeps changing)", file=self.lock_file)

    def release(self) -> None:
        """Remove the lock file and release the lock (idempotent)."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        with contextlib.suppress(OSError):
            if os.path.samestat(os.fstat(fd), os.lstat(self.lock_file)):
                os.unlink(self.lock_file)
        os.close(fd)

    def __enter__(self) -> ResultsLock:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _describe_holder(fd: int) -> str:
    try:
        info = json.loads(os.pread(fd, 4096, 0).decode("utf-8") or "{}")
    except (OSError, ValueError):
        info = {}
    if not info:
        return "holder unknown"
    cmd = str(info.get("command_line", ""))[:200]
    return (
        f"pid {info.get('pid', '?')} on host {info.get('host', '?')}, started "
        f"{info.get('started_utc', '?')}" + (f", `{cmd}`" if cmd else "")
    )
