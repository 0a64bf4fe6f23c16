"""A speed-parametric model from exports at several speeds, and the critical speed on it.

Many exported creep models are exactly affine in a few functions of the speed V: with
linear (Kalker) creep forces the creep damping falls as 1/V and the creep stiffness
does not depend on V, so ``C(V) = C_a + C_b / V`` and ``M``, ``K`` are constant. Each
matrix ``A`` of ``M, C, K`` is fitted, entry by entry, as

.. math::  A(V) = \\sum_j \\phi_j(V) A_j

on the smallest basis of :data:`BASES` (``1``; ``1, 1/V``; ``1, V``; ``1, 1/V, V``;
``1, 1/V, V, V^2``) that reproduces every export held out in turn (a fit on the others,
leave-one-out) to :data:`HOLDOUT_RTOL` of the matrix's largest entry, i.e. to rounding.
The coefficients are then fitted on all exports. A basis needs at least one export
more than it has functions; when none passes, :func:`fit_speed_model` says so (with the
smallest hold-out error it saw) and :func:`critical_speed` falls back to linear
interpolation of ``max Re p`` between the two exports around the crossing, with the
width of that bracket as its error.

The critical speed is the lowest speed at which the least-damped physical pole of the
model with the network ``Y(s)`` at the device locations reaches the imaginary axis
(``max Re p >= 0``), by a scan of :data:`SCAN_POINTS` speeds over the search range then
bisection to ``tol`` (m/s).

Units: speeds in m/s, poles in rad/s (real parts 1/s), matrices as exported (kg, Ns/m,
N/m; rotational DOFs kg m^2, Nms/rad, Nm/rad).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.dynamics.location import LocationMatrix
from lmopt.dynamics.statespace import physical_poles

__all__ = [
    "BASES",
    "HOLDOUT_RTOL",
    "CriticalSpeed",
    "SpeedModel",
    "critical_speed",
    "fit_speed_model",
    "max_real_part",
]

_FUNCTIONS: dict[str, Callable[[float], float]] = {
    "1": lambda v: 1.0,
    "1/V": lambda v: 1.0 / v,
    "V": lambda v: v,
    "V^2": lambda v: v * v,
}

BASES: tuple[tuple[str, ...], ...] = (
    ("1",),
    ("1", "1/V"),
    ("1", "V"),
    ("1", "1/V", "V"),
    ("1", "1/V", "V", "V^2"),
)
"""Candidate bases, smallest first."""

HOLDOUT_RTOL = 1e-9
"""A held-out export must be reproduced to this fraction of the matrix's largest entry."""

SCAN_POINTS = 120
"""Speeds scanned before bisection (uniform over the search range)."""


def _design(basis: Sequence[str], speeds: np.ndarray) -> np.ndarray:
    return np.array([[_FUNCTIONS[f](float(v)) for f in basis] for v in speeds])


def _fit(basis: Sequence[str], speeds: np.ndarray, stack: np.ndarray) -> np.ndarray:
    """Least-squares coefficients (len(basis), n, n) of ``stack`` (k, n, n) on ``basis``."""
    Phi = _design(basis, speeds)
    flat = stack.reshape(stack.shape[0], -1)
    coef, *_ = np.linalg.lstsq(Phi, flat, rcond=None)
    return coef.reshape((len(basis), *stack.shape[1:]))


def _holdout_error(basis: Sequence[str], speeds: np.ndarray, stack: np.ndarray) -> float:
    """Largest leave-one-out error, relative to the matrix's largest entry (inf: too few)."""
    k = speeds.size
    if k < len(basis) + 1:
        return np.inf
    scale = max(float(np.max(np.abs(stack))), np.finfo(float).tiny)
    worst = 0.0
    for i in range(k):
        keep = np.arange(k) != i
        coef = _fit(basis, speeds[keep], stack[keep])
        pred = np.tensordot(_design(basis, speeds[[i]])[0], coef, axes=1)
        worst = max(worst, float(np.max(np.abs(pred - stack[i]))) / scale)
    return worst


@dataclass(frozen=True)
class SpeedModel:
    """``M(V), C(V), K(V)`` from exports, or why no basis fits them.

    Attributes
    ----------
    speeds: the exports' speeds, m/s.
    bases: per matrix name (``M``, ``C``, ``K``) the basis functions fitted (names of
        :data:`BASES` entries); empty when no basis passed.
    coefficients: per matrix the coefficients, shape ``(len(basis), n, n)``.
    holdout_error: per matrix the largest leave-one-out error of the chosen basis
        (or, when none passed, the smallest seen), relative to the largest entry.
    ok: every matrix has a basis that passed the hold-out check.
    """

    speeds: np.ndarray
    bases: dict[str, tuple[str, ...]]
    coefficients: dict[str, np.ndarray]
    holdout_error: dict[str, float]
    ok: bool

    def matrices(self, speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M, C, K)`` at ``speed`` (m/s); only when :attr:`ok`."""
        if not self.ok:
            raise ValueError("the exports are not speed-parametric on any basis tried")
        out = []
        for name in ("M", "C", "K"):
            phi = _design(self.bases[name], np.array([speed]))[0]
            out.append(np.tensordot(phi, self.coefficients[name], axes=1))
        return out[0], out[1], out[2]

    def describe(self) -> str:
        """``C(V) = C_a + C_b/V, K(V) = K_a, M(V) = M_a (hold-out error 3e-16)``-like text."""
        if not self.ok:
            bad = ", ".join(
                f"{n} (best hold-out error {e:.2g})"
                for n, e in self.holdout_error.items()
                if n not in self.bases
            )
            return f"not speed-parametric on any basis tried: {bad}"
        parts = []
        for name in ("M", "C", "K"):
            terms = [
                f"{name}_{chr(ord('a') + j)}" + ("" if f == "1" else f" {f}".replace(" 1/V", "/V"))
                for j, f in enumerate(self.bases[name])
            ]
            parts.append(f"{name}(V) = " + " + ".join(terms))
        err = max(self.holdout_error.values())
        return ", ".join(parts) + f" (leave-one-out error {err:.2g} of the largest entry)"


def fit_speed_model(
    speeds: Sequence[float],
    matrices: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
    *,
    rtol: float = HOLDOUT_RTOL,
) -> SpeedModel:
    """Fit ``M, C, K`` of exports at ``speeds`` (m/s) on the smallest basis that passes.

    Parameters
    ----------
    speeds:
        One speed per export, m/s, distinct and positive.
    matrices:
        ``(M, C, K)`` per export, each ``n x n``.
    rtol:
        Hold-out tolerance relative to each matrix's largest entry.
    """
    v = np.asarray(speeds, dtype=float)
    if v.size != len(matrices) or np.unique(v).size != v.size or np.any(v <= 0):
        raise ValueError("one distinct positive speed per export is needed")
    bases: dict[str, tuple[str, ...]] = {}
    coefs: dict[str, np.ndarray] = {}
    errors: dict[str, float] = {}
    for j, name in enumerate(("M", "C", "K")):
        stack = np.array([np.asarray(m[j], dtype=float) for m in matrices])
        best = np.inf
        for basis in BASES:
            err = _holdout_error(basis, v, stack)
            best = min(best, err)
            if err <= rtol:
                bases[name], coefs[name], errors[name] = basis, _fit(basis, v, stack), err
                break
        else:
            errors[name] = best
    return SpeedModel(v, bases, coefs, errors, ok=len(bases) == 3)


def max_real_part(
    M: np.ndarray, C: np.ndarray, K: np.ndarray, location: LocationMatrix, adm: Admittance
) -> float:
    """Largest real part (1/s) of the physical poles with ``adm`` at the devices."""
    return float(np.max(physical_poles(M, C, K, location, adm).real))


@dataclass(frozen=True)
class CriticalSpeed:
    """A critical speed and how it was found.

    Attributes
    ----------
    speed_m_s: the critical speed, m/s; NaN when not found in the range.
    method: ``"bisection"`` (on the speed-parametric model) or ``"interpolation"``
        (between exports).
    error_m_s: the bound on the error: half the bisection tolerance, or for
        interpolation the bracket between the two exports around the crossing (the
        crossing lies between them; NaN: no crossing).
    note: one sentence: the basis and its hold-out error, or why interpolation.
    """

    speed_m_s: float
    method: str
    error_m_s: float
    note: str


def critical_speed(
    model: SpeedModel,
    location: LocationMatrix,
    adm: Admittance,
    *,
    v_range: tuple[float, float] | None = None,
    tol: float = 0.01,
    export_max_real: Sequence[float] | None = None,
    interpolate: str | None = None,
) -> CriticalSpeed:
    """The lowest speed (m/s) where ``max Re p`` of the model with ``adm`` reaches 0.

    Parameters
    ----------
    model:
        From :func:`fit_speed_model`.
    location:
        The device locations.
    adm:
        The network's admittance (Ns/m).
    v_range:
        Search range, m/s; default from half the slowest export to three times the
        fastest.
    tol:
        Bisection tolerance, m/s.
    export_max_real:
        ``max Re p`` (1/s) at each export, for the interpolation fallback when the model
        is not speed-parametric (computed by the caller, who has the exports).
    interpolate:
        Interpolate between the exports (``export_max_real``) even though the model is
        speed-parametric, for this reason (recorded in the note), e.g. a model too large
        for a dense eigenvalue problem per bisection step.
    """
    v = model.speeds
    lo, hi = v_range if v_range is not None else (0.5 * float(v.min()), 3.0 * float(v.max()))
    if not model.ok or interpolate:
        why = interpolate or model.describe()
        if export_max_real is None:
            return CriticalSpeed(np.nan, "interpolation", np.nan, why)
        order = np.argsort(v)
        vs, rs = v[order], np.asarray(export_max_real, dtype=float)[order]
        for i in range(vs.size - 1):
            if rs[i] < 0.0 <= rs[i + 1]:
                vc = float(vs[i] + (0.0 - rs[i]) * (vs[i + 1] - vs[i]) / (rs[i + 1] - rs[i]))
                return CriticalSpeed(
                    vc,
                    "interpolation",
                    float(vs[i + 1] - vs[i]),
                    f"linear interpolation of max Re p between the exports at {vs[i]:g} and "
                    f"{vs[i + 1]:g} m/s; the crossing is only known to lie between them "
                    f"({why})",
                )
        return CriticalSpeed(
            np.nan,
            "interpolation",
            np.nan,
            "no crossing between the exports; "
            + (why if interpolate else "the exports are " + why),
        )

    def unstable(speed: float) -> bool:
        M, C, K = model.matrices(speed)
        return max_real_part(M, C, K, location, adm) >= 0.0

    note = model.describe()
    if unstable(lo):
        return CriticalSpeed(float(lo), "bisection", 0.0, f"unstable already at {lo:g} m/s; {note}")
    grid = np.linspace(lo, hi, SCAN_POINTS + 1)
    a = float(grid[0])
    for b in map(float, grid[1:]):
        if unstable(b):
            while b - a > tol:
                mid = 0.5 * (a + b)
                if unstable(mid):
                    b = mid
                else:
                    a = mid
            return CriticalSpeed(0.5 * (a + b), "bisection", 0.5 * tol, note)
        a = b
    return CriticalSpeed(np.nan, "bisection", np.nan, f"stable up to {hi:g} m/s; {note}")
