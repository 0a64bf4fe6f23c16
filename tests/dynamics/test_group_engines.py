"""Several device groups: the engines against independent dense computations.

The oracle is built here by hand from the assembled matrices: per frequency one
dense solve of ``(s^2 M0 + s C0 + K0 + s sum_g Y_g(s) U_g U_g^T) X = B`` with each
``Y_g`` written out from its element values, and the roots of
``det(s^2 M0 + s C0 + K0 + s sum_g Y_g(s) L_g)`` as the eigenvalues of a companion
(linearised) pencil written out for networks of known form.
"""

from __future__ import annotations

import numpy as np
import pytest

from lmopt.devices.group_design import GroupDesign
from lmopt.devices.networks import Network
from lmopt.dynamics.frequency import FrequencyPrecompute
from lmopt.dynamics.group_location import grouped_location
from lmopt.dynamics.laplace import transfer
from lmopt.dynamics.location import from_v
from lmopt.dynamics.statespace import Output, assemble

N = 4


def _model():
    """A 4-DOF chain: masses 1..4 (kg scale 1e3), springs and dampers to ground and between."""
    M = np.diag([1200.0, 900.0, 3000.0, 2500.0])
    K = np.array(
        [
            [9e5, -4e5, 0, 0],
            [-4e5, 1.1e6, -3e5, 0],
            [0, -3e5, 8e5, -2e5],
            [0, 0, -2e5, 6e5],
        ]
    )
    C = 0.002 * K + 0.01 * M
    C[0, 1] += 500.0  # a non-symmetric term, as creep gives
    B = np.zeros((N, 2))
    B[0, 0] = 1.0
    B[3, 1] = 1.0
    return M, C, K, B


def _groups():
    V1 = np.zeros((N, 2))
    V1[0, 0], V1[1, 0] = 1.0, -1.0  # device between DOFs 1 and 2
    V1[2, 1], V1[3, 1] = 1.0, -1.0  # its twin between DOFs 3 and 4
    V2 = np.zeros((N, 1))
    V2[1, 0], V2[2, 0] = 1.0, -1.0
    return [from_v(V1), from_v(V2)]


def _design():
    kc = Network.from_expression("k || c", name="KC")
    l5 = Network.from_expression("k_y || (c_s -- (k_s || b_s))", name="L5")
    return GroupDesign(("primary", "secondary"), (kc, l5), (2, 1))


VALUES = np.array([3.0e5, 2.0e3, 1.6e5, 3.0e4, 2.0e5, 500.0])  # k, c | k_y, c_s, k_s, b_s


def _y_by_hand(s):
    k, c, ky, cs, ks, bs = VALUES
    y1 = k / s + c
    y2 = ky / s + 1.0 / (1.0 / cs + 1.0 / (ks / s + bs * s))
    return y1, y2


OUTPUTS = [
    Output("a1", "acceleration", weights=np.eye(N)[0]),
    Output("x4", "displacement", weights=np.eye(N)[3]),
    Output("defl_p2", "device_deflection", device=1),
    Output("force_s", "device_force", device=2),
]


def _oracle(s):
    M, C, K, B = _model()
    U1, U2 = (p.U for p in _groups())
    H = np.empty((s.size, len(OUTPUTS), B.shape[1]), dtype=complex)
    for i, sk in enumerate(s):
        y1, y2 = _y_by_hand(sk)
        D = sk**2 * M + sk * C + K + sk * y1 * U1 @ U1.T + sk * y2 * U2 @ U2.T
        X = np.linalg.solve(D, B)
        H[i, 0] = sk**2 * X[0]
        H[i, 1] = X[3]
        H[i, 2] = U1[:, 1] @ X
        H[i, 3] = sk * y2 * (U2[:, 0] @ X)
    return H


S = 2j * np.pi * np.logspace(-1, 1.5, 40)


def test_two_group_transfer_against_dense_solve():
    M, C, K, B = _model()
    loc = grouped_location(("primary", "secondary"), _groups())
    design = _design()
    ref = _oracle(S)
    Y = design.admittance(S, VALUES)
    direct = transfer(M, C, K, B, loc.U, Y, S, OUTPUTS)
    ss = assemble(M, C, K, B, loc, design.rational(VALUES), OUTPUTS)
    scale = np.max(np.abs(ref), axis=0)
    assert np.max(np.abs(direct - ref) / scale) < 1e-12
    assert np.max(np.abs(ss.frequency_response(S) - ref) / scale) < 1e-9
    for method in ("direct", "modal", "schur"):
        fp = FrequencyPrecompute(
            M, C, K, loc.U, OUTPUTS, S, B=B, Y_ref=(0.0, 1e3, 1e5), method=method
        )
        assert np.max(np.abs(fp.transfer(Y) - ref) / scale) < 1e-9, method


def test_two_group_poles_against_dense_eigenvalues():
    """Roots of det D(s) as the eigenvalues of the hand-linearised pencil.

    With w = the L5 branch's internal variable, states [x, xdot, z] where z is the
    force through the series damper of the secondary device: z' from
    (c_s -- (k_s || b_s)): f = c_s (v - u), f = k_s q + b_s q'', q' = u,
    written as first-order states (q, u)."""
    M, C, K, B = _model()
    U1, U2 = (p.U for p in _groups())
    k, c, ky, cs, ks, bs = VALUES
    L1, L2 = U1 @ U1.T, U2 @ U2.T
    # states: x (4), v (4), q (1: displacement of the inner node), u (1: its velocity)
    n = N
    A = np.zeros((2 * n + 2, 2 * n + 2))
    Mi = np.linalg.inv(M)
    A[:n, n : 2 * n] = np.eye(n)
    Kt = K + k * L1 + ky * L2
    Ct = C + c * L1
    u2 = U2[:, 0]
    # series force f = c_s (u2^T v - u); acts on the DOFs as -u2 f
    A[n : 2 * n, :n] = -Mi @ Kt
    A[n : 2 * n, n : 2 * n] = -Mi @ (Ct + cs * np.outer(u2, u2))
    A[n : 2 * n, 2 * n + 1] = Mi @ (cs * u2)
    A[2 * n, 2 * n + 1] = 1.0  # q' = u
    # b_s u' = f - k_s q = c_s (u2^T v - u) - k_s q
    A[2 * n + 1, n : 2 * n] = cs * u2 / bs
    A[2 * n + 1, 2 * n + 1] = -cs / bs
    A[2 * n + 1, 2 * n] = -ks / bs
    ref = np.sort_complex(np.linalg.eigvals(A))
    loc = grouped_location(("primary", "secondary"), _groups())
    ss = assemble(M, C, K, B, loc, _design().rational(VALUES), [])
    got = np.sort_complex(ss.poles())
    assert got.size == ref.size
    assert np.max(np.abs(got - ref)) < 1e-8 * np.max(np.abs(ref))
    # every pole a root of det D(s)
    for p in got:
        y1, y2 = _y_by_hand(p)
        D = p**2 * M + p * C + K + p * y1 * L1 + p * y2 * L2
        sv = np.linalg.svd(D, compute_uv=False)
        assert sv[-1] < 1e-8 * sv[0]


def test_plain_spring_group_equals_spring_in_k0():
    """A first group holding a plain spring k equals one group with k U1 U1^T moved into K0.

    Not bitwise: the grouped path adds ``U diag(Y_col) U^T`` with every column at once,
    the one-group path ``Y U U^T`` and ``K0 + k L1`` in a different order of the same
    floating-point sums, so the two agree to rounding (1e-12 relative)."""
    M, C, K, B = _model()
    g1, g2 = _groups()
    k = 3.0e5
    spring = Network.from_expression("k", name="K")
    l5 = Network.from_expression("k_y || (c_s -- (k_s || b_s))", name="L5")
    design = GroupDesign(("primary", "secondary"), (spring, l5), (2, 1))
    vals = np.array([k, 1.6e5, 3.0e4, 2.0e5, 500.0])
    loc = grouped_location(("primary", "secondary"), [g1, g2])
    K1 = K + k * g1.U @ g1.U.T
    outs = [OUTPUTS[0], OUTPUTS[1]]
    one = transfer(M, C, K1, B, g2.U, l5.admittance(S, vals[1:]), S, outs)
    two = transfer(M, C, K, B, loc.U, design.admittance(S, vals), S, outs)
    assert np.max(np.abs(two - one) / np.max(np.abs(one), axis=0)) < 1e-12
    p_one = np.sort_complex(assemble(M, C, K1, B, g2, l5.rational(vals[1:]), []).poles())
    p_two = np.sort_complex(assemble(M, C, K, B, loc, design.rational(vals), []).poles())
    assert np.max(np.abs(p_two - p_one)) < 1e-10 * np.max(np.abs(p_one))


def test_design_names_are_qualified():
    d = _design()
    assert d.name == "primary=KC+secondary=L5"
    assert d.element_names[:3] == ["primary.k", "primary.c", "secondary.k_y"]
    v = d.values_vector({"secondary.b_s": 7.0})
    assert v[-1] == 7.0
    with pytest.raises(KeyError):
        d.values_vector({"b_s": 7.0})
    loc = grouped_location(("primary", "secondary"), _groups())
    assert loc.device_names == ("primary.device1", "primary.device2", "secondary.device1")
    assert loc.group_columns("secondary") == slice(2, 3)


def test_device_outputs_of_a_physical_group_beside_a_decomposed_one():
    """Group 1 given as Lm (fictitious devices), group 2 as V: a device output of group 2
    is accepted, one of group 1 refused."""
    from lmopt.dynamics.location import from_lm
    from lmopt.dynamics.statespace import check_outputs
    from lmopt.errors import InputError

    g1 = from_lm(_groups()[0].Lm)
    loc = grouped_location(("primary", "secondary"), [g1, _groups()[1]])
    assert [loc.device_physical(j) for j in range(3)] == [False, False, True]
    check_outputs([Output("f", "device_force", device=2)], N, loc)
    with pytest.raises(InputError, match="physical"):
        check_outputs([Output("f", "device_force", device=0)], N, loc)
