"""``lmopt check`` is the dry run of ``lmopt optimise``: same verdict on every config.

A set of configurations, good and bad; for each, check and optimise (``--quick``) must
both pass or both fail with exit status 2. The baseline cost check prints is the one
:func:`lmopt.evaluate` returns, and Y(s) is shown at the configuration's fixed values.
"""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from support import cli_runner

import lmopt
from lmopt.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "two_mass.yaml"
MODEL = ROOT / "configs" / "two_mass" / "model.npz"


@pytest.fixture(autouse=True)
def _restore_lmopt_logger():
    """The in-process CLI routes the ``lmopt`` logger to stderr; undo it after each test."""
    logger = logging.getLogger("lmopt")
    handlers, level = list(logger.handlers), logger.level
    yield
    logger.handlers[:] = handlers
    logger.setLevel(level)


def run(*args):
    return cli_runner().invoke(main, [str(a) for a in args])


def _fixed_missing_element(d):
    d["optimisation"]["per_network"] = {"L1": {"fixed": {"b_s": 10.0}}}


def _bounds_missing_element(d):
    d["optimisation"]["per_network"] = {"L3": {"bounds": {"k_s": [1.0, 2.0]}}}


def _h2_feedthrough(d):
    d["optimisation"]["cost"]["outputs"] = ["a1"]


def _h2_feedthrough_constraint(d):
    d["optimisation"]["constraints"] = [
        {"type": "h2", "outputs": ["a1"], "inputs": {"Fs1": 1.0}, "max": 1.0}
    ]


def _report_feedthrough(d):
    d["optimisation"]["report"] = [{"type": "h2", "outputs": ["a1"], "inputs": {"Fs1": 1.0}}]


def _fixed_k_y(d):
    d["optimisation"]["fixed"] = {"k_y": 3.0e5}


def _unstable_baseline(tmp_path):
    model = dict(np.load(MODEL))
    model["C0"] = -model["C0"]
    np.savez(tmp_path / "two_mass" / "model.npz", **model)


CASES = {
    "shipped": (None, True),
    "fixed value given": (_fixed_k_y, True),
    "per_network.fixed names a missing element": (_fixed_missing_element, False),
    "per_network.bounds names a missing element": (_bounds_missing_element, False),
    "h2 cost with a feedthrough": (_h2_feedthrough, False),
    "h2 constraint with a feedthrough": (_h2_feedthrough_constraint, False),
    "h2 report with a feedthrough": (_report_feedthrough, False),
    "unstable baseline": ("model", False),
}


def _config(tmp_path: Path, edit) -> Path:
    (tmp_path / "two_mass").mkdir(parents=True)
    shutil.copy(MODEL, tmp_path / "two_mass" / "model.npz")
    data = yaml.safe_load(CONFIG.read_text())
    data["networks"] = ["L1", "L3"]
    data["optimisation"]["global"] = {"algorithm": "GN_DIRECT_L", "max_evaluations": 20}
    data["optimisation"]["local"] = {"algorithm": "LN_BOBYQA", "max_evaluations": 20}
    if edit == "model":
        _unstable_baseline(tmp_path)
    elif edit is not None:
        edit(data)
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.parametrize("case", list(CASES))
def test_check_and_optimise_agree(tmp_path, case):
    edit, good = CASES[case]
    cfg = _config(tmp_path, edit)
    rc = run("check", cfg)
    ro = run("optimise", cfg, "-o", tmp_path / "out", "-j", "1", "--quick")
    assert (rc.exit_code == 0) == (ro.exit_code == 0), (case, rc.output, ro.output)
    assert rc.exit_code == (0 if good else 2), rc.output
    if not good:
        assert ro.exit_code == 2
        assert "Traceback" not in rc.output


def test_check_prints_the_baseline_cost_as_optimise_evaluates_it(tmp_path):
    cfg = _config(tmp_path, _fixed_k_y)
    r = run("check", cfg, "--json")
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)
    b = summary["baseline"]
    ev = lmopt.evaluate(cfg, b["network"], b["values"])
    assert b["cost"] == pytest.approx(ev.cost, rel=1e-12)
    assert b["cost_terms"] == pytest.approx(ev.terms, rel=1e-12)
    # the baseline cost is the one the results file records as baseline_cost
    run("optimise", cfg, "-o", tmp_path / "out", "-j", "1", "--quick")
    stored = lmopt.read_results(tmp_path / "out" / "two_mass.h5")
    assert stored.networks["L3"].baseline_cost == pytest.approx(b["cost"], rel=1e-12)
    # Y(s) with the config's fixed k_y = 3e5, not the network file's 2.55e5
    l3 = next(n for n in summary["networks"] if n["name"] == "L3")
    assert l3["values"]["k_y"] == 3.0e5 and "k_y" not in l3["free"]
    assert l3["static_stiffness_N_per_m"] == pytest.approx(3.0e5, rel=1e-12)
    assert "3e+05" in l3["admittance"]
    text = run("check", cfg).output
    assert "k_y=3e+05 (fixed)" in text
    assert f"{b['cost']:.6g}" in text
