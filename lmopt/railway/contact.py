"""The nonlinear wheel-rail contact over an exported linear model.

The exported matrices hold LINEAR creep forces. This model replaces them by nonlinear
ones: the generalised contact force added to the right-hand side of
``M0 x'' + C0 x' + K0 x = B u + ...`` is

.. math::  W (F_{nl}(\\gamma, Q) - F_{lin}(\\gamma)) + W_f F_f(d)

* ``gamma = Gx x + Gv x' + Gu u``: the creepage rows of the export, two per wheelset
  (longitudinal creepage of its LEFT wheel and lateral creepage; the right wheel has
  ``-gamma_x`` and the same ``gamma_y``);
* ``F_lin = -D gamma``: the linear creep forces the export holds, ``D`` (N) per row the
  coefficient of both wheels (``2 f11``, ``2 f22``);
* ``F_nl``: per row the same combination of the two wheels' forces from a creep law
  (:mod:`lmopt.railway.creep`), ``F_x,left - F_x,right`` and ``F_y,left + F_y,right``,
  each wheel at its own normal load ``Q = Q_static + Gq x + Gqv x'`` (load rows of the
  state; left then right wheel of each wheelset) and friction coefficient ``mu``;
* ``W`` (n x rows): the map from the row forces to generalised forces (for the reference
  vehicle ``W = V Gv^T``);
* ``d = Gd x + Gdu u``: each wheelset's lateral displacement relative to the rail (m);
  the flange is a dead-band spring ``F_f = -k (d - c sign d)`` for ``|d| > c`` (zero
  inside the clearance ``c``), mapped by ``W_f`` (n x wheelsets);
* optionally the rolling-radius difference ``Delta r(d)`` of a wheel/rail profile pair
  (a table, m against m) replaces the export's conicity term of ``gamma_x``:
  ``gamma_x += (lambda d - Delta r(d) / 2) / r0``.

At small creepage, with loads near the static ones and no flange contact, ``F_nl = F_lin``
to second order and the model is the exported linear model.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from lmopt.railway.creep import CREEP_LAWS, creep_forces

__all__ = ["ContactModel", "RollingRadiusTable"]


@dataclass(frozen=True)
class RollingRadiusTable:
    """Rolling-radius difference ``Delta r = r_left - r_right`` (m) against ``d`` (m).

    ``conicity`` and ``r0`` (m) are those of the export's linear term ``2 conicity d``,
    which the table replaces; beyond the table the end values hold.
    """

    d_m: np.ndarray
    delta_r_m: np.ndarray
    conicity: float
    r0_m: float

    def __post_init__(self) -> None:
        d = np.asarray(self.d_m, float)
        if d.ndim != 1 or d.size < 2 or np.any(np.diff(d) <= 0):
            raise ValueError("the rolling-radius table needs increasing lateral displacements")
        if np.shape(self.delta_r_m) != d.shape:
            raise ValueError("the rolling-radius table needs one radius difference per row")

    def correction(self, d: np.ndarray) -> np.ndarray:
        """The change of the left wheel's longitudinal creepage: ``(lambda d - Dr(d)/2)/r0``."""
        dr = np.interp(d, self.d_m, self.delta_r_m)
        return (self.conicity * d - 0.5 * dr) / self.r0_m


@dataclass(frozen=True)
class ContactModel:
    """Nonlinear creep, load variation and flange contact (see the module docstring).

    Shapes: ``n`` DOFs, ``m`` inputs, ``w`` wheelsets, ``2 w`` creepage rows ordered
    ``x_1, y_1, x_2, y_2, ...`` and ``2 w`` wheels ordered ``left_1, right_1, ...``.

    Attributes
    ----------
    Gx, Gv, Gu:
        Creepage rows, (2w, n), (2w, n), (2w, m): 1/m, s/m and 1/m (rad on rotations).
    D:
        Linear coefficient of each row, both wheels (N), (2w,).
    W:
        Generalised force of a unit row force, (n, 2w).
    Q0:
        Static wheel loads, N, (2w,).
    Gq, Gqv:
        Load rows: change of each wheel's load per unit state (N/m, N/rad) and velocity.
    mu:
        Friction coefficient.
    law:
        One of :data:`lmopt.railway.creep.CREEP_LAWS`.
    load_exponent:
        Kalker coefficients scale as ``(Q/Q0)^load_exponent``.
    Gd, Gdu:
        Lateral displacement of each wheelset relative to the rail, (w, n) and (w, m).
    Wf:
        Generalised force of a unit lateral flange force on each wheelset, (n, w).
    clearance_m, flange_stiffness:
        Flange clearance (m) and contact stiffness (N/m); ``flange_stiffness = 0`` for none.
    rolling_radius:
        Optional :class:`RollingRadiusTable`.
    """

    Gx: np.ndarray
    Gv: np.ndarray
    Gu: np.ndarray
    D: np.ndarray
    W: np.ndarray
    Q0: np.ndarray
    Gq: np.ndarray
    Gqv: np.ndarray
    mu: float
    law: str
    load_exponent: float
    Gd: np.ndarray
    Gdu: np.ndarray
    Wf: np.ndarray
    clearance_m: float
    flange_stiffness: float
    rolling_radius: RollingRadiusTable | None = None

    def __post_init__(self) -> None:
        if self.law not in CREEP_LAWS:
            raise ValueError(f"creep law '{self.law}' is not one of {', '.join(CREEP_LAWS)}")
        rows, n = np.shape(self.Gx)
        if rows % 2 or rows == 0:
            raise ValueError("the creepage rows come in pairs (x, y) per wheelset")
        w = rows // 2
        m = np.shape(self.Gu)[1]
        shapes = {
            "Gv": (np.shape(self.Gv), (rows, n)),
            "Gu": (np.shape(self.Gu), (rows, m)),
            "D": (np.shape(self.D), (rows,)),
            "W": (np.shape(self.W), (n, rows)),
            "Q0": (np.shape(self.Q0), (rows,)),
            "Gq": (np.shape(self.Gq), (rows, n)),
            "Gqv": (np.shape(self.Gqv), (rows, n)),
            "Gd": (np.shape(self.Gd), (w, n)),
            "Gdu": (np.shape(self.Gdu), (w, m)),
            "Wf": (np.shape(self.Wf), (n, w)),
        }
        for name, (got, want) in shapes.items():
            if got != want:
                raise ValueError(f"contact model: {name} has shape {got}, expected {want}")
        if not (self.mu > 0):
            raise ValueError("the friction coefficient must be positive")
        if np.any(np.asarray(self.Q0) <= 0):
            raise ValueError("the static wheel loads must be positive")
        if self.clearance_m < 0 or self.flange_stiffness < 0:
            raise ValueError("the flange clearance and stiffness must not be negative")
        # per-wheel constants, wheels ordered [left_1..left_w, right_1..right_w]
        order = np.concatenate([np.arange(0, rows, 2), np.arange(1, rows, 2)])
        D = np.asarray(self.D, dtype=float)
        consts = {
            "_wheel_order": order,
            "_f11_wheels": np.tile(0.5 * D[0::2], 2),
            "_f22_wheels": np.tile(0.5 * D[1::2], 2),
            "_Q0_wheels": np.asarray(self.Q0, dtype=float)[order],
        }
        consts["_inv_Q0_wheels"] = 1.0 / consts["_Q0_wheels"]
        for key, value in consts.items():
            object.__setattr__(self, key, value)

    @property
    def n_wheelsets(self) -> int:
        return self.Gx.shape[0] // 2

    @property
    def n_forces(self) -> int:
        """Length of the contact force vector: ``2w`` row corrections and ``w`` flange forces."""
        return 3 * self.n_wheelsets

    @property
    def force_map(self) -> np.ndarray:
        """``[W, Wf]`` (n, 3w): generalised forces of the contact force vector."""
        return np.hstack([self.W, self.Wf])

    def with_law(self, law: str) -> ContactModel:
        """The same contact with another creep law."""
        return replace(self, law=law)

    def row_blocks(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Stacked linear rows: ``[gamma; Q - Q0; d] = Rx x + Rv x' + Ru u`` (each (5w, .))."""
        w = self.n_wheelsets
        zero_v = np.zeros((w, self.Gx.shape[1]))
        Rx = np.vstack([self.Gx, self.Gq, self.Gd])
        Rv = np.vstack([self.Gv, self.Gqv, zero_v])
        Ru = np.vstack([self.Gu, np.zeros((2 * w, self.Gu.shape[1])), self.Gdu])
        return Rx, Rv, Ru

    def forces_from_rows(self, rows: np.ndarray) -> np.ndarray:
        """The contact force vector (3w,) or (T, 3w) from the stacked rows (5w,) or (T, 5w).

        The first ``2w`` entries are ``F_nl - F_lin`` per creepage row (N), the last ``w``
        the flange forces (N, on the wheelset, towards the track centre). Both wheels of
        every wheelset are evaluated in one vector (left wheels, then right wheels).
        """
        w = self.n_wheelsets
        r = np.asarray(rows, dtype=float)
        gamma = r[..., : 2 * w]
        d = r[..., 4 * w :]
        gx = gamma[..., 0::2]
        gy = gamma[..., 1::2]
        if self.rolling_radius is not None:
            gx = gx + self.rolling_radius.correction(d)
        # wheels: [left_1..left_w, right_1..right_w]
        Q = self._Q0_wheels + r[..., 2 * w : 4 * w][..., self._wheel_order]
        sx = np.concatenate([gx, -gx], axis=-1)
        sy = np.concatenate([gy, gy], axis=-1)
        f11, f22 = self._f11_wheels, self._f22_wheels
        if self.load_exponent != 0.0:
            ratio = (np.maximum(Q, 0.0) * self._inv_Q0_wheels) ** self.load_exponent
            f11, f22 = f11 * ratio, f22 * ratio
        Fx, Fy = creep_forces(self.law, sx, sy, f11, f22, Q, self.mu)
        out = np.empty((*r.shape[:-1], 3 * w))
        # F_nl - F_lin per row; F_lin = -D gamma with the export's (linear) gamma
        out[..., 0 : 2 * w : 2] = Fx[..., :w] - Fx[..., w:] + self.D[0::2] * gamma[..., 0::2]
        out[..., 1 : 2 * w : 2] = Fy[..., :w] + Fy[..., w:] + self.D[1::2] * gy
        if self.flange_stiffness > 0:
            c = self.clearance_m
            out[..., 2 * w :] = -self.flange_stiffness * (
                np.maximum(d - c, 0.0) + np.minimum(d + c, 0.0)
            )
        else:
            out[..., 2 * w :] = 0.0
        return out

    def utilisation(self, rows: np.ndarray) -> np.ndarray:
        """Each wheel's linear-theory force over the friction limit, ``|F_L| / (mu Q)``.

        Above 1 the linear model would ask for more than friction can give: the creep
        force saturates there. Shape (..., 2w), left wheels then right wheels.
        """
        w = self.n_wheelsets
        r = np.asarray(rows, dtype=float)
        gx = r[..., 0 : 2 * w : 2]
        gy = r[..., 1 : 2 * w : 2]
        if self.rolling_radius is not None:
            gx = gx + self.rolling_radius.correction(r[..., 4 * w :])
        Q = self._Q0_wheels + r[..., 2 * w : 4 * w][..., self._wheel_order]
        f11, f22 = self._f11_wheels, self._f22_wheels
        if self.load_exponent != 0.0:
            ratio = (np.maximum(Q, 0.0) * self._inv_Q0_wheels) ** self.load_exponent
            f11, f22 = f11 * ratio, f22 * ratio
        FL = np.hypot(f11 * np.concatenate([gx, gx], axis=-1),
                      f22 * np.concatenate([gy, gy], axis=-1))
        return FL / (self.mu * np.maximum(Q, 1e-12))

    def wheel_loads(self, rows: np.ndarray) -> np.ndarray:
        """Wheel loads (N) from the stacked rows: ``Q0 + Gq x + Gqv x'``."""
        w = self.n_wheelsets
        return self.Q0 + np.asarray(rows)[..., 2 * w : 4 * w]
