"""The fast frequency engine inside the costs equals the direct Laplace solve."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from lmopt.config import load_config
from lmopt.model.setup import prepare
from lmopt.optimisation.term_builder import make_evaluator

ROOT = Path(__file__).resolve().parents[2]


def _both(cfg: str):
    setup = prepare(load_config(ROOT / "configs" / cfg))
    opt = setup.config.optimisation
    direct_cfg = replace(setup.config, optimisation=replace(opt, frequency_method="direct"))
    return setup, replace(setup, config=direct_cfg)


@pytest.mark.slow
@pytest.mark.parametrize("cfg", ["vehicle_primary.yaml"])
def test_fast_and_direct_costs_agree_on_shipped_model(cfg):
    fast, direct = _both(cfg)
    rng = np.random.default_rng(5)
    for net in fast.networks:
        ef, ed = make_evaluator(fast, net), make_evaluator(direct, net)
        for _ in range(3):
            lo = np.log10([e.lower for e in net.elements])
            hi = np.log10([e.upper for e in net.elements])
            v = 10 ** rng.uniform(lo, hi)
            v[net.element_names.index("k_y")] = 7.768e6  # fixed in the config
            a, b = ef.evaluate(v), ed.evaluate(v)
            assert a.feasible == b.feasible
            if a.feasible:
                assert a.cost == pytest.approx(b.cost, rel=1e-9)
                for k in b.constraint_values:
                    assert a.constraint_values[k] == pytest.approx(b.constraint_values[k], rel=1e-9)
    # the reported T-gamma term (combination outputs with exact delayed input terms)
    opt = fast.config.optimisation
    for setup_ in (fast,):
        net = setup_.networks[3]
        v = net.defaults.copy()
        v[net.element_names.index("k_y")] = 7.768e6
        tf = make_evaluator(fast, net, cost_terms=opt.report, constraints=False).evaluate(v)
        td = make_evaluator(direct, net, cost_terms=opt.report, constraints=False).evaluate(v)
        assert tf.cost == pytest.approx(td.cost, rel=1e-9)


@pytest.mark.slow
def test_evaluator_fast_stability_equals_dense_on_a_flexible_vehicle():
    """The optimiser's stability check (certified fast pole) vs dense eigenvalues."""
    from lmopt.config import StabilityConfig
    from lmopt.dynamics.location import from_v
    from lmopt.dynamics.stability import StabilityPrecompute
    from lmopt.dynamics.statespace import Output
    from lmopt.examples.testmodels import flexible_vehicle
    from lmopt.io.network_files import network_catalogue
    from lmopt.optimisation.cost_terms.track_rms import TrackRmsCost
    from lmopt.optimisation.costs import DesignModel, WeightedCost
    from lmopt.optimisation.evaluator import DesignEvaluator
    from lmopt.railway.track import erri_b176

    m = flexible_vehicle(40, 30.0)
    loc = from_v(m.V)
    w = np.zeros(m.n)
    w[list(m.dof_names).index("carbody_y")] = 1.0
    outs = (Output("a", "acceleration", weights=w),)
    dm = DesignModel(m.M0, m.C0, m.K0, m.B, loc, outs, tuple(m.input_names))
    term = TrackRmsCost(
        dm,
        [0],
        m.B,
        range(4),
        None,
        m.positions,
        m.speed,
        spectrum=lambda om: erri_b176(om, "low"),
        f_hz=np.logspace(-1, 1.3, 200),
    )
    cost = WeightedCost((term,), (1.0,))
    st = StabilityConfig(min_decay_rate=0.05)
    sp = StabilityPrecompute(m.M0, m.C0, m.K0, loc)
    nets = network_catalogue([ROOT / "networks"])
    rng = np.random.default_rng(2)
    n_checked = 0
    for net in nets.values():
        fast = DesignEvaluator(dm, net, cost, st, fast_stability=sp)
        dense = DesignEvaluator(dm, net, cost, st)
        for _ in range(3):
            lo = np.log10([e.lower for e in net.elements])
            hi = np.log10([e.upper for e in net.elements])
            v = 10 ** rng.uniform(lo, hi)
            v[net.element_names.index("k_y")] = m.k_primary
            a, b = fast.evaluate(v), dense.evaluate(v)
            assert a.feasible == b.feasible
            assert a.margin == pytest.approx(b.margin, rel=1e-6, abs=1e-9)
            if a.feasible:
                assert a.cost == pytest.approx(b.cost, rel=1e-12)
            n_checked += 1
    assert n_checked == 18


@pytest.mark.slow
def test_stored_poles_are_all_physical_poles_even_with_fast_stability(monkeypatch):
    """Large models use the fast stability check; the stored poles must still be complete."""
    import lmopt.optimisation.network_run as oj
    import lmopt.optimisation.term_builder as terms
    from lmopt.dynamics.statespace import physical_poles

    monkeypatch.setattr(terms, "FAST_STABILITY_MIN_DOFS", 1)  # fast path on the 17-DOF vehicle
    setup = prepare(load_config(ROOT / "configs" / "vehicle_primary.yaml"))
    net = setup.networks[0]
    r = oj.optimise_network(setup, net, quick=True)
    assert setup.cache[("stability", setup.points[0].name)] is not None
    m = setup.points[0].model
    ref = physical_poles(m.M, m.C, m.K, setup.location, net.rational(r.best_values))
    assert r.poles.size == ref.size > 2
    np.testing.assert_allclose(np.sort_complex(r.poles), np.sort_complex(ref), rtol=1e-9)


def _random_values(net, rng, n: int, k_y: float | None = None) -> np.ndarray:
    lo = np.log10([e.lower for e in net.elements])
    hi = np.log10([e.upper for e in net.elements])
    V = 10 ** rng.uniform(lo, hi, size=(n, lo.size))
    if k_y is not None:
        V[:, net.element_names.index("k_y")] = k_y
    return V


def _assert_same(a, b, label) -> None:
    assert a.feasible == b.feasible and a.message == b.message, label
    assert a.cost == pytest.approx(b.cost, rel=1e-11), label
    assert a.margin == pytest.approx(b.margin, rel=1e-9, abs=1e-12), label
    assert a.point_costs.keys() == b.point_costs.keys()
    for k in b.point_costs:
        assert a.point_costs[k] == pytest.approx(b.point_costs[k], rel=1e-11), label
    for k in b.constraint_values:
        assert a.constraint_values[k] == pytest.approx(b.constraint_values[k], rel=1e-11)


@pytest.mark.slow
def test_evaluate_batch_equals_evaluate_on_shipped_model():
    """The vehicle config (two operating points, constraints, dense stability on 17 DOFs):
    a batch of candidates, stable and unstable, equals one at a time, and the fast batch
    equals the direct solve."""
    fast, direct = _both("vehicle_primary.yaml")
    rng = np.random.default_rng(8)
    n_feasible = n_infeasible = 0
    for net in fast.networks:
        ev, ed = make_evaluator(fast, net), make_evaluator(direct, net)
        V = _random_values(net, rng, 6)
        V[:3, net.element_names.index("k_y")] = 7.768e6
        batch = ev.evaluate_batch(V)
        for q, v in enumerate(V):
            _assert_same(batch[q], ev.evaluate(v), (net.name, q))
            ref = ed.evaluate(v)
            assert batch[q].feasible == ref.feasible
            assert batch[q].cost == pytest.approx(ref.cost, rel=1e-9)
            n_feasible += ref.feasible
            n_infeasible += not ref.feasible
    assert n_feasible >= 6 and n_infeasible >= 1  # both branches exercised


@pytest.mark.slow
def test_admittance_formed_once_for_every_operating_point(monkeypatch):
    """The vehicle config (three operating points and a stability requirement): one
    Network.rational per candidate one at a time, one rational_batch per batch and no
    Network.rational for its exact rows; the results equal those of points that form the
    admittance themselves."""
    import lmopt.devices.batch as batch_mod
    import lmopt.optimisation.evaluator as problem
    from lmopt.devices.networks import Network

    fast, _ = _both("vehicle_primary.yaml")
    net = fast.networks[3]  # L4
    ev = make_evaluator(fast, net)
    assert len(ev.points) == 3 and len(ev.requirements) == 1
    V = _random_values(net, np.random.default_rng(9), 8)
    V[:, net.element_names.index("k_y")] = 7.768e6
    alone = []
    for v in V:  # each point (and the requirement) on its own, nothing shared
        outs = [(name, w, e.evaluate(v)) for name, w, e in ev.points]
        alone.append(ev._combine(outs, v))
    calls = {"rational": 0, "batch": 0}
    orig_rational, orig_batch = Network.rational, batch_mod.rational_batch

    def counting_rational(self, values=None):
        calls["rational"] += 1
        return orig_rational(self, values)

    def counting_batch(network, values):
        calls["batch"] += 1
        return orig_batch(network, values)

    monkeypatch.setattr(Network, "rational", counting_rational)
    monkeypatch.setattr(problem, "rational_batch", counting_batch)
    for q, v in enumerate(V):
        calls["rational"] = 0
        one = ev.evaluate(v)
        assert calls["rational"] == 1
        _assert_same(one, alone[q], q)
        assert one.violations == pytest.approx(alone[q].violations, rel=1e-12)
    calls["rational"] = 0
    rb = orig_batch(net, V)
    batch = ev.evaluate_batch(V)
    assert calls["batch"] == 1 and calls["rational"] == int((~rb.exact).sum())
    n_feasible = 0
    for q in range(len(V)):
        _assert_same(batch[q], alone[q], q)
        n_feasible += batch[q].feasible
    assert 0 < n_feasible < len(V)


def _assert_same_verdict(a, b, label) -> None:
    """``a`` from evaluate_batch(verdict=True), ``b`` from evaluate: the same cost,
    feasibility, message, point costs and constraint values; a row the shared line
    certified (at its worst point) has no poles and a margin bound no larger than the true
    margin (it may still break a constraint)."""
    assert a.feasible == b.feasible and a.message == b.message, label
    assert a.cost == pytest.approx(b.cost, rel=1e-11), label
    assert a.point_costs.keys() == b.point_costs.keys()
    for k in b.point_costs:
        assert a.point_costs[k] == pytest.approx(b.point_costs[k], rel=1e-11), label
    for k in b.constraint_values:
        assert a.constraint_values[k] == pytest.approx(b.constraint_values[k], rel=1e-11)
    if a.poles.size == 0:  # certified by the line
        assert 0.0 < a.margin <= b.margin, (label, a.margin, b.margin)
    else:
        assert a.margin == pytest.approx(b.margin, rel=1e-9, abs=1e-12), label


@pytest.mark.slow
def test_verdict_batches_keep_costs_and_feasibility():
    """evaluate_batch(verdict=True), as the global stage calls it, on the vehicle config
    (17 DOFs: dense eigenvalues one at a time; three operating points, constraints, a
    stability requirement, min decay rate 0.05 1/s): every row equals evaluate's, stable
    and unstable; most stable rows are certified by the shared line."""
    fast, _ = _both("vehicle_primary.yaml")
    rng = np.random.default_rng(11)
    n_line = n_other = 0
    for net in fast.networks:
        ev = make_evaluator(fast, net)
        V = _random_values(net, rng, 8)
        V[:4, net.element_names.index("k_y")] = 7.768e6
        for q, (a, v) in enumerate(zip(ev.evaluate_batch(V, verdict=True), V, strict=True)):
            _assert_same_verdict(a, ev.evaluate(v), (net.name, q))
            n_line += a.poles.size == 0
            n_other += a.poles.size > 0
    assert n_line >= 12 and n_other >= 1, (n_line, n_other)


@pytest.mark.slow
def test_evaluate_batch_with_fast_stability_on_a_flexible_vehicle():
    """Fast certified stability in batches plus the diagonal-form cost (n = 57)."""
    from lmopt.config import StabilityConfig
    from lmopt.dynamics.location import from_v
    from lmopt.dynamics.stability import StabilityPrecompute
    from lmopt.dynamics.statespace import Output
    from lmopt.examples.testmodels import flexible_vehicle
    from lmopt.io.network_files import network_catalogue
    from lmopt.optimisation.cost_terms.track_rms import TrackRmsCost
    from lmopt.optimisation.costs import DesignModel, WeightedCost
    from lmopt.optimisation.evaluator import DesignEvaluator
    from lmopt.railway.track import erri_b176

    m = flexible_vehicle(40, 30.0)
    loc = from_v(m.V)
    w = np.zeros(m.n)
    w[list(m.dof_names).index("carbody_y")] = 1.0
    outs = (Output("a", "acceleration", weights=w), Output("d0", "device_deflection", device=0))
    dm = DesignModel(m.M0, m.C0, m.K0, m.B, loc, outs, tuple(m.input_names))
    kw = {"spectrum": lambda om: erri_b176(om, "low"), "f_hz": np.logspace(-1, 1.3, 200)}
    term = TrackRmsCost(dm, [0], m.B, range(4), None, m.positions, m.speed, **kw)
    defl = TrackRmsCost(dm, [1], m.B, range(4), None, m.positions, m.speed, **kw)
    cost = WeightedCost((term,), (1.0,))
    sp = StabilityPrecompute(m.M0, m.C0, m.K0, loc)
    nets = network_catalogue([ROOT / "networks"])
    rng = np.random.default_rng(4)
    for net in nets.values():
        ev = DesignEvaluator(
            dm, net, cost, StabilityConfig(min_decay_rate=0.05), [(defl, 0.02)], sp
        )
        dense = DesignEvaluator(dm, net, cost, StabilityConfig(min_decay_rate=0.05), [(defl, 0.02)])
        V = _random_values(net, rng, 5, m.k_primary)
        for q, (a, v) in enumerate(zip(ev.evaluate_batch(V), V, strict=True)):
            _assert_same(a, ev.evaluate(v), (net.name, q))
            b = dense.evaluate(v)
            assert a.feasible == b.feasible
            assert a.margin == pytest.approx(b.margin, rel=1e-6, abs=1e-9)
        for q, (a, v) in enumerate(zip(ev.evaluate_batch(V, verdict=True), V, strict=True)):
            _assert_same_verdict(a, ev.evaluate(v), (net.name, q, "verdict"))
            assert a.feasible == dense.evaluate(v).feasible


def test_one_eigendecomposition_per_operating_point(monkeypatch):
    """make_evaluator: every frequency term and the stability check of an operating point
    come from one eigendecomposition (lmopt.dynamics.frequency.ModalBasis), done once per point for
    all networks; the stability engine does none of its own."""
    import scipy.linalg as sla

    import lmopt.optimisation.term_builder as oj

    monkeypatch.setattr(oj, "FAST_STABILITY_MIN_DOFS", 1)  # fast path on the 17-DOF vehicle
    calls: list[int] = []
    eig, seig = np.linalg.eig, sla.eig

    def counting(a, *args, **kw):
        if np.ndim(a) == 2 and a.shape[0] > 20:  # the model-sized ones (2n = 34)
            calls.append(a.shape[0])
        return eig(a, *args, **kw)

    def counting_scipy(a, *args, **kw):
        calls.append(-a.shape[0])
        return seig(a, *args, **kw)

    monkeypatch.setattr(np.linalg, "eig", counting)
    monkeypatch.setattr(sla, "eig", counting_scipy)
    setup = prepare(load_config(ROOT / "configs" / "vehicle_primary.yaml"))
    for net in setup.networks:
        make_evaluator(setup, net)
    n = setup.points[0].model.n
    # one per point, none in the stability engine; plus the stability engine's own of the
    # speed-parametric model at stability.critical_speed_min (stability only, no cost terms)
    extra = [-2 * n] if setup.config.stability.critical_speed_min is not None else []
    assert calls == [2 * n] * len(setup.points) + extra
    for point in setup.points:
        sp = oj.fast_stability(setup, point)
        assert sp.available and sp.shared_modes
        engines = [
            t.engine
            for (kind, name, *_), t in setup.cache.items()
            if kind == "term" and name == point.name and hasattr(t, "engine")
        ]
        assert engines and all(e._fast.shared_basis for e in engines)
        assert ("basis", point.name) not in setup.cache  # dropped after use


@pytest.mark.slow
def test_points_prepared_in_parallel_threads_equal_one_after_the_other(monkeypatch):
    """prepare_points with threads (as for a large model) builds the same precomputes:
    every network's evaluation is bit-identical to the sequential preparation's."""
    import lmopt.optimisation.term_builder as terms

    monkeypatch.setattr(terms, "FAST_STABILITY_MIN_DOFS", 1)
    seq = prepare(load_config(ROOT / "configs" / "vehicle_primary.yaml"))
    terms.prepare_points(seq, threads=1)
    monkeypatch.setattr(terms, "PARALLEL_PREPARE_MIN_DOFS", 1)
    par = prepare(load_config(ROOT / "configs" / "vehicle_primary.yaml"))
    threads: set[str] = set()
    real = terms.prepare_point

    def recording(setup, point):
        import threading

        threads.add(threading.current_thread().name)
        return real(setup, point)

    monkeypatch.setattr(terms, "prepare_point", recording)
    terms.prepare_points(par, threads=3)
    assert len(par.points) == 3 and all(t.startswith("lmopt-prepare") for t in threads)
    rng = np.random.default_rng(7)
    for a, b in zip(seq.networks, par.networks, strict=True):
        V = _random_values(a, rng, 3, None)
        ea, eb = make_evaluator(seq, a), make_evaluator(par, b)
        for v in V:
            x, y = ea.evaluate(v), eb.evaluate(v)
            assert (x.cost, x.margin, x.feasible) == (y.cost, y.margin, y.feasible)


@pytest.mark.slow
def test_small_model_whose_stability_precompute_fails_keeps_dense_batches(monkeypatch):
    """A precompute that cannot be built for a small model (here forced to raise) leaves
    its batches on dense eigenvalues, verdict or not, equal to one at a time; a large
    model's failure is still raised."""
    import lmopt.dynamics.stability as stability

    def refuse(self, *args, **kwargs):
        raise np.linalg.LinAlgError("forced")

    monkeypatch.setattr(stability.StabilityPrecompute, "__init__", refuse)
    fast, _ = _both("vehicle_primary.yaml")
    net = fast.networks[1]
    ev = make_evaluator(fast, net)
    assert all(e.verdict_stability is None for _, _, e in ev.points)
    V = _random_values(net, np.random.default_rng(2), 4, 7.768e6)
    for q, (a, v) in enumerate(zip(ev.evaluate_batch(V, verdict=True), V, strict=True)):
        _assert_same(a, ev.evaluate(v), q)
    import lmopt.optimisation.term_builder as terms

    monkeypatch.setattr(terms, "FAST_STABILITY_MIN_DOFS", 1)
    with pytest.raises(np.linalg.LinAlgError, match="forced"):
        make_evaluator(_both("vehicle_primary.yaml")[0], net)
