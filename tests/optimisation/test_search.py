"""The optimise path against analytic optima and independent cost computations."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from scipy.linalg import solve_continuous_lyapunov
from twomass import C0, K0, M0, B, D_hand, Y_hand, cs, ky

from lmopt.cli.main import main
from lmopt.config import load_config
from lmopt.io.results import read_results
from lmopt.model.setup import prepare
from lmopt.optimisation.evaluator import DesignEvaluator
from lmopt.optimisation.search import baseline_cost
from lmopt.optimisation.term_builder import build_cost, design_model

ROOT = Path(__file__).resolve().parents[2]


def _tmd_config(tmp_path: Path, mu: float) -> Path:
    """Undamped primary (m_p, k_p) with a TMD of mass mu m_p attached by k || c."""
    mp, kp = 1000.0, 1.0e5
    ma = mu * mp
    np.savez(
        tmp_path / "tmd.npz",
        M=np.diag([mp, ma]),
        C=np.zeros((2, 2)),
        K=np.array([[kp, 0.0], [0.0, 0.0]]),  # the absorber mass is free: K0 singular
        B=np.array([[1.0], [0.0]]),
        V=np.array([[1.0], [-1.0]]),
    )
    (tmp_path / "networks").mkdir()
    (tmp_path / "networks" / "TMD.yaml").write_text(
        "name: TMD\nexpression: 'k || c'\nelements:\n"
        "  k: {type: spring, value: 4.0e3, bounds: [1.0e3, 2.0e4]}\n"
        "  c: {type: damper, value: 100.0, bounds: [10.0, 2.0e3]}\n"
    )
    cfg = {
        "name": "tmd",
        "model": {
            "file": "tmd.npz",
            "M": "M",
            "C": "C",
            "K": "K",
            "B": "B",
            "dof_names": ["primary", "absorber"],
            "input_names": ["F"],
        },
        "location": {"V": "V"},
        "networks": ["TMD"],
        "outputs": [{"name": "xp", "kind": "displacement", "dofs": {"primary": 1.0}}],
        "optimisation": {
            "seed": 3,
            "cost": {"type": "h2", "outputs": ["xp"], "inputs": {"F": 1.0}},
            "global": {"algorithm": "GN_DIRECT_L", "max_evaluations": 300},
            "local": {
                "algorithm": "LN_BOBYQA",
                "max_evaluations": 2000,
                "xtol_rel": 1e-12,
                "ftol_rel": 1e-15,
            },
        },
    }
    path = tmp_path / "tmd.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


@pytest.mark.parametrize("mu", [0.02, 0.05, 0.1])
def test_tuned_mass_damper_matches_warburton(tmp_path, mu):
    cfg = _tmd_config(tmp_path, mu)
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["optimise", str(cfg), "-o", str(out), "-j", "1"])
    assert r.exit_code == 0, r.output
    res = read_results(out / "tmd.h5").networks["TMD"]
    k, c = res.best_values
    mp, kp, ma = 1000.0, 1.0e5, mu * 1000.0
    wp, wa = np.sqrt(kp / mp), np.sqrt(k / ma)
    f_opt = np.sqrt(1 + mu / 2) / (1 + mu)  # Warburton 1982, force input, displacement
    z_opt = np.sqrt(mu * (1 + 3 * mu / 4) / (4 * (1 + mu) * (1 + mu / 2)))
    assert wa / wp == pytest.approx(f_opt, rel=1e-3)
    assert c / (2 * ma * wa) == pytest.approx(z_opt, rel=1e-3)
    assert res.status == "converged"


@pytest.mark.slow
def test_h2_by_lyapunov_equals_frequency_integral():
    setup = prepare(load_config(ROOT / "configs" / "two_mass.yaml"))
    cost = build_cost(setup)
    for net in setup.networks:
        ev = DesignEvaluator(design_model(setup), net, cost, setup.config.stability)
        h2 = ev.evaluate(net.defaults).cost
        # E[x1^2] = (1/pi) int_0^inf sum_i |H_1i(jw)|^2 W_i dw, from the hand dynamic stiffness
        w = np.logspace(-3, 5, 40001)
        g = np.empty(w.size)
        for k, wk in enumerate(w):
            s = 1j * wk
            name = net.name
            X = np.linalg.solve(D_hand(s, Y_hand(name, s)), B)
            g[k] = np.sum(np.abs(X[0]) ** 2)
        ref = np.sqrt(np.trapezoid(g * w, np.log(w)) / np.pi)
        assert h2 == pytest.approx(ref, rel=1e-6), net.name


def test_baseline_cost_equals_independent_lyapunov():
    setup = prepare(load_config(ROOT / "configs" / "two_mass.yaml"))
    got = baseline_cost(setup)
    # L1 between the masses, written by hand as a 4-state system
    Lm = np.array([[1.0, -1.0], [-1.0, 1.0]])
    Mi = np.linalg.inv(M0)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ (K0 + ky * Lm), -Mi @ (C0 + cs * Lm)]])
    Bs = np.vstack([np.zeros((2, 2)), Mi @ B])
    P = solve_continuous_lyapunov(A, -Bs @ Bs.T)
    assert got == pytest.approx(np.sqrt(P[0, 0]), rel=1e-10)


@pytest.mark.slow
def test_stored_best_cost_equals_fresh_evaluation(tmp_path):
    shutil.copytree(ROOT / "configs" / "two_mass", tmp_path / "two_mass")
    cfg = tmp_path / "two_mass.yaml"
    shutil.copy(ROOT / "configs" / "two_mass.yaml", cfg)
    r = CliRunner().invoke(
        main, ["optimise", str(cfg), "-o", str(tmp_path / "o"), "--quick", "-j", "1"]
    )
    assert r.exit_code == 0, r.output
    f = read_results(tmp_path / "o" / "two_mass.h5")
    setup = prepare(load_config(cfg))
    cost = build_cost(setup)
    base = baseline_cost(setup)
    for net in setup.networks:
        nr = f.networks[net.name]
        ev = DesignEvaluator(design_model(setup), net, cost, setup.config.stability)
        assert ev.evaluate(nr.best_values).cost == pytest.approx(nr.best_cost, rel=1e-12)
        assert nr.baseline_cost == pytest.approx(base, rel=1e-12)
        assert nr.best_cost == pytest.approx(np.min(nr.history_cost), rel=0)
        assert nr.improvement_pct == pytest.approx(100 * (base - nr.best_cost) / base, rel=1e-12)
        # fixed element k_y stayed at its default in every evaluation
        i = net.element_names.index("k_y")
        assert np.all(nr.history_values[:, i] == ky)
        # bounds respected
        assert np.all(nr.history_values >= nr.lower * (1 - 1e-12))
        assert np.all(nr.history_values <= nr.upper * (1 + 1e-12))
        # stored poles are the optimum's physical poles
        fresh = ev.evaluate(nr.best_values).poles
        np.testing.assert_allclose(np.sort_complex(nr.poles), np.sort_complex(fresh), rtol=1e-9)


def test_psd_rms_with_constant_psd_matches_h2(tmp_path):
    """A flat one-sided PSD 2W per Hz over a wide band reproduces the white-noise H2 value."""
    shutil.copytree(ROOT / "configs" / "two_mass", tmp_path / "two_mass")
    data = yaml.safe_load((ROOT / "configs" / "two_mass.yaml").read_text())
    data["optimisation"]["cost"] = {
        "type": "psd_rms",
        "outputs": ["x1"],
        "inputs": {"Fs1": 2.0, "Fs2": 2.0},
        "f_min_hz": 1e-3,
        "f_max_hz": 1e3,
        "n_frequencies": 20000,
    }
    cfg = tmp_path / "psd.yaml"
    cfg.write_text(yaml.safe_dump(data))
    setup = prepare(load_config(cfg))
    psd = baseline_cost(setup)
    ref = baseline_cost(prepare(load_config(ROOT / "configs" / "two_mass.yaml")))
    assert psd == pytest.approx(ref, rel=1e-5)


def test_time_cost_step_peak_matches_lsim(tmp_path):
    import scipy.signal as sig

    shutil.copytree(ROOT / "configs" / "two_mass", tmp_path / "two_mass")
    data = yaml.safe_load((ROOT / "configs" / "two_mass.yaml").read_text())
    data["optimisation"]["cost"] = {
        "type": "time",
        "outputs": ["x1"],
        "inputs": {"Fs1": 1e4},
        "signal": "step",
        "metric": "peak",
        "duration_s": 3.0,
        "dt_s": 1e-3,
    }
    cfg = tmp_path / "t.yaml"
    cfg.write_text(yaml.safe_dump(data))
    setup = prepare(load_config(cfg))
    got = baseline_cost(setup)
    Lm = np.array([[1.0, -1.0], [-1.0, 1.0]])
    Mi = np.linalg.inv(M0)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ (K0 + ky * Lm), -Mi @ (C0 + cs * Lm)]])
    Bs = np.vstack([np.zeros((2, 1)), Mi @ B[:, [0]]])
    t = np.arange(0, 3.0 + 5e-4, 1e-3)
    _, y = sig.step((A, Bs, np.array([[1.0, 0, 0, 0]]), np.zeros((1, 1))), T=t)
    assert got == pytest.approx(1e4 * np.max(np.abs(y)), rel=1e-8)


# ----------------------------------------------------------------------------- starts (issue 23.3)


def test_the_default_start_is_the_geometric_mean_of_the_bounds(tmp_path):
    import math
    import shutil

    import yaml

    from lmopt.config import load_config
    from lmopt.errors import InputError
    from lmopt.io.network_files import network_catalogue
    from lmopt.optimisation.term_builder import element_plan

    root = Path(__file__).resolve().parents[2]
    nets = network_catalogue([root / "networks"])
    cfg = load_config(root / "configs" / "vehicle_primary.yaml")
    plan = element_plan(cfg, nets["L4"])  # k_y, k_s, c_s, b_s; bounds from the config
    expected = [math.sqrt(1e6 * 2e7), math.sqrt(1e5 * 1e8), math.sqrt(1e2 * 1e6),
                math.sqrt(1.0 * 2e4)]  # fmt: skip
    np.testing.assert_allclose(plan.start, expected, rtol=1e-12)
    assert np.all(plan.start >= plan.lower) and np.all(plan.start <= plan.upper)
    # a start the config gives is used; outside the bounds it is bad input naming the key
    shutil.copytree(root / "configs" / "vehicle", tmp_path / "vehicle")
    data = yaml.safe_load((root / "configs" / "vehicle_primary.yaml").read_text())
    data["optimisation"]["start"] = {"c_s": 2.0e4}
    data["optimisation"]["per_network"] = {"L4": {"start": {"b_s": 50.0}}}
    (tmp_path / "v.yaml").write_text(yaml.safe_dump(data))
    plan = element_plan(load_config(tmp_path / "v.yaml"), nets["L4"])
    assert plan.start[2] == 2.0e4 and plan.start[3] == 50.0
    data["optimisation"]["start"] = {"c_s": 5.0e6}
    (tmp_path / "v.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(InputError, match=r"outside its bounds") as err:
        element_plan(load_config(tmp_path / "v.yaml"), nets["L4"])
    assert err.value.key == "optimisation.start.c_s"


def test_a_feasible_earlier_point_is_the_incumbent_of_a_stage_from_its_first_record():
    from lmopt.optimisation.search import _incumbent, _with_incumbent

    seen = []
    report = _with_incumbent(lambda n, best, final=False: seen.append(best), 0.12)
    report(1, 1e12)  # the stage's first evaluation is infeasible: the warm start stands
    report(2, 0.11)
    assert seen == [0.12, 0.11]
    assert _incumbent([1e12, 0.3, 0.2, 5e11], [False, True, True, False]) == 0.2
    assert _incumbent([1e12], [False]) == np.inf
