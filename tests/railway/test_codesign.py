"""The co-design example: exports without either lateral suspension, two device groups.

Checked against the benchmark vehicle (both suspensions restored element by element),
and the grouped evaluation against the one-group secondary example with the primary
lateral spring and bush damping put back into its exports by hand.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import scipy.io
import yaml
from support import ROOT

from lmopt.api import evaluate, load_config
from lmopt.examples.codesign import write_vehicle_codesign
from lmopt.examples.secondary import SECONDARY_SPEEDS, SECONDARY_STABILITY_SPEEDS
from lmopt.examples.vehicle_exports import export_filename, write_codesign_exports
from lmopt.railway.vehicle import VehicleParameters, build_vehicle

P = VehicleParameters()


@pytest.mark.parametrize("speed", [30.0, 70.0])
def test_codesign_exports_against_the_benchmark_vehicle(tmp_path, speed):
    (path,) = write_codesign_exports(tmp_path, [speed])
    assert path.name == f"vehicle_V{speed:g}_codesign.mat"
    d = scipy.io.loadmat(path)
    full = build_vehicle(speed, include_primary_lateral=True)  # both suspensions in place
    Vp, Vs = d["V_primary"], d["V"]
    assert Vp.shape == (17, 4) and Vs.shape == (17, 2)
    K = d["K0"] + P.k_py_total * Vp @ Vp.T + 2 * P.k_sy * Vs @ Vs.T
    C = d["C0"] + 2 * P.c_sy * Vs @ Vs.T
    np.testing.assert_allclose(K, full.K0, rtol=0, atol=1e-9 * np.abs(full.K0).max())
    np.testing.assert_allclose(C, full.C0, rtol=0, atol=1e-9 * np.abs(full.C0).max())
    np.testing.assert_array_equal(d["M0"], full.M0)
    np.testing.assert_array_equal(d["B"], full.B)
    np.testing.assert_array_equal(Vp, full.V_primary)
    assert d["primary_lateral_included"].item() == 0.0
    assert d["secondary_lateral_included"].item() == 0.0
    assert "CO-DESIGN BASE" in str(d["README"].item())


def test_shipped_codesign_example_is_what_lmopt_example_writes(tmp_path):
    cfg = write_vehicle_codesign(tmp_path)
    assert cfg.read_text() == (ROOT / "configs" / "vehicle.yaml").read_text()
    for v in SECONDARY_SPEEDS + SECONDARY_STABILITY_SPEEDS:
        name = export_filename(v, codesign=True)
        a = scipy.io.loadmat(ROOT / "configs" / "vehicle" / name)
        b = scipy.io.loadmat(tmp_path / "vehicle" / name)
        for k in ("M0", "C0", "K0", "B", "V", "V_primary", "curve_F"):
            np.testing.assert_array_equal(a[k], b[k])
    with pytest.raises(FileExistsError):
        write_vehicle_codesign(tmp_path)


@pytest.mark.slow
def test_codesign_equals_the_secondary_example_with_the_primary_restored(tmp_path):
    """primary=KC+secondary=L3 of the co-design at (k_py, c) equals L3 of
    vehicle_secondary.yaml on its exports with c V_primary V_primary^T added to C0 (its K0
    holds the primary springs already): every cost, constraint and the margin."""
    c = 2.0e4
    (tmp_path / "vehicle").mkdir()
    for v in SECONDARY_SPEEDS + SECONDARY_STABILITY_SPEEDS:
        name = export_filename(v, secondary=True)
        d = scipy.io.loadmat(ROOT / "configs" / "vehicle" / name)
        d = {k: val for k, val in d.items() if not k.startswith("__")}
        d["C0"] = d["C0"] + c * d["V_primary"] @ d["V_primary"].T
        scipy.io.savemat(tmp_path / "vehicle" / name, d, format="5")
    one = yaml.safe_load((ROOT / "configs" / "vehicle_secondary.yaml").read_text())
    one["networks"] = ["L3"]
    path = tmp_path / "one.yaml"
    path.write_text(yaml.safe_dump(one, sort_keys=False))
    vals = {"c_s": 3.0e4, "b_s": 1.0e4}
    single = evaluate(load_config(path), "L3", vals)
    grouped = evaluate(
        load_config(ROOT / "configs" / "vehicle.yaml"),
        "primary=KC+secondary=L3",
        {"primary.k_y": P.k_py_total, "primary.c": c}
        | {f"secondary.{k}": v for k, v in vals.items()},
    )
    assert grouped.feasible and single.feasible
    assert grouped.cost == pytest.approx(single.cost, rel=1e-9)
    assert grouped.stability_margin == pytest.approx(single.stability_margin, rel=1e-7)
    for name, v in single.constraint_values.items():
        point, term = name.split(":", 1) if ":" in name else ("", name)
        if "deflection_front" in term:
            key = f"{point}:track_rms(secondary_front)"
        elif "deflection_rear" in term:
            key = f"{point}:track_rms(secondary_rear)"
        else:
            continue
        assert grouped.constraint_values[key] == pytest.approx(v, rel=1e-9)


@pytest.mark.slow
def test_codesign_answer_depends_on_what_lmopt_varies(tmp_path):
    """The co-design's ranking is no tie and its optimum no all-at-bound: the secondary's
    parallel inerter (L2) beats the conventional L1 by more than 10 %, and the primary
    stiffness, which the search varies, ends inside its bounds (each design's optimum
    checked against a fresh evaluation of the stored values)."""
    from support import invoke

    from lmopt.api import prepare
    from lmopt.io.results import read_results
    from lmopt.optimisation.term_builder import make_evaluator

    shutil.copytree(ROOT / "configs" / "vehicle", tmp_path / "vehicle")
    data = yaml.safe_load((ROOT / "configs" / "vehicle.yaml").read_text())
    data["groups"][1]["networks"] = ["L1", "L2"]
    data["optimisation"]["pareto_points"] = 0
    cfg = tmp_path / "codesign.yaml"
    cfg.write_text(yaml.safe_dump(data, sort_keys=False))
    res = invoke("optimise", cfg, "-o", tmp_path / "o", "-j", "1")
    assert res.exit_code == 0, res.stderr
    nets = read_results(tmp_path / "o" / "vehicle.h5").networks
    l1, l2 = nets["primary=KC+secondary=L1"], nets["primary=KC+secondary=L2"]
    assert l2.best_cost < 0.9 * l1.best_cost
    setup = prepare(load_config(cfg))
    for net in (l1, l2):
        k = net.best_values[net.element_names.index("primary.k_y")]
        assert 1.5e6 < k < 1.5e7  # bounds [1e6, 2e7]
        design = next(d for d in setup.networks if d.name == net.name)
        ev = make_evaluator(setup, design).evaluate(net.best_values)
        assert ev.feasible and ev.cost == pytest.approx(net.best_cost, rel=1e-12)
