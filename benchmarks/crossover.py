"""Where the certified fast stability check overtakes dense eigenvalues, in batches.

For the flexible-carbody vehicle (:func:`lmopt.examples.testmodels.flexible_vehicle`, r = 4, with
the conventional primary suspension as reference) at growing model size, one batch of
``--batch`` random candidates of each network L1..L6 through
:func:`lmopt.dynamics.stability.dense_least_damped_batch` (assembly of the physical realisation and
one stacked eigenvalue call) and through :meth:`lmopt.dynamics.stability.StabilityPrecompute.
analyse_batch` (``method="fast"``); per candidate = batch time / batch size, median over
the networks and ``--repeats`` repeats, both measured in the same run. Both answers are
compared (least-damped pole, relative). The state size ``N = 2 n + r q`` (q internal
states per device) is what :meth:`~lmopt.dynamics.stability.StabilityPrecompute.analyse` compares
with ``auto_dense_below``; the last line gives the smallest measured N where fast wins:

    crossover_states=<N> (dense <= N_below, fast >= N_above)

    python benchmarks/crossover.py [--flex 0 3 8 13 23 33 48] [--batch 32]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
from _common import RANGES, ROOT, set_blas_threads

from lmopt.devices.batch import rational_batch
from lmopt.dynamics.stability import StabilityPrecompute, dense_least_damped_batch
from lmopt.examples.testmodels import flexible_vehicle
from lmopt.io.network_files import network_catalogue


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--flex", type=int, nargs="+", default=[0, 3, 8, 13, 18, 23, 33, 48])
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--blas-threads", type=int, default=1)
    args = ap.parse_args()
    set_blas_threads(args.blas_threads)
    nets = network_catalogue([ROOT / "networks"])
    load = os.getloadavg()[0]
    print(f"batches of {args.batch} per network L1..L6, {args.repeats} repeats; "
          f"{os.cpu_count()} CPUs, load average {load:.1f} (shared machine)")  # fmt: skip
    print()
    print("| n | states N (L1..L6) | dense ms/cand | fast ms/cand | faster | max pole rel diff |")
    print("|---:|---|---:|---:|---|---:|")
    rows = []
    for nf in args.flex:
        m = flexible_vehicle(nf, 30.0)
        ref = nets["L1"].rational({"k_y": m.k_primary, "c_s": 1e4})
        sp = StabilityPrecompute(m.M0, m.C0, m.K0, m.V, ref)
        rng = np.random.default_rng(args.seed)
        td, tf, diff, sizes = [], [], 0.0, []
        for name in ("L1", "L2", "L3", "L4", "L5", "L6"):
            net = nets[name]
            V = np.array(
                [
                    [10 ** rng.uniform(*RANGES[e.name]) for e in net.elements]
                    for _ in range(args.batch)
                ]
            )
            sizes.append(2 * m.n + m.r * net.rational(V[0]).split().n_states)
            for _ in range(args.repeats):
                # as the evaluator does: one batched admittance, both engines from it
                t0 = time.perf_counter()
                d = dense_least_damped_batch(m.M0, m.C0, m.K0, m.V, rational_batch(net, V))
                td.append((time.perf_counter() - t0) / args.batch)
                t0 = time.perf_counter()
                f = sp.analyse_batch(rational_batch(net, V), 0.0, "fast")
                tf.append((time.perf_counter() - t0) / args.batch)
            rel = [abs(a.pole - b.pole) / abs(b.pole) for a, b in zip(f, d, strict=True)]
            diff = max(diff, *rel)
        md, mf = 1e3 * statistics.median(td), 1e3 * statistics.median(tf)
        rows.append((min(sizes), max(sizes), md, mf))
        print(f"| {m.n} | {min(sizes)}-{max(sizes)} | {md:.3f} | {mf:.3f} | "
              f"{'fast' if mf < md else 'dense'} | {diff:.1e} |")  # fmt: skip
    below = [hi for lo, hi, md, mf in rows if md <= mf]
    above = [lo for lo, hi, md, mf in rows if mf < md]
    n_below = max(below) if below else 0
    n_above = min(above) if above else 0
    print()
    print(f"crossover_states={n_above} (dense <= {n_below}, fast >= {n_above})")


if __name__ == "__main__":
    main()
