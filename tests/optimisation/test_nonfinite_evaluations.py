"""An overflowing evaluation is infeasible ("failed"), never "unstable" nor feasible."""

from __future__ import annotations

import numpy as np
import pytest
from support import ROOT

import lmopt
from lmopt.dynamics import statespace
from lmopt.optimisation import costs

CONFIG = ROOT / "configs" / "two_mass.yaml"


def test_non_finite_poles_fail_not_unstable(monkeypatch) -> None:
    real = statespace.StateSpace.poles

    def overflowing(self):
        p = real(self)
        p[0] = complex(np.nan, np.inf)
        return p

    monkeypatch.setattr(statespace.StateSpace, "poles", overflowing)
    ev = lmopt.evaluate(CONFIG, "L1", {"c_s": 5.2e4})
    assert not ev.feasible
    assert "failed" in ev.message and "non-finite" in ev.message
    assert "unstable" not in ev.message


@pytest.mark.parametrize("bad", [np.inf, np.nan])
def test_non_finite_cost_is_infeasible(monkeypatch, bad: float) -> None:
    good = lmopt.evaluate(CONFIG, "L1", {"c_s": 5.2e4})
    assert good.feasible and np.isfinite(good.cost)
    monkeypatch.setattr(costs.WeightedCost, "value", lambda *a, **k: bad)
    ev = lmopt.evaluate(CONFIG, "L1", {"c_s": 5.2e4})
    assert not ev.feasible
    assert ev.message.endswith("non-finite cost")
    # the true cost is reported (not the optimiser's penalty), with the violation named
    assert not np.isfinite(ev.cost)
    assert ev.violated == ["model: non-finite cost"]


@pytest.mark.parametrize("rigid", [0, 2])
def test_free_body_batch_equals_single(tmp_path, rigid: int) -> None:
    """Both masses free (K = C = 0): a double pole at 0. Undeclared, every design is
    unstable on the single and the batch path alike; declared, both judge the rest."""
    import shutil

    from lmopt.config import Config
    from lmopt.model.setup import prepare
    from lmopt.optimisation.term_builder import make_evaluator

    d = dict(np.load(ROOT / "configs" / "two_mass" / "model.npz"))
    d["K0"] = np.zeros((2, 2))
    d["C0"] = np.zeros((2, 2))
    np.savez(tmp_path / "model.npz", **d)
    shutil.copy(ROOT / "networks" / "L1.yaml", tmp_path / "L1.yaml")
    cfg = Config.from_dict(
        {
            "model": {"file": "model.npz", "M": "M0", "C": "C0", "K": "K0", "B": "B",
                      "dof_names": "dof_names", "input_names": "input_names"},
            "location": {"V": "V"},
            "networks": ["L1"],
            "outputs": [{"name": "d", "kind": "device_deflection", "device": 1}],
            "stability": {"rigid_body_poles": rigid},
            "optimisation": {
                "cost": {"type": "psd_rms", "outputs": ["d"], "inputs": {"Fs1": 1.0},
                         "n_frequencies": 64},
            },
        },
        base_dir=tmp_path,
    )  # fmt: skip
    setup = prepare(cfg)
    ev = make_evaluator(setup, setup.networks[0])
    V = np.array([[2.55e5, 5.2e4], [1e6, 1e3], [3e4, 3e5]])
    single = [ev.evaluate(v) for v in V]
    batch = ev.evaluate_batch(V)
    for a, b in zip(single, batch, strict=True):
        assert a.feasible == b.feasible == (rigid == 2)
        assert a.message == b.message
        assert a.cost == pytest.approx(b.cost, rel=1e-9)
    if rigid == 0:
        assert all(a.message.endswith("unstable") for a in single)
