"""Benchmark: the nonlinear wheel-rail simulation and the nonlinear critical speed.

Track
    The 17-DOF reference vehicle (lmopt.railway.vehicle, base model) at 50 m/s with the L5
    network (four elements: k_y = 7.768e6 N/m, the Table 1 values of the others) as the
    primary lateral device, the contact of lmopt.railway.vehicle_contact (Polach,
    mu 0.3, Hertz load exponent 2/3, flange 7.5 mm / 1e7 N/m), 2 km of ERRI B176 "low"
    alignment (2 pi/100 .. 2 pi/1 rad/m, seed 2024, periodic), time step 1 ms (40,001
    samples), carbody lateral acceleration. Timed: the compiled loop (numba), the NumPy
    loop (the reference; one run, it is slow), and the exact linear response
    (``simulate_fast``) as the baseline measured in the same run. Median of 3 runs after
    a warm-up (the first numba call compiles, or loads its cache).

Critical speed
    The nonlinear critical speed of the shipped baseline (L1, k_y = 7.768e6 N/m,
    c_s = 1e4 Ns/m): True's continuation from 88 m/s (above the linear 85.3 m/s) down in
    2 m/s steps, 10 s to settle after a 6 mm disturbance, 5 s per step. Median of 3.

Target (issue 24): under 10 s per design for the track, under 60 s for the critical speed.

Usage: python benchmarks/nonlinear.py [--threads N] [--repeat R]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

_parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
_parser.add_argument("--threads", type=int, default=1, help="BLAS threads (default 1)")
_parser.add_argument("--repeat", type=int, default=3, help="timed runs (default 3)")
ARGS = _parser.parse_args()
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = str(ARGS.threads)

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from lmopt.dynamics.location import from_v  # noqa: E402
from lmopt.dynamics.statespace import Output, assemble  # noqa: E402
from lmopt.dynamics.time_response import simulate_fast  # noqa: E402
from lmopt.io.network_files import network_catalogue  # noqa: E402
from lmopt.railway.nonlinear_critical_speed import nonlinear_critical_speed  # noqa: E402
from lmopt.railway.nonlinear_kernel import HAVE_NUMBA  # noqa: E402
from lmopt.railway.nonlinear_response import (  # noqa: E402
    build_nonlinear_system,
    simulate_nonlinear,
)
from lmopt.railway.track import erri_b176, synthesise_track  # noqa: E402
from lmopt.railway.vehicle import build_vehicle, wheelset_delays  # noqa: E402
from lmopt.railway.vehicle_contact import reference_contact  # noqa: E402


def _median(fn, repeat: int) -> tuple[float, object]:
    out = fn()  # warm-up
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), out


def main() -> None:
    cat = network_catalogue([ROOT / "networks"])
    V, dt, L = 50.0, 1e-3, 2000.0
    veh = build_vehicle(V, include_primary_lateral=False)
    loc = from_v(veh.V_primary)
    l5 = cat["L5"]
    vals = l5.defaults.copy()
    vals[l5.element_names.index("k_y")] = 7.768e6
    adm = l5.rational(vals)
    out = [Output("carbody_ay", "acceleration", weights=np.eye(17)[0])]
    sysn = build_nonlinear_system(veh.M0, veh.C0, veh.K0, veh.B, loc, adm, out,
                                  reference_contact(V))
    ss = assemble(veh.M0, veh.C0, veh.K0, veh.B, loc, adm, out)
    x, y = synthesise_track(lambda o: erri_b176(o, "low"), L, V * dt, 2024,
                            omega_min=2 * np.pi / 100, omega_max=2 * np.pi / 1.0)
    t = dt * np.arange(x.size)
    period = t[-1] + dt
    u = np.column_stack([np.interp(t - tau, t, y, period=period) for tau in wheelset_delays(V)])
    print(f"track: {L:g} m at {V:g} m/s, {t.size} samples of {dt * 1e3:g} ms, "
          f"{sysn.n_states} states (L5), numba {'yes' if HAVE_NUMBA else 'no'}")
    w_lin, y_lin = _median(lambda: simulate_fast(ss, t, u), ARGS.repeat)
    print(f"  linear simulate_fast (baseline)  {w_lin:8.3f} s")
    if HAVE_NUMBA:
        w_nb, r_nb = _median(lambda: simulate_nonlinear(sysn, dt, u, engine="numba"), ARGS.repeat)
        print(f"  nonlinear, numba loop            {w_nb:8.3f} s   ratio to linear "
              f"{w_nb / w_lin:6.2f}")
    t0 = time.perf_counter()
    r_np = simulate_nonlinear(sysn, dt, u, engine="numpy")
    w_np = time.perf_counter() - t0
    print(f"  nonlinear, numpy loop (1 run)    {w_np:8.3f} s   ratio to linear "
          f"{w_np / w_lin:6.2f}")
    if HAVE_NUMBA:
        diff = np.max(np.abs(r_nb.y - r_np.y)) / np.max(np.abs(r_np.y))
        print(f"  numba vs numpy max rel diff {diff:.2g}; speed-up of numba {w_np / w_nb:.1f}x")
    rms_l = float(np.std(y_lin[:, 0]))
    rms_n = float(np.std(r_np.y[:, 0]))
    print(f"  RMS carbody acceleration: linear {rms_l:.5g}, nonlinear {rms_n:.5g} m/s^2 "
          f"(ratio {rms_n / rms_l:.4f})")

    l1 = cat["L1"]
    adm1 = l1.rational(np.array([7.768e6, 1.0e4]))

    def system_at(v: float):
        m = build_vehicle(v, include_primary_lateral=False)
        return build_nonlinear_system(m.M0, m.C0, m.K0, m.B, loc, adm1, [],
                                      reference_contact(v))

    def crit():
        return nonlinear_critical_speed(
            system_at, 88.0, v_stop=20.0, step_m_s=2.0, dt=dt, disturbance_m=0.006,
            settle_s=10.0, step_s=5.0, window_s=1.0, amplitude_tol_m=2e-4,
        )

    w_cs, cs = _median(crit, ARGS.repeat)
    print(f"critical speed (baseline L1): {cs.speed_m_s:g} m/s nonlinear, "
          f"{len(cs.speeds)} speeds, median {w_cs:.2f} s")
    print(f"track_s_per_design={w_nb if HAVE_NUMBA else w_np:.3f} critical_speed_s={w_cs:.2f}")


if __name__ == "__main__":
    main()
