"""Pieces shared by the benchmark scripts (run as ``python benchmarks/<script>.py``)."""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

RANGES = {"k_y": (6.6, 7.2), "k_s": (6.0, 8.0), "c_s": (3.0, 5.0), "b_s": (1.0, 3.3)}
RANGES["b_s2"] = RANGES["b_s"]
"""log10 ranges of the random candidates' element values (N/m, Ns/m, kg)."""


def trapezoid_weights(x: np.ndarray) -> np.ndarray:
    """Weights w with ``sum w g(x) = trapezoid integral of g`` on the grid x (kept apart from
    :func:`lmopt.optimisation.costs.log_trapezoid_weights`, the rule in ln f, as an independent
    check)."""
    w = np.zeros_like(x)
    dx = np.diff(x)
    w[1:] += 0.5 * dx
    w[:-1] += 0.5 * dx
    return w


def set_blas_threads(k: int) -> None:
    """Re-run this script with ``k`` BLAS threads unless the environment already says so."""
    if k <= 0 or os.environ.get("OPENBLAS_NUM_THREADS") == str(k):
        return
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(k)
    os.execv(sys.executable, [sys.executable, *sys.argv])


def random_candidates(nets: dict, count: int, seed: int) -> list[tuple[object, dict]]:
    """``count`` (network, values) pairs cycling L1..L6, values drawn log-uniform in RANGES."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        net = nets[f"L{1 + k % 6}"]
        out.append((net, {e.name: 10 ** rng.uniform(*RANGES[e.name]) for e in net.elements}))
    return out


def time_optimise(config: str, jobs: int, repeat: int):
    """Wall times (s) of ``repeat`` runs of ``lmopt optimise <config> -j <jobs>`` and the
    results file of the last one (read with :func:`lmopt.io.results.read_results`)."""
    from lmopt.io.results import read_results

    walls, res = [], None
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [sys.executable, "-m", "lmopt.cli", "optimise", str(ROOT / config), "-o", tmp,
                   "-j", str(jobs)]  # fmt: skip
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            walls.append(time.perf_counter() - t0)
            res = read_results(Path(tmp) / (Path(config).stem + ".h5"))
    med = statistics.median(walls)
    return walls, med, res
