"""``groups:``: several device groups in one configuration, and its error paths.

Each bad configuration must exit 2 through ``lmopt check`` with one paragraph naming
the file and the key.
"""

from __future__ import annotations

import numpy as np
from configcases import assert_input_error, base_config, check

from lmopt.api import load_config, prepare


def grouped(tmp_path) -> dict:
    """The two-mass model with two groups: a ground spring-damper on mass 1 (``primary``)
    and the device between the masses (``secondary``)."""
    cfg = base_config(tmp_path)
    del cfg["location"], cfg["networks"], cfg["baseline"]
    cfg["groups"] = [
        {
            "name": "primary",
            "location": {"devices": [{"name": "ground1", "dofs": {"mass1": 1.0}}]},
            "networks": [
                {
                    "name": "KC",
                    "expression": "k || c",
                    "elements": {
                        "k": {"type": "spring", "value": 1e5, "bounds": [1e3, 1e7]},
                        "c": {"type": "damper", "value": 1e3, "bounds": [1e1, 1e5]},
                    },
                }
            ],
            "bounds": {"k": [1e4, 1e6]},
            "baseline": {"network": "KC", "values": {"k": 1e5, "c": 1e3}},
        },
        {
            "name": "secondary",
            "location": {"V": "V"},
            "networks": ["L1", "L2", "L3"],
            "fixed": ["k_y"],
            "baseline": {"network": "L1"},
        },
    ]
    cfg["outputs"][1]["device"] = "secondary.device1"
    return cfg


def test_groups_prepare(tmp_path):
    cfg = grouped(tmp_path)
    path = tmp_path / "cfg.yaml"
    import yaml

    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    setup = prepare(load_config(path))
    names = [n.name for n in setup.networks]
    assert names == [
        "primary=KC+secondary=L1",
        "primary=KC+secondary=L2",
        "primary=KC+secondary=L3",
    ]
    assert setup.location.device_names == ("primary.ground1", "secondary.device1")
    assert setup.location.U.shape == (2, 2)
    assert setup.networks[1].element_names == [
        "primary.k", "primary.c", "secondary.k_y", "secondary.c_s", "secondary.b_s"
    ]  # fmt: skip
    assert setup.baseline.name == "primary=KC+secondary=L1"
    np.testing.assert_array_equal(setup.baseline_values[:2], [1e5, 1e3])
    assert setup.outputs[1].device == 1


def test_both_location_and_groups(tmp_path):
    cfg = grouped(tmp_path)
    cfg["location"] = {"V": "V"}
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "location", "'groups'")


def test_unknown_group_key(tmp_path):
    cfg = grouped(tmp_path)
    cfg["groups"][1]["netwroks"] = ["L1"]
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "groups[1].netwroks", "unknown key")


def test_duplicate_group_name(tmp_path):
    cfg = grouped(tmp_path)
    cfg["groups"][1]["name"] = "primary"
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "groups[1].name", "used twice")


def test_group_name_with_separator(tmp_path):
    cfg = grouped(tmp_path)
    cfg["groups"][0]["name"] = "pri.mary"
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "groups[0].name", "'.'")


def test_group_without_networks(tmp_path):
    cfg = grouped(tmp_path)
    cfg["groups"][0]["networks"] = []
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "groups[0].networks", "at least one")
    del cfg["groups"][0]["networks"]
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "groups[0].networks", "missing")


def test_group_location_error_names_group_key(tmp_path):
    cfg = grouped(tmp_path)
    cfg["groups"][0]["location"]["devices"][0]["dofs"] = {"mass9": 1.0}
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "groups[0].location", "mass9")


def test_group_bound_of_unknown_element(tmp_path):
    cfg = grouped(tmp_path)
    cfg["groups"][0]["bounds"] = {"k_q": [1.0, 2.0]}
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "groups[0].bounds.k_q", "k_q")


def test_too_many_designs(tmp_path, monkeypatch):
    import lmopt.model.group_setup as gs

    monkeypatch.setattr(gs, "MAX_DESIGNS", 2)
    cfg = grouped(tmp_path)
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "groups", "3 designs", "MAX_DESIGNS")


def test_ceiling_of_a_group_without_k_y_names_the_group_and_the_others(tmp_path):
    """The per-group ceiling (tests/optimisation/test_group_ceiling.py) needs each chosen
    group's static stiffness k_y; the secondary's L networks have one, this primary not;
    with the secondary alone chosen, the results file is what is missing."""
    from configcases import run, write_config

    cfg = grouped(tmp_path)
    cfg["optimisation"] = {"cost": {"type": "h2", "outputs": ["x1"], "inputs": {"Fs1": 1.0}}}
    path = write_config(tmp_path, cfg)
    res = run("ceiling", path, "-o", tmp_path / "o")
    assert_input_error(res, "cfg.yaml", "groups[0].networks", "'k_y'", "--group secondary")
    res = run("ceiling", path, "-o", tmp_path / "o", "--group", "secondary")
    assert_input_error(res, "test.h5", None, "no results file yet", "lmopt optimise")


def test_group_start_outside_bounds_names_the_group_key(tmp_path):
    cfg = grouped(tmp_path)
    cfg["groups"][0]["start"] = {"k": 5e6}  # bounds [1e4, 1e6]
    cfg["optimisation"] = {"cost": {"type": "h2", "outputs": ["x1"], "inputs": {"Fs1": 1.0}}}
    assert_input_error(check(tmp_path, cfg), "cfg.yaml", "groups[0].start.k", "outside its bounds")


def test_group_bound_of_an_element_of_networks_outside_the_run_is_logged(tmp_path, caplog):
    """bounds: {b_s: ...} in a group cut down to [L1]: L2 in the network folders has b_s."""
    import logging

    import yaml

    cfg = grouped(tmp_path)
    cfg["groups"][1]["networks"] = ["L1"]
    cfg["groups"][1]["bounds"] = {"b_s": [1.0, 1e4]}
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    with caplog.at_level(logging.INFO, logger="lmopt"):
        setup = prepare(load_config(path))
    assert [n.name for n in setup.networks] == ["primary=KC+secondary=L1"]
    assert "groups[1].bounds names 'b_s'" in caplog.text
