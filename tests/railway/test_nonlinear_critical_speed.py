"""Nonlinear critical speed (True 2013 continuation) and the linear one by simulation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lmopt.dynamics.location import from_v
from lmopt.dynamics.statespace import physical_poles
from lmopt.io.network_files import network_catalogue
from lmopt.railway.nonlinear_critical_speed import (
    linear_critical_speed_by_simulation,
    nonlinear_critical_speed,
)
from lmopt.railway.nonlinear_response import build_nonlinear_system
from lmopt.railway.vehicle import build_vehicle
from lmopt.railway.vehicle_contact import reference_contact

ROOT = Path(__file__).resolve().parents[2]
NET = network_catalogue([ROOT / "networks"])["L1"]
ADM = NET.rational(np.array([7.768e6, 1.0e4]))  # the shipped config's baseline
LOC = from_v(build_vehicle(30.0, include_primary_lateral=False).V_primary)


def _system_at(law: str = "polach", **kw):
    def at(V: float):
        m = build_vehicle(V, include_primary_lateral=False)
        return build_nonlinear_system(m.M0, m.C0, m.K0, m.B, LOC, ADM, [],
                                      reference_contact(V, law=law, **kw))
    return at


def _eigen_critical_speed(lo: float = 60.0, hi: float = 110.0) -> float:
    """Bisection on the largest real part of the physical poles (independent of the
    time simulation)."""
    def re(V: float) -> float:
        m = build_vehicle(V, include_primary_lateral=False)
        p = physical_poles(m.M0, m.C0, m.K0, LOC, ADM)
        return float(np.max(p[np.abs(p) > 1e-4].real))
    assert re(lo) < 0 < re(hi)
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if re(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


V_EIG = None


def _v_eig() -> float:
    global V_EIG
    if V_EIG is None:
        V_EIG = _eigen_critical_speed()
    return V_EIG


def test_linear_critical_speed_by_simulation_agrees_with_eigenvalues() -> None:
    step = 1.0
    v_eig = _v_eig()
    grid = np.arange(np.floor(v_eig) - 2, np.floor(v_eig) + 3, step)
    v_sim, rates = linear_critical_speed_by_simulation(
        _system_at(), grid, dt=1e-3, duration_s=20.0, window_s=1.0
    )
    assert v_sim - step < v_eig <= v_sim
    assert rates[-1] > 0 and all(r < 0 for r in rates[:-1])


def _continuation(law: str = "polach", dt: float = 1e-3, **kw):
    return nonlinear_critical_speed(
        _system_at(law, **kw), np.ceil(_v_eig()) + 2.0, v_stop=20.0, step_m_s=2.0, dt=dt,
        disturbance_m=0.006, settle_s=10.0, step_s=5.0, window_s=1.0, amplitude_tol_m=2e-4,
    )


def test_nonlinear_critical_speed_is_below_the_linear_one() -> None:
    r = _continuation()
    v_eig = _v_eig()
    assert r.speed_m_s <= v_eig
    # the cycle starts above the linear critical speed and dies below the result
    assert r.sustained[0] and not r.sustained[-1]
    assert r.speeds[-1] == pytest.approx(r.speed_m_s - r.step_m_s)
    assert all(s for s in r.sustained[:-1])
    # a sustained limit cycle of several mm: wider than the clearance, on the flange
    assert min(r.amplitudes[:-1]) > 1e-3
    assert r.flange_contact[0]


@pytest.mark.slow
def test_nonlinear_critical_speed_shen_hedrick_elkins_and_time_step() -> None:
    r1 = _continuation("shen_hedrick_elkins")
    assert r1.speed_m_s <= _v_eig()
    a = _continuation(dt=1e-3)
    b = _continuation(dt=5e-4)
    assert abs(a.speed_m_s - b.speed_m_s) <= a.step_m_s
    np.testing.assert_allclose(a.amplitudes[:-1][:5], b.amplitudes[:-1][:5], rtol=2e-2)


def test_without_a_flange_the_wheelset_leaves_the_rail() -> None:
    r = nonlinear_critical_speed(
        _system_at(stiffness=0.0), np.ceil(_v_eig()) + 6.0, v_stop=20.0, step_m_s=2.0,
        dt=1e-3, disturbance_m=0.006, settle_s=60.0, step_s=5.0, window_s=1.0,
        amplitude_tol_m=2e-4,
    )
    assert r.diverged or max(r.amplitudes) > 0.05
