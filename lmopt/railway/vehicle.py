"""A public reference vehicle: the linear LATERAL model of Manchester Benchmark Vehicle 1.

lmopt itself never relies on vehicle physics: users bring numeric matrices exported from
VAMPIRE, SIMPACK, ... This module only builds one public, documented vehicle so that lmopt can
ship it as numbers (``.mat`` exports) and its methods can be checked on a realistic model.

The model
---------
Equation of motion (SI units), in the Laplace domain with a suspension network ``Y(s)``
(admittance, force / relative velocity, Ns/m) at the locations ``V``:

.. math::  (s^2 M_0 + s C_0 + K_0 + s Y(s) V V^T) X(s) = B U(s)

17 degrees of freedom (DOFs), in this order (:data:`DOF_NAMES`)::

    carbody_y, carbody_yaw, carbody_roll,
    bogie1_y, bogie1_yaw, bogie1_roll,
    bogie2_y, bogie2_yaw, bogie2_roll,
    wheelset1_y, wheelset1_yaw, ..., wheelset4_y, wheelset4_yaw

Lateral displacements ``*_y`` are in m, yaw and roll angles in rad. Forces in N, moments in
Nm; hence ``M0`` in kg (kg m^2 on rotational DOFs), ``C0`` in Ns/m (Nms/rad), ``K0`` in N/m
(Nm/rad) and mixed units (N/rad, Nm/m) in the off-diagonal translation-rotation entries.

Sign conventions (right-handed axes, fixed to the track, moving with the vehicle at speed V):

* ``x`` forward (direction of travel), ``y`` lateral to the LEFT, ``z`` UP;
  heights are measured upward from the top of rail.
* yaw ``psi`` is a rotation about ``+z`` (nose to the left is positive); a point of a body at
  longitudinal offset ``x`` from its centre of gravity (CoG) moves laterally by ``+x psi``.
* roll ``phi`` is a rotation about ``+x``; a point at height ``h`` ABOVE the body's CoG moves
  laterally by ``-h phi`` (and a point at lateral offset ``y`` moves vertically by ``+y phi``).
* bogie 1 is the LEADING bogie, its centre at ``x = +l``; bogie 2 at ``x = -l``. Wheelset 1 is
  the leading wheelset of bogie 1 (``x = l + b``), wheelset 2 its trailing one (``x = l - b``),
  wheelsets 3, 4 those of bogie 2 (``x = -l + b``, ``x = -l - b``).

Elements (values: :class:`VehicleParameters`):

* primary (wheelset to bogie frame, at axle height ``h_p``): per axlebox a lateral spring
  ``k_py``, a longitudinal spring ``k_px`` and a vertical spring ``k_pz``, the axleboxes at
  ``y = +/- d_p``. Lumped per wheelset: lateral ``2 k_py`` (the device of
  :attr:`VehicleModel.V_primary`), yaw ``2 k_px d_p^2`` on ``wheelset_yaw - bogie_yaw``, and
  roll ``2 k_pz d_p^2`` on ``-bogie_roll`` (wheelset roll is not a DOF; taken as zero).
* secondary (bogie frame to carbody, at height ``h_s``, at the bogie centre ``x = +/- l``): per
  side a lateral spring ``k_sy`` and damper ``c_sy``, a vertical spring ``k_sz`` and damper
  ``c_sz`` at ``y = +/- d_s`` (roll ``2 k_sz d_s^2``, ``2 c_sz d_s^2``); per bogie an
  anti-roll bar ``k_arb`` and a yaw stiffness ``k_byaw`` on the relative roll / yaw.
* wheel-rail contact: linear Kalker creep forces (spin and gravitational stiffness neglected),
  see :func:`build_vehicle`. They depend on the speed, so one set of matrices holds for one
  speed only, and they make ``K0`` non-symmetric.

Not modelled (stated, not hidden): wheelset roll and vertical motion, all vertical / pitch /
longitudinal DOFs, primary dampers, yaw dampers, the gravitational stiffness of the wheel-rail
contact, the gravity (pendulum) roll terms of bodies on springs, the track-curvature term of
the longitudinal creepage in the DYNAMIC model (``B``; the steady-curving terms below do
include the curvature ``-a0/R``), flange contact, and track flexibility.

Creepages (track-friendliness outputs)
--------------------------------------
Creepage = slip velocity of the WHEEL relative to the rail at the contact point, divided by
``V``, resolved along the local rail (``x`` forward, ``y`` left). The creep force ON THE WHEEL
is ``F = -f gamma`` per wheel (``f11`` longitudinal, ``f22`` lateral). From the rigid-body
kinematics of a coned wheelset rolling at ``V / r0`` (left wheel at ``y = +a0``, rolling
radius ``r0 + conicity (y - y_t)``; the right wheel ``r0 - conicity (y - y_t)``):

* left wheel, longitudinal: ``gamma_x = -(a0 psi'/V + conicity (y - y_t) / r0)``; the right
  wheel's is ``-gamma_x``. (NOTE the sign: the expression ``+a0 psi'/V + ...`` quoted in some
  texts is the creepage of the wheel at ``y = -a0``, or the rail-relative-to-wheel slip.)
* lateral (both wheels): ``gamma_y = y'/V - psi``.

These reproduce the creep terms of ``C0``, ``K0``, ``B`` exactly: the generalised creep force
on the DOFs is ``Q = -(V Gv)^T diag(2 f) gamma`` (``V Gv`` is the Jacobian of the contact
slip velocities, i.e. of the contact points' virtual displacements; the factor 2 sums the two
wheels, whose ``gamma_x`` are opposite and whose lever arms ``-/+ a0`` are opposite), so
``C0_creep = V Gv^T D Gv``, ``K0_creep = V Gv^T D Gx``, ``B = -V Gv^T D Gu`` with
``D = diag(tgamma_weights) = diag(2 f11, 2 f22, ...)`` (:func:`creepage_matrices`).

Wear number of a wheelset (both wheels, J/m = N): per wheel ``T = Fx gamma_x + Fy gamma_y``
with the force magnitudes ``F = f gamma``, i.e. ``f11 gamma_x^2 + f22 gamma_y^2``; the two
wheels have opposite ``gamma_x`` and equal ``gamma_y``, so
``T_gamma,i = 2 f11 gamma_x,i^2 + 2 f22 gamma_y,i^2`` (:func:`tgamma_weights`).

Steady curving
--------------
Radius ``R`` (m), SIGNED: ``1/R > 0`` for a curve turning to the LEFT (centre of curvature on
the ``+y`` side). Unbalanced lateral acceleration ``a`` (m/s^2), signed along ``+y``: the part
of the centripetal acceleration not supplied by the cant, ``a = V^2/R - g h_t / (2 a0)`` for a
left-hand curve with cant ``h_t`` (``a > 0``: cant deficiency on a left-hand curve).

DOFs in the curve: displacements and rotations of every body relative to ONE frame, the
*curve frame*: origin on the track centreline at the carbody centre, ``x`` along the track
tangent there, ``y`` to the left, moving along the curve at ``V`` and so yawing at ``V/R``.
They are NOT relative to the local track under each body, so all suspension kinematics
(``K0``, ``V``) hold unchanged and a device's force in the curve is still set by ``V^T x``;
the curve enters only through the wheel-rail contact and the inertial forces. To first order
in ``1/R``, under wheelset ``i`` (at ``x_i``) the track centreline is at ``y = x_i^2 / (2R)``
and its tangent at yaw ``x_i / R``. Hence, at equilibrium (all time derivatives zero):

* angle of attack ``aoa_i = psi_i - x_i / R`` (rad): wheelset yaw relative to the local track
  tangent, positive nose to the LEFT (about ``+z``);
* ``gamma_y,i = -aoa_i = -psi_i + x_i / R``;
* ``gamma_x,i`` (left wheel) ``= -a0/R - conicity (y_i - x_i^2/(2R)) / r0``: the wheelset yaws
  at ``V/R`` absolutely, which adds ``-a0/R`` to the left (inner) wheel's longitudinal
  creepage; it vanishes on the pure-rolling line ``y_i - x_i^2/(2R) = -r0 a0 / (conicity R)``
  (outward, towards the outer rail, whose wheel then rolls on the larger radius);
* inertia: a pseudo-force ``-m a`` on every body's ``*_y`` DOF (carbody, bogies,
  wheelsets). It acts at each body's CoG and the roll DOFs are rotations about the CoG, so it
  has NO roll (or yaw) generalised force: the roll moments ``m a h`` about the suspension
  levels come from the lever arms already in ``K0``. The wheelset spin's gyroscopic moment
  (roll, not a DOF) and the ``x``-components of second order in ``1/R`` are neglected.

So ``K_total x = curve_F [1/R, a]`` with ``K_total = K0_base + k_device V V^T`` (the
conventional ``K0`` for the primary lateral springs) and
``curve_F[:, 0] = -(V Gv)^T D curve_Gr[:, 0]``, ``curve_F[:, 1] = -m`` on the ``*_y`` rows;
then ``gamma = Gx x + curve_Gr [1/R, a]`` and ``aoa = aoa_G x + aoa_r [1/R, a]``
(:func:`curve_matrices`, :func:`steady_curving`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

__all__ = [
    "CREEP_NAMES",
    "DOF_NAMES",
    "INPUT_NAMES",
    "VehicleModel",
    "VehicleParameters",
    "build_vehicle",
    "free_wheelset",
    "kinematic_wavelength",
    "parameter_table",
    "wheelset_delays",
    "wheelset_positions",
]

_BODIES: tuple[str, ...] = ("carbody", "bogie1", "bogie2")
_WHEELSETS: tuple[str, ...] = ("wheelset1", "wheelset2", "wheelset3", "wheelset4")

#: The 17 DOF names, in matrix order.
DOF_NAMES: tuple[str, ...] = tuple(
    [f"{b}_{d}" for b in _BODIES for d in ("y", "yaw", "roll")]
    + [f"{w}_{d}" for w in _WHEELSETS for d in ("y", "yaw")]
)

#: The 4 input names: track lateral ALIGNMENT (m) under wheelsets 1..4.
INPUT_NAMES: tuple[str, ...] = ("track_y1", "track_y2", "track_y3", "track_y4")

_IDX: dict[str, int] = {name: i for i, name in enumerate(DOF_NAMES)}

#: The 8 creepage names (rows of the creepage output matrices): wheelset i's longitudinal
#: creepage of its LEFT wheel and its lateral creepage, i = 1..4.
CREEP_NAMES: tuple[str, ...] = tuple(f"gamma_{c}{i}" for i in range(1, 5) for c in ("x", "y"))

_IWNICKI = "Iwnicki 1998, Manchester benchmark vehicle 1 (domain notes section 3)"


def _par(value: float, unit: str, source: str) -> Any:
    """A dataclass field with a default value, its unit and its documented source."""
    return field(default=value, metadata={"unit": unit, "source": source})


@dataclass(frozen=True)
class VehicleParameters:
    """Parameters of the reference vehicle (Manchester Benchmark Vehicle 1, lateral model).

    Every field carries its unit and source in ``dataclasses.fields(...)[i].metadata``
    (``"unit"``, ``"source"``); :func:`parameter_table` lists them. Values marked
    "assumed" / "chosen here" are NOT from the benchmark: the benchmark uses real wheel and rail
    profiles and a full 3-D geometry, which a linear lateral model must replace by choices.

    Attributes
    ----------
    m_c, I_cx, I_cz, h_c:
        Carbody mass (kg), roll and yaw inertia (kg m^2), CoG height above rail (m).
    m_b, I_bx, I_bz, h_b:
        Bogie-frame mass (kg), roll and yaw inertia (kg m^2), CoG height above rail (m).
    m_w, I_wz:
        Wheelset mass (kg) and yaw inertia (kg m^2). Its CoG is at the axle, ``r0`` above rail.
    r0, a0, conicity, f11, f22:
        Wheel rolling radius (m), semi-gauge (half the distance between the contact points,
        m), equivalent conicity (-), Kalker longitudinal and lateral creep coefficients (N).
    b, l_c:
        Bogie semi-wheelbase ``b`` (m) and bogie-centre semi-spacing ``l`` (m).
    k_px, k_py, k_pz, d_p, h_p:
        Primary stiffness per axlebox, longitudinal, lateral, vertical (N/m); lateral
        semi-spacing of the axlebox springs (m); height of the primary suspension above rail (m).
    k_sy, c_sy, k_sz, c_sz:
        Secondary stiffness (N/m) and damping (Ns/m) per bogie side, lateral and vertical.
    k_byaw, k_arb:
        Secondary bogie yaw stiffness and anti-roll bar stiffness per bogie (Nm/rad).
    d_s, h_s:
        Lateral semi-spacing of the secondary vertical elements (m) and height above rail of
        the secondary suspension (m).
    """

    # bodies
    m_c: float = _par(32000.0, "kg", _IWNICKI)
    I_cx: float = _par(56800.0, "kg m^2", _IWNICKI)
    I_cz: float = _par(1.97e6, "kg m^2", _IWNICKI)
    h_c: float = _par(1.8, "m", _IWNICKI + "; height of CoG above rail")
    m_b: float = _par(2615.0, "kg", _IWNICKI)
    I_bx: float = _par(1722.0, "kg m^2", _IWNICKI)
    I_bz: float = _par(3067.0, "kg m^2", _IWNICKI)
    h_b: float = _par(0.6, "m", _IWNICKI + "; height of CoG above rail")
    m_w: float = _par(1813.0, "kg", _IWNICKI)
    I_wz: float = _par(1120.0, "kg m^2", _IWNICKI)
    # wheel-rail contact
    r0: float = _par(0.46, "m", _IWNICKI + "; wheel radius, also the axle (wheelset CoG) height")
    a0: float = _par(
        0.75, "m", "assumed: semi-gauge of standard gauge track (contact points ~1.5 m apart)"
    )
    conicity: float = _par(
        0.15,
        "-",
        "chosen here: a mid value of the 0.05-0.2 range for an equivalent conicity (the "
        "benchmark uses real wheel/rail profiles)",
    )
    f11: float = _par(
        1.0e7,
        "N",
        "chosen here: a typical longitudinal Kalker coefficient for this wheelset load "
        "(order 1e7 N, domain notes section 3); spin creep f23 = f33 = 0 neglected",
    )
    f22: float = _par(
        1.0e7,
        "N",
        "chosen here: a typical lateral Kalker coefficient for this wheelset load "
        "(order 1e7 N, domain notes section 3); gravitational stiffness neglected",
    )
    # geometry
    b: float = _par(1.28, "m", _IWNICKI + "; bogie semi-wheelbase")
    l_c: float = _par(9.5, "m", _IWNICKI + "; bogie-centre semi-spacing")
    # primary suspension (per axlebox)
    k_px: float = _par(31.391e6, "N/m", _IWNICKI + "; primary longitudinal per axlebox")
    k_py: float = _par(3.884e6, "N/m", _IWNICKI + "; primary lateral per axlebox")
    k_pz: float = _par(1.22e6, "N/m", _IWNICKI + "; primary vertical per axlebox")
    d_p: float = _par(1.0, "m", _IWNICKI + "; primary lateral semi-spacing")
    h_p: float = _par(
        0.46,
        "m",
        "assumed: primary suspension acts at axle height (= r0), 0.14 m below the bogie CoG",
    )
    # secondary suspension (per bogie side unless stated)
    k_sy: float = _par(160e3, "N/m", _IWNICKI + "; secondary lateral per bogie side")
    c_sy: float = _par(32e3, "Ns/m", _IWNICKI + "; secondary lateral damping per bogie side")
    k_sz: float = _par(430e3, "N/m", _IWNICKI + "; secondary vertical per bogie side")
    c_sz: float = _par(20e3, "Ns/m", _IWNICKI + "; secondary vertical damping per bogie side")
    k_byaw: float = _par(
        10.5e3, "Nm/rad", _IWNICKI + "; bogie yaw stiffness, taken as the total per bogie"
    )
    k_arb: float = _par(940e3, "Nm/rad", _IWNICKI + "; anti-roll bar, per bogie")
    d_s: float = _par(1.0, "m", _IWNICKI + "; secondary lateral semi-spacing")
    h_s: float = _par(
        1.0,
        "m",
        "chosen here: secondary (air spring) elements act 1.0 m above rail, between the "
        "bogie CoG (0.6 m) and the carbody CoG (1.8 m): 0.4 m above the bogie CoG, 0.8 m "
        "below the carbody CoG (typical air-spring mid-height; no value in the notes)",
    )

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, int | float) and math.isfinite(value)):
                raise ValueError(f"VehicleParameters.{f.name} must be a finite number: {value!r}")
            if value < 0:
                raise ValueError(f"VehicleParameters.{f.name} must not be negative: {value!r}")
        for name in ("m_c", "I_cx", "I_cz", "m_b", "I_bx", "I_bz", "m_w", "I_wz", "r0", "a0"):
            if getattr(self, name) <= 0:
                raise ValueError(f"VehicleParameters.{name} must be positive")

    @property
    def k_py_total(self) -> float:
        """Primary lateral stiffness of one wheelset, both sides lumped: ``2 k_py`` (N/m)."""
        return 2.0 * self.k_py


def parameter_table(params: VehicleParameters | None = None) -> str:
    """One line per parameter: ``name = value unit  (source)``.

    Parameters
    ----------
    params:
        The parameters; the defaults if ``None``.

    Returns
    -------
    str
        The table, newline separated.
    """
    params = VehicleParameters() if params is None else params
    lines = []
    for f in fields(params):
        lines.append(
            f"{f.name} = {getattr(params, f.name):.6g} {f.metadata['unit']}  "
            f"({f.metadata['source']})"
        )
    return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class VehicleModel:
    """The linear lateral vehicle at one speed: ``M0 q'' + C0 q' + K0 q = B u``.

    Attributes
    ----------
    M0:
        Mass matrix, 17 x 17, kg (kg m^2 on yaw / roll DOFs); diagonal.
    C0:
        Damping matrix, 17 x 17, Ns/m (Nms/rad): secondary dampers and creep damping (~1/V).
    K0:
        Stiffness matrix, 17 x 17, N/m (Nm/rad, N/rad, Nm/m); NON-symmetric (creep forces).
    B:
        Input matrix, 17 x 4, N/m (Nm/m on the wheelset yaw rows): generalised force per m of
        track alignment under each wheelset.
    V_primary:
        Location matrix of the primary lateral suspension, 17 x 4 (dimensionless on ``*_y``
        rows, m/rad on the bogie yaw and roll rows): column ``i`` maps ``q`` to the relative
        lateral displacement (m) across the primary lateral spring of wheelset ``i + 1``.
    V_secondary:
        Location matrix of the secondary lateral suspension, 17 x 2 (dimensionless on ``*_y``
        rows, m/rad on the yaw and roll rows): column ``j`` maps ``q`` to the relative lateral
        displacement (m) across the secondary lateral elements of bogie ``j + 1`` (both sides
        lumped), at the secondary's height ``h_s``.
    dof_names, input_names:
        :data:`DOF_NAMES` and :data:`INPUT_NAMES`.
    speed:
        Vehicle speed, m/s.
    include_primary_lateral:
        Whether ``K0`` holds the primary lateral stiffness ``k_py_total V V^T``.
    include_secondary_lateral:
        Whether ``K0`` and ``C0`` hold the secondary lateral springs and dampers,
        ``2 k_sy V_secondary V_secondary^T`` and ``2 c_sy V_secondary V_secondary^T``.
    params:
        The parameters used.
    """

    M0: np.ndarray
    C0: np.ndarray
    K0: np.ndarray
    B: np.ndarray
    V_primary: np.ndarray
    V_secondary: np.ndarray
    dof_names: tuple[str, ...]
    input_names: tuple[str, ...]
    speed: float
    include_primary_lateral: bool
    include_secondary_lateral: bool
    params: VehicleParameters

    @property
    def n(self) -> int:
        """Number of DOFs (17)."""
        return self.M0.shape[0]


def wheelset_positions(params: VehicleParameters | None = None) -> np.ndarray:
    """Longitudinal positions of wheelsets 1..4 from the carbody centre, ``x`` forward.

    Parameters
    ----------
    params:
        The parameters; the defaults if ``None``.

    Returns
    -------
    numpy.ndarray
        ``[l + b, l - b, -l + b, -l - b]`` in m.
    """
    p = VehicleParameters() if params is None else params
    return np.array([p.l_c + p.b, p.l_c - p.b, -p.l_c + p.b, -p.l_c - p.b])


def wheelset_delays(V: float, params: VehicleParameters | None = None) -> np.ndarray:
    """Time delays of the track input at wheelsets 1..4 behind the leading wheelset.

    Every wheelset sees the same alignment ``y_t(x)``; wheelset ``i`` reaches a given point of
    track ``tau_i`` after wheelset 1, so ``track_y{i}(t) = track_y1(t - tau_i)`` and in
    frequency input ``i`` carries ``exp(-j w tau_i)``.

    Parameters
    ----------
    V:
        Vehicle speed, m/s (> 0).
    params:
        The parameters; the defaults if ``None``.

    Returns
    -------
    numpy.ndarray
        ``[0, 2b, 2l, 2l + 2b] / V`` in s.
    """
    _check_speed(V)
    x = wheelset_positions(params)
    return (x[0] - x) / V


def kinematic_wavelength(params: VehicleParameters | None = None) -> float:
    """Klingel's kinematic wavelength of a free wheelset, ``2 pi sqrt(r0 a0 / conicity)``.

    Parameters
    ----------
    params:
        The parameters; the defaults if ``None``.

    Returns
    -------
    float
        The wavelength in m (9.53 m for ``r0 = 0.46``, ``a0 = 0.75``, ``conicity = 0.15``).
    """
    p = VehicleParameters() if params is None else params
    if p.conicity <= 0:
        raise ValueError("the kinematic wavelength needs a positive conicity")
    return 2.0 * math.pi * math.sqrt(p.r0 * p.a0 / p.conicity)


def _check_speed(V: float) -> None:
    if not (isinstance(V, int | float | np.floating | np.integer) and math.isfinite(V) and V > 0):
        raise ValueError(f"the speed V must be a finite positive number of m/s, got {V!r}")


def _creep(V: float, p: VehicleParameters) -> tuple[np.ndarray, np.ndarray, float]:
    """Creep damping (2x2), creep stiffness (2x2) and alignment input gain for one wheelset.

    DOFs ``(y, psi)``. Lateral force ``Fy = -2 f22 (y'/V - psi)``, yaw moment
    ``Mz = -2 f11 a0 (a0 psi'/V + conicity (y - y_t) / r0)``; moved to the left-hand side.
    """
    c = np.array([[2.0 * p.f22 / V, 0.0], [0.0, 2.0 * p.f11 * p.a0**2 / V]])
    kt = 2.0 * p.f11 * p.a0 * p.conicity / p.r0
    k = np.array([[0.0, -2.0 * p.f22], [kt, 0.0]])
    return c, k, kt


def free_wheelset(
    V: float, params: VehicleParameters | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One unsuspended wheelset on rigid track: DOFs ``(y, yaw)``, linear creep forces only.

    Parameters
    ----------
    V:
        Speed, m/s.
    params:
        The parameters (``m_w``, ``I_wz``, ``r0``, ``a0``, ``conicity``, ``f11``, ``f22``).

    Returns
    -------
    M, C, K:
        2 x 2 mass (kg, kg m^2), creep damping (Ns/m, Nms/rad) and creep stiffness matrices
        ``[[0, -2 f22], [2 f11 a0 conicity / r0, 0]]`` (N/rad, Nm/m): ``M q'' + C q' + K q = 0``.
        In the limit of infinite creep coefficients the motion is Klingel's kinematic
        oscillation, ``w = V sqrt(conicity / (r0 a0))``.
    """
    _check_speed(V)
    p = VehicleParameters() if params is None else params
    c, k, _ = _creep(V, p)
    return np.diag([p.m_w, p.I_wz]), c, k


def _add(K: np.ndarray, v: np.ndarray, k: float) -> None:
    """Add an element of stiffness (or damping) ``k`` across the relative coordinate ``v^T q``."""
    K += k * np.outer(v, v)


def _vec(**entries: float) -> np.ndarray:
    v = np.zeros(len(DOF_NAMES))
    for name, value in entries.items():
        v[_IDX[name]] += value
    return v


def _primary_lateral_vector(p: VehicleParameters, i: int) -> np.ndarray:
    """Relative lateral displacement across the primary lateral springs of wheelset ``i``."""
    bogie = "bogie1" if i < 2 else "bogie2"
    x_i = p.b if i % 2 == 0 else -p.b  # position of the wheelset in its bogie, x forward
    h = p.h_p - p.h_b  # height of the spring above the bogie CoG (negative: below)
    ws = _WHEELSETS[i]
    # y_w - (y_b + x_i psi_b - h phi_b); the spring is at the wheelset CoG (axle) height.
    return _vec(**{f"{ws}_y": 1.0, f"{bogie}_y": -1.0, f"{bogie}_yaw": -x_i, f"{bogie}_roll": h})


def _secondary_lateral_vector(p: VehicleParameters, j: int) -> np.ndarray:
    """Relative lateral displacement across the secondary lateral elements of bogie ``j``.

    ``y_b - (h_s - h_b) phi_b - (y_c + x_j psi_c - (h_s - h_c) phi_c)``, bogie ``j`` at
    ``x_j = +l`` (``j = 0``, leading) or ``-l``; both sides have the same lateral kinematics.
    """
    bogie, xj = ("bogie1", p.l_c) if j == 0 else ("bogie2", -p.l_c)
    return _vec(
        **{
            f"{bogie}_y": 1.0,
            f"{bogie}_roll": -(p.h_s - p.h_b),
            "carbody_y": -1.0,
            "carbody_yaw": -xj,
            "carbody_roll": p.h_s - p.h_c,
        }
    )


def build_vehicle(
    V: float,
    params: VehicleParameters | None = None,
    *,
    include_primary_lateral: bool,
    include_secondary_lateral: bool = True,
) -> VehicleModel:
    """Build the 17-DOF linear lateral model at speed ``V``.

    Parameters
    ----------
    V:
        Vehicle speed, m/s (> 0). Creep damping falls as ``1/V``.
    params:
        The parameters; :class:`VehicleParameters` defaults if ``None``.
    include_primary_lateral:
        ``False``: ``K0`` lacks the primary lateral springs (the base model the Location Matrix
        method starts from, to which the device ``Y(s)`` is added through ``V_primary``).
        ``True``: they are included (the conventional vehicle), and exactly
        ``K0_with = K0_without + 2 k_py V_primary V_primary^T``.
    include_secondary_lateral:
        ``True`` (the default): ``K0`` and ``C0`` hold the secondary lateral springs and
        dampers. ``False``: they are removed (the base model for a device in the secondary
        lateral position, added through ``V_secondary``), and exactly
        ``K0_with = K0_without + 2 k_sy V_secondary V_secondary^T``, likewise ``C0`` with
        ``2 c_sy``.

    Returns
    -------
    VehicleModel
        ``M0``, ``C0``, ``K0`` (17 x 17), ``B`` (17 x 4), ``V_primary`` (17 x 4) and names.

    Notes
    -----
    Primary lateral device of wheelset ``i`` (column ``i`` of ``V_primary``): both sides'
    lateral springs lumped, ``2 k_py``, acting on
    ``wheelset_y - (bogie_y + x_i bogie_yaw - (h_p - h_b) bogie_roll)``, with ``x_i = +b``
    (leading wheelset of its bogie) or ``-b`` and ``h_p - h_b`` the height of the spring above
    the bogie CoG (``0.46 - 0.6 = -0.14`` m by default: the spring is below the CoG).

    Creep forces (linear Kalker, per wheelset; left-hand side terms in ``C0``, ``K0``, ``B``):

    * lateral ``Fy = -2 f22 (y'/V - psi)``: ``C0[y, y] += 2 f22 / V``, ``K0[y, psi] -= 2 f22``;
    * yaw ``Mz = -2 f11 a0 (a0 psi'/V + conicity (y - y_t) / r0)``:
      ``C0[psi, psi] += 2 f11 a0^2 / V``, ``K0[psi, y] += 2 f11 a0 conicity / r0`` and
      ``B[psi, i] = 2 f11 a0 conicity / r0`` for the alignment ``y_t`` under wheelset ``i``.

    ``K0`` is therefore non-symmetric (``-2 f22`` versus ``+2 f11 a0 conicity / r0``), and
    this is preserved. No track-VELOCITY inputs are needed: relative to the rail, the lateral
    creepage is ``(y' - y_t')/V - (psi - psi_t)`` with the rail's yaw angle
    ``psi_t = dy_t/dx = y_t'/V``, so the track terms cancel exactly and the lateral creepage is
    ``y'/V - psi``. The track-curvature term ``-a0 d^2y_t/dx^2`` of the longitudinal creepage
    is neglected, as in the standard model. Spin creep and the gravitational stiffness are
    neglected.
    """
    _check_speed(V)
    p = VehicleParameters() if params is None else params
    n = len(DOF_NAMES)
    at = _IDX

    M = np.zeros((n, n))
    C = np.zeros((n, n))
    K = np.zeros((n, n))
    B = np.zeros((n, len(INPUT_NAMES)))

    # --- masses
    for body, (m, ix, iz) in {
        "carbody": (p.m_c, p.I_cx, p.I_cz),
        "bogie1": (p.m_b, p.I_bx, p.I_bz),
        "bogie2": (p.m_b, p.I_bx, p.I_bz),
    }.items():
        M[at[f"{body}_y"], at[f"{body}_y"]] = m
        M[at[f"{body}_yaw"], at[f"{body}_yaw"]] = iz
        M[at[f"{body}_roll"], at[f"{body}_roll"]] = ix
    for ws in _WHEELSETS:
        M[at[f"{ws}_y"], at[f"{ws}_y"]] = p.m_w
        M[at[f"{ws}_yaw"], at[f"{ws}_yaw"]] = p.I_wz

    # --- secondary suspension (bogie j at x = +/- l, elements at height h_s)
    V_secondary = np.column_stack([_secondary_lateral_vector(p, j) for j in range(2)])
    for j, bogie in enumerate(("bogie1", "bogie2")):
        if include_secondary_lateral:
            _add(K, V_secondary[:, j], 2.0 * p.k_sy)
            _add(C, V_secondary[:, j], 2.0 * p.c_sy)
        # vertical springs / dampers at y = +/- d_s: roll of bogie relative to carbody
        v_roll = _vec(**{f"{bogie}_roll": 1.0, "carbody_roll": -1.0})
        _add(K, v_roll, 2.0 * p.k_sz * p.d_s**2 + p.k_arb)
        _add(C, v_roll, 2.0 * p.c_sz * p.d_s**2)
        # yaw stiffness of the bogie relative to the carbody
        _add(K, _vec(**{f"{bogie}_yaw": 1.0, "carbody_yaw": -1.0}), p.k_byaw)

    # --- primary suspension and creep forces
    V_primary = np.zeros((n, len(_WHEELSETS)))
    c_cr, k_cr, k_track = _creep(V, p)
    for i, ws in enumerate(_WHEELSETS):
        bogie = "bogie1" if i < 2 else "bogie2"
        V_primary[:, i] = _primary_lateral_vector(p, i)
        # longitudinal springs at y = +/- d_p: yaw of the wheelset relative to the bogie
        _add(K, _vec(**{f"{ws}_yaw": 1.0, f"{bogie}_yaw": -1.0}), 2.0 * p.k_px * p.d_p**2)
        # vertical springs at y = +/- d_p: bogie roll against the (non-rolling) wheelset
        _add(K, _vec(**{f"{bogie}_roll": 1.0}), 2.0 * p.k_pz * p.d_p**2)
        # creep forces
        rows = [at[f"{ws}_y"], at[f"{ws}_yaw"]]
        C[np.ix_(rows, rows)] += c_cr
        K[np.ix_(rows, rows)] += k_cr
        B[at[f"{ws}_yaw"], i] = k_track

    if include_primary_lateral:
        for i in range(len(_WHEELSETS)):
            _add(K, V_primary[:, i], p.k_py_total)

    return VehicleModel(
        M0=M,
        C0=C,
        K0=K,
        B=B,
        V_primary=V_primary,
        V_secondary=V_secondary,
        dof_names=DOF_NAMES,
        input_names=INPUT_NAMES,
        speed=float(V),
        include_primary_lateral=bool(include_primary_lateral),
        include_secondary_lateral=bool(include_secondary_lateral),
        params=p,
    )


# --------------------------------------------------------------------------------------------
# creepages and steady curving (see the module docstring for the derivations)
# --------------------------------------------------------------------------------------------
