"""lmopt.dynamics.stability_verdict: the stability verdict of a batch from one shared line.

Every verdict is checked against dense eigenvalues of the physical realisation
(``lmopt.dynamics.statespace.physical_poles``): a candidate certified by the line has
every pole left of it, and every other candidate's report is that of ``analyse_batch``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lmopt.devices.batch import rational_batch
from lmopt.dynamics.argument_principle import _Batch, _Path, _PathTable
from lmopt.dynamics.stability import StabilityPrecompute
from lmopt.dynamics.stability_verdict import VERDICT_DELTA
from lmopt.dynamics.statespace import physical_poles
from lmopt.examples.testmodels import flexible_vehicle
from lmopt.io.network_files import network_catalogue
from lmopt.model.location import from_v

ROOT = Path(__file__).resolve().parents[2]
CATALOGUE = network_catalogue([ROOT / "networks"])


def _model(n_flex: float, speed: float):
    m = flexible_vehicle(n_flex, speed)
    ref = CATALOGUE["L1"].rational({"k_y": m.k_primary, "c_s": 1e4})
    return m, StabilityPrecompute(m.M0, m.C0, m.K0, m.V, ref)


# log10 ranges of the element values (N/m, Ns/m, kg): the primary lateral stiffness about
# the vehicle's own (7.77e6 N/m), the rest over the networks' usual ranges
RANGES = {"k_y": (6.6, 7.2), "k_s": (6.0, 8.0), "c_s": (3.0, 5.0), "b_s": (1.0, 3.3)}
RANGES["b_s2"] = RANGES["b_s"]


def _values(net, rng, n: int) -> np.ndarray:
    """Element values log-uniform in RANGES (a first generation of a population)."""
    lo, hi = np.array([RANGES[e.name] for e in net.elements]).T
    return 10 ** rng.uniform(lo, hi, size=(n, lo.size))


def _max_real(m, adm) -> float:
    return float(np.max(physical_poles(m.M0, m.C0, m.K0, from_v(m.V), adm).real))


@pytest.mark.parametrize(
    ("n_flex", "speed", "margin"),
    [
        (0, 30.0, 0.0),
        (0, 70.0, 0.0),
        (0, 70.0, 1.0),
        pytest.param(40, 70.0, 0.0, marks=pytest.mark.slow),
    ],
)
def test_verdict_against_dense_eigenvalues(n_flex, speed, margin):
    """First generations of L1..L6 on the vehicle (17 DOFs, and with 40 bending modes),
    below and above its critical speed, with and without a required decay rate: every
    verdict equals dense eigenvalues; the line certifies all poles left of it; a candidate
    it does not certify gets analyse_batch's report (the pole path's, pole included)."""
    m, pre = _model(n_flex, speed)
    rng = np.random.default_rng(int(speed) + n_flex)
    methods = []
    for name in ("L1", "L2", "L3", "L4", "L5", "L6"):
        rb = rational_batch(CATALOGUE[name], _values(CATALOGUE[name], rng, 24))
        reps = pre.verdict_batch(rb, margin)
        poles = pre.analyse_batch(rb, margin, "auto")
        for q, (rep, ref) in enumerate(zip(reps, poles, strict=True)):
            top = _max_real(m, rb.admittance(q))
            label = (name, q, rep.method, top)
            assert rep.stable == (top < -margin), label
            methods.append(rep.method)
            if rep.method == "line":
                assert rep.sigma_line == pre.verdict_sigma(margin) < 0.0
                assert top < rep.sigma_line, label
                assert np.isnan(rep.pole) and rep.count_right == 0 and rep.n_evaluations > 0
            else:
                assert rep.method == ref.method and rep.stable == ref.stable, label
                assert abs(rep.pole - ref.pole) <= 1e-10 * abs(ref.pole), label
    assert methods.count("line") >= len(methods) // 2, methods
    if speed > 50.0:  # above the critical speed some candidates hunt: the pole path's answer
        assert any(mt != "line" for mt in methods), methods


def test_zero_margin_line_and_a_pole_just_right_of_it():
    """With no margin the line lies at -1e-6 omega_lo (the open left half-plane, with room
    for the argument principle); a margin moves it to -margin, and a design whose least
    damped pole lies between the two is certified stable at margin 0 and is left to the
    pole path (unstable by the margin) otherwise."""
    m, pre = _model(0, 30.0)
    assert pre.verdict_sigma(0.0) == -VERDICT_DELTA * pre.omega_lo
    assert pre.verdict_sigma(0.5) == -0.5
    net = CATALOGUE["L1"]
    rb = rational_batch(net, np.array([[m.k_primary, 3e4]]))
    top = _max_real(m, rb.admittance(0))
    assert top < 0.0
    (at0,) = pre.verdict_batch(rb, 0.0)
    assert at0.method == "line" and at0.stable
    (tight,) = pre.verdict_batch(rb, -top * 1.01)  # the pole lies right of -margin
    assert tight.method != "line" and not tight.stable
    assert abs(tight.pole.real - top) <= 1e-8 * abs(tight.pole)


@pytest.mark.parametrize("numba_on", ["1", "0"])
def test_shared_evaluation_equals_the_per_path_one(monkeypatch, numba_on):
    """``_eval_shared`` (G once per distinct point) equals ``_eval_paths`` (G per point of
    every path) on the same line of several candidates, compiled and numpy ``log f``."""
    if numba_on == "1":
        pytest.importorskip("numba")
    monkeypatch.setenv("LMOPT_NUMBA", numba_on)
    _m, pre = _model(20, 30.0)
    net = CATALOGUE["L4"]
    rb = rational_batch(net, _values(net, np.random.default_rng(3), 5))
    cb = _Batch.of(pre._candidates(rb, list(range(5))))
    sigma = pre.verdict_sigma(0.0)
    u0 = np.linspace(0.0, 12.0, 40)
    paths = [_Path(complex(sigma), pre.omega_lo, False, u0, None, True, k) for k in range(5)]
    tab = _PathTable.of(paths)
    t = np.concatenate([u0, u0[::-1] + 1e-3, u0])
    k = np.repeat([0, 3, 4], u0.size)
    lf1, g1 = pre._eval_shared(cb, tab, t, k)
    lf2, g2 = pre._eval_paths(cb, tab, t, k)
    np.testing.assert_allclose(np.exp(lf1), np.exp(lf2), rtol=1e-12)
    np.testing.assert_allclose(g1, g2, rtol=1e-12)


def test_dense_method_answers_with_the_pole_path():
    """``method="dense"`` gives no line verdicts: analyse_batch's dense reports."""
    _m, pre = _model(0, 30.0)
    net = CATALOGUE["L2"]
    rb = rational_batch(net, _values(net, np.random.default_rng(1), 4))
    reps = pre.verdict_batch(rb, 0.0, "dense")
    assert [r.method for r in reps] == ["dense"] * 4
    for rep, ref in zip(reps, pre.analyse_batch(rb, 0.0, "dense"), strict=True):
        assert rep.pole == ref.pole
    with pytest.raises(ValueError, match="not one of"):
        pre.verdict_batch(rb, 0.0, "quick")


def test_a_far_end_that_overflows_is_left_to_the_pole_path():
    """A damper of 1.7e308 Ns/m puts the line's far end at infinity: that candidate is left
    to the pole path (which answers densely, as analyse_batch does), the others of its
    batch are still certified by the line."""
    m, pre = _model(0, 30.0)
    rb = rational_batch(CATALOGUE["L1"], np.array([[m.k_primary, 1.7e308], [m.k_primary, 2e4]]))
    u_max, _c = pre._far_end(pre._candidates(rb, [0])[0], pre.verdict_sigma(0.0))
    assert u_max == np.inf
    with np.errstate(all="ignore"):
        far, ok = pre.verdict_batch(rb, 0.0)
        (ref,) = pre.analyse_batch(rb.take([0]), 0.0, "auto")
    assert far.method == ref.method != "line" and far.stable == ref.stable
    assert ok.method == "line" and ok.stable
