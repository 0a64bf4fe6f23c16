"""Throughput of the search across structures: every irreducible network of up to four (or
``--max-elements``) elements, in parallel with the fixed static spring k_y, optimised end
to end.

Runs ``lmopt optimise`` on a copy of a shipped config whose ``networks`` is
``[{enumerate: {max_elements: 4, parallel_with: k_y}}]`` (96 networks), then
``lmopt compare --top 5`` for the best cost against complexity. Prints the wall
time against the target, the evaluations per network, the statuses, the
networks flagged under-converged, and, as the baseline measured in the same run,
the wall time per network of the shipped L1..L6 run of the same config.

    python benchmarks/explore.py two_mass [--jobs 2]   # target: under 2 minutes
    python benchmarks/explore.py vehicle_primary [--jobs 2]   # three speeds, under 10 minutes
    python benchmarks/explore.py vehicle_secondary --max-elements 5 [--jobs 2]
                                    # the secondary lateral device, up to five elements,
                                    # three speeds: under 10 minutes (issue 22)

The copy of the config is written next to the original (its model paths are
relative to that folder) and removed afterwards.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
TARGETS = {"two_mass": 120.0, "vehicle_primary": 600.0, "vehicle_secondary": 600.0}


def _optimise(config: Path, out: Path, jobs: int) -> float:
    cmd = [sys.executable, "-m", "lmopt.cli", "optimise", str(config), "-o", str(out)]
    cmd += ["-j", str(jobs), "--overwrite"]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, check=False, cwd=ROOT, capture_output=True, text=True)
    if done.returncode not in (0, 1):  # 1: some network found no feasible design, a result
        raise SystemExit(f"lmopt optimise exited {done.returncode}: {done.stderr[-2000:]}")
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("config", choices=sorted(TARGETS))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--max-elements", type=int, default=4)
    args = ap.parse_args()
    from lmopt.io.results import read_results

    source = ROOT / "configs" / f"{args.config}.yaml"
    data = yaml.safe_load(source.read_text())
    data["name"] = f"{data['name']}_explore"
    named = [n for n in data["networks"] if not (isinstance(n, dict) and "enumerate" in n)]
    shipped = [n["enumerate"] for n in data["networks"] if isinstance(n, dict) and "enumerate" in n]
    spec = dict(shipped[0]) if shipped else {"parallel_with": "k_y"}  # the config's bounds kept
    spec["max_elements"] = args.max_elements
    data["networks"] = [{"enumerate": spec}]
    stamp = int(time.time())
    copy = source.with_name(f".{args.config}_explore_{stamp}.yaml")
    copy.write_text(yaml.safe_dump(data, sort_keys=False))
    base = dict(data, name=f"{data['name']}_named", networks=named)  # the named networks only
    base_copy = source.with_name(f".{args.config}_named_{stamp}.yaml")
    base_copy.write_text(yaml.safe_dump(base, sort_keys=False))
    target = TARGETS[args.config]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp)
            wall_base = _optimise(base_copy, out / "base", args.jobs)
            n_base = len(read_results(out / "base" / f"{base['name']}.h5").networks)
            wall = _optimise(copy, out / "explore", args.jobs)
            path = out / "explore" / f"{data['name']}.h5"
            res = read_results(path)
            resume_t0 = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "lmopt.cli", "optimise", str(copy), "-o",
                 str(out / "explore"), "--resume"],
                check=False, cwd=ROOT, capture_output=True,
            )  # fmt: skip
            wall_resume = time.perf_counter() - resume_t0
            cmp = subprocess.run(
                [sys.executable, "-m", "lmopt.cli", "compare", str(path), "--top", "5"],
                check=True, cwd=ROOT, capture_output=True, text=True,
            ).stdout  # fmt: skip
            size_mb = path.stat().st_size / 1e6
    finally:
        copy.unlink(missing_ok=True)
        base_copy.unlink(missing_ok=True)
    nets = list(res.networks.values())
    evals = [n.n_evaluations for n in nets]
    statuses: dict[str, int] = {}
    for n in nets:
        statuses[n.status] = statuses.get(n.status, 0) + 1
    warm = [n for n in nets if "warm_start_from" in n.extra]
    print(
        f"lmopt optimise {args.config} (every irreducible network of up to "
        f"{args.max_elements} elements, "
        f"|| k_y): {len(nets)} networks, wall {wall:.1f} s, target {target:.0f} s, ratio to "
        f"target {wall / target:.3f}; -j {args.jobs}"
    )
    print(
        f"evaluations per network: median {statistics.median(evals):.0f}, min {min(evals)}, "
        f"max {max(evals)}, total {sum(evals)}; {len(warm)} networks warm-started"
    )
    print(f"statuses: {statuses}; results file {size_mb:.1f} MB; --resume (nothing left) "
          f"{wall_resume:.1f} s")  # fmt: skip
    per, per_base = wall / len(nets), wall_base / n_base
    print(
        f"baseline (same run): the config's named networks, {n_base} networks in {wall_base:.1f} s;"
        f" wall per network {per:.2f} s vs {per_base:.2f} s (ratio {per / per_base:.2f})"
    )
    under = [n.name for n in nets if n.status in ("budget", "failed")]
    print(f"searches not converged: {len(under)} (each flagged in compare): {under[:20]}")
    print(cmp)
    print(f"wall_s={wall:.2f} target_s={target} ratio={wall / target:.4f}")


if __name__ == "__main__":
    main()
