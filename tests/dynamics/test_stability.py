"""The fast least-damped pole (dynamics.stability) against dense eigenvalues of the physical state.

Every case compares the fast answer with ``lmopt.dynamics.statespace.physical_poles`` (dense
eigenvalues of the physical realisation): the same pole to 1e-6 relative and the same
stability verdict. The fast path is required to certify itself on the models used here
(``method == "fast"``); the dense fallback is exercised separately.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import twomass
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lmopt.devices.admittance import Admittance
from lmopt.dynamics.stability import (
    StabilityPrecompute,
    dense_least_damped,
    least_damped_pole,
)
from lmopt.dynamics.statespace import physical_poles
from lmopt.examples.testmodels import flexible_vehicle
from lmopt.io.network_files import network_catalogue
from lmopt.model.location import from_v
from lmopt.railway.vehicle import build_vehicle

ROOT = Path(__file__).resolve().parents[2]
CATALOGUE = network_catalogue([ROOT / "networks"])
FACTORS = (0.2, 1.0, 5.0, 30.0)  # scale of k_y; the other elements at their defaults


def _designs():
    """(name, admittance) for every network at several element values."""
    out = []
    for name, net in CATALOGUE.items():
        for f in FACTORS:
            vals = net.defaults.copy()
            vals[0] *= f  # k_y first in every layout
            out.append((f"{name}-ky*{f:g}", net.rational(vals)))
        # all elements scaled together (different dynamics of the internal states)
        out.append((f"{name}-all*3", net.rational(net.defaults * 3.0)))
    return out


DESIGNS = _designs()


def _dense(M, C, K, U, adm) -> np.ndarray:
    return physical_poles(M, C, K, from_v(U), adm)


def _check_against_dense(
    pre: StabilityPrecompute,
    M,
    C,
    K,
    U,
    adm,
    label: str,
    margin: float = 0.0,
    require_fast: bool = True,
) -> str:
    rep = pre.analyse(adm, margin)
    poles = _dense(M, C, K, U, adm)
    re_max = float(np.max(poles.real))
    scale = max(float(np.max(np.abs(poles))) * 1e-6, 1e-9)
    # every dense pole that ties for the largest real part (within the tolerance)
    tied = poles[poles.real >= re_max - 1e-6 * max(abs(re_max), scale)]
    tied = np.where(tied.imag < 0, tied.conj(), tied)
    dist = np.min(np.abs(tied - rep.pole))
    assert dist <= 1e-6 * max(abs(rep.pole), scale), (
        f"{label}: fast {rep.pole} ({rep.method}, {rep.reason}) vs dense max {tied}"
    )
    if abs(re_max + margin) > 1e-6 * max(abs(re_max), scale):
        assert rep.stable == (re_max < -margin), label
    if require_fast:
        assert rep.method == "fast", f"{label}: {rep.method}: {rep.reason}"
        assert rep.count_right == 0
        # next to a device pole the residual's scale holds its first-order change over the
        # certified radius (s Y(s) turns there), so its floor is higher
        dev = pre._candidate(adm).device_poles
        near_device = dev.size and np.min(np.abs(dev - rep.pole)) <= 1e-6 * abs(rep.pole)
        assert np.isnan(rep.residual) or rep.residual <= (1e-6 if near_device else 1e-8)
    return rep.method


@pytest.mark.parametrize("V", [twomass.V1, twomass.V2], ids=["V1", "V2"])
def test_two_mass_all_networks(V):
    M, C, K = twomass.M0, twomass.C0, twomass.K0
    pre = StabilityPrecompute(M, C, K, V)
    assert pre.available, pre.reason
    for label, adm in DESIGNS:
        _check_against_dense(pre, M, C, K, V, adm, f"two-mass {label}")


@pytest.mark.parametrize("speed", [20.0, 30.0, 40.0, 90.0])
def test_vehicle_all_networks(speed):
    veh = build_vehicle(speed, include_primary_lateral=False)
    M, C, K, U = veh.M0, veh.C0, veh.K0, veh.V_primary
    pre = StabilityPrecompute(M, C, K, U)
    assert pre.available, pre.reason
    n_unstable = 0
    for label, adm in DESIGNS:
        _check_against_dense(pre, M, C, K, U, adm, f"V={speed} {label}")
        n_unstable += not pre.analyse(adm).stable
    if speed < 87.0:
        assert 0 < n_unstable < len(DESIGNS)  # both verdicts are exercised
    else:  # above the critical speed no design here stabilises the vehicle
        assert n_unstable == len(DESIGNS)


def test_conventional_vehicle_unstable_at_90():
    """Critical speed ~87 m/s: at 90 m/s the primary springs alone leave a hunting pole."""
    veh = build_vehicle(90.0, include_primary_lateral=False)
    k = veh.params.k_py_total
    spring = Admittance.from_coefficients([k], [1.0, 0.0])
    pre = StabilityPrecompute(veh.M0, veh.C0, veh.K0, veh.V_primary)
    pole, stable, method = pre.least_damped(spring)
    dense = dense_least_damped(veh.M0, veh.C0, veh.K0, veh.V_primary, spring)
    assert method == "fast"
    assert not stable and not dense.stable
    assert pole.real > 0
    assert abs(pole - dense.pole) <= 1e-6 * abs(dense.pole)
    # and the same vehicle at 30 m/s is stable
    veh30 = build_vehicle(30.0, include_primary_lateral=False)
    pre30 = StabilityPrecompute(veh30.M0, veh30.C0, veh30.K0, veh30.V_primary, Y_ref=spring)
    p30, s30, m30 = pre30.least_damped(spring)
    assert s30 and m30 == "fast" and p30.real < 0


def test_reference_design_and_margin():
    """A user reference (the L1 default) and a decay-rate margin."""
    veh = build_vehicle(30.0, include_primary_lateral=False)
    M, C, K, U = veh.M0, veh.C0, veh.K0, veh.V_primary
    pre = StabilityPrecompute(M, C, K, U, Y_ref=CATALOGUE["L1"].rational())
    assert pre.reference[2] == pytest.approx(2.55e5)
    for label, adm in DESIGNS[::3]:
        for margin in (0.0, 0.5, 2.0):
            _check_against_dense(pre, M, C, K, U, adm, f"ref L1 {label} m={margin}", margin)


def test_count_matches_dense():
    """The argument-principle count equals the number of dense poles right of a line."""
    veh = build_vehicle(40.0, include_primary_lateral=False)
    M, C, K, U = veh.M0, veh.C0, veh.K0, veh.V_primary
    pre = StabilityPrecompute(M, C, K, U)
    for name in ("L1", "L4", "L6"):
        adm = CATALOGUE[name].rational()
        poles = _dense(M, C, K, U, adm)
        for sigma in (-20.0, -3.0, -1.0, -0.2, 0.0, 1.0, 3.0):
            cnt, _ = pre.count_right_of(adm, sigma)
            assert cnt == int(np.sum(poles.real > sigma)), (name, sigma)


def test_free_function_paths():
    M, C, K, V = twomass.M0, twomass.C0, twomass.K0, twomass.V1
    adm = CATALOGUE["L4"].rational()
    pre = StabilityPrecompute(M, C, K, V)
    p_d, s_d, m_d = least_damped_pole(M, C, K, V, adm)
    p_f, s_f, m_f = least_damped_pole(M, C, K, V, adm, precompute=pre, method="fast")
    assert m_d == "dense" and m_f == "fast"
    assert least_damped_pole(M, C, K, V, adm, precompute=pre)[2] == "dense"  # auto: small
    assert s_d == s_f and abs(p_d - p_f) <= 1e-10 * abs(p_d)
    assert least_damped_pole(M, C, K, V, adm, precompute=pre, method="dense")[2] == "dense"
    with pytest.raises(ValueError):
        least_damped_pole(M, C, K, V, adm, method="bogus")
    # the candidate equal to its reference
    pre_ref = StabilityPrecompute(M, C, K, V, Y_ref=CATALOGUE["L1"].rational())
    same = CATALOGUE["L1"].rational()
    p, _, m = pre_ref.least_damped(same)
    assert m == "fast"
    assert abs(p - dense_least_damped(M, C, K, V, same).pole) <= 1e-10 * abs(p)


def test_poor_reduction_never_misses():
    """A deliberately poor reduced model: the certification catches what Newton misses."""
    veh = build_vehicle(40.0, include_primary_lateral=False)
    M, C, K, U = veh.M0, veh.C0, veh.K0, veh.V_primary
    pre = StabilityPrecompute(M, C, K, U, n_modes=2, n_least_damped=0, n_refine=1)
    assert pre._T.shape[1] < veh.M0.shape[0]  # a real reduction
    methods = [
        _check_against_dense(pre, M, C, K, U, adm, f"poor {label}", require_fast=False)
        for label, adm in DESIGNS
    ]
    assert set(methods) <= {"fast", "dense-fallback"}


def test_rigid_mode_not_seen_by_devices_is_reported():
    """A rigid-body mode the devices cannot touch stays a (double) pole at 0 of every design."""
    n = 3
    M = np.diag([1000.0, 1500.0, 800.0])
    K = np.zeros((n, n))
    K[1:, 1:] = [[2e5, -1e5], [-1e5, 3e5]]  # DOF 0 free
    C = np.zeros((n, n))
    C[1:, 1:] = [[2e3, -1e3], [-1e3, 2e3]]
    U = np.array([[0.0], [1.0], [-1.0]])  # the device does not touch DOF 0
    pre = StabilityPrecompute(M, C, K, U)
    for name in ("L1", "L4"):
        rep = pre.analyse(CATALOGUE[name].rational())
        assert rep.method == "fast"
        assert abs(rep.pole) < 1e-9 and not rep.stable  # Re = 0 is not in the open LHP


def test_defective_reference_falls_back_to_dense():
    """An inerter-only reference leaves a rigid-body Jordan block the devices see."""
    rng = np.random.default_rng(0)
    n = 3
    A = rng.standard_normal((n, n))
    M = 1e3 * (A @ A.T / n + np.eye(n))
    B = rng.standard_normal((n, n))
    Cm = rng.standard_normal((n, n))
    P = np.eye(n) - np.ones((n, n)) / n  # rigid mode (1, 1, 1)
    K = 1e6 * (B @ B.T / n) @ P
    C = 1e4 * (Cm @ Cm.T / n) @ P
    U = rng.standard_normal((n, 2))
    pre = StabilityPrecompute(M, C, K, U, Y_ref=Admittance.from_coefficients([500.0, 0.0], [1.0]))
    assert not pre.available and "modal form" in pre.reason
    for name in ("L1", "L5"):
        adm = CATALOGUE[name].rational()
        rep = pre.analyse(adm)
        assert rep.method == "dense-fallback" and rep.reason == pre.reason
        assert rep.pole == dense_least_damped(M, C, K, U, adm).pole


@st.composite
def _random_system(draw):
    seed = draw(st.integers(0, 2**31 - 1))
    n = draw(st.integers(2, 6))
    r = draw(st.integers(1, 3))
    rigid = draw(st.booleans())
    creep = draw(st.floats(0.0, 1.5))
    net = draw(st.sampled_from(sorted(CATALOGUE)))
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    M = 1e3 * (A @ A.T / n + np.eye(n))
    B = rng.standard_normal((n, n))
    K = 1e6 * (B @ B.T / n + 0.1 * np.eye(n))
    K += creep * 1e6 * rng.standard_normal((n, n))  # non-symmetric, can destabilise
    Cm = rng.standard_normal((n, n))
    C = 1e4 * (Cm @ Cm.T / n) + creep * 2e3 * rng.standard_normal((n, n))
    if rigid:  # a rigid-body mode e: K e = 0, C e = 0 (double pole at 0 without devices)
        e = rng.standard_normal(n)
        P = np.eye(n) - np.outer(e, e) / (e @ e)
        K, C = K @ P, C @ P
    U = rng.standard_normal((n, r))
    logf = rng.uniform(-1.0, 1.0, size=len(CATALOGUE[net].elements))
    adm = CATALOGUE[net].rational(CATALOGUE[net].defaults * 10.0**logf)
    return M, C, K, U, adm, f"seed={seed} n={n} r={r} rigid={rigid} creep={creep:.2f} {net}"


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_random_system())
def test_random_nonsymmetric_systems(case):
    M, C, K, U, adm, label = case
    pre = StabilityPrecompute(M, C, K, U)
    if not pre.available:  # allowed, but must then answer densely and correctly
        assert pre.analyse(adm).method == "dense-fallback"
    _check_against_dense(pre, M, C, K, U, adm, label, require_fast=False)


def test_random_systems_mostly_fast_and_both_verdicts():
    """The random family exercises stable and unstable cases, and the fast path certifies."""
    rng = np.random.default_rng(7)
    verdicts, methods = [], []
    for i in range(40):
        n, r = int(rng.integers(2, 7)), int(rng.integers(1, 4))
        A = rng.standard_normal((n, n))
        M = 1e3 * (A @ A.T / n + np.eye(n))
        B = rng.standard_normal((n, n))
        creep = 1.5 * (i % 2)
        K = 1e6 * (B @ B.T / n + 0.1 * np.eye(n)) + creep * 1e6 * rng.standard_normal((n, n))
        Cm = rng.standard_normal((n, n))
        C = 1e4 * (Cm @ Cm.T / n)
        if i % 3 == 0:
            e = rng.standard_normal(n)
            P = np.eye(n) - np.outer(e, e) / (e @ e)
            K, C = K @ P, C @ P
        U = rng.standard_normal((n, r))
        name = sorted(CATALOGUE)[i % 6]
        adm = CATALOGUE[name].rational()
        pre = StabilityPrecompute(M, C, K, U)
        methods.append(_check_against_dense(pre, M, C, K, U, adm, f"i={i}", require_fast=False))
        verdicts.append(pre.analyse(adm).stable)
    assert any(verdicts) and not all(verdicts)
    assert methods.count("fast") >= 0.9 * len(methods), methods


# --------------------------------------------------------------------------- large-model paths
# The series evaluation of G(s) (dynamics.polesum) and the sketched residual are the defaults for
# large models only; here they are forced on small and medium ones and checked the same way.
FORCED = {"series_above": 0, "sketch_above": 0}


@pytest.mark.parametrize("speed", [30.0, 90.0])
def test_vehicle_series_and_sketch_paths(speed):
    veh = build_vehicle(speed, include_primary_lateral=False)
    M, C, K, U = veh.M0, veh.C0, veh.K0, veh.V_primary
    pre = StabilityPrecompute(M, C, K, U, **FORCED)
    assert pre.available and pre._ps.use_series and pre._sketch is not None
    assert pre.series_error <= 1e-12 and pre.modal_error <= 1e-10
    for label, adm in DESIGNS:
        _check_against_dense(pre, M, C, K, U, adm, f"series V={speed} {label}")


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_random_system())
def test_random_systems_series_and_sketch_paths(case):
    M, C, K, U, adm, label = case
    pre = StabilityPrecompute(M, C, K, U, **FORCED)
    _check_against_dense(pre, M, C, K, U, adm, f"series {label}", require_fast=False)


@pytest.mark.slow
def test_flexible_vehicle_series_path_and_sketched_residual():
    """A 100-DOF flexible carbody: series path against dense, sketch against full residual."""
    from lmopt.examples.testmodels import flexible_vehicle

    m = flexible_vehicle(83, 30.0)
    M, C, K, U = m.M0, m.C0, m.K0, m.V
    pre = StabilityPrecompute(M, C, K, U, **FORCED)
    full = StabilityPrecompute(M, C, K, U, sketch_rows=0, series_above=10**9)
    assert pre._ps.use_series and not full._ps.use_series and full._sketch is None
    for label, adm in DESIGNS[::4]:
        _check_against_dense(pre, M, C, K, U, adm, f"flexible {label}")
        rep, ref = pre.analyse(adm), full.analyse(adm)
        assert abs(rep.pole - ref.pole) <= 1e-9 * abs(ref.pole)
        # the sketched residual estimates the full one at the same pole within a small factor
        cand = full._candidate(adm)
        r_full = full._residual(cand, ref.pole)
        r_sketch = pre._residual(cand, ref.pole)
        assert r_full <= 1e-8 and 0.2 <= r_sketch / max(r_full, 1e-300) <= 5.0, label
        # a point that is no pole gives a large residual either way
        off = ref.pole + 0.3 * abs(ref.pole)
        assert pre._residual(cand, off) > 1e-4 and full._residual(cand, off) > 1e-4


def test_reduced_eigenproblem_equals_physical_realisation():
    """The lean Ritz step equals the dense poles of the reduced physical realisation."""
    from lmopt.dynamics.dense_poles import _location

    veh = build_vehicle(40.0, include_primary_lateral=False)
    pre = StabilityPrecompute(veh.M0, veh.C0, veh.K0, veh.V_primary, n_modes=6, n_least_damped=2)
    for label, adm in DESIGNS:
        got = np.sort_complex(pre._ritz(pre._candidate(adm)))
        want = np.sort_complex(
            physical_poles(pre._Mred, pre._Cred, pre._Kred, _location(pre._Ured), adm)
        )
        assert got.shape == want.shape, label
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.max(np.abs(want)))


def test_line_sum_without_weak_modes_keeps_g_and_poles():
    """On the certifying line, weakly coupled modes enter G through their moments only."""
    from lmopt.examples.testmodels import flexible_vehicle

    m = flexible_vehicle(83, 30.0)
    M, C, K, U = m.M0, m.C0, m.K0, m.V
    ref = CATALOGUE["L1"].rational({"k_y": m.k_primary, "c_s": 1e4})
    pre = StabilityPrecompute(M, C, K, U, ref)
    assert pre.n_cut > 0 and pre._ps_line is not pre._ps
    assert pre._ps_line.poles.size == pre.lam.size - pre.n_cut + 3
    assert 0.0 < pre.cut_error <= 1e-6 and pre.modal_error <= 1e-10
    r = U.shape[1]

    def full(s: complex) -> np.ndarray:
        return ((1.0 / (s - pre.lam)) @ pre._Zm).reshape(r, r)

    # every G used by Newton and the local circle: the full modal sum, equal to direct solves
    for s in (2j, 15.0 + 40j, 300j, 3e4j):
        D = s * s * pre._Mr + s * pre._Cr + pre._Kr
        Gd = U.T @ np.linalg.solve(D, U.astype(complex))
        assert np.linalg.norm(pre._G(np.array([s]))[0] - Gd) <= 1e-10 * np.linalg.norm(Gd)
    # the line's G: within cut_error of the full sum, from low frequency to the far end
    ws = pre.omega_lo * np.logspace(0, np.log10(1e4 * pre.omega_big / pre.omega_lo), 40)
    for s in np.concatenate([0.1 + 1j * ws, -1.0 + 1j * ws]):
        Gl = pre._ps_line.evaluate(np.array([s]), derivative=False)[0].reshape(r, r)
        assert np.linalg.norm(Gl - full(s)) <= 2 * pre.cut_error * np.linalg.norm(full(s))
    for label, adm in DESIGNS[::2]:
        _check_against_dense(pre, M, C, K, U, adm, f"cut {label}")


def test_modes_shared_with_the_frequency_precompute():
    """One eigendecomposition for both engines: same poles as the stability engine's own."""
    from lmopt.dynamics.frequency import FrequencyPrecompute
    from lmopt.dynamics.statespace import Output
    from lmopt.examples.testmodels import flexible_vehicle

    m = flexible_vehicle(33, 30.0)
    M, C, K, U = m.M0, m.C0, m.K0, m.V
    ref = CATALOGUE["L1"].rational({"k_y": m.k_primary, "c_s": 1e4})
    s = 2j * np.pi * np.logspace(-1, np.log10(30.0), 200)
    outs = [Output("floor", "acceleration", weights=m.carbody_lateral(0.0, 1.0))]
    fp = FrequencyPrecompute(M, C, K, U, outs, s, B=m.B, Y_ref=ref, keep_modes=True)
    assert fp.method == "modal" and fp.modes is not None
    assert FrequencyPrecompute(M, C, K, U, outs, s, B=m.B, Y_ref=ref).modes is None
    shared = StabilityPrecompute(M, C, K, U, ref, modes=fp.modes)
    own = StabilityPrecompute(M, C, K, U, ref)
    assert shared.shared_modes and not own.shared_modes
    assert shared.modal_error <= 1e-10
    for label, adm in DESIGNS[::3]:
        a, b = shared.analyse(adm), own.analyse(adm)
        assert a.method == b.method == "fast", label
        assert abs(a.pole - b.pole) <= 1e-9 * abs(b.pole), label
        _check_against_dense(shared, M, C, K, U, adm, f"shared {label}")
    # modes of another reference fail the direct-solve check: the engine computes its own
    other = CATALOGUE["L1"].rational({"k_y": 3.0 * m.k_primary, "c_s": 1e4})
    sp = StabilityPrecompute(M, C, K, U, other, modes=fp.modes)
    assert sp.available and not sp.shared_modes
    with pytest.raises(ValueError, match="Y_ref"):
        StabilityPrecompute(M, C, K, U, modes=fp.modes)
    lam, Vx, R = fp.modes
    bad = StabilityPrecompute(M, C, K, U, ref, modes=(lam[:-2], Vx, R))
    assert bad.available and not bad.shared_modes


# --------------------------------------------------------------------------- batches
def _assert_batch_equals_single(pre: StabilityPrecompute, adms: list, label: str) -> None:
    """analyse_batch equals analyse one at a time: pole to rounding, verdict and path."""
    for method in ("fast", "auto"):
        batch = pre.analyse_batch(adms, 0.0, method)
        for q, adm in enumerate(adms):
            one = pre.analyse(adm, 0.0, method)
            b = batch[q]
            assert b.method == one.method and b.stable == one.stable, (label, q, method)
            # dense: the batch builds its state matrices by one shared solve, the single path
            # per candidate; an ill-conditioned eigenvalue (a random system with a rigid mode
            # and creep) turns that rounding into 2e-12. fast: the batch evaluates G at more
            # points per product (other BLAS blocking, other last bits), and Newton's method
            # stops within its tolerance of the zero: 4e-12 for seed 1052262, n = 2, rigid,
            # creep 1 (the same on the code before the batch's Ritz matrices were stacked)
            tol = 1e-9 if one.method == "dense" else 1e-10
            assert abs(b.pole - one.pole) <= tol * abs(one.pole), (label, q, b, one)


@pytest.mark.slow
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_random_system())
def test_random_systems_batch_equals_single(case):
    """The hypothesis systems: the drawn design plus one design of every network, in one
    batch (mixed internal-state counts, so several reduced-model sizes)."""
    M, C, K, U, adm, label = case
    pre = StabilityPrecompute(M, C, K, U)
    adms = [adm] + [d for _, d in DESIGNS[1::5]]
    _assert_batch_equals_single(pre, adms, label)
    # and against dense eigenvalues
    for q, rep in enumerate(pre.analyse_batch(adms[:4])):
        p = _dense(M, C, K, U, adms[q])
        p = p[np.argmax(p.real)]
        assert abs(rep.pole.real - p.real) <= 1e-6 * abs(p), (label, q)


def test_flexible_vehicle_batch_equals_single():
    """A 200-DOF flexible carbody (line sum with weak modes cut, sketched residual above
    300 DOFs not reached): every design of every network in one batch."""
    from lmopt.examples.testmodels import flexible_vehicle

    m = flexible_vehicle(183, 30.0)
    ref = CATALOGUE["L1"].rational({"k_y": m.k_primary, "c_s": 1e4})
    pre = StabilityPrecompute(m.M0, m.C0, m.K0, m.V, ref)
    adms = [d for _, d in DESIGNS]
    batch = pre.analyse_batch(adms)
    assert sum(b.method == "fast" for b in batch) == len(adms)
    _assert_batch_equals_single(pre, adms[::4], "flexible")


def test_dense_batch_equals_dense():
    veh = build_vehicle(30.0, include_primary_lateral=False)
    M, C, K, U = veh.M0, veh.C0, veh.K0, veh.V_primary
    from lmopt.dynamics.stability import dense_least_damped_batch

    adms = [d for _, d in DESIGNS]
    for b, adm in zip(dense_least_damped_batch(M, C, K, U, adms, 0.5), adms, strict=True):
        one = dense_least_damped(M, C, K, U, adm, 0.5)
        assert b.method == "dense" and b.stable == one.stable
        assert abs(b.pole - one.pole) <= 1e-13 * abs(one.pole)


@pytest.mark.parametrize("n_flex", [0, 33])
def test_batch_of_element_values_equals_the_list_of_admittances(n_flex):
    """analyse_batch (and dense_least_damped_batch) of a RationalBatch, split and realised for
    the whole batch, equal the same of the list of Network.rational admittances and the
    dense eigenvalues of each candidate (17-DOF vehicle: dense batches; n = 50: fast path)."""
    from lmopt.devices.batch import rational_batch
    from lmopt.dynamics.stability import dense_least_damped_batch
    from lmopt.examples.testmodels import flexible_vehicle

    m = flexible_vehicle(n_flex, 30.0)
    ref = CATALOGUE["L1"].rational({"k_y": m.k_primary, "c_s": 1e4})
    pre = StabilityPrecompute(m.M0, m.C0, m.K0, m.V, ref)
    rng = np.random.default_rng(5)
    for name in ("L1", "L3", "L6"):
        net = CATALOGUE[name]
        V = net.defaults * 10 ** rng.uniform(-0.5, 0.5, (6, len(net.elements)))
        rb = rational_batch(net, V)
        adms = [net.rational(v) for v in V]
        reps = pre.analyse_batch(rb, 0.1, "auto")
        assert {r.method for r in reps} == {"dense" if n_flex == 0 else "fast"}
        for got, one, adm in zip(reps, pre.analyse_batch(adms, 0.1, "auto"), adms, strict=True):
            assert got.method == one.method and got.stable == one.stable
            assert abs(got.pole - one.pole) <= 1e-10 * abs(one.pole)
            p = _dense(m.M0, m.C0, m.K0, m.V, adm)
            p = p[np.argmax(p.real)]
            assert abs(got.pole - complex(p.real, abs(p.imag))) <= 1e-6 * abs(p)
        if n_flex == 0:
            lst = dense_least_damped_batch(m.M0, m.C0, m.K0, m.V, adms, 0.1)
            for a, b in zip(dense_least_damped_batch(m.M0, m.C0, m.K0, m.V, rb, 0.1), lst,
                            strict=True):  # fmt: skip
                assert abs(a.pole - b.pole) <= 1e-12 * abs(b.pole) and a.stable == b.stable


@pytest.mark.parametrize(("n_flex", "expect"), [(13, "dense"), (23, "fast")])
def test_batch_engine_choice_at_the_crossover(n_flex, expect):
    """analyse_batch(method="auto") on either side of the measured crossover (BATCH_DENSE_BELOW
    states; benchmarks/crossover.py): n = 30 (60-68 states) dense, n = 40 (80-88) fast;
    both answers equal dense eigenvalues."""
    from lmopt.dynamics.stability import BATCH_DENSE_BELOW
    from lmopt.examples.testmodels import flexible_vehicle

    m = flexible_vehicle(n_flex, 30.0)
    ref = CATALOGUE["L1"].rational({"k_y": m.k_primary, "c_s": 1e4})
    pre = StabilityPrecompute(m.M0, m.C0, m.K0, m.V, ref)
    adms = [d for _, d in DESIGNS[::3]]
    sizes = [2 * m.n + m.r * a.split().n_states for a in adms]
    assert (
        (max(sizes) <= BATCH_DENSE_BELOW) if expect == "dense" else (min(sizes) > BATCH_DENSE_BELOW)
    )
    reps = pre.analyse_batch(adms, 0.0, "auto")
    assert {r.method for r in reps} == {expect}
    for rep, adm in zip(reps, adms, strict=True):
        p = _dense(m.M0, m.C0, m.K0, m.V, adm)
        p = p[np.argmax(p.real)]
        assert abs(rep.pole - complex(p.real, abs(p.imag))) <= 1e-6 * abs(p)


def test_relaxation_poles_next_to_the_device_pole_are_certified():
    """L3 with a weak damper and a large inerter (c_s = 100 Ns/m, b_s = 2e4 kg): each of the
    four devices leaves a relaxation pole about 3e-10 1/s from its own pole -c/b = -0.005
    1/s, the least-damped poles of the vehicle. Newton's method finds them to rounding in
    s, but there s Y(s) turns over 1e-10 1/s, and the residual test on s Y alone rejected
    them (1.3e-6 against 1e-6): the fast path fell back to dense eigenvalues (seconds at
    n = 2000). The residual's scale now holds the first-order change over the certified
    radius; a point 1e-5 1/s from the poles must still fail it."""
    nets = network_catalogue([ROOT / "networks"])
    model = flexible_vehicle(23, 20.0, f_max_hz=2000.0)
    M, C, K, U = model.M0, model.C0, model.K0, model.V
    pre = StabilityPrecompute(M, C, K, U, nets["L1"].rational({"k_y": model.k_primary,
                                                              "c_s": 1e4}))  # fmt: skip
    adm = nets["L3"].rational({"k_y": model.k_primary, "c_s": 100.0, "b_s": 2e4})
    rep = pre.analyse(adm)
    poles = _dense(M, C, K, U, adm)
    p_ref = poles[np.argmax(poles.real)]
    assert rep.method == "fast", rep.reason
    assert abs(rep.pole - complex(p_ref.real, abs(p_ref.imag))) <= 1e-6 * abs(p_ref)
    assert abs(rep.pole.real + 0.005) < 1e-9  # next to -c/b, not the device pole itself
    assert rep.pole != -0.005
    cand = pre._candidate(adm)
    assert pre._residual(cand, rep.pole) <= pre.residual_tol
    assert pre._residual(cand, complex(-0.005 + 1e-5)) > 1e3 * pre.residual_tol
    (batch,) = pre.analyse_batch([adm])
    assert batch.method == "fast" and abs(batch.pole - rep.pole) <= 1e-9 * abs(rep.pole)


def test_starts_that_converge_to_one_pole_find_its_neighbour_by_deflation():
    """Two lightly damped pole pairs 3.6e-4 rad/s apart next to a device resonance (L5 on
    the 200-DOF flexible vehicle; at n = 2000 they are 7e-6 apart and the plain iteration
    found one of them from both leading starts, so the line counted the other and the fast
    path fell back to dense eigenvalues, 20 s a time). Here both starts are put on the
    second pair: the deflated iteration must reach the first and certify it."""
    model = flexible_vehicle(183, 20.0, f_max_hz=2000.0)
    M, C, K, U = model.M0, model.C0, model.K0, model.V
    nets = network_catalogue([ROOT / "networks"])
    pre = StabilityPrecompute(M, C, K, U, nets["L1"].rational({"k_y": model.k_primary,
                                                              "c_s": 1e4}))  # fmt: skip
    adm = Admittance(
        np.array([205.25215945558105, 7768000.0, 6714291.765499477, 62256457033.213005]),
        np.array([1.0, 0.652587932845374, 8014.476961021241, 0.0]),
    )
    poles = _dense(M, C, K, U, adm)
    up = np.sort_complex(poles[poles.imag > 0])[::-1]
    up = up[np.argsort(-up.real)]
    p1, p2 = up[0], up[1]
    assert abs(p1 - p2) < 1e-3 and abs(p1 - p2) > 1e-6 * abs(p1)
    z, _ = pre._newton(pre._candidate(adm), np.array([p2 * (1 + 1e-9), p2 * (1 - 1e-9)]))
    assert z.size == 1 and abs(z[0] - p2) <= 1e-9 * abs(p2)  # both starts: the same pole
    zd, _ = pre._newton(pre._candidate(adm), np.array([p2 * (1 + 1e-9)]), known=z)
    assert zd.size == 1 and abs(zd[0] - p1) <= 1e-9 * abs(p1)
    pre._starts = lambda cand, ritz: (np.array([p2 * (1 + 1e-9), p2 * (1 - 1e-9)]), [])
    rep = pre.analyse(adm)
    assert rep.method == "fast", rep.reason
    assert abs(rep.pole - p1) <= 1e-6 * abs(p1)


def test_candidates_of_a_batch_equal_one_at_a_time():
    """The batch's candidates (one stacked split, realisation and device-pole call per
    number of states) against :meth:`_candidate` of each row's admittance, for every shipped
    network over its whole bounds (some rows are split one at a time by the batch)."""
    from lmopt.devices.batch import rational_batch

    model = flexible_vehicle(0, 30.0)
    pre = StabilityPrecompute(model.M0, model.C0, model.K0, model.V, CATALOGUE["L1"].rational(
        {"k_y": model.k_primary, "c_s": 1e4}))  # fmt: skip
    rng = np.random.default_rng(3)
    s = np.array([0.3 + 2.0j, -1.0 + 40.0j, 5.0 + 700.0j])
    one_by_one = 0
    for name in ("L1", "L2", "L3", "L4", "L5", "L6"):
        net = CATALOGUE[name]
        lo = np.log10([e.lower for e in net.elements])
        hi = np.log10([e.upper for e in net.elements])
        V = 10 ** rng.uniform(lo, hi, (40, len(net.elements)))
        rb = rational_batch(net, V)
        idx = [q for q in range(len(rb)) if q not in rb.failed()]
        one_by_one += len(set(idx) & set(rb.split().rows))
        for i, got in zip(idx, pre._candidates(rb, idx), strict=True):
            ref = pre._candidate(rb.admittance(i))
            assert got.q == ref.q, name
            for a, b in ((got.db, ref.db), (got.dd, ref.dd), (got.dk, ref.dk)):
                assert abs(a - b) <= 1e-12 * max(abs(b), 1.0), name
            hg, hpg = got.h(s)
            hr, hpr = ref.h(s)
            np.testing.assert_allclose(hg, hr, rtol=1e-10)
            np.testing.assert_allclose(hpg, hpr, rtol=1e-10)
            np.testing.assert_allclose(np.sort_complex(got.device_poles),
                                       np.sort_complex(ref.device_poles), rtol=1e-9)  # fmt: skip
            for A, b, c in (got.realisation, ref.realisation):
                assert A.shape == (got.q, got.q) and b.shape == (got.q, 1)
                assert c.shape == (1, got.q)
            if got.q:
                tf = [np.array([(c @ np.linalg.solve(z * np.eye(got.q) - A, b))[0, 0] for z in s])
                      for A, b, c in (got.realisation, ref.realisation)]  # fmt: skip
                np.testing.assert_allclose(tf[0], tf[1], rtol=1e-9)
    assert one_by_one > 0  # the batch's one-at-a-time rows were exercised too


def test_count_with_deflation_rows_on_either_side_of_the_line():
    """Deflation rows ``(p, a)`` anywhere off the line leave the count unchanged: a factor
    ``(s - a) / (s - p)`` with ``a`` or ``p`` right of the line changes the winding of ``f``
    by one, and :func:`_deflation_shift` takes it back. Rows left of, across and right of the
    line, against the dense count; the same rows without the correction miss by the shift."""
    from lmopt.dynamics.argument_principle import _Batch, _deflation_shift

    veh = build_vehicle(40.0, include_primary_lateral=False)
    M, C, K, U = veh.M0, veh.C0, veh.K0, veh.V_primary
    pre = StabilityPrecompute(M, C, K, U)
    adm = CATALOGUE["L4"].rational()
    poles = _dense(M, C, K, U, adm)
    for sigma in (-3.0, -1.0, 0.0):
        want = int(np.sum(poles.real > sigma))
        for p, a, shift in (
            (sigma - 2.0 + 5.0j, sigma - 9.0 + 5.0j, 0),  # both left
            (sigma - 0.5 + 3.0j, sigma + 0.7 + 3.5j, 2),  # zero added right (and conjugate)
            (sigma + 0.4 + 8.0j, sigma - 1.0 + 8.0j, -2),  # pole added right
            (sigma + 0.3 + 2.0j, sigma + 2.0 + 2.5j, 0),  # both right
        ):
            rows = np.array([[p, a], [np.conj(p), np.conj(a)]])
            assert _deflation_shift(rows, sigma) == shift
            cnt, _ = pre.count_right_of(adm, sigma, deflate=rows)
            assert cnt == want, (sigma, p, a)
            cand = pre._candidate(adm)
            line = pre._line(cand, sigma, rows, np.zeros(0))
            assert line is not None
            (out,), _ = pre._track(_Batch.of([cand]), [line[0]])
            raw = pre._line_count(cand, sigma, line[1], out)  # without the correction
            assert raw == want + shift, (sigma, p, a)


def test_line_pairs_the_certified_pole_with_the_reference_mode_across_the_line():
    """The least damped pole of an L6 candidate on the 200-DOF flexible vehicle sits 0.01 1/s
    left of the reference's least damped mode, which is then right of the certifying line:
    a pole of ``f`` 0.01 1/s from the line at 4 rad/s. The line deflates the certified zero
    with that mode as its partner (instead of a point far to the left), which removes both
    sharp features: the same certified pole, with fewer points on the line."""
    from lmopt.dynamics.argument_principle import _deflation

    model = flexible_vehicle(183, 30.0)
    pre = StabilityPrecompute(model.M0, model.C0, model.K0, model.V, CATALOGUE["L1"].rational(
        {"k_y": model.k_primary, "c_s": 1e4}))  # fmt: skip
    # k_y, b_s2, c_s, k_s, b_s (a candidate of benchmarks/stability_batch.py)
    adm = CATALOGUE["L6"].rational(np.array([1.125e7, 23.52, 5278.0, 4.990e7, 62.05]))
    rep = pre.analyse(adm)
    assert rep.method == "fast", rep.reason
    poles = _dense(model.M0, model.C0, model.K0, model.V, adm)
    p_dense = _upper(poles[np.argmax(poles.real)])
    assert abs(rep.pole - p_dense) <= 1e-6 * abs(p_dense)
    lam = pre.lam[np.argmax(pre.lam.real)]
    assert rep.sigma_line < lam.real < rep.sigma_line + 0.1  # the reference mode across
    rows = pre._line_deflation(rep.sigma_line, np.array([rep.pole]))
    assert any(abs(r[0] - rep.pole) < 1e-12 and abs(r[1] - _upper(lam)) < 1e-12 for r in rows)
    # without the pairing (the far partner only), the same count takes more points
    paired = rep.n_evaluations
    pre._line_deflation = lambda sigma, zeros: _deflation(zeros, sigma, pre.omega_lo)
    far = pre.analyse(adm)
    assert far.method == "fast" and abs(far.pole - rep.pole) <= 1e-9 * abs(rep.pole)
    assert paired < far.n_evaluations - 10, (paired, far.n_evaluations)


def _upper(z: complex) -> complex:
    return complex(z.real, abs(z.imag))


def test_a_double_pole_found_again_under_deflation_is_kept():
    """Series damper-inerter devices at the four wheelsets: their relaxation poles next to
    the device pole ``-c/b`` are double (front and rear bogie alike). From a start beside
    the double pole, Newton's method converges to a point whose residual (1.3e-6: the null
    vector of ``I + h G`` is ill-conditioned at a double root) fails the 1e-6 check; with
    that zero deflated, the retry converges to the same pole again (1e-13 away, residual
    4e-7). That second copy must be kept, not merged away as a duplicate: then the pole
    passes and the line deflates the double zero twice. Merged, the fast path had nothing
    left and fell back to dense eigenvalues (on the 2000-DOF export of
    benchmarks/flexible_optimise.py: 20 s, at 30 m/s with the smaller reduced basis)."""
    model = flexible_vehicle(0, 30.0)
    M, C, K, U = model.M0, model.C0, model.K0, model.V
    pre = StabilityPrecompute(M, C, K, U, CATALOGUE["L1"].rational({"k_y": 7.768e6,
                                                                   "c_s": 1e4}))  # fmt: skip
    adm = Admittance(np.array([111.8035756956604, 7768000.0, 912221.9569806624]),
                     np.array([1.0, 0.11743331063087825, 0.0]))  # fmt: skip
    poles = _dense(M, C, K, U, adm)
    top = poles[np.argsort(-poles.real)][:2]
    p = complex(top[0].real, 0.0)
    assert abs(top[0] - top[1]) <= 1e-12 * abs(p)  # a double pole
    cand = pre._candidate(adm)
    start = np.array([p * (1 - 1e-7)])
    z, _ = pre._newton(cand, start)
    z2, _ = pre._newton(cand, start, known=z)
    assert z.size == 1 and z2.size == 1
    assert abs(z2[0] - z[0]) <= 1e-9 * abs(p) and abs(z[0] - p) <= 1e-9 * abs(p)  # a copy
    assert pre._residual(cand, complex(z[0])) > pre.residual_tol  # the first one fails
    seen: list[np.ndarray] = []
    certify = pre._certify

    def record(cand, p, refined, zeros, seeds):
        seen.append(zeros.copy())
        return certify(cand, p, refined, zeros, seeds)

    pre._certify = record
    pre._starts = lambda cand, ritz: (start, [])
    rep = pre.analyse(adm, 0.0, "fast")
    assert rep.method == "fast", rep.reason
    assert abs(rep.pole - p) <= 1e-9 * abs(p)
    assert seen and seen[-1].size == 2  # both copies, deflated on the line
    rows = pre._line_deflation(rep.sigma_line, seen[-1])
    assert int(np.sum(np.abs(rows[:, 0] - p) <= 1e-9 * abs(p))) == 2
