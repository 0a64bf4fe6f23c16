"""The railway case: reference vehicle exports, track input, operating points, locate."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.io
import yaml
from click.testing import CliRunner

from lmopt.cli.main import main
from lmopt.config import load_config
from lmopt.devices.networks import network_from_mapping
from lmopt.dynamics.laplace import transfer
from lmopt.dynamics.location import from_v
from lmopt.dynamics.statespace import Output, assemble, physical_poles
from lmopt.examples.writers import write_vehicle
from lmopt.io.results import read_results
from lmopt.model.locate import locate
from lmopt.model.setup import prepare
from lmopt.optimisation.cost_terms.track_rms import TrackRmsCost
from lmopt.optimisation.costs import DesignModel
from lmopt.optimisation.search import baseline_cost
from lmopt.optimisation.term_builder import make_evaluator
from lmopt.railway.critical_speed import interpolated_critical_speed as critical_speed
from lmopt.railway.critical_speed import vehicle_critical_speed as bisect_critical_speed
from lmopt.railway.track import erri_b176, synthesise_track
from lmopt.railway.vehicle import VehicleParameters, build_vehicle

ROOT = Path(__file__).resolve().parents[2]
PARAMS = VehicleParameters()
POSITIONS = [0.0, 2 * PARAMS.b, 2 * PARAMS.l_c, 2 * PARAMS.l_c + 2 * PARAMS.b]


def _spring(k: float):
    return network_from_mapping(
        {"name": "K", "expression": "k", "elements": {"k": {"type": "spring", "value": k}}}
    )


def _floor(names) -> np.ndarray:
    w = np.zeros(len(names))
    w[names.index("carbody_y")] = 1.0
    w[names.index("carbody_yaw")] = PARAMS.l_c
    w[names.index("carbody_roll")] = 0.8
    return w


def test_base_plus_springs_through_v_equals_conventional_model():
    base = build_vehicle(30.0, include_primary_lateral=False)
    conv = build_vehicle(30.0, include_primary_lateral=True)
    s = 2j * np.pi * np.logspace(-1, 1.5, 120)
    outs = [Output("y", "displacement", weights=_floor(list(base.dof_names)))]
    net = _spring(PARAMS.k_py_total)
    H = transfer(base.M0, base.C0, base.K0, base.B, base.V_primary, net.admittance(s), s, outs)
    ref = np.empty_like(H)
    for k, sk in enumerate(s):
        X = np.linalg.solve(sk**2 * conv.M0 + sk * conv.C0 + conv.K0, conv.B)
        ref[k, 0] = outs[0].weights @ X
    assert np.max(np.abs(H - ref)) <= 1e-12 * np.max(np.abs(ref))
    # and the state space's poles are the conventional vehicle's
    p = physical_poles(base.M0, base.C0, base.K0, from_v(base.V_primary), net.rational())
    N = conv.M0.shape[0]
    A = np.block(
        [
            [np.zeros((N, N)), np.eye(N)],
            [-np.linalg.solve(conv.M0, conv.K0), -np.linalg.solve(conv.M0, conv.C0)],
        ]
    )
    q = np.linalg.eigvals(A)
    for lam in q:
        assert np.min(np.abs(p - lam)) <= 1e-8 * max(1.0, abs(lam))


def test_track_rms_frequency_domain_equals_time_domain_over_long_track():
    """RMS under the ERRI PSD (frequency domain, exact delays) vs a synthetic 30 km track."""
    V = 30.0
    vm = build_vehicle(V, include_primary_lateral=False)
    names = list(vm.dof_names)
    outs = (Output("floor", "acceleration", weights=_floor(names)),)
    loc = from_v(vm.V_primary)
    dm = DesignModel(vm.M0, vm.C0, vm.K0, vm.B, loc, outs, tuple(vm.input_names))
    net = network_from_mapping(
        {
            "name": "L1",
            "expression": "k || c",
            "elements": {
                "k": {"type": "spring", "value": PARAMS.k_py_total},
                "c": {"type": "damper", "value": 1e4},
            },
        }
    )
    f_lo, f_hi = 0.2, 10.0
    spectrum = lambda om: erri_b176(om, "low")  # noqa: E731
    freq = TrackRmsCost(
        dm,
        [0],
        vm.B,
        [0, 1, 2, 3],
        None,
        POSITIONS,
        V,
        weighting="wd",
        spectrum=spectrum,
        f_hz=np.logspace(np.log10(f_lo), np.log10(f_hi), 1500),
    )
    # the synthetic track carries exactly the same band of the same PSD
    x, y = synthesise_track(
        spectrum,
        30000.0,
        0.25,
        seed=7,
        omega_min=2 * np.pi * f_lo / V,
        omega_max=2 * np.pi * f_hi / V,
    )
    time = TrackRmsCost(
        dm, [0], vm.B, [0, 1, 2, 3], None, POSITIONS, V, weighting="wd", geometry=(x, y), dt_s=0.004
    )
    ss = assemble(vm.M0, vm.C0, vm.K0, vm.B, loc, net.rational(), list(outs))
    rf = freq.value(dm, ss, net, net.defaults)
    rt = time.value(dm, ss, net, net.defaults)
    print(f"track RMS: frequency domain {rf:.6g}, time domain {rt:.6g} m/s^2")
    # equal-amplitude random phases: the variance is fixed, the residual is the finite
    # record (start-up discarded, end effects) and the trapezoid rules: 2 % covers it
    assert rt == pytest.approx(rf, rel=0.02)
    assert 0.01 < rf < 1.0  # m/s^2: a plausible ride level for a good track


def test_locate_recovers_v_up_to_orthogonal_q(tmp_path):
    from lmopt.examples.vehicle_exports import write_exports

    write_exports(tmp_path, [30.0])
    out = locate(
        tmp_path / "vehicle_V30.mat",
        tmp_path / "vehicle_V30_conventional.mat",
        0.0,
        PARAMS.k_py_total,
    )
    V = build_vehicle(30.0, include_primary_lateral=False).V_primary
    assert out["rank"] == 4
    U = out["U"]
    np.testing.assert_allclose(U @ U.T, V @ V.T, atol=1e-9 * np.max(np.abs(V @ V.T)))
    Q = np.linalg.pinv(V) @ U  # U = V Q
    np.testing.assert_allclose(V @ Q, U, atol=1e-9)
    np.testing.assert_allclose(Q @ Q.T, np.eye(4), atol=1e-9)


def test_locate_rejects_exports_differing_in_more(tmp_path):
    from lmopt.examples.vehicle_exports import write_exports

    write_exports(tmp_path, [30.0, 40.0])
    r = CliRunner().invoke(
        main,
        [
            "locate",
            str(tmp_path / "vehicle_V30.mat"),
            str(tmp_path / "vehicle_V40.mat"),
            "--value-a",
            "0",
            "--value-b",
            "1",
        ],
    )
    assert r.exit_code == 2
    assert "differ in more than that element" in r.stderr and "Traceback" not in r.output
    # an asymmetric difference: perturb one entry of K
    d = {
        k: v
        for k, v in scipy.io.loadmat(tmp_path / "vehicle_V30_conventional.mat").items()
        if not k.startswith("__")
    }
    d["K0"][0, 5] += 123.0
    scipy.io.savemat(tmp_path / "bad.mat", d)
    r = CliRunner().invoke(
        main,
        [
            "locate",
            str(tmp_path / "vehicle_V30.mat"),
            str(tmp_path / "bad.mat"),
            "--value-a",
            "0",
            "--value-b",
            "7.768e6",
        ],
    )
    assert r.exit_code == 2 and "not symmetric" in r.stderr
    r = CliRunner().invoke(
        main,
        [
            "locate",
            str(tmp_path / "vehicle_V30.mat"),
            str(tmp_path / "vehicle_V30_conventional.mat"),
            "--value-a",
            "0",
            "--value-b",
            "7.768e6",
            "--expect-rank",
            "2",
        ],
    )
    assert r.exit_code == 2 and "rank 4" in r.stderr


def test_critical_speed_interpolation():
    assert critical_speed(np.array([20.0, 30.0]), np.array([-1.0, 1.0])) == pytest.approx(25.0)
    assert np.isnan(critical_speed(np.array([20.0, 30.0, 40.0]), np.array([-3.0, -2.0, -1.0])))
    # against the bisection of the reference vehicle (conventional, ~87 m/s)
    speeds = np.array([70.0, 80.0, 90.0, 100.0])
    net = _spring(PARAMS.k_py_total)
    max_real = []
    for V in speeds:
        vm = build_vehicle(V, include_primary_lateral=False)
        p = physical_poles(vm.M0, vm.C0, vm.K0, from_v(vm.V_primary), net.rational())
        max_real.append(np.max(p.real))
    vc = critical_speed(speeds, np.array(max_real))
    ref = bisect_critical_speed(PARAMS, include_primary_lateral=True)
    assert vc == pytest.approx(ref, abs=1.0)  # linear interpolation over 10 m/s steps


def test_shipped_vehicle_example_is_what_lmopt_example_writes(tmp_path):
    cfg = write_vehicle(tmp_path)
    assert cfg == tmp_path / "vehicle.yaml"  # the co-design, what `lmopt example` names
    for name in ("vehicle.yaml", "vehicle_primary.yaml", "vehicle_secondary.yaml"):
        assert (tmp_path / name).read_text() == (ROOT / "configs" / name).read_text()
    assert sorted(p.name for p in tmp_path.glob("*.yaml")) == sorted(
        p.name for p in (ROOT / "configs").glob("vehicle*.yaml")
    )
    for f in (ROOT / "configs" / "vehicle").glob("*.mat"):
        a, b = scipy.io.loadmat(f), scipy.io.loadmat(tmp_path / "vehicle" / f.name)
        for k in ("M0", "C0", "K0", "B", "V"):
            np.testing.assert_array_equal(a[k], b[k])


@pytest.mark.slow
def test_vehicle_config_operating_points_and_baseline():
    setup = prepare(load_config(ROOT / "configs" / "vehicle_primary.yaml"))
    assert [p.speed_m_s for p in setup.points] == [20.0, 30.0, 40.0]
    ev = make_evaluator(setup, setup.baseline, constraints=False)
    per_point = ev.evaluate(setup.baseline_values).point_costs
    # aggregate is the max over the speeds; the ride gets worse with speed on this track
    assert baseline_cost(setup) == pytest.approx(max(per_point.values()), rel=1e-12)
    assert per_point["V20"] < per_point["V30"] < per_point["V40"]


@pytest.mark.slow
def test_constraint_is_enforced_and_critical_speed_stored(tmp_path):
    shutil.copytree(ROOT / "configs" / "vehicle", tmp_path / "vehicle")
    data = yaml.safe_load((ROOT / "configs" / "vehicle_primary.yaml").read_text())
    data["networks"] = ["L1", "L2"]
    limit = 2.5e-4  # below the unconstrained optimum's deflection at 40 m/s
    data["optimisation"]["constraints"][0]["max"] = limit
    data["optimisation"]["global"]["max_evaluations"] = 40
    data["optimisation"]["local"]["max_evaluations"] = 40
    cfg = tmp_path / "v.yaml"
    cfg.write_text(yaml.safe_dump(data))
    r = CliRunner().invoke(main, ["optimise", str(cfg), "-o", str(tmp_path / "o"), "-j", "1"])
    assert r.exit_code in (0, 1), r.output
    res = read_results(tmp_path / "o" / "vehicle_primary.h5")
    setup = prepare(load_config(cfg))
    for name, nr in res.networks.items():
        net = next(n for n in setup.networks if n.name == name)
        ev = make_evaluator(setup, net)
        out = ev.evaluate(nr.best_values)
        if nr.status in ("converged", "budget"):
            assert out.feasible
            assert all(v <= limit * (1 + 1e-12) for v in out.constraint_values.values())
        assert "critical_speed_m_s" in nr.extra  # stable at all exports: beyond 40 m/s
        assert np.all(nr.extra["point_max_real_per_s"] < 0)
        # a number, by bisection on the speed-parametric model (issue 11)
        assert np.all(nr.extra["critical_speed_m_s"] > 44.0)
    # infeasible points were recorded in the history, never NaN
    assert all(np.all(np.isfinite(nr.history_cost)) for nr in res.networks.values())


def test_curving_report_matches_the_vehicles_own_solver():
    """lmopt's generic static solve (exported rows only) vs the contact-law solver."""
    from lmopt.optimisation.reported import curving_report as lm_curving
    from lmopt.railway.curving import steady_curving as own_curving

    setup = prepare(load_config(ROOT / "configs" / "vehicle_primary.yaml"))
    cc = setup.config.curving
    for k in (PARAMS.k_py_total, 2.0e6):  # the network's static stiffness matters
        net = _spring(k)
        got = lm_curving(setup, net, net.defaults)
        ref = own_curving(20.0, cc.radius_m, cc.unbalanced_acceleration, PARAMS, k_primary=k)
        aoa1, gx1, gy1 = got["values"][0]
        assert aoa1 == pytest.approx(ref["aoa"][0], rel=1e-9)
        assert gx1 == pytest.approx(ref["gamma_x"][0], rel=1e-9)
        assert gy1 == pytest.approx(ref["gamma_y"][0], rel=1e-9)
        assert got["tgamma"][0] == pytest.approx(ref["T_gamma"][0], rel=1e-9)


def test_track_wear_frequency_domain_equals_time_domain():
    """T-gamma (N) of the leading wheelset: exact-delay PSD integral vs a 30 km track."""
    from lmopt.model.setup import OperatingPoint  # noqa: F401  (documentation of the point type)
    from lmopt.optimisation.cost_terms.track_wear import TrackWearCost

    setup = prepare(load_config(ROOT / "configs" / "vehicle_primary.yaml"))
    point = setup.points[1]  # 30 m/s
    outs = setup.point_outputs[1]
    idx = [i for i, o in enumerate(outs) if o.name in ("gamma_x1", "gamma_y1")]
    dm = DesignModel(
        point.model.M,
        point.model.C,
        point.model.K,
        point.model.B,
        setup.location,
        outs,
        tuple(point.model.input_names),
    )
    V, f_lo, f_hi = point.speed_m_s, 0.2, 10.0
    spectrum = lambda om: erri_b176(om, "low")  # noqa: E731
    co = [2 * PARAMS.f11, 2 * PARAMS.f22]
    freq = TrackWearCost(
        dm,
        idx,
        co,
        point.model.B,
        setup.track_inputs,
        None,
        POSITIONS,
        V,
        spectrum=spectrum,
        f_hz=np.logspace(np.log10(f_lo), np.log10(f_hi), 1500),
    )
    x, y = synthesise_track(
        spectrum,
        30000.0,
        0.25,
        seed=11,
        omega_min=2 * np.pi * f_lo / V,
        omega_max=2 * np.pi * f_hi / V,
    )
    time = TrackWearCost(
        dm,
        idx,
        co,
        point.model.B,
        setup.track_inputs,
        None,
        POSITIONS,
        V,
        geometry=(x, y),
        dt_s=0.004,
    )
    net = setup.baseline
    tf = freq.value(dm, None, net, setup.baseline_values)
    tt = time.value(dm, None, net, setup.baseline_values)
    assert tt == pytest.approx(tf, rel=0.03)
    # by hand: the same creepages from the exported rows, as plain outputs
    gx = next(o for o in outs if o.name == "gamma_x1")
    names = list(point.model.dof_names)
    assert gx.rates[names.index("wheelset1_yaw")] == pytest.approx(-PARAMS.a0 / V)


@pytest.mark.parametrize(
    "edit, phrase",
    [
        (
            lambda c: c["track"].update(spectrum={"type": "table", "file": "nope.csv"}),
            "track.spectrum.file",
        ),
        (lambda c: c["optimisation"]["cost"][0].update(domain="time"), "needs 'track.geometry'"),
        (
            lambda c: (
                c["track"].update(geometry="nope.csv"),
                c["optimisation"]["cost"][0].update(domain="time"),
            ),
            "track.geometry",
        ),
        (lambda c: c["curving"].update(forces="nope"), "curving.forces"),
        (lambda c: c["operating_points"][1].pop("speed_m_s"), "speed_m_s"),
        (lambda c: c["track"].update(positions_m=[0, 1]), "one position (m) per track input"),
    ],
)
def test_vehicle_config_bad_input_is_reported_by_check(tmp_path, edit, phrase):
    shutil.copytree(ROOT / "configs" / "vehicle", tmp_path / "vehicle")
    data = yaml.safe_load((ROOT / "configs" / "vehicle_primary.yaml").read_text())
    edit(data)
    cfg = tmp_path / "b.yaml"
    cfg.write_text(yaml.safe_dump(data))
    for args in (["check", str(cfg)], ["optimise", str(cfg), "-o", str(tmp_path / "o")]):
        r = CliRunner().invoke(main, args)
        assert r.exit_code == 2, (args, r.output)
        assert phrase in r.stderr and "Traceback" not in r.output
    assert not (tmp_path / "o" / "vehicle_primary.h5").exists()


def test_lmopt_track_writes_the_target_variance(tmp_path):
    from lmopt.io.tables import read_track_csv
    from lmopt.railway.track import variance_from_psd

    out = tmp_path / "t.csv"
    r = CliRunner().invoke(main, ["track", str(out), "--seed", "4", "--length", "2000"])
    assert r.exit_code == 0, r.output
    x, y = read_track_csv(out)
    assert x[-1] == pytest.approx(2000.0, abs=0.3)
    ref = variance_from_psd(lambda om: erri_b176(om, "low"), 2 * np.pi / 300.0, 2 * np.pi / 1.0)
    # equal amplitudes, random phases: the band variance is exact up to the cell edges
    assert np.var(y) == pytest.approx(ref, rel=0.02)
    again = tmp_path / "u.csv"
    CliRunner().invoke(main, ["track", str(again), "--seed", "4", "--length", "2000"])
    assert again.read_text() == out.read_text()
    r = CliRunner().invoke(main, ["track", str(tmp_path / "v.csv"), "--length", "10"])
    assert r.exit_code == 2 and "Traceback" not in r.output
