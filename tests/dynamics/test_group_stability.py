"""The certified stability engine with several device groups, against dense eigenvalues.

With groups the engine tracks ``f = det(I + diag(h_col) G)``, one ``h`` per device column,
and counts each column's copy of its group's device poles. The oracles are independent of
that: the hand-linearised pencil of ``tests/dynamics/test_group_engines.py`` for the 4-DOF
chain, dense eigenvalues of the assembled grouped state space for the flexible vehicle,
and ``log det`` of the explicitly formed ``I + diag(h) G`` for the compiled loop.
"""

from __future__ import annotations

import numpy as np
import pytest
from dynamics.test_group_engines import VALUES, _design, _groups, _model, _y_by_hand

from lmopt.devices.group_design import GroupDesign
from lmopt.devices.networks import Network
from lmopt.dynamics.argument_principle import log_f
from lmopt.dynamics.group_location import grouped_location
from lmopt.dynamics.location import from_v
from lmopt.dynamics.stability import StabilityPrecompute
from lmopt.dynamics.statespace import assemble, physical_poles
from lmopt.examples.testmodels import flexible_vehicle


def _hand_poles() -> np.ndarray:
    """The poles of the 4-DOF chain with KC on two devices and L5 on one (the hand pencil
    of ``test_two_group_poles_against_dense_eigenvalues``, verified there)."""
    M, C, K, _ = _model()
    U1, U2 = (p.U for p in _groups())
    k, c, ky, cs, ks, bs = VALUES
    n = M.shape[0]
    L1, L2 = U1 @ U1.T, U2 @ U2.T
    u2 = U2[:, 0]
    Mi = np.linalg.inv(M)
    A = np.zeros((2 * n + 2, 2 * n + 2))
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n, :n] = -Mi @ (K + k * L1 + ky * L2)
    A[n : 2 * n, n : 2 * n] = -Mi @ (C + c * L1 + cs * np.outer(u2, u2))
    A[n : 2 * n, 2 * n + 1] = Mi @ (cs * u2)
    A[2 * n, 2 * n + 1] = 1.0
    A[2 * n + 1, n : 2 * n] = cs * u2 / bs
    A[2 * n + 1, 2 * n + 1] = -cs / bs
    A[2 * n + 1, 2 * n] = -ks / bs
    return np.linalg.eigvals(A)


def test_chain_least_damped_pole_against_the_hand_pencil():
    M, C, K, _ = _model()
    loc = grouped_location(("primary", "secondary"), _groups())
    sp = StabilityPrecompute(M, C, K, loc)
    rep = sp.analyse(_design().rational(VALUES), 0.0, "fast")
    ref = _hand_poles()
    p_ref = ref[np.argmax(ref.real)]
    assert rep.method == "fast", rep.reason
    assert abs(rep.pole.real - p_ref.real) < 1e-9 * abs(p_ref)
    assert abs(abs(rep.pole.imag) - abs(p_ref.imag)) < 1e-9 * abs(p_ref)
    # the returned pole is a root of det D(s) with each group's own Y
    U1, U2 = (p.U for p in _groups())
    y1, y2 = _y_by_hand(rep.pole)
    D = rep.pole**2 * M + rep.pole * C + K + rep.pole * (y1 * U1 @ U1.T + y2 * U2 @ U2.T)
    sv = np.linalg.svd(D, compute_uv=False)
    assert sv[-1] < 1e-8 * sv[0]


@pytest.mark.parametrize("sigma_shift", [-0.5, 0.3, 3.0])
def test_chain_count_right_of_a_line_against_the_hand_pencil(sigma_shift):
    """The argument-principle count with one h per column, the device poles counted per
    column: every candidate pole right of the line, checked for lines through the pole
    cloud (the L5 device pole -c_s/b_s = -60 1/s lies left of them all; the count must
    still come out right, which it cannot if the per-column device-pole term is wrong)."""
    M, C, K, _ = _model()
    loc = grouped_location(("primary", "secondary"), _groups())
    sp = StabilityPrecompute(M, C, K, loc)
    ref = _hand_poles()
    top = float(np.max(ref.real))
    for sigma in (top - abs(sigma_shift) * 1.0, top * (1 + sigma_shift), -70.0):
        cnt, _ = sp.count_right_of(_design().rational(VALUES), sigma)
        assert cnt == int(np.sum(ref.real > sigma)), sigma


def _vehicle_designs():
    model = flexible_vehicle(40, 30.0)
    loc = grouped_location(("front", "rear"), [from_v(model.V[:, :2]), from_v(model.V[:, 2:])])
    nets = {
        "L1": Network.from_expression("k_y || c_s", name="L1"),
        "L3": Network.from_expression("k_y || (k_s -- c_s) || b_s", name="L3"),
        "L5": Network.from_expression("k_y || (c_s -- (k_s || b_s))", name="L5"),
        "L6": Network.from_expression("k_y || (b_s -- (k_s || c_s))", name="L6"),
    }
    kp = model.k_primary
    vals = {
        "L1": {"k_y": kp, "c_s": 2e4},
        "L3": {"k_y": 0.8 * kp, "k_s": 2e6, "c_s": 3e4, "b_s": 300.0},
        "L5": {"k_y": 1.1 * kp, "c_s": 5e4, "k_s": 1e6, "b_s": 800.0},
        "L6": {"k_y": kp, "b_s": 1500.0, "k_s": 4e5, "c_s": 2e4},
    }
    pairs = [("L1", "L5"), ("L3", "L6"), ("L6", "L5"), ("L5", "L1")]
    out = []
    for a, b in pairs:
        design = GroupDesign(("front", "rear"), (nets[a], nets[b]), (2, 2))
        v = np.concatenate([nets[a].values_vector(vals[a]), nets[b].values_vector(vals[b])])
        out.append((f"{a}+{b}", design.rational(v)))
    return model, loc, out


def test_flexible_vehicle_two_groups_against_dense_eigenvalues():
    model, loc, designs = _vehicle_designs()
    ref_adm = Network.from_expression("k_y || c_s", name="L1").rational(
        {"k_y": model.k_primary, "c_s": 1e4}
    )
    sp = StabilityPrecompute(model.M0, model.C0, model.K0, loc, ref_adm)
    assert sp.available, sp.reason
    for name, adm in designs:
        rep = sp.analyse(adm, 0.0, "fast")
        poles = physical_poles(model.M0, model.C0, model.K0, loc, adm)
        p = poles[np.argmax(poles.real)]
        assert rep.method == "fast", (name, rep.reason)
        assert abs(rep.pole.real - p.real) < 1e-9 * abs(p), name
        assert abs(abs(rep.pole.imag) - abs(p.imag)) < 1e-9 * abs(p), name
        assert rep.stable == bool(p.real < 0)
        # a margin that cuts between the least-damped pole and the next: the verdict flips
        assert sp.analyse(adm, -p.real + 1e-3, "fast").stable is False
        assert sp.analyse(adm, -p.real - 1e-3, "fast").stable is True


def test_batches_and_the_shared_line_of_grouped_designs():
    """Batches are analysed one at a time (the same poles); the shared line certifies a
    grouped design stable only when every dense eigenvalue lies left of it, and a margin
    beyond a design's least-damped pole is never certified."""
    model, loc, designs = _vehicle_designs()
    sp = StabilityPrecompute(model.M0, model.C0, model.K0, loc)
    adms = [a for _, a in designs]
    one = [sp.analyse(a, 0.0, "fast").pole for a in adms]
    batch = [rep.pole for rep in sp.analyse_batch(adms, 0.0, "fast")]
    assert batch == one
    tops = []
    for a in adms:
        poles = physical_poles(model.M0, model.C0, model.K0, loc, a)
        tops.append(float(np.max(poles.real)))
    for margin in (0.05, 0.5 * -max(tops), -min(tops) + 0.01):
        line = sp.certified_stable(adms, margin)
        for rep, top in zip(line, tops, strict=True):
            if rep is not None:
                assert rep.method == "line" and rep.stable
                assert top < rep.sigma_line <= -margin
        certified = [rep is not None for rep in line]
        assert certified == [top < -margin for top in tops], margin
        verdict = sp.verdict_batch(adms, margin, "fast")
        assert [rep.stable for rep in verdict] == [top < -margin for top in tops]


def test_the_reference_on_every_column_gives_the_reference_modes():
    model, loc, _ = _vehicle_designs()
    kc = Network.from_expression("k_y || c_s", name="L1")
    vals = {"k_y": model.k_primary, "c_s": 1e4}
    sp = StabilityPrecompute(model.M0, model.C0, model.K0, loc, kc.rational(vals))
    design = GroupDesign(("front", "rear"), (kc, kc), (2, 2))
    adm = design.rational(np.concatenate([kc.values_vector(vals)] * 2))
    rep = sp.analyse(adm, 0.0, "fast")
    poles = assemble(model.M0, model.C0, model.K0, model.B, loc, adm, []).poles()
    p = poles[np.argmax(poles.real)]
    assert abs(rep.pole.real - p.real) < 1e-9 * abs(p)


def test_plain_spring_group_equals_the_spring_in_k0():
    """A first group holding a plain spring equals one group with it moved into K0: the
    certified poles of the two formulations agree (each against its own precompute)."""
    model, _, _ = _vehicle_designs()
    Uf, Ur = model.V[:, :2], model.V[:, 2:]
    loc = grouped_location(("front", "rear"), [from_v(Uf), from_v(Ur)])
    k = 2.0 * model.k_primary
    spring = Network.from_expression("k", name="K")
    l5 = Network.from_expression("k_y || (c_s -- (k_s || b_s))", name="L5")
    v5 = l5.values_vector({"k_y": model.k_primary, "c_s": 5e4, "k_s": 1e6, "b_s": 800.0})
    two = GroupDesign(("front", "rear"), (spring, l5), (2, 2)).rational(np.r_[k, v5])
    K1 = model.K0 + k * Uf @ Uf.T
    p_two = StabilityPrecompute(model.M0, model.C0, model.K0, loc).analyse(two, 0.0, "fast")
    p_one = StabilityPrecompute(model.M0, model.C0, K1, from_v(Ur)).analyse(
        l5.rational(v5), 0.0, "fast"
    )
    assert p_two.method == p_one.method == "fast"
    assert abs(p_two.pole - p_one.pole) < 1e-9 * abs(p_one.pole)


def test_log_f_with_one_h_per_column_against_the_explicit_determinant(monkeypatch):
    rng = np.random.default_rng(7)
    P, r = 9, 3
    G = rng.standard_normal((P, r, r)) + 1j * rng.standard_normal((P, r, r))
    Gp = rng.standard_normal((P, r, r)) + 1j * rng.standard_normal((P, r, r))
    hs = rng.standard_normal((P, r)) + 1j * rng.standard_normal((P, r))
    hp = rng.standard_normal((P, r)) + 1j * rng.standard_normal((P, r))
    ref_f = np.array([np.linalg.det(np.eye(r) + np.diag(hs[i]) @ G[i]) for i in range(P)])
    ref_g = np.array(
        [
            np.trace(
                np.linalg.solve(
                    np.eye(r) + np.diag(hs[i]) @ G[i],
                    np.diag(hp[i]) @ G[i] + np.diag(hs[i]) @ Gp[i],
                )
            )
            for i in range(P)
        ]
    )
    for numba in ("1", "0"):
        monkeypatch.setenv("LMOPT_NUMBA", numba)
        lf, g = log_f(G, Gp, hs, hp)
        assert np.max(np.abs(np.exp(lf) - ref_f) / np.abs(ref_f)) < 1e-12, numba
        assert np.max(np.abs(g - ref_g) / np.abs(ref_g)) < 1e-12, numba
