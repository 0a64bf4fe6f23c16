"""Combination outputs w.x + r.xdot + g.u (rows from an export), checked by hand."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from twomass import C0, K0, M0, V1, B, D_hand, Y_hand

from lmopt.cli.main import main
from lmopt.config import load_config
from lmopt.dynamics.laplace import transfer
from lmopt.dynamics.location import from_v
from lmopt.dynamics.statespace import Output, assemble
from lmopt.io.network_files import network_catalogue
from lmopt.model.setup import prepare

ROOT = Path(__file__).resolve().parents[2]
W = np.array([1.0, -1.0])
R = np.array([0.01, 0.0])
G = np.array([0.5e-6, 0.0])


def test_combination_output_by_hand():
    net = network_catalogue([ROOT / "networks"])["L4"]
    out = Output("c", "combination", weights=W, rates=R, input_weights=G)
    s = 2j * np.pi * np.logspace(-1, 1.5, 60)
    H = transfer(M0, C0, K0, B, V1, net.admittance(s), s, [out])
    ss = assemble(M0, C0, K0, B, from_v(V1), net.rational(), [out]).frequency_response(s)
    for k, sk in enumerate(s):
        X = np.linalg.solve(D_hand(sk, Y_hand("L4", sk)), B)
        ref = (W + sk * R) @ X + G
        np.testing.assert_allclose(H[k, 0], ref, rtol=1e-12)
        np.testing.assert_allclose(ss[k, 0], ref, rtol=1e-9)
    # a subset of inputs: only the matching input weights are used
    H2 = transfer(M0, C0, K0, B[:, [1]], V1, net.admittance(s), s, [out], input_columns=[1])
    np.testing.assert_allclose(H2[:, 0, 0], H[:, 0, 1], rtol=1e-12)


def _config(tmp_path: Path) -> Path:
    shutil.copytree(ROOT / "configs" / "two_mass", tmp_path / "two_mass")
    d = dict(np.load(tmp_path / "two_mass" / "model.npz"))
    d.update(
        rows_x=np.vstack([W, 2 * W]),
        rows_v=np.vstack([R, R]),
        rows_u=np.vstack([G, G]),
        row_names=np.array(["c1", "c2"]),
    )
    np.savez(tmp_path / "two_mass" / "model.npz", **d)
    data = yaml.safe_load((ROOT / "configs" / "two_mass.yaml").read_text())
    data["outputs"].append(
        {
            "name": "c",
            "kind": "combination",
            "row": "c2",
            "row_names": "row_names",
            "rows": {"displacement": "rows_x", "velocity": "rows_v"},
        }
    )
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump(data))
    return cfg


def test_combination_rows_by_name_from_the_export(tmp_path):
    setup = prepare(load_config(_config(tmp_path)))
    out = next(o for o in setup.outputs if o.name == "c")
    np.testing.assert_array_equal(out.weights, 2 * W)
    np.testing.assert_array_equal(out.rates, R)
    assert out.input_weights is None


def test_combination_bad_row_is_input_error(tmp_path):
    cfg = _config(tmp_path)
    data = yaml.safe_load(cfg.read_text())
    data["outputs"][-1]["row"] = "c9"
    cfg.write_text(yaml.safe_dump(data))
    r = CliRunner().invoke(main, ["check", str(cfg)])
    assert r.exit_code == 2 and "unknown row 'c9'" in r.stderr
    data["outputs"][-1]["row"] = 5
    cfg.write_text(yaml.safe_dump(data))
    r = CliRunner().invoke(main, ["check", str(cfg)])
    assert r.exit_code == 2 and "row 5 does not exist" in r.stderr
    data["outputs"][-1]["rows"] = {"displacement": "nope"}
    cfg.write_text(yaml.safe_dump(data))
    r = CliRunner().invoke(main, ["check", str(cfg)])
    assert r.exit_code == 2 and "nope" in r.stderr and "Traceback" not in r.output


@pytest.mark.parametrize("kind", ["rates"])
def test_h2_of_combination_with_input_term_is_feedthrough_error(tmp_path, kind):
    cfg = _config(tmp_path)
    data = yaml.safe_load(cfg.read_text())
    data["outputs"][-1]["rows"]["input"] = "rows_u"
    data["optimisation"]["cost"] = {"type": "h2", "outputs": ["c"], "inputs": {"Fs1": 1.0}}
    cfg.write_text(yaml.safe_dump(data))
    r = CliRunner().invoke(main, ["optimise", str(cfg), "-o", str(tmp_path / "o")])
    assert r.exit_code == 2 and "feedthrough" in r.stderr
