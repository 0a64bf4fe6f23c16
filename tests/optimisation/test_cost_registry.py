"""The registry of cost types: one module per type, known to the config and the optimiser."""

from __future__ import annotations

import subprocess
import sys

import pytest
import yaml
from support import ROOT

import lmopt
from lmopt.config import cost_keys, cost_type_names
from lmopt.errors import InputError
from lmopt.optimisation.cost_terms import CostType, cost_type, cost_types, register

SHIPPED = ("h2", "peak_gain", "psd_rms", "time", "track_rms", "track_wear")


def test_the_config_and_the_optimiser_know_the_same_types():
    assert cost_type_names() == SHIPPED
    assert sorted(t.name for t in cost_types()) == list(SHIPPED)
    for name in SHIPPED:
        assert cost_type(name).keys is cost_keys(name)


def test_a_name_registered_twice_is_an_error():
    h2 = cost_type("h2")
    assert register(h2) is h2  # the same declaration again is harmless
    with pytest.raises(ValueError, match="registered twice"):
        register(CostType(h2.keys, h2.build))


def test_an_unknown_type_lists_the_registered_ones():
    data = yaml.safe_load((ROOT / "configs" / "two_mass.yaml").read_text())
    data["optimisation"]["cost"] = {"type": "peak", "outputs": ["x1"], "inputs": "Fs1"}
    with pytest.raises(InputError) as err:
        lmopt.Config.from_dict(data, base_dir=ROOT / "configs")
    assert err.value.key == "optimisation.cost[0].type"
    for name in SHIPPED:
        assert name in str(err.value)


def test_the_types_are_registered_whatever_is_imported_first():
    """A process that imports only the config still validates every type's keys."""
    code = (
        "import yaml\n"
        "from lmopt.config import Config\n"
        f"d = yaml.safe_load(open({str(ROOT / 'configs' / 'two_mass.yaml')!r}))\n"
        "d['optimisation']['cost'] = {'type': 'peak_gain', 'outputs': ['x1'], 'inputs': 'Fs1'}\n"
        f"c = Config.from_dict(d, base_dir={str(ROOT / 'configs')!r})\n"
        "print(c.optimisation.costs[0].params['inputs'])\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert out.stdout.strip() == "['Fs1']"


def test_a_cost_type_is_named_only_in_its_own_module():
    """Adding a type is one module: nothing else in the package switches on its name."""
    hits = [
        str(p.relative_to(ROOT))
        for p in sorted((ROOT / "lmopt").rglob("*.py"))
        if "peak_gain" in p.read_text()
    ]
    assert hits == ["lmopt/optimisation/cost_terms/peak_gain.py"]
