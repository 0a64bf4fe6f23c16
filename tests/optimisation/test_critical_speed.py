"""Critical speed of the shipped vehicle exports and the critical_speed_min constraint.

Checked against a dense bisection on the reference vehicle rebuilt at every speed
(:mod:`tests.model.test_speed_fit` has the reference; repeated here in a few lines).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

import lmopt
from lmopt.model.setup import prepare
from lmopt.optimisation.reported import network_critical_speed
from lmopt.railway.critical_speed import state_matrix
from lmopt.railway.vehicle import build_vehicle

ROOT = Path(__file__).resolve().parents[2]


def _dense_critical_speed(k: float, c: float, lo=20.0, hi=200.0, step=1.0, tol=1e-3) -> float:
    def re(v):
        m = build_vehicle(v, include_primary_lateral=False)
        L = m.V_primary @ m.V_primary.T
        A = state_matrix(m.M0, m.C0 + c * L, m.K0 + k * L)
        return float(np.max(np.linalg.eigvals(A).real))

    a = lo
    for b in np.arange(lo + step, hi + step, step):
        if re(b) >= 0:
            while b - a > tol:
                mid = 0.5 * (a + b)
                a, b = (a, mid) if re(mid) >= 0 else (mid, b)
            return 0.5 * (a + b)
        a = b
    raise AssertionError("no crossing")


def _vehicle_config(tmp_path: Path, edit=None) -> Path:
    shutil.copytree(ROOT / "configs" / "vehicle", tmp_path / "vehicle")
    data = yaml.safe_load((ROOT / "configs" / "vehicle_primary.yaml").read_text())
    if edit is not None:
        edit(data)
    path = tmp_path / "vehicle_primary.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_baseline_critical_speed_of_the_shipped_exports(tmp_path):
    setup = prepare(lmopt.load_config(_vehicle_config(tmp_path)))
    values = dict(zip(setup.baseline.element_names, setup.baseline_values, strict=True))
    cs = network_critical_speed(setup, setup.baseline, setup.baseline_values)
    assert cs.method == "bisection" and "C(V) = C_a + C_b/V" in cs.note
    ref = _dense_critical_speed(values["k_y"], values["c_s"])
    assert abs(cs.speed_m_s - ref) < 0.1


def _constrained(d):
    d["networks"] = ["L1"]
    d["stability"]["critical_speed_min"] = 80.0
    d["optimisation"]["fixed"] = {}
    d["optimisation"]["bounds"]["k_y"] = [1.0e6, 3.0e7]
    d["optimisation"].pop("constraints")
    d["optimisation"]["global"] = {"algorithm": "GN_DIRECT_L", "max_evaluations": 40}
    d["optimisation"]["local"] = {"algorithm": "LN_COBYLA", "max_evaluations": 40}


@pytest.mark.slow
def test_critical_speed_min_rejects_and_the_optimum_meets_it(tmp_path):
    cfg = _vehicle_config(tmp_path, _constrained)
    soft = lmopt.evaluate(cfg, "L1", {"k_y": 2.0e6, "c_s": 1.0e4})
    assert not soft.feasible and "stable at 80 m/s" in soft.message
    res = lmopt.optimise(cfg, tmp_path / "out")
    net = res.read().networks["L1"]
    assert net.status in ("converged", "budget")
    k, c = net.best_values
    assert net.extra["critical_speed_m_s"][1] >= 80.0 - 0.01
    assert _dense_critical_speed(k, c, lo=60.0) >= 80.0 - 0.1
    rec = res.ranking()[0]
    assert rec["critical_speed_m_s"] == pytest.approx(net.extra["critical_speed_m_s"][1])
