"""Benchmark: fast exact time responses and the fast certified least-damped pole.

Time domain
    The 17-DOF reference vehicle (lmopt.railway.vehicle, base model without primary lateral
    springs) at 40 m/s with the L4 network as the primary lateral device (physical
    realisation), the four wheelset inputs the same alignment delayed by x_i / V, 5 km of
    track sampled at 1 kHz (125,001 samples; ERRI B176 "low" alignment spectrum over
    2 pi/100 .. 2 pi/1 rad/m, lmopt.railway.track.synthesise_track, seed 2024, periodic track so the
    trailing wheelsets see continuous input), output carbody lateral acceleration (m/s^2).
    ``lmopt.dynamics.time_response.simulate_fast`` against ``scipy.signal.lsim`` (first-order hold
    both):
    median of 3 timed runs after one warm-up run each; the error is max |y_fast - y_lsim| /
    max |y_lsim|. The L4 design is the Table 1 one with k_y = 2 k_py = 7.768e6 N/m (the
    conventional primary lateral stiffness), because the Table 1 design (k_y = 2.55e5 N/m)
    is unstable at 40 m/s and its response grows without bound.

Stability
    Per-candidate time of ``StabilityPrecompute.analyse`` (fast, certified) against dense
    eigenvalues of the physical state (``lmopt.dynamics.statespace.physical_poles``) for the
    17-DOF vehicle and, when ``lmopt.examples.testmodels`` is importable, its flexible-carbody
    variants with ~200 and ~2000 DOFs (``flexible_vehicle(n_flex, V)``), 30 m/s, L1..L6 at
    several element values. The precompute (one dense eigendecomposition of the base
    model, O(n^3)) is timed separately.

BLAS threads default to 1 (``--threads``): the machine has 2 shared cores, the per-sample
loop of lsim does not use threads, and the skinny products here are memory bound.
The last line is ``speedup_vs_lsim=<x> max_rel_err=<e>``.

Usage: python benchmarks/timedomain.py [--threads N] [--no-stab] [--no-large]
"""

from __future__ import annotations

import argparse
import os
import sys

_parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
_parser.add_argument("--threads", type=int, default=1, help="BLAS threads (default 1)")
_parser.add_argument("--no-stab", action="store_true", help="skip the stability benchmark")
_parser.add_argument("--no-large", action="store_true", help="skip the ~2000-DOF model")
_parser.add_argument(
    "--dense-large",
    type=int,
    default=2,
    help="dense eigenvalue runs on the ~2000-DOF model (default 2)",
)
ARGS = _parser.parse_args()
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = str(ARGS.threads)

import math  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy.signal as sig  # noqa: E402

from lmopt.dynamics.location import from_v  # noqa: E402
from lmopt.dynamics.stability import StabilityPrecompute  # noqa: E402
from lmopt.dynamics.statespace import Output, assemble, physical_poles  # noqa: E402
from lmopt.dynamics.time_response import FastPropagator, simulate_fast  # noqa: E402
from lmopt.io.network_files import network_catalogue  # noqa: E402
from lmopt.railway.track import erri_b176, synthesise_track  # noqa: E402
from lmopt.railway.vehicle import DOF_NAMES, build_vehicle, wheelset_delays  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CATALOGUE = network_catalogue([ROOT / "networks"])
K_PRIMARY = 7.768e6  # 2 k_py, N/m


def _median_time(fn: Callable[[], object], n: int = 3) -> tuple[float, object]:
    times, out = [], None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def time_domain() -> tuple[float, float]:
    """The time-domain benchmark; returns (speedup, max relative error)."""
    V, dt, length = 40.0, 1e-3, 5000.0
    veh = build_vehicle(V, include_primary_lateral=False)
    net = CATALOGUE["L4"]
    vals = net.values_vector({"k_y": K_PRIMARY})
    adm = net.rational(vals)
    out = [Output("carbody_ay", "acceleration", weights=np.eye(17)[DOF_NAMES.index("carbody_y")])]
    ss = assemble(
        veh.M0, veh.C0, veh.K0, veh.B, from_v(veh.V_primary), adm, out, realisation="physical"
    )
    dx = V * dt
    x, y = synthesise_track(
        lambda om: erri_b176(om, "low"),
        length,
        dx,
        2024,
        omega_min=2 * math.pi / 100.0,
        omega_max=2 * math.pi / 1.0,
    )
    n_t = round(length / (V * dt)) + 1
    t = dt * np.arange(n_t)
    period = x.size * dx
    taus = wheelset_delays(V, veh.params)
    u = np.column_stack([np.interp(V * (t - tau), x, y, period=period) for tau in taus])
    prop = FastPropagator.build(ss, dt)
    print("== time domain: 17-DOF vehicle, L4 network (physical realisation), 40 m/s")
    print(
        f"design: {dict(zip(net.element_names, vals, strict=True))}, "
        f"max Re(pole) = {np.max(np.linalg.eigvals(ss.A).real):.4f} 1/s"
    )
    print(
        f"states {ss.n_states}, inputs {ss.B.shape[1]} (delays {np.round(taus, 4)} s), "
        f"samples {t.size}, dt {dt} s, track rms {np.std(y) * 1e3:.3f} mm"
    )
    print(
        f"fast path: {prop.method}, eigenvector condition {prop.cond:.3g}, "
        f"{prop._mu.size} filtered modes (one per conjugate pair)"
    )

    def run_fast():
        return simulate_fast(ss, t, u)

    def run_lsim():
        return sig.lsim((ss.A, ss.B, ss.C, ss.D), u, t, interp=True)[1].reshape(t.size, -1)

    run_fast()
    run_lsim()
    t_fast, y_fast = _median_time(run_fast)
    t_lsim, y_lsim = _median_time(run_lsim)
    err = float(np.max(np.abs(y_fast - y_lsim)) / np.max(np.abs(y_lsim)))
    t_cx, y_cx = _median_time(lambda: simulate_fast(ss, t, u, kernel="complex"))
    err_cx = float(np.max(np.abs(y_cx - y_lsim)) / np.max(np.abs(y_lsim)))
    speedup = t_lsim / t_fast
    print(f"simulate_fast (sos kernel)     median {t_fast * 1e3:9.2f} ms")
    print(f"simulate_fast (complex kernel) median {t_cx * 1e3:9.2f} ms  (max rel err {err_cx:.2e})")
    print(f"scipy.signal.lsim              median {t_lsim * 1e3:9.2f} ms")
    ay_rms, ay_max = np.std(y_lsim), np.max(np.abs(y_lsim))
    print(f"carbody lateral acceleration rms {ay_rms:.4g} m/s^2, max {ay_max:.4g} m/s^2")
    print(f"speedup {speedup:.1f}x, max relative error {err:.3e}")
    # the same system in the paper's realisation (Jordan blocks at 0): the defective path
    ss_p = assemble(
        veh.M0, veh.C0, veh.K0, veh.B, from_v(veh.V_primary), adm, out, realisation="paper"
    )
    prop_p = FastPropagator.build(ss_p, dt)
    prop_p.run(u)
    t_p, y_p = _median_time(lambda: simulate_fast(ss_p, t, u))
    err_p = float(np.max(np.abs(y_p - y_lsim)) / np.max(np.abs(y_lsim)))
    print(
        f"paper realisation ({ss_p.n_states} states, defective): path {prop_p.method}, "
        f"scanned block {prop_p.n_block}, median {t_p * 1e3:.2f} ms, max rel err vs the "
        f"physical-realisation lsim {err_p:.2e}"
    )
    return speedup, err


def _candidates() -> list[tuple[str, object]]:
    out = []
    for name, net in CATALOGUE.items():
        for f in (0.3, 3.0, 30.0):
            vals = net.defaults.copy()
            vals[0] *= f
            out.append((f"{name} k_y*{f:g}", net.rational(vals)))
    return out


def stability_one(label: str, M, C, K, U, n_dense: int, n_fast: int | None = None) -> None:
    cands = _candidates()
    if n_fast is not None:
        cands = cands[:: max(1, len(cands) // n_fast)][:n_fast]
    t0 = time.perf_counter()
    pre = StabilityPrecompute(M, C, K, U)
    t_pre = time.perf_counter() - t0
    N = 2 * M.shape[0]
    print(
        f"-- {label}: n = {M.shape[0]}, r = {U.shape[1]}, precompute {t_pre:.2f} s "
        f"(available: {pre.available}; modal error {pre.modal_error:.1e}; reduced basis "
        f"{pre.refinement.T.shape[1] if pre.available else 0})"
    )
    t_fast, methods, poles = [], [], []
    for _, adm in cands:
        t1 = time.perf_counter()
        rep = pre.analyse(adm)
        t_fast.append(time.perf_counter() - t1)
        methods.append(rep.method)
        poles.append(rep.pole)
    t_dense, errs = [], []
    for i in np.linspace(0, len(cands) - 1, min(n_dense, len(cands))).round().astype(int):
        adm = cands[i][1]
        t1 = time.perf_counter()
        p = physical_poles(M, C, K, from_v(U), adm)
        t_dense.append(time.perf_counter() - t1)
        pd = p[np.argmax(p.real)]
        pd = pd.conjugate() if pd.imag < 0 else pd
        errs.append(abs(poles[i] - pd) / abs(pd))
    q = CATALOGUE["L4"].rational().split().n_states
    mf, md = float(np.median(t_fast)), float(np.median(t_dense))
    print(
        f"   state size dense {N + U.shape[1] * q} (L4); candidates {len(cands)} "
        f"({methods.count('fast')} certified fast, {len(cands) - methods.count('fast')} "
        f"fallback); dense timed on {len(t_dense)}"
    )
    print(
        f"   per candidate: fast median {mf * 1e3:9.2f} ms, dense median {md * 1e3:9.2f} ms, "
        f"ratio dense/fast {md / mf:8.2f}; max |p_fast - p_dense|/|p_dense| {max(errs):.1e}"
    )


def stability() -> None:
    print("== stability: fast certified least-damped pole vs dense eigenvalues, 30 m/s")
    veh = build_vehicle(30.0, include_primary_lateral=False)
    stability_one("17-DOF vehicle", veh.M0, veh.C0, veh.K0, veh.V_primary, n_dense=18)
    try:
        from lmopt.examples.testmodels import flexible_vehicle
    except ImportError:
        print("   (lmopt.examples.testmodels not available: flexible models skipped)")
        return
    m = flexible_vehicle(183, 30.0)
    stability_one("flexible vehicle ~200 DOF", m.M0, m.C0, m.K0, m.V, n_dense=6)
    if ARGS.no_large:
        return
    m = flexible_vehicle(1983, 30.0)
    stability_one(
        "flexible vehicle ~2000 DOF", m.M0, m.C0, m.K0, m.V, n_dense=ARGS.dense_large, n_fast=6
    )


def main() -> None:
    print(f"BLAS threads: {ARGS.threads}; python {sys.version.split()[0]}, numpy {np.__version__}")
    speedup, err = time_domain()
    if not ARGS.no_stab:
        stability()
    print(f"speedup_vs_lsim={speedup:.2f} max_rel_err={err:.3e}")


if __name__ == "__main__":
    main()
