"""Enumeration of series-parallel networks: counts, names, admittances, containment."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from lmopt.devices.containment import canonical_key, contained_networks, reduce_network
from lmopt.devices.enumeration import DEFAULT_BOUNDS, count_networks, enumerate_networks
from lmopt.devices.networks import Element
from lmopt.errors import InputError

# /work/shared/domain-notes.md section 2 (derived there by two independent methods)
ALL = [3, 12, 56, 312, 1896, 12412]
IRREDUCIBLE = [3, 6, 20, 90, 432, 2202]
A000084 = [1, 2, 4, 10, 24, 66, 180]


def test_counts_match_the_published_numbers():
    assert [count_networks(n, irreducible=False) for n in range(1, 7)] == ALL
    assert [count_networks(n) for n in range(1, 7)] == IRREDUCIBLE
    assert [count_networks(n, kinds=1, irreducible=False) for n in range(1, 8)] == A000084


def test_enumerate_lists_up_to_n_elements_cumulatively():
    nets = enumerate_networks(4)
    assert len(nets) == sum(IRREDUCIBLE[:4])
    assert len({n.name for n in nets}) == len(nets)
    sizes = [int(n.name[1 : n.name.index("-")]) for n in nets]
    assert sizes == sorted(sizes)  # by increasing element count
    assert len(enumerate_networks(4, irreducible=False)) == sum(ALL[:4])
    identical = enumerate_networks(
        7, {"spring": 7, "damper": 0, "inerter": 0}, irreducible=False, min_elements=7
    )
    assert len(identical) == A000084[6]


def _brute_force(n: int) -> set[str]:
    """Every network of n typed elements by ordered binary composition, canonicalised
    by flattening and sorting strings (an implementation independent of the module)."""

    def split_top(s: str) -> list[str]:
        out, depth, cur = [], 0, ""
        for ch in s:
            if ch == "|" and depth == 0:
                out.append(cur)
                cur = ""
                continue
            depth += ch == "("
            depth -= ch == ")"
            cur += ch
        return [*out, cur]

    def canon2(t) -> str:
        # as canon, but splits only at the top level of the flattened group
        if isinstance(t, str):
            return t
        op, a, b = t
        parts: list[str] = []
        for c in (a, b):
            s = canon2(c)
            if not isinstance(c, str) and c[0] == op:
                parts += split_top(s[2:-1])
            else:
                parts.append(s)
        return f"{op}({'|'.join(sorted(parts))})"

    trees: dict[int, list] = {1: ["k", "c", "b"]}
    for m in range(2, n + 1):
        trees[m] = [
            (op, a, b) for i in range(1, m) for a in trees[i] for b in trees[m - i] for op in "PS"
        ]
    return {canon2(t) for t in trees[n]}


def _strip_names(net) -> str:
    """The enumerated network as the brute force's canonical string."""

    def walk(node) -> str:
        if node.op == "element":
            return node.name[0]
        op = "P" if node.op == "parallel" else "S"
        return f"{op}({'|'.join(sorted(walk(c) for c in node.children))})"

    return walk(net.tree)


def _reducible(s: str) -> bool:
    # a group with two equal leaves among its direct children
    depth_groups: list[list[str]] = []
    token = ""
    for ch in s:
        if ch == "(":
            depth_groups.append([])
            token = ""
        elif ch in "|)":
            if token:
                depth_groups[-1].append(token)
            token = ""
            if ch == ")":
                leaves = [x for x in depth_groups.pop() if len(x) == 1]
                if len(leaves) != len(set(leaves)):
                    return True
        elif ch in "kcb" and token == "":
            token = ch
        else:
            token = ""  # part of P( or S(
    return False


@pytest.mark.parametrize("n", [2, 3, 4])
def test_the_enumerated_set_equals_a_brute_force_enumeration(n):
    brute = _brute_force(n)
    assert len(brute) == ALL[n - 1]
    listed = {_strip_names(x) for x in enumerate_networks(n, irreducible=False, min_elements=n)}
    assert listed == brute
    irreducible = {s for s in brute if not _reducible(s)}
    assert len(irreducible) == IRREDUCIBLE[n - 1]
    assert {_strip_names(x) for x in enumerate_networks(n, min_elements=n)} == irreducible


def test_names_are_stable_and_readable():
    nets = {n.name: n for n in enumerate_networks(4)}
    assert nets["E1-001"].expression == "k1"
    assert nets["E2-004"].expression == "k1 -- c1"
    assert nets["E3-014"].expression == "k1 -- (c1 || b1)"
    # per-type limits and the parallel spring leave gaps, never renumber
    limited = {n.name: n for n in enumerate_networks(4, {"inerter": 0})}
    assert limited["E3-012"].expression == "k1 -- (k2 || c1)"
    assert "E3-014" not in limited
    for name, net in limited.items():
        assert nets[name].expression == net.expression
    with_ky = {n.name: n for n in enumerate_networks(4, parallel_with="k_y")}
    assert with_ky["E3-014"].expression == "k_y || (k1 -- (c1 || b1))"
    assert "E1-001" not in with_ky  # k_y || k1 is one spring
    assert "E2-001" not in with_ky  # k_y || k1 || c1 reduces to k_y || c1
    for name, net in with_ky.items():
        assert net.expression.startswith("k_y || ")
        assert canonical_key(net) != canonical_key(nets[name])


def test_per_type_limits_hold_and_every_element_has_the_default_bounds():
    nets = enumerate_networks(5, {"spring": 2, "damper": 2, "inerter": 1})
    assert nets
    for net in nets:
        kinds = [e.kind for e in net.elements]
        assert kinds.count("spring") <= 2
        assert kinds.count("damper") <= 2
        assert kinds.count("inerter") <= 1
        for e in net.elements:
            lo, hi = DEFAULT_BOUNDS[e.kind]
            assert (e.lower, e.upper) == (lo, hi)
            assert e.value == {"spring": 1e5, "damper": 1e4, "inerter": 1e2}[e.kind]
            assert e.name[0] == {"spring": "k", "damper": "c", "inerter": "b"}[e.kind]
    ky = Element("k_y", "spring", 2.55e5, 1e4, 1e7)
    for net in enumerate_networks(2, parallel_with=ky):
        assert net.elements[0] == ky


def test_bad_limits_are_input_errors():
    with pytest.raises(InputError, match="max_elements"):
        enumerate_networks(0)
    with pytest.raises(InputError, match="max_elements"):
        enumerate_networks(9)
    with pytest.raises(InputError, match="'dampers' is not one of"):
        enumerate_networks(3, {"dampers": 1})
    with pytest.raises(InputError, match="whole number"):
        enumerate_networks(3, {"damper": -1})
    with pytest.raises(InputError, match="parallel_with"):
        enumerate_networks(3, parallel_with="k1")


# Directly coded admittances Y(s) (Ns/m) of sample networks, element values by name
HAND = {
    "E1-003": lambda s, v: v["b1"] * s,
    "E2-001": lambda s, v: v["k1"] / s + v["c1"],
    "E2-006": lambda s, v: 1 / (1 / v["c1"] + 1 / (v["b1"] * s)),
    "E3-004": lambda s, v: v["k1"] / s + 1 / (1 / v["c1"] + 1 / (v["b1"] * s)),
    "E3-014": lambda s, v: 1 / (s / v["k1"] + 1 / (v["c1"] + v["b1"] * s)),
    "E3-016": lambda s, v: 1 / (1 / v["c1"] + 1 / (v["k1"] / s + v["b1"] * s)),
}


def test_sample_admittances_equal_hand_built_formulas():
    nets = {n.name: n for n in enumerate_networks(4)}
    four = [n for n in nets.values() if n.name.startswith("E4-")]
    # E4 samples: find them by expression, then check the name-independent formula
    by_expr = {n.expression: n for n in four}
    hand4 = {
        "k1 -- (c1 || (k2 -- b1))": lambda s, v: (
            1 / (s / v["k1"] + 1 / (v["c1"] + 1 / (s / v["k2"] + 1 / (v["b1"] * s))))
        ),
        "(k1 || c1) -- (k2 || b1)": lambda s, v: (
            1 / (1 / (v["k1"] / s + v["c1"]) + 1 / (v["k2"] / s + v["b1"] * s))
        ),
        "k1 || c1 || (k2 -- b1)": lambda s, v: (
            v["k1"] / s + v["c1"] + 1 / (s / v["k2"] + 1 / (v["b1"] * s))
        ),
    }
    rng = np.random.default_rng(3)
    s = 1j * np.logspace(-1, 3, 9) + 0.3
    cases = [(nets[k], f) for k, f in HAND.items()] + [(by_expr[k], f) for k, f in hand4.items()]
    for net, formula in cases:
        vals = {e.name: e.lower * (e.upper / e.lower) ** rng.random() for e in net.elements}
        want = formula(s, vals)
        np.testing.assert_allclose(net.admittance(s, vals), want, rtol=1e-12)
        np.testing.assert_allclose(net.rational(vals)(s), want, rtol=1e-7)


def test_limits_reduce_to_the_expected_networks():
    nets = {n.name: n for n in enumerate_networks(3, parallel_with="k_y")}
    red = reduce_network(nets["E3-014"], {"k1": "infinite"})  # k_y || (k1 -- (c1 || b1))
    assert red.key == canonical_key(nets["E2-003"])  # k_y || c1 || b1
    assert red.fate == {"k_y": "kept", "k1": "upper", "c1": "kept", "b1": "kept"}
    red = reduce_network(nets["E3-012"], {"k1": "infinite"})  # k_y || (k1 -- (k2 || c1))
    assert red.key == canonical_key(nets["E1-002"])  # k_y || k2 || c1 -> k_y || c1
    assert red.fate["k2"] == "lower"  # merged into k_y, which keeps its (fixed) value
    assert reduce_network(nets["E2-004"], {"k1": "zero"}).order == ("k_y",)  # k_y alone


def _wide(net, lower=1e-10, upper=1e10):
    lo = np.array([e.lower for e in net.elements]) * lower
    hi = np.array([e.upper for e in net.elements]) * upper
    return lo, hi


def test_contained_networks_map_values_to_the_same_admittance_in_the_limit():
    nets = enumerate_networks(4, parallel_with="k_y")
    by = {n.name: n for n in nets}
    found = contained_networks(nets)
    rng = np.random.default_rng(7)
    s = 1j * np.logspace(-1, 2.5, 7) + 0.5
    n_checked = 0
    for net in nets:
        for c in found[net.name]:
            small = by[c.smaller]
            assert len(small.elements) < len(net.elements)
            sv = [e.lower * (e.upper / e.lower) ** rng.random() for e in small.elements]
            lo, hi = _wide(net)
            big = c.map_values(sv, lo, hi)
            kept = [i for i, j in enumerate(c.source) if j is not None]
            np.testing.assert_array_equal(big[kept], np.array(sv)[[c.source[i] for i in kept]])
            np.testing.assert_allclose(net.admittance(s, big), small.admittance(s, sv), rtol=1e-6)
            n_checked += 1
    assert n_checked > 300
    # every network of 2..4 elements contains at least one smaller listed network
    for net in nets:
        if len(net.elements) > 2:
            assert found[net.name], net.expression


def test_map_values_stays_inside_the_bounds():
    nets = enumerate_networks(3)
    by = {n.name: n for n in nets}
    for name, cs in contained_networks(nets).items():
        net = by[name]
        lo = np.array([e.lower for e in net.elements])
        hi = np.array([e.upper for e in net.elements])
        for c in cs:
            small = by[c.smaller]
            big = c.map_values([e.upper * 10 for e in small.elements], lo, hi)
            assert np.all(big >= lo) and np.all(big <= hi)


def test_reducible_networks_collapse_to_irreducible_ones():
    reducible = [n for n in enumerate_networks(3, irreducible=False) if n.name.startswith("R")]
    keys = {canonical_key(n): n for n in enumerate_networks(3)}
    for net in reducible:
        red = reduce_network(net, {})
        assert red.n_elements < len(net.elements)
        small = keys[red.key]
        assert Counter(e.kind for e in small.elements) <= Counter(e.kind for e in net.elements)


def test_named_networks_contain_each_other_by_element_name():
    from lmopt.devices.networks import network_from_mapping

    el = {
        "k_y": {"type": "spring", "value": 2.55e5},
        "k_s": {"type": "spring", "value": 2.99e5},
        "c_s": {"type": "damper", "value": 5.2e4},
        "b_s": {"type": "inerter", "value": 6.67e3},
        "b_s2": {"type": "inerter", "value": 4e3},
    }
    exprs = {
        "L1": "k_y || c_s",
        "L2": "k_y || c_s || b_s",
        "L3": "k_y || (c_s -- b_s)",
        "L4": "k_y || (k_s -- (c_s || b_s))",
        "L5": "k_y || (c_s -- (k_s || b_s))",
        "L6": "k_y || b_s2 || (c_s -- (k_s || b_s))",
    }
    nets = []
    for name, expr in exprs.items():
        used = {
            k: v for k, v in el.items() if k in expr.replace("(", " ").replace(")", " ").split()
        }
        nets.append(network_from_mapping({"name": name, "expression": expr, "elements": used}))
    pairs = {
        (c.larger, c.smaller, c.element, c.limit)
        for cs in contained_networks(nets).values()
        for c in cs
    }
    assert {
        ("L2", "L1", "b_s", "zero"),
        ("L3", "L1", "b_s", "infinite"),
        ("L4", "L2", "k_s", "infinite"),
        ("L5", "L1", "k_s", "infinite"),
        ("L5", "L3", "k_s", "zero"),
        ("L6", "L5", "b_s2", "zero"),
    } <= pairs


def test_an_enumeration_spec_is_checked_key_by_key():
    from lmopt.devices.enumeration import enumeration_spec

    spec = enumeration_spec(
        {
            "max_elements": 3,
            "max_per_type": {"spring": 1},
            "parallel_with": {"name": "k_y", "value": 2.55e5, "bounds": [1e4, 1e7]},
            "bounds": {"inerter": [1.0, 2e4], "damper": [1e5, 1e7]},
        },
        file="c.yaml",
        key="networks[1].enumerate",
    )
    nets = spec.networks()
    assert nets and all(n.elements[0].value == 2.55e5 for n in nets)
    assert all(sum(e.kind == "spring" for e in n.elements) <= 2 for n in nets)
    b = [e for n in nets for e in n.elements if e.kind == "inerter"]
    assert b and all((e.lower, e.upper, e.value) == (1.0, 2e4, 1e2) for e in b)
    c = [e for n in nets for e in n.elements if e.kind == "damper"]  # 1e4 is outside
    assert c and all(e.value == pytest.approx(np.sqrt(1e12)) for e in c)
    named = enumeration_spec({"max_elements": 2, "parallel_with": "k_y"})
    ky = Element("k_y", "spring", 7.768e6, 1e5, 1e8)
    assert named.networks(ky)[0].elements[0] is ky
    bad = [
        ({"max_element": 3}, "networks.enumerate.max_element", "did you mean 'max_elements'"),
        ({}, "networks.enumerate.max_elements", "give 'max_elements'"),
        ({"max_elements": 30}, "networks.enumerate.max_elements", "1..7"),
        ({"max_elements": 3, "max_per_type": {"spring": 1.5}}, "max_per_type.spring", "whole"),
        ({"max_elements": 3, "bounds": {"damper": [10, 1]}}, "bounds.damper", "lower < upper"),
        ({"max_elements": 3, "parallel_with": 5}, "parallel_with", "spring's name"),
        ({"max_elements": 3, "parallel_with": {"name": "k_y", "value": -1}}, "value", "positive"),
    ]
    for data, key, text in bad:
        with pytest.raises(InputError, match=text) as exc:
            enumeration_spec(data, file="c.yaml", key="networks.enumerate")
        assert exc.value.file == "c.yaml" and exc.value.key.endswith(key), exc.value.key


def _static_stiffness(node, values) -> float:
    """lim s->0 s Y(s) from the tree: springs are stiffnesses, dampers and inerters carry no
    static force (zero stiffness), parallel stiffnesses add, series ones add reciprocally."""
    if node.op == "element":
        name = node.name
        return values[name] if name.startswith("k") else 0.0
    parts = [_static_stiffness(c, values) for c in node.children]
    if node.op == "parallel":
        return sum(parts)
    return 0.0 if 0.0 in parts else 1.0 / sum(1.0 / p for p in parts)


def test_every_rational_admittance_matches_the_tree_and_keeps_the_static_stiffness():
    # the rational form must keep an exact pole at s = 0 (the static stiffness): a rounding
    # residue there once made it a pole at -3e-15 rad/s and turned H2 costs into 0
    ky = Element("k_y", "spring", 2.55e5, 1e4, 1e7)
    rng = np.random.default_rng(11)
    s = 1j * np.logspace(-1, 3, 7) + 0.1
    exposed = [ky.value, 3.444e7, 6.813, 6813.0, 1.468e5]  # E4-049's values then
    for net in enumerate_networks(4, parallel_with=ky):
        draws = [
            [ky.value] + [e.lower * (e.upper / e.lower) ** rng.random() for e in net.elements[1:]]
            for _ in range(3)
        ]
        if net.expression == "k_y || (k1 -- b1 -- (k2 || c1))":
            draws.append(exposed)
        for v in draws:
            adm = net.rational(v)
            np.testing.assert_allclose(adm(s), net.admittance(s, v), rtol=1e-6, err_msg=net.name)
            split = adm.split()
            want = _static_stiffness(net.tree, dict(zip(net.element_names, v, strict=True)))
            assert split.k0 == pytest.approx(want, rel=1e-6), (net.name, v)
            if split.n_states:  # the strictly proper part has no pole at (or next to) 0
                assert np.min(np.abs(np.roots(split.den_sp))) > 1e-6, (net.name, v)
