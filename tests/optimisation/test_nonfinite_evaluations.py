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
    assert np.isfinite(ev.cost) and ev.cost > 1e11
