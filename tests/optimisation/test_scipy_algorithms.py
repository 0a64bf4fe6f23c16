"""The ``scipy.*`` algorithms, end to end, against an independent Lyapunov H2 optimum.

Two-mass system of Lewis et al. (2018) with network L1 (``k_y || c_s``) between the
masses; cost: RMS displacement of mass 1 under unit white-noise forces on both masses.
The reference is computed here from the exported matrices alone: state matrices built by
hand, the H2 norm from a Lyapunov equation, the optimum from a dense log grid refined by
a bounded scalar search. In this system less coupling lowers x1's RMS: the optimum is at
the lower bounds of both elements (a finding, checked by the grid).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sl
import yaml
from support import ROOT, invoke

MODEL = ROOT / "configs" / "two_mass" / "model.npz"
BOUNDS = {"k_y": (1.0e4, 1.0e7), "c_s": (1.0e2, 1.0e6)}  # networks/L1.yaml


def h2_x1(k: float, c: float) -> float:
    """RMS of x1 (m) for unit two-sided intensities on Fs1, Fs2 (N^2 s)."""
    d = np.load(MODEL)
    M, C, K, B, V = d["M0"], d["C0"], d["K0"], d["B"], d["V"]
    Lm = V @ V.T
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ (K + k * Lm), -Mi @ (C + c * Lm)]])
    Bs = np.vstack([np.zeros((2, 2)), Mi @ B])
    P = sl.solve_continuous_lyapunov(A, -Bs @ Bs.T)
    return float(np.sqrt(P[0, 0]))


@pytest.fixture(scope="module")
def reference() -> float:
    ks = np.geomspace(*BOUNDS["k_y"], 25)
    cs = np.geomspace(*BOUNDS["c_s"], 25)
    grid = np.array([[h2_x1(k, c) for c in cs] for k in ks])
    i, j = np.unravel_index(int(np.argmin(grid)), grid.shape)
    assert (i, j) == (0, 0)  # both at the lower bounds
    return h2_x1(BOUNDS["k_y"][0], BOUNDS["c_s"][0])


def test_reference_matches_lmopt_baseline(tmp_path: Path) -> None:
    """The hand-built H2 agrees with lmopt's baseline cost (L1 at its defaults)."""
    result = _run(tmp_path, "scipy.differential_evolution", "none")
    base = result["baseline_cost"]
    assert base == pytest.approx(h2_x1(2.55e5, 5.2e4), rel=1e-9)


def _run(tmp_path: Path, glob: str, local: str) -> dict:
    shutil.copy(MODEL, tmp_path / "model.npz")
    cfg = {
        "name": "scipy",
        "model": {
            "file": "model.npz",
            "M": "M0",
            "C": "C0",
            "K": "K0",
            "B": "B",
            "dof_names": "dof_names",
            "input_names": "input_names",
        },
        "location": {"V": "V"},
        "networks": ["L1"],
        "outputs": [{"name": "x1", "kind": "displacement", "dofs": {"mass1": 1.0}}],
        "baseline": {"network": "L1"},
        "optimisation": {
            "seed": 3,
            "cost": {"type": "h2", "outputs": ["x1"], "inputs": {"Fs1": 1.0, "Fs2": 1.0}},
            "global": {"algorithm": glob, "max_evaluations": 400, "max_time_s": 30},
            "local": {"algorithm": local, "max_evaluations": 300, "max_time_s": 30},
        },
    }
    path = tmp_path / "scipy.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    result = invoke("optimise", path, "-o", tmp_path / "out", "-j", "1", "--json", "--overwrite")
    assert result.exit_code == 0, result.stderr
    (net,) = json.loads(result.stdout)["runs"][0]["networks"]
    return net


@pytest.mark.parametrize(
    "glob, local",
    [
        ("scipy.differential_evolution", "none"),
        ("none", "scipy.minimize.Nelder-Mead"),
        ("none", "scipy.minimize.Powell"),
        ("none", "scipy.minimize.L-BFGS-B"),
        ("scipy.differential_evolution", "scipy.minimize.Powell"),
    ],
)
def test_scipy_algorithms_reach_the_optimum(
    tmp_path: Path, reference: float, glob: str, local: str
) -> None:
    net = _run(tmp_path, glob, local)
    assert net["status"] in ("converged", "budget")
    assert net["cost"] >= reference * (1 - 1e-9)  # nothing beats the true optimum
    assert net["cost"] == pytest.approx(reference, rel=2e-3), net
    assert net["cost"] == pytest.approx(h2_x1(net["values"]["k_y"], net["values"]["c_s"]), rel=1e-9)
    assert net["values"]["k_y"] == pytest.approx(BOUNDS["k_y"][0], rel=0.1)


def test_differential_evolution_seed_argument() -> None:
    """``rng`` on SciPy >= 1.15, ``seed`` before: the name the installed SciPy takes."""
    import inspect

    from scipy import optimize

    from lmopt.optimisation.algorithms import _de_seed

    (name,) = _de_seed(5)
    assert name in inspect.signature(optimize.differential_evolution).parameters
