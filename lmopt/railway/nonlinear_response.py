"""Time response of the Location Matrix model with a nonlinear wheel-rail contact.

The equation of motion keeps the exported ``M0, C0, K0, B`` and the device networks,
which stay linear through their physical realisation
(:func:`lmopt.dynamics.statespace.assemble`, states ``z = [x, x', w]``); the contact adds
the generalised force ``W_c c(z, u)`` of :class:`lmopt.railway.contact.ContactModel`
(the nonlinear-minus-linear creep forces and the flange forces):

.. math::  z' = A z + B u + B_c c(R_z z + R_u u)

Integration: exponential (exact) propagation of the linear part, with the input ``u``
linear between samples (first-order hold, as :mod:`lmopt.dynamics.responses`), and an
explicit second-order predictor-corrector on the contact force (exponential Heun,
Cox and Matthews, J. Comput. Phys. 176 (2002), "ETD2RK"): per step ``dt``

    base  = Phi z_k + G0 u_k + G1 u_k+1 + H0 c_k
    z*    = base + H1 c_k                    (predictor: contact force held)
    z_k+1 = base + H1 c(z*, u_k+1)           (corrector: contact force linear)

``Phi = exp(A dt)`` and ``G0, G1, H0, H1`` are the exact first-order-hold integrals
(:func:`lmopt.dynamics.responses.discretise`). The stiff linear dynamics (creep damping,
device modes) are therefore integrated exactly for any step; only the contact force is
explicit, and with ``c = 0`` (small amplitude) the recursion IS the exact linear one.
Its error is second order in ``dt`` (tested). Units: s, the outputs' units, N.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.dynamics.responses import discretise
from lmopt.dynamics.statespace import Output, assemble
from lmopt.railway.contact import ContactModel
from lmopt.railway.nonlinear_kernel import HAVE_NUMBA, run_loop

__all__ = ["NonlinearResponse", "NonlinearSystem", "build_nonlinear_system", "simulate_nonlinear"]

DIVERGED_M = 1.0
"""A contact row (creepage, load change or lateral displacement) beyond 1e6 times its
static scale, or a state that is not finite, ends the simulation as diverged; the
displacement rows use this bound in m."""


@dataclass(frozen=True)
class NonlinearSystem:
    """``z' = A z + B u + Bc c``, ``y = C z + D u + Dc c``, ``c = contact(Rz z + Ru u)``.

    ``n`` DOFs; the state is the physical realisation's ``[x, x', w]``; ``B`` has the
    model's selected inputs followed by any extra generalised-force inputs.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Bc: np.ndarray
    Dc: np.ndarray
    Rz: np.ndarray
    Ru: np.ndarray
    contact: ContactModel
    n: int

    @property
    def n_states(self) -> int:
        return self.A.shape[0]


@dataclass(frozen=True)
class NonlinearResponse:
    """A simulated record.

    Attributes
    ----------
    t: times, s, (T,).
    y: outputs, (T, n_out), in each output's unit.
    z: states, (T, N) (``x`` in m / rad, ``x'`` in m/s / rad/s).
    rows: contact rows ``[gamma; Q - Q0; d]``, (T, 5w).
    forces: contact force vector ``[F_nl - F_lin; F_flange]``, N, (T, 3w).
    diverged: the record stopped early (``t`` ends there).
    """

    t: np.ndarray
    y: np.ndarray
    z: np.ndarray
    rows: np.ndarray
    forces: np.ndarray
    diverged: bool

    def lateral_displacement(self, contact: ContactModel) -> np.ndarray:
        """Each wheelset's lateral displacement relative to the rail, m, (T, w)."""
        w = contact.n_wheelsets
        return self.rows[:, 4 * w :]


def build_nonlinear_system(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    B: np.ndarray,
    location: Any,
    admittance: Admittance,
    outputs: Sequence[Output],
    contact: ContactModel,
    *,
    extra_forces: np.ndarray | None = None,
) -> NonlinearSystem:
    """Assemble the model with the devices (physical realisation) and the contact.

    Parameters
    ----------
    M, C, K, B:
        The exported model (``B`` the selected input columns, ``contact.Gu`` must have
        one column per column of ``B``).
    location, admittance:
        The devices: a :class:`lmopt.dynamics.location.LocationMatrix` and the admittance.
    outputs:
        The outputs (any kind; combination outputs' input terms refer to ``B``).
    contact:
        The contact model.
    extra_forces:
        Optional (n, k) generalised-force inputs appended after ``B`` (e.g. a lateral
        force on a wheelset), in N per unit input.
    """
    n = M.shape[0]
    Bm = np.asarray(B, float)
    if contact.Gu.shape[1] != Bm.shape[1]:
        raise ValueError(
            f"the contact's input rows have {contact.Gu.shape[1]} columns, B has {Bm.shape[1]}"
        )
    Ballin = Bm if extra_forces is None else np.hstack([Bm, np.asarray(extra_forces, float)])
    k = Ballin.shape[1] - Bm.shape[1]
    outs = list(outputs)
    if k:
        outs = [
            replace(o, input_weights=np.concatenate([np.asarray(o.input_weights, float),
                                                     np.zeros(k)]))
            if o.input_weights is not None
            else o
            for o in outs
        ]
    ss = assemble(M, C, K, Ballin, location, admittance, outs)
    plain = [replace(o, input_weights=None) for o in outputs]
    ssc = assemble(M, C, K, contact.force_map, location, admittance, plain)
    N = ss.A.shape[0]
    Rx, Rv, Ru = contact.row_blocks()
    Rz = np.zeros((Rx.shape[0], N))
    Rz[:, :n] = Rx
    Rz[:, n : 2 * n] = Rv
    Ru_all = np.hstack([Ru, np.zeros((Ru.shape[0], k))])
    return NonlinearSystem(ss.A, ss.B, ss.C, ss.D, ssc.B, ssc.D, Rz, Ru_all, contact, n)


def simulate_nonlinear(
    system: NonlinearSystem,
    dt: float,
    u: np.ndarray,
    z0: np.ndarray | None = None,
    *,
    contact: bool = True,
    engine: str = "auto",
) -> NonlinearResponse:
    """Simulate ``len(u)`` samples on step ``dt`` (s) from state ``z0`` (default rest).

    Parameters
    ----------
    system:
        From :func:`build_nonlinear_system`.
    dt:
        Time step, s.
    u:
        Inputs (T, m) at ``t = k dt`` (linear between samples).
    z0:
        Initial state (N,), default zero.
    contact:
        ``False`` sets the contact force vector to zero: the linear model, by the same
        recursion.
    engine:
        ``"numba"`` (the compiled loop of :mod:`lmopt.railway.nonlinear_kernel`),
        ``"numpy"`` (the reference loop) or ``"auto"`` (numba when installed).

    Returns
    -------
    NonlinearResponse
        Stopped early (``diverged``) when the state becomes non-finite or a wheelset
        leaves the rail by more than :data:`DIVERGED_M`.
    """
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"the time step must be a positive number of seconds, got {dt}")
    u = np.asarray(u, dtype=float)
    if u.ndim == 1:
        u = u[:, None]
    T = u.shape[0]
    N = system.n_states
    if u.shape[1] != system.B.shape[1]:
        raise ValueError(f"u has {u.shape[1]} columns, the system {system.B.shape[1]} inputs")
    cm = system.contact
    nf = cm.n_forces
    w = cm.n_wheelsets
    Phi, G0, G1 = discretise(system.A, system.B, dt, "foh")
    _, H0, H1 = discretise(system.A, system.Bc, dt, "foh")
    z = np.zeros(N) if z0 is None else np.asarray(z0, dtype=float).copy()
    Z = np.empty((T, N))
    Fc = np.zeros((T, nf))
    rows_u = u @ system.Ru.T
    lin = np.zeros((T, N))
    if T > 1:
        lin[:-1] = u[:-1] @ G0.T + u[1:] @ G1.T
    Rz = system.Rz
    PhiH0 = np.hstack([Phi, H0])
    RzH1 = Rz @ H1
    if engine not in ("auto", "numba", "numpy"):
        raise ValueError(f"engine '{engine}' is not one of auto, numba, numpy")
    use_kernel = contact and (engine == "numba" or (engine == "auto" and HAVE_NUMBA))
    if use_kernel:
        Z, Fc, last = run_loop(PhiH0, H1, Rz, RzH1, lin, rows_u, z, cm, DIVERGED_M)
        return _response(system, dt, u, Z[:last], Fc[:last], rows_u, last < T)
    forces = cm.forces_from_rows
    c = forces(Rz @ z + rows_u[0]) if contact else np.zeros(nf)
    Z[0] = z
    Fc[0] = c
    zc = np.empty(N + nf)
    diverged = False
    last = T
    for k in range(T - 1):
        zc[:N] = z
        zc[N:] = c
        base = PhiH0 @ zc + lin[k]
        if contact:
            rb = Rz @ base + rows_u[k + 1]
            cp = forces(rb + RzH1 @ c)
            z = base + H1 @ cp
            c = forces(rb + RzH1 @ cp)
        else:
            z = base
        Z[k + 1] = z
        Fc[k + 1] = c
        if not np.all(np.isfinite(z)) or np.any(np.abs(Rz[4 * w :] @ z) > DIVERGED_M):
            diverged = True
            last = k + 2
            break
    return _response(system, dt, u, Z[:last], Fc[:last], rows_u, diverged)


def _response(
    system: NonlinearSystem,
    dt: float,
    u: np.ndarray,
    Z: np.ndarray,
    Fc: np.ndarray,
    rows_u: np.ndarray,
    diverged: bool,
) -> NonlinearResponse:
    last = Z.shape[0]
    u = u[:last]
    rows = Z @ system.Rz.T + rows_u[:last]
    y = Z @ system.C.T + u @ system.D.T + Fc @ system.Dc.T
    return NonlinearResponse(dt * np.arange(last), y, Z, rows, Fc, diverged)
