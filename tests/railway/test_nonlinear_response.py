"""The nonlinear simulation: small-amplitude equivalence with the linear model, engines,
time-step convergence."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lmopt.dynamics.location import from_v
from lmopt.dynamics.statespace import Output, assemble
from lmopt.dynamics.time_response import simulate_fast
from lmopt.io.network_files import network_catalogue
from lmopt.railway.nonlinear_kernel import HAVE_NUMBA
from lmopt.railway.nonlinear_response import build_nonlinear_system, simulate_nonlinear
from lmopt.railway.track import erri_b176, synthesise_track
from lmopt.railway.vehicle import build_vehicle, wheelset_delays
from lmopt.railway.vehicle_contact import reference_contact

ROOT = Path(__file__).resolve().parents[2]
CATALOGUE = network_catalogue([ROOT / "networks"])
FLOOR = Output("floor_front", "acceleration", weights=np.eye(17)[0] + 9.5 * np.eye(17)[1]
               + 0.8 * np.eye(17)[2])
ENGINES = ["numpy", "numba"] if HAVE_NUMBA else ["numpy"]


def _design(name: str = "L5"):
    net = CATALOGUE[name]
    vals = net.defaults.copy()
    vals[net.element_names.index("k_y")] = 7.768e6
    return net.rational(vals)


def _track(V: float, dt: float, length: float, seed: int = 3, level: str = "low") -> np.ndarray:
    x, y = synthesise_track(lambda o: erri_b176(o, level), length, V * dt, seed,
                            omega_min=2 * np.pi / 100, omega_max=2 * np.pi / 1.0)
    t = np.arange(x.size) * dt
    return np.column_stack([np.interp(t - tau, t, y, period=t[-1] + dt)
                            for tau in wheelset_delays(V)])


def _systems(V: float, law: str = "polach", outputs=(FLOOR,)):
    veh = build_vehicle(V, include_primary_lateral=False)
    adm = _design()
    loc = from_v(veh.V_primary)
    nl = build_nonlinear_system(veh.M0, veh.C0, veh.K0, veh.B, loc, adm, list(outputs),
                                reference_contact(V, law=law))
    ss = assemble(veh.M0, veh.C0, veh.K0, veh.B, loc, adm, list(outputs))
    return nl, ss


@pytest.mark.parametrize("engine", ENGINES)
def test_small_amplitude_equals_the_linear_time_response(engine: str) -> None:
    V, dt = 40.0, 1e-3
    nl, ss = _systems(V)
    u = 1e-4 * _track(V, dt, 800.0 if engine == "numba" else 200.0)
    t = dt * np.arange(u.shape[0])
    y_lin = simulate_fast(ss, t, u)
    r = simulate_nonlinear(nl, dt, u, engine=engine)
    assert not r.diverged
    rel = np.max(np.abs(r.y - y_lin)) / np.max(np.abs(y_lin))
    assert rel < 1e-6
    rms_rel = abs(np.std(r.y) - np.std(y_lin)) / np.std(y_lin)
    assert rms_rel < 1e-6


def test_shen_hedrick_elkins_small_amplitude() -> None:
    """Its cubic has a first-order term in |F_L| / (mu Q): linear at 1e-6 of the track."""
    V, dt = 40.0, 1e-3
    nl, ss = _systems(V, law="shen_hedrick_elkins")
    u = 1e-6 * _track(V, dt, 400.0)
    y_lin = simulate_fast(ss, dt * np.arange(u.shape[0]), u)
    r = simulate_nonlinear(nl, dt, u)
    assert np.max(np.abs(r.y - y_lin)) / np.max(np.abs(y_lin)) < 1e-6


def test_small_amplitude_equals_the_frequency_domain_response() -> None:
    """A harmonic alignment from the periodic steady state: the simulated floor
    acceleration's mean square equals |H(jw) U|^2 / 2 from the frequency response."""
    V, f, amp = 40.0, 1.0, 1e-3 * 1e-4
    dt = 1.25e-4
    nl, ss = _systems(V)
    w = 2 * np.pi * f
    U = amp * np.exp(-1j * w * wheelset_delays(V))  # input phasors
    Zs = np.linalg.solve(1j * w * np.eye(ss.A.shape[0]) - ss.A, ss.B @ U)
    z0 = Zs.real
    periods = 3
    t = dt * np.arange(round(periods / f / dt) + 1)
    u = np.real(U[None, :] * np.exp(1j * w * t)[:, None])
    r = simulate_nonlinear(nl, dt, u, z0)
    H = ss.frequency_response(np.array([1j * w]))[0]  # (1, 4)
    ms_freq = 0.5 * abs((H @ U)[0]) ** 2
    ms_time = np.mean(r.y[:-1, 0] ** 2)  # whole periods
    assert ms_time == pytest.approx(ms_freq, rel=1e-6)


@pytest.mark.slow
def test_engines_agree_at_full_amplitude() -> None:
    if not HAVE_NUMBA:
        pytest.skip("numba is not installed")
    V, dt = 40.0, 1e-3
    nl, _ = _systems(V)
    u = 3.0 * _track(V, dt, 400.0, level="high")
    a = simulate_nonlinear(nl, dt, u, engine="numpy")
    b = simulate_nonlinear(nl, dt, u, engine="numba")
    np.testing.assert_allclose(b.y, a.y, rtol=0, atol=1e-10 * np.max(np.abs(a.y)))
    np.testing.assert_allclose(b.forces, a.forces, rtol=0, atol=1e-8 * np.max(np.abs(a.forces)))


def _comfort(nl, V: float, dt: float, u_fine: np.ndarray, dt_fine: float) -> float:
    k = round(dt / dt_fine)
    r = simulate_nonlinear(nl, dt, u_fine[::k])
    assert not r.diverged
    return float(np.sqrt(np.mean(r.y[:, 0] ** 2)))


def test_time_step_convergence_of_comfort() -> None:
    """Second order: halving the step divides the change by about four."""
    V = 30.0
    nl, _ = _systems(V)
    dt_f = 2.5e-4
    u = 3.0 * _track(V, dt_f, 300.0, level="high")  # large: creep saturates, flange touches
    r = simulate_nonlinear(nl, dt_f, u)
    assert np.max(np.abs(r.lateral_displacement(nl.contact))) > nl.contact.clearance_m
    c = [_comfort(nl, V, dt, u, dt_f) for dt in (2e-3, 1e-3, 5e-4, 2.5e-4)]
    e = np.abs(np.diff(c))
    assert e[1] < e[0] / 2.5 and e[2] < e[1] / 2.5
    assert e[2] / c[-1] < 1e-3


def test_without_contact_the_recursion_is_linear() -> None:
    V, dt = 20.0, 1e-3
    nl, ss = _systems(V)
    u = _track(V, dt, 200.0)
    y_lin = simulate_fast(ss, dt * np.arange(u.shape[0]), u)
    r = simulate_nonlinear(nl, dt, u, contact=False)
    assert np.max(np.abs(r.y - y_lin)) / np.max(np.abs(y_lin)) < 1e-9
