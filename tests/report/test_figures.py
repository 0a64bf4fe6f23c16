"""The figures draw the numbers the results file and the model imply.

Each test reads the data back from the Matplotlib Axes (what a user sees) and
compares it with an independent computation: admittances evaluated from the
element values through the network tree, poles as roots of the two-mass
characteristic polynomial, H2 by a hand-built Lyapunov solve, the least damped
real part of the vehicle by dense eigenvalues of the exported matrices.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.io as sio
import yaml
from scipy.linalg import solve_continuous_lyapunov

from lmopt.devices.networks import network_from_mapping
from lmopt.report import data as rd
from lmopt.report import figures as rf
from lmopt.report.kinds import draw_kind

pytestmark = pytest.mark.slow

pytest.importorskip("matplotlib")

ROOT = Path(__file__).resolve().parents[2]
MODEL = np.load(ROOT / "configs" / "two_mass" / "model.npz")


def shipped(name: str):
    return network_from_mapping(yaml.safe_load((ROOT / "networks" / f"{name}.yaml").read_text()))


def drawn(line) -> tuple[np.ndarray, np.ndarray]:
    xy = np.asarray(line.get_xydata(), dtype=float)
    return xy[:, 0], xy[:, 1]


def two_mass_h2_x1(k: float, c: float) -> float:
    """RMS of x1 with a spring k and damper c between the masses, W = 1 N^2 s on both."""
    M, C, K, B, V = (MODEL[k_] for k_ in ("M0", "C0", "K0", "B", "V"))
    L = V @ V.T
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ (K + k * L), -Mi @ (C + c * L)]])
    Bs = np.vstack([np.zeros((2, 2)), Mi @ B])
    P = solve_continuous_lyapunov(A, -Bs @ Bs.T)
    return float(np.sqrt(P[0, 0]))


@pytest.mark.parametrize("name", ["L2", "L4", "L6"])
def test_bode_magnitude_and_phase_are_the_admittance_of_the_element_values(results, name):
    res = results["two_mass"]
    net = res.networks[name]
    mag, phase = rf.bode_plot(rd.bode_data(net, res))
    f, m = drawn(mag.lines[0])
    _, ph = drawn(phase.lines[0])
    Y = shipped(name).admittance(2j * np.pi * f, net.best_values)
    np.testing.assert_allclose(m, np.abs(Y), rtol=1e-9)
    np.testing.assert_allclose(ph, np.degrees(np.angle(Y)), atol=1e-7)
    fb, mb = drawn(mag.lines[1])  # baseline: L1 at its Table 1 defaults
    Yb = shipped("L1").admittance(2j * np.pi * fb, shipped("L1").defaults)
    np.testing.assert_allclose(mb, np.abs(Yb), rtol=1e-9)
    assert mag.get_ylabel() == "|Y| [Ns/m]"


def test_vehicle_psd_integrates_to_the_stored_cost_at_the_worst_speed(results):
    res = results["vehicle"]
    d = rd.spectrum_data(res)
    top, bottom = rf.spectrum_plot(d)
    # aggregate max: the cost is the worst speed's RMS; the spectrum is that speed's
    assert d.operating_point == "V40"
    names = list(d.psd)
    assert names[0] == "baseline (L1)" and len(names) == 4
    for line, cum, label in zip(top.lines, bottom.lines, names, strict=True):
        f, psd = drawn(line)
        _, c = drawn(cum)
        expect = res.networks[label].best_cost if label in res.networks else None
        if expect is None:
            expect = next(iter(res.networks.values())).baseline_cost
        # the drawn PSD (direct Laplace solves) integrated independently vs the stored cost
        # (fast modal engine); the trapezoidal rule in ln f is the cost's own rule
        lnf = np.log(f)
        rms = np.sqrt(np.sum(0.5 * (psd[1:] * f[1:] + psd[:-1] * f[:-1]) * np.diff(lnf)))
        assert rms == pytest.approx(expect, rel=1e-9)
        assert c[-1] == pytest.approx(expect, rel=1e-9)
        assert np.all(np.diff(c) >= 0)
    assert "Wd" in d.description and d.unit == "(m/s^2)^2/Hz"


def test_two_mass_psd_integrates_to_the_h2_norm(results):
    res = results["two_mass"]
    d = rd.spectrum_data(res)
    _, bottom = rf.spectrum_plot(d)
    _, c = drawn(bottom.lines[0])  # baseline L1 at Table 1 values
    assert c[-1] == pytest.approx(two_mass_h2_x1(2.55e5, 5.2e4), rel=1e-3)
    for line, name in zip(bottom.lines[1:], list(d.psd)[1:], strict=True):
        assert drawn(line)[1][-1] == pytest.approx(res.networks[name].best_cost, rel=1e-3)


def test_convergence_draws_the_best_feasible_cost_so_far_per_stage(results):
    net = results["two_mass"].networks["L4"]
    d = rd.convergence_data(net)
    ax = rf.convergence_plot(d)
    best_line = next(line for line in ax.lines if line.get_label() == "best feasible so far")
    x, y = drawn(best_line)
    best, expect = np.inf, []
    for cost, ok in zip(net.history_cost, net.history_feasible, strict=True):
        best = min(best, cost) if ok else best
        expect.append(best)
    np.testing.assert_array_equal(x, np.arange(1, len(expect) + 1))
    np.testing.assert_array_equal(y, expect)
    assert y[-1] == net.best_cost
    # the stages cover the history in order: L4 contains L2, so its warm start from L2's
    # optimum ("start") comes first, then the global and local stages
    n = [s.n_evaluations for s in net.stages]
    ends = np.cumsum(n)
    assert [(a, b) for _, a, b in d.stages] == list(zip(ends - n + 1, ends, strict=True))
    assert ends[-1] == len(net.history_cost)
    assert [lab.split()[0] for lab, _, _ in d.stages] == ["start", "global", "local"]


def _two_mass_poles(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """Roots of den(s) det D0(s) + s num(s) u^T adj(D0(s)) u, D0 = s^2 M + s C + K, u = V."""
    M, C, K, V = (MODEL[k] for k in ("M0", "C0", "K0", "V"))
    D = [[np.array([M[i, j], C[i, j], K[i, j]]) for j in range(2)] for i in range(2)]
    det = np.polysub(np.polymul(D[0][0], D[1][1]), np.polymul(D[0][1], D[1][0]))
    u = V[:, 0]
    adj = [[D[1][1], -D[0][1]], [-D[1][0], D[0][0]]]
    quad = sum(u[i] * u[j] * np.asarray(adj[i][j]) for i in range(2) for j in range(2))
    char = np.polyadd(np.polymul(den, det), np.polymul(np.polymul(num, [1.0, 0.0]), quad))
    roots = np.roots(char)
    # den(s) = s (a spring path) multiplies the whole polynomial by s: not a pole
    return roots[np.abs(roots) > 1e-9 * np.abs(roots).max()]


@pytest.mark.parametrize("name", ["L1", "L4"])
def test_pole_map_marks_the_least_damped_root_of_the_characteristic_polynomial(results, name):
    net = results["two_mass"].networks[name]
    adm = shipped(name).rational(net.best_values)
    roots = _two_mass_poles(adm.num, adm.den)
    ld = roots[np.argmax(roots.real)]
    ax = rf.pole_map(rd.pole_data(net))
    marked = next(line for line in ax.lines if line.get_label().startswith("least damped"))
    x, y = drawn(marked)
    assert x[0] == pytest.approx(ld.real, rel=1e-6)
    assert y[0] == pytest.approx(abs(ld.imag) / (2 * np.pi), rel=1e-6)
    optimum = next(line for line in ax.lines if line.get_label().endswith("optimum"))
    xo, yo = drawn(optimum)
    upper = np.sort_complex(roots[roots.imag >= -1e-9])
    np.testing.assert_allclose(np.sort_complex(xo + 2j * np.pi * yo), upper, rtol=1e-6)
    base = _two_mass_poles(*(lambda a: (a.num, a.den))(shipped("L1").rational(None)))
    xb, yb = drawn(next(line for line in ax.lines if line.get_label() == "baseline"))
    np.testing.assert_allclose(
        np.sort_complex(xb + 2j * np.pi * yb), np.sort_complex(base[base.imag >= -1e-9]), rtol=1e-6
    )


def test_speed_plot_shows_the_baseline_least_damped_real_part_of_each_export(results):
    res = results["vehicle"]
    ax = rf.speed_plot(rd.speed_data(res))
    # the baseline's curve across speed on the speed-parametric model, past its crossing
    vc, rc = drawn(ax.lines[0])
    assert vc.size > 20 and rc[0] < 0 < rc[-1]
    # its markers: every export (the three cost exports and the 60 m/s stability export)
    v, r = drawn(ax.lines[1])
    np.testing.assert_array_equal(v, [20.0, 30.0, 40.0, 60.0])
    for speed, drawn_real in zip(v, r, strict=True):
        m = sio.loadmat(ROOT / "configs" / "vehicle" / f"vehicle_V{int(speed)}.mat")
        L = m["V"] @ m["V"].T
        M, C, K = m["M0"], m["C0"] + 1.0e4 * L, m["K0"] + 7.768e6 * L
        n = M.shape[0]
        Mi = np.linalg.inv(M)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ C]])
        # the fitted model at an export's speed: that export to the fit's accuracy
        assert drawn_real == pytest.approx(np.linalg.eigvals(A).real.max(), rel=1e-4)
    # the baseline's critical speed is a number now (bisection on the speed-parametric
    # model, checked against a dense bisection in tests/optimisation/test_critical_speed.py)
    crit = next(iter(res.networks.values())).extra["critical_speed_m_s"][0]
    assert f"critical speed {crit:.1f} m/s" in ax.get_legend().get_texts()[0].get_text()


def test_report_terms_plot_draws_the_change_of_t_gamma_against_the_baseline(results):
    res = results["vehicle"]
    d = rd.report_terms_data(res)
    ax = rf.report_terms_plot(d)
    assert d.names[0].startswith("track_wear") and d.units[0] == "N"
    first = rd.ranked_names(res)[0]
    x = res.networks[first].extra
    bars = [p.get_width() for p in ax.containers[0]]
    assert bars[0] == pytest.approx(
        100 * (x["report_optimum"][0] - x["report_baseline"][0]) / x["report_baseline"][0]
    )
    # the curve sees only the static stiffness k_y (free in the example): its T-gamma change
    base, opt = np.asarray(x["curving_tgamma"], dtype=float)
    n_terms = len(x["report_names"])
    np.testing.assert_allclose(bars[n_terms:], 100 * (opt - base) / base, rtol=1e-9)


def test_pareto_plot_draws_the_stored_front_and_the_baseline_h2_values(results):
    net = results["enum"].networks["E3-002"]
    ax = rf.pareto_plot(rd.pareto_data(net))
    pts = next(line for line in ax.lines if "optimum per weight" in line.get_label())
    x, y = drawn(pts)
    front = np.asarray(net.extra["pareto_cost"])
    np.testing.assert_allclose(np.c_[x, y], front[net.extra["pareto_feasible"]])
    bx, _ = drawn(next(line for line in ax.lines if line.get_label() == "baseline"))
    assert bx[0] == pytest.approx(two_mass_h2_x1(2.55e5, 5.2e4), rel=1e-9)


def test_complexity_plot_draws_the_best_cost_per_number_of_elements(results):
    res = results["enum"]
    ax = rf.complexity_plot(rd.complexity_data(res))
    x, y = drawn(next(line for line in ax.lines if line.get_label() == "best per complexity"))
    np.testing.assert_array_equal(x, [2, 3])
    costs = {n: r.best_cost for n, r in res.networks.items()}
    assert y[0] == costs["E2-001"]
    assert y[1] == min(costs["E3-001"], costs["E3-002"])


def test_every_plot_kind_of_the_cli_draws_on_its_own_figure(results):
    for kind in ("bode", "spectrum", "convergence", "poles", "speed", "report"):
        fig = draw_kind(kind, results["vehicle"])
        assert fig.axes and all(ax.has_data() for ax in fig.axes)
    for kind in ("pareto", "complexity"):
        assert draw_kind(kind, results["enum"]).axes[0].has_data()


def test_a_plot_function_draws_on_the_axes_it_is_given(results):
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot(2, 2, 3)
    out = rf.pole_map(rd.pole_data(results["two_mass"].networks["L3"]), ax=ax)
    assert out is ax and ax.lines
    axes = fig.subplots(2, 1)
    assert list(rf.bode_plot(rd.bode_data(results["two_mass"].networks["L3"]), axes=axes)) == list(
        axes
    )
