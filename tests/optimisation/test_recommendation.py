"""The recommendation (issue 23.1) and the ranking rule "never above the simpler network"."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from lmopt.optimisation.ranking import _simplest_first
from lmopt.optimisation.recommendation import recommend


def _record(name, expr, cost, values, units, rank=1, reduced=None, flags=(), **extra):
    rec = {
        "rank": rank,
        "network": name,
        "expression": expr,
        "cost": cost,
        "cost_unit": "m/s^2",
        "baseline_cost": 0.2,
        "values": values,
        "units": units,
        "flags": [{"flag": k, "message": m} for k, m in flags],
        "file": "f.h5",
        **extra,
    }
    if reduced is not None:
        rec["reduced"] = reduced
    return rec


U = {"k_y": "N/m", "c_s": "Ns/m", "b_s": "kg"}


def _six_way_tie():
    """L1 at 0.1000 reducing to k_y (0.09995), L3 at 0.09990 reducing to k_y || b_s: a tie."""
    l1 = _record(
        "L1",
        "k_y || c_s",
        0.1000,
        {"k_y": 6e6, "c_s": 100.0},
        U,
        reduced={"expression": "k_y", "network": "", "cost": 0.09995},
        flags=[
            ("at_bound", "c_s = 100 Ns/m is at its lower bound 100: lower the bound"),
            ("reduces_to", "L1 reduces to 'k_y' (k_y): with c_s -> 0 the cost is 0.09995"),
        ],
        constraints={"defl": 3.45e-4},
        constraint_limits={"defl": 3.5e-4},
        stability_margin_per_s=1.07,
        critical_speed_m_s=86.4,
    )
    l3 = _record(
        "L3",
        "k_y || (c_s -- b_s)",
        0.09990,
        {"k_y": 5.9e6, "c_s": 1e6, "b_s": 1.2},
        U,
        reduced={"expression": "k_y || b_s", "network": "", "cost": 0.09991},
    )
    return [l1, l3]


def test_the_simplest_network_within_the_tie_is_recommended():
    rec = recommend(_six_way_tie(), "stability: {min_decay_rate: 0.05, critical_speed_min: 44}\n")
    assert rec is not None
    # best 0.09990 (L3); k_y alone costs 0.09995: 0.05 % above, inside the 0.1 % tie
    assert rec.layout == "k_y" and rec.reduced and rec.network == "L1"
    assert rec.values == {"k_y": 6e6} and rec.units == {"k_y": "N/m"}
    assert rec.cost == 0.09995
    assert rec.improvement_pct == pytest.approx(100 * (0.2 - 0.09995) / 0.2, rel=1e-12)
    assert rec.removed == {"c_s": "0"}
    # what limits it: 3.45e-4 is 98.6 % of 3.5e-4 (active); c_s's bound is gone with c_s
    assert rec.active_constraints == ["defl = 0.000345 (limit 0.00035, active)"]
    assert rec.bounds_hit == []
    assert rec.min_decay_rate_per_s == 0.05 and rec.critical_speed_min_m_s == 44
    text = rec.text()
    assert text.startswith("recommended: k_y (L1 with c_s -> 0): k_y = 6e+06 N/m; cost 0.09995")
    assert "critical speed 86.4 m/s (required 44)" in text
    # more complex networks: L3 is 0.05 % better, within the tie
    assert rec.more_complex == {
        "network": "L3",
        "cost": 0.09990,
        "gain_pct": pytest.approx(100 * (0.09995 - 0.09990) / 0.09995, rel=1e-12),
    }
    json.dumps(rec.as_dict())  # JSON-ready


def test_a_clearly_better_complex_network_wins_and_the_ceiling_is_reported():
    recs = _six_way_tie()
    recs.append(
        _record("L5", "k_y || (c_s -- b_s)", 0.09, {"k_y": 5e6, "c_s": 1e4, "b_s": 300.0}, U)
    )
    ceiling = SimpleNamespace(degree=2, cost=0.081, feasible=True, expression="k || c")
    rec = recommend(recs, "", {2: ceiling})
    assert rec.network == "L5" and not rec.reduced and rec.cost == 0.09
    assert rec.more_complex is None
    assert rec.ceiling["gain_pct"] == pytest.approx(100 * (0.09 - 0.081) / 0.09, rel=1e-12)
    assert (
        "the ceiling (any passive device up to order 2) would add 10 % (0.081 m/s^2, "
        "realised as k || c)" in rec.text()
    )
    # a ceiling the recommendation reaches: nothing to add
    same = SimpleNamespace(degree=3, cost=0.09 * (1 - 1e-5), feasible=True, expression="")
    rec = recommend(recs, "", {3: same})
    assert "adds nothing beyond the tie tolerance" in rec.text()


def test_each_groups_ceiling_is_a_line_naming_the_held_design():
    """Grouped results: one line per group; the records computed with the recommended
    design held are read before those of another held design, which are named."""
    recs = _six_way_tie()
    recs.append(
        _record("L5", "k_y || (c_s -- b_s)", 0.09, {"k_y": 5e6, "c_s": 1e4, "b_s": 300.0}, U)
    )

    def c(degree, cost, held):
        return SimpleNamespace(
            degree=degree, cost=cost, feasible=True, expression="b1 || k1", held_design=held,
            held_basis="recommended",
        )  # fmt: skip

    groups = {
        "primary": {1: c(1, 0.09 * (1 - 1e-5), "L5")},
        "secondary": {2: c(2, 0.081, "L5"), 3: c(3, 0.05, "L1")},
    }
    rec = recommend(recs, "", None, None, groups)
    text = rec.text()
    assert (
        "the ceiling of group primary (any passive device up to order 1, the other groups at "
        "the recommended design's values) adds nothing beyond the tie tolerance" in text
    )
    assert (
        "the ceiling of group secondary (any passive device up to order 2, the other groups "
        "at the recommended design's values) would add 10 % (0.081 m/s^2, realised as "
        "b1 || k1)" in text
    )
    assert [g["group"] for g in rec.group_ceilings] == ["primary", "secondary"]
    # only a record of another held design: used, and its design named
    rec = recommend(recs, "", None, None, {"secondary": {3: c(3, 0.05, "L1")}})
    assert "the other groups at L1's values" in rec.text()
    assert "L1 is not the recommended design: run `lmopt ceiling` again" in rec.text()
    json.dumps(rec.as_dict())


def test_unranked_networks_give_no_recommendation():
    assert recommend([_record("L1", "k_y || c_s", float("nan"), {}, U, rank=None)]) is None


def _net(name, cost, n, reduced_expr="", reduced_network=""):
    extra = {}
    if reduced_expr:
        extra["reduced_expression"] = np.array(reduced_expr)
        extra["reduced_network"] = np.array(reduced_network)
    return SimpleNamespace(
        name=name, best_cost=cost, element_names=[f"e{i}" for i in range(n)], extra=extra
    )


def test_within_a_tie_the_simplest_comes_first():
    # L3 is cheapest by noise; L1 (2 elements) and L2 (3, reduces to 1 element) tie with it
    nets = [_net("L3", 1.0000, 3), _net("L2", 1.0003, 3, "k_y"), _net("L1", 1.0005, 2)]
    groups = _simplest_first(nets)
    assert [[n.name for n in g] for g in groups] == [["L2", "L1", "L3"]]


def test_a_network_is_never_ranked_above_the_simpler_network_it_reduces_to():
    # L4 reduces to L1 but L1's own search ended 1 % higher: L4 joins L1's rank, after it
    nets = [_net("L4", 1.00, 4, "k_y || c_s", "L1"), _net("L2", 1.005, 3), _net("L1", 1.01, 2)]
    groups = _simplest_first(sorted(nets, key=lambda n: n.best_cost))
    assert [[n.name for n in g] for g in groups] == [["L2"], ["L1", "L4"]]


def _stored(**designs):
    """``/nonlinear`` as read_nonlinear reads it, from (values, nonlinear comfort, V_crit nl)."""
    return {
        "ranking": {"order_changes": False, "rank_correlation": 1.0},
        "designs": {
            name: {
                "values": values,
                "nonlinear_comfort": comfort,
                "linear_comfort": comfort / 1.01,
                "comfort_ratio": 1.01,
                "comfort_unit": "m/s^2",
                "nonlinear_critical_speed_m_s": v_nl,
                "linear_critical_speed_m_s": 86.4,
            }
            for name, (values, comfort, v_nl) in designs.items()
        },
    }


def test_nonlinear_verdict_holds_changes_or_cannot_say():
    from lmopt.optimisation.recommendation import nonlinear_verdict

    v1, v3 = {"k_y": 6e6, "c_s": 100.0}, {"k_y": 5.9e6, "c_s": 1e6, "b_s": 1.2}
    same = _stored(baseline=(v1, 0.12, 62.0), L1=(v1, 0.1000, 64.0), L3=(v3, 0.09995, 64.0))
    v = nonlinear_verdict("L1", v1, same, critical_speed_min_m_s=44.0)
    assert v["holds"] is True and v["prefers"] is None  # L3 within the tie tolerance
    assert v["text"] == (
        "holds (ranking unchanged, V_crit 64 m/s nonlinear against 86.4 m/s linear, "
        "comfort x1.01 nonlinear/linear)"
    )
    better = _stored(L1=(v1, 0.1000, 64.0), L3=(v3, 0.0990, 64.0))
    v = nonlinear_verdict("L1", v1, better)
    assert v["holds"] is False and v["prefers"] == "L3"
    assert "would prefer L3, nonlinear comfort 0.099 against 0.1 m/s^2" in v["text"]
    slow = _stored(L1=(v1, 0.1000, 40.0))
    v = nonlinear_verdict("L1", v1, slow, critical_speed_min_m_s=44.0)
    assert v["holds"] is False and "40 m/s is below the required 44 m/s" in v["text"]
    v = nonlinear_verdict("L2", v1, same)
    assert v["holds"] is None and "--network L2" in v["text"]
    v = nonlinear_verdict("L1", {"k_y": 5e6, "c_s": 100.0}, same)
    assert v["holds"] is None and v["text"].startswith("stale")
    railed = _stored(L1=(v1, float("inf"), float("nan")))
    assert nonlinear_verdict("L1", v1, railed)["holds"] is False


def test_recommendation_prints_the_nonlinear_line():
    l1, l3 = _six_way_tie()
    stored = _stored(L1=(l1["values"], 0.1, 64.0), L3=(l3["values"], 0.1, 64.0))
    rec = recommend([l1, l3], "", None, stored)
    assert rec.nonlinear["holds"] is True
    assert "  nonlinear check: holds (ranking unchanged" in rec.text()
    assert rec.as_dict()["nonlinear"]["holds"] is True
