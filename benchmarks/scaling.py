"""How the fast evaluation engine scales with the model size n and the device count r.

For each row one model from :mod:`lmopt.examples.testmodels` (r = 4: a flexible vehicle; r = 8, 16:
trains of 2 and 4 flexible vehicles) with n in 20, 50, 200, 500, 1000, 2000 DOFs, on 1000
frequencies (0.1-30 Hz) with one delayed track input (the same alignment at every
wheelset, ``input_mix``) and three floor accelerations, reference = the conventional
primary suspension:

* precompute time (s) of :class:`lmopt.dynamics.frequency.FrequencyPrecompute` and the method used;
* per-candidate time (ms, median over random L1..L6 candidates): ``network.admittance``
  on the grid plus ``mean_square`` (one batched small solve and one reduction);
* peak memory of the precompute (MiB): growth of the process's peak resident set
  (``resource.getrusage(...).ru_maxrss``) over the row, each row in a fresh process;
* the accuracy of the fast transfer against lmopt.dynamics.laplace.transfer (the direct solve) at
  12 frequencies (relative to each output's largest value there);
* the dense baseline (eq. 31 state space, ``(sI - A) X = B`` at every frequency, dense
  eigenvalues) per candidate where it finishes in under 60 s (estimated from a few
  frequencies first).

A second table adds the certified stability check (:class:`lmopt.dynamics.stability.
StabilityPrecompute`, same reference, reusing the frequency precompute's eigendecomposition
through ``keep_modes``/``modes``) for the same candidates: its precompute, its
per-candidate time (``network.rational`` plus ``analyse``), the per-candidate total
(cost + stability), the peak memory of both precomputes, and the least-damped pole of two
candidates against dense eigenvalues of the physical realisation.

A third table: lmopt in batches (``--batch`` random candidates of each network L1..L6 per
call, as :meth:`lmopt.optimisation.evaluator.DesignEvaluator.evaluate_batch` does it: the
coefficients of the batch by :func:`lmopt.devices.batch.rational_batch`, the cost by
:meth:`lmopt.dynamics.frequency.FrequencyPrecompute.mean_square_rational_batch` through the
diagonal form, :meth:`lmopt.dynamics.stability.StabilityPrecompute.analyse_batch` of the same
batch with ``method="auto"``; the frequency part includes the coefficients), per
candidate = batch time / batch size (median over the networks),
checked against the one-at-a-time path (cost of every candidate, pole of the first two of
each batch), and the modal peer (one dense eigendecomposition of the physical state space
per candidate, the modal frequency response and the poles from it; timed on one candidate
where estimated under 60 s, else estimated as ``15 N^3 / 2e10`` s (calibrated on the peer
measured at n = 500 in issue 14: 737 ms) plus its measured FRF part). The same batches
with the stability verdict (:meth:`lmopt.dynamics.stability.StabilityPrecompute.
verdict_batch`, one certifying line shared by the batch, as the global stage of
``lmopt optimise`` evaluates a population), each verdict checked against the batch's
certified poles.

Prints markdown tables and checks the targets for n ~ 2000, r = 4: per candidate (cost +
stability) < 5 ms median one at a time and < 1 ms in batches, both precomputes < 60 s and
< 2 GiB.

    python benchmarks/scaling.py [--sizes 20 50 200 500 1000 2000] [--devices 4 8 16]
        [--batch 64]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from _common import RANGES, random_candidates, set_blas_threads, trapezoid_weights

ROOT = Path(__file__).resolve().parent.parent
N_FREQ = 1000
DENSE_LIMIT_S = 60.0


def build(n: int, r: int, f_max_hz: float | None = None):
    """The test model with n DOFs and r devices, or None if the size does not fit;
    ``f_max_hz``: one vehicle's bending modes spread geometrically up to it (as a reduced FE
    export has them, and as ``flexible_optimise.py`` exports them) instead of the free
    beam's (up to 37 GHz at 1983 modes, most of them far above every point)."""
    from lmopt.examples.testmodels import flexible_vehicle, train

    N = r // 4
    if n % N or n // N < 17 or (f_max_hz and N != 1):
        return None
    n_flex = n // N - 17
    if N == 1:
        return flexible_vehicle(n_flex, 30.0, **({"f_max_hz": f_max_hz} if f_max_hz else {}))
    return train(N, 30.0, n_flex=n_flex)


def rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def row(n: int, r: int, n_candidates: int, batch: int = 64, f_max_hz: float = 0.0) -> dict:
    """One row, run in its own process (clean peak-memory figure)."""
    from lmopt.dynamics.frequency import FrequencyPrecompute, delay_mix, delayed_input
    from lmopt.dynamics.laplace import transfer
    from lmopt.dynamics.location import from_v
    from lmopt.dynamics.stability import StabilityPrecompute
    from lmopt.dynamics.statespace import Output, assemble, physical_poles
    from lmopt.io.network_files import network_catalogue
    from lmopt.railway.comfort import wd_weighting
    from lmopt.railway.track import erri_b176, temporal_psd

    model = build(n, r, f_max_hz or None)
    if model is None:
        return {"n": n, "r": r, "skip": "size does not fit 17 DOFs per vehicle"}
    f_hz = np.logspace(np.log10(0.1), np.log10(30.0), N_FREQ)
    w = 2 * np.pi * f_hz
    s = 1j * w
    S_t = temporal_psd(lambda om: erri_b176(om, "low"), model.speed)(w)
    weight = S_t * np.abs(wd_weighting(s)) ** 2 * trapezoid_weights(w)
    outputs = [
        Output(nm, "acceleration", weights=model.carbody_lateral(x, 1.0))
        for nm, x in (("front", 9.5), ("centre", 0.0), ("rear", -9.5))
    ]
    nets = network_catalogue([ROOT / "networks"])
    baseline = nets["L1"].rational({"k_y": model.k_primary, "c_s": 1e4})
    rss0 = rss_mib()
    t0 = time.perf_counter()
    fp = FrequencyPrecompute(model.M0, model.C0, model.K0, model.V, outputs, s, B=model.B,
                             input_mix=delay_mix(model.delays, s), Y_ref=baseline,
                             keep_modes=True)  # fmt: skip
    t_pre = time.perf_counter() - t0
    mem = rss_mib() - rss0
    t0 = time.perf_counter()
    # the stability engine reuses the frequency engine's eigendecomposition (same reference)
    sp = StabilityPrecompute(model.M0, model.C0, model.K0, model.V, baseline, modes=fp.modes)
    t_pre_stab = time.perf_counter() - t0
    mem_all = rss_mib() - rss0
    ones = np.ones((s.size, 1))
    times, stab_times, reports = [], [], []
    cands = random_candidates(nets, n_candidates, 7)
    for net, values in cands:
        t0 = time.perf_counter()
        Y = net.admittance(s, values)
        fp.mean_square(Y, ones, weight)
        times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        reports.append(sp.analyse(net.rational(values)))
        stab_times.append(time.perf_counter() - t0)
    # the least-damped pole against dense eigenvalues of the physical realisation, for two
    # candidates (about 20 s each at n = 2000)
    pole_err = 0.0
    for k in (0, 3 % len(cands)):
        net, values = cands[k]
        pp = physical_poles(model.M0, model.C0, model.K0, from_v(model.V), net.rational(values))
        p_ref = pp[np.argmax(pp.real)]
        p_ref = complex(p_ref.real, abs(p_ref.imag))
        pole_err = max(pole_err, abs(reports[k].pole - p_ref) / abs(p_ref))
    # accuracy against the direct solve at 12 frequencies, for one candidate
    net, values = cands[1 % len(cands)]
    idx = np.linspace(0, N_FREQ - 1, 12).astype(int)
    Y = net.admittance(s, values)
    H = fp.transfer(Y)[idx]
    Bs = delayed_input(model.B, model.delays, s[idx])
    Hd = transfer(model.M0, model.C0, model.K0, Bs, model.V, Y[idx], s[idx], outputs)
    err = float(np.max(np.abs(H - Hd) / np.max(np.abs(Hd), axis=0)))
    # lmopt in batches, per network, against the one-at-a-time path, as the evaluator
    # (DesignEvaluator.evaluate_batch) does it: the batch's admittance coefficients once,
    # the compiled diagonal-form cost, the stability engine given the same RationalBatch
    from lmopt.devices.batch import rational_batch

    rng = np.random.default_rng(11)
    bf, bs, b_cost_err, b_pole_err, b_methods = [], [], 0.0, 0.0, set()
    bv, v_line, v_total, v_wrong = [], 0, 0, 0  # the verdict batches (verdict_batch)
    for name in ("L1", "L2", "L3", "L4", "L5", "L6"):
        bnet = nets[name]
        V = np.array([[10 ** rng.uniform(*RANGES[e.name]) for e in bnet.elements]
                      for _ in range(batch)])  # fmt: skip
        t0 = time.perf_counter()
        rb = rational_batch(bnet, V)
        Jb = fp.mean_square_rational_batch(rb.num, rb.den, ones, weight)
        bf.append((time.perf_counter() - t0) / batch)
        t0 = time.perf_counter()
        reps_b = sp.analyse_batch(rb, 0.0, "auto")
        bs.append((time.perf_counter() - t0) / batch)
        b_methods |= {rp.method for rp in reps_b}
        t0 = time.perf_counter()
        ver_b = sp.verdict_batch(rb, 0.0, "auto")
        bv.append((time.perf_counter() - t0) / batch)
        for vq, pq in zip(ver_b, reps_b, strict=True):  # against every certified pole
            v_total += 1
            v_line += vq.method == "line"
            v_wrong += vq.stable != pq.stable or (
                vq.method == "line" and not pq.pole.real < vq.sigma_line
            )
        for q in range(batch):
            Js = fp.mean_square(bnet.admittance(s, V[q]), ones, weight)
            b_cost_err = max(b_cost_err, abs(Jb[q] - Js) / Js)
        for q in range(2):
            one = sp.analyse(bnet.rational(V[q]), 0.0, "auto")
            b_pole_err = max(b_pole_err, abs(reps_b[q].pole - one.pole) / abs(one.pole))
    # modal peer: dense eigendecomposition of the physical state, modal FRF, poles
    loc = from_v(model.V)
    ssp = assemble(model.M0, model.C0, model.K0, model.B, loc, net.rational(values), outputs)
    Np = ssp.n_states
    delay = np.exp(-np.outer(s, model.delays))
    t0 = time.perf_counter()
    lam_t = np.linalg.eigvals(ssp.A[:2, :2])  # warm-up
    Rt = np.ones((Np, model.B.shape[1]), dtype=complex)
    Gt = 1.0 / (s[:, None] - np.linspace(-1, -2, Np)[None, :] + 0j)
    _ = (Gt * (delay @ Rt.T)) @ (ssp.C @ np.eye(Np)).T.astype(complex)
    t_frf = time.perf_counter() - t0
    peer_est = 15.0 * Np**3 / 2e10 + t_frf  # 15 N^3: the peer at n = 500 (0.74 s)
    peer = None
    if peer_est < DENSE_LIMIT_S:
        t0 = time.perf_counter()
        ssp = assemble(model.M0, model.C0, model.K0, model.B, loc, net.rational(values), outputs)
        lam_t, X = np.linalg.eig(ssp.A)
        R = np.linalg.solve(X, ssp.B.astype(complex))
        Hm = ((1.0 / (s[:, None] - lam_t[None, :])) * (delay @ R.T)) @ (ssp.C @ X).T
        Hm = Hm + delay @ ssp.D.T
        float(np.sqrt(np.sum(np.abs(Hm) ** 2, axis=1) @ weight))
        lam_t[int(np.argmax(lam_t.real))]
        peer = time.perf_counter() - t0
    # dense baseline, if it fits in the time limit
    t0 = time.perf_counter()
    ss = assemble(model.M0, model.C0, model.K0, model.B, loc, net.rational(values), outputs,
                  realisation="paper")  # fmt: skip
    t_asm = time.perf_counter() - t0
    ss.frequency_response(s[:1])  # warm-up
    t0 = time.perf_counter()
    ss.frequency_response(s[1:6])
    per_f = (time.perf_counter() - t0) / 5
    est = t_asm + per_f * N_FREQ + 25.0 * ss.n_states**3 / 2e10  # eig at ~20 GFlop/s
    dense = None
    if est < DENSE_LIMIT_S:
        t0 = time.perf_counter()
        ss = assemble(model.M0, model.C0, model.K0, model.B, loc, net.rational(values), outputs,
                      realisation="paper")  # fmt: skip
        ss.frequency_response(s)
        np.linalg.eigvals(ss.A)
        dense = time.perf_counter() - t0
    return {
        "n": model.n,
        "r": model.r,
        "model": ("vehicle" if model.n_vehicles == 1 else f"train x{model.n_vehicles}")
        + (f", bending to {f_max_hz:g} Hz" if f_max_hz else ""),
        "n_flex": model.n_flex,
        "method": fp.method,
        "border": fp.n_border,
        "precompute_s": t_pre,
        "candidate_ms": 1e3 * statistics.median(times),
        "mem_mib": mem,
        "stab_pre_s": t_pre_stab,
        "stab_ms": 1e3 * statistics.median(stab_times),
        "total_ms": 1e3
        * statistics.median([a + b for a, b in zip(times, stab_times, strict=True)]),
        "mem_all_mib": mem_all,
        "stab_fast": sum(rep.method == "fast" for rep in reports),
        "shared": bool(sp.shared_modes),
        "pole_err": pole_err,
        "err": err,
        "check": fp.check_error,
        "dense_s": dense,
        "batch": batch,
        "batch_freq_us": 1e6 * statistics.median(bf),
        "batch_stab_us": 1e6 * statistics.median(bs),
        "batch_verdict_us": 1e6 * statistics.median(bv),
        "verdict_total_us": 1e6 * statistics.median([a + b for a, b in zip(bf, bv, strict=True)]),
        "verdict_line": v_line,
        "verdict_count": v_total,
        "verdict_wrong": v_wrong,
        "batch_total_us": 1e6 * statistics.median([a + b for a, b in zip(bf, bs, strict=True)]),
        "batch_cost_err": b_cost_err,
        "batch_pole_err": b_pole_err,
        "batch_methods": sorted(b_methods),
        "peer_s": peer,
        "peer_est_s": peer_est,
        "dense_est_s": est,
        "states": ss.n_states,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 50, 200, 500, 1000, 2000])
    ap.add_argument("--devices", type=int, nargs="+", default=[4, 8, 16])
    ap.add_argument("--candidates", type=int, default=30)
    ap.add_argument("--batch", type=int, default=64, help="candidates per batch")
    ap.add_argument("--row", type=int, nargs=2, metavar=("N", "R"), help=argparse.SUPPRESS)
    ap.add_argument(
        "--f-max-hz", type=float, default=0.0,
        help="bending modes spread geometrically up to this frequency (one vehicle, r = 4; "
        "default 0: the free beam's, far above the band at large n)",
    )  # fmt: skip
    ap.add_argument(
        "--blas-threads", type=int, default=1,
        help="BLAS threads (default 1; 0 leaves the environment alone): on a busy 2-core "
        "machine OpenBLAS's thread hand-off on small matrices makes timings vary 10x",
    )  # fmt: skip
    args = ap.parse_args()
    set_blas_threads(args.blas_threads)
    if args.row:
        print(json.dumps(row(args.row[0], args.row[1], args.candidates, args.batch,
                             args.f_max_hz)))  # fmt: skip
        return
    load0 = os.getloadavg()[0]
    results = []
    for r in args.devices:
        for n in args.sizes:
            proc = subprocess.run(
                [sys.executable, __file__, "--row", str(n), str(r), "--candidates",
                 str(args.candidates), "--batch", str(args.batch),
                 "--f-max-hz", str(args.f_max_hz)],
                capture_output=True, text=True, check=False,
            )  # fmt: skip
            if proc.returncode != 0:
                results.append({"n": n, "r": r, "skip": "failed: " + proc.stderr.strip()[-300:]})
            else:
                results.append(json.loads(proc.stdout.strip().splitlines()[-1]))
            print(f"  done n={n} r={r}", file=sys.stderr, flush=True)
    print(f"{N_FREQ} frequencies, 1 delayed track input, 3 floor accelerations, "
          f"per-candidate median over {args.candidates} random L1..L6 candidates; "
          f"{os.cpu_count()} CPUs, BLAS threads "
          f"{os.environ.get('OPENBLAS_NUM_THREADS', 'default')}, load average {load0:.1f} "
          "at start, "
          f"{os.getloadavg()[0]:.1f} at end (other processes share the machine)")  # fmt: skip
    print()
    print(
        "| model | n | r | method | precompute s | per candidate ms | peak mem MiB | "
        "rel err vs direct | dense per candidate s |"
    )
    print("|---|---:|---:|---|---:|---:|---:|---:|---:|")
    for res in results:
        if "skip" in res:
            print(f"| - | {res['n']} | {res['r']} | ({res['skip']}) | | | | | |")
            continue
        dense = (
            f"{res['dense_s']:.2f}"
            if res["dense_s"] is not None
            else f"> {DENSE_LIMIT_S:.0f} (est. {res['dense_est_s']:.0f}), not run"
        )
        method = res["method"] + (f" +{res['border']} bordered" if res["border"] else "")
        print(
            f"| {res['model']} ({res['n_flex']} modes/car) | {res['n']} | {res['r']} | "
            f"{method} | {res['precompute_s']:.2f} | {res['candidate_ms']:.3f} | "
            f"{res['mem_mib']:.0f} | {res['err']:.1e} | {dense} |"
        )
    print()
    print("With stability (dynamics.stability, certified least-damped pole), the same candidates:")
    print()
    print(
        "| model | n | r | stability precompute s | stability ms | cost + stability ms | "
        "both precomputes s | peak mem both MiB | certified fast | pole err vs dense | "
        "modes shared |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for res in results:
        if "skip" in res:
            continue
        print(
            f"| {res['model']} ({res['n_flex']} modes/car) | {res['n']} | {res['r']} | "
            f"{res['stab_pre_s']:.2f} | {res['stab_ms']:.3f} | {res['total_ms']:.3f} | "
            f"{res['precompute_s'] + res['stab_pre_s']:.1f} | {res['mem_all_mib']:.0f} | "
            f"{res['stab_fast']}/{args.candidates} | {res['pole_err']:.1e} | "
            f"{'yes' if res['shared'] else 'no'} |"
        )
    print()
    print(f"In batches of {args.batch} with the stability verdict (verdict_batch):")
    print()
    print("| model | n | r | stability us/cand | total us/cand | certified by the line | "
          "wrong verdicts (vs the certified poles) | vs modal peer |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for res in results:
        if "skip" in res:
            continue
        peer = res["peer_s"] if res["peer_s"] is not None else res["peer_est_s"]
        print(
            f"| {res['model']} ({res['n_flex']} modes/car) | {res['n']} | {res['r']} | "
            f"{res['batch_verdict_us']:.1f} | {res['verdict_total_us']:.1f} | "
            f"{res['verdict_line']}/{res['verdict_count']} | {res['verdict_wrong']} | "
            f"{1e6 * peer / res['verdict_total_us']:.0f}x |"
        )
    print()
    print(f"In batches of {args.batch} (per network L1..L6), against the modal peer:")
    print()
    print(
        "| model | n | r | frequency us/cand | stability us/cand | total us/cand | stability "
        "methods | max rel diff vs single (cost, pole) | modal peer ms/cand | vs modal peer |"
    )
    print("|---|---:|---:|---:|---:|---:|---|---|---:|---:|")
    for res in results:
        if "skip" in res:
            continue
        peer = res["peer_s"] if res["peer_s"] is not None else res["peer_est_s"]
        tag = "" if res["peer_s"] is not None else " (est.)"
        print(
            f"| {res['model']} ({res['n_flex']} modes/car) | {res['n']} | {res['r']} | "
            f"{res['batch_freq_us']:.1f} | {res['batch_stab_us']:.1f} | "
            f"{res['batch_total_us']:.1f} | {','.join(res['batch_methods'])} | "
            f"{res['batch_cost_err']:.1e}, {res['batch_pole_err']:.1e} | "
            f"{1e3 * peer:.1f}{tag} | {1e6 * peer / res['batch_total_us']:.0f}x |"
        )
    big = [x for x in results if "skip" not in x and x["r"] == 4 and x["n"] >= 1500]
    if big:
        b = max(big, key=lambda x: x["n"])
        pre = b["precompute_s"] + b["stab_pre_s"]
        ok = b["total_ms"] < 5 and pre < 60 and b["mem_all_mib"] < 2048
        print()
        print(
            f"targets at n = {b['n']}, r = 4 (cost + stability): per candidate "
            f"{b['total_ms']:.2f} ms (< 5), precompute {pre:.1f} s (< 60; frequency "
            f"{b['precompute_s']:.1f} + stability {b['stab_pre_s']:.1f}), "
            f"{b['mem_all_mib']:.0f} MiB (< 2048): {'PASS' if ok else 'FAIL'}"
        )
        okv = b["verdict_total_us"] < 1000 and pre < 60 and b["mem_all_mib"] < 2048
        print(
            f"targets at n = {b['n']}, r = 4, batches of {b['batch']} with the stability "
            f"verdict (as lmopt optimise's global stage): per candidate "
            f"{b['verdict_total_us'] / 1e3:.3f} ms (< 1): {'PASS' if okv else 'FAIL'}"
        )
        okb = b["batch_total_us"] < 1000 and pre < 60 and b["mem_all_mib"] < 2048
        print(
            f"targets at n = {b['n']}, r = 4, batches of {b['batch']}: per candidate "
            f"{b['batch_total_us'] / 1e3:.3f} ms (< 1): {'PASS' if okb else 'FAIL'}; "
            f"frequency part {b['batch_freq_us']:.1f} us (< 50)"
        )


if __name__ == "__main__":
    main()
