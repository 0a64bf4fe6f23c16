"""A minimal state-space realisation of one device's admittance, for use outside lmopt.

The device is a one-port: its input is the relative velocity across it,
``v = xdot_1 - xdot_2`` (m/s), and its output the force it transmits, ``F``
(N), with ``F(s) = Y(s) v(s)``. A network with an inerter in parallel with the
rest has ``Y(s) -> b_inf s`` at high frequency, so ``Y`` is improper and has
no ``(A, B, C, D)`` from velocity to force alone. The realisation is therefore

    dx/dt = A x + B v
    F     = C x + D v + E dv/dt

with ``E = b_inf`` (kg, 0 unless an inerter is in parallel with everything
else). ``(A, B, C, D)`` realises the proper part ``Y(s) - E s`` with as many
states as the degree of its (coprime) denominator, which is the least
possible: the realisation is minimal. A spring path gives ``A`` an eigenvalue
at 0, the integrator that turns velocity into spring deflection: that pole is
the device's own (``k/s``), not a spurious state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import matrix_balance

from lmopt.devices.polynomials import format_polynomial

__all__ = ["DeviceRealisation", "realise_admittance"]

INPUT = "relative velocity across the device, v = xdot_1 - xdot_2 (m/s)"
OUTPUT = "force transmitted by the device, F (N)"
EQUATIONS = "dx/dt = A x + B v;  F = C x + D v + E dv/dt"


@dataclass(frozen=True)
class DeviceRealisation:
    """``dx/dt = A x + B v``, ``F = C x + D v + E dv/dt`` (see the module docstring).

    Attributes
    ----------
    A : ndarray, shape (q, q)
        State matrix, 1/s.
    B : ndarray, shape (q, 1)
        Input matrix (input: relative velocity, m/s).
    C : ndarray, shape (1, q)
        Output matrix (output: force, N).
    D : ndarray, shape (1, 1)
        Direct damping, Ns/m.
    E : float
        Inertance multiplying ``dv/dt``, kg.
    num, den : ndarray
        ``Y(s) = num(s) / den(s)``, highest power first, ``den`` monic.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    E: float
    num: np.ndarray
    den: np.ndarray

    @property
    def n_states(self) -> int:
        """Number of states ``q``."""
        return int(self.A.shape[0])

    def record(self) -> dict:
        """The exported form of the device (``lmopt export``): ``num``, ``den``, the
        admittance as text, ``A`` .. ``E`` and the meaning of input, output and equations."""
        return {
            "num": self.num,
            "den": self.den,
            "admittance": f"Y(s) = ({format_polynomial(self.num)}) / "
            f"({format_polynomial(self.den)}) [Ns/m]",
            "A": self.A,
            "B": self.B,
            "C": self.C,
            "D": self.D,
            "E": float(self.E),
            "input": INPUT,
            "output": OUTPUT,
            "equations": EQUATIONS,
        }

    def frequency_response(self, f_hz: np.ndarray) -> np.ndarray:
        """``C (j w I - A)^-1 B + D + E j w`` at ``f_hz`` (Hz), Ns/m, shape ``(n_freq,)``."""
        s = 2j * np.pi * np.asarray(f_hz, dtype=float)
        q = self.n_states
        out = np.full(s.shape, self.D[0, 0] + 0j) + self.E * s
        if q:
            eye = np.eye(q)
            for k, sk in enumerate(s.ravel()):
                x = np.linalg.solve(sk * eye - self.A, self.B[:, 0])
                out.flat[k] += self.C[0] @ x
        return out


def _trim(p: np.ndarray) -> np.ndarray:
    nz = np.flatnonzero(p)
    return p[nz[0] :] if nz.size else np.zeros(1)


def realise_admittance(num: np.ndarray, den: np.ndarray) -> DeviceRealisation:
    """A minimal realisation of ``Y(s) = num(s) / den(s)`` (force / relative velocity).

    Parameters
    ----------
    num, den : array_like, shape (p + 1,) and (q + 1,)
        Coefficients, highest power first, without common roots (as stored in
        a results file or given by :meth:`lmopt.networks.Admittance.cancelled`).
        ``p <= q + 1``: at most an inerter's ``s`` at high frequency.

    Returns
    -------
    DeviceRealisation
        ``q`` states, controllable canonical form balanced by a diagonal similarity.

    Raises
    ------
    ValueError
        ``p > q + 1`` (not the admittance of a spring-damper-inerter network) or a
        zero denominator.
    """
    num = _trim(np.asarray(num, dtype=float))
    den = _trim(np.asarray(den, dtype=float))
    if not np.any(den):
        raise ValueError("the denominator of Y(s) is zero")
    num, den = num / den[0], den / den[0]
    q = den.size - 1
    if num.size > den.size + 1:
        raise ValueError(
            f"Y(s) has relative degree {q - num.size + 1}: a network of springs, dampers and "
            "inerters has at most one power of s more in the numerator"
        )
    E = 0.0
    if num.size == den.size + 1:  # Y = E s + proper remainder
        E = float(num[0])
        num = _trim(np.polysub(num, E * np.concatenate([den, [0.0]])))
        num = num[-den.size :] if num.size > den.size else num
    num = np.concatenate([np.zeros(den.size - num.size), num])  # length q + 1
    d = float(num[0])
    rem = num[1:] - d * den[1:]  # strictly proper numerator, length q
    A = np.zeros((q, q))
    if q:
        A[:-1, 1:] = np.eye(q - 1)
        A[-1, :] = -den[:0:-1]
    B = np.zeros((q, 1))
    if q:
        B[-1, 0] = 1.0
    C = rem[::-1].reshape(1, q)
    if q:
        _, (scale, _perm) = matrix_balance(A, permute=False, separate=True)
        A = A * scale[None, :] / scale[:, None]
        B = B / scale[:, None]
        C = C * scale[None, :]
    return DeviceRealisation(A, B, C, np.array([[d]]), E, _trim_num(num, E, den), den)


def _trim_num(num_proper: np.ndarray, E: float, den: np.ndarray) -> np.ndarray:
    """The full numerator ``E s den(s) + num_proper(s)``, highest power first."""
    full = np.polyadd(E * np.concatenate([den, [0.0]]), num_proper) if E else num_proper
    return _trim(np.asarray(full, dtype=float))
