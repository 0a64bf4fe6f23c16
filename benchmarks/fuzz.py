"""The fuzz harness at scale (issue 26): N mutated cases, counted by class and outcome.

    python benchmarks/fuzz.py [--cases 10000] [--start 0] [--jobs 2] [--vehicle-share 50]

Case ``k`` is ``make_case(RandomChooser(k))`` of ``tests/fuzz/fuzz_mutations.py``: a
mutation of one class of a shipped config (the vehicle config one time in
``--vehicle-share``), its network files or its matrix files, run by ``lmopt check``
(one in 40 by ``lmopt optimise --quick``) in-process in a worker process
(``tests/fuzz/fuzz_harness.py``), each worker's address space capped at 4 GB.
Prints the cases, the classes, the exit statuses and every failure (an exit status
other than 0, 1, 2, a traceback, over the time or memory limit, a file written outside
``-o``) with its seed, so ``--start SEED --cases 1`` reruns it. Exit status 1 when a
case failed. ``--start`` and ``--cases`` split a long run into pieces.
"""

from __future__ import annotations

import argparse
import collections
import os
import resource
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "tests"), str(ROOT / "tests" / "fuzz")]
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

MEMORY_CAP = 4 << 30

BATCH = 200
"""Cases per pool of worker processes."""


def _init() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))
    import logging

    logging.getLogger("lmopt").setLevel(logging.ERROR)


def _run(args: tuple[int, int, int]) -> tuple[int, str, str, str, int | None, float, str]:
    seed, vehicle_share, optimise_share = args
    from fuzz_harness import run_case
    from fuzz_mutations import RandomChooser, make_case

    chooser = RandomChooser(seed)
    try:
        case = make_case(chooser, vehicle_share=vehicle_share, optimise_share=optimise_share)
    except BaseException as exc:  # the mutation itself failed: counted, never hidden
        return seed, "harness", "", "", None, 0.0, f"make_case: {type(exc).__name__}: {exc}"[:300]
    with tempfile.TemporaryDirectory() as tmp:
        try:
            out = run_case(case, Path(tmp))
            failure, code, seconds = out.failure, out.exit_code, out.seconds
        except BaseException as exc:  # the harness itself: counted, never hidden
            failure, code, seconds = f"harness: {type(exc).__name__}: {exc}"[:300], None, 0.0
    return seed, case.klass, case.base, case.command, code, seconds, failure


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=10_000)
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--vehicle-share", type=int, default=50)
    ap.add_argument("--optimise-share", type=int, default=40)
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    t0 = time.perf_counter()
    work = [
        (seed, args.vehicle_share, args.optimise_share)
        for seed in range(args.start, args.start + args.cases)
    ]
    rows = []
    # a fresh pool per batch bounds what a worker accumulates; (max_tasks_per_child can hang
    # on Python 3.11 when a worker is replaced, so the pools are replaced instead)
    for first in range(0, len(work), BATCH):
        with ProcessPoolExecutor(args.jobs, initializer=_init) as pool:
            rows.extend(pool.map(_run, work[first : first + BATCH], chunksize=8))
        print(f"  {len(rows)} cases, {time.perf_counter() - t0:.0f} s", flush=True)
    wall = time.perf_counter() - t0
    by_class: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    for _seed, klass, _base, _command, code, _s, failure in rows:
        by_class[klass]["failed" if failure else f"exit {code}"] += 1
    failures = [r for r in rows if r[6]]
    bases = collections.Counter(r[2] for r in rows)
    commands = collections.Counter(r[3] for r in rows)
    seconds = sorted(r[5] for r in rows)
    print(f"cases {len(rows)} (seeds {args.start}..{args.start + args.cases - 1}), "
          f"classes {len(by_class)}, failures {len(failures)}, wall {wall:.0f} s, "
          f"{args.jobs} processes")  # fmt: skip
    print(f"configs: {dict(bases)}; commands: {dict(commands)}")
    print(f"seconds per case: median {seconds[len(seconds) // 2]:.3f}, "
          f"max {seconds[-1]:.2f}")  # fmt: skip
    codes = collections.Counter(r[4] for r in rows if not r[6])
    print(f"exit statuses of the cases that kept every promise: {dict(sorted(codes.items()))}")
    for klass in sorted(by_class):
        counts = ", ".join(f"{k} {v}" for k, v in sorted(by_class[klass].items()))
        print(f"  {klass:20s} {sum(by_class[klass].values()):5d}: {counts}")
    for seed, klass, base, command, code, _s, failure in failures:
        print(f"FAILED seed {seed} {klass} ({base}, {command}, exit {code}): {failure}")
    print(f"load average after: {os.getloadavg()}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
