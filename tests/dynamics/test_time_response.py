"""Fast exact time responses (dynamics.time_response) against scipy.signal.lsim and
dynamics.responses."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.signal as sig
import twomass

from lmopt.dynamics import responses
from lmopt.dynamics.statespace import Output, assemble
from lmopt.dynamics.time_response import (
    FastPropagator,
    harmonic_response_fast,
    scan_recursion,
    simulate_fast,
    step_response_fast,
)
from lmopt.io.network_files import network_catalogue
from lmopt.model.location import from_v
from lmopt.railway.vehicle import build_vehicle, wheelset_delays

ROOT = Path(__file__).resolve().parents[2]
CATALOGUE = network_catalogue([ROOT / "networks"])


def _rel(y: np.ndarray, ref: np.ndarray) -> float:
    """Largest error relative to max |ref| (per output column)."""
    y = np.asarray(y).reshape(ref.shape[0], -1)
    ref = np.asarray(ref).reshape(ref.shape[0], -1)
    return float(np.max(np.max(np.abs(y - ref), axis=0) / np.max(np.abs(ref), axis=0)))


def _lsim(ss, t, u, x0=None, interp=True) -> np.ndarray:
    _, y, _ = sig.lsim((ss.A, ss.B, ss.C, ss.D), u, t, X0=x0, interp=interp)
    return np.asarray(y).reshape(t.size, -1)


def _two_mass(name: str = "L4", realisation: str = "physical"):
    outputs = [
        Output("x1", "displacement", weights=np.array([1.0, 0.0])),
        Output("a2", "acceleration", weights=np.array([0.0, 1.0])),
        Output("force", "device_force", device=0),
    ]
    return assemble(
        twomass.M0,
        twomass.C0,
        twomass.K0,
        twomass.B,
        from_v(twomass.V1),
        CATALOGUE[name].rational(),
        outputs,
        realisation=realisation,
    )


def _vehicle(speed: float, name: str, realisation: str = "physical", ky: float | None = None):
    veh = build_vehicle(speed, include_primary_lateral=False)
    net = CATALOGUE[name]
    vals = net.defaults.copy()
    if ky is not None:
        vals[0] = ky
    outputs = [Output("carbody_ay", "acceleration", weights=np.eye(17)[0])]
    ss = assemble(
        veh.M0,
        veh.C0,
        veh.K0,
        veh.B,
        from_v(veh.V_primary),
        net.rational(vals),
        outputs,
        realisation=realisation,
    )
    return veh, ss


def _track_inputs(veh, t: np.ndarray, seed: int) -> np.ndarray:
    """A random-walk alignment (m), the same under every wheelset, delayed by x_i / V."""
    rng = np.random.default_rng(seed)
    dt = t[1] - t[0]
    n_pre = int(np.ceil(np.max(wheelset_delays(veh.speed, veh.params)) / dt)) + 2
    tt = dt * np.arange(-n_pre, t.size)
    y = np.cumsum(rng.standard_normal(tt.size)) * 2e-5
    return np.column_stack(
        [np.interp(t - tau, tt, y) for tau in wheelset_delays(veh.speed, veh.params)]
    )


@pytest.mark.parametrize("kernel", ["sos", "complex"])
def test_two_mass_matches_lsim_and_simulate(kernel):
    ss = _two_mass("L4")
    t = np.arange(6001) * 5e-4
    rng = np.random.default_rng(3)
    u = np.cumsum(rng.standard_normal((t.size, 2)), axis=0) * 50.0  # forces, N
    y = simulate_fast(ss, t, u, kernel=kernel)
    assert y.shape == (t.size, 3)
    assert _rel(y, _lsim(ss, t, u)) < 1e-8
    assert _rel(y, responses.simulate(ss, t, u)) < 1e-8
    prop = FastPropagator.build(ss, 5e-4)
    assert prop.method == "modal"


@pytest.mark.parametrize("name", ["L1", "L4", "L6"])
def test_vehicle_random_track_matches_lsim(name):
    veh, ss = _vehicle(40.0, name, ky=7.768e6)
    t = np.arange(20001) * 1e-3
    u = _track_inputs(veh, t, seed=11)
    y = simulate_fast(ss, t, u)
    y_lsim = _lsim(ss, t, u)
    assert _rel(y, y_lsim) < 1e-8
    assert _rel(y, responses.simulate(ss, t, u)) < 1e-8
    assert _rel(simulate_fast(ss, t, u, kernel="complex"), y_lsim) < 1e-8


@pytest.mark.parametrize("dt", [1e-4, 2e-5])
def test_small_time_step_keeps_accuracy(dt):
    """Slow modes (|lambda dt| small) must not lose digits in the real-section kernel."""
    veh, ss = _vehicle(40.0, "L4", ky=7.768e6)
    t = np.arange(10001) * dt
    u = _track_inputs(veh, t, seed=12)
    y_lsim = _lsim(ss, t, u)
    for kernel in ("sos", "complex"):
        assert _rel(simulate_fast(ss, t, u, kernel=kernel), y_lsim) < 1e-8


def test_vehicle_unstable_design_and_initial_state():
    """L4 defaults at 40 m/s are unstable (a growing hunting mode): still exact."""
    veh, ss = _vehicle(40.0, "L4")
    assert np.max(np.linalg.eigvals(ss.A).real) > 0
    t = np.arange(4001) * 1e-3
    u = _track_inputs(veh, t, seed=5)
    x0 = np.random.default_rng(2).standard_normal(ss.n_states) * 1e-4
    y_lsim = _lsim(ss, t, u, x0=x0)
    for kernel in ("sos", "complex"):
        y = simulate_fast(ss, t, u, x0=x0, kernel=kernel)
        assert _rel(y, y_lsim) < 1e-8
    assert _rel(simulate_fast(ss, t, u, x0=x0), responses.simulate(ss, t, u, x0=x0)) < 1e-8


@pytest.mark.parametrize("system", ["two-mass", "vehicle"])
def test_defective_paper_realisation(system):
    """The paper realisation has Jordan blocks at 0: the modal path must not be used."""
    if system == "two-mass":
        ss = _two_mass("L5", realisation="paper")
        t = np.arange(4001) * 5e-4
        u = np.cumsum(np.random.default_rng(1).standard_normal((t.size, 2)), axis=0) * 50.0
    else:
        veh, ss = _vehicle(30.0, "L4", realisation="paper", ky=7.768e6)
        t = np.arange(8001) * 1e-3
        u = _track_inputs(veh, t, seed=4)
    prop = FastPropagator.build(ss, t[1] - t[0])
    assert prop.method in ("schur", "scan")
    assert prop.cond > 1e6 or not np.isfinite(prop.cond)
    if prop.method == "schur":
        assert 0 < prop.n_block < ss.n_states
    y_lsim = _lsim(ss, t, u)
    y_sim = responses.simulate(ss, t, u)
    assert _rel(prop.run(u), y_lsim) < 1e-8
    assert _rel(prop.run(u), y_sim) < 1e-8
    assert _rel(simulate_fast(ss, t, u, method="scan"), y_lsim) < 1e-8
    with pytest.raises(ValueError):
        FastPropagator.build(ss, t[1] - t[0], method="modal")


@pytest.mark.slow
def test_random_systems_all_paths():
    """Random non-symmetric models, both realisations, some with a free rigid-body mode the
    devices do not see (a Jordan block at 0 even in the physical realisation)."""
    rng = np.random.default_rng(2024)
    paths = set()
    for i in range(36):
        n, r, m = int(rng.integers(2, 8)), int(rng.integers(1, 4)), int(rng.integers(1, 3))
        A = rng.standard_normal((n, n))
        M = 1e3 * (A @ A.T / n + np.eye(n))
        B = rng.standard_normal((n, n))
        K = 1e6 * (B @ B.T / n + 0.1 * np.eye(n)) + 3e5 * rng.standard_normal((n, n))
        Cm = rng.standard_normal((n, n))
        C = 1e4 * (Cm @ Cm.T / n)
        U = rng.standard_normal((n, r))
        if i % 3 == 0:  # DOF 0 free and unseen
            P = np.eye(n)
            P[0, 0] = 0.0
            K, C = P @ K @ P, P @ C @ P
            M = P @ M @ P + np.diag(np.eye(n)[0]) * 1e3
            U[0] = 0.0
        net = CATALOGUE[sorted(CATALOGUE)[i % 6]]
        adm = net.rational(net.defaults * 10.0 ** rng.uniform(-1, 1, len(net.elements)))
        outs = [
            Output("a", "acceleration", weights=rng.standard_normal(n)),
            Output("x", "displacement", weights=rng.standard_normal(n)),
        ][: 1 + i % 2]
        realisation = "paper" if i % 4 == 1 else "physical"
        ss = assemble(
            M,
            C,
            K,
            rng.standard_normal((n, m)) * 1e3,
            from_v(U),
            adm,
            outs,
            realisation=realisation,
        )
        dt = 10.0 ** rng.uniform(-4, -2.5)
        t = np.arange(2001) * dt
        u = np.cumsum(rng.standard_normal((t.size, m)), axis=0)
        paths.add(FastPropagator.build(ss, dt).method)
        y = simulate_fast(ss, t, u)
        assert _rel(y, _lsim(ss, t, u)) < 1e-8, (i, realisation)
        assert _rel(simulate_fast(ss, t, u, kernel="complex"), y) < 1e-8
    assert {"modal", "schur"} <= paths


def test_zero_order_hold_and_step():
    veh, ss = _vehicle(30.0, "L3", ky=7.768e6)
    t = np.arange(3001) * 1e-3
    u = _track_inputs(veh, t, seed=8)
    y = simulate_fast(ss, t, u, hold="zoh")
    assert _rel(y, _lsim(ss, t, u, interp=False)) < 1e-8
    assert _rel(y, responses.simulate(ss, t, u, hold="zoh")) < 1e-8
    ys = step_response_fast(ss, t, input_index=2, amplitude=0.01)
    assert _rel(ys, responses.step_response(ss, t, 2, amplitude=0.01)) < 1e-8


@pytest.mark.parametrize("realisation", ["physical", "paper"])
def test_harmonic(realisation):
    ss = _two_mass("L6", realisation=realisation)
    t = np.arange(4001) * 1e-3
    y = harmonic_response_fast(ss, t, input_index=1, f_hz=3.1, amplitude=200.0, phase=0.4)
    ref = responses.harmonic_response(ss, t, 1, 3.1, amplitude=200.0, phase=0.4)
    assert _rel(y, ref) < 1e-8


def test_scan_recursion_matches_loop():
    rng = np.random.default_rng(0)
    Phi = rng.standard_normal((5, 5)) * 0.4
    c = rng.standard_normal((37, 5))
    x = np.zeros(5)
    ref = []
    for k in range(37):
        x = Phi @ x + c[k]
        ref.append(x)
    assert np.allclose(scan_recursion(Phi, c), np.array(ref), rtol=1e-12, atol=1e-12)


def test_contract_errors():
    ss = _two_mass("L1")
    t = np.arange(11) * 1e-3
    with pytest.raises(ValueError):
        simulate_fast(ss, t, np.zeros((11, 3)))
    with pytest.raises(ValueError):
        simulate_fast(ss, np.array([0.0, 0.1, 0.3]), np.zeros((3, 2)))
    with pytest.raises(ValueError):
        simulate_fast(ss, t, np.zeros((11, 2)), method="bogus")
    # one input column given as a vector, like lmopt.dynamics.responses.simulate
    one = assemble(
        twomass.M0,
        twomass.C0,
        twomass.K0,
        twomass.B[:, :1],
        from_v(twomass.V1),
        CATALOGUE["L1"].rational(),
        [Output("x1", "displacement", weights=np.array([1.0, 0.0]))],
    )
    u = np.sin(np.arange(11.0))
    assert _rel(simulate_fast(one, t, u), responses.simulate(one, t, u)) < 1e-10
