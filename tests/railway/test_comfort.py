"""Tests of the EN 12299 / ISO 2631 Wd weighting (lmopt.railway.comfort)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import StateSpace, lsim

from lmopt.errors import InputError
from lmopt.railway import comfort
from lmopt.railway.comfort import (
    wd_frequency_response,
    wd_state_space,
    wd_weighting,
    weight_time_series,
)

# Published check values (domain notes section 3) are rounded to 3-4 digits.
PUBLISHED_RTOL = 2e-3


def test_published_check_value_at_100_rad_per_s():
    assert abs(wd_weighting(100j)) == pytest.approx(0.1261, rel=PUBLISHED_RTOL)


@pytest.mark.parametrize(("f_hz", "expected"), [(1.0, 1.011), (4.0, 0.512)])
def test_published_check_values_in_hz(f_hz, expected):
    assert abs(wd_frequency_response(f_hz)) == pytest.approx(expected, rel=PUBLISHED_RTOL)
    assert wd_frequency_response(f_hz) == wd_weighting(2j * np.pi * f_hz)


def test_asymptotes():
    # Band-limited: rises as s^2 below f1, falls as s^-3 above f2; ~ w4/s in between.
    assert abs(wd_weighting(1e-4j)) == pytest.approx((1e-4 / (2 * np.pi * 0.4)) ** 2, rel=1e-3)
    w = 2 * np.pi * 100.0 * 1e3
    assert abs(wd_weighting(1j * w)) == pytest.approx(
        (2 * np.pi * 100.0) ** 2 * (2 * np.pi * 2.0) / w**3, rel=1e-2
    )


def test_preserves_shape():
    s = 1j * np.logspace(-1, 3, 12).reshape(3, 4)
    assert wd_weighting(s).shape == (3, 4)


def test_state_space_equals_transfer_function():
    A, B, C, D = wd_state_space()
    assert A.shape == (6, 6) and B.shape == (6, 1) and C.shape == (1, 6) and D.shape == (1, 1)
    assert D[0, 0] == 0.0
    assert np.all(np.linalg.eigvals(A).real < 0)
    w = np.logspace(-3, 5, 400)  # rad/s, 0.16 mHz to 16 kHz
    H = np.array([(C @ np.linalg.solve(1j * wi * np.eye(6) - A, B) + D)[0, 0] for wi in w])
    np.testing.assert_allclose(H, wd_weighting(1j * w), rtol=1e-9, atol=0)


def test_state_space_poles_are_the_three_sections():
    A, _, _, _ = wd_state_space()
    poles = np.sort_complex(np.linalg.eigvals(A))
    expected = []
    for f, q in [(0.4, comfort.Q1), (100.0, comfort.Q2), (2.0, comfort.Q4)]:
        expected.extend(np.roots([1.0, 2 * np.pi * f / q, (2 * np.pi * f) ** 2]))
    np.testing.assert_allclose(poles, np.sort_complex(np.array(expected)), rtol=1e-10)


@pytest.mark.parametrize(("hold", "interp"), [("foh", True), ("zoh", False)])
def test_time_series_matches_scipy_lsim(hold, interp):
    dt = 2e-3
    rng = np.random.default_rng(3)
    a = rng.standard_normal(20000)
    t = dt * np.arange(a.size)
    _, ref, _ = lsim(StateSpace(*wd_state_space()), a, t, interp=interp)
    got = weight_time_series(a, dt, hold=hold)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-10 * np.max(np.abs(ref)))


def test_modal_filter_equals_plain_recursion():
    dt = 5e-3
    a = np.random.default_rng(4).standard_normal(3000)
    A, B, C, D = wd_state_space()
    for hold in ("foh", "zoh"):
        Phi, G0, G1 = comfort.discretise(A, B, dt, hold)
        modal = comfort._simulate_modal(Phi, G0, G1, C, D, a)
        loop = comfort._simulate_loop(Phi, G0, G1, C, D, a)
        np.testing.assert_allclose(modal, loop, rtol=0, atol=1e-11 * np.max(np.abs(loop)))


@pytest.mark.parametrize("f_hz", [0.5, 1.0, 4.0, 20.0])
def test_steady_state_sine_has_weighting_gain(f_hz):
    dt = 1e-3
    t = dt * np.arange(int(40.0 / dt))
    aw = weight_time_series(np.sin(2 * np.pi * f_hz * t), dt)
    tail = t > 30.0  # transients (slowest pole 0.4 Hz, damping 0.71) have died out
    H = wd_frequency_response(f_hz)
    expected = np.abs(H) * np.sin(2 * np.pi * f_hz * t[tail] + np.angle(H))
    # FOH of a sine: error O((w dt)^2 / 12) relative
    tol = 1e-6 + (2 * np.pi * f_hz * dt) ** 2 / 10
    np.testing.assert_allclose(aw[tail], expected, rtol=0, atol=tol * abs(H))


def test_zero_input_gives_zero_and_single_sample_works():
    np.testing.assert_array_equal(weight_time_series(np.zeros(50), 0.01), np.zeros(50))
    assert weight_time_series([2.0], 0.01).shape == (1,)


@pytest.mark.parametrize("dt", [0.0, -1e-3, float("nan"), float("inf")])
def test_bad_sample_interval(dt):
    with pytest.raises(InputError) as info:
        weight_time_series(np.ones(10), dt)
    assert info.value.key == "dt"


def test_bad_hold_and_bad_samples():
    with pytest.raises(InputError):
        weight_time_series(np.ones(10), 1e-3, hold="tustin")
    with pytest.raises(ValueError):
        weight_time_series(np.ones((3, 2)), 1e-3)
    with pytest.raises(ValueError):
        weight_time_series([1.0, float("nan")], 1e-3)
