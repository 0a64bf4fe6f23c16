"""The certified stability check alone, in batches: ``analyse_batch`` per network L1..L6
(``--verdict``: ``verdict_batch``, the global stage's stability verdict).

Flexible-carbody vehicle (``--n-flex`` bending modes, n = 17 + n_flex, r = 4, ``--speed``
30 m/s (70 m/s: above the critical speed, some candidates hunt);
``--f-max-hz`` spreads the modes geometrically up to that frequency, as the export of
``flexible_optimise.py`` has them), reference L1 at the conventional values, one batch of
``--batch`` random candidates per network (values log-uniform in ``_common.RANGES``), each
as a :class:`~lmopt.devices.batch.RationalBatch` as the evaluator passes it. Prints per
network the time per candidate (median of ``--repeat`` timed calls after one warm-up), the
engines used and the median number of evaluations of ``f``, then the median over the
networks. Compare two commits by running it on each, alternately, in the same session.

    python benchmarks/stability_batch.py [--n-flex 183] [--f-max-hz 0] [--batch 64]
        [--speed 30] [--verdict] [--n-modes N --n-least-damped M]
        (the reduced basis; default lmopt's)
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
from _common import RANGES, ROOT, set_blas_threads

from lmopt.devices.batch import rational_batch
from lmopt.dynamics.stability import StabilityPrecompute
from lmopt.examples.testmodels import flexible_vehicle
from lmopt.io.network_files import network_catalogue


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n-flex", type=int, default=183)
    ap.add_argument("--f-max-hz", type=float, default=0.0)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--blas-threads", type=int, default=1)
    ap.add_argument("--n-modes", type=int, default=None, help="reduced basis (default: lmopt's)")
    ap.add_argument("--n-least-damped", type=int, default=None)
    ap.add_argument("--speed", type=float, default=30.0, help="m/s")
    ap.add_argument("--verdict", action="store_true", help="time verdict_batch instead")
    args = ap.parse_args()
    set_blas_threads(args.blas_threads)
    extra = {"f_max_hz": args.f_max_hz} if args.f_max_hz else {}
    model = flexible_vehicle(args.n_flex, args.speed, **extra)
    nets = network_catalogue([ROOT / "networks"])
    baseline = nets["L1"].rational({"k_y": model.k_primary, "c_s": 1e4})
    t0 = time.perf_counter()
    basis = {"n_modes": args.n_modes, "n_least_damped": args.n_least_damped}
    basis = {k: v for k, v in basis.items() if v is not None}
    pre = StabilityPrecompute(model.M0, model.C0, model.K0, model.V, baseline, **basis)
    t_pre = time.perf_counter() - t0
    rng = np.random.default_rng(args.seed)
    per_net = []
    print(f"n = {model.n}, r = {model.r}, batches of {args.batch}, precompute {t_pre:.1f} s, "
          f"reduced basis {pre.refinement.Ured.shape[0]} vectors")  # fmt: skip
    for name in ("L1", "L2", "L3", "L4", "L5", "L6"):
        net = nets[name]
        V = np.array([[10 ** rng.uniform(*RANGES[e.name]) for e in net.elements]
                      for _ in range(args.batch)])  # fmt: skip
        rb = rational_batch(net, V)
        check = pre.verdict_batch if args.verdict else pre.analyse_batch
        reps = check(rb, 0.0, "auto")  # warm-up (and compiled loops)
        ts = []
        for _ in range(args.repeat):
            rb = rational_batch(net, V)  # a fresh batch: nothing cached from the last call
            t0 = time.perf_counter()
            reps = check(rb, 0.0, "auto")
            ts.append((time.perf_counter() - t0) / args.batch)
        per_net.append(statistics.median(ts))
        evals = statistics.median(r.n_evaluations for r in reps)
        methods = {m: sum(r.method == m for r in reps) for m in sorted({r.method for r in reps})}
        print(f"{name}: {1e6 * per_net[-1]:.0f} us per candidate, {methods}, "
              f"median {evals:g} evaluations")  # fmt: skip
    print(f"load average {os.getloadavg()[0]:.1f}")
    print(f"median_us_per_candidate={1e6 * statistics.median(per_net):.0f}")


if __name__ == "__main__":
    main()
