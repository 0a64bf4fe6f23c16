"""End-to-end `lmopt optimise configs/vehicle_primary.yaml` (L1..L6, three speeds).

Prints the wall time (median of --repeat runs; target under 60 s on a 2-core
machine) and, per network: evaluations, the Wd-weighted RMS carbody
acceleration, its improvement over the L1 baseline and over the optimised L1,
and the change of the leading wheelset's T-gamma under the random track
(reported, not optimised) and in the 1000 m curve.

    python benchmarks/vehicle_optimise.py [--repeat 3] [--jobs 2]
"""

from __future__ import annotations

import argparse

from _common import time_optimise

TARGET_S = 60.0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    walls, med, res = time_optimise("configs/vehicle_primary.yaml", args.jobs, args.repeat)
    print(
        f"lmopt optimise configs/vehicle_primary.yaml -j {args.jobs}: wall median {med:.2f} s over "
        f"{args.repeat} runs (min {min(walls):.2f}, max {max(walls):.2f}); "
        f"target {TARGET_S:.0f} s; ratio to target {med / TARGET_S:.3f}"
    )
    nets = res.networks
    l1 = nets["L1"].best_cost
    print(
        f"{'network':<7} {'evals':>5} {'status':<9} {'cost m/s^2':>11} {'vs base %':>9} "
        f"{'vs L1opt %':>10} {'Tg rand N':>9} {'dTg rand %':>10} {'Tg curve N':>10}"
    )
    for n in nets.values():
        e = n.extra
        tg_b, tg_o = e["report_baseline"][0], e["report_optimum"][0]
        print(
            f"{n.name:<7} {n.n_evaluations:>5d} {n.status:<9} {n.best_cost:>11.5g} "
            f"{n.improvement_pct:>9.3f} {100 * (l1 - n.best_cost) / l1:>10.3f} "
            f"{tg_o:>9.4g} {100 * (tg_o - tg_b) / tg_b:>10.2f} "
            f"{e['curving_tgamma'][1][0]:>10.4g}"
        )
    print(
        f"baseline (L1 at the conventional values): cost {n.baseline_cost:.5g} m/s^2, "
        f"T-gamma random {tg_b:.4g} N, curve {e['curving_tgamma'][0][0]:.4g} N; "
        f"critical speed (baseline, optimum): {e['critical_speed_m_s']} m/s (NaN: above "
        "the fastest export)"
    )
    print(f"wall_median_s={med:.3f} target_s={TARGET_S} ratio={med / TARGET_S:.4f}")


if __name__ == "__main__":
    main()
