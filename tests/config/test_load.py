"""The configuration's error paths (:mod:`lmopt.config`), through ``lmopt check``: the file
itself, its networks, outputs, inputs, cost and baseline.

Every bad input must give one paragraph on stderr naming the file, the key and what was
expected, exit status 2, and no traceback.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from configcases import (
    B,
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
