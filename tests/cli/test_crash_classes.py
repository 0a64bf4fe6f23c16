"""The crash classes of issue 26, one test each: every one is now exit 2 naming the limit or key.

Deep nesting (YAML, aliases, Python data, network expressions), a missing
``curving.tgamma.outputs``, integers beyond double precision (as digits, as ``10**400``
from Python, in a network file), element and network names no network of the run has,
a killed run's temporary files, and the node limit's message for a config without aliases.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
import yaml
from support import ROOT, invoke
from test_hostile_input import assert_refused, base_config, setup_case

from lmopt.config import Config, load_config
from lmopt.config.limits import MAX_EXPRESSION_DEPTH, MAX_YAML_DEPTH, MAX_YAML_NODES
from lmopt.errors import InputError


def _text(cfg: dict) -> str:
    return yaml.safe_dump(cfg, sort_keys=False)


# ----------------------------------------------------------------------------- deep nesting


def test_yaml_nested_900_levels_is_refused_naming_the_limit(tmp_path: Path) -> None:
    deep = "[{a: " * 900 + "1" + "}]" * 900
    text = _text(base_config()).replace("networks:\n- L1\n- L2\n", f"networks: {deep}\n")
    assert deep in text
    path = setup_case(tmp_path, text)
    for args in (("check", path), ("optimise", path, "-o", tmp_path / "out")):
        assert_refused(invoke(*args), "cfg.yaml", "MAX_YAML_DEPTH", f"{MAX_YAML_DEPTH} levels")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("depth, ok", [(MAX_YAML_DEPTH - 1, True), (MAX_YAML_DEPTH, False)])
def test_yaml_depth_limit_is_exact(tmp_path: Path, depth: int, ok: bool) -> None:
    """The top mapping is level 1: ``note: [[...]]`` with ``depth`` lists is depth + 1."""
    cfg = base_config()
    text = _text(cfg) + "network_paths: " + "[" * depth + "]" * depth + "\n"
    r = invoke("check", setup_case(tmp_path, text))
    if ok:  # parses; refused later for what it is (a list of lists is not a folder)
        assert "MAX_YAML_DEPTH" not in r.stderr and r.exit_code == 2, r.stderr
    else:
        assert_refused(r, "MAX_YAML_DEPTH")


def test_aliases_that_nest_beyond_the_limit_are_refused(tmp_path: Path) -> None:
    lines = ["a0: &a0 " + "[" * 30 + "1" + "]" * 30]
    lines += [f"a{i}: &a{i} " + "[" * 30 + f"*a{i - 1}" + "]" * 30 for i in range(1, 40)]
    path = setup_case(tmp_path, "\n".join(lines) + "\n" + _text(base_config()))
    assert_refused(invoke("check", path), "MAX_YAML_DEPTH", "once aliases are followed")


def test_python_data_nested_deeply_or_containing_itself_is_refused(tmp_path: Path) -> None:
    cfg = base_config()
    deep: list = []
    node = deep
    for _ in range(5000):
        node.append([])
        node = node[0]
    cfg["networks"] = deep
    with pytest.raises(InputError, match="MAX_YAML_DEPTH"):
        Config.from_dict(cfg, base_dir=tmp_path)
    cyclic = base_config()
    cyclic["outputs"].append(cyclic["outputs"])
    with pytest.raises(InputError, match="contains itself"):
        Config.from_dict(cyclic, base_dir=tmp_path)


def test_expression_with_1000_parentheses_is_refused_naming_the_limit(tmp_path: Path) -> None:
    cfg = base_config()
    expression = "(" * 1000 + "k_y" + ")" * 1000
    cfg["networks"] = [{"name": "X", "expression": expression, "elements": {"k_y": "spring"}}]
    r = invoke("check", setup_case(tmp_path, cfg))
    assert_refused(r, "networks[0]", "MAX_EXPRESSION_DEPTH", str(MAX_EXPRESSION_DEPTH))
    assert len(r.stderr) < 600  # the expression is echoed short


def test_expression_at_the_depth_limit_parses(tmp_path: Path) -> None:
    from lmopt.devices.grammar import parse_expression

    inner = "k_s -- c_s"
    for _ in range(MAX_EXPRESSION_DEPTH - 1):
        inner = f"k_y || ({inner})" if _ % 2 == 0 else f"c_y -- ({inner})"
    tree = parse_expression(f"({inner})")
    assert set(tree.element_names()) == {"k_y", "c_y", "k_s", "c_s"}
    with pytest.raises(ValueError, match="MAX_EXPRESSION_DEPTH"):
        parse_expression(f"(({inner}))")


# ----------------------------------------------------------------------------- missing key


def test_missing_tgamma_outputs_is_named_at_load(tmp_path: Path) -> None:
    data = yaml.safe_load((ROOT / "configs" / "vehicle_primary.yaml").read_text())
    del data["curving"]["tgamma"]["outputs"]
    shutil.copytree(ROOT / "configs" / "vehicle", tmp_path / "vehicle")
    path = tmp_path / "vehicle_primary.yaml"
    path.write_text(_text(data))
    with pytest.raises(InputError, match=r"curving\.tgamma\.outputs: missing required key"):
        load_config(path)
    assert_refused(invoke("check", path), "curving.tgamma.outputs", "missing required key")


# ----------------------------------------------------------------------------- overflow


def test_integer_of_400_digits_is_a_number_out_of_range(tmp_path: Path) -> None:
    big = "1" + "0" * 400
    text = _text(base_config()).replace("Fs1: 1.0", f"Fs1: {big}")
    assert big in text
    assert_refused(
        invoke("check", setup_case(tmp_path, text)),
        "optimisation.cost[0].inputs.Fs1",
        "number out of range",
    )


def test_ten_to_the_400_from_python_is_a_number_out_of_range(tmp_path: Path) -> None:
    cfg = base_config()
    cfg["optimisation"]["cost"]["inputs"]["Fs1"] = 10**400
    shutil.copy(ROOT / "configs" / "two_mass" / "model.npz", tmp_path / "model.npz")
    with pytest.raises(InputError, match="number out of range"):
        Config.from_dict(cfg, base_dir=tmp_path)
    cfg["optimisation"]["cost"]["inputs"]["Fs1"] = 10**5000  # beyond printing, too
    with pytest.raises(InputError, match="number out of range"):
        Config.from_dict(cfg, base_dir=tmp_path)


def test_integer_of_5000_digits_is_refused_with_its_line(tmp_path: Path) -> None:
    text = _text(base_config()).replace("seed: 1", "seed: " + "7" * 5000)
    assert_refused(invoke("check", setup_case(tmp_path, text)), "line", "number out of range")


def test_element_bound_of_400_digits_in_a_network_file(tmp_path: Path) -> None:
    cfg = base_config()
    cfg["networks"] = ["big.yaml"]
    path = setup_case(tmp_path, cfg)
    (path.parent / "big.yaml").write_text(
        "name: BIG\nexpression: k_y || c_s\nelements:\n"
        "  k_y: {type: spring, value: 2.0e5, bounds: [1.0e4, 1" + "0" * 400 + "]}\n"
        "  c_s: {type: damper, value: 5.0e4}\n"
    )
    assert_refused(invoke("check", path), "big.yaml", "k_y.bounds", "number out of range")


# ----------------------------------------------------------------------------- typos


@pytest.mark.parametrize(
    "section, key, nearest",
    [
        ({"fixed": ["k_yy"]}, "optimisation.fixed", "nearest: k_y"),
        ({"bounds": {"k_yy": [1.0, 2.0]}}, "optimisation.bounds.k_yy", "nearest: k_y"),
        ({"per_network": {"L22": {"fixed": ["k_y"]}}}, "optimisation.per_network.L22", "L2"),
        (
            {"per_network": {"L2": {"bounds": {"b_ss": [1.0, 2.0]}}}},
            "optimisation.per_network.L2.bounds.b_ss",
            "nearest: b_s",
        ),
    ],
)
def test_element_names_no_network_has_are_refused(tmp_path, section, key, nearest) -> None:
    cfg = base_config()
    cfg["optimisation"].update(section)
    out = tmp_path / "out"
    path = setup_case(tmp_path, cfg)
    assert_refused(invoke("check", path), key, nearest)
    assert_refused(invoke("optimise", path, "-o", out, "--quick"), key, nearest)
    assert not out.exists() or not any(out.glob("*.h5"))


def test_a_bound_of_a_network_outside_a_cut_down_run_is_not_a_typo(tmp_path) -> None:
    """``bounds: {b_s: ...}`` stays valid when the run is cut down to L1 (k_y || c_s):
    L3 of the shipped folder has b_s. A name that no network of the folders has is refused."""
    cfg = base_config()
    cfg["networks"] = ["L1"]
    cfg["optimisation"]["bounds"] = {"b_s": [1.0, 1.0e3]}
    assert invoke("check", setup_case(tmp_path, cfg)).exit_code == 0
    cfg["optimisation"]["bounds"] = {"b_sss": [1.0, 1.0e3]}
    assert_refused(invoke("check", setup_case(tmp_path, cfg)), "bounds.b_sss", "expected one of")


def test_baseline_value_of_an_unknown_element_is_refused(tmp_path: Path) -> None:
    cfg = base_config()
    cfg["baseline"] = {"network": "L1", "values": {"c_ss": 1.0e4}}
    assert_refused(invoke("check", setup_case(tmp_path, cfg)), "baseline.values.c_ss", "c_s")


def test_an_element_of_some_network_of_the_run_is_accepted(tmp_path: Path) -> None:
    cfg = base_config()  # L1 = k_y || c_s, L2 = k_y || c_s || b_s: b_s is L2's only
    cfg["optimisation"]["bounds"] = {"b_s": [1.0, 1.0e4]}
    r = invoke("check", setup_case(tmp_path, cfg))
    assert r.exit_code == 0, r.stderr


# ----------------------------------------------------------------------------- temporaries


def test_resume_removes_the_stale_temporaries_of_its_results_file(tmp_path: Path) -> None:
    path = setup_case(tmp_path, base_config())
    out = tmp_path / "out"
    assert invoke("optimise", path, "-o", out, "--quick").exit_code == 0
    stale = out / ".test.h5.k3j2x9.lmopt-tmp"  # what a kill at the first temporary leaves
    stale.write_bytes(b"\x89HDF half written")
    part_stale = out / "test.h5.parts" / ".0123456789abcdef01234567.h5.zz.lmopt-tmp"
    part_stale.parent.mkdir()
    part_stale.write_bytes(b"half")
    other = out / ".other.h5.k3j2x9.lmopt-tmp"  # another results file's: not ours
    other.write_bytes(b"x")
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    link = out / ".test.h5.link.lmopt-tmp"
    link.symlink_to(victim)
    r = invoke("optimise", path, "-o", out, "--quick", "--resume")
    assert r.exit_code == 0, r.stderr
    assert not stale.exists() and not part_stale.exists()
    assert other.exists() and link.is_symlink() and victim.read_text() == "precious"
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [".other.h5.k3j2x9.lmopt-tmp", ".test.h5.link.lmopt-tmp", "test.h5"]
    )


# ----------------------------------------------------------------------------- messages


@pytest.mark.parametrize(
    "limit", [1000, pytest.param(MAX_YAML_NODES, marks=pytest.mark.slow)], ids=["1000", "shipped"]
)
def test_many_plain_values_name_the_node_limit_not_an_alias_bomb(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, limit: int
) -> None:
    from lmopt.config import yaml as lmopt_yaml

    monkeypatch.setattr(lmopt_yaml, "MAX_YAML_NODES", limit)  # the shipped one: slow
    text = _text(base_config()) + "network_paths: [" + "0, " * limit + "0]\n"
    r = invoke("check", setup_case(tmp_path, text))
    assert_refused(r, "MAX_YAML_NODES", f"more than {limit} values")
    assert "alias" not in r.stderr


def test_an_alias_bomb_is_still_named_one(tmp_path: Path) -> None:
    lines = ["a: &a [" + ", ".join(["x"] * 10) + "]"]
    for i, name in enumerate("bcdef"):
        prev = "abcdef"[i]
        lines.append(f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 10) + "]")
    path = setup_case(tmp_path, "\n".join(lines) + "\n" + _text(base_config()))
    assert_refused(invoke("check", path), "MAX_YAML_NODES", "alias bomb")
    assert os.path.getsize(path) < 2000
