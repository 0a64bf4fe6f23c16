"""The reference vehicle's secondary lateral suspension: exports and the shipped example.

Checked against an independent assembly (hand-written location vectors and element
matrices), the benchmark vehicle with its secondary restored, a steady-curving solve and a
direct Laplace solve of the comfort cost.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io
import yaml
from support import ROOT

import lmopt
from lmopt.examples.secondary import (
    BUMP_STOP_CLEARANCE_M,
    CURVING_ACCELERATION,
    SECONDARY_SPEEDS,
    write_vehicle_secondary,
)
from lmopt.examples.vehicle_exports import export_filename, write_secondary_exports
from lmopt.railway.comfort import wd_weighting
from lmopt.railway.track import erri_b176
from lmopt.railway.vehicle import DOF_NAMES, VehicleParameters, build_vehicle, wheelset_delays

P = VehicleParameters()
IDX = {name: i for i, name in enumerate(DOF_NAMES)}


def _hand_vector(bogie: int) -> np.ndarray:
    """Secondary lateral travel of bogie 1 (x = +l) or 2 (x = -l), written out by hand:
    y_b - (h_s - h_b) phi_b - (y_c + x psi_c - (h_s - h_c) phi_c)."""
    x = 9.5 if bogie == 1 else -9.5
    v = np.zeros(17)
    v[IDX[f"bogie{bogie}_y"]] = 1.0
    v[IDX[f"bogie{bogie}_roll"]] = -(1.0 - 0.6)
    v[IDX["carbody_y"]] = -1.0
    v[IDX["carbody_yaw"]] = -x
    v[IDX["carbody_roll"]] = 1.0 - 1.8
    return v


def test_secondary_location_columns_are_the_hand_written_travel():
    vm = build_vehicle(40.0, include_primary_lateral=True, include_secondary_lateral=False)
    np.testing.assert_array_equal(vm.V_secondary[:, 0], _hand_vector(1))
    np.testing.assert_array_equal(vm.V_secondary[:, 1], _hand_vector(2))


@pytest.mark.parametrize("speed", [30.0, 70.0])
def test_secondary_exports_against_an_independent_assembly(tmp_path, speed):
    (path,) = write_secondary_exports(tmp_path, [speed])
    assert path.name == export_filename(speed, secondary=True)
    assert path.name == f"vehicle_V{speed:g}_secondary.mat"
    d = scipy.io.loadmat(path)
    full = build_vehicle(speed, include_primary_lateral=True)  # the benchmark vehicle
    # the secondary lateral elements, assembled here element by element
    K_s = np.zeros((17, 17))
    C_s = np.zeros((17, 17))
    for bogie in (1, 2):
        v = _hand_vector(bogie)
        for i in range(17):
            for j in range(17):
                K_s[i, j] += 2 * 160e3 * v[i] * v[j]
                C_s[i, j] += 2 * 32e3 * v[i] * v[j]
    np.testing.assert_allclose(d["K0"] + K_s, full.K0, rtol=0, atol=1e-9 * np.abs(full.K0).max())
    np.testing.assert_allclose(d["C0"] + C_s, full.C0, rtol=0, atol=1e-9 * np.abs(full.C0).max())
    np.testing.assert_array_equal(d["M0"], full.M0)
    np.testing.assert_array_equal(d["B"], full.B)
    np.testing.assert_array_equal(d["V"], np.column_stack([_hand_vector(1), _hand_vector(2)]))
    np.testing.assert_array_equal(d["V_primary"], full.V_primary)
    assert d["k_secondary_lateral"].item() == 2 * 160e3
    assert d["c_secondary_lateral"].item() == 2 * 32e3
    assert d["primary_lateral_included"].item() == 1.0
    assert d["secondary_lateral_included"].item() == 0.0
    np.testing.assert_array_equal(d["delays_s"].ravel(), wheelset_delays(speed))
    readme = str(d["README"].item())
    assert "secondary lateral springs and dampers are REMOVED" in readme


def test_shipped_secondary_example_is_what_lmopt_example_writes(tmp_path):
    cfg = write_vehicle_secondary(tmp_path)
    assert cfg.read_text() == (ROOT / "configs" / "vehicle_secondary.yaml").read_text()
    for v in SECONDARY_SPEEDS:
        name = export_filename(v, secondary=True)
        a = scipy.io.loadmat(ROOT / "configs" / "vehicle" / name)
        b = scipy.io.loadmat(tmp_path / "vehicle" / name)
        for k in ("M0", "C0", "K0", "B", "V", "curve_F"):
            np.testing.assert_array_equal(a[k], b[k])
    with pytest.raises(FileExistsError):
        write_vehicle_secondary(tmp_path)


def test_travel_limit_is_the_bump_stop_clearance_less_the_steady_curving_offset():
    """The config's RMS limit: (clearance - steady offset) / 3, the offset from a static
    solve of the exported model with the fixed air-spring stiffness in place."""
    data = yaml.safe_load((ROOT / "configs" / "vehicle_secondary.yaml").read_text())
    d = scipy.io.loadmat(ROOT / "configs" / "vehicle" / export_filename(40, secondary=True))
    k_y = data["optimisation"]["fixed"]["k_y"]
    assert k_y == d["k_secondary_lateral"].item()
    K = d["K0"] + k_y * d["V"] @ d["V"].T
    x = np.linalg.solve(K, d["curve_F"] @ np.array([1 / 1000.0, CURVING_ACCELERATION]))
    offset = d["V"].T @ x  # m, both bogies
    np.testing.assert_allclose(offset, P.m_c * CURVING_ACCELERATION / (2 * k_y), rtol=1e-4)
    for c in data["optimisation"]["constraints"]:
        assert c["max"] == pytest.approx((BUMP_STOP_CLEARANCE_M - offset.max()) / 3, rel=1e-3)


def _direct_wd_floor_rms(speed: float, f_hz: np.ndarray, x_floor: float) -> float:
    """Wd-weighted RMS floor acceleration of the benchmark vehicle (secondary restored) on
    ERRI B176 low track: direct Laplace solves with exact wheelset delays, the trapezoidal
    rule in ln f."""
    vm = build_vehicle(speed, include_primary_lateral=True)
    w = np.zeros(17)
    w[IDX["carbody_y"]], w[IDX["carbody_yaw"]], w[IDX["carbody_roll"]] = 1.0, x_floor, 0.8
    tau = wheelset_delays(speed)
    g = np.empty(f_hz.size)
    for k, f in enumerate(f_hz):
        s = 2j * np.pi * f
        X = np.linalg.solve(s**2 * vm.M0 + s * vm.C0 + vm.K0, vm.B @ np.exp(-s * tau))
        H = s**2 * (w @ X)  # floor acceleration per m of alignment
        # one-sided spatial PSD (m^2 per rad/m) -> temporal per Hz: S(2 pi f / V) 2 pi / V
        S = erri_b176(2 * np.pi * f / speed, "low") * 2 * np.pi / speed
        g[k] = abs(H) ** 2 * abs(wd_weighting(np.array([s]))[0]) ** 2 * S
    lnf = np.log(f_hz)
    return float(np.sqrt(np.sum(0.5 * (g[1:] * f_hz[1:] + g[:-1] * f_hz[:-1]) * np.diff(lnf))))


@pytest.mark.slow
def test_baseline_comfort_is_the_benchmark_vehicles_by_a_direct_solve():
    """L1 at the benchmark's 2 k_sy, 2 c_sy in the secondary position restores the benchmark
    vehicle: lmopt's cost at the baseline equals the direct solve of that vehicle."""
    ev = lmopt.evaluate(ROOT / "configs" / "vehicle_secondary.yaml", "L1", {"c_s": 2 * 32e3})
    f = np.logspace(np.log10(0.1), np.log10(20.0), 400)
    direct = {f"V{v:g}": _direct_wd_floor_rms(v, f, -9.5) for v in SECONDARY_SPEEDS}
    for point, value in direct.items():
        assert ev.point_costs[point] == pytest.approx(value, rel=1e-9)
    assert ev.cost == pytest.approx(max(direct.values()), rel=1e-9)
    front = max(_direct_wd_floor_rms(v, f, 9.5) for v in SECONDARY_SPEEDS)
    (name,) = (k for k in ev.reports if "floor_front" in k)
    assert ev.reports[name] == pytest.approx(front, rel=1e-9)
