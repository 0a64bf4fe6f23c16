"""Bott-Duffin synthesis: the realised network reproduces the target admittance.

The network's ``Y(s)`` is evaluated by lmopt's expression tree
(:meth:`lmopt.devices.networks.Network.admittance`), independently of the polynomials the
synthesis works on. Element counts are checked against hand-known realisations
(L1..L6 come back as themselves) and against the published count of the Bott-Duffin
realisation of a biquadratic minimum function: six reactive elements and two
resistors (Hughes and Smith, IEEE TAC 59(2), 2014, on Bott and Duffin 1949).
"""

from __future__ import annotations

import numpy as np
import pytest
import twomass as tm
import yaml
from support import ROOT

from lmopt.devices.admittance import Admittance
from lmopt.devices.networks import network_from_mapping
from lmopt.devices.pr_admittance import PRFamily
from lmopt.devices.synthesis import check_grid, realise


def kinds(r) -> dict[str, int]:
    out = {"spring": 0, "damper": 0, "inerter": 0}
    for kind, _ in r.elements.values():
        out[kind] += 1
    return out


@pytest.mark.parametrize(
    ("name", "count"), [("L1", 2), ("L2", 3), ("L3", 3), ("L4", 4), ("L5", 4), ("L6", 5)]
)
def test_the_l_networks_come_back_with_their_own_element_count(name, count):
    net = network_from_mapping(yaml.safe_load((ROOT / "networks" / f"{name}.yaml").read_text()))
    r = realise(net.rational())
    assert r.n_elements == count
    s = check_grid(30.0)
    hand = tm.Y_hand(name, s)
    assert np.max(np.abs(r.network.admittance(s) - hand) / np.abs(hand)) < 1e-12
    assert r.max_rel_error < 1e-12 and not r.polished


@pytest.mark.parametrize("scale", [1.0, 5.2e4])
@pytest.mark.parametrize(("num", "den"), [([1, 1, 4], [1, 1, 1]), ([1, 1, 1], [1, 1, 4])])
def test_a_biquadratic_minimum_function_takes_six_reactive_elements_and_two_dampers(
    num, den, scale
):
    # Re Y(jw) = (w^2 - 2)^2 / |den|^2 touches 0 at w = sqrt(2): no damper can be removed
    # first, so the Bott-Duffin step is needed
    adm = Admittance.from_coefficients(np.array(num) * scale, den)
    r = realise(adm)
    assert kinds(r) == {"spring": 3, "damper": 2, "inerter": 3}
    s = check_grid(1.0)
    assert np.max(np.abs(r.network.admittance(s) - adm(s)) / np.abs(adm(s))) < 1e-12


def test_pr_admittances_of_degree_up_to_three_are_realised_to_rounding():
    rng = np.random.default_rng(3)
    s = check_grid(25.0)
    counts = set()
    for n, inerter in [(2, False), (1, True), (3, False), (2, True)]:
        fam = PRFamily(n, inerter, 25.0, 3e4)
        for _ in range(5):
            z = np.clip(rng.normal(fam.centre, 0.7), fam.lower, fam.upper)
            adm = fam.admittance(z)
            r = realise(adm)
            err = np.max(np.abs(r.network.admittance(s) - adm(s)) / np.abs(adm(s)))
            assert err < 1e-10
            counts.add(r.n_elements)
    assert max(counts) > 8  # some of them needed a Bott-Duffin step


def test_an_admittance_that_is_not_positive_real_is_refused():
    # (s^2 + 0.1 s + 4)/(s^2 + 2 s + 1): Re Y(j sqrt 2) < 0
    with pytest.raises(ArithmeticError):
        realise(Admittance.from_coefficients([1.0, 0.1, 4.0], [1.0, 2.0, 1.0]))
