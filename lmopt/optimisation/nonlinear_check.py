"""Does the optimum survive the real contact? The nonlinear check of the best designs.

For the baseline and the best designs of a results file, on the configuration's model
with the nonlinear contact of its ``nonlinear:`` section:

* **comfort**: the cost's first ``track_rms`` term's outputs (its weighting included) on
  one seeded synthetic track of the configuration's spectrum (periodic,
  :func:`lmopt.railway.track.synthesise_track`), at each operating speed; the linear
  time response and the nonlinear one from the same track, their ratio, and the
  frequency-domain value the optimiser used; the operating points combine by the
  configuration's ``aggregate`` (worst or weighted mean);
* **ranking**: the designs ordered by linear and by nonlinear comfort (time domain, same
  track), and Spearman's rank correlation;
* **critical speed**: the linear one (eigenvalues, :mod:`lmopt.model.speed_fit`) and the
  nonlinear one (:func:`lmopt.railway.nonlinear_critical_speed.nonlinear_critical_speed`
  from two steps above the linear one, after a large lateral disturbance), with the
  bifurcation diagram;
* **step test** (the seed paper's section 4): a lateral force on a wheelset for the first
  second and the opposite force for the sixth, the carbody's lateral motion linear
  against nonlinear.

The track is simulated for one period after a lead-in (the end of the periodic track,
:data:`LEAD_IN_S`) so that the start transient is not counted. Units: comfort in the
output's unit (m/s^2), speeds m/s, displacements m, forces N, times s.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lmopt.devices.networks import Network
from lmopt.dynamics.statespace import Output, assemble
from lmopt.dynamics.time_response import simulate_fast
from lmopt.errors import InputError
from lmopt.model.contact_setup import SpeedFamily
from lmopt.model.setup import OperatingPoint, Setup
from lmopt.railway.nonlinear_critical_speed import (
    NonlinearCriticalSpeed,
    nonlinear_critical_speed,
)
from lmopt.railway.nonlinear_response import build_nonlinear_system, simulate_nonlinear

__all__ = ["LEAD_IN_S", "Design", "DesignCheck", "check_designs", "designs_from_results"]

log = logging.getLogger("lmopt.nonlinear")

LEAD_IN_S = 10.0
"""Seconds of track simulated before the period over which comfort is measured."""

STORE_HZ = 100.0
"""Sample rate of the step-test records kept in the results (Hz)."""


@dataclass(frozen=True)
class Design:
    """One design: a label (``baseline`` or the network's name), the network and its
    element values (SI)."""

    label: str
    network: Network
    values: np.ndarray


@dataclass
class DesignCheck:
    """The check of one design (see the module docstring for the quantities)."""

    label: str
    network: str
    values: dict[str, float]
    points: list[str]
    speeds_m_s: list[float]
    frequency_comfort: list[float]
    linear_comfort_per_point: list[float]
    nonlinear_comfort_per_point: list[float]
    linear_comfort: float
    nonlinear_comfort: float
    frequency_domain_comfort: float
    comfort_unit: str
    max_utilisation: list[float]
    max_lateral_displacement_m: list[float]
    flange_contact: list[bool]
    linear_critical_speed_m_s: float
    critical: NonlinearCriticalSpeed
    step_forces_n: list[float] = field(default_factory=list)
    step_speed_m_s: float = float("nan")
    step_time_s: np.ndarray | None = None
    step_linear: list[np.ndarray] = field(default_factory=list)
    step_nonlinear: list[np.ndarray] = field(default_factory=list)
    wall_s: float = float("nan")

    @property
    def comfort_ratio(self) -> float:
        return self.nonlinear_comfort / self.linear_comfort if self.linear_comfort else math.nan

    def record(self) -> dict[str, Any]:
        """The JSON record of ``lmopt nonlinear --json``."""
        c = self.critical
        return {
            "design": self.label,
            "network": self.network,
            "values": self.values,
            "linear_critical_speed_m_s": self.linear_critical_speed_m_s,
            "nonlinear_critical_speed_m_s": c.speed_m_s,
            "critical_speed_step_m_s": c.step_m_s,
            "critical_speed_note": c.note,
            "bifurcation": {
                "speed_m_s": c.speeds,
                "amplitude_m": c.amplitudes,
                "sustained": c.sustained,
                "flange_contact": c.flange_contact,
            },
            "comfort_unit": self.comfort_unit,
            "linear_comfort": self.linear_comfort,
            "nonlinear_comfort": self.nonlinear_comfort,
            "comfort_ratio": self.comfort_ratio,
            "frequency_domain_comfort": self.frequency_domain_comfort,
            "operating_points": [
                {
                    "name": p,
                    "speed_m_s": v,
                    "frequency_domain_comfort": f,
                    "linear_comfort": lc,
                    "nonlinear_comfort": nc,
                    "max_creep_utilisation": u,
                    "max_lateral_displacement_m": d,
                    "flange_contact": fc,
                }
                for p, v, f, lc, nc, u, d, fc in zip(
                    self.points,
                    self.speeds_m_s,
                    self.frequency_comfort,
                    self.linear_comfort_per_point,
                    self.nonlinear_comfort_per_point,
                    self.max_utilisation,
                    self.max_lateral_displacement_m,
                    self.flange_contact,
                    strict=True,
                )
            ],
            "step_test": {
                "speed_m_s": self.step_speed_m_s,
                "forces_n": self.step_forces_n,
                "peak_linear_m": [float(np.max(np.abs(y))) for y in self.step_linear],
                "peak_nonlinear_m": [float(np.max(np.abs(y))) for y in self.step_nonlinear],
            },
            "wall_s": self.wall_s,
        }


def designs_from_results(
    setup: Setup,
    results: Any,
    *,
    top: int = 3,
    network: str | None = None,
    include: Sequence[str] = (),
) -> list[Design]:
    """The baseline and the ``top`` best networks of a results file (lowest best cost of
    the complete, non-failed ones) followed by the networks named in ``include`` that are
    not among them (e.g. the recommended one); or the baseline and the network named
    ``network``."""
    by_name = {n.name: n for n in setup.networks}
    done = [
        r
        for r in results.networks.values()
        if r.status not in ("failed", "infeasible") and np.isfinite(r.best_cost)
    ]
    if network is not None:
        chosen = [r for r in results.networks.values() if r.name == network]
        if not chosen:
            raise InputError(
                f"no network '{network}' in the results; they hold "
                f"{sorted(results.networks) or 'none'}",
                key="--network",
            )
    else:
        chosen = sorted(done, key=lambda r: r.best_cost)[:top]
        chosen += [r for r in done if r.name in include and r not in chosen]
    out = [Design("baseline", setup.baseline, np.asarray(setup.baseline_values, float))]
    for r in chosen:
        net = by_name.get(r.name)
        if net is None or net.element_names != list(r.element_names):
            raise InputError(
                f"network '{r.name}' of the results is not a network of the configuration "
                "(or its elements differ); check with the configuration the results were "
                "made with",
                key="networks",
            )
        out.append(Design(r.name, net, np.asarray(r.best_values, float)))
    return out


def _comfort_term(setup: Setup):
    opt = setup.config.optimisation
    terms = [] if opt is None else [c for c in opt.costs + opt.report if c.type == "track_rms"]
    if not terms:
        raise InputError(
            "the nonlinear check's comfort needs a 'track_rms' cost (or report) term",
            file=str(setup.config.path),
            key="optimisation.cost",
        )
    return terms[0]


def _track(setup: Setup, V: float, dt: float, f_lo: float, f_hi: float) -> tuple[np.ndarray, int]:
    """Inputs (T, len(track_inputs)) of one period of the seeded track plus the lead-in."""
    from lmopt.optimisation.cost_terms.track_rms import spatial_psd
    from lmopt.railway.track import synthesise_track

    nl = setup.config.nonlinear
    psd = spatial_psd(setup)
    if psd is None:
        raise InputError(
            "the nonlinear check's comfort needs a track spectrum", key="track.spectrum"
        )
    seed = nl.seed if nl.seed is not None else int(setup.config.optimisation.seed or 0)
    dx = V * dt
    L = nl.track_length_m
    x, y = synthesise_track(
        psd,
        L,
        dx,
        seed,
        omega_min=max(2 * np.pi * f_lo / V, 1.01 * np.pi / L),
        omega_max=min(2 * np.pi * f_hi / V, 0.99 * np.pi / dx),
    )
    period = x.size * dx
    n_lead = round(LEAD_IN_S / dt)
    s = V * dt * np.arange(-n_lead, x.size)  # position of the leading wheelset
    pos = np.asarray(setup.config.track.positions_m, float)
    return np.column_stack([np.interp(s - p, x, y, period=period) for p in pos]), n_lead


def _outputs_for(setup: Setup, point: OperatingPoint, names: Sequence[str]) -> list[Output]:
    outs = setup.point_outputs[list(setup.points).index(point)]
    by = {o.name: o for o in outs}
    return [by[n] for n in names]


def _rms(y: np.ndarray, dt: float, weighting: str) -> float:
    from lmopt.railway.comfort import weight_time_series

    total = 0.0
    for j in range(y.shape[1]):
        s = y[:, j]
        if weighting == "wd":
            s = weight_time_series(s, dt)
        total += float(np.mean(s * s))
    return math.sqrt(total)


def _aggregate(setup: Setup, points: Sequence[OperatingPoint], vals: Sequence[float]) -> float:
    if setup.config.aggregate == "max":
        return float(max(vals))
    w = np.array([p.weight for p in points])
    return float(np.sum(w * np.asarray(vals)) / np.sum(w))


def check_designs(setup: Setup, designs: Sequence[Design]) -> list[DesignCheck]:
    """Run the check of each design (see the module docstring)."""
    import time

    from lmopt.optimisation.reported import network_critical_speed
    from lmopt.optimisation.term_builder import build_term, design_model

    nl = setup.config.nonlinear
    if nl is None:
        raise InputError(
            "the configuration has no 'nonlinear' section",
            file=str(setup.config.path),
            key="nonlinear",
        )
    fam = SpeedFamily.build(setup)
    cc = _comfort_term(setup)
    p = cc.params
    names = list(p["outputs"])
    weighting = p.get("weighting", "none")
    dt = nl.time_step_s
    cols = list(setup.track_inputs)
    points = [pt for pt in setup.points if pt.speed_m_s is not None]
    tracks = {
        pt.name: _track(setup, pt.speed_m_s, dt, p["f_min_hz"], p["f_max_hz"]) for pt in points
    }
    out = []
    for d in designs:
        t0 = time.perf_counter()
        adm = d.network.rational(d.values)
        f_c, lin_c, nl_c, util, dmax, fl = [], [], [], [], [], []
        unit = ""
        for pt in points:
            outs = _outputs_for(setup, pt, names)
            unit = outs[0].unit
            term = build_term(setup, pt, cc)
            f_c.append(float(term.value(design_model(setup, pt), None, d.network, d.values)))
            m = pt.model
            contact = fam.contacts[fam.points.index(pt)]
            B = m.B[:, cols]
            cm = _track_contact(contact, cols)
            sysn = build_nonlinear_system(m.M, m.C, m.K, B, setup.location, adm, outs, cm)
            u, n_lead = tracks[pt.name]
            r = simulate_nonlinear(sysn, dt, u)
            ss = assemble(m.M, m.C, m.K, B, setup.location, adm, outs)
            y_lin = simulate_fast(ss, dt * np.arange(u.shape[0]), u)
            keep = slice(n_lead, None)
            if r.diverged:
                nl_c.append(math.inf)
            else:
                nl_c.append(_rms(r.y[keep], dt, weighting))
            lin_c.append(_rms(y_lin[keep], dt, weighting))
            util.append(
                float(np.max(cm.utilisation(r.rows[n_lead:]))) if not r.diverged else math.inf
            )
            dd = np.abs(r.lateral_displacement(cm)[n_lead:])
            dmax.append(float(np.max(dd)))
            fl.append(bool(np.max(dd) > cm.clearance_m))
        cs_lin = network_critical_speed(setup, d.network, d.values)
        v_lin = float("nan") if cs_lin is None else float(cs_lin.speed_m_s)
        crit = _critical(setup, fam, adm, v_lin)
        check = DesignCheck(
            label=d.label,
            network=d.network.name,
            values=dict(zip(d.network.element_names, map(float, d.values), strict=True)),
            points=[pt.name for pt in points],
            speeds_m_s=[float(pt.speed_m_s) for pt in points],
            frequency_comfort=f_c,
            linear_comfort_per_point=lin_c,
            nonlinear_comfort_per_point=nl_c,
            linear_comfort=_aggregate(setup, points, lin_c),
            nonlinear_comfort=_aggregate(setup, points, nl_c),
            frequency_domain_comfort=_aggregate(setup, points, f_c),
            comfort_unit=unit,
            max_utilisation=util,
            max_lateral_displacement_m=dmax,
            flange_contact=fl,
            linear_critical_speed_m_s=v_lin,
            critical=crit,
        )
        _step_test(setup, fam, adm, check)
        check.wall_s = time.perf_counter() - t0
        log.info("nonlinear check of %s: %.1f s", d.label, check.wall_s)
        out.append(check)
    return out


def _track_contact(contact, cols: Sequence[int]):
    from dataclasses import replace

    return replace(contact, Gu=contact.Gu[:, list(cols)], Gdu=contact.Gdu[:, list(cols)])


def _critical(setup: Setup, fam: SpeedFamily, adm, v_lin: float) -> NonlinearCriticalSpeed:
    nl = setup.config.nonlinear
    cs = nl.critical_speed
    step = float(cs["step_m_s"])
    if cs["start_m_s"] is not None:
        start = float(cs["start_m_s"])
    elif math.isfinite(v_lin):
        start = step * math.ceil(v_lin / step) + step
    else:
        start = 3.0 * float(np.max(fam.speeds))

    def system_at(V: float):
        M, C, K, B, contact = fam.at(V)
        return build_nonlinear_system(M, C, K, B, setup.location, adm, [], contact)

    return nonlinear_critical_speed(
        system_at,
        start,
        v_stop=float(cs["stop_m_s"]),
        step_m_s=step,
        dt=nl.time_step_s,
        disturbance_m=float(cs["disturbance_m"]),
        settle_s=float(cs["settle_s"]),
        step_s=float(cs["step_s"]),
        window_s=float(cs["window_s"]),
        amplitude_tol_m=float(cs["amplitude_tol_m"]),
    )


def _step_test(setup: Setup, fam: SpeedFamily, adm, check: DesignCheck) -> None:
    nl = setup.config.nonlinear
    V = nl.step_speed_m_s if nl.step_speed_m_s is not None else float(np.max(fam.speeds))
    M, C, K, B, contact = fam.at(V)
    n = M.shape[0]
    name = nl.step_output or setup.model.dof_names[0]
    if name in setup.model.dof_names:
        out = Output(name, "displacement", weights=np.eye(n)[setup.model.dof_names.index(name)])
    else:
        raise InputError(
            f"step_test.output '{name}' is not a DOF of the model",
            file=str(setup.config.path),
            key="nonlinear.step_test.output",
        )
    k = nl.step_wheelset - 1
    if not 0 <= k < contact.n_wheelsets:
        raise InputError(
            f"there are {contact.n_wheelsets} wheelsets",
            file=str(setup.config.path),
            key="nonlinear.step_test.wheelset",
        )
    force = contact.Wf[:, [k]]
    sysn = build_nonlinear_system(
        M, C, K, B, setup.location, adm, [out], contact, extra_forces=force
    )
    ss = assemble(M, C, K, np.hstack([B, force]), setup.location, adm, [out])
    dt = nl.time_step_s
    t = dt * np.arange(round(nl.step_duration_s / dt) + 1)
    shape = np.where(t < 1.0, 1.0, 0.0) - np.where((t >= 5.0) & (t < 6.0), 1.0, 0.0)
    every = max(1, round(1.0 / (STORE_HZ * dt)))
    check.step_speed_m_s = float(V)
    check.step_time_s = t[::every]
    for F in nl.step_forces_n:
        u = np.zeros((t.size, B.shape[1] + 1))
        u[:, -1] = F * shape
        r = simulate_nonlinear(sysn, dt, u)
        y_lin = simulate_fast(ss, t, u)[:, 0]
        y_nl = np.full(t.size, np.nan)
        y_nl[: r.y.shape[0]] = r.y[:, 0]
        check.step_forces_n.append(float(F))
        check.step_linear.append(y_lin[::every])
        check.step_nonlinear.append(y_nl[::every])


def ranking(checks: Sequence[DesignCheck]) -> dict[str, Any]:
    """The designs ordered by linear and nonlinear comfort, and Spearman's correlation."""
    from scipy.stats import spearmanr

    lin = [c.linear_comfort for c in checks]
    nln = [c.nonlinear_comfort for c in checks]
    order_l = [checks[i].label for i in np.argsort(lin, kind="stable")]
    order_n = [checks[i].label for i in np.argsort(nln, kind="stable")]
    rho = float("nan")
    if len(checks) >= 2 and np.all(np.isfinite(nln)):
        rho = float(spearmanr(lin, nln).statistic)
    return {
        "linear_order": order_l,
        "nonlinear_order": order_n,
        "rank_correlation": rho,
        "order_changes": order_l != order_n,
        "best_linear": order_l[0] if order_l else None,
        "best_nonlinear": order_n[0] if order_n else None,
    }
