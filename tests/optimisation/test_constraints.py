"""Constraints taken by the methods made for them (issue 11.2), against a fine grid.

One free element: the reference vehicle's primary lateral stiffness k_y (the bush damping
fixed), ride comfort as the cost, and the critical-speed constraint (stable at
``critical_speed_min``). Comfort alone wants k_y near 5.8e6 N/m (critical speed about
83 m/s); a stiffer primary is more stable up to about 8e6 N/m.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

import lmopt
from lmopt.model.setup import prepare
from lmopt.optimisation.check import evaluate_design

ROOT = Path(__file__).resolve().parents[2]
BOUNDS = [3.0e6, 1.5e7]


def _config(tmp_path: Path, v_min: float | None, local: str = "LN_COBYLA") -> Path:
    if not (tmp_path / "vehicle").exists():
        shutil.copytree(ROOT / "configs" / "vehicle", tmp_path / "vehicle")
    d = yaml.safe_load((ROOT / "configs" / "vehicle_primary.yaml").read_text())
    d["networks"] = ["L1"]
    if v_min is not None:
        d["stability"]["critical_speed_min"] = v_min
    opt = d["optimisation"]
    opt["fixed"] = {"c_s": 1.0e4}
    opt["bounds"] = {"k_y": BOUNDS}
    opt.pop("constraints")
    opt.pop("report")
    opt["global"] = "none"
    opt["local"] = {"algorithm": local, "max_evaluations": 80, "xtol_rel": 1e-5}
    path = tmp_path / f"v_{v_min}_{local}.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return path


def _optimum(tmp_path: Path, cfg: Path):
    res = lmopt.optimise(cfg, tmp_path / cfg.stem)
    net = res.read().networks["L1"]
    return float(net.best_values[0]), float(net.best_cost), net


@pytest.fixture(scope="module")
def unconstrained(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("free")
    return _optimum(tmp, _config(tmp, None))


@pytest.mark.slow
def test_inactive_constraint_gives_the_same_optimum(tmp_path, unconstrained):
    k0, c0, _ = unconstrained
    k1, c1, net = _optimum(tmp_path, _config(tmp_path, 70.0))
    assert net.status in ("converged", "budget")
    assert k1 == pytest.approx(k0, rel=1e-3)
    assert c1 == pytest.approx(c0, rel=1e-6)
    assert net.extra["critical_speed_m_s"][1] > 70.0


@pytest.mark.slow
@pytest.mark.parametrize("local", ["LN_COBYLA", "LN_BOBYQA"])  # constrained method; penalty
def test_active_constraint_gives_the_best_feasible_point_of_a_fine_grid(
    tmp_path, unconstrained, local
):
    v_min = 84.5
    cfg = _config(tmp_path, v_min, local)
    k, cost, net = _optimum(tmp_path, cfg)
    assert net.extra["critical_speed_m_s"][1] >= v_min - 0.01
    assert cost > unconstrained[1]  # the constraint costs comfort
    setup = prepare(lmopt.load_config(cfg))
    l1 = setup.networks[0]
    grid = np.geomspace(5.5e6, 9.0e6, 121)  # spacing 0.4 %
    best_k, best_c = None, np.inf
    for kg in grid:
        ev = evaluate_design(setup, l1, np.array([kg, 1.0e4]))
        if ev.feasible and ev.cost < best_c:
            best_k, best_c = kg, ev.cost
    assert best_k is not None and best_k > unconstrained[0]
    assert cost <= best_c * (1 + 1e-6)
    assert abs(np.log(k / best_k)) <= np.log(grid[1] / grid[0])
