"""Results files for the report tests: the real tool on the shipped configs, ``--quick``.

One session-scoped run each (about 10 s on two cores in all):

* ``two_mass``: ``configs/two_mass.yaml`` (H2 cost, six networks);
* ``vehicle``: ``configs/vehicle_primary.yaml`` (track_rms with Wd, three speeds,
  a constraint, T-gamma reported, curving);
* ``enum``: the two-mass model with three inline networks named like an
  enumeration (``E2-001``, ``E3-001``, ``E3-002``) and two cost terms, with a
  three-point Pareto sweep of ``E3-002``.
"""

from __future__ import annotations

import logging
import shutil
from pathlib import Path

import pytest
import support
import yaml

from lmopt.io.results import read_results

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"

_SPRING = {"type": "spring", "value": 2.55e5, "bounds": [1.0e4, 1.0e7]}
_DAMPER = {"type": "damper", "value": 5.2e4, "bounds": [1.0e2, 1.0e6]}
_INERTER = {"type": "inerter", "value": 6.67e3, "bounds": [1.0, 1.0e5]}
ENUM_NETWORKS = [
    {"name": "E2-001", "expression": "k_y || c_s", "elements": {"k_y": _SPRING, "c_s": _DAMPER}},
    {
        "name": "E3-001",
        "expression": "k_y || c_s || b_s",
        "elements": {"k_y": _SPRING, "c_s": _DAMPER, "b_s": _INERTER},
    },
    {
        "name": "E3-002",
        "expression": "k_y || (c_s -- b_s)",
        "elements": {"k_y": _SPRING, "c_s": _DAMPER, "b_s": _INERTER},
    },
]


def invoke(*args):
    """Run ``lmopt ARGS...`` in-process; the command's stderr log handler is removed after it
    (it would otherwise outlive the command and write later library logs to stderr)."""
    try:
        return support.invoke(*args)
    finally:
        logger = logging.getLogger("lmopt")
        for h in [h for h in logger.handlers if getattr(h, "_lmopt_cli", False)]:
            logger.removeHandler(h)
        logger.setLevel(logging.NOTSET)


def run_cli(*args):
    result = invoke(*args)
    assert result.exit_code == 0, result.output
    return result


def _enum_config(folder: Path) -> Path:
    shutil.copytree(CONFIGS / "two_mass", folder / "two_mass", dirs_exist_ok=True)
    data = yaml.safe_load((CONFIGS / "two_mass.yaml").read_text())
    data["name"] = "enum"
    data["networks"] = ENUM_NETWORKS
    data["baseline"] = {"network": "E2-001"}
    data["optimisation"]["cost"] = [
        {"type": "h2", "outputs": ["x1"], "inputs": {"Fs1": 1.0, "Fs2": 1.0}},
        {"type": "h2", "outputs": ["deflection"], "inputs": {"Fs1": 1.0, "Fs2": 1.0}},
    ]
    path = folder / "enum.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="session")
def runs(tmp_path_factory) -> dict[str, Path]:
    """Paths of the ``two_mass``, ``vehicle`` and ``enum`` results files."""
    out = tmp_path_factory.mktemp("report_runs")
    run_cli(
        "optimise",
        CONFIGS / "two_mass.yaml",
        CONFIGS / "vehicle_primary.yaml",
        "--quick",
        "-o",
        out,
    )
    enum = _enum_config(out)
    run_cli("optimise", enum, "--quick", "-o", out, "--pareto", "3", "--pareto-network", "E3-002")
    stems = {"two_mass": "two_mass", "vehicle": "vehicle_primary", "enum": "enum"}
    return {name: out / f"{stem}.h5" for name, stem in stems.items()}


@pytest.fixture(scope="session")
def results(runs):
    """The three results files, read."""
    return {name: read_results(path) for name, path in runs.items()}


@pytest.fixture(scope="session")
def report_html(runs, tmp_path_factory) -> Path:
    """``lmopt report`` of all three files (one run per session)."""
    path = tmp_path_factory.mktemp("report_html") / "report.html"
    run_cli("report", runs["two_mass"], runs["vehicle"], runs["enum"], "-o", path)
    return path
