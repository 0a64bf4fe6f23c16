"""Running one fuzz case in-process and judging it: the four promises of issue 26.

Every case must exit 0, 1 or 2, print no traceback, finish within :data:`TIME_LIMIT_S`
(a timer interrupts it) without raising the process's peak memory by more than
:data:`MEMORY_LIMIT_MB` (in a long test session the peak may predate the case), and
write nothing outside its ``-o`` folder (``check`` writes nothing at all): the case's
folder, the shipped configs and network files are compared before and after.
"""

from __future__ import annotations

import contextlib
import resource
import signal
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from fuzz_mutations import ROOT, Case
from support import invoke

TIME_LIMIT_S = 120.0
"""The longest a case may take (check of the vehicle config: ~5 s on a loaded machine)."""

MEMORY_LIMIT_MB = 3000.0
"""The largest the process may grow to (peak resident set) while running cases."""


@dataclass
class Outcome:
    """What one case did; ``failure`` is empty when it kept every promise."""

    case: Case
    exit_code: int | None
    seconds: float
    failure: str = ""
    stderr: str = ""


class _Timeout(BaseException):
    """Raised by the timer inside a case that runs too long (not an Exception: never caught
    by lmopt's handlers as an error of its own)."""


@contextlib.contextmanager
def _time_limit(seconds: float) -> Iterator[None]:
    def handler(signum: int, frame: object) -> None:
        raise _Timeout

    old = signal.signal(signal.SIGALRM, handler)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def _snapshot(*folders: Path, skip: Path | None = None) -> dict[str, tuple[int, int]]:
    out = {}
    for folder in folders:
        for p in folder.rglob("*"):
            if skip is not None and (p == skip or skip in p.parents):
                continue
            try:
                st = p.lstat()
            except OSError:
                continue
            out[str(p)] = (st.st_size, st.st_mtime_ns)
    return out


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_case(case: Case, folder: Path) -> Outcome:
    """Write ``case`` into ``folder`` (empty), run its command, judge the four promises."""
    config = case.write(folder)
    out = folder / "out"
    shipped = (ROOT / "configs", ROOT / "networks")
    before = _snapshot(folder, *shipped, skip=out)
    args: tuple = ("check", config)
    if case.command == "optimise":
        args = ("optimise", config, "-o", out, "--quick", "-j", "1")
    peak_before = _peak_mb()
    t0 = time.perf_counter()
    try:
        with _time_limit(TIME_LIMIT_S):
            result = invoke(*args)
    except _Timeout:
        return Outcome(case, None, time.perf_counter() - t0, f"over {TIME_LIMIT_S:.0f} s")
    seconds = time.perf_counter() - t0
    text = result.output + result.stderr
    failure = ""
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        failure = f"raised {type(result.exception).__name__}: {result.exception}"[:300]
    elif result.exit_code not in (0, 1, 2):
        failure = f"exit status {result.exit_code}"
    elif "Traceback" in text:
        failure = "printed a traceback"
    elif _peak_mb() - peak_before > MEMORY_LIMIT_MB:  # the high-water mark this case raised
        failure = f"process grew by {_peak_mb() - peak_before:.0f} MB to {_peak_mb():.0f} MB"
    else:
        after = _snapshot(folder, *shipped, skip=out)
        changed = sorted(set(before.items()) ^ set(after.items()))
        if changed:
            failure = f"wrote outside -o: {changed[0][0]}"
    return Outcome(case, result.exit_code, seconds, failure, result.stderr[-500:])
