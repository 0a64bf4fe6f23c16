"""The minimal realisation of a device's admittance (velocity in, force out)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from lmopt.devices.networks import network_from_mapping
from lmopt.devices.realisation import realise_admittance

ROOT = Path(__file__).resolve().parents[2]
F_HZ = np.logspace(-2, 3, 60)


def shipped(name: str):
    return network_from_mapping(yaml.safe_load((ROOT / "networks" / f"{name}.yaml").read_text()))


@pytest.mark.parametrize(
    "name, states, inertance",
    [
        ("L1", 1, 0.0),
        ("L2", 1, 6.67e3),
        ("L3", 2, 0.0),
        ("L4", 3, 0.0),
        ("L5", 3, 0.0),
        ("L6", 3, 4.0e3),
    ],
)
def test_realisation_reproduces_the_network_admittance_with_the_fewest_states(
    name, states, inertance
):
    net = shipped(name)
    adm = net.rational(net.defaults)
    real = realise_admittance(adm.num, adm.den)
    Y = net.admittance(2j * np.pi * F_HZ, net.defaults)  # the tree, not num/den
    np.testing.assert_allclose(real.frequency_response(F_HZ), Y, rtol=1e-10)
    assert real.n_states == states
    assert real.E == pytest.approx(inertance)
    # minimal: controllable and observable (Kalman ranks on the balanced matrices)
    A, B, C = real.A, real.B, real.C
    ctrb = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(states)])
    obsv = np.vstack([C @ np.linalg.matrix_power(A, k) for k in range(states)])
    assert np.linalg.matrix_rank(ctrb) == states
    assert np.linalg.matrix_rank(obsv) == states


def test_spring_damper_has_the_hand_derived_realisation():
    # Y = c + k/s: x = spring deflection, dx/dt = v, F = k x + c v
    real = realise_admittance([5.2e4, 2.55e5], [1.0, 0.0])
    assert real.A.shape == (1, 1) and real.A[0, 0] == 0.0
    assert real.C[0, 0] * real.B[0, 0] == pytest.approx(2.55e5)
    assert real.D[0, 0] == pytest.approx(5.2e4) and real.E == 0.0


def test_an_admittance_with_s_squared_at_infinity_is_rejected():
    with pytest.raises(ValueError, match="relative degree"):
        realise_admittance([1.0, 0.0, 0.0], [1.0])
