"""What a large model stores without a dense eigenvalue problem per design.

Above ``reported.DENSE_POLES_MAX_STATES`` the stored poles are the certified least-damped
pair of each operating point, above ``reported.BISECTION_MAX_STATES`` the critical speed is
interpolated between the exports, and above ``track_rms.DIRECT_SPECTRUM_MAX_DOFS`` the
stored spectrum comes from the cost's engine. The thresholds are lowered here so that the
17-DOF vehicle takes those paths; each result is checked against dense eigenvalues or the
direct Laplace solve. The baseline's reported quantities are computed once per setup.
"""

from __future__ import annotations

import numpy as np
import pytest

from lmopt.config import load_config
from lmopt.dynamics.statespace import physical_poles
from lmopt.model.setup import prepare
from lmopt.model.speed_fit import critical_speed, fit_speed_model
from tests.support import ROOT


@pytest.fixture
def large(monkeypatch):
    """The vehicle config, with every large-model path switched on."""
    import lmopt.optimisation.cost_terms.track_rms as track_rms
    import lmopt.optimisation.reported as reported
    import lmopt.optimisation.term_builder as terms

    monkeypatch.setattr(terms, "FAST_STABILITY_MIN_DOFS", 1)
    monkeypatch.setattr(reported, "DENSE_POLES_MAX_STATES", 10)
    monkeypatch.setattr(reported, "BISECTION_MAX_STATES", 10)
    monkeypatch.setattr(track_rms, "DIRECT_SPECTRUM_MAX_DOFS", 5)
    return prepare(load_config(ROOT / "configs" / "vehicle_primary.yaml"))


def _dense_least_damped(setup, point, adm) -> complex:
    m = point.model
    p = physical_poles(m.M, m.C, m.K, setup.location, adm)
    ld = complex(p[int(np.argmax(p.real))])
    return ld if ld.imag >= 0 else ld.conjugate()  # the upper one of its pair


@pytest.mark.slow
def test_large_model_results_against_dense_and_direct(large):
    import lmopt.optimisation.network_run as run
    from lmopt.optimisation.spectrum import output_spectrum
    from lmopt.optimisation.speed_exports import speed_exports

    setup = large
    net = setup.networks[3]  # L4
    r = run.optimise_network(setup, net, quick=True)
    adm = net.rational(r.best_values)
    # poles: the certified least-damped pair of each operating point, vs dense eigenvalues
    assert "least-damped" in str(r.extra["poles_note"])
    assert r.poles.size == 2 * len(setup.points)
    for k, point in enumerate(setup.points):
        ref = _dense_least_damped(setup, point, adm)
        got = r.poles[2 * k]
        assert abs(got - ref) <= 1e-6 * abs(ref)
        assert r.poles[2 * k + 1] == np.conj(got)
    # critical speed: interpolation between the exports' max Re p, whose dense values are
    # all negative here: no crossing, NaN, and the note says why the bisection was skipped
    assert str(r.extra["critical_speed_method"]) == "interpolation"
    assert "bisection skipped" in str(r.extra["critical_speed_note"])
    dense_re = [_dense_least_damped(setup, p, adm).real for p in speed_exports(setup)]
    assert max(dense_re) < 0.0
    assert np.all(np.isnan(r.extra["critical_speed_m_s"]))
    # spectrum from the cost's engine equals the direct Laplace solve
    point = next(p for p in setup.points if p.name == r.spectrum.operating_point)
    import lmopt.optimisation.cost_terms.track_rms as track_rms

    track_rms.DIRECT_SPECTRUM_MAX_DOFS = 10_000  # (restored by monkeypatch)
    f, direct, _ = output_spectrum(setup, net, r.best_values, point)
    np.testing.assert_array_equal(f, r.spectrum.frequency_hz)
    np.testing.assert_allclose(r.spectrum.psd_optimum, direct, rtol=1e-9, atol=0)


@pytest.mark.slow
def test_baseline_reports_once_per_setup(large, monkeypatch):
    """The second network reuses the baseline's poles, response, spectrum and speeds."""
    import lmopt.optimisation.network_run as run
    import lmopt.optimisation.reported as reported

    setup = large
    r1 = run.optimise_network(setup, setup.networks[0], quick=True)
    calls = []
    real = reported.network_critical_speed

    def counting(s, network, values):
        calls.append(network.name)
        return real(s, network, values)

    monkeypatch.setattr(run, "network_critical_speed", counting)
    r2 = run.optimise_network(setup, setup.networks[1], quick=True)
    assert calls == [setup.networks[1].name]  # the optimum's only; the baseline's cached
    np.testing.assert_array_equal(r1.baseline_poles, r2.baseline_poles)
    np.testing.assert_array_equal(r1.response_baseline, r2.response_baseline)
    np.testing.assert_array_equal(r1.spectrum.psd_baseline, r2.spectrum.psd_baseline)
    base_adm = setup.baseline.rational(setup.baseline_values)
    ref = _dense_least_damped(setup, setup.points[0], base_adm)
    assert abs(r2.baseline_poles[0] - ref) <= 1e-6 * abs(ref)
    # the cached copies are not shared: changing one result leaves the other
    r2.baseline_poles[0] = 0.0
    assert r1.baseline_poles[0] != 0.0


def test_interpolated_critical_speed_of_a_speed_parametric_model():
    """``interpolate=`` gives the linear crossing between exports, with the reason."""
    from lmopt.dynamics.location import from_v
    from lmopt.examples.testmodels import flexible_vehicle

    speeds = [20.0, 30.0, 40.0]
    mats = []
    for v in speeds:
        m = flexible_vehicle(0, v)
        mats.append((m.M0, m.C0, m.K0))
    sm = fit_speed_model(speeds, mats)
    assert sm.ok
    loc = from_v(m.V)
    from lmopt.devices.admittance import Admittance

    adm = Admittance.from_coefficients([m.k_primary / 4], [1.0, 0.0])  # a spring
    res = critical_speed(
        sm, loc, adm, export_max_real=[-0.3, -0.1, 0.2], interpolate="too large, say"
    )
    assert res.method == "interpolation"
    assert res.speed_m_s == pytest.approx(30.0 + 0.1 / 0.3 * 10.0, rel=1e-12)
    assert res.error_m_s == 10.0
    assert "too large, say" in res.note
    none = critical_speed(sm, loc, adm, export_max_real=[-0.3, -0.2, -0.1], interpolate="big")
    assert np.isnan(none.speed_m_s) and "big" in none.note
