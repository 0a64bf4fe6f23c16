"""``lmopt export`` as a user runs it: each format read back and checked.

One quick optimise run of the shipped two-mass config per module.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import h5py
import numpy as np
import pytest
import scipy.io as sio
import support
import yaml

from lmopt.devices.networks import network_from_mapping
from lmopt.io.results import read_results

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "two_mass.yaml"
F_HZ = np.logspace(-2, 3, 50)


def invoke(*args):
    """Run ``lmopt ARGS...`` in-process; the command's stderr log handler is removed after it
    (it would otherwise outlive the command and write later library logs to stderr)."""
    try:
        return support.invoke(*args)
    finally:
        logger = logging.getLogger("lmopt")
        for h in [h for h in logger.handlers if getattr(h, "_lmopt_cli", False)]:
            logger.removeHandler(h)
        logger.setLevel(logging.NOTSET)


def shipped(name: str):
    return network_from_mapping(yaml.safe_load((ROOT / "networks" / f"{name}.yaml").read_text()))


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("export_run")
    r = invoke("optimise", CONFIG, "--quick", "-o", out)
    assert r.exit_code == 0, r.output
    return out / "two_mass.h5"


@pytest.mark.slow
def test_yaml_export_round_trips_to_the_same_cost(run, tmp_path):
    stored = read_results(run).networks["L4"]
    net_file = tmp_path / "L4_opt.yaml"
    assert invoke("export", run, "L4", "--format", "yaml", "-o", net_file).exit_code == 0
    data = yaml.safe_load(CONFIG.read_text())
    data["model"]["file"] = str(ROOT / "configs" / "two_mass" / "model.npz")
    data["name"] = "round_trip"
    data["networks"] = [str(net_file)]
    data["optimisation"]["fixed"] = list(stored.element_names)  # evaluate, do not search
    cfg = tmp_path / "round_trip.yaml"
    cfg.write_text(yaml.safe_dump(data, sort_keys=False))
    r = invoke("optimise", cfg, "-o", tmp_path / "out")
    assert r.exit_code == 0, r.output
    again = read_results(tmp_path / "out" / "round_trip.h5").networks["L4"]
    assert again.n_evaluations == 1
    np.testing.assert_array_equal(again.best_values, stored.best_values)
    assert again.best_cost == pytest.approx(stored.best_cost, rel=1e-12)


def test_mat_export_holds_values_admittance_and_a_realisation_of_y(run, tmp_path):
    out = tmp_path / "L4.mat"
    r = invoke("export", run, "L4", "-o", out)
    assert r.exit_code == 0, r.output
    dev = sio.loadmat(out, simplify_cells=True)["device"]
    stored = read_results(run).networks["L4"]
    assert list(dev["element_names"]) == stored.element_names
    assert list(dev["element_units"]) == ["N/m", "N/m", "Ns/m", "kg"]
    np.testing.assert_array_equal(dev["element_values"], stored.best_values)
    s = 2j * np.pi * F_HZ
    Y = shipped("L4").admittance(s, stored.best_values)  # from the element values
    np.testing.assert_allclose(np.polyval(dev["num"], s) / np.polyval(dev["den"], s), Y, rtol=1e-10)
    A, B, C = (np.atleast_2d(dev[k]) for k in ("A", "B", "C"))
    B, C = B.reshape(-1, 1), C.reshape(1, -1)
    D, E = float(dev["D"]), float(dev["E"])
    H = np.array([(C @ np.linalg.solve(sk * np.eye(A.shape[0]) - A, B))[0, 0] for sk in s])
    np.testing.assert_allclose(H + D + E * s, Y, rtol=1e-10)
    assert A.shape == (3, 3)  # L4's Y(s) has degree 3
    assert "relative velocity" in dev["input"] and "m/s" in dev["input"]
    assert "force" in dev["output"] and "(N)" in dev["output"]


def test_json_export_holds_the_same_content_as_the_mat(run, tmp_path):
    assert invoke("export", run, "L2", "-o", tmp_path / "L2.mat").exit_code == 0
    assert invoke("export", run, "L2", "-o", tmp_path / "L2.json").exit_code == 0
    dev = sio.loadmat(tmp_path / "L2.mat", simplify_cells=True)["device"]
    js = json.loads((tmp_path / "L2.json").read_text())
    for key in ("element_values", "num", "den", "A", "B", "C", "D"):
        np.testing.assert_allclose(np.ravel(js[key]), np.ravel(dev[key]))
    assert js["element_names"] == list(dev["element_names"])
    # a parallel inerter: F = ... + E dv/dt with E the inerter's inertance
    b_s = js["element_values"][js["element_names"].index("b_s")]
    assert js["E"] == pytest.approx(b_s)


def test_results_file_stores_y_of_s_and_units_on_every_dataset(run):
    res = read_results(run)
    s = 2j * np.pi * F_HZ
    for name, net in res.networks.items():
        Y = shipped(name).admittance(s, net.best_values)
        got = np.polyval(net.admittance_num, s) / np.polyval(net.admittance_den, s)
        np.testing.assert_allclose(got, Y, rtol=1e-10)
        Yb = shipped("L1").admittance(s, shipped("L1").defaults)
        got_b = np.polyval(net.baseline_admittance_num, s) / np.polyval(
            net.baseline_admittance_den, s
        )
        np.testing.assert_allclose(got_b, Yb, rtol=1e-10)
    missing = []
    with h5py.File(run) as f:
        f["networks"].visititems(
            lambda n, o: (
                missing.append(n)
                if isinstance(o, h5py.Dataset) and "units" not in o.attrs
                else None
            )
        )
        g = f["networks/L4"]
        assert g["poles"].attrs["units"] == "rad/s"
        assert g["response/frequency_hz"].attrs["units"] == "Hz"
        assert list(g["best_values"].attrs["units"]) == ["N/m", "N/m", "Ns/m", "kg"]
        assert g["history/cost"].attrs["units"] == "m"
        assert g["spectrum/psd_optimum"].attrs["units"] == "m^2/Hz"
    assert missing == []


@pytest.mark.parametrize(
    "args, words",
    [
        (["L9", "-o", "{tmp}/x.yaml"], ["L9", "L4"]),
        (["L4", "-o", "{tmp}/x.txt"], ["--format"]),
        (["L4", "-o", "{tmp}/no/such/x.mat"], ["no folder"]),
    ],
)
def test_bad_export_input_is_one_paragraph_and_exit_2(run, tmp_path, args, words):
    r = invoke("export", run, *[a.format(tmp=tmp_path) for a in args])
    assert r.exit_code == 2, r.output
    assert all(w in r.output for w in words) and "Traceback" not in r.output
    assert not list(tmp_path.glob("x.*"))


def test_new_results_fields_round_trip_and_files_without_them_still_read(run, tmp_path):
    import dataclasses
    import shutil

    from lmopt.io.results import write_network

    copy = tmp_path / "copy.h5"
    shutil.copyfile(run, copy)
    net = read_results(run).networks["L4"]
    net = dataclasses.replace(net, name="again", extra_units={**net.extra_units, "free": "bool"})
    old = dataclasses.replace(
        net,
        name="old_style",
        extra_units={},
        admittance_num=None,
        admittance_den=None,
        baseline_admittance_num=None,
        baseline_admittance_den=None,
        baseline_poles=None,
        spectrum=None,
    )
    write_network(copy, net)
    write_network(copy, old)
    back = read_results(copy).networks
    for field in ("admittance_num", "admittance_den", "baseline_admittance_den", "baseline_poles"):
        np.testing.assert_array_equal(getattr(back["again"], field), getattr(net, field))
    assert back["again"].extra_units == net.extra_units
    for field in dataclasses.fields(net.spectrum):
        a, b = getattr(back["again"].spectrum, field.name), getattr(net.spectrum, field.name)
        assert np.array_equal(a, b), field.name
    o = back["old_style"]
    assert o.admittance_num is None and o.spectrum is None and o.baseline_poles is None
    assert o.extra_units == {}
