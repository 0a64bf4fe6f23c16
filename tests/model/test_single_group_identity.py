"""A ``location:`` configuration is one device group, evaluated bit for bit as before groups.

The pinned numbers (exact hexadecimal floats) were computed by the code of commit
0693c73, before device groups existed, with ``lmopt.api.evaluate`` at each network's
default values; the single-group paths must reproduce them exactly.
"""

from __future__ import annotations

import pytest
from support import ROOT

from lmopt.api import evaluate

PINNED = {
    ("two_mass", "L5"): ("0x1.e697360137594p-17", "0x1.725c43997aed0p-2"),
    ("vehicle_secondary", "L4"): ("0x1.f948b193c22fbp-3", "0x1.72752977e33b0p-1"),
    ("vehicle_secondary", "L6"): ("0x1.7d5158e05710ap-3", "0x1.73471fcf2b7e8p-3"),
}


def _check(config: str, network: str) -> None:
    ev = evaluate(ROOT / "configs" / f"{config}.yaml", network)
    cost, margin = PINNED[(config, network)]
    assert float(ev.cost).hex() == cost
    assert float(ev.stability_margin).hex() == margin


def test_two_mass_bit_identical():
    _check("two_mass", "L5")


@pytest.mark.slow
@pytest.mark.parametrize("network", ["L4", "L6"])
def test_vehicle_secondary_bit_identical(network):
    _check("vehicle_secondary", network)
