"""The critical-speed figure's curve (issue 23.2): the speed-parametric model across speed,
the vehicle's mode (not the device's own), against the exports and the bisection."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lmopt.config import load_config
from lmopt.dynamics.statespace import physical_poles
from lmopt.model.setup import prepare
from lmopt.optimisation.reported import network_critical_speed
from lmopt.optimisation.speed_curve import speed_curve
from lmopt.optimisation.speed_exports import speed_exports

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def setup():
    return prepare(load_config(ROOT / "configs" / "vehicle_primary.yaml"))


def test_the_curve_passes_through_the_exports_and_crosses_at_the_critical_speed(setup):
    base, values = setup.baseline, setup.baseline_values
    cs = network_critical_speed(setup, base, values).speed_m_s
    out = speed_curve(setup, [(base, values)], [cs])
    v, r = out["speed_curve_m_s"], out["speed_curve_max_real_per_s"][0]
    # at each export: the largest real part of that export's own matrices (no fit)
    adm = base.rational(values)
    for point in speed_exports(setup):
        m = point.model
        direct = physical_poles(m.M, m.C, m.K, setup.location, adm).real.max()
        (i,) = np.flatnonzero(np.isclose(v, point.speed_m_s))
        assert out["speed_curve_export"][i]
        assert r[i] == pytest.approx(direct, rel=1e-3, abs=1e-6)
    # it reaches past the crossing, and crosses 0 where the bisection found the critical speed
    assert v[-1] >= 1.25 * cs * (1 - 1e-12) and r[-1] > 0 and r[0] < 0
    k = int(np.flatnonzero((r[:-1] < 0) & (r[1:] >= 0))[0])
    crossing = v[k] - r[k] * (v[k + 1] - v[k]) / (r[k + 1] - r[k])
    assert crossing == pytest.approx(cs, abs=0.5 * (v[k + 1] - v[k]))


def test_the_device_s_own_slow_mode_is_left_out(setup):
    net = {n.name: n for n in setup.networks}["L5"]  # k_y || (c_s -- (k_s || b_s))
    values = net.values_vector({"k_y": 5.8e6, "c_s": 1e6, "k_s": 1.1e5, "b_s": 1.2})
    out = speed_curve(setup, [(net, values)], [np.nan])
    r = out["speed_curve_max_real_per_s"][0]
    m = speed_exports(setup)[0].model  # 20 m/s
    p = physical_poles(m.M, m.C, m.K, setup.location, net.rational(values))
    # the slowest pole is the device's relaxation near -k_s / c_s = -0.11 1/s (one per device)
    assert p.real.max() == pytest.approx(-1.1e5 / 1e6, rel=0.05)
    i = int(np.flatnonzero(np.isclose(out["speed_curve_m_s"], 20.0))[0])
    vehicle = np.sort(p.real[np.abs(p.real + 0.11) > 0.05 * 0.11])[-1]
    assert r[i] == pytest.approx(vehicle, rel=1e-9) and r[i] < -0.5
    assert out["speed_curve_device_modes"][0] >= 4  # at least the 4 devices' relaxations
