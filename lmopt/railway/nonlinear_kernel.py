"""The compiled form of :func:`lmopt.railway.nonlinear_response.simulate_nonlinear`'s loop.

The same exponential predictor-corrector and the same contact force
(:meth:`lmopt.railway.contact.ContactModel.forces_from_rows`) as the NumPy loop, compiled
by Numba when it is installed (an optional dependency: ``pip install numba``); the NumPy
loop is the reference and the fallback, and a test checks that both give the same record
to rounding. Per step the NumPy loop spends most of its time in the overhead of small
array operations, which compilation removes (see ``benchmarks/nonlinear.py``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

try:  # pragma: no cover - depends on the environment
    import numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    numba = None
    HAVE_NUMBA = False

__all__ = ["HAVE_NUMBA", "LAW_CODES", "run_loop"]

LAW_CODES = {"polach": 0, "shen_hedrick_elkins": 1, "linear": 2}
"""The creep laws by the integer the kernel takes."""


def _forces(r, out, w, law, D, Q0w, f11w, f22w, invQ0w, expo, mu, clearance, kf,
            rrd, rrd_d, rrd_dr, conicity, r0):  # pragma: no cover - compiled
    for i in range(w):
        gx = r[2 * i]
        gy = r[2 * i + 1]
        d = r[4 * w + i]
        if rrd:
            dr = np.interp(d, rrd_d, rrd_dr)
            gx = gx + (conicity * d - 0.5 * dr) / r0
        fx_row = 0.0
        fy_row = 0.0
        for side in range(2):
            j = i if side == 0 else w + i
            load_row = 2 * i + side
            Q = Q0w[j] + r[2 * w + load_row]
            sx = gx if side == 0 else -gx
            f11 = f11w[j]
            f22 = f22w[j]
            if expo != 0.0:
                ratio = (max(Q, 0.0) * invQ0w[j]) ** expo
                f11 *= ratio
                f22 *= ratio
            Lx = f11 * sx
            Ly = f22 * gy
            if law == 2:
                Fx = -Lx
                Fy = -Ly
            else:
                FL = math.hypot(Lx, Ly)
                muQ = max(mu * Q, 1e-9)
                if law == 0:
                    eps = 0.25 * math.pi * FL / muQ
                    F = (2.0 / math.pi) * muQ * (eps / (1.0 + eps * eps) + math.atan(eps))
                else:
                    u = min(FL / muQ, 3.0)
                    F = muQ * (u * (1.0 - u * (1.0 / 3.0 - u / 27.0)))
                scale = F / max(FL, 1e-300)
                Fx = -Lx * scale
                Fy = -Ly * scale
            if side == 0:
                fx_row += Fx
            else:
                fx_row -= Fx
            fy_row += Fy
        out[2 * i] = fx_row + D[2 * i] * r[2 * i]
        out[2 * i + 1] = fy_row + D[2 * i + 1] * gy
        if kf > 0.0:
            out[2 * w + i] = -kf * (max(d - clearance, 0.0) + min(d + clearance, 0.0))
        else:
            out[2 * w + i] = 0.0


def _loop(PhiH0, H1, Rz, RzH1, lin, rows_u, z0, Z, Fc, div_rows, div_m, w, law, D, Q0w,
          f11w, f22w, invQ0w, expo, mu, clearance, kf, rrd, rrd_d, rrd_dr, conicity,
          r0):  # pragma: no cover - compiled
    T, N = Z.shape
    nf = Fc.shape[1]
    nr = Rz.shape[0]
    z = z0.copy()
    rb = np.empty(nr)
    c = np.empty(nf)
    cp = np.empty(nf)
    rr = Rz @ z + rows_u[0]
    _forces(rr, c, w, law, D, Q0w, f11w, f22w, invQ0w, expo, mu, clearance, kf, rrd,
            rrd_d, rrd_dr, conicity, r0)
    Z[0] = z
    Fc[0] = c
    zc = np.empty(N + nf)
    for k in range(T - 1):
        zc[:N] = z
        zc[N:] = c
        base = PhiH0 @ zc + lin[k]
        rb[:] = Rz @ base + rows_u[k + 1]
        rr = rb + RzH1 @ c
        _forces(rr, cp, w, law, D, Q0w, f11w, f22w, invQ0w, expo, mu, clearance, kf, rrd,
                rrd_d, rrd_dr, conicity, r0)
        z = base + H1 @ cp
        rr = rb + RzH1 @ cp
        _forces(rr, c, w, law, D, Q0w, f11w, f22w, invQ0w, expo, mu, clearance, kf, rrd,
                rrd_d, rrd_dr, conicity, r0)
        Z[k + 1] = z
        Fc[k + 1] = c
        bad = False
        for i in range(N):
            if not math.isfinite(z[i]):
                bad = True
        for i in range(div_rows.shape[0]):
            if abs(np.dot(Rz[div_rows[i]], z)) > div_m:
                bad = True
        if bad:
            return k + 2
    return T


if HAVE_NUMBA:  # pragma: no branch
    # the loop calls the compiled contact force (globals resolve when it compiles)
    _forces = numba.njit(cache=True)(_forces)
    _loop_c = numba.njit(cache=True)(_loop)
else:  # pragma: no cover
    _loop_c = None


def run_loop(
    PhiH0: np.ndarray,
    H1: np.ndarray,
    Rz: np.ndarray,
    RzH1: np.ndarray,
    lin: np.ndarray,
    rows_u: np.ndarray,
    z0: np.ndarray,
    contact: Any,
    div_m: float,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Run the compiled loop: states (T, N), contact forces (T, 3w) and the samples kept."""
    if _loop_c is None:  # pragma: no cover
        raise RuntimeError("numba is not installed")
    T, N = lin.shape
    w = contact.n_wheelsets
    Z = np.zeros((T, N))
    Fc = np.zeros((T, 3 * w))
    rt = contact.rolling_radius
    rrd = rt is not None
    last = _loop_c(
        np.ascontiguousarray(PhiH0), np.ascontiguousarray(H1), np.ascontiguousarray(Rz),
        np.ascontiguousarray(RzH1), np.ascontiguousarray(lin), np.ascontiguousarray(rows_u),
        np.ascontiguousarray(z0, dtype=float), Z, Fc, np.arange(4 * w, 5 * w), float(div_m), w,
        LAW_CODES[contact.law], np.asarray(contact.D, float), contact._Q0_wheels,
        contact._f11_wheels, contact._f22_wheels, contact._inv_Q0_wheels,
        float(contact.load_exponent), float(contact.mu), float(contact.clearance_m),
        float(contact.flange_stiffness), rrd,
        np.asarray(rt.d_m, float) if rrd else np.zeros(2),
        np.asarray(rt.delta_r_m, float) if rrd else np.zeros(2),
        float(rt.conicity) if rrd else 0.0, float(rt.r0_m) if rrd else 1.0,
    )
    return Z, Fc, int(last)
