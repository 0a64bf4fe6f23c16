"""``/ceiling/d<k>`` groups: written crash safe beside the networks, read back unchanged."""

from __future__ import annotations

import h5py
import numpy as np

from lmopt.io import results as res
from lmopt.io.ceiling_results import CeilingRecord, read_ceilings, write_ceiling
from lmopt.io.results_store import create_results_file


def record(degree: int, cost: float) -> CeilingRecord:
    return CeilingRecord(
        degree=degree,
        total_degree=degree + 1,
        family=f"n{degree}",
        cost=cost,
        cost_name="h2(x1)",
        cost_unit="m",
        feasible=True,
        k_y=2.55e5,
        k_y_fixed=True,
        passive=True,
        certificate="KYP LMI feasible",
        passivity_reason="PR",
        n_evaluations=123,
        wall_s=1.5,
        num=np.array([2793.0, 0.0, 2.55e5]),
        den=np.array([1.0, 0.0]),
        expression="b1 || k1",
        element_names=["b1", "k1"],
        element_types=["inerter", "spring"],
        element_values=np.array([2793.0, 2.55e5]),
        realisation_error=1e-15,
    )


def new_file(tmp_path):
    path = tmp_path / "r.h5"
    create_results_file(
        path, config_text="name: x\n", config_sha256="abc", seed=1, command_line="t", versions={}
    )
    return path


def test_a_ceiling_reads_back_as_written_and_a_rewrite_replaces_it(tmp_path):
    path = new_file(tmp_path)
    write_ceiling(path, record(1, 2.0e-5))
    write_ceiling(path, record(3, 1.0e-5))
    write_ceiling(path, record(1, 1.5e-5))
    got = read_ceilings(path)
    assert list(got) == [1, 3]
    r = got[1]
    assert r.cost == 1.5e-5 and r.expression == "b1 || k1" and r.n_elements == 2
    assert r.element_types == ["inerter", "spring"] and r.k_y_fixed is True
    np.testing.assert_array_equal(r.num, [2793.0, 0.0, 2.55e5])
    assert res.read_results(path).networks == {}  # the networks' reader is not disturbed
    assert not (tmp_path / "r.h5.tmp").exists()


def test_a_group_without_complete_is_ignored(tmp_path):
    path = new_file(tmp_path)
    write_ceiling(path, record(2, 1e-5))
    with h5py.File(path, "r+") as f:
        f["ceiling/d2"].attrs["complete"] = False
    assert read_ceilings(path) == {}


def test_a_groups_ceiling_reads_back_under_its_group_with_the_held_design(tmp_path):
    """``/ceiling/<group>/d<k>``: the held design, basis, cost and values read back; the
    one-group reader does not see it; the file's checksums verify, and the manifest over
    ``/ceiling`` names an edited record of a group."""
    from dataclasses import replace

    from lmopt.io import integrity
    from lmopt.io.ceiling_results import read_group_ceilings

    path = new_file(tmp_path)
    held = {"primary.k_y": 9.8e6, "primary.c": 100.0}
    for g, cost in (("secondary", 0.088), ("primary", 0.0901)):
        write_ceiling(
            path,
            replace(
                record(2, cost),
                group=g,
                held_design="primary=KC+secondary=L2",
                held_basis="recommended",
                held_cost=0.0903,
                held_values=held if g == "secondary" else {"secondary.c_s": 2.4e4},
            ),
        )
    write_ceiling(path, replace(record(3, 0.087), group="secondary", held_design="x"))
    assert read_ceilings(path) == {}
    got = read_group_ceilings(path)
    assert list(got) == ["primary", "secondary"] and list(got["secondary"]) == [2, 3]
    r = got["secondary"][2]
    assert (r.group, r.held_design, r.held_basis, r.held_cost) == (
        "secondary", "primary=KC+secondary=L2", "recommended", 0.0903,
    )  # fmt: skip
    assert r.held_values == held and r.cost == 0.088
    assert got["primary"][2].held_values == {"secondary.c_s": 2.4e4}
    assert integrity.check_file(path).status == "verified"
    with h5py.File(path, "r") as f:
        assert integrity.verify(f["ceiling"]) == []
    with h5py.File(path, "r+") as f:  # an edited group record is named by the manifest
        f["ceiling/secondary/d2"].attrs["cost"] = 0.05
    with h5py.File(path, "r") as f:
        assert any("secondary/d2" in p for p in integrity.verify(f["ceiling"]))
