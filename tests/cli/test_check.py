"""Error paths of ``lmopt check CONFIG`` and ``lmopt networks``, through the command line.

Every bad input must give one paragraph on stderr naming the file, the key and what was
expected, exit status 2, and no traceback. The good runs check the summary against an
independent hand-built state matrix of the two-mass system (Lewis et al. 2018, Table 1).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from support import cli_runner

from lmopt.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "two_mass.yaml"
MODEL = ROOT / "configs" / "two_mass" / "model.npz"


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------


def run(*args: str):
    return cli_runner().invoke(main, [str(a) for a in args])


def base_config(tmp_path: Path) -> dict:
    """A valid two-mass configuration in ``tmp_path`` (model copied next to it)."""
    shutil.copy(MODEL, tmp_path / "model.npz")
    return {
        "name": "test",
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
        "networks": ["L1", "L3"],
        "outputs": [
            {"name": "x1", "kind": "displacement", "dofs": {"mass1": 1.0}},
            {"name": "force", "kind": "device_force", "device": 1},
        ],
        "baseline": {"network": "L1"},
    }


def write_config(tmp_path: Path, cfg: dict, name: str = "cfg.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(cfg, sort_keys=False), encoding="utf-8")
    return path


def write_csv(path: Path, rows) -> Path:
    path.write_text("\n".join(",".join(str(v) for v in row) for row in rows) + "\n")
    return path


def write_network(tmp_path: Path, name: str, body: dict) -> Path:
    folder = tmp_path / "networks"
    folder.mkdir(exist_ok=True)
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"name": name, **body}, sort_keys=False), encoding="utf-8")
    return path


def check(tmp_path: Path, cfg: dict):
    return run("check", write_config(tmp_path, cfg))


def assert_input_error(result, file: str | Path, key: str | None, *phrases: str) -> str:
    """Exit 2 with one paragraph on stderr naming ``file``, ``key`` and each phrase."""
    stderr = result.stderr
    everything = result.output + stderr
    assert "Traceback" not in everything
    assert result.exit_code == 2, (result.exit_code, everything, result.exception)
    assert result.stdout == ""
    assert stderr.startswith("lmopt: error: "), stderr
    assert stderr.endswith("\n") and "\n" not in stderr[:-1], repr(stderr)
    assert "\r" not in stderr
    assert Path(file).name in stderr, (file, stderr)
    if key is not None:
        assert key in stderr, (key, stderr)
    for phrase in phrases:
        assert phrase.lower() in stderr.lower(), (phrase, stderr)
    return stderr


# ---------------------------------------------------------------------------------------------
# the configuration file itself
# ---------------------------------------------------------------------------------------------


def test_malformed_yaml_unclosed_bracket(tmp_path):
    path = tmp_path / "cfg.yaml"
    path.write_text("name: x\nmodel: {file: model.npz, M: M0\nlocation: {V: V}\nnetworks: [L1]\n")
    msg = assert_input_error(run("check", path), path, None, "malformed YAML", "line ")
    assert "line 2" in msg or "line 3" in msg, msg


def test_malformed_yaml_bad_indentation(tmp_path):
    path = tmp_path / "cfg.yaml"
    path.write_text("model:\n  file: model.npz\n   M: M0\nnetworks: [L1]\n")
    msg = assert_input_error(run("check", path), path, None, "malformed YAML", "line 3")
    assert "column" in msg


def test_config_file_missing(tmp_path):
    path = tmp_path / "nope.yaml"
    assert_input_error(run("check", path), path, None, "configuration file not found")


def test_config_not_a_mapping(tmp_path):
    path = tmp_path / "cfg.yaml"
    path.write_text("- just\n- a list\n")
    assert_input_error(run("check", path), path, None, "expected a mapping")


def test_model_file_missing(tmp_path):
    cfg = base_config(tmp_path)
    cfg["model"]["file"] = "missing.npz"
    assert_input_error(check(tmp_path, cfg), "missing.npz", "model.M", "does not exist")


def test_model_variable_missing(tmp_path):
    cfg = base_config(tmp_path)
    cfg["model"]["K"] = "K_0"
    assert_input_error(
        check(tmp_path, cfg), "model.npz", "model.K", "'K_0' not found", "did you mean 'K0'"
    )


def test_unknown_top_level_key(tmp_path):
    cfg = base_config(tmp_path)
    cfg["outptus"] = cfg.pop("outputs")
    assert_input_error(
        check(tmp_path, cfg), "cfg.yaml", "outptus", "unknown key", "did you mean 'outputs'"
    )


def test_unknown_nested_key(tmp_path):
    cfg = base_config(tmp_path)
    cfg["outputs"][0]["dofz"] = cfg["outputs"][0].pop("dofs")
    assert_input_error(
        check(tmp_path, cfg), "cfg.yaml", "outputs[0].dofz", "unknown key", "did you mean 'dofs'"
    )


def test_missing_required_key(tmp_path):
    cfg = base_config(tmp_path)
    del cfg["location"]
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "location", "missing required key")


def test_config_is_a_folder(tmp_path):
    folder = tmp_path / "cfg.yaml"
    folder.mkdir()
    assert_input_error(run("check", folder), folder, None, "folder", "expected a configuration")


def test_network_paths_missing_folder(tmp_path):
    cfg = base_config(tmp_path)
    cfg["network_paths"] = ["no_such_dir"]
    assert_input_error(
        check(tmp_path, cfg), "cfg.yaml", "network_paths[0]", "no_such_dir", "expected a folder"
    )


def test_network_paths_not_a_list(tmp_path):
    cfg = base_config(tmp_path)
    cfg["network_paths"] = 5
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "network_paths", "expected a list")


@pytest.mark.parametrize(
    ("section", "key", "expected"),
    [
        ("baseline", "baseline.values", "{element_name: value}"),
        ("devices", "location.devices[0].dofs", "{dof_name: coefficient}"),
        ("fixed", "optimisation.fixed", "a list of element names"),
        ("bounds", "optimisation.bounds", "{element_name: [lower, upper]}"),
    ],
)
def test_name_mapping_given_as_number(tmp_path, section, key, expected):
    cfg = base_config(tmp_path)
    if section == "baseline":
        cfg["baseline"] = {"network": "L1", "values": 5}
    elif section == "devices":
        cfg["location"] = {"devices": [{"name": "bush", "dofs": 5}]}
    else:
        cost = {"type": "h2", "outputs": ["x1"], "inputs": {"Fs1": 1.0}}
        cfg["optimisation"] = {"cost": cost, section: 5}
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", key, f"expected {expected}", "got 5")


def test_dof_names_list_wrong_length(tmp_path):
    cfg = base_config(tmp_path)
    cfg["model"]["dof_names"] = ["a", "b", "c"]
    assert_input_error(
        check(tmp_path, cfg), "cfg.yaml", "model.dof_names", "3 DOF names", "expected exactly one"
    )


def test_numeric_field_given_as_string(tmp_path):
    cfg = base_config(tmp_path)
    cfg["stability"] = {"min_decay_rate": "fast"}
    assert_input_error(
        check(tmp_path, cfg), "cfg.yaml", "stability.min_decay_rate", "expected a number", "fast"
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
# networks
# ---------------------------------------------------------------------------------------------


def test_network_name_not_found(tmp_path):
    cfg = base_config(tmp_path)
    cfg["networks"] = ["L1", "l4"]
    assert_input_error(
        check(tmp_path, cfg), "cfg.yaml", "networks[1]", "no network named 'l4'", "nearest: L4"
    )
    cfg["networks"] = ["L1", "L7"]
    assert_input_error(
        check(tmp_path, cfg), "cfg.yaml", "networks[1]", "expected one of L1, L2, L3, L4, L5, L6"
    )


def _net_config(tmp_path: Path, expression: str, elements: dict) -> dict:
    write_network(tmp_path, "N1", {"expression": expression, "elements": elements})
    cfg = base_config(tmp_path)
    cfg["networks"] = ["L1", "N1"]
    return cfg


K = {"type": "spring", "value": 1.0e5}
C = {"type": "damper", "value": 1.0e4}
B = {"type": "inerter", "value": 1.0e2}


def test_network_found_in_config_folder(tmp_path):
    cfg = _net_config(tmp_path, "k || (c -- b)", {"k": K, "c": C, "b": B})
    result = check(tmp_path, cfg)
    assert result.exit_code == 0, result.output + result.stderr
    assert "N1" in result.stdout


def test_network_unknown_element(tmp_path):
    cfg = _net_config(tmp_path, "k || c || b", {"k": K, "c": C})
    assert_input_error(
        check(tmp_path, cfg), "N1.yaml", "elements.b", "not declared under 'elements'"
    )


def test_network_unbalanced_parentheses(tmp_path):
    cfg = _net_config(tmp_path, "k || (c -- b", {"k": K, "c": C, "b": B})
    assert_input_error(
        check(tmp_path, cfg), "N1.yaml", "expression", "unbalanced parentheses", "column 6"
    )


def test_network_extra_closing_parenthesis(tmp_path):
    cfg = _net_config(tmp_path, "k || c -- b)", {"k": K, "c": C, "b": B})
    assert_input_error(check(tmp_path, cfg), "N1.yaml", "expression", "mixed")
    cfg = _net_config(tmp_path, "k || c)", {"k": K, "c": C})
    assert_input_error(check(tmp_path, cfg), "N1.yaml", "expression", "unbalanced parentheses")


def test_network_unknown_character(tmp_path):
    cfg = _net_config(tmp_path, "k || c & b", {"k": K, "c": C, "b": B})
    assert_input_error(
        check(tmp_path, cfg), "N1.yaml", "expression", "unexpected character '&'", "use element"
    )


def test_network_mixed_operators(tmp_path):
    cfg = _net_config(tmp_path, "k || c -- b", {"k": K, "c": C, "b": B})
    assert_input_error(check(tmp_path, cfg), "N1.yaml", "expression", "mixed", "add parentheses")


def test_network_empty_expression(tmp_path):
    cfg = _net_config(tmp_path, "   ", {"k": K})
    assert_input_error(check(tmp_path, cfg), "N1.yaml", "expression", "empty")


def test_network_empty_bounds(tmp_path):
    spring = {"type": "spring", "value": 1.0e5, "bounds": [1.0e6, 1.0e4]}
    cfg = _net_config(tmp_path, "k || c", {"k": spring, "c": C})
    assert_input_error(
        check(tmp_path, cfg), "N1.yaml", "elements.k.bounds", "empty", "need lower < upper"
    )


def test_network_negative_value(tmp_path):
    cfg = _net_config(tmp_path, "k || c", {"k": K, "c": {"type": "damper", "value": -5.0}})
    assert_input_error(
        check(tmp_path, cfg), "N1.yaml", "elements.c.value", "expected a positive", "-5"
    )


def test_network_negative_bound(tmp_path):
    spring = {"type": "spring", "value": 1.0e5, "bounds": [-1.0, 1.0e6]}
    cfg = _net_config(tmp_path, "k || c", {"k": spring, "c": C})
    assert_input_error(
        check(tmp_path, cfg), "N1.yaml", "elements.k.bounds", "expected a positive", "-1"
    )


def test_network_unknown_type(tmp_path):
    cfg = _net_config(tmp_path, "k || c", {"k": K, "c": {"type": "dampr", "value": 1.0}})
    assert_input_error(
        check(tmp_path, cfg), "N1.yaml", "elements.c.type", "not one of spring, damper, inerter"
    )


def test_network_malformed_yaml(tmp_path):
    folder = tmp_path / "networks"
    folder.mkdir()
    (folder / "N1.yaml").write_text("name: N1\nexpression: [k || c\n")
    cfg = base_config(tmp_path)
    assert_input_error(check(tmp_path, cfg), "N1.yaml", None, "malformed YAML", "line")


def test_network_not_a_mapping(tmp_path):
    folder = tmp_path / "networks"
    folder.mkdir()
    (folder / "N1.yaml").write_text("- k\n- c\n")
    cfg = base_config(tmp_path)
    assert_input_error(check(tmp_path, cfg), "N1.yaml", None, "must be a mapping")


def test_network_unknown_key(tmp_path):
    write_network(tmp_path, "N1", {"expresion": "k || c", "elements": {"k": K, "c": C}})
    cfg = base_config(tmp_path)
    assert_input_error(
        check(tmp_path, cfg), "N1.yaml", "expresion", "unknown key", "did you mean 'expression'"
    )


def test_inline_network_error_names_its_key(tmp_path):
    cfg = base_config(tmp_path)
    cfg["networks"] = ["L1", {"name": "X", "expression": "k || c", "elements": {"k": K}}]
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "networks[1].elements.c", "not declared")


def test_network_file_missing(tmp_path):
    cfg = base_config(tmp_path)
    cfg["networks"] = ["L1", "nets/missing.yaml"]
    assert_input_error(
        check(tmp_path, cfg), "missing.yaml", "networks[1]", "network file not found"
    )


def test_non_passive_admittance(tmp_path):
    pytest.importorskip("lmopt.devices.passivity")
    write_network(tmp_path, "P1", {"admittance": {"num": [1, -1], "den": [1, 1]}})
    cfg = base_config(tmp_path)
    cfg["networks"] = ["L1", "P1"]
    assert_input_error(check(tmp_path, cfg), "P1.yaml", "admittance", "not positive-real")


# ---------------------------------------------------------------------------------------------
# outputs, inputs, baseline
# ---------------------------------------------------------------------------------------------


def test_output_unknown_dof(tmp_path):
    cfg = base_config(tmp_path)
    cfg["outputs"][0]["dofs"] = {"mass3": 1.0}
    assert_input_error(
        check(tmp_path, cfg),
        "cfg.yaml",
        "outputs[0].dofs.mass3",
        "unknown DOF 'mass3'",
        "mass1",
        "expected",
    )


def test_output_unknown_device_name(tmp_path):
    cfg = base_config(tmp_path)
    cfg["outputs"][1]["device"] = "devise1"
    assert_input_error(
        check(tmp_path, cfg),
        "cfg.yaml",
        "outputs[1].device",
        "unknown device 'devise1'",
        "device1",
    )


def test_output_device_index_out_of_range(tmp_path):
    cfg = base_config(tmp_path)
    cfg["outputs"][1]["device"] = 3
    assert_input_error(
        check(tmp_path, cfg), "cfg.yaml", "outputs[1].device", "device 3", "expected"
    )


def test_device_output_with_decomposed_lm(tmp_path):
    cfg = base_config(tmp_path)
    write_csv(tmp_path / "Lm.csv", [[1, -1], [-1, 1]])
    cfg["location"] = {"Lm": {"file": "Lm.csv"}}
    assert_input_error(
        check(tmp_path, cfg), "cfg.yaml", "outputs[1]", "physical device locations", "Lm"
    )


def test_output_unknown_kind(tmp_path):
    cfg = base_config(tmp_path)
    cfg["outputs"][0]["kind"] = "displacment"
    assert_input_error(
        check(tmp_path, cfg), "cfg.yaml", "outputs[0].kind", "did you mean 'displacement'"
    )


def test_unknown_input_name(tmp_path):
    cfg = base_config(tmp_path)
    cfg["inputs"] = ["Fs1", "Fs3"]
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "inputs[1]", "unknown input 'Fs3'", "Fs2")


def test_input_index_out_of_range(tmp_path):
    cfg = base_config(tmp_path)
    cfg["inputs"] = [3]
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "inputs[0]", "B has 2 columns")


def test_cost_unknown_input_name(tmp_path):
    cfg = base_config(tmp_path)
    cfg["optimisation"] = {
        "cost": {"type": "h2", "outputs": ["x1"], "inputs": {"Fs1": 1.0, "Fz2": 1.0}}
    }
    assert_input_error(
        check(tmp_path, cfg),
        "cfg.yaml",
        "optimisation.cost[0].inputs.Fz2",
        "unknown input 'Fz2'",
        "Fs2",
    )


def test_cost_unknown_output_name(tmp_path):
    cfg = base_config(tmp_path)
    cfg["optimisation"] = {"cost": {"type": "h2", "outputs": ["x2"], "inputs": {"Fs1": 1.0}}}
    assert_input_error(
        check(tmp_path, cfg),
        "cfg.yaml",
        "optimisation.cost[0].outputs",
        "'x2' is not a declared output",
        "x1",
    )


def test_baseline_unknown_element(tmp_path):
    cfg = base_config(tmp_path)
    cfg["baseline"] = {"network": "L1", "values": {"k_z": 1.0e5}}
    assert_input_error(
        check(tmp_path, cfg),
        "cfg.yaml",
        "baseline.values.k_z",
        "no element 'k_z'",
        "k_y",
    )


def test_baseline_unknown_network(tmp_path):
    cfg = base_config(tmp_path)
    cfg["baseline"] = {"network": "L9"}
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "baseline.network", "'L9'", "L1")


def test_baseline_value_not_a_number(tmp_path):
    cfg = base_config(tmp_path)
    cfg["baseline"] = {"network": "L1", "values": {"k_y": "stiff"}}
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "baseline.values.k_y", "expected a number")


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
