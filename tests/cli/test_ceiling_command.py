"""``lmopt ceiling``: arguments, exit codes, output (the numbers are tested in
tests/optimise/test_ceiling.py against independent computations)."""

from __future__ import annotations

import json

import pytest

from lmopt.io.ceiling_results import read_ceilings


def test_ceiling_writes_the_orders_into_the_results_file_and_prints_json(
    lmopt_cli, shipped_configs, tmp_path
):
    out_dir = tmp_path / "out"
    res = lmopt_cli(
        "ceiling",
        shipped_configs / "two_mass.yaml",
        "--degree",
        "1,0",
        "-o",
        out_dir,
        "--quick",
        "--json",
    )
    assert res.exit_code == 0, res.stderr
    data = json.loads(res.stdout)
    assert [c["degree"] for c in data["ceilings"]] == [0, 1]
    stored = read_ceilings(out_dir / "two_mass.h5")
    assert stored[1].cost == data["ceilings"][1]["cost"]
    assert data["ceilings"][1]["expression"] == stored[1].expression
    assert sorted(p.name for p in out_dir.iterdir()) == ["two_mass.h5"]


def test_a_bad_degree_list_is_one_paragraph_and_exit_2(lmopt_cli, shipped_configs, tmp_path):
    for bad in ("x", "-1", "9", ""):
        res = lmopt_cli(
            "ceiling", shipped_configs / "two_mass.yaml", "--degree", bad, "-o", tmp_path
        )
        assert res.exit_code == 2
        assert "--degree" in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "two_mass.h5").exists()


@pytest.mark.slow
def test_the_table_names_each_network_against_its_order(lmopt_cli, shipped_configs, tmp_path):
    assert (
        lmopt_cli(
            "optimise", shipped_configs / "two_mass.yaml", "-o", tmp_path, "--quick", "-j", "1"
        ).exit_code
        == 0
    )
    res = lmopt_cli(
        "ceiling", shipped_configs / "two_mass.yaml", "-d", "0,1", "-o", tmp_path, "--quick"
    )
    assert res.exit_code == 0, res.stderr
    for name in ("L1", "L2", "L3"):
        assert name in res.stdout
    assert "gap %" in res.stdout
