"""The ceiling on the paper's two-mass system: no network of equal or lower order beats it.

Independent checks: each L network is optimised by ``lmopt optimise``'s own search
(:func:`lmopt.optimisation.network_run.optimise_network`); the ceiling runs without the networks as
warm starts (only from the optimum of the order below), so its own search found it. The
ceiling's RMS is recomputed by integrating ``|H(jw)|^2`` of the hand-written two-mass
model (``tests/twomass.py``) over frequency, and its Bott-Duffin realisation is evaluated
as an ordinary network.
"""

from __future__ import annotations

import numpy as np
import pytest
import twomass as tm
from support import ROOT

from lmopt.config import load_config
from lmopt.devices.admittance import Admittance
from lmopt.devices.networks import Network
from lmopt.devices.synthesis import realise
from lmopt.model.setup import prepare
from lmopt.optimisation.ceiling import ceilings as run_ceilings
from lmopt.optimisation.network_run import optimise_network
from lmopt.optimisation.term_builder import make_evaluator


@pytest.fixture(scope="module")
def setup():
    return prepare(load_config(ROOT / "configs" / "two_mass.yaml"))


@pytest.fixture(scope="module")
def networks(setup):
    """(name, McMillan degree of Y, optimised cost) of L1..L6."""
    out = []
    for net in setup.networks:
        r = optimise_network(setup, net)
        out.append((net.name, net.rational().degree, r.best_cost))
    return out


@pytest.fixture(scope="module")
def ceilings(setup):
    return {c.degree: c for c in run_ceilings(setup, (0, 1, 3))}


def h2_by_integration(Y) -> float:
    """RMS of x1 (m) under unit-intensity white forces on both masses, by quadrature."""
    w = np.concatenate(
        [np.linspace(1e-4, 400.0, 200_001), np.logspace(np.log10(400.0), 5, 20_001)[1:]]
    )
    s = 1j * w
    Lm = tm.V1 @ tm.V1.T
    D = (
        s[:, None, None] ** 2 * tm.M0
        + s[:, None, None] * tm.C0
        + tm.K0
        + (s * Y(s))[:, None, None] * Lm
    )
    H = np.linalg.solve(D, np.broadcast_to(tm.B, D.shape))[:, 0, :]  # x1 per force 1, 2
    ms = np.sum(np.abs(H) ** 2, axis=1)
    # two-sided intensity W = 1 N^2 s: variance = (1/pi) integral_0^inf |H|^2 dw
    return float(np.sqrt(np.trapezoid(ms, w) / np.pi))


@pytest.mark.slow
def test_no_network_of_equal_or_lower_degree_beats_the_ceiling(networks, ceilings):
    for d, c in ceilings.items():
        assert c.feasible and c.passive
        assert c.total_degree <= d + 1
        rivals = [cost for _, deg, cost in networks if deg - 1 <= d]
        assert rivals and c.cost <= min(rivals) * (1 + 1e-9)
    # the third order buys nothing over the first: the first-order device is kept
    assert ceilings[3].device_order == 1 and ceilings[1].device_order == 1
    # the orders are nested: a higher order is never worse
    assert ceilings[3].cost <= ceilings[1].cost * (1 + 1e-6) <= ceilings[0].cost * (1 + 1e-6)


@pytest.mark.slow
def test_the_first_order_ceiling_is_k_y_with_a_pure_inerter_and_damping_only_hurts(
    networks, ceilings
):
    """Finding: every L optimum drives its damper to a bound; the ceiling has none."""
    c = ceilings[1]
    sp = c.admittance.split()
    assert sp.k0 == pytest.approx(tm.ky, rel=1e-12)
    assert sp.n_states == 0 and sp.d < 1e-3 * sp.b_inf * 27.8  # Y = k_y/s + b s (+ ~0)
    assert 2000.0 < sp.b_inf < 4000.0
    l2 = dict((n, cost) for n, _, cost in networks)["L2"]
    assert c.cost < l2  # L2's damper stops at its lower bound, 100 Ns/m


@pytest.mark.slow
def test_the_ceiling_cost_agrees_with_a_direct_frequency_integration(ceilings):
    c = ceilings[1]
    assert h2_by_integration(c.admittance) == pytest.approx(c.cost, rel=2e-4)


@pytest.mark.slow
def test_the_realised_network_has_the_ceiling_cost(setup, ceilings):
    c = ceilings[3]
    r = realise(c.admittance)
    assert r.max_rel_error < 1e-10
    ev = make_evaluator(setup, r.network).evaluate(r.network.defaults)
    assert ev.feasible and ev.cost == pytest.approx(c.cost, rel=1e-7)


def test_a_nearly_rigid_device_is_no_longer_scored_as_zero_cost(setup):
    """A huge Maxwell element (found by an early ceiling search) made the Lyapunov solve
    of the H2 cost meaningless; it was clamped to 0 m. It must now fail or cost more."""
    y = Admittance.from_coefficients([7.318e12 + tm.ky, tm.ky * 0.05998], [1.0, 0.05998, 0.0])
    net = Network("rigid", "Y(s) = ...", (), fixed=y)
    ev = make_evaluator(setup, net).evaluate(np.zeros(0))
    assert (not ev.feasible) or ev.cost > 1.4e-5


@pytest.mark.slow
def test_a_run_stores_the_ceilings_beside_the_networks_and_compares_them(setup, tmp_path):
    from dataclasses import replace

    from lmopt.errors import InputError
    from lmopt.io import results as res
    from lmopt.io.ceiling_results import read_ceilings
    from lmopt.optimisation import ceiling_run as ceil
    from lmopt.optimisation.run import run as optimise_run

    optimise_run(setup, tmp_path, quick=True)
    out = ceil.run(setup, tmp_path, [0, 1], quick=True)
    stored = read_ceilings(tmp_path / "two_mass.h5")
    assert sorted(stored) == [0, 1]
    nets = res.read_results(tmp_path / "two_mass.h5").networks
    rows = {r["network"]: r for r in out["networks"]}
    assert set(rows) == set(nets)
    # L2 = k_y || c || b: McMillan degree 2, order 1, against the first-order ceiling
    l2 = rows["L2"]
    assert (l2["degree"], l2["order"], l2["n_elements"]) == (2, 1, 3)
    want = 100 * (nets["L2"].best_cost - stored[1].cost) / stored[1].cost
    assert l2["gap_pct"] == pytest.approx(want, rel=1e-12) and l2["gap_pct"] >= 0
    assert rows["L6"]["order"] == 3 and np.isnan(rows["L6"]["ceiling"])  # d=3 not run
    assert stored[1].expression and stored[1].realisation_error < 1e-10
    text = ceil.format_summary(out)
    assert stored[1].expression in text and f"{l2['gap_pct']:.4g}" in text
    # a results file of another configuration is refused, not mixed
    other = replace(setup, config=replace(setup.config, sha256="0" * 64))
    with pytest.raises(InputError, match="another version of the configuration"):
        ceil.run(other, tmp_path, [0], quick=True)


@pytest.mark.slow
def test_on_the_reference_vehicle_no_network_beats_the_bare_static_spring():
    """Finding: with k_y fixed at the conventional 7.768e6 N/m, every PR device beside it
    makes ride comfort worse; the ceiling of orders 0 and 1 is k_y alone and L1..L3 stop
    at their lower bounds (c = 100 Ns/m, b = 1 kg), just above it."""
    vsetup = prepare(load_config(ROOT / "configs" / "vehicle_primary.yaml"))
    found = run_ceilings(vsetup, (0, 1))
    for net in vsetup.networks[:3]:  # L1, L2, L3: orders 0, 1, 1
        r = optimise_network(vsetup, net, quick=True)
        order = net.rational().degree - 1
        assert found[order].cost <= r.best_cost * (1 + 1e-9)
    c = found[1]
    assert c.feasible and c.passive
    s = 1j * np.logspace(-1, 3, 200)
    rest = c.admittance(s) - c.k_y / s
    assert np.max(np.abs(rest) / np.abs(c.k_y / s)) < 1e-6  # Y_r ~ 0


def test_a_config_without_a_static_spring_element_is_an_input_error(tmp_path):
    import shutil

    import yaml

    from lmopt.errors import InputError

    shutil.copytree(ROOT / "configs" / "two_mass", tmp_path / "two_mass")
    data = yaml.safe_load((ROOT / "configs" / "two_mass.yaml").read_text())
    data["networks"] = [
        {"name": "D", "expression": "c", "elements": {"c": {"type": "damper", "value": 1e4}}}
    ]
    data["baseline"] = {"network": "D"}
    data["optimisation"]["fixed"] = []
    cfg = tmp_path / "no_ky.yaml"
    cfg.write_text(yaml.safe_dump(data))
    with pytest.raises(InputError, match="k_y"):
        run_ceilings(prepare(load_config(cfg)), (0,))
