"""Runs beyond one process (issue 13): speed-up, scheduler overhead, write cost, a paper estimate.

    python benchmarks/distributed.py [--tasks 12] [--sizes 6,500,5000] [--repeat 3]

1. Speed-up of 2 workers over 1 on an enumeration-like workload: ``--tasks``
   networks (copies of L1..L6 under new names, fixed evaluation budgets, so every
   run does the same work) of the two-mass config, on a Dask LocalCluster of 1 and
   of 2 worker processes started beforehand (the wall of ``lmopt.optimise`` with
   ``executor=client.get_executor()``: tasks, transfer, the client's writes), and
   ``jobs=1`` against ``jobs=2`` local processes (pool start included). Target >= 1.7x.
2. Per-task overhead: empty tasks through the Dask executor (1 worker) and through a
   local process pool, wall per task.
3. Write cost per network at 6, 500 and 5,000 networks (part files), against the
   previous design's cost (a copy of the whole file per network: ``write_network``,
   which still merges at once), and ``lmopt compare`` on the 5,000-network file before
   and after the merge (wall of the command; its summary read and ranking in-process;
   the interpreter's ``import lmopt`` alone). Target: flat, the last within 1.5x of
   the first; compare a few seconds.
4. A paper estimate, from the measured per-network durations of the vehicle config
   (three speeds) and the overheads above, of the wall time of every network of up to
   5 elements on 64 workers.

``--compare-only N [--baseline DIR] [--repeat R]`` measures only ``lmopt compare`` on a
merged file of N networks, for this tree and (``--baseline``, e.g. a checkout of main)
another tree of lmopt in the same session: each tree writes its own file (``--build``,
in a process of its own with that tree on PYTHONPATH), then the two are timed in turn,
R times each: the wall of ``python -m lmopt.cli compare FILE`` and, in a process of its
own, the summary read alone. Prints the medians and this tree's ratio to the baseline
(issue 26's target for the checksums: within 1.5x).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import yaml

# this script's name shadows the `distributed` package: take its folder off the path
HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != HERE]
ROOT = HERE.parent

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

COUNTS_ALL = {1: 3, 2: 12, 3: 56, 4: 312, 5: 1896}
"""Series-parallel networks of n springs/dampers/inerters (domain notes; order ignored)."""
COUNTS_IRREDUCIBLE = {1: 3, 2: 6, 3: 20, 4: 90, 5: 432}
"""The same without two same-type elements directly in series or parallel."""


def _noop(x: int) -> int:
    return x


def workload(folder: Path, n_tasks: int) -> Path:
    """A two-mass config with ``n_tasks`` networks (L1..L6 renamed), fixed budgets."""
    nets = folder / "networks"
    nets.mkdir(parents=True)
    (folder / "two_mass").mkdir()
    shutil.copy(ROOT / "configs" / "two_mass" / "model.npz", folder / "two_mass")
    names = []
    for k in range(n_tasks):
        src = yaml.safe_load((ROOT / "networks" / f"L{1 + k % 6}.yaml").read_text())
        src["name"] = f"N{k:03d}_L{1 + k % 6}"
        (nets / f"{src['name']}.yaml").write_text(yaml.safe_dump(src))
        names.append(src["name"])
    data = yaml.safe_load((ROOT / "configs" / "two_mass.yaml").read_text())
    data["networks"] = names
    data["optimisation"]["global"] = {
        "algorithm": "GN_CRS2_LM",
        "max_evaluations": 1500,
        "max_time_s": 600,
    }
    data["optimisation"]["local"] = {
        "algorithm": "LN_BOBYQA",
        "max_evaluations": 200,
        "max_time_s": 600,
    }
    path = folder / "work.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def speedup(n_tasks: int, repeat: int) -> dict:
    from distributed import Client, LocalCluster

    import lmopt

    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        cfg = lmopt.load_config(workload(Path(tmp), n_tasks))
        for workers in (1, 2):
            with (
                LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=None,
                ) as lc,
                Client(lc) as client,
            ):
                walls = []
                for r in range(repeat):
                    t0 = time.perf_counter()
                    res = lmopt.optimise(
                        cfg, Path(tmp) / f"d{workers}_{r}", executor=client.get_executor()
                    )
                    walls.append(time.perf_counter() - t0)
                    assert res.ok
                task_s = [n["wall_s"] for n in res.networks]
                out[f"dask{workers}"] = walls
                out[f"task_s_dask{workers}"] = task_s
                # per-task overhead: empty tasks through the same executor (1 worker only)
                if workers == 1:
                    ex = client.get_executor()
                    list(ex.map(_noop, range(20)))  # warm
                    t0 = time.perf_counter()
                    futs = [ex.submit(_noop, i) for i in range(500)]
                    [f.result() for f in futs]
                    out["dask_overhead_s"] = (time.perf_counter() - t0) / 500
        for jobs in (1, 2):
            walls = []
            for r in range(repeat):
                t0 = time.perf_counter()
                res = lmopt.optimise(cfg, Path(tmp) / f"j{jobs}_{r}", jobs=jobs)
                walls.append(time.perf_counter() - t0)
            out[f"j{jobs}"] = walls
    with ProcessPoolExecutor(1) as pool:
        list(pool.map(_noop, range(20)))
        t0 = time.perf_counter()
        futs = [pool.submit(_noop, i) for i in range(500)]
        [f.result() for f in futs]
        out["pool_overhead_s"] = (time.perf_counter() - t0) / 500
    return out


def write_cost(sizes: list[int]) -> dict:
    """Median seconds per added network when the file already holds about N networks."""
    sys.path.insert(0, str(ROOT / "tests" / "io"))
    from test_results import SHA, VERSIONS, make_network

    from lmopt.io.results_store import ResultsWriter, create_results_file, write_network

    def realistic(name: str):
        net = make_network(name, 0.5, seed=3)
        import numpy as np

        rng = np.random.default_rng(0)
        n_eval = 1700  # as a two-mass search of the workload above
        net.history_values = rng.random((n_eval, 3))
        net.history_cost = rng.random(n_eval)
        net.history_feasible = np.ones(n_eval, bool)
        net.n_evaluations = n_eval
        return net

    out: dict = {"parts": {}, "copy": {}, "compare": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            path = Path(tmp) / f"r{n}.h5"
            create_results_file(
                path, config_text="x: 1\n", config_sha256=SHA, seed=1, command_line="",
                versions=VERSIONS,
            )  # fmt: skip
            writer = ResultsWriter(path, SHA)
            probe = min(n, 20)
            for i in range(n - probe):
                writer.add(realistic(f"N{i}"))
            times = []
            for i in range(n - probe, n):
                net = realistic(f"N{i}")
                t0 = time.perf_counter()
                writer.add(net)
                times.append(time.perf_counter() - t0)
            out["parts"][n] = statistics.median(times)
            if n == max(sizes):
                cmd = [sys.executable, "-m", "lmopt.cli", "compare", str(path)]
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True, capture_output=True)
                out["compare"]["before_merge"] = time.perf_counter() - t0
                out["compare"]["before_parts"] = compare_parts(path)
                t0 = time.perf_counter()
                writer.merge()
                out["merge_s"] = time.perf_counter() - t0
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True, capture_output=True)
                out["compare"]["after_merge"] = time.perf_counter() - t0
                out["compare"]["after_parts"] = compare_parts(path)
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-c", "import lmopt"], check=True)
                out["compare"]["import_s"] = time.perf_counter() - t0
                out["file_mb"] = path.stat().st_size / 1e6
            else:
                writer.merge()
            if n <= 500:  # the previous design: the whole file copied per network
                times = []
                for i in range(3):
                    t0 = time.perf_counter()
                    write_network(path, realistic(f"C{i}"))
                    times.append(time.perf_counter() - t0)
                out["copy"][n] = statistics.median(times)
            path.unlink()
    return out


def compare_parts(path: Path) -> tuple[float, float]:
    """``lmopt compare``'s own work in this process: (summary read s, ranking and table s)."""
    from lmopt.io.results import read_results
    from lmopt.optimisation.ranking import rank_records
    from lmopt.optimisation.ranking_format import format_ranking

    t0 = time.perf_counter()
    loaded = read_results(path, summary=True)
    t1 = time.perf_counter()
    format_ranking(rank_records([loaded]), "table")
    return t1 - t0, time.perf_counter() - t1


def vehicle_tasks() -> list[tuple[int, float]]:
    """(free elements, wall s) of each network of configs/vehicle_primary.yaml, run with -j 1."""
    import lmopt

    with tempfile.TemporaryDirectory() as tmp:
        res = lmopt.optimise(ROOT / "configs" / "vehicle_primary.yaml", tmp, jobs=1)
        stored = res.read().networks
        return [(len(stored[n["network"]].element_names), float(n["wall_s"])) for n in res.networks]


def build(path: Path, n: int) -> None:
    """Write a merged results file of ``n`` realistic networks at ``path`` (``--build``).

    One network is written as the writer writes it into a part file (its group, and its
    checksums where this tree has them) and copied ``n - 1`` times under new names, as
    the merge copies parts (the benchmark above adds ``n`` equal networks too), all in
    one in-memory copy of the file, then the summary index: the file a merge of ``n``
    parts gives, in seconds instead of minutes on a loaded machine."""
    sys.path.insert(0, str(ROOT / "tests" / "io"))
    import numpy as np
    from test_results import SHA, VERSIONS, make_network

    from lmopt.io import results_store as store
    from lmopt.io.results_summary import write_index

    try:
        from lmopt.io.integrity import stamp
    except ImportError:  # a tree without checksums
        stamp = None
    store.create_results_file(
        path, config_text="x: 1\n", config_sha256=SHA, seed=1, command_line="",
        versions=VERSIONS,
    )  # fmt: skip
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    with store.written_from_memory(str(path), source=str(path)) as f:
        net = make_network("N0", 0.5, seed=3)
        n_eval = 1700  # as a two-mass search
        net.history_values = rng.random((n_eval, 3))
        net.history_cost = rng.random(n_eval)
        net.history_feasible = np.ones(n_eval, bool)
        net.n_evaluations = n_eval
        networks = f["networks"]
        group = networks.create_group(net.name)
        store._write_network_group(group, net)
        group.attrs["complete"] = True
        if stamp is not None:
            stamp(group)
        for i in range(1, n):
            f.copy(group, networks, name=f"N{i}")
        write_index(f)
    t1 = time.perf_counter()
    print(f"{(t1 - t0) / n * 1e3:.2f} {0.0:.2f} {path.stat().st_size / 1e6:.1f}")


_READ = (
    "import sys, time\nfrom lmopt.io.results import read_results\nt = time.perf_counter()\n"
    "read_results(sys.argv[1], summary=True)\nprint(time.perf_counter() - t)"
)


def compare_only(n: int, baseline: Path | None, repeat: int, keep: Path | None = None) -> None:
    """``lmopt compare`` on ``n`` networks: this tree against ``baseline`` (same session).

    ``keep``: a folder where the files are built once and reused (``--keep DIR``; a
    file's name records the tree and ``n``), so building and timing can be run apart."""
    trees = {"this": ROOT}
    if baseline is not None:
        trees = {"baseline": baseline.resolve(), **trees}
    with tempfile.TemporaryDirectory() as tmp:
        files = {}
        for label, tree in trees.items():
            env = {**os.environ, "PYTHONPATH": str(tree)}
            folder = keep if keep is not None else Path(tmp)
            files[label] = folder / f"{tree.name}-{n}.h5"
            if files[label].exists():
                print(f"{label} ({tree}): reusing {files[label]}")
                continue
            out = subprocess.run(
                [sys.executable, __file__, "--build", str(files[label]), "--compare-only", str(n)],
                env=env, check=True, capture_output=True, text=True,
            ).stdout.split()  # fmt: skip
            print(f"{label} ({tree}): built at {out[0]} ms per network, file {out[2]} MB")
        if repeat == 0:  # build only
            return
        walls: dict[str, list[float]] = {k: [] for k in trees}
        reads: dict[str, list[float]] = {k: [] for k in trees}
        for _ in range(repeat):
            for label, tree in trees.items():  # in turn, so the load drifts alike on both
                env = {**os.environ, "PYTHONPATH": str(tree)}
                cmd = [sys.executable, "-m", "lmopt.cli", "compare", str(files[label])]
                t0 = time.perf_counter()
                subprocess.run(cmd, env=env, check=True, capture_output=True)
                walls[label].append(time.perf_counter() - t0)
                read = subprocess.run(
                    [sys.executable, "-c", _READ, str(files[label])],
                    env=env, check=True, capture_output=True, text=True,
                )  # fmt: skip
                reads[label].append(float(read.stdout.split()[-1]))
        for label in trees:
            print(f"{label}: compare walls {[round(w, 2) for w in walls[label]]} median "
                  f"{statistics.median(walls[label]):.2f} s; summary read alone "
                  f"{[round(r, 3) for r in reads[label]]} median "
                  f"{statistics.median(reads[label]):.3f} s")  # fmt: skip
        if baseline is not None:
            ratio = statistics.median(walls["this"]) / statistics.median(walls["baseline"])
            read_ratio = statistics.median(reads["this"]) / statistics.median(reads["baseline"])
            print(f"ratio this / baseline: compare {ratio:.2f} (target <= 1.5), summary read "
                  f"{read_ratio:.2f}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--compare-only", type=int, default=0, metavar="N")
    ap.add_argument("--baseline", type=Path, default=None)
    ap.add_argument("--keep", type=Path, default=None)
    ap.add_argument("--build", type=Path, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--tasks", type=int, default=12)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sizes", default="6,500,5000")
    ap.add_argument("--skip-speedup", action="store_true")
    args = ap.parse_args()
    if args.build is not None:
        build(args.build, args.compare_only)
        return
    print(f"load average before: {os.getloadavg()}")
    if args.compare_only:
        compare_only(args.compare_only, args.baseline, args.repeat, args.keep)
        print(f"load average after: {os.getloadavg()}")
        return
    if not args.skip_speedup:
        s = speedup(args.tasks, args.repeat)
        d1, d2 = statistics.median(s["dask1"]), statistics.median(s["dask2"])
        j1, j2 = statistics.median(s["j1"]), statistics.median(s["j2"])
        print(f"workload: {args.tasks} networks, two-mass, CRS2 1500 + BOBYQA 200 evaluations")
        print(f"dask 1 worker : walls {[round(w, 2) for w in s['dask1']]} median {d1:.2f} s")
        print(f"dask 2 workers: walls {[round(w, 2) for w in s['dask2']]} median {d2:.2f} s")
        print(f"speed-up dask 2 over 1: {d1 / d2:.2f}x (target 1.7x)")
        print(f"-j 1: walls {[round(w, 2) for w in s['j1']]} median {j1:.2f} s")
        print(f"-j 2: walls {[round(w, 2) for w in s['j2']]} median {j2:.2f} s (pool start incl.)")
        print(f"speed-up -j 2 over -j 1: {j1 / j2:.2f}x")
        t1 = statistics.median(s["task_s_dask1"])
        print(f"median task on 1 dask worker: {t1:.3f} s; on 2: "
              f"{statistics.median(s['task_s_dask2']):.3f} s")  # fmt: skip
        print(f"per-task overhead: dask executor {1e3 * s['dask_overhead_s']:.2f} ms, "
              f"local process pool {1e3 * s['pool_overhead_s']:.2f} ms")  # fmt: skip
        print(f"load average after speed-up: {os.getloadavg()}")
    sizes = [int(x) for x in args.sizes.split(",")]
    w = write_cost(sizes)
    for n in sizes:
        copy = f", whole-file copy {1e3 * w['copy'][n]:.1f} ms" if n in w["copy"] else ""
        print(f"write cost at {n:5d} networks: part file {1e3 * w['parts'][n]:.2f} ms{copy}")
    print(f"ratio largest/smallest (parts): {w['parts'][sizes[-1]] / w['parts'][sizes[0]]:.2f} "
          "(target <= 1.5)")  # fmt: skip
    print(f"merge of {sizes[-1]} parts: {w['merge_s']:.1f} s, file {w['file_mb']:.0f} MB")
    cmp = w["compare"]
    print(f"lmopt compare on {sizes[-1]} networks: before the merge "
          f"{cmp['before_merge']:.2f} s, after {cmp['after_merge']:.2f} s")  # fmt: skip
    for when in ("before", "after"):
        read_s, rank_s = cmp[f"{when}_parts"]
        print(f"  in-process, {when} the merge: summary read {read_s:.2f} s, "
              f"ranking + table {rank_s:.2f} s")  # fmt: skip
    print(f"  `python -c 'import lmopt'` alone: {cmp['import_s']:.2f} s")
    veh = vehicle_tasks()
    print(f"vehicle config (three speeds), -j 1, per network (elements, s): {veh}")
    by_n: dict[int, list[float]] = {}
    for n_el, t in veh:
        by_n.setdefault(n_el, []).append(t)
    t_max = max(t for _, t in veh)
    overhead = (w["parts"][sizes[-1]]) + (s["dask_overhead_s"] if not args.skip_speedup else 0.0)
    for label, counts in (("all", COUNTS_ALL), ("irreducible", COUNTS_IRREDUCIBLE)):
        # a network of n elements costs as the measured network with the nearest count
        total = 0.0
        for n, c in counts.items():
            near = min(by_n, key=lambda m: (abs(m - n), -m))
            total += c * max(by_n[near]) * (1.0 if n <= max(by_n) else n / max(by_n))
        n_tasks = sum(counts.values())
        wall = max(total / 64 + t_max, n_tasks * overhead)
        print(f"estimate, {label} networks of up to 5 elements ({n_tasks}), 64 workers: "
              f"compute {total / 3600:.2f} core-h, client {n_tasks * overhead:.1f} s, "
              f"wall ~ {wall / 60:.1f} min")  # fmt: skip


if __name__ == "__main__":
    main()
