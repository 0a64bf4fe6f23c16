"""Network grammar and admittances, checked against hand-derived formulas."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from twomass import NETWORKS, Y_hand, ky

from lmopt.devices.admittance import Admittance
from lmopt.devices.grammar import parse_expression
from lmopt.devices.networks import network_from_mapping
from lmopt.errors import InputError
from lmopt.io.network_files import network_catalogue, read_network_file

ROOT = Path(__file__).resolve().parents[2]
S_TEST = np.array([0.3 + 2.0j, -1.0 + 15.0j, 40.0j, 7.0 - 120.0j, 2.0 + 0.5j, 1e3j])


@pytest.fixture(scope="module")
def shipped():
    return network_catalogue([ROOT / "networks"])


def test_shipped_networks_are_the_domain_notes_layouts(shipped):
    for name, expr in NETWORKS.items():
        assert shipped[name].expression == expr


@pytest.mark.parametrize("name", list(NETWORKS))
def test_admittance_matches_hand_formula(shipped, name):
    net = shipped[name]
    ref = Y_hand(name, S_TEST)
    tree = net.admittance(S_TEST)
    poly = net.rational()(S_TEST)
    np.testing.assert_allclose(tree, ref, rtol=1e-13)
    np.testing.assert_allclose(poly, ref, rtol=1e-11)


@pytest.mark.parametrize("name", list(NETWORKS))
def test_static_stiffness_is_ky(shipped, name):
    assert shipped[name].static_stiffness() == pytest.approx(ky, rel=1e-12)
    # and the limit itself, numerically
    s = 1e-7j
    assert (s * shipped[name].admittance(s)).real == pytest.approx(ky, rel=1e-6)


@pytest.mark.parametrize("name", list(NETWORKS))
def test_split_reassembles_admittance(shipped, name):
    adm = shipped[name].rational()
    sp = adm.split()
    A, b, c = sp.realisation()
    for s in S_TEST:
        ysp = (c @ np.linalg.solve(s * np.eye(A.shape[0]) - A, b)).item() if A.size else 0.0
        y = sp.b_inf * s + sp.d + sp.k0 / s + ysp
        assert y == pytest.approx(Y_hand(name, s), rel=1e-10)
    assert np.all(np.linalg.eigvals(A).real < 0)  # no pole at 0 left in Y_sp


def test_expected_state_counts(shipped):
    counts = {n: shipped[n].n_states() for n in NETWORKS}
    assert counts == {"L1": 0, "L2": 0, "L3": 1, "L4": 2, "L5": 2, "L6": 2}


def test_y_prime_is_proper_and_inertance_is_d1(shipped):
    # Y'(s) = Y(s)/s: proper for every network; its value at infinity is the inertance
    for name in NETWORKS:
        yp = shipped[name].rational().over_s()
        assert yp.num.size <= yp.den.size
        big = 1e7j
        assert (Y_hand(name, big) / big).real == pytest.approx(
            yp.num[0] / yp.den[0] if yp.num.size == yp.den.size else 0.0, rel=1e-5, abs=1e-3
        )


def test_common_factors_cancel():
    el = {
        "k1": {"type": "spring", "value": 1e5},
        "k2": {"type": "spring", "value": 3e5},
        "b1": {"type": "inerter", "value": 10.0},
        "b2": {"type": "inerter", "value": 30.0},
        "c1": {"type": "damper", "value": 2e3},
        "c2": {"type": "damper", "value": 2e3},
    }
    # two springs in parallel: 4e5 / s, degree 1
    net = network_from_mapping(
        {"name": "p", "expression": "k1 || k2", "elements": {k: el[k] for k in ("k1", "k2")}}
    )
    adm = net.rational()
    assert adm.degree == 1 and adm.num == pytest.approx([4e5]) and adm.den == pytest.approx([1, 0])
    # two inerters in series: 7.5 s
    net = network_from_mapping(
        {"name": "s", "expression": "b1 -- b2", "elements": {k: el[k] for k in ("b1", "b2")}}
    )
    assert net.rational().num == pytest.approx([7.5, 0.0])
    # (k1 -- c1) || (k1 -- c1)-like common pole: identical branches share their pole
    net = network_from_mapping(
        {
            "name": "d",
            "expression": "(k1 -- c1) || (k2 -- c2)",
            "elements": {
                "k1": {"type": "spring", "value": 1e5},
                "c1": {"type": "damper", "value": 2e3},
                "k2": {"type": "spring", "value": 1e5},
                "c2": {"type": "damper", "value": 2e3},
            },
        }
    )
    adm = net.rational()
    assert adm.degree == 1  # 2 k c/(c s + k) after cancellation
    np.testing.assert_allclose(adm(S_TEST), 2 * 1e5 * 2e3 / (2e3 * S_TEST + 1e5), rtol=1e-10)


def test_parse_flattens_and_prints():
    tree = parse_expression("a || (b || c) || (d -- e)")
    assert str(tree) == "a || b || c || (d -- e)"
    assert tree.element_names() == ["a", "b", "c", "d", "e"]


@pytest.mark.parametrize(
    "expr, phrase",
    [
        ("a || (b -- c", "unbalanced"),
        ("a || b)", "unbalanced"),
        ("a || b -- c", "mixed"),
        ("a + b", "unexpected character"),
        ("a ||", "ends"),
        ("", "empty"),
        ("a b", "expected '||' or '--'"),
    ],
)
def test_parse_errors(expr, phrase):
    with pytest.raises(ValueError, match=phrase):
        parse_expression(expr)


def test_undeclared_element_is_input_error():
    with pytest.raises(InputError, match=r"k_q.*not declared"):
        network_from_mapping(
            {
                "name": "x",
                "expression": "k_y || k_q",
                "elements": {"k_y": {"type": "spring", "value": 1}},
            },
            source="x.yaml",
        )


def test_bad_bounds_and_types():
    base = {"name": "x", "expression": "k"}
    with pytest.raises(InputError, match="empty"):
        network_from_mapping(
            {**base, "elements": {"k": {"type": "spring", "value": 1, "bounds": [5, 2]}}}
        )
    with pytest.raises(InputError, match="positive"):
        network_from_mapping({**base, "elements": {"k": {"type": "spring", "value": -1}}})
    with pytest.raises(InputError, match="not one of spring"):
        network_from_mapping({**base, "elements": {"k": {"type": "spirng", "value": 1}}})


def test_values_vector_and_unknown_element(shipped):
    net = shipped["L4"]
    v = net.values_vector({"c_s": 1.0})
    assert v[net.element_names.index("c_s")] == 1.0
    with pytest.raises(KeyError):
        net.values_vector({"nope": 1.0})


def test_network_files_roundtrip(tmp_path):
    f = tmp_path / "X1.yaml"
    f.write_text(
        'name: X1\nexpression: "k || (c -- b)"\nelements:\n'
        "  k: {type: spring, value: 1.0e5}\n  c: {type: damper, value: 2e3}\n"
        "  b: {type: inerter, value: 50}\n"
    )
    net = read_network_file(f)
    assert net.element_names == ["k", "c", "b"]
    assert net.elements[0].value == 1.0e5  # YAML 1.2 float (not the string '1.0e5')
    assert [e.unit for e in net.elements] == ["N/m", "Ns/m", "kg"]


def test_admittance_from_coefficients_normalises():
    adm = Admittance.from_coefficients([2.0, 4.0, 0.0], [2.0, 0.0])
    np.testing.assert_allclose(adm.num, [1.0, 2.0])
    np.testing.assert_allclose(adm.den, [1.0])
