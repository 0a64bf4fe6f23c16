"""The stability engine by composition: reference modes, components, interfaces.

The reference modes are checked against direct solves of the reference pencil, the
components built on them against dense eigenvalues of the physical realisation, and the
precompute against the interfaces the optimiser is typed with.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import twomass

from lmopt.devices.admittance import Admittance
from lmopt.devices.batch import rational_batch
from lmopt.dynamics.batch_certification import BatchCertification
from lmopt.dynamics.dense_poles import BaseModel, dense_least_damped
from lmopt.dynamics.engines import LeastDampedPoles, StabilityEngine, StabilityVerdicts
from lmopt.dynamics.location import from_v
from lmopt.dynamics.pole_certification import PoleCertification
from lmopt.dynamics.pole_path import PolePath
from lmopt.dynamics.pole_refinement import PoleRefinement
from lmopt.dynamics.reference_modes import build_reference_modes
from lmopt.dynamics.stability import StabilityPrecompute
from lmopt.dynamics.stability_verdict import StabilityVerdict
from lmopt.dynamics.statespace import physical_poles
from lmopt.io.network_files import network_catalogue
from lmopt.railway.vehicle import build_vehicle

ROOT = Path(__file__).resolve().parents[2]
CATALOGUE = network_catalogue([ROOT / "networks"])


def _max_pole(M, C, K, U, adm) -> complex:
    poles = physical_poles(M, C, K, from_v(U), adm)
    p = complex(poles[int(np.argmax(poles.real))])
    return p.conjugate() if p.imag < 0 else p


def test_reference_modes_are_the_reference_pencil():
    """``U^T D_ref(s)^-1 U`` from the modes equals a direct solve; the moduli are bounded."""
    veh = build_vehicle(30.0, include_primary_lateral=False)
    base = BaseModel.of(veh.M0, veh.C0, veh.K0, veh.V_primary)
    reference = (0.0, 2e4, 3e5)
    Lm = base.U @ base.U.T
    rm, why, modal_error, _series = build_reference_modes(base, reference, Lm, 1000)
    assert rm is not None, why
    assert modal_error <= 1e-10 and rm.modal_error == modal_error
    b, d, k = reference
    for s in (0.7j, 3.0 + 25j, -1.0 + 300j):
        D = s * s * (veh.M0 + b * Lm) + s * (veh.C0 + d * Lm) + (veh.K0 + k * Lm)
        Gd = base.U.T @ np.linalg.solve(D, base.U.astype(complex))
        assert np.linalg.norm(rm.G(np.array([s]))[0] - Gd) <= 1e-10 * np.linalg.norm(Gd)
    # the modes are the eigenvalues of the reference's first-order form
    n = base.n
    Mi = np.linalg.inv(veh.M0 + b * Lm)
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-Mi @ (veh.K0 + k * Lm), -Mi @ (veh.C0 + d * Lm)]])  # fmt: skip
    ev = np.sort_complex(np.linalg.eigvals(A))
    np.testing.assert_allclose(np.sort_complex(rm.lam), ev, rtol=1e-9, atol=1e-9 * np.max(abs(ev)))
    assert rm.omega_big == pytest.approx(np.max(np.abs(ev)), rel=1e-9)


def test_components_on_one_set_of_modes_give_the_dense_pole():
    """Refinement, certification and the path built by hand on shared modes: the certified
    pole of each network is the dense one, and a batch and the verdict agree with it."""
    veh = build_vehicle(40.0, include_primary_lateral=False)
    M, C, K, V = veh.M0, veh.C0, veh.K0, veh.V_primary
    base = BaseModel.of(M, C, K, V)
    rm, why, _e, _s = build_reference_modes(base, (0.0, 2e4, 3e5), V @ V.T, 1000)
    assert rm is not None, why
    path = PolePath(rm, PoleRefinement(rm), PoleCertification(rm))
    batches = BatchCertification(base, path)
    verdict = StabilityVerdict(batches, path)
    net = CATALOGUE["L1"]
    values = np.array([net.defaults * [f, 1.0] for f in (1.0, 5.0, 30.0)])
    rb = rational_batch(net, values)
    stable = []
    reps = batches.analyse_batch(rb)
    line = verdict.certified_stable(rb)
    for q in range(values.shape[0]):
        adm = rb.admittance(q)
        want = _max_pole(M, C, K, V, adm)
        one = path.analyse(adm)
        assert one.method == "fast", one.reason
        assert abs(one.pole - want) <= 1e-8 * abs(want)
        assert abs(reps[q].pole - want) <= 1e-8 * abs(want)
        # the line certifies exactly the stable ones (none of these is marginal)
        assert (line[q] is not None) == (want.real < 0)
        stable.append(bool(want.real < 0))
    assert sorted(stable) == [False, False, True]  # both verdicts exercised


def test_precompute_meets_the_interfaces_and_falls_back_without_modes():
    """The optimiser's interfaces hold for an available and an unavailable precompute;
    without reference modes every answer is the dense one."""
    n = 5
    rng = np.random.default_rng(3)
    A = rng.standard_normal((n, n))
    M = 1e3 * (A @ A.T / n + np.eye(n))
    B = rng.standard_normal((n, n))
    P = np.eye(n) - np.ones((n, n)) / n  # a rigid mode the reference does not restrain
    K = 1e6 * (B @ B.T / n) @ P
    C = 1e4 * (B.T @ B / n) @ P
    U = rng.standard_normal((n, 2))
    pre = StabilityPrecompute(M, C, K, U, Y_ref=Admittance.from_coefficients([500.0, 0.0], [1.0]))
    good = StabilityPrecompute(twomass.M0, twomass.C0, twomass.K0, twomass.V1)
    for engine in (pre, good):
        assert isinstance(engine, StabilityEngine)
        assert isinstance(engine, LeastDampedPoles) and isinstance(engine, StabilityVerdicts)
    assert good.available and good.path is not None
    assert not pre.available and pre.reference_modes is None and pre.path is None
    adms = [CATALOGUE[name].rational() for name in ("L1", "L5")]
    assert pre.certified_stable(adms) == [None, None]
    for adm, rep in zip(adms, pre.analyse_batch(adms), strict=True):
        assert rep.method == "dense-fallback" and rep.reason == pre.reason
        assert rep.pole == dense_least_damped(M, C, K, U, adm).pole
        assert abs(rep.pole - _max_pole(M, C, K, U, adm)) <= 1e-9 * abs(rep.pole)
    with pytest.raises(ValueError, match="no reference modes"):
        pre.verdict_sigma(0.0)
