"""Best cost against complexity, under-converged flags, reduction groups, warm starts."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from lmopt.devices.enumeration import enumerate_networks
from lmopt.optimisation.complexity import (
    complexity_table,
    format_complexity,
    reduction_groups,
    under_converged,
)
from lmopt.optimisation.warmstart import dependencies, search_order, warm_starts


def _result(net, cost, values=None, status="converged"):
    """A stand-in for lmopt.results.NetworkResult with the attributes the functions read."""
    return SimpleNamespace(
        name=net.name,
        expression=net.expression,
        element_names=net.element_names,
        units=[e.unit for e in net.elements],
        lower=np.array([e.lower for e in net.elements]),
        upper=np.array([e.upper for e in net.elements]),
        best_values=net.defaults if values is None else np.asarray(values, float),
        best_cost=cost,
        status=status,
    )


def _nets():
    return {n.name: n for n in enumerate_networks(3, parallel_with="k_y")}


def test_a_larger_network_worse_than_one_it_contains_is_flagged():
    nets = _nets()
    # E3-014 k_y || (k1 -- (c1 || b1)) contains E2-003 k_y || c1 || b1 (k1 -> inf)
    results = [
        _result(nets["E2-003"], 1.0),
        _result(nets["E3-014"], 1.05),
        _result(nets["E2-004"], 2.0),  # k_y || (k1 -- c1), contained in E3-014 too
    ]
    flags = under_converged(results)
    assert [(f.network, f.contained) for f in flags] == [("E3-014", "E2-003")]
    assert math.isclose(flags[0].excess_pct, 5.0)
    results[1].best_cost = 1.0 + 1e-4  # within COST_RTOL: the bounds only approach the limit
    assert under_converged(results) == []
    results[1].status = "infeasible"  # an infeasible larger network is flagged as well
    assert [f.network for f in under_converged(results)] == ["E3-014"]


def test_complexity_table_gives_the_best_per_class_and_flags_non_monotone_rows():
    nets = _nets()
    costs = {"E1-002": 3.0, "E1-003": 9.0, "E2-003": 2.0, "E2-004": 2.5, "E3-014": 2.2}
    rows = complexity_table([_result(nets[k], c) for k, c in costs.items()])
    table = {(r.n_elements, r.n_inerters): r for r in rows}
    # elements count k_y: E1-* have 2, E2-* 3, E3-* 4
    assert table[(2, None)].best == "E1-002" and table[(2, None)].cost == 3.0
    assert table[(2, 1)].best == "E1-003"
    assert table[(3, None)].best == "E2-003" and table[(3, None)].worse_than is None
    assert table[(3, 0)].best == "E2-004"
    assert table[(4, None)].worse_than == "E2-003"  # 2.2 > 2.0: under-converged
    assert table[(4, 1)].worse_than == "E2-003"
    assert table[(2, 1)].worse_than is None
    text = format_complexity([_result(nets[k], c) for k, c in costs.items()], "m")
    assert "UNDER-CONVERGED: worse than E2-003" in text
    assert "E3-014: 2.2 vs E2-003 2" in text


def test_networks_whose_optimum_sits_at_bounds_group_under_the_simpler_network():
    nets = _nets()
    big = nets["E3-014"]  # k_y || (k1 -- (c1 || b1)), k1 at its upper bound
    vals = big.defaults
    vals[big.element_names.index("k1")] = big.elements[1].upper
    other = nets["E3-001"] if "E3-001" in nets else None  # k_y || c1 || b1 || ... absent
    assert other is None
    three = nets["E3-017"]  # k_y || (c1 -- (c2 || b1)), c1 at its upper bound
    v3 = three.defaults
    v3[three.element_names.index("c1")] = three.elements[1].upper * 0.995
    results = [
        _result(nets["E2-003"], 1.0),
        _result(big, 1.0, vals),
        _result(three, 1.1, v3),
        _result(nets["E2-004"], 2.0),
    ]
    groups = reduction_groups(results)
    assert len(groups) == 1
    assert groups[0].reduced == "E2-003" and groups[0].n_elements == 3
    assert [m[0] for m in groups[0].members] == ["E2-003", "E3-014", "E3-017"]
    assert groups[0].members[1][2] == "k1->inf"


def test_warm_starts_map_finished_optima_and_order_puts_contained_first():
    nets = enumerate_networks(3, parallel_with="k_y")
    shuffled = list(reversed(nets))
    order = [n.name for n in search_order(shuffled)]
    deps = dependencies(shuffled)
    pos = {n: i for i, n in enumerate(order)}
    assert all(pos[c.smaller] < pos[name] for name, cs in deps.items() for c in cs)
    by = {n.name: n for n in nets}
    big = by["E3-014"]
    lo = np.array([e.lower for e in big.elements])
    hi = np.array([e.upper for e in big.elements])
    finished = {
        "E2-003": (np.array([2.55e5, 4e4, 5e3]), 1.0),  # k_y, c1, b1
        "E2-004": (np.array([2.55e5, 3e5, 5e4]), 0.5),  # k_y, k1, c1
        "E2-005": (np.array([2.55e5, 3e5, 5e3]), math.nan),  # failed: skipped
    }
    starts = warm_starts(deps["E3-014"], finished, lo, hi, fixed={0: 2.55e5})
    assert [w.source for w in starts] == ["E2-004", "E2-003"]
    # E2-004 via b1 -> 0: k_y, k1, c1 kept, b1 at its lower bound
    np.testing.assert_array_equal(starts[0].values, [2.55e5, 3e5, 5e4, lo[3]])
    # E2-003 via k1 -> inf: k1 at its upper bound
    np.testing.assert_array_equal(starts[1].values, [2.55e5, hi[1], 4e4, 5e3])
    # the mapped point approaches the smaller network only as far as the bounds allow: with
    # k1 at 1e8 N/m in series with b1 = 5e3 kg the rigid link holds well below
    # sqrt(1e8 / 5e3) rad/s (22 Hz), and ever better as the upper bound grows
    s = 2j * np.pi * np.logspace(-1, 0.3, 5)  # 0.1..2 Hz
    small = by["E2-003"].admittance(s, finished["E2-003"][0])
    np.testing.assert_allclose(big.admittance(s, starts[1].values), small, rtol=2e-2)
    wider = warm_starts(deps["E3-014"], finished, lo, hi * 1e4)
    np.testing.assert_allclose(big.admittance(s, wider[1].values), small, rtol=2e-6)
