"""The ``peak_gain`` cost type (one module, lmopt/optimisation/cost_terms/peak_gain.py).

Its value is checked against the paper's two-mass system written out by hand
(``twomass.D_hand``: the dynamic stiffness element by element, the admittance by
its hand-derived formula), independent of lmopt's network, location and
frequency code; its configuration against the config's error messages.
"""

from __future__ import annotations

import numpy as np
import pytest
import twomass
import yaml
from support import ROOT

import lmopt
from lmopt.errors import InputError

F_MIN, F_MAX, N_F = 0.5, 20.0, 400


def _config(cost: dict, **opt) -> lmopt.Config:
    data = yaml.safe_load((ROOT / "configs" / "two_mass.yaml").read_text())
    data["optimisation"]["cost"] = cost
    data["optimisation"].update(opt)
    return lmopt.Config.from_dict(data, base_dir=ROOT / "configs", name="peak")


def _cost(outputs, inputs, **band) -> dict:
    return {"type": "peak_gain", "outputs": outputs, "inputs": inputs,
            "f_min_hz": F_MIN, "f_max_hz": F_MAX, "n_frequencies": N_F, **band}  # fmt: skip


def _hand_peak(Y, rows: list[str], inputs: list[int], f_hz: np.ndarray) -> float:
    """max over f, outputs and inputs of |H|, from D_hand(s) X = B per frequency."""
    peak = 0.0
    for f in f_hz:
        s = 2j * np.pi * f
        X = np.linalg.solve(twomass.D_hand(s, Y(s)), twomass.B)  # (2 DOFs, 2 inputs)
        per_row = {"x1": X[0], "a1": s * s * X[0], "deflection": X[0] - X[1]}
        for r in rows:
            peak = max(peak, float(np.max(np.abs(per_row[r][inputs]))))
    return peak


@pytest.mark.parametrize("method", ["auto", "direct"])
@pytest.mark.parametrize(
    ("network", "rows", "inputs"),
    [("L1", ["x1"], ["Fs1", "Fs2"]), ("L4", ["a1"], ["Fs1"]), ("L4", ["x1", "deflection"], "Fs2")],
)
def test_peak_gain_equals_the_hand_built_two_mass_system(method, network, rows, inputs):
    cfg = _config(_cost(rows, inputs), frequency_method=method)
    d = lmopt.evaluate(cfg, network)
    names = [inputs] if isinstance(inputs, str) else inputs
    cols = [["Fs1", "Fs2"].index(n) for n in names]
    f = np.logspace(np.log10(F_MIN), np.log10(F_MAX), N_F)
    ref = _hand_peak(lambda s: twomass.Y_hand(network, s), rows, cols, f)
    assert d.feasible
    assert d.cost == pytest.approx(ref, rel=1e-9)
    assert d.cost_unit.endswith("per unit input")


def test_a_linear_grid_and_the_batch_path_agree_with_the_hand_value():
    from lmopt.model.setup import prepare
    from lmopt.optimisation.term_builder import element_plan, make_evaluator

    cfg = _config(_cost(["x1"], ["Fs1"], grid="linear", n_frequencies=257))
    setup = prepare(cfg)
    net = next(n for n in setup.networks if n.name == "L1")
    ev = make_evaluator(setup, net)
    plan = element_plan(cfg, net)
    cs = np.array([1.5e4, 3.0e4, 6.0e4])
    V = np.tile(plan.start, (cs.size, 1))
    V[:, net.element_names.index("c_s")] = cs
    f = np.linspace(F_MIN, F_MAX, 257)
    batch = ev.evaluate_batch(V)
    for c, row, out in zip(cs, V, batch, strict=True):
        ref = _hand_peak(lambda s, c=c: twomass.ky / s + c, ["x1"], [0], f)
        assert out.cost == pytest.approx(ref, rel=1e-9)
        assert ev.evaluate(row).cost == pytest.approx(out.cost, rel=1e-12)


def test_the_grid_bounds_the_resonance_peak_from_below():
    """A finer log grid over the same band never loses the peak by more than the grid's
    resolution: the coarse value is below the fine one, both near the hand maximum."""
    coarse = lmopt.evaluate(_config(_cost(["x1"], ["Fs1"], n_frequencies=16)), "L1").cost
    fine = lmopt.evaluate(_config(_cost(["x1"], ["Fs1"], n_frequencies=4000)), "L1").cost
    f = np.logspace(np.log10(F_MIN), np.log10(F_MAX), 4000)
    ref = _hand_peak(lambda s: twomass.Y_hand("L1", s), ["x1"], [0], f)
    assert coarse <= fine * (1 + 1e-12)
    assert fine == pytest.approx(ref, rel=1e-9)


def test_a_quick_search_stores_the_peak_gain_and_its_response():
    import lmopt.optimisation.network_run as run
    from lmopt.model.setup import prepare

    setup = prepare(_config(_cost(["x1"], ["Fs1"])))
    net = next(n for n in setup.networks if n.name == "L1")
    r = run.optimise_network(setup, net, quick=True)
    c = float(r.best_values[net.element_names.index("c_s")])
    f = np.logspace(np.log10(F_MIN), np.log10(F_MAX), N_F)
    ref = _hand_peak(lambda s: twomass.ky / s + c, ["x1"], [0], f)
    assert r.status != "infeasible"
    assert r.best_cost == pytest.approx(ref, rel=1e-9)
    assert r.best_cost <= r.baseline_cost
    np.testing.assert_array_equal(r.frequency_hz, f)
    s = 2j * np.pi * f
    hand = [np.linalg.solve(twomass.D_hand(x, twomass.ky / x + c), twomass.B)[0, 0] for x in s]
    np.testing.assert_allclose(r.response_optimum, hand, rtol=1e-9)
    assert r.spectrum is None  # a peak is not a PSD


@pytest.mark.parametrize(
    ("change", "key", "words"),
    [
        ({"quadrature": "trapezoid_f"}, "optimisation.cost[0].quadrature", "unknown key"),
        ({"inputs": []}, "optimisation.cost[0].inputs", "expected a list of names"),
        ({"f_max_hz": 0.2}, "optimisation.cost[0].f_max_hz", "must exceed f_min_hz"),
    ],
)
def test_bad_peak_gain_keys_name_the_key(change, key, words):
    with pytest.raises(InputError) as err:
        _config({**_cost(["x1"], ["Fs1"]), **change})
    assert err.value.key == key
    assert words in str(err.value)


def test_an_unselected_input_names_the_key():
    with pytest.raises(InputError) as err:
        lmopt.evaluate(_config(_cost(["x1"], ["Fs3"])), "L1")
    assert err.value.key == "optimisation.cost[0].inputs.Fs3"
