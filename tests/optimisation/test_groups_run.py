"""A configuration of two device groups through optimise, compare and export.

The two-mass model with a ground spring-damper on mass 1 (group ``primary``, network
``k || c``) and the device between the masses (group ``secondary``). The oracles,
built here by hand: the ``h2`` cost from a Lyapunov solve of the hand-assembled state
space, and the ``psd_rms`` cost of the grouped design equal to that of the one-group
model with the primary spring and damper moved into K0 and C0.
"""

from __future__ import annotations

import json
import shutil

import h5py
import numpy as np
import pytest
import yaml
from configcases import MODEL
from scipy.linalg import solve_continuous_lyapunov
from support import invoke

from lmopt.api import evaluate, load_config, prepare

KC = {
    "name": "KC",
    "expression": "k || c",
    "elements": {
        "k": {"type": "spring", "value": 1e5, "bounds": [1e3, 1e7]},
        "c": {"type": "damper", "value": 1e3, "bounds": [1e1, 1e5]},
    },
}

BUDGET = {
    "global": {"algorithm": "GN_DIRECT_L", "max_evaluations": 40, "max_time_s": 10},
    "local": {"algorithm": "LN_BOBYQA", "max_evaluations": 40, "max_time_s": 10},
}


def grouped_config(cost: dict) -> dict:
    return {
        "name": "grouped",
        "model": {
            "file": "model.npz",
            "M": "M0",
            "C": "C0",
            "K": "K0",
            "B": "B",
            "dof_names": "dof_names",
            "input_names": "input_names",
        },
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
        "outputs": [
            {"name": "x1", "kind": "displacement", "dofs": {"mass1": 1.0}},
            {"name": "force", "kind": "device_force", "device": "secondary.device1"},
        ],
        "optimisation": {"seed": 1, "cost": cost, **BUDGET},
    }


H2 = {"type": "h2", "outputs": ["x1"], "inputs": {"Fs1": 1.0, "Fs2": 1.0}}
PSD = {
    "type": "psd_rms",
    "outputs": ["x1"],
    "inputs": {"Fs1": 1.0},
    "f_min_hz": 0.5,
    "f_max_hz": 50.0,
    "n_frequencies": 120,
}


def _write(tmp_path, cfg, name="grouped.yaml"):
    shutil.copy(MODEL, tmp_path / "model.npz")
    path = tmp_path / name
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


def _h2_by_hand(values):
    """RMS of x1 for design KC + L1 at (k, c, k_y, c_s): both devices are polynomial."""
    d = np.load(MODEL)
    M, C, K, B = d["M0"], d["C0"], d["K0"], d["B"]
    k, c, ky, cs = values
    L1 = np.array([[1.0, 0.0], [0.0, 0.0]])
    V = d["V"].reshape(2, -1)
    L2 = V @ V.T
    Kt, Ct = K + k * L1 + ky * L2, C + c * L1 + cs * L2
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ Kt, -Mi @ Ct]])
    Bs = np.vstack([np.zeros((2, 2)), Mi @ B])
    P = solve_continuous_lyapunov(A, -Bs @ Bs.T)
    return float(np.sqrt(P[0, 0]))


@pytest.mark.slow
def test_grouped_optimise_compare_export(tmp_path):
    path = _write(tmp_path, grouped_config(H2))
    out = tmp_path / "out"
    res = invoke("optimise", path, "-o", out, "-j", "1")
    assert res.exit_code == 0, res.stderr
    with h5py.File(out / "grouped.h5", "r") as f:
        nets = f["networks"]
        assert sorted(nets) == ["primary=KC+secondary=L1", "primary=KC+secondary=L3"]
        g = nets["primary=KC+secondary=L1"]
        assert list(g.attrs["groups"]) == ["primary", "secondary"]
        assert list(g.attrs["group_networks"]) == ["KC", "L1"]
        values = g["best_values"][...]
        cost = float(g.attrs["best_cost"])
        assert "admittance" not in g
    assert cost == pytest.approx(_h2_by_hand(values), rel=1e-9)
    res = invoke("compare", out / "grouped.h5")
    assert res.exit_code == 0, res.stderr
    assert "secondary.c_s" in res.output and "primary=KC+secondary=L1" in res.output
    res = invoke("export", out / "grouped.h5", "primary=KC+secondary=L1", "-o", tmp_path / "d.json")
    assert res.exit_code == 0, res.stderr
    rec = json.loads((tmp_path / "d.json").read_text())
    prim, sec = rec["groups"]
    assert (prim["group"], prim["network"], prim["element_names"]) == ("primary", "KC", ["k", "c"])
    k, c, ky, cs = values
    # Y = (c s + k) / s and (c_s s + k_y) / s, highest power first
    np.testing.assert_allclose(prim["num"], [c, k], rtol=1e-12)
    np.testing.assert_allclose(sec["num"], [cs, ky], rtol=1e-12)
    np.testing.assert_allclose(prim["den"], [1.0, 0.0])
    # the report: one Bode plot per group, Y_g from the stored values by hand
    from lmopt.io.results import read_results
    from lmopt.report.group_data import group_bode_data

    net = read_results(out / "grouped.h5").networks["primary=KC+secondary=L1"]
    b_prim, b_sec = group_bode_data(net)
    s = 2j * np.pi * b_prim.f_hz
    np.testing.assert_allclose(b_prim.optimum, k / s + c, rtol=1e-12)
    np.testing.assert_allclose(b_sec.optimum, ky / s + cs, rtol=1e-12)
    res = invoke("report", out / "grouped.h5", "-o", tmp_path / "r.html")
    assert res.exit_code == 0, res.stderr
    page = (tmp_path / "r.html").read_text()
    assert "group primary (KC)" in page and "group secondary (L1)" in page


def test_grouped_cost_equals_primary_moved_into_the_base(tmp_path):
    """psd_rms through the fast engine's block-diagonal Woodbury solve equals the one-group
    model with k L1 in K0 and c L1 in C0 (the existing one-group path) to 1e-10."""
    vals = {"primary.k": 3.0e5, "primary.c": 2.0e3, "secondary.c_s": 4.0e4, "secondary.b_s": 300.0}
    grouped = evaluate(
        load_config(_write(tmp_path, grouped_config(PSD))), "primary=KC+secondary=L3", vals
    )
    d = dict(np.load(MODEL))
    L1 = np.array([[1.0, 0.0], [0.0, 0.0]])
    d["K0"] = d["K0"] + 3.0e5 * L1
    d["C0"] = d["C0"] + 2.0e3 * L1
    sub = tmp_path / "one"
    sub.mkdir()
    np.savez(sub / "model.npz", **d)
    one = grouped_config(PSD)
    del one["groups"]
    one.update(
        location={"V": "V"},
        networks=["L3"],
        baseline={"network": "L1"},
        outputs=[
            {"name": "x1", "kind": "displacement", "dofs": {"mass1": 1.0}},
            {"name": "force", "kind": "device_force", "device": 1},
        ],
    )
    one["optimisation"]["fixed"] = ["k_y"]
    path = sub / "one.yaml"
    path.write_text(yaml.safe_dump(one, sort_keys=False))
    single = evaluate(load_config(path), "L3", {"c_s": 4.0e4, "b_s": 300.0})
    assert grouped.feasible and single.feasible
    assert grouped.cost == pytest.approx(single.cost, rel=1e-10)
    assert grouped.stability_margin == pytest.approx(single.stability_margin, rel=1e-9)
    setup = prepare(load_config(tmp_path / "grouped.yaml"))
    assert setup.networks[1].name == "primary=KC+secondary=L3"


def test_warm_starts_across_the_product():
    """KC+L2 contains K+L2 (primary c -> 0) and KC+L1 (secondary b_s -> 0); each smaller
    optimum maps into KC+L2's vector with the other group's values as they are."""
    from lmopt.devices.group_design import GroupDesign
    from lmopt.devices.networks import Network
    from lmopt.optimisation.warmstart import dependencies

    k = Network.from_expression("k", name="K")
    kc = Network.from_expression("k || c", name="KC")
    l1 = Network.from_expression("k_y || c_s", name="L1")
    l2 = Network.from_expression("k_y || c_s || b_s", name="L2")
    designs = [GroupDesign(("p", "s"), (a, b), (1, 1)) for a in (k, kc) for b in (l1, l2)]
    deps = dependencies(designs)
    big = {(c.smaller, c.element, c.limit): c for c in deps["p=KC+s=L2"]}
    assert set(big) == {("p=K+s=L2", "p.c", "zero"), ("p=KC+s=L1", "s.b_s", "zero")}
    lower, upper = np.full(5, 1.0), np.full(5, 1e7)
    got = big[("p=K+s=L2", "p.c", "zero")].map_values([5e5, 2e5, 3e4, 70.0], lower, upper)
    np.testing.assert_array_equal(got, [5e5, 1.0, 2e5, 3e4, 70.0])
    got = big[("p=KC+s=L1", "s.b_s", "zero")].map_values([5e5, 9e3, 2e5, 3e4], lower, upper)
    np.testing.assert_array_equal(got, [5e5, 9e3, 2e5, 3e4, 1.0])
    assert deps["p=K+s=L1"] == []


def test_realism_flags_name_their_group():
    """A 0.01 kg inerter in group s is negligible over 0.5-50 Hz (|b w| <= 3.2 Ns/m beside
    the damper's 2e4 Ns/m: 0.016 %), as the one-group flag says of the same network; group
    p's plain spring (one element) is never flagged."""
    from lmopt.devices.group_design import GroupDesign
    from lmopt.devices.networks import Network
    from lmopt.dynamics.group_location import grouped_location
    from lmopt.dynamics.location import from_v
    from lmopt.optimisation.flags import negligible_flags
    from lmopt.optimisation.group_flags import group_realism_flags

    k = Network.from_expression("k", name="K")
    l2 = Network.from_expression("k_y || c_s || b_s", name="L2")
    design = GroupDesign(("p", "s"), (k, l2), (1, 1))
    M = np.diag([1250.0, 3000.0])
    loc = grouped_location(("p", "s"), [from_v([[1.0], [0.0]]), from_v([[1.0], [-1.0]])])
    vals = np.array([1e5, 1e5, 2e4, 0.01])
    flags = group_realism_flags(design, vals, (0.5, 50.0), M, loc, "the cost's band")
    one = negligible_flags(
        l2, vals[1:], (0.5, 50.0), 1.0 / (1 / 1250 + 1 / 3000), "the cost's band"
    )
    assert [f.kind for f in flags] == [f.kind for f in one] == ["negligible"]
    assert flags[0].message == f"group s: {one[0].message}"
    assert flags[0].data["group"] == "s"


def test_grouped_design_through_the_certified_stability_engine(tmp_path, monkeypatch):
    """With the fast engine switched on for this small model, a grouped design's stability
    margin comes from the certified engine (one admittance per device column) and equals
    the dense eigenvalues' margin of the assembled grouped state space; the cost is the
    same frequency-domain value either way."""
    import lmopt.optimisation.term_builder as terms

    vals = {"primary.k": 3.0e5, "primary.c": 2.0e3, "secondary.c_s": 4.0e4, "secondary.b_s": 300.0}
    path = _write(tmp_path, grouped_config(PSD))
    dense = evaluate(load_config(path), "primary=KC+secondary=L3", vals)
    calls = []
    from lmopt.dynamics.stability import StabilityPrecompute

    real = StabilityPrecompute.least_damped

    def spy(self, adm, margin=0.0, method="fast"):
        out = real(self, adm, margin, method)
        calls.append(out[2])
        return out

    monkeypatch.setattr(StabilityPrecompute, "least_damped", spy)
    monkeypatch.setattr(terms, "FAST_STABILITY_MIN_DOFS", 1)
    # the small model would take dense eigenvalues under method="auto": force the fast path
    monkeypatch.setattr(StabilityPrecompute, "analyse", _fast_analyse(StabilityPrecompute.analyse))
    fast = evaluate(load_config(path), "primary=KC+secondary=L3", vals)
    assert "fast" in calls
    assert dense.feasible and fast.feasible
    assert fast.stability_margin == pytest.approx(dense.stability_margin, rel=1e-9)
    assert fast.cost == pytest.approx(dense.cost, rel=1e-12)


def _fast_analyse(analyse):
    def forced(self, admittance, margin=0.0, method="fast"):
        return analyse(self, admittance, margin, "fast")

    return forced
