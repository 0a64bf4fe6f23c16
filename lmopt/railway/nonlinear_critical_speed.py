"""The nonlinear critical speed by the continuation procedure of True (2013).

True, "On the critical speed of high-speed railway vehicles", Vehicle System Dynamics
51(3) (2013): a speed ramp gives inaccurate values and several attractors can coexist, so

1. on ideal track, above the linear critical speed (or after a large lateral
   disturbance), the vehicle settles on its limit cycle (hunting);
2. the speed is lowered in steps, each simulation starting from the last state of the
   previous one, until the oscillation dies out;
3. the nonlinear critical speed is the lowest speed with a sustained limit cycle.

The limit cycle's amplitude against speed is the bifurcation diagram. The amplitude is
half the peak-to-peak lateral displacement of the leading wheelset relative to the rail
(m) over the last ``window_s`` of each step. A cycle is sustained when that amplitude is
at least ``amplitude_tol_m`` and not below ``decay_ratio`` times the previous window's.

:func:`linear_critical_speed_by_simulation` is the check of the linear critical speed by
time simulation at small amplitude: the first speed of a grid at which a tiny
disturbance grows.

The model at each speed comes from a callable ``system_at(V)`` returning a
:class:`lmopt.railway.nonlinear_response.NonlinearSystem` on ideal track (its inputs
held at zero). Speeds in m/s, times in s, amplitudes in m.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from lmopt.railway.nonlinear_response import (
    NonlinearResponse,
    NonlinearSystem,
    simulate_nonlinear,
)

__all__ = [
    "NonlinearCriticalSpeed",
    "disturbed_state",
    "growth_rate",
    "linear_critical_speed_by_simulation",
    "nonlinear_critical_speed",
    "window_amplitudes",
]

SystemAt = Callable[[float], NonlinearSystem]


@dataclass
class NonlinearCriticalSpeed:
    """The result of :func:`nonlinear_critical_speed`.

    Attributes
    ----------
    speed_m_s:
        The lowest speed with a sustained limit cycle (m/s); NaN when there is none at the
        starting speed either (the vehicle is stable there after the disturbance).
    speeds, amplitudes, sustained:
        The bifurcation diagram: each speed visited (descending), the amplitude at its
        end (m) and whether the cycle was sustained there.
    flange_contact:
        Per speed, whether the leading wheelset touched the flange (``|d| > clearance``) in
        the last window.
    step_m_s:
        The speed step: the result is within one step above the true value.
    diverged:
        A simulation left the rail (no flange model, or a blow-up).
    note:
        One sentence on how it ended.
    """

    speed_m_s: float
    speeds: list[float] = field(default_factory=list)
    amplitudes: list[float] = field(default_factory=list)
    sustained: list[bool] = field(default_factory=list)
    flange_contact: list[bool] = field(default_factory=list)
    step_m_s: float = float("nan")
    diverged: bool = False
    note: str = ""


def disturbed_state(system: NonlinearSystem, displacement_m: float) -> np.ndarray:
    """A state with every wheelset displaced laterally by ``displacement_m`` relative to the
    rail (the minimum-norm DOF displacement doing so), velocities zero."""
    z0 = np.zeros(system.n_states)
    Gd = system.contact.Gd
    d = np.full(Gd.shape[0], float(displacement_m))
    z0[: system.n] = Gd.T @ np.linalg.solve(Gd @ Gd.T, d)
    return z0


def window_amplitudes(resp: NonlinearResponse, window_s: float, wheelset: int = 0) -> np.ndarray:
    """Half the peak-to-peak lateral displacement (m) of one wheelset in consecutive windows
    of ``window_s`` ending at the record's end (latest last)."""
    d = resp.rows[:, 4 * (resp.rows.shape[1] // 5) + wheelset]
    dt = resp.t[1] - resp.t[0] if resp.t.size > 1 else 1.0
    n = max(round(window_s / dt), 2)
    k = d.size // n
    if k == 0:
        return np.array([0.5 * (d.max() - d.min())])
    blocks = d[d.size - k * n :].reshape(k, n)
    return 0.5 * (blocks.max(axis=1) - blocks.min(axis=1))


def growth_rate(resp: NonlinearResponse, window_s: float, wheelset: int = 0) -> float:
    """Exponential growth rate (1/s) of the lateral oscillation over the record's second
    half: the slope of ``ln`` of the window amplitudes (positive: growing)."""
    amps = window_amplitudes(resp, window_s, wheelset)
    amps = amps[amps.size // 2 :]
    if amps.size < 2 or np.any(amps <= 0):
        return float("nan")
    t = window_s * np.arange(amps.size)
    return float(np.polyfit(t, np.log(amps), 1)[0])


def _ideal_track(system: NonlinearSystem, n_t: int) -> np.ndarray:
    return np.zeros((n_t, system.B.shape[1]))


def nonlinear_critical_speed(
    system_at: SystemAt,
    v_start: float,
    *,
    v_stop: float,
    step_m_s: float,
    dt: float,
    disturbance_m: float,
    settle_s: float,
    step_s: float,
    window_s: float,
    amplitude_tol_m: float,
    decay_ratio: float = 0.95,
    max_extensions: int = 3,
    engine: str = "auto",
) -> NonlinearCriticalSpeed:
    """True's (2013) continuation downwards in speed (see the module docstring).

    Parameters
    ----------
    system_at:
        The model at a speed.
    v_start:
        Starting speed, m/s: above the linear critical speed, where any disturbance grows.
    v_stop:
        Lowest speed tried, m/s.
    step_m_s:
        Speed step, m/s.
    dt:
        Time step, s.
    disturbance_m:
        Initial lateral displacement of every wheelset (m) at ``v_start``.
    settle_s:
        Time at ``v_start`` to settle on the limit cycle, s.
    step_s:
        Time at each lower speed, s (extended up to ``max_extensions`` times while the
        amplitude is still above the tolerance but falling).
    window_s:
        Length of the amplitude windows, s (a few hunting periods).
    amplitude_tol_m:
        Amplitude below which the oscillation has died out, m.
    decay_ratio:
        A window amplitude below this fraction of the previous one is decaying.
    """
    if not (step_m_s > 0 and v_start > v_stop > 0):
        raise ValueError("need v_start > v_stop > 0 and a positive step")
    out = NonlinearCriticalSpeed(float("nan"), step_m_s=float(step_m_s))
    V = float(v_start)
    system = system_at(V)
    z = disturbed_state(system, disturbance_m)
    duration = settle_s
    last_sustained = float("nan")
    clearance = system.contact.clearance_m
    while V >= v_stop - 1e-9:
        system = system_at(V)
        extensions = 0
        while True:
            n_t = round(duration / dt) + 1
            resp = simulate_nonlinear(system, dt, _ideal_track(system, n_t), z, engine=engine)
            z = resp.z[-1]
            if resp.diverged:
                out.diverged = True
                out.note = f"the simulation left the rail at {V:g} m/s"
                out.speed_m_s = last_sustained
                return out
            amps = window_amplitudes(resp, window_s)
            amp = float(amps[-1])
            falling = amps.size >= 2 and amp < decay_ratio * float(amps[-2])
            if amp < amplitude_tol_m or not falling or extensions >= max_extensions:
                break
            extensions += 1
            duration = step_s
        n_win = max(round(window_s / dt), 1)
        d1 = resp.rows[-n_win:, 4 * system.contact.n_wheelsets]
        sustained = amp >= amplitude_tol_m and not falling
        out.speeds.append(V)
        out.amplitudes.append(amp)
        out.sustained.append(bool(sustained))
        out.flange_contact.append(bool(np.max(np.abs(d1)) > clearance))
        if not sustained:
            break
        last_sustained = V
        V = V - step_m_s
        duration = step_s
    out.speed_m_s = last_sustained
    if math.isnan(last_sustained):
        out.note = (
            f"no sustained limit cycle at the starting speed {v_start:g} m/s after a "
            f"{disturbance_m * 1e3:g} mm disturbance"
        )
    elif out.sustained[-1]:
        out.note = f"the limit cycle persists down to the lowest speed tried, {v_stop:g} m/s"
    else:
        out.note = (
            f"the oscillation dies out at {out.speeds[-1]:g} m/s; sustained at "
            f"{last_sustained:g} m/s"
        )
    return out


def linear_critical_speed_by_simulation(
    system_at: SystemAt,
    speeds: Sequence[float],
    *,
    dt: float,
    duration_s: float,
    window_s: float,
    disturbance_m: float = 1e-6,
    contact: bool = True,
    engine: str = "auto",
) -> tuple[float, list[float]]:
    """The first speed of ``speeds`` (ascending) at which a tiny disturbance grows.

    Each speed starts afresh from every wheelset displaced by ``disturbance_m`` and is
    simulated ``duration_s``; the growth rate is :func:`growth_rate`. At such an amplitude
    the nonlinear contact is linear, so this is the linear critical speed to within the
    grid step. Returns the speed (NaN if none grows) and the growth rates computed.
    """
    rates: list[float] = []
    for V in sorted(float(v) for v in speeds):
        system = system_at(V)
        n_t = round(duration_s / dt) + 1
        resp = simulate_nonlinear(
            system,
            dt,
            _ideal_track(system, n_t),
            disturbed_state(system, disturbance_m),
            contact=contact,
            engine=engine,
        )
        rate = growth_rate(resp, window_s)
        rates.append(rate)
        if rate > 0:
            return V, rates
    return float("nan"), rates
