"""The nonlinear contact of a configuration: its rows read from every export, and the
model at any speed.

The ``nonlinear:`` section (:mod:`lmopt.config.nonlinear`) names variables; each
operating point and stability export holds its own values (the velocity rows fall as
``1/V``). :func:`contact_models` reads them into one
:class:`lmopt.railway.contact.ContactModel` per export. :class:`SpeedFamily` gives the
matrices and the contact at any speed: an export's own where a speed matches, else each
array fitted entry by entry as ``A_a + A_b / V`` over the exports (the form of linear
creep terms), checked on the exports to :data:`FIT_RTOL` of its largest entry;
``M, C, K`` come from :func:`lmopt.model.speed_fit.fit_speed_model` over the same
exports (the fit the linear critical speed uses).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from lmopt.config.nonlinear import NonlinearConfig
from lmopt.errors import InputError
from lmopt.io.matrices import read_matrix
from lmopt.model.setup import OperatingPoint, Setup
from lmopt.model.speed_fit import fit_speed_model
from lmopt.railway.contact import ContactModel, RollingRadiusTable

__all__ = ["FIT_RTOL", "SpeedFamily", "contact_model", "contact_models"]

FIT_RTOL = 1e-8
"""Largest misfit of the ``A_a + A_b / V`` fit at an export, relative to the array's
largest entry."""

_ARRAYS = ("Gx", "Gv", "Gu", "D", "W", "Q0", "Gq", "Gqv", "Gd", "Gdu", "Wf")


def _file_of(setup: Setup, point: OperatingPoint) -> Path:
    """The model file of an export (where its nonlinear rows are)."""
    cfg = setup.config
    for op in (*cfg.operating_points, *cfg.stability.exports):
        if op.name == point.name:
            return Path(op.model.file if op.model.file is not None else op.model.M.file)
    raise InputError(
        f"export '{point.name}' has no model file to read the nonlinear rows from",
        file=str(cfg.path),
        key="nonlinear",
    )


def contact_model(setup: Setup, point: OperatingPoint) -> ContactModel:
    """The contact at one export; errors name the file and the ``nonlinear`` key."""
    nl: NonlinearConfig | None = setup.config.nonlinear
    if nl is None:
        raise InputError(
            "the configuration has no 'nonlinear' section (the contact rows, friction "
            "coefficient and flange); `lmopt example vehicle` writes one",
            file=str(setup.config.path),
            key="nonlinear",
        )
    file = _file_of(setup, point)
    n, m = point.model.n, point.model.B.shape[1]

    def get(var: str | None, key: str, shape: tuple[int | None, int | None]) -> np.ndarray:
        if var is None:
            return np.zeros(tuple(s or 0 for s in shape))
        a = np.asarray(read_matrix(file, var, key=key), dtype=float)
        if shape[1] is None:  # a vector
            a = a.ravel()
            if shape[0] is not None and a.size != shape[0]:
                raise InputError(
                    f"'{var}' has {a.size} entries; expected {shape[0]}", file=str(file), key=key
                )
            return a
        rows = a.shape[0] if shape[0] is None else shape[0]
        if a.ndim != 2 or a.shape != (rows, shape[1]):
            raise InputError(
                f"'{var}' has shape {a.shape}; expected ({rows}, {shape[1]})",
                file=str(file),
                key=key,
            )
        return a

    k = "nonlinear.creepage"
    Gx = get(nl.creepage["displacement"], f"{k}.displacement", (None, n))
    rows = Gx.shape[0]
    if rows == 0 or rows % 2:
        raise InputError(
            f"'{nl.creepage['displacement']}' has {rows} rows; expected two per wheelset "
            "(longitudinal of the left wheel, lateral)",
            file=str(file),
            key=f"{k}.displacement",
        )
    w = rows // 2
    Gv = get(nl.creepage["velocity"], f"{k}.velocity", (rows, n))
    Gu = get(nl.creepage.get("input"), f"{k}.input", (rows, m))
    wl = nl.wheel_loads
    fl = nl.flange
    rr = None
    if nl.rolling_radius is not None:
        d, dr, lam, r0 = nl.rolling_radius
        rr = RollingRadiusTable(d, dr, lam, r0)
    try:
        return ContactModel(
            Gx=Gx,
            Gv=Gv,
            Gu=Gu,
            D=get(nl.creep_coefficients, "nonlinear.creep_coefficients", (rows, None)),
            W=get(nl.force_map, "nonlinear.force_map", (n, rows)),
            Q0=get(wl["static"], "nonlinear.wheel_loads.static", (rows, None)),
            Gq=get(wl.get("displacement"), "nonlinear.wheel_loads.displacement", (rows, n)),
            Gqv=get(wl.get("velocity"), "nonlinear.wheel_loads.velocity", (rows, n)),
            mu=nl.friction_coefficient,
            law=nl.creep_law,
            load_exponent=nl.kalker_load_exponent,
            Gd=get(fl["displacement"], "nonlinear.flange.displacement", (w, n)),
            Gdu=get(fl.get("input"), "nonlinear.flange.input", (w, m)),
            Wf=get(fl["force_map"], "nonlinear.flange.force_map", (n, w)),
            clearance_m=nl.clearance_m,
            flange_stiffness=nl.flange_stiffness_n_m,
            rolling_radius=rr,
        )
    except ValueError as exc:
        raise InputError(str(exc), file=str(file), key="nonlinear") from None


def contact_models(setup: Setup, points: Sequence[OperatingPoint]) -> list[ContactModel]:
    """:func:`contact_model` of each export."""
    return [contact_model(setup, p) for p in points]


def _fit(speeds: np.ndarray, stack: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    """``A(V) = a + b / V`` by least squares; InputError if it misses an export."""
    X = np.column_stack([np.ones_like(speeds), 1.0 / speeds])
    flat = stack.reshape(stack.shape[0], -1)
    coef, *_ = np.linalg.lstsq(X, flat, rcond=None)
    scale = max(float(np.max(np.abs(flat))), 1e-300)
    err = float(np.max(np.abs(X @ coef - flat))) / scale
    if err > FIT_RTOL:
        raise InputError(
            f"the contact array {name} is not of the form A_a + A_b/V over the exports "
            f"(misfit {err:.2g} of its largest entry); the check at other speeds needs it",
            key="nonlinear",
        )
    shape = stack.shape[1:]
    return coef[0].reshape(shape), coef[1].reshape(shape)


@dataclass
class SpeedFamily:
    """Matrices and contact at any speed (see the module docstring)."""

    points: list[OperatingPoint]
    contacts: list[ContactModel]
    speed_model: object | None
    _fits: dict | None = None

    @classmethod
    def build(cls, setup: Setup) -> SpeedFamily:
        pts = sorted(
            (p for p in (*setup.points, *setup.stability_points) if p.speed_m_s is not None),
            key=lambda p: p.speed_m_s,
        )
        if not pts:
            raise InputError(
                "the nonlinear check needs the vehicle speed of each export: give "
                "'speed_m_s' for the operating points",
                file=str(setup.config.path),
                key="operating_points",
            )
        speeds = [p.speed_m_s for p in pts]
        sm = None
        if len(set(speeds)) == len(speeds) >= 2:
            sm = fit_speed_model(speeds, [(p.model.M, p.model.C, p.model.K) for p in pts])
        return cls(pts, contact_models(setup, pts), sm)

    @property
    def speeds(self) -> np.ndarray:
        return np.array([p.speed_m_s for p in self.points], dtype=float)

    def at(self, V: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, ContactModel]:
        """``(M, C, K, B, contact)`` at speed ``V`` (m/s), B all the model's inputs."""
        for p, c in zip(self.points, self.contacts, strict=True):
            if abs(p.speed_m_s - V) <= 1e-9 * V:
                return p.model.M, p.model.C, p.model.K, p.model.B, c
        sm = self.speed_model
        if sm is None or not getattr(sm, "ok", False) or len(set(self.speeds)) < 2:
            raise InputError(
                f"no export at {V:g} m/s and the exports are not speed-parametric; the "
                "nonlinear critical speed needs exports at two or more speeds",
                key="nonlinear",
            )
        if self._fits is None:
            v = self.speeds
            fits = {}
            for name in _ARRAYS:
                stack = np.stack([np.asarray(getattr(c, name), float) for c in self.contacts])
                fits[name] = _fit(v, stack, name)
            stack = np.stack([p.model.B for p in self.points])
            fits["B"] = _fit(v, stack, "B")
            self._fits = fits
        M, C, K = sm.matrices(V)
        arr = {k: a + b / V for k, (a, b) in self._fits.items()}
        B = arr.pop("B")
        contact = replace(self.contacts[0], **arr)
        return M, C, K, B, contact
