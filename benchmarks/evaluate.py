"""Per-candidate cost of a ride-comfort evaluation: lmopt's fast path against the usual ways.

Model: :func:`lmopt.examples.testmodels.flexible_vehicle` (the 17-DOF reference vehicle plus
carbody bending modes; n = 200 by default), r = 4 primary lateral devices, at 30 m/s.
Cost: the Wd-weighted RMS lateral floor acceleration (m/s^2) at three floor points
(over each bogie and at the centre, 1.0 m above rail) under one lateral alignment
(ERRI B176 low, temporal PSD at V) reaching the four wheelsets with exact delays,

    J = sqrt( sum_o integral |Wd(jw)|^2 |H_o(jw)|^2 S_t(w) dw ),  H_o = sum_i H_oi e^(-jw tau_i),

on 1000 log-spaced frequencies (trapezoid rule in w), plus a stability check. Candidates:
random element values of the L1..L6 networks (``networks/``).

Paths, per candidate:

(i) lmopt fast: ``network.admittance`` on the grid, then one batched r x r solve and one
    reduction (:class:`lmopt.dynamics.frequency.FrequencyPrecompute`, built once, reference = the
    conventional primary suspension); stability by :mod:`lmopt.dynamics.stability` if it is there
    (else dense eigenvalues of the physical realisation, labelled so).
(ii) dense baseline: the eq. 31 state space (``lmopt.dynamics.statespace.assemble(...,
    realisation="paper")``), ``(sI - A) X = B`` solved at every frequency, dense
    eigenvalues of A.
(iii) python-control: ``control.ss(A, B, C, D)`` and ``control.frequency_response``, poles
    by ``sys.poles()`` (skipped with an install hint if ``control`` is missing).
(iv) modal peer, the strongest alternative: one dense eigendecomposition of the physical
    state space per candidate, ``A = X diag(lam) X^-1``, the modal frequency response
    ``H(jw) = C X diag(1 / (jw - lam)) X^-1 B + D`` on every frequency, and the poles from
    the same eigenvalues.
(v) lmopt in batches (``--batch`` candidates of one network per call), as
    :meth:`lmopt.optimisation.evaluator.DesignEvaluator.evaluate_batch` does it: the admittance
    coefficients of the whole batch (:func:`lmopt.devices.batch.rational_batch`), the diagonal
    form of the frequency engine from them
    (:meth:`lmopt.dynamics.frequency.FrequencyPrecompute.mean_square_rational_batch`; both
    timed as the frequency part) and
    :meth:`lmopt.dynamics.stability.StabilityPrecompute.analyse_batch` of the same batch
    (``method="auto"``: dense eigenvalues below the crossover state size, the certified fast
    path above it), one batch per network L1..L6; per candidate = batch time / batch size.
    The share of the stacked dense eigenvalue call itself (``numpy.linalg.eigvals``) is
    printed too.
(vii) two device groups of the same total r: wheelsets 1-2 and 3-4 each hold their own
    network (:mod:`lmopt.devices.group_design`); the frequency part by the block-diagonal
    Woodbury solve on the same precompute
    (:meth:`lmopt.dynamics.frequency.FrequencyPrecompute.transfer_columns`), stability by
    the certified engine with one admittance per device column
    (:mod:`lmopt.dynamics.column_candidate`; dense eigenvalues of the assembled grouped
    state space timed beside it); the cost of the first pair checked against direct
    Laplace solves, every pair's pole against dense eigenvalues.

Every path's cost is compared in the same run (reference: the dense path; for the batch
candidates, which are too many for it, the one-at-a-time fast path for every candidate and
the dense path on the first candidate of each batch; poles against dense eigenvalues, every
one; the deviation from the modal peer is printed too, it is no reference: its eigenvectors
cost it digits).
(vi) as (v), with the stability verdict of the batch
    (:meth:`lmopt.dynamics.stability.StabilityPrecompute.verdict_batch`: one certifying line
    shared by the batch, the pole path only for a candidate it does not certify stable), as
    the global stage of ``lmopt optimise`` evaluates a population
    (``DesignEvaluator.evaluate_batch(verdict=True)``). Every verdict is checked against
    dense eigenvalues (the run fails on a wrong one).

The last line is ``speedup_vs_dense=<x> speedup_vs_control=<y> speedup_vs_modal=<z>
max_rel_cost_err=<e> speedup_vs_modal_poles=<w>`` (per-candidate medians of the totals,
frequency part plus stability, of the one-at-a-time path (i) for the first two, of the
verdict batches (vi) against the modal peer for the third and of the batches with every
candidate's certified pole (v) for the last; ``nan`` for a skipped column), and
``two_group_ratio=<r>``: (vii)'s total per candidate over (i)'s.

    python benchmarks/evaluate.py [--n-flex 183] [--n-freq 1000] [--candidates 5] [--batch 64]
"""

from __future__ import annotations

import argparse
import importlib
import os
import statistics
import time
from pathlib import Path

import numpy as np
from _common import RANGES, random_candidates, set_blas_threads, trapezoid_weights

from lmopt.devices.batch import rational_batch
from lmopt.devices.group_design import GroupDesign
from lmopt.dynamics.dense_poles import physical_matrices
from lmopt.dynamics.frequency import FrequencyPrecompute, delay_mix
from lmopt.dynamics.group_location import grouped_location
from lmopt.dynamics.laplace import transfer as laplace_transfer
from lmopt.dynamics.location import from_v
from lmopt.dynamics.statespace import Output, assemble, physical_poles
from lmopt.examples.testmodels import flexible_vehicle
from lmopt.io.network_files import network_catalogue
from lmopt.railway.comfort import wd_weighting
from lmopt.railway.track import erri_b176, temporal_psd

ROOT = Path(__file__).resolve().parent.parent


#: log10 ranges of the random element values (N/m, Ns/m, kg), around the railway case.
def cost_from(H: np.ndarray, weight: np.ndarray) -> float:
    """``sqrt(sum_f weight_f sum_o |H_fo|^2)`` for a single combined input (H: n_f x n_out)."""
    return float(np.sqrt(np.sum(np.abs(H) ** 2, axis=1) @ weight))


def median_ms(times: list[float]) -> float:
    return 1e3 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n-flex", type=int, default=183, help="bending modes (n = 17 + n_flex)")
    ap.add_argument("--n-freq", type=int, default=1000)
    ap.add_argument("--candidates", type=int, default=5)
    ap.add_argument("--fast-repeats", type=int, default=20, help="timing repeats, fast path")
    ap.add_argument("--speed", type=float, default=30.0, help="m/s")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--batch", type=int, default=64, help="candidates per batch (v)")
    ap.add_argument("--batch-repeats", type=int, default=3, help="timing repeats per batch")
    ap.add_argument(
        "--blas-threads", type=int, default=1,
        help="BLAS threads (default 1; 0 leaves the environment alone): on a busy 2-core "
        "machine OpenBLAS's thread hand-off on small matrices makes timings vary 10x",
    )  # fmt: skip
    args = ap.parse_args()
    set_blas_threads(args.blas_threads)

    V = args.speed
    model = flexible_vehicle(args.n_flex, V)
    n, r = model.n, model.r
    f_hz = np.logspace(np.log10(0.1), np.log10(30.0), args.n_freq)
    w = 2 * np.pi * f_hz
    s = 1j * w
    S_t = temporal_psd(lambda om: erri_b176(om, "low"), V)(w)  # m^2/(rad/s)
    wd2 = np.abs(wd_weighting(s)) ** 2
    weight = S_t * wd2 * trapezoid_weights(w)  # per frequency, for |H|^2 in (m/s^2/m)^2
    points = {"floor_front": 9.5, "floor_centre": 0.0, "floor_rear": -9.5}
    outputs = [
        Output(nm, "acceleration", weights=model.carbody_lateral(x, 1.0))
        for nm, x in points.items()
    ]
    nets = network_catalogue([ROOT / "networks"])
    baseline = nets["L1"].rational({"k_y": model.k_primary, "c_s": 1e4})
    cands = random_candidates(nets, args.candidates, args.seed)
    delay = np.exp(-np.outer(s, model.delays))  # (n_f, 4)
    print(
        f"flexible vehicle n = {n} (17 + {args.n_flex} bending modes, first "
        f"{model.flex_hz[0] if args.n_flex else float('nan'):.1f} Hz), r = {r}, V = {V:g} m/s, "
        f"{args.n_freq} frequencies {f_hz[0]:g}-{f_hz[-1]:g} Hz, {args.candidates} candidates"
    )

    # ---- (i) lmopt fast path
    t0 = time.perf_counter()
    fp = FrequencyPrecompute(
        model.M0, model.C0, model.K0, model.V, outputs, s,
        B=model.B, input_mix=delay_mix(model.delays, s), Y_ref=baseline,
    )  # fmt: skip
    t_pre_freq = time.perf_counter() - t0
    ones = np.ones((s.size, 1))
    stab_label = "lmopt.dynamics.stability least_damped (certified fast path)"
    stab_pre = None
    t_pre_stab = float("nan")
    try:
        faststab = importlib.import_module("lmopt.dynamics.stability")
        t0 = time.perf_counter()
        stab_pre = faststab.StabilityPrecompute(model.M0, model.C0, model.K0, model.V, baseline)
        t_pre_stab = time.perf_counter() - t0
    except Exception as exc:  # not there yet, or its API differs: say so and go dense
        stab_label = (
            f"dense eig of the physical realisation (lmopt.dynamics.stability unavailable: "
            f"{type(exc).__name__})"
        )
    loc = from_v(model.V)
    fast_f, fast_s, fast_cost, stab_methods, pole_errs = [], [], [], [], []
    for net, values in cands:
        tf = []
        for _ in range(args.fast_repeats):
            t0 = time.perf_counter()
            Y = net.admittance(s, values)
            J = np.sqrt(fp.mean_square(Y, ones, weight, None))
            tf.append(time.perf_counter() - t0)
        fast_f.append(statistics.median(tf))
        fast_cost.append(J)
        ts = []
        for _ in range(max(1, args.fast_repeats // 4)):  # median of repeats, like the cost
            t0 = time.perf_counter()
            adm = net.rational(values)
            if stab_pre is not None:
                rep = stab_pre.analyse(adm, 0.0)
                method = rep.method
                p_fast = complex(rep.pole)
            else:
                pp = physical_poles(model.M0, model.C0, model.K0, loc, adm)
                method = "dense"
                p_fast = complex(pp[np.argmax(pp.real)])
            ts.append(time.perf_counter() - t0)
        stab_methods.append(method)
        fast_s.append(statistics.median(ts))
        # the same least-damped physical pole from dense eigenvalues (not timed here)
        pp = physical_poles(model.M0, model.C0, model.K0, loc, adm)
        p_ref = pp[np.argmax(pp.real)]
        p_ref = complex(p_ref.real, abs(p_ref.imag))
        p_fast = complex(p_fast.real, abs(p_fast.imag))
        pole_errs.append(abs(p_fast - p_ref) / abs(p_ref))

    # ---- (ii) dense baseline: eq. 31 state space, per-frequency solve, dense eigenvalues
    dense_f, dense_s, dense_cost, n_states = [], [], [], []
    for net, values in cands:
        t0 = time.perf_counter()
        ss = assemble(
            model.M0, model.C0, model.K0, model.B, loc, net.rational(values), outputs,
            realisation="paper",
        )  # fmt: skip
        Hss = ss.frequency_response(s)  # (n_f, n_out, 4)
        H = np.einsum("foi,fi->fo", Hss, delay)
        dense_cost.append(cost_from(H, weight))
        dense_f.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        np.linalg.eigvals(ss.A)
        dense_s.append(time.perf_counter() - t0)
        n_states.append(ss.n_states)

    # ---- (iii) python-control
    try:
        control = importlib.import_module("control")
    except ImportError:
        control = None
        print("python-control is not installed: pip install -e .[bench]  (column skipped)")
    ctl_f, ctl_s, ctl_cost = [], [], []
    if control is not None:
        for net, values in cands:
            t0 = time.perf_counter()
            ss = assemble(
                model.M0, model.C0, model.K0, model.B, loc, net.rational(values), outputs,
                realisation="paper",
            )  # fmt: skip
            sys_ = control.ss(ss.A, ss.B, ss.C, ss.D)
            resp = control.frequency_response(sys_, w)
            # (n_out, n_in, n_f), omega ascending; 'fresp' is deprecated in 0.10.2
            fr = np.asarray(resp.frdata if hasattr(resp, "frdata") else resp.fresp)
            H = np.einsum("oif,fi->fo", fr, delay)
            ctl_cost.append(cost_from(H, weight))
            ctl_f.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            sys_.poles()
            ctl_s.append(time.perf_counter() - t0)

    # ---- (iv) modal peer: dense eigendecomposition of the physical state, modal FRF, poles
    def modal_peer(net, values) -> tuple[float, complex, float, float]:
        """Cost, least-damped pole, eigendecomposition time and FRF time of one candidate."""
        t0 = time.perf_counter()
        ss = assemble(model.M0, model.C0, model.K0, model.B, loc, net.rational(values), outputs)
        lam, X = np.linalg.eig(ss.A)
        R = np.linalg.solve(X, ss.B.astype(complex))  # X^-1 B, (N, 4)
        CX = ss.C @ X
        t_eig = time.perf_counter() - t0
        t0 = time.perf_counter()
        Rd = delay @ R.T  # (n_f, N): the delayed inputs combined
        G = 1.0 / (s[:, None] - lam[None, :])
        H = (G * Rd) @ CX.T + delay @ ss.D.T  # (n_f, n_out)
        J = cost_from(H, weight)
        t_frf = time.perf_counter() - t0
        p = lam[int(np.argmax(lam.real))]
        return J, complex(p.real, abs(p.imag)), t_eig, t_frf

    peer_f, peer_s, peer_cost = [], [], []
    for net, values in cands:
        J, _p, te, tfr = modal_peer(net, values)
        peer_cost.append(J)
        peer_f.append(tfr)
        peer_s.append(te)

    # ---- (v) lmopt in batches: one batch of --batch candidates per network
    def eigvals_share(rb) -> float:
        """Median time (s) of the stacked ``numpy.linalg.eigvals`` calls alone that the dense
        batch path makes for ``rb`` (0 where the batch takes the fast path)."""
        if stab_pre is None or stab_pre.auto_dense_below_batch < 2 * n:
            return 0.0
        sb = rb.split()
        t_all = 0.0
        for q in sorted(set(sb.n_states.tolist())):
            idx = [int(i) for i in np.flatnonzero(sb.n_states == q)]
            if 2 * n + r * q > stab_pre.auto_dense_below_batch:
                continue
            A = physical_matrices(model.M0, model.C0, model.K0, model.V, sb.b_inf[idx],
                                   sb.d[idx], sb.k0[idx], sb.realisation(idx))  # fmt: skip
            te = []
            for _ in range(args.batch_repeats):
                t0 = time.perf_counter()
                np.linalg.eigvals(A)
                te.append(time.perf_counter() - t0)
            t_all += statistics.median(te)
        return t_all

    rng = np.random.default_rng(args.seed + 1)
    bat_f, bat_s, bat_methods, bat_eig, bat_v, ver_methods = [], [], [], [], [], []
    ver_wrong = 0  # verdicts that disagree with dense eigenvalues
    bat_cost_err, bat_pole_err, bat_dense_err, bat_peer_err = [], [], [], []
    for name in ("L1", "L2", "L3", "L4", "L5", "L6"):
        net = nets[name]
        V = np.array([[10 ** rng.uniform(*RANGES[e.name]) for e in net.elements]
                      for _ in range(args.batch)])  # fmt: skip
        tf, ts, tv = [], [], []
        for _ in range(args.batch_repeats):
            t0 = time.perf_counter()
            rb = rational_batch(net, V)
            Jb = np.sqrt(fp.mean_square_rational_batch(rb.num, rb.den, ones, weight, None))
            tf.append(time.perf_counter() - t0)
            if stab_pre is not None:
                t0 = time.perf_counter()
                reps = stab_pre.analyse_batch(rb, 0.0, "auto")
                ts.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                verdicts = stab_pre.verdict_batch(rb, 0.0, "auto")
                tv.append(time.perf_counter() - t0)
        bat_f.append(statistics.median(tf) / args.batch)
        bat_s.append(statistics.median(ts) / args.batch if ts else float("nan"))
        bat_v.append(statistics.median(tv) / args.batch if tv else float("nan"))
        ver_methods += [rp.method for rp in verdicts] if stab_pre is not None else []
        bat_eig.append(eigvals_share(rb) / args.batch)
        bat_methods += [rp.method for rp in reps] if stab_pre is not None else []
        for q, v in enumerate(V):
            # every candidate against the one-at-a-time fast path (itself checked against
            # dense above) and the modal peer (reported; it is less accurate: eigenvectors)
            Js = np.sqrt(fp.mean_square(net.admittance(s, v), ones, weight, None))
            bat_cost_err.append(abs(Jb[q] - Js) / Js)
            Jp, _pp, _, _ = modal_peer(net, v)
            bat_peer_err.append(abs(Jb[q] - Jp) / Jp)
            if stab_pre is not None:
                pp = physical_poles(model.M0, model.C0, model.K0, loc, net.rational(v))
                p_ref = pp[np.argmax(pp.real)]
                p_ref = complex(p_ref.real, abs(p_ref.imag))
                pb = complex(reps[q].pole)
                bat_pole_err.append(abs(complex(pb.real, abs(pb.imag)) - p_ref) / abs(p_ref))
                vq = verdicts[q]  # stable as dense says; a line verdict: every pole left of it
                ver_wrong += vq.stable != bool(p_ref.real < 0.0) or (
                    vq.method == "line" and not p_ref.real < vq.sigma_line
                )
        # the first candidate of each batch against the dense path (eq. 31, solve per f)
        ss = assemble(model.M0, model.C0, model.K0, model.B, loc, net.rational(V[0]), outputs,
                      realisation="paper")  # fmt: skip
        Jd = cost_from(np.einsum("foi,fi->fo", ss.frequency_response(s), delay), weight)
        bat_dense_err.append(abs(Jb[0] - Jd) / Jd)

    # ---- (vii) two device groups of the same total r: wheelsets 1-2 and 3-4 each with its
    # own network (candidate k and k + 1), the block-diagonal Woodbury solve on the same
    # precompute and the certified stability engine with one admittance per device column
    # (its own precompute on the grouped location, the same reference); dense eigenvalues
    # of the assembled grouped state space timed beside it and the pole checked against them
    glo = grouped_location(("front", "rear"), [from_v(model.V[:, :2]), from_v(model.V[:, 2:])])
    t0 = time.perf_counter()
    stab_two = faststab.StabilityPrecompute(model.M0, model.C0, model.K0, glo, baseline)
    t_pre_two = time.perf_counter() - t0
    two_f, two_s, two_d, two_err, two_pole_err, two_methods = [], [], [], [], [], []
    for k, (net_a, vals_a) in enumerate(cands):
        net_b, vals_b = cands[(k + 1) % len(cands)]
        design = GroupDesign(("front", "rear"), (net_a, net_b), (2, 2))
        vals = np.concatenate([net_a.values_vector(vals_a), net_b.values_vector(vals_b)])
        tf = []
        for _ in range(args.fast_repeats):
            t0 = time.perf_counter()
            J2 = np.sqrt(fp.mean_square(design.admittance(s, vals), ones, weight, None))
            tf.append(time.perf_counter() - t0)
        two_f.append(statistics.median(tf))
        ts = []
        for _ in range(max(1, args.fast_repeats // 4)):  # as (i): rational form and pole
            t0 = time.perf_counter()
            adm2 = design.rational(vals)
            rep2 = stab_two.analyse(adm2, 0.0)
            ts.append(time.perf_counter() - t0)
        two_s.append(statistics.median(ts))
        two_methods.append(rep2.method)
        t0 = time.perf_counter()
        pp = physical_poles(model.M0, model.C0, model.K0, glo, design.rational(vals))
        two_d.append(time.perf_counter() - t0)
        p_ref = pp[np.argmax(pp.real)]
        p_ref = complex(p_ref.real, abs(p_ref.imag))
        p_two = complex(rep2.pole.real, abs(rep2.pole.imag))
        two_pole_err.append(abs(p_two - p_ref) / abs(p_ref))
        if k == 0:  # the reference: direct Laplace solves with one admittance per column
            Hd = laplace_transfer(
                model.M0, model.C0, model.K0, model.B, glo.U, design.admittance(s, vals), s,
                outputs, inputs=delay[:, :, None],
            )  # fmt: skip
            Jd = cost_from(Hd[:, :, 0], weight)
            two_err.append(abs(J2 - Jd) / Jd)
    del pp
    two_tot = [a + b for a, b in zip(two_f, two_s, strict=True)]

    # ---- report
    fast_tot = [a + b for a, b in zip(fast_f, fast_s, strict=True)]
    dense_tot = [a + b for a, b in zip(dense_f, dense_s, strict=True)]
    ctl_tot = [a + b for a, b in zip(ctl_f, ctl_s, strict=True)]
    print(
        f"precompute (once): frequency {t_pre_freq:.2f} s (method {fp.method}, "
        f"cond {fp.cond_modal:.1e}, check error {fp.check_error:.1e}); stability "
        f"{t_pre_stab:.2f} s"
    )
    print(f"stability, fast path: {stab_label}; methods used: {sorted(set(stab_methods))}")
    print(f"dense state space: {min(n_states)}-{max(n_states)} states (eq. 31, 'paper')")
    print()
    print("| path | frequency part ms | stability ms | total ms | speedup (total) |")
    print("|---|---:|---:|---:|---:|")
    med_fast = median_ms(fast_tot)
    rows = [("(i) lmopt fast", fast_f, fast_s, fast_tot), ("(ii) dense", dense_f, dense_s,
            dense_tot)]  # fmt: skip
    if control is not None:
        rows.append(("(iii) python-control", ctl_f, ctl_s, ctl_tot))
    peer_tot = [a + b for a, b in zip(peer_f, peer_s, strict=True)]
    rows.append(("(iv) modal peer", peer_f, peer_s, peer_tot))
    bat_tot = [a + b for a, b in zip(bat_f, bat_s, strict=True)]
    rows.append((f"(v) lmopt batches of {args.batch}", bat_f, bat_s, bat_tot))
    ver_tot = [a + b for a, b in zip(bat_f, bat_v, strict=True)]
    rows.append((f"(vi) lmopt batches of {args.batch}, verdict", bat_f, bat_v, ver_tot))
    for name, ff, st, tt in rows:
        print(
            f"| {name} | {median_ms(ff):.3f} | {median_ms(st):.3f} | {median_ms(tt):.3f} | "
            f"{median_ms(tt) / med_fast:.1f}x |"
        )
    print()
    print(
        "| candidate | network | J fast m/s^2 | J dense | J control | rel err fast | rel err ctl |"
    )
    print("|---|---|---:|---:|---:|---:|---:|")
    errs = []
    for k, (net, _values) in enumerate(cands):
        ef = abs(fast_cost[k] - dense_cost[k]) / dense_cost[k]
        errs.append(ef)
        jc, ec = float("nan"), float("nan")
        if control is not None:
            jc = ctl_cost[k]
            ec = abs(jc - dense_cost[k]) / dense_cost[k]
            errs.append(ec)
        print(
            f"| {k} | {net.name} | {fast_cost[k]:.6e} | {dense_cost[k]:.6e} | {jc:.6e} | "
            f"{ef:.1e} | {ec:.1e} |"
        )
    print()
    print(
        f"least damped physical pole, fast vs dense eigenvalues: max relative error "
        f"{max(pole_errs):.1e} (target 1e-6)"
    )
    errs_peer = [abs(a - b) / b for a, b in zip(peer_cost, dense_cost, strict=True)]
    print(f"modal peer cost vs dense: max relative error {max(errs_peer):.1e}")
    n_b = len(bat_cost_err)
    print(
        f"batches: {n_b} candidates, stability methods {sorted(set(bat_methods))}; cost vs "
        f"the one-at-a-time path max rel err {max(bat_cost_err):.1e}, first of each batch vs "
        f"dense {max(bat_dense_err):.1e} (vs the modal peer {max(bat_peer_err):.1e}); pole vs "
        "dense eigenvalues max rel err " + (f"{max(bat_pole_err):.1e}" if bat_pole_err else "nan")
    )
    med_bat = median_ms(bat_tot)
    sp_modal = median_ms(peer_tot) / med_bat
    print(
        f"batches of {args.batch}: {1e3 * med_bat:.1f} us per candidate (frequency part "
        f"{1e3 * median_ms(bat_f):.1f} us, stability {1e3 * median_ms(bat_s):.1f} us); modal "
        f"peer {median_ms(peer_tot):.3f} ms (eig {median_ms(peer_s):.3f}, FRF "
        f"{median_ms(peer_f):.3f}): {sp_modal:.1f}x"
    )
    med_ver = median_ms(ver_tot)
    sp_verdict = median_ms(peer_tot) / med_ver
    n_line = ver_methods.count("line")
    print(
        f"batches of {args.batch}, stability verdict (verdict_batch, as the global stage of "
        f"lmopt optimise): {1e3 * med_ver:.1f} us per candidate (stability "
        f"{1e3 * median_ms(bat_v):.1f} us); {n_line} of {len(ver_methods)} certified by the "
        f"shared line, the others by the pole path; verdicts against dense eigenvalues: "
        f"{ver_wrong} wrong; {sp_verdict:.1f}x the modal peer"
    )
    if max(bat_eig) > 0:
        print(
            f"of which the stacked dense eigenvalues (numpy.linalg.eigvals of the physical "
            f"state matrices): {1e3 * median_ms(bat_eig):.1f} us per candidate "
            f"({median_ms(bat_eig) / med_bat:.0%} of the total)"
        )
    errs += bat_cost_err + bat_dense_err
    sp_dense = median_ms(dense_tot) / med_fast
    sp_ctl = median_ms(ctl_tot) / med_fast if control is not None else float("nan")
    print(
        f"frequency part only: speedup vs dense {median_ms(dense_f) / median_ms(fast_f):.0f}x"
        + (
            f", vs python-control {median_ms(ctl_f) / median_ms(fast_f):.0f}x"
            if control is not None
            else ""
        )
    )
    two_ratio = median_ms(two_tot) / med_fast
    print(
        f"(vii) two groups (wheelsets 1-2, 3-4; r = 4 in all): frequency part "
        f"{median_ms(two_f):.3f} ms ({median_ms(two_f) / median_ms(fast_f):.2f}x the one-group "
        f"fast path), stability (certified, one admittance per column; methods "
        f"{sorted(set(two_methods))}) {median_ms(two_s):.3f} ms "
        f"({median_ms(two_s) / median_ms(fast_s):.2f}x (i)'s), total {median_ms(two_tot):.3f} "
        f"ms = {two_ratio:.2f}x (i); precompute {t_pre_two:.2f} s; dense eigenvalues of the "
        f"grouped state space {median_ms(two_d):.3f} ms; cost vs direct Laplace solves rel err "
        f"{max(two_err):.1e}; pole vs dense eigenvalues max rel err {max(two_pole_err):.1e}"
    )
    print(
        f"{os.cpu_count()} CPUs, BLAS threads {os.environ.get('OPENBLAS_NUM_THREADS', 'default')}"
        f"; load average {os.getloadavg()[0]:.1f} (shared machine)"
    )
    print(f"speedup_vs_dense={sp_dense:.1f} speedup_vs_control={sp_ctl:.1f} "
          f"speedup_vs_modal={sp_verdict:.1f} max_rel_cost_err={max(errs):.2e} "
          f"speedup_vs_modal_poles={sp_modal:.1f} two_group_ratio={two_ratio:.2f}")  # fmt: skip
    if ver_wrong:
        raise SystemExit(f"{ver_wrong} stability verdicts disagree with dense eigenvalues")
    if max(two_pole_err) > 1e-6:
        raise SystemExit(f"a two-group pole is {max(two_pole_err):.1e} from dense eigenvalues")


if __name__ == "__main__":
    main()
