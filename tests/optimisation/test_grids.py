"""Frequency grids and quadrature chosen by the user (issue 11.6), against exact integrals."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

import lmopt
from lmopt.errors import InputError
from lmopt.optimisation.costs import quadrature_weights

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("a", [-3.0, -1.0, 2.0])
def test_trapezoid_in_ln_f_overestimates_power_laws_by_the_stated_factor(a):
    # integral of f^(a-1) df over [0.1, 20] on a 400-point log grid (g f = f^a)
    f = np.geomspace(0.1, 20.0, 400)
    exact = (20.0**a - 0.1**a) / a
    got = np.sum(quadrature_weights(f, "trapezoid_ln_f") * f ** (a - 1))
    h = np.log(f[1] / f[0])
    x = 0.5 * a * h
    assert got / exact == pytest.approx(x / np.tanh(x), rel=1e-12)
    assert got > exact


def test_trapezoid_in_f_is_exact_for_piecewise_linear():
    f = np.linspace(0.5, 7.0, 53)
    g = 3.0 * f + 2.0
    exact = 1.5 * (7.0**2 - 0.5**2) + 2.0 * 6.5
    assert np.sum(quadrature_weights(f, "trapezoid_f") * g) == pytest.approx(exact, rel=1e-14)


def _vehicle(tmp_path: Path, **grid) -> Path:
    if not (tmp_path / "vehicle").exists():
        shutil.copytree(ROOT / "configs" / "vehicle", tmp_path / "vehicle")
    d = yaml.safe_load((ROOT / "configs" / "vehicle_primary.yaml").read_text())
    d["optimisation"]["cost"] = [{**d["optimisation"]["cost"][0], **grid}]
    d["optimisation"].pop("pareto_points")
    path = tmp_path / f"v{len(list(tmp_path.glob('v*.yaml')))}.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return path


@pytest.mark.slow
def test_explicit_grid_file_and_linear_grid(tmp_path):
    design = {"k_y": 6.0e6, "c_s": 500.0}
    log_cost = lmopt.evaluate(_vehicle(tmp_path), "L1", design).cost
    grid = tmp_path / "grid.csv"
    np.savetxt(grid, np.geomspace(0.1, 20.0, 400), header="f_hz", comments="", delimiter=",")
    file_cost = lmopt.evaluate(_vehicle(tmp_path, grid={"file": str(grid)}), "L1", design).cost
    assert file_cost == pytest.approx(log_cost, rel=1e-12)
    # a fine linear grid, trapezoid in f: the same integral to the rules' error
    lin = _vehicle(tmp_path, grid="linear", n_frequencies=20000, quadrature="trapezoid_f")
    assert lmopt.evaluate(lin, "L1", design).cost == pytest.approx(log_cost, rel=2e-3)


def test_bad_grid_file_is_an_input_error(tmp_path):
    grid = tmp_path / "grid.csv"
    grid.write_text("f_hz\n1.0\n0.5\n")
    with pytest.raises(InputError, match="strictly increasing"):
        lmopt.evaluate(_vehicle(tmp_path, grid={"file": str(grid)}), "L1")
