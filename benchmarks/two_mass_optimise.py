"""Full optimisation of L1..L6 on the two-mass example with the default budget.

Prints, for one run: the wall time of the whole `lmopt optimise` (target: under
30 s on a 2-core machine), evaluations per network, and each network's cost and
improvement over L1 (the baseline). Repeats the run `--repeat` times and
quotes the median wall time.

    python benchmarks/two_mass_optimise.py [--repeat 3] [--jobs 2]
"""

from __future__ import annotations

import argparse

from _common import time_optimise

TARGET_S = 30.0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    walls, med, res = time_optimise("configs/two_mass.yaml", args.jobs, args.repeat)
    print(
        f"lmopt optimise configs/two_mass.yaml -j {args.jobs}: wall median {med:.2f} s over "
        f"{args.repeat} runs (min {min(walls):.2f}, max {max(walls):.2f}); "
        f"target {TARGET_S:.0f} s; ratio to target {med / TARGET_S:.3f}"
    )
    base = next(iter(res.networks.values())).baseline_cost
    print(f"{'network':<8} {'evaluations':>11} {'cost [m]':>12} {'vs L1 %':>8}  values")
    for n in res.networks.values():
        vals = ", ".join(
            f"{k}={v:.4g}" for k, v in zip(n.element_names, n.best_values, strict=True)
        )
        print(
            f"{n.name:<8} {n.n_evaluations:>11d} {n.best_cost:>12.5g} "
            f"{100 * (base - n.best_cost) / base:>8.2f}  {vals}"
        )
    print(f"wall_median_s={med:.3f} target_s={TARGET_S} ratio={med / TARGET_S:.4f}")


if __name__ == "__main__":
    main()
