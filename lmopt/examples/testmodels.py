"""Scalable test models, exported as numbers like a multibody package would export them.

Two families built on the 17-DOF reference vehicle of :mod:`lmopt.railway.vehicle` (Manchester
Benchmark Vehicle 1, linear lateral model), both WITHOUT the primary lateral springs
(the Location Matrix base model; the devices act through ``V``):

:func:`flexible_vehicle`
    The reference vehicle plus ``n_flex`` lateral bending modes of its carbody:
    ``n = 17 + n_flex`` DOFs, ``r = 4`` devices (primary lateral, one per wheelset).
:func:`train`
    ``N`` reference vehicles (optionally flexible) coupled by inter-car lateral springs and
    dampers between adjacent carbody ends: ``n = N (17 + n_flex)``, ``r = 4 N``, one track
    input per wheelset delayed along the train.

Flexible carbody (derivation)
-----------------------------
The carbody is taken, for its flexibility only, as a uniform free-free Euler-Bernoulli
beam of length ``L`` (24 m) and mass ``m_c`` (32 000 kg), bending laterally. With the beam
coordinate ``xi = x + L/2`` (``x`` forward from the carbody centre, m) its elastic modes are

    phi_k(xi) = cosh(b xi) + cos(b xi) - sigma_k (sinh(b xi) + sin(b xi)),   b = a_k / L,
    cos(a_k) cosh(a_k) = 1  (a_1 = 4.7300, a_2 = 7.8532, ..., a_k -> (k + 1/2) pi),
    sigma_k = (cosh a_k - cos a_k) / (sinh a_k - sin a_k),

normalised so that ``integral_0^L phi_k^2 dxi = L``; they are orthogonal to each other
and to the rigid-body motions ``1`` and ``xi - L/2`` (lateral translation and yaw). So
with the lateral displacement of the carbody axis
``y(x) = y_c + x psi_c + sum_k phi_k(x) q_k`` the kinetic energy separates: each modal
coordinate ``q_k`` (m, the lateral deflection per unit mode shape) has generalised mass
``m_c`` (kg), stiffness ``m_c w_k^2`` (N/m) and damping ``2 zeta w_k m_c`` (Ns/m) with
``w_k = w_1 (a_k / a_1)^2`` (beam scaling), ``f_1 = 9.5 Hz`` (typical first lateral
bending of a 24 m passenger carbody; chosen here) and ``zeta = 0.02``. The rigid-body
inertias keep the benchmark's values (``I_cz`` = 1.97e6 kg m^2 rather than the uniform
beam's ``m_c L^2 / 12`` = 1.54e6): the beam is only the source of mode shapes and modal
masses, a simplification stated here.

Coupling: the only elements attached to the carbody that act laterally are the secondary
lateral springs and dampers (``2 k_sy``, ``2 c_sy`` per bogie) at ``x = +/- l``
(``l = 9.5`` m, beam coordinates 21.5 m and 2.5 m). Their deflection gains
``-phi_k(+/- l) q_k``, i.e. the vehicle's secondary lateral vector ``v`` (17 entries) is
extended by ``-phi(x_j)`` on the modal DOFs, and ``2 k_sy v v^T`` (``2 c_sy v v^T``)
replaces the rigid one. The vertical secondary elements, the anti-roll bar and the bogie
yaw stiffness act on roll and yaw only and are left rigid (the beam's local rotation
``phi_k'(x) q_k`` at the bogie yaw stiffness is neglected, 10.5 kNm/rad). Roll and
lateral bending are not coupled. Mode frequencies grow as ``k^2``: mode 1983 (n = 2000)
is at about 1.7e7 Hz, far above any input, but kept: the aim is a scalable, physically
consistent model, not a converged carbody model.

Train (values chosen here, documented)
--------------------------------------
Vehicle centres ``25 m`` apart (24 m carbody plus a 1 m gap). Between the rear end of car
``j`` (``x = -L/2``) and the front end of car ``j + 1`` (``x = +L/2``), at coupler height
``h = 1.0`` m above rail, a lateral spring ``k_ic = 1e5 N/m`` and damper ``c_ic = 1e4 Ns/m``
on the relative lateral displacement
``[y + x psi - (h - h_c) phi_roll + sum_k phi_k(x) q_k]_j(-L/2) - [...]_(j+1)(+L/2)``.
Every wheelset sees the same alignment, delayed by ``tau = (x_lead - x_wheelset) / V``.

Base properties (checked in the tests)
--------------------------------------
Without the primary lateral springs, ``K0`` has a one-dimensional null space and ``C0``
annihilates it too: all carbodies and bogies translating laterally together (free on the
wheelsets), an undamped rigid-body mode, i.e. a defective double pole at ``s = 0``. At
30 m/s the base is also unstable (a wheelset hunting-type pole; 17 DOFs: real part +1.82
1/s), and adding ``k_py_total V V^T`` (``2 k_py`` = 7.768e6 N/m per wheelset) gives a
stable vehicle (critical speed of the rigid conventional vehicle: about 87 m/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from lmopt.railway.vehicle import (
    DOF_NAMES,
    INPUT_NAMES,
    VehicleParameters,
    build_vehicle,
    wheelset_positions,
)

__all__ = [
    "CARBODY_LENGTH_M",
    "FIRST_BENDING_HZ",
    "INTERCAR_C_NS_M",
    "INTERCAR_K_N_M",
    "MODAL_DAMPING",
    "VEHICLE_PITCH_M",
    "ScalableModel",
    "beam_roots",
    "beam_shapes",
    "flexible_vehicle",
    "train",
]

CARBODY_LENGTH_M: float = 24.0
"""Carbody length L, m (chosen here: a typical 24 m passenger coach body)."""
FIRST_BENDING_HZ: float = 9.5
"""First lateral bending frequency of the free carbody, Hz (chosen here)."""
MODAL_DAMPING: float = 0.02
"""Modal damping ratio of the bending modes (chosen here)."""
VEHICLE_PITCH_M: float = 25.0
"""Distance between the centres of adjacent vehicles of a train, m (chosen here)."""
INTERCAR_K_N_M: float = 1e5
"""Inter-car lateral stiffness between adjacent carbody ends, N/m (chosen here)."""
INTERCAR_C_NS_M: float = 1e4
"""Inter-car lateral damping between adjacent carbody ends, Ns/m (chosen here)."""
COUPLER_HEIGHT_M: float = 1.0
"""Height of the inter-car elements above rail, m (chosen here: coupler height)."""

_N_RIGID = len(DOF_NAMES)
_I = {name: i for i, name in enumerate(DOF_NAMES)}


def beam_roots(n_modes: int) -> np.ndarray:
    """Roots ``a_k`` of ``cos(a) cosh(a) = 1`` for the first ``n_modes`` elastic modes.

    Parameters
    ----------
    n_modes:
        Number of elastic modes (>= 0).

    Returns
    -------
    numpy.ndarray
        ``(n_modes,)`` dimensionless ``a_k = beta_k L``, 4.7300, 7.8532, 10.9956, ...
    """

    def f(a: float) -> float:
        return math.cos(a) - 2.0 * math.exp(-a) / (1.0 + math.exp(-2.0 * a))  # cos - sech

    out = np.empty(n_modes)
    for k in range(1, n_modes + 1):
        out[k - 1] = brentq(f, k * math.pi + 1e-9, (k + 1) * math.pi - 1e-9, xtol=1e-15)
    return out


def beam_shapes(a: np.ndarray, L: float, xi: np.ndarray) -> np.ndarray:
    """Free-free beam mode shapes ``phi_k(xi)``, normalised to ``integral phi^2 = L``.

    Evaluated without overflow for large ``a_k``: with
    ``cosh(b xi) - sigma sinh(b xi) = e^(b xi) (1 - sigma)/2 + e^(-b xi) (1 + sigma)/2`` and
    ``(1 - sigma)/2 = e^-a (cos a - sin a - e^-a) / (1 - e^-2a - 2 e^-a sin a)``.

    Parameters
    ----------
    a:
        ``(k,)`` roots from :func:`beam_roots`.
    L:
        Beam length, m.
    xi:
        ``(p,)`` positions along the beam from one end, m (0 to L).

    Returns
    -------
    numpy.ndarray
        ``(p, k)`` dimensionless mode shapes.
    """
    a = np.asarray(a, dtype=float)[None, :]
    xi = np.asarray(xi, dtype=float)[:, None]
    bx = a * xi / L
    ea = np.exp(-a)
    g = (np.cos(a) - np.sin(a) - ea) / (1.0 - ea * ea - 2.0 * ea * np.sin(a))
    half_one_minus_sigma = ea * g
    sigma = 1.0 - 2.0 * half_one_minus_sigma
    return np.cos(bx) - sigma * np.sin(bx) + np.exp(bx - a) * g + np.exp(-bx) * (1.0 + sigma) / 2.0


@dataclass(frozen=True, eq=False)
class ScalableModel:
    """A test model as exported numbers: ``(s^2 M0 + s C0 + K0 + s Y V V^T) X = B U``.

    Attributes
    ----------
    M0, C0, K0:
        n x n mass (kg, kg m^2), damping (Ns/m, Nms/rad) and stiffness (N/m, Nm/rad; mixed
        off-diagonal) matrices WITHOUT the primary lateral springs; ``K0`` non-symmetric.
        Modal DOFs ``*_bend{k}`` are in m (deflection per unit mode shape).
    B:
        n x m, generalised force per m of track alignment under each wheelset (N/m, Nm/m).
    V:
        n x r primary lateral device locations (one per wheelset; ``Lm = V V^T``).
    dof_names, input_names:
        Names of the DOFs and of the inputs (``v{j}_track_y{i}`` for trains).
    delays:
        ``(m,)`` delay of each input behind the leading wheelset, s.
    positions:
        ``(m,)`` distance of each wheelset behind the leading one, m.
    speed:
        Speed, m/s.
    k_primary:
        Primary lateral stiffness per device (``2 k_py``), N/m: the conventional design.
    n_vehicles, n_flex:
        Number of vehicles and of bending modes per carbody.
    flex_hz:
        ``(n_flex,)`` bending frequencies of the free carbody, Hz.
    params:
        The vehicle parameters.
    """

    M0: np.ndarray
    C0: np.ndarray
    K0: np.ndarray
    B: np.ndarray
    V: np.ndarray
    dof_names: tuple[str, ...]
    input_names: tuple[str, ...]
    delays: np.ndarray
    positions: np.ndarray
    speed: float
    k_primary: float
    n_vehicles: int
    n_flex: int
    flex_hz: np.ndarray
    params: VehicleParameters = field(default_factory=VehicleParameters)
    _roots: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    @property
    def n(self) -> int:
        """Number of DOFs."""
        return self.M0.shape[0]

    @property
    def r(self) -> int:
        """Number of devices (columns of V)."""
        return self.V.shape[1]

    @property
    def n_per_vehicle(self) -> int:
        """DOFs per vehicle, ``17 + n_flex``."""
        return _N_RIGID + self.n_flex

    def carbody_lateral(self, x: float, h: float, vehicle: int = 0) -> np.ndarray:
        """Weights (n,) of the lateral displacement of a carbody point.

        Parameters
        ----------
        x:
            Longitudinal position from the carbody centre, m (forward positive, within
            ``+/- L/2``).
        h:
            Height above rail, m (e.g. 1.0 for the floor).
        vehicle:
            Vehicle index, 0 = leading.

        Returns
        -------
        numpy.ndarray
            ``w`` with ``w^T q = y_c + x psi_c - (h - h_c) phi_c + sum_k phi_k(x) q_k`` (m);
            use it as the weights of an acceleration :class:`~lmopt.dynamics.statespace.Output`.
        """
        if not 0 <= vehicle < self.n_vehicles:
            raise ValueError(f"vehicle {vehicle} not in 0..{self.n_vehicles - 1}")
        w = np.zeros(self.n)
        w[vehicle * self.n_per_vehicle : (vehicle + 1) * self.n_per_vehicle] = _carbody_weights(
            x, h, self.n_flex, self._roots, self.params
        )
        return w

    def conventional_stiffness(self) -> np.ndarray:
        """``K0 + k_primary V V^T``: the stiffness with the primary lateral springs, N/m."""
        return self.K0 + self.k_primary * (self.V @ self.V.T)


def _carbody_weights(
    x: float, h: float, n_flex: int, roots: np.ndarray, p: VehicleParameters
) -> np.ndarray:
    """Lateral displacement of a carbody point on one vehicle's DOFs (17 + n_flex)."""
    w = np.zeros(_N_RIGID + n_flex)
    w[_I["carbody_y"]] = 1.0
    w[_I["carbody_yaw"]] = x
    w[_I["carbody_roll"]] = -(h - p.h_c)
    if n_flex:
        w[_N_RIGID:] = beam_shapes(roots, CARBODY_LENGTH_M, np.array([x + CARBODY_LENGTH_M / 2]))[0]
    return w


def _one_vehicle(
    n_flex: int,
    V: float,
    params: VehicleParameters,
    f1_hz: float,
    zeta: float,
    f_max_hz: float | None = None,
) -> tuple[np.ndarray, ...]:
    """M, C, K, B, Vp, roots, flex_hz of one (flexible) vehicle without primary lateral."""
    if n_flex < 0:
        raise ValueError(f"n_flex must be >= 0, got {n_flex}")
    veh = build_vehicle(V, params, include_primary_lateral=False)
    p = veh.params
    n = _N_RIGID + n_flex
    M = np.zeros((n, n))
    C = np.zeros((n, n))
    K = np.zeros((n, n))
    M[:_N_RIGID, :_N_RIGID] = veh.M0
    C[:_N_RIGID, :_N_RIGID] = veh.C0
    K[:_N_RIGID, :_N_RIGID] = veh.K0
    roots = beam_roots(n_flex)
    flex_hz = f1_hz * (roots / roots[0]) ** 2 if n_flex else np.zeros(0)
    if f_max_hz is not None and n_flex > 1:  # an export's spread, not a free beam's
        flex_hz = np.geomspace(f1_hz, f_max_hz, n_flex)
    if n_flex:
        w = 2.0 * math.pi * flex_hz
        f = slice(_N_RIGID, n)
        M[f, f] = np.diag(np.full(n_flex, p.m_c))
        C[f, f] = np.diag(2.0 * zeta * w * p.m_c)
        K[f, f] = np.diag(w**2 * p.m_c)
        for bogie, xj in (("bogie1", p.l_c), ("bogie2", -p.l_c)):
            v = np.zeros(_N_RIGID)
            v[_I[f"{bogie}_y"]] = 1.0
            v[_I[f"{bogie}_roll"]] = -(p.h_s - p.h_b)
            v[_I["carbody_y"]] = -1.0
            v[_I["carbody_yaw"]] = -xj
            v[_I["carbody_roll"]] = p.h_s - p.h_c
            phi = beam_shapes(roots, CARBODY_LENGTH_M, np.array([xj + CARBODY_LENGTH_M / 2]))[0]
            ve = np.concatenate([v, -phi])
            # replace the rigid 2 k v v^T by the extended one: add the new blocks only
            for mat, coef in ((K, 2.0 * p.k_sy), (C, 2.0 * p.c_sy)):
                full = coef * np.outer(ve, ve)
                full[:_N_RIGID, :_N_RIGID] = 0.0
                mat += full
    B = np.zeros((n, veh.B.shape[1]))
    B[:_N_RIGID] = veh.B
    Vp = np.zeros((n, veh.V_primary.shape[1]))
    Vp[:_N_RIGID] = veh.V_primary
    return M, C, K, B, Vp, roots, flex_hz, p


def _dof_names(n_flex: int) -> tuple[str, ...]:
    return tuple(DOF_NAMES) + tuple(f"carbody_bend{k + 1}" for k in range(n_flex))


def flexible_vehicle(
    n_flex: int,
    V: float,
    params: VehicleParameters | None = None,
    *,
    f1_hz: float = FIRST_BENDING_HZ,
    zeta: float = MODAL_DAMPING,
    f_max_hz: float | None = None,
) -> ScalableModel:
    """The reference vehicle with ``n_flex`` lateral bending modes of its carbody.

    Parameters
    ----------
    n_flex:
        Number of bending modes (>= 0); ``n = 17 + n_flex`` DOFs.
    V:
        Speed, m/s (creep forces depend on it).
    params:
        Vehicle parameters (defaults: :class:`lmopt.railway.vehicle.VehicleParameters`).
    f1_hz:
        First bending frequency of the free carbody, Hz.
    zeta:
        Modal damping ratio of the bending modes.
    f_max_hz:
        None: the free beam's frequencies, ``f1 (beta_k / beta_1)^2`` (mode 1983 is at
        37 GHz, its modal stiffness ~1e24 N/m, beyond what lmopt accepts from an export).
        A value: frequencies spread geometrically from ``f1_hz`` to ``f_max_hz`` (Hz), as
        in a reduced FE export, with the same beam shapes.

    Returns
    -------
    ScalableModel
        Base model without primary lateral springs, ``r = 4``, 4 delayed track inputs.
    """
    p = VehicleParameters() if params is None else params
    M, C, K, B, Vp, roots, flex_hz, p = _one_vehicle(n_flex, V, p, f1_hz, zeta, f_max_hz)
    x = wheelset_positions(p)
    pos = x[0] - x
    return ScalableModel(
        M0=M,
        C0=C,
        K0=K,
        B=B,
        V=Vp,
        dof_names=_dof_names(n_flex),
        input_names=INPUT_NAMES,
        delays=pos / V,
        positions=pos,
        speed=float(V),
        k_primary=p.k_py_total,
        n_vehicles=1,
        n_flex=int(n_flex),
        flex_hz=flex_hz,
        params=p,
        _roots=roots,
    )


def train(
    n_vehicles: int,
    V: float,
    params: VehicleParameters | None = None,
    *,
    n_flex: int = 0,
    k_ic: float = INTERCAR_K_N_M,
    c_ic: float = INTERCAR_C_NS_M,
    pitch: float = VEHICLE_PITCH_M,
    h_coupler: float = COUPLER_HEIGHT_M,
    f1_hz: float = FIRST_BENDING_HZ,
    zeta: float = MODAL_DAMPING,
) -> ScalableModel:
    """``n_vehicles`` reference vehicles coupled by inter-car lateral springs and dampers.

    Parameters
    ----------
    n_vehicles:
        Number of vehicles N (>= 1); ``n = N (17 + n_flex)``, ``r = 4 N``, ``m = 4 N``.
    V:
        Speed, m/s.
    params:
        Vehicle parameters (the same for every vehicle).
    n_flex:
        Bending modes per carbody (see :func:`flexible_vehicle`).
    k_ic, c_ic:
        Inter-car lateral stiffness (N/m) and damping (Ns/m) per coupling.
    pitch:
        Distance between adjacent vehicle centres, m.
    h_coupler:
        Height of the inter-car elements above rail, m.
    f1_hz, zeta:
        As for :func:`flexible_vehicle`.

    Returns
    -------
    ScalableModel
        Base model without primary lateral springs; DOFs ``v{j}_<name>`` (j = 1 leading);
        inputs ``v{j}_track_y{i}`` delayed by their distance behind the leading wheelset.
    """
    if n_vehicles < 1:
        raise ValueError(f"n_vehicles must be >= 1, got {n_vehicles}")
    p = VehicleParameters() if params is None else params
    M1, C1, K1, B1, V1, roots, flex_hz, p = _one_vehicle(n_flex, V, p, f1_hz, zeta)
    nv = M1.shape[0]
    N = n_vehicles
    eye = np.eye(N)
    M = np.kron(eye, M1)
    C = np.kron(eye, C1)
    K = np.kron(eye, K1)
    B = np.kron(eye, B1)
    Vp = np.kron(eye, V1)
    half = CARBODY_LENGTH_M / 2
    rear = _carbody_weights(-half, h_coupler, n_flex, roots, p)
    front = _carbody_weights(half, h_coupler, n_flex, roots, p)
    for j in range(N - 1):
        v = np.zeros(N * nv)
        v[j * nv : (j + 1) * nv] += rear
        v[(j + 1) * nv : (j + 2) * nv] -= front
        K += k_ic * np.outer(v, v)
        C += c_ic * np.outer(v, v)
    xw = wheelset_positions(p)
    x = np.concatenate([xw - j * pitch for j in range(N)])
    pos = x[0] - x
    names = _dof_names(n_flex)
    return ScalableModel(
        M0=M,
        C0=C,
        K0=K,
        B=B,
        V=Vp,
        dof_names=tuple(f"v{j + 1}_{nm}" for j in range(N) for nm in names),
        input_names=tuple(f"v{j + 1}_{nm}" for j in range(N) for nm in INPUT_NAMES),
        delays=pos / V,
        positions=pos,
        speed=float(V),
        k_primary=p.k_py_total,
        n_vehicles=N,
        n_flex=int(n_flex),
        flex_hz=flex_hz,
        params=p,
        _roots=roots,
    )
