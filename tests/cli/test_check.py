"""Error paths of ``lmopt check CONFIG`` and ``lmopt networks``, through the command line.

Every bad input must give one paragraph on stderr naming the file, the key and what was
expected, exit status 2, and no traceback. The good runs check the summary against an
independent hand-built state matrix of the two-mass system (Lewis et al. 2018, Table 1).
The configuration's own error paths are in ``tests/config/test_load.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from configcases import (
    CONFIG,
    C,
    K,
    assert_input_error,
    base_config,
    check,
    run,
    write_csv,
    write_network,
)

# ---------------------------------------------------------------------------------------------
# matrices
# ---------------------------------------------------------------------------------------------


def test_wrong_matrix_shape(tmp_path):
    cfg = base_config(tmp_path)
    write_csv(tmp_path / "K.csv", np.eye(3) * 1e6)
    cfg["model"]["K"] = {"file": "K.csv"}
    assert_input_error(
        check(tmp_path, cfg), "K.csv", "model.K", "3 x 3", "2 x 2", "expected all of M, C and K"
    )


def test_non_square_matrix(tmp_path):
    cfg = base_config(tmp_path)
    write_csv(tmp_path / "C.csv", [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    cfg["model"]["C"] = {"file": "C.csv"}
    assert_input_error(check(tmp_path, cfg), "C.csv", "model.C", "expected a square matrix")


def test_b_wrong_number_of_rows(tmp_path):
    cfg = base_config(tmp_path)
    write_csv(tmp_path / "B.csv", [[1, 0], [0, 1], [1, 1]])
    cfg["model"]["B"] = {"file": "B.csv"}
    assert_input_error(check(tmp_path, cfg), "B.csv", "model.B", "3 rows", "expected B to be 2 x")


def test_v_wrong_number_of_rows(tmp_path):
    cfg = base_config(tmp_path)
    write_csv(tmp_path / "V.csv", [[1], [-1], [0]])
    cfg["location"] = {"V": {"file": "V.csv"}}
    assert_input_error(check(tmp_path, cfg), "V.csv", "location.V", "3 rows", "expected n x m")


def test_nan_in_matrix(tmp_path):
    cfg = base_config(tmp_path)
    write_csv(tmp_path / "K.csv", [[1.7e6, "nan"], [-9e5, 1.58e6]])
    cfg["model"]["K"] = {"file": "K.csv"}
    assert_input_error(
        check(tmp_path, cfg), "K.csv", "model.K", "NaN at row 1, column 2", "expected finite"
    )


def test_inf_in_matrix(tmp_path):
    cfg = base_config(tmp_path)
    write_csv(tmp_path / "C.csv", [[6.3e4, -6.3e4], [-6.3e4, "inf"]])
    cfg["model"]["C"] = {"file": "C.csv"}
    assert_input_error(
        check(tmp_path, cfg), "C.csv", "model.C", "inf at row 2, column 2", "expected finite"
    )


def test_inf_in_location(tmp_path):
    cfg = base_config(tmp_path)
    write_csv(tmp_path / "V.csv", [[1.0], ["-inf"]])
    cfg["location"] = {"V": {"file": "V.csv"}}
    assert_input_error(
        check(tmp_path, cfg), "V.csv", "location.V", "at row 2, column 1", "expected finite"
    )


def test_non_numeric_csv(tmp_path):
    cfg = base_config(tmp_path)
    write_csv(tmp_path / "K.csv", [[1.7e6, "abc"], [-9e5, 1.58e6]])
    cfg["model"]["K"] = {"file": "K.csv"}
    assert_input_error(
        check(tmp_path, cfg), "K.csv", "model.K", "line 1", "not a number", "matrix expected"
    )


def test_singular_mass_matrix(tmp_path):
    cfg = base_config(tmp_path)
    write_csv(tmp_path / "M.csv", [[1250.0, 0.0], [0.0, 0.0]])
    cfg["model"]["M"] = {"file": "M.csv"}
    assert_input_error(
        check(tmp_path, cfg),
        "M.csv",
        "model.M",
        "singular",
        "DOF 2 ('mass2') has an all-zero row",
        "expected every DOF to carry mass",
    )


# ---------------------------------------------------------------------------------------------
# location
# ---------------------------------------------------------------------------------------------


def _lm_config(tmp_path: Path, lm) -> dict:
    cfg = base_config(tmp_path)
    write_csv(tmp_path / "Lm.csv", lm)
    cfg["location"] = {"Lm": {"file": "Lm.csv"}}
    cfg["outputs"] = cfg["outputs"][:1]  # no device outputs with a decomposed Lm
    return cfg


def test_indefinite_lm(tmp_path):
    cfg = _lm_config(tmp_path, [[1, 2], [2, 1]])
    msg = assert_input_error(
        check(tmp_path, cfg), "Lm.csv", "location.Lm", "indefinite", "positive semi-definite"
    )
    assert "eigenvalue -1" in msg, msg


def test_non_symmetric_lm(tmp_path):
    cfg = _lm_config(tmp_path, [[1, -1], [-0.5, 1]])
    assert_input_error(check(tmp_path, cfg), "Lm.csv", "location.Lm", "not symmetric")


def test_good_lm_location(tmp_path):
    cfg = _lm_config(tmp_path, [[1, -1], [-1, 1]])
    result = check(tmp_path, cfg)
    assert result.exit_code == 0, result.output + result.stderr
    assert "r = 1 devices (eig)" in result.stdout


def test_location_needs_exactly_one_kind(tmp_path):
    cfg = base_config(tmp_path)
    cfg["location"] = {"V": "V", "Lm": "V"}
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "location", "give exactly one of")


def test_location_devices_unknown_dof(tmp_path):
    cfg = base_config(tmp_path)
    cfg["location"] = {"devices": [{"name": "bush", "dofs": {"mass1": 1.0, "mas2": -1.0}}]}
    cfg["outputs"] = cfg["outputs"][:1]
    assert_input_error(
        check(tmp_path, cfg), "cfg.yaml", "location.devices", "unknown DOF 'mas2'", "mass2"
    )


# ---------------------------------------------------------------------------------------------
# not input errors
# ---------------------------------------------------------------------------------------------


def test_unstable_baseline_is_reported_not_rejected(tmp_path):
    cfg = base_config(tmp_path)
    write_csv(tmp_path / "C.csv", -1.0e6 * np.eye(2))
    cfg["model"]["C"] = {"file": "C.csv"}
    result = check(tmp_path, cfg)
    assert "Traceback" not in result.output + result.stderr
    assert result.exit_code == 0, result.output + result.stderr
    assert "stable: NO" in result.stdout
    summary = json.loads(run("check", tmp_path / "cfg.yaml", "--json").stdout)
    assert summary["baseline"]["stable"] is False


# ---------------------------------------------------------------------------------------------
# good runs
# ---------------------------------------------------------------------------------------------


def _two_mass_state_matrix() -> np.ndarray:
    """The 4x4 state matrix of the two-mass system with the L1 device, from Table 1."""
    m1, m2 = 1250.0, 3000.0
    k1, k2, k3, c1 = 8.0e5, 9.0e5, 6.8e5, 6.3e4
    ky, cs = 2.55e5, 5.2e4  # device: k_y || c_s between the masses
    M = np.diag([m1, m2])
    kb, cb = k2 + ky, c1 + cs  # everything between the masses
    K = np.array([[k1 + kb, -kb], [-kb, k3 + kb]])
    C = np.array([[cb, -cb], [-cb, cb]])
    Minv = np.linalg.inv(M)
    return np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, -Minv @ C]])


def _sorted(p) -> np.ndarray:
    p = np.asarray(p, dtype=complex)
    return p[np.lexsort((p.imag, np.round(p.real, 6)))]


def test_check_good_config():
    result = run("check", CONFIG)
    assert result.exit_code == 0, result.output + result.stderr
    out = result.stdout
    assert "Traceback" not in out and result.stderr == ""
    assert "n = 2 DOFs" in out
    assert "r = 1 devices" in out
    states = {"L1": 0, "L2": 0, "L3": 1, "L4": 2, "L5": 2, "L6": 2}
    lines = out.splitlines()
    for name, count in states.items():
        line = next(ln for ln in lines if ln.strip().startswith(name + " "))
        assert f"states/device {count}," in line, line
    assert "stable: yes" in out


def test_check_good_config_json():
    result = run("check", CONFIG, "--json")
    assert result.exit_code == 0, result.output + result.stderr
    summary = json.loads(result.stdout)
    assert summary["n_dofs"] == 2 and summary["r_devices"] == 1
    per_device = {n["name"]: n["states_per_device"] for n in summary["networks"]}
    assert per_device == {"L1": 0, "L2": 0, "L3": 1, "L4": 2, "L5": 2, "L6": 2}
    base = summary["baseline"]
    assert base["network"] == "L1" and base["stable"] is True
    poles = np.array([complex(p["re"], p["im"]) for p in base["poles"]])
    expected = np.linalg.eigvals(_two_mass_state_matrix())
    assert poles.size == expected.size == 4
    np.testing.assert_allclose(_sorted(poles), _sorted(expected), rtol=1e-8, atol=1e-8)


# ---------------------------------------------------------------------------------------------
# lmopt networks
# ---------------------------------------------------------------------------------------------


def test_networks_lists_shipped():
    result = run("networks")
    assert result.exit_code == 0, result.output + result.stderr
    expressions = {
        "L1": "k_y || c_s",
        "L2": "k_y || c_s || b_s",
        "L3": "k_y || (c_s -- b_s)",
        "L4": "k_y || (k_s -- (c_s || b_s))",
        "L5": "k_y || (c_s -- (k_s || b_s))",
        "L6": "k_y || b_s2 || (c_s -- (k_s || b_s))",
    }
    for name, expr in expressions.items():
        assert f"{name}: {expr}\n" in result.stdout, name


def test_networks_extra_path(tmp_path):
    write_network(tmp_path, "N1", {"expression": "k || c", "elements": {"k": K, "c": C}})
    result = run("networks", "--path", tmp_path / "networks")
    assert result.exit_code == 0, result.output + result.stderr
    assert "N1: k || c\n" in result.stdout and "L1: k_y || c_s\n" in result.stdout


def test_networks_missing_path(tmp_path):
    missing = tmp_path / "missing_dir"
    assert_input_error(run("networks", "--path", missing), missing, "--path", "not a folder")


def test_networks_bad_file_in_path(tmp_path):
    write_network(tmp_path, "N1", {"expression": "k || (c", "elements": {"k": K, "c": C}})
    result = run("networks", "--path", tmp_path / "networks")
    assert_input_error(result, "N1.yaml", "expression", "unbalanced parentheses")
