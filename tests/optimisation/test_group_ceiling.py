"""The ceiling of one device group, the other groups held at a design's optimum.

The two-mass model with a ground spring-damper on mass 1 (group ``primary``, network
``k || c``) and the device between the masses (group ``secondary``, L1 and L3 beside a
fixed ``k_y``). The oracles, built here by hand:

* the same ceiling search on the one-group model with the held primary spring and damper
  moved into ``K0`` and ``C0`` (a polynomial group folds exactly into the base);
* a dense direct Laplace solve of the grouped model, one admittance per device column
  (the held primary's ``k/s + c``, the realised ceiling network's ``Y`` from its tree),
  integrated by the trapezoidal rule on the cost's grid.
"""

from __future__ import annotations

import json
import shutil

import h5py
import numpy as np
import pytest
import yaml
from configcases import MODEL
from support import invoke

from lmopt.config import load_config
from lmopt.devices.admittance import Admittance
from lmopt.devices.networks import network_from_mapping
from lmopt.io.ceiling_results import read_ceilings, read_group_ceilings
from lmopt.model.setup import prepare
from lmopt.optimisation.ceiling import HeldGroups, ceilings
from lmopt.optimisation.ceiling_run import record_of
from lmopt.optimisation.term_builder import make_evaluator

K_HELD, C_HELD = 3.0e5, 2.0e3  # the primary group's held spring (N/m) and damper (Ns/m)
F = (0.5, 50.0, 80)  # the cost's band (Hz) and grid size

KC = {
    "name": "KC",
    "expression": "k_y || c",
    "elements": {
        "k_y": {"type": "spring", "value": K_HELD, "bounds": [1e3, 1e7]},
        "c": {"type": "damper", "value": C_HELD, "bounds": [1e1, 1e5]},
    },
}
PSD = {
    "type": "psd_rms",
    "outputs": ["x1"],
    "inputs": {"Fs1": 1.0},
    "f_min_hz": F[0],
    "f_max_hz": F[1],
    "n_frequencies": F[2],
    "quadrature": "trapezoid_f",
}
BUDGET = {
    "global": {"algorithm": "GN_DIRECT_L", "max_evaluations": 40, "max_time_s": 10},
    "local": {"algorithm": "LN_BOBYQA", "max_evaluations": 60, "max_time_s": 10},
}


def grouped_config() -> dict:
    return {
        "name": "grouped",
        "model": {"file": "model.npz", "M": "M0", "C": "C0", "K": "K0", "B": "B",
                  "dof_names": "dof_names", "input_names": "input_names"},
        "groups": [
            {
                "name": "primary",
                "location": {"devices": [{"name": "ground1", "dofs": {"mass1": 1.0}}]},
                "networks": [KC],
                "baseline": {"network": "KC"},
            },
            {
                "name": "secondary",
                "location": {"V": "V"},
                "networks": ["L1", "L3"],
                "fixed": ["k_y"],
                "baseline": {"network": "L1"},
            },
        ],
        "outputs": [{"name": "x1", "kind": "displacement", "dofs": {"mass1": 1.0}}],
        "optimisation": {"seed": 1, "cost": PSD, **BUDGET},
    }  # fmt: skip


def folded_config() -> dict:
    """The one-group model: the secondary device alone, the primary folded into the base."""
    cfg = grouped_config()
    del cfg["groups"]
    cfg.update(location={"V": "V"}, networks=["L1", "L3"], baseline={"network": "L1"})
    cfg["optimisation"]["fixed"] = ["k_y"]
    return cfg


def write(folder, cfg, model=None, name="grouped.yaml"):
    folder.mkdir(parents=True, exist_ok=True)
    if model is None:
        shutil.copy(MODEL, folder / "model.npz")
    else:
        np.savez(folder / "model.npz", **model)
    path = folder / name
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


def folded_model() -> dict:
    d = dict(np.load(MODEL))
    e1 = np.array([[1.0, 0.0], [0.0, 0.0]])
    d["K0"] = d["K0"] + K_HELD * e1
    d["C0"] = d["C0"] + C_HELD * e1
    return d


class FixedDevice:
    """A given admittance as the evaluator sees a network (no element values)."""

    name, expression, elements = "fixed", "Y", ()

    def __init__(self, adm):
        self.adm = adm

    def rational(self, values):
        return self.adm

    def admittance(self, s, values):
        return self.adm(s)


@pytest.fixture(scope="module")
def grouped_setup(tmp_path_factory):
    """The grouped setup and the primary held at (K_HELD, C_HELD)."""
    setup = prepare(load_config(write(tmp_path_factory.mktemp("g"), grouped_config())))
    prim = Admittance(np.array([C_HELD, K_HELD]), np.array([1.0, 0.0]))
    base = setup.baseline.rational(setup.baseline_values)
    held = HeldGroups(
        "secondary", "given", "given", (prim, base.parts[1]),
        {"primary.k_y": K_HELD, "primary.c": C_HELD}, float("nan"),
    )  # fmt: skip
    return setup, held


@pytest.fixture(scope="module")
def grouped(grouped_setup):
    setup, held = grouped_setup
    return setup, held, {c.degree: c for c in ceilings(setup, (0, 1), held=held, quick=True)}


@pytest.fixture(scope="module")
def folded(tmp_path_factory):
    path = write(tmp_path_factory.mktemp("f"), folded_config(), folded_model(), "one.yaml")
    setup = prepare(load_config(path))
    return setup, {c.degree: c for c in ceilings(setup, (0, 1), quick=True)}


@pytest.mark.slow
def test_a_groups_ceiling_equals_the_one_group_ceiling_with_the_held_group_in_the_base(
    grouped, folded
):
    """The primary's ``k || c`` held at (3e5 N/m, 2e3 Ns/m) is the one-group model with
    ``k e1 e1^T`` in K0 and ``c e1 e1^T`` in C0; the baselines agree, so both searches
    run in the same coordinates from the same seed."""
    _, _, g = grouped
    fsetup, f = folded
    for d in (0, 1):
        assert g[d].feasible and f[d].feasible and g[d].passive
        assert g[d].cost == pytest.approx(f[d].cost, rel=1e-9)  # 1e-14 measured
        # the grouped optimum's device in the folded model: the same cost to rounding
        ev = make_evaluator(fsetup, FixedDevice(g[d].admittance)).evaluate(np.zeros(0))
        assert ev.feasible and ev.cost == pytest.approx(g[d].cost, rel=1e-10)
    assert g[0].k_y == f[0].k_y == 2.55e5  # L1's fixed k_y


def dense_cost(Y_prim, Y_sec) -> float:
    """RMS x1 (m) under Fs1 of PSD 1 N^2/Hz over the band: a dense solve per frequency,
    one admittance per device column, trapezoidal in f."""
    d = np.load(MODEL)
    M, C, K, B, V = d["M0"], d["C0"], d["K0"], d["B"], d["V"].reshape(2, 1)
    f = np.logspace(np.log10(F[0]), np.log10(F[1]), F[2])
    h = np.empty(f.size, dtype=complex)
    U = np.hstack([np.array([[1.0], [0.0]]), V])
    for i, fi in enumerate(f):
        s = 2j * np.pi * fi
        Yc = np.diag([Y_prim(s), Y_sec(s)])
        D = s * s * M + s * C + K + s * U @ Yc @ U.T
        h[i] = np.linalg.solve(D, B[:, 0])[0]
    return float(np.sqrt(np.trapezoid(np.abs(h) ** 2, f)))


@pytest.mark.slow
def test_the_realised_ceiling_device_has_the_ceiling_cost_by_a_dense_solve(grouped):
    _, held, g = grouped
    c = g[1]
    rec = record_of(c, held)
    assert rec.group == "secondary" and rec.expression and rec.realisation_error < 1e-6
    net = network_from_mapping(
        {
            "name": "realised",
            "expression": rec.expression,
            "elements": {
                n: {"type": t, "value": float(v)}
                for n, t, v in zip(rec.element_names, rec.element_types, rec.element_values,
                                   strict=True)
            },
        }
    )  # fmt: skip
    vals = net.defaults

    def y_sec(s):
        return complex(net.admittance(np.array([s]), vals)[0])

    def y_prim(s):
        return K_HELD / s + C_HELD

    assert dense_cost(y_prim, y_sec) == pytest.approx(c.cost, rel=1e-6)
    # and the ceiling's own Y(s) = num/den, before synthesis, to rounding
    assert dense_cost(y_prim, lambda s: complex(c.admittance(s))) == pytest.approx(c.cost, rel=1e-9)


def test_a_held_group_keeps_its_admittance_on_its_columns(grouped_setup):
    """The evaluator's device: the candidate on the secondary column, the held primary's
    ``k/s + c`` on the primary column."""
    setup, held = grouped_setup
    from lmopt.devices.pr_admittance import PRFamily
    from lmopt.optimisation.ceiling import CandidateDevice, _held_device, static_stiffness

    dev = CandidateDevice(PRFamily(1, False, 10.0, 1e4), static_stiffness(setup, group="secondary"))
    z = dev.family.centre
    wrapped = _held_device(setup, dev, held)
    s = 2j * np.pi * np.array([0.7, 3.0, 20.0])
    Y = wrapped.admittance(s, z)
    assert Y.shape == (3, 2)
    np.testing.assert_allclose(Y[:, 0], K_HELD / s + C_HELD, rtol=1e-14)
    np.testing.assert_allclose(Y[:, 1], dev.admittance(s, z), rtol=1e-14)


def test_a_held_group_with_internal_states_is_evaluated_exactly(grouped_setup):
    """A held primary ``k_y/s + c b s / (b s + c)`` (an inerter and a damper in series: one
    internal state, no quadratic-pencil form) costs what the dense solve with that
    admittance on its column gives."""
    setup, held = grouped_setup
    from dataclasses import replace

    from lmopt.devices.pr_admittance import PRFamily
    from lmopt.optimisation.ceiling import CandidateDevice, _held_device, static_stiffness

    b, c = 400.0, 3.0e3
    y_p = Admittance(
        np.polyadd(np.polymul([c * b, 0.0], [1.0, 0.0]), K_HELD * np.array([b, c])),
        np.polymul([b, c], [1.0, 0.0]),
    )  # (c b s^2 + k (b s + c)) / (s (b s + c))
    held = replace(held, admittances=(y_p, held.admittances[1]))
    dev = CandidateDevice(PRFamily(1, False, 10.0, 1e4), static_stiffness(setup, group="secondary"))
    z = dev.family.centre
    ev = make_evaluator(setup, _held_device(setup, dev, held)).evaluate(z)
    assert ev.feasible
    y_sec = dev.rational(z)
    want = dense_cost(lambda s: K_HELD / s + c * b * s / (b * s + c), lambda s: complex(y_sec(s)))
    assert ev.cost == pytest.approx(want, rel=1e-9)


# --- the command: results file, storage, compare, errors -----------------------------


@pytest.fixture(scope="module")
def optimised(tmp_path_factory):
    """The grouped config optimised (small budget) into ``out/grouped.h5``."""
    folder = tmp_path_factory.mktemp("run")
    path = write(folder, grouped_config())
    out = folder / "out"
    res = invoke("optimise", path, "-o", out, "-j", "1")
    assert res.exit_code == 0, res.stderr
    return path, out


@pytest.mark.slow
def test_the_command_stores_each_groups_ceiling_and_bounds_the_held_design(optimised):
    path, out = optimised
    res = invoke("ceiling", path, "-d", "0,1", "-o", out, "--quick", "--json")
    assert res.exit_code == 0, res.stderr
    data = json.loads(res.stdout)
    assert [g["group"] for g in data["groups"]] == ["primary", "secondary"]
    stored = read_group_ceilings(out / "grouped.h5")
    assert sorted(stored) == ["primary", "secondary"] and read_ceilings(out / "grouped.h5") == {}
    with h5py.File(out / "grouped.h5", "r") as f:
        assert "d1" in f["ceiling/secondary"] and "d0" in f["ceiling/primary"]
    res = invoke("compare", out / "grouped.h5", "--format", "json")
    assert res.exit_code == 0, res.stderr
    rec = json.loads(res.stdout)["recommendations"][0]
    for g in data["groups"]:
        # the held design is the one compare recommends, its values stored with the record
        assert g["held_design"] == rec["network"] and g["held_basis"] == "recommended"
        r1 = stored[g["group"]][1]
        assert r1.held_design == rec["network"]
        held = {k: v for k, v in rec["values"].items() if not k.startswith(g["group"] + ".")}
        assert r1.held_values == pytest.approx(held, rel=1e-12)
        # the held design's own network is a candidate of its order's ceiling: a bound
        row = next(r for r in g["networks"] if r["network"] == g["held_design"])
        assert "held design" in row["note"]
        assert row["order"] in (0, 1) and np.isfinite(row["ceiling"])
        assert row["ceiling"] <= row["cost"] * (1 + 1e-9)
    # the secondary's held primary: its held k/s + c reproduces the design's stored cost
    sec = next(g for g in data["groups"] if g["group"] == "secondary")
    assert set(sec["held_values"]) == {"primary.k_y", "primary.c"}
    # compare names each group's ceiling
    res = invoke("compare", out / "grouped.h5")
    assert "the ceiling of group secondary" in res.stdout
    assert "the ceiling of group primary" in res.stdout
    text = invoke("ceiling", path, "-d", "1", "-g", "secondary", "-o", out, "--quick").stdout
    assert "ceiling of group secondary" in text and "primary.k_y = " in text
    # the report's ceiling tables: one per group, headed by the held design
    from types import SimpleNamespace

    from lmopt.report.html import _ceiling_table

    page = _ceiling_table(SimpleNamespace(path=out / "grouped.h5"), None)
    assert "The ceiling of group <code>secondary</code>" in page
    assert f"<code>{rec['network']}</code>" in page and page.count("<table") == 2
    # the file's checksums still verify (read_results raises on damage)
    from lmopt.io.results import read_results

    assert read_results(out / "grouped.h5").networks


def test_errors_are_one_paragraph_and_exit_2(tmp_path):
    path = write(tmp_path, grouped_config())
    out = tmp_path / "out"
    # no results file yet
    res = invoke("ceiling", path, "-d", "0", "-o", out)
    assert res.exit_code == 2 and "lmopt optimise" in res.stderr
    assert "Traceback" not in res.stderr and not (out / "grouped.h5").exists()
    # an unknown group
    res = invoke("ceiling", path, "-d", "0", "-g", "tertiary", "-o", out)
    assert res.exit_code == 2 and "--group" in res.stderr and "tertiary" in res.stderr
    assert "secondary" in res.stderr
    # a results file of another version of the configuration
    from lmopt.optimisation.run import new_results_file, results_path

    other = grouped_config()
    other["optimisation"]["seed"] = 2
    cfg_b = load_config(write(tmp_path / "b", other))
    out.mkdir()
    new_results_file(results_path(cfg_b, out), cfg_b)
    res = invoke("ceiling", path, "-d", "0", "-o", out)
    assert res.exit_code == 2 and "another configuration" in res.stderr
    # the same configuration's file holding no optimised design
    res = invoke("ceiling", tmp_path / "b" / "grouped.yaml", "-d", "0", "-o", out)
    assert res.exit_code == 2 and "no feasible design" in res.stderr
    assert "Traceback" not in res.stderr
    # a group whose networks have no static stiffness k_y: named, with --group offered
    cfg = grouped_config()
    cfg["groups"][0]["networks"] = [{**KC, "expression": "k || c", "elements": {
        "k": KC["elements"]["k_y"], "c": KC["elements"]["c"]}}]  # fmt: skip
    nok = write(tmp_path / "nok", cfg)
    res = invoke("ceiling", nok, "-d", "0", "-o", tmp_path / "nok")
    assert res.exit_code == 2 and "groups[0].networks" in res.stderr and "k_y" in res.stderr
    assert "--group secondary" in res.stderr
    # --group on a configuration without groups
    one = write(tmp_path / "one", folded_config(), name="one.yaml")
    res = invoke("ceiling", one, "-d", "0", "-g", "secondary", "-o", tmp_path / "o1")
    assert res.exit_code == 2 and "--group" in res.stderr and "Traceback" not in res.stderr
