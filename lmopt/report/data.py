"""What each figure of a report shows, gathered and computed from a results file.

Every function here takes a :class:`lmopt.results.ResultsFile` (or one of its
networks) and returns a small dataclass of arrays that a plotting function in
:mod:`lmopt.report.figures` draws as it is: all computing (admittances at the
Bode grid, cumulative RMS, best-so-far costs, the least damped pole) happens
here, none in the plots.

Sources in the results file (see :mod:`lmopt.results`):

* Bode: ``admittance/num``, ``den`` at the optimum and ``baseline_num``,
  ``baseline_den``; for files written before those existed the admittance is
  rebuilt from the stored expression and element values (element type from its
  unit).
* Spectrum: ``spectrum/*`` (one-sided PSD of the cost's first term with its
  input spectrum and weighting, at the operating point deciding the cost).
  Files without it have no spectrum figure.
* Convergence: ``history/cost``, ``history/feasible`` and each stage's
  ``n_evaluations`` (the history is in evaluation order, stage after stage).
* Poles: ``poles`` and ``baseline_poles``.
* Pareto front: ``extra/pareto_*``; speed sweep: ``extra/point_*``,
  ``extra/baseline_point_max_real_per_s``, ``extra/critical_speed_m_s``;
  reported terms: ``extra/report_*``, ``extra/curving_tgamma``.
* The nonlinear check: ``/nonlinear`` (:mod:`lmopt.io.nonlinear_results`): the
  bifurcation diagram, the step test and the linear-against-nonlinear table.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.devices.polynomials import format_polynomial

__all__ = [
    "BodeData",
    "ComplexityData",
    "ConvergenceData",
    "NonlinearData",
    "ParetoData",
    "PoleData",
    "ReportTermsData",
    "SpectrumData",
    "SpeedData",
    "admittance_of",
    "baseline_admittance_of",
    "bode_data",
    "complexity_data",
    "convergence_data",
    "cumulative_rms",
    "nonlinear_data",
    "pareto_data",
    "pole_data",
    "ranked_names",
    "report_terms_data",
    "spectrum_data",
    "speed_data",
]

ENUMERATED = re.compile(r"^E(\d+)-\d+$")
"""Names of enumerated networks, e.g. ``E4-017`` (4 elements, number 17)."""

_UNRANKED = ("infeasible", "failed")


# ----------------------------------------------------------------------------- admittances


def admittance_of(net: Any) -> Admittance:
    """``Y(s)`` (Ns/m) at a stored network's optimum.

    From ``admittance/num`` and ``den`` when stored, else rebuilt from the
    expression and ``best_values``.
    """
    if net.admittance_num is not None and net.admittance_den is not None:
        return Admittance.from_coefficients(net.admittance_num, net.admittance_den)
    from lmopt.io.export import network_of

    return network_of(net).rational(net.best_values)


def baseline_admittance_of(net: Any, results: Any = None) -> Admittance | None:
    """``Y(s)`` of the baseline design the network was measured against, or None.

    From ``admittance/baseline_num``, ``baseline_den``; for older files, rebuilt
    when the baseline network is itself in ``results``.
    """
    if net.baseline_admittance_num is not None and net.baseline_admittance_den is not None:
        return Admittance.from_coefficients(
            net.baseline_admittance_num, net.baseline_admittance_den
        )
    if results is None or net.baseline_values is None:
        return None
    other = results.networks.get(net.baseline_network)
    if other is None or list(other.element_names) != list(net.baseline_element_names):
        return None
    from lmopt.io.export import network_of

    return network_of(other).rational(net.baseline_values)


def admittance_text(adm: Admittance) -> tuple[str, str]:
    """Numerator and denominator of ``Y(s)`` as text, e.g. ``("5.2e+04 s + 2.55e+05", "s")``."""
    return format_polynomial(adm.num), format_polynomial(adm.den)


# ----------------------------------------------------------------------------- ranking


def ranked_names(results: Any) -> list[str]:
    """Network names of one file in ranking order (best first, the simplest first within
    a tie, :func:`lmopt.optimisation.ranking.rank_records`), unranked last."""

    def key(name: str) -> tuple[bool, float, str]:
        net = results.networks[name]
        ok = net.status not in _UNRANKED and np.isfinite(net.best_cost)
        return (not ok, float(net.best_cost) if ok else 0.0, name)

    try:  # the order compare prints: within a tie the simplest network first
        from lmopt.optimisation.ranking import rank_records

        order = [r["network"] for r in rank_records([results])]
        if sorted(order) == sorted(results.networks):
            return order
    except Exception:  # a partial results object (tests, old files): by cost
        pass
    return sorted(results.networks, key=key)


# ----------------------------------------------------------------------------- Bode


@dataclass
class BodeData:
    """``Y(j w)`` at the optimum and for the baseline.

    Attributes
    ----------
    f_hz : ndarray, shape (n_freq,)
        Frequencies, Hz.
    optimum : ndarray of complex, shape (n_freq,)
        ``Y(j 2 pi f)`` at the optimum, Ns/m.
    baseline : ndarray of complex, shape (n_freq,), or None
        The same for the baseline design.
    network, baseline_network : str
        Labels.
    """

    f_hz: np.ndarray
    optimum: np.ndarray
    baseline: np.ndarray | None
    network: str
    baseline_network: str


def bode_data(net: Any, results: Any = None, f_hz: np.ndarray | None = None) -> BodeData:
    """Admittance of one network at its optimum and of its baseline on a log grid.

    Parameters
    ----------
    net : lmopt.results.NetworkResult
        The network.
    results : lmopt.results.ResultsFile, optional
        Its file (to rebuild the baseline of files without ``admittance/``).
    f_hz : ndarray, optional
        Frequencies (Hz); default 300 points log-spaced over the stored response's
        band, or 0.1-100 Hz.
    """
    if f_hz is None:
        band = net.frequency_hz if net.frequency_hz is not None else np.array([0.1, 100.0])
        f_hz = np.logspace(np.log10(band.min()), np.log10(band.max()), 300)
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    base = baseline_admittance_of(net, results)
    return BodeData(
        f_hz=np.asarray(f_hz, dtype=float),
        optimum=admittance_of(net)(s),
        baseline=None if base is None else base(s),
        network=net.name,
        baseline_network=net.baseline_network or "baseline",
    )


# ----------------------------------------------------------------------------- spectrum


def cumulative_rms(f_hz: np.ndarray, psd: np.ndarray) -> np.ndarray:
    """``sqrt(integral_{f_0}^{f} S df)`` at each grid point, by the trapezoidal rule in ln f.

    The same rule as the cost (:func:`lmopt.costs.log_trapezoid_weights`), so the
    last value is the RMS the cost integrates. Shape ``(n_freq,)``, the PSD's unit
    to the power 1/2 times Hz^(1/2).
    """
    f = np.asarray(f_hz, dtype=float)
    g = np.asarray(psd, dtype=float) * f  # integrand in ln f
    lnf = np.log(f)
    steps = 0.5 * (g[1:] + g[:-1]) * np.diff(lnf)
    out = np.concatenate([[0.0], np.cumsum(steps)])
    return np.sqrt(np.maximum(out, 0.0))


@dataclass
class SpectrumData:
    """PSDs and cumulative RMS of the cost's output: the baseline and some optima.

    Attributes
    ----------
    f_hz : ndarray, shape (n_freq,)
        Frequencies, Hz.
    psd : dict of str to ndarray, each (n_freq,)
        One-sided PSD per curve label (``"baseline (L1)"``, ``"L3"``, ...), in ``unit``.
    cumulative : dict of str to ndarray, each (n_freq,)
        :func:`cumulative_rms` of each PSD, in ``rms_unit``.
    rms : dict of str to float
        The last value of each cumulative curve.
    cost : dict of str to float
        The stored cost of each curve (``best_cost``, ``baseline_cost``), for reference.
    unit, rms_unit, description, operating_point : str
        From the results file.
    """

    f_hz: np.ndarray
    psd: dict[str, np.ndarray]
    cumulative: dict[str, np.ndarray]
    rms: dict[str, float]
    cost: dict[str, float]
    unit: str
    rms_unit: str
    description: str
    operating_point: str


def spectrum_data(results: Any, networks: list[str] | None = None, n_best: int = 3):
    """The spectrum figure's data for one file, or None when no network stores a spectrum.

    Parameters
    ----------
    results : lmopt.results.ResultsFile
        The file.
    networks : list of str, optional
        The networks to show (default: the ``n_best`` best ranked with a spectrum).
    n_best : int
        How many networks by default.
    """
    names = [n for n in (networks or ranked_names(results)) if n in results.networks]
    names = [n for n in names if results.networks[n].spectrum is not None]
    if not names:
        return None
    if networks is None:
        names = [n for n in names if results.networks[n].status not in _UNRANKED][:n_best]
        if not names:
            return None
    first = results.networks[names[0]]
    sp0 = first.spectrum
    psd: dict[str, np.ndarray] = {f"baseline ({first.baseline_network})": sp0.psd_baseline}
    cost = {f"baseline ({first.baseline_network})": float(first.baseline_cost)}
    for n in names:
        net = results.networks[n]
        if net.spectrum.frequency_hz.shape != sp0.frequency_hz.shape:
            continue
        psd[n] = net.spectrum.psd_optimum
        cost[n] = float(net.best_cost)
    cumulative = {k: cumulative_rms(sp0.frequency_hz, v) for k, v in psd.items()}
    return SpectrumData(
        f_hz=sp0.frequency_hz,
        psd=psd,
        cumulative=cumulative,
        rms={k: float(v[-1]) for k, v in cumulative.items()},
        cost=cost,
        unit=sp0.unit,
        rms_unit=sp0.rms_unit,
        description=sp0.description,
        operating_point=sp0.operating_point,
    )


# ----------------------------------------------------------------------------- convergence


@dataclass
class ConvergenceData:
    """Cost of every evaluation and the best feasible cost so far, per stage.

    Attributes
    ----------
    network : str
    evaluation : ndarray of int, shape (n_eval,)
        1, 2, ... in the order evaluated.
    cost : ndarray, shape (n_eval,)
        Cost of each evaluation (infeasible ones carry the penalty), cost unit.
    feasible : ndarray of bool, shape (n_eval,)
    best_so_far : ndarray, shape (n_eval,)
        Lowest feasible cost up to each evaluation (NaN before the first feasible one).
    stages : list of (str, int, int)
        ``(label, first, last)`` evaluation numbers of each stage, e.g.
        ``("global GN_DIRECT_L", 1, 80)``.
    unit : str
    """

    network: str
    evaluation: np.ndarray
    cost: np.ndarray
    feasible: np.ndarray
    best_so_far: np.ndarray
    stages: list[tuple[str, int, int]]
    unit: str


def convergence_data(net: Any) -> ConvergenceData:
    """The convergence history of one network."""
    cost = np.asarray(net.history_cost, dtype=float)
    feas = np.asarray(net.history_feasible, dtype=bool)
    masked = np.where(feas & np.isfinite(cost), cost, np.inf)
    best = np.minimum.accumulate(masked) if cost.size else masked
    best = np.where(np.isfinite(best), best, np.nan)
    stages, start = [], 1
    for st in net.stages:
        end = min(start + int(st.n_evaluations) - 1, cost.size)
        if end >= start:
            stages.append((f"{st.name} {st.algorithm}", start, end))
        start = end + 1
    if start <= cost.size:
        stages.append(("other", start, cost.size))
    return ConvergenceData(
        network=net.name,
        evaluation=np.arange(1, cost.size + 1),
        cost=cost,
        feasible=feas,
        best_so_far=best,
        stages=stages,
        unit=net.cost_unit,
    )


# ----------------------------------------------------------------------------- poles


@dataclass
class PoleData:
    """Poles at the optimum and of the baseline, and the least damped one.

    Attributes
    ----------
    network : str
    poles : ndarray of complex, shape (n_poles,)
        rad/s.
    baseline_poles : ndarray of complex, or None
        rad/s.
    least_damped : complex
        The pole with the largest real part (the stability margin's pole), rad/s.
    least_damped_ratio : float
        Its damping ratio ``-Re p / |p|``.
    min_damping_ratio : float
        The smallest damping ratio of any oscillatory pole (Im p != 0).
    xlim : (float, float)
        A real-part range (1/s) showing the poles nearest the imaginary axis.
    hidden : int
        Poles (Im >= 0) left of ``xlim``.
    least_ratio_pole : complex or None
        The oscillatory pole (Im > 0) of smallest damping ratio, rad/s, when it is
        not ``least_damped`` itself (a slow real pole can have the largest real part).
    """

    network: str
    poles: np.ndarray
    baseline_poles: np.ndarray | None
    least_damped: complex
    least_damped_ratio: float
    min_damping_ratio: float
    xlim: tuple[float, float]
    hidden: int
    least_ratio_pole: complex | None = None
    # the poles too far to show beside the modes that matter (Im >= 0, rad/s): each with
    # its count (r identical devices give r equal poles) and whether it is the device's
    # own mode (a pole of Y(s) within 5 %)
    far: list[tuple[complex, int, bool]] = field(default_factory=list)
    ylim: tuple[float, float] | None = None


def _ratio(p: np.ndarray) -> np.ndarray:
    mag = np.abs(p)
    return np.where(mag > 0, -p.real / np.where(mag > 0, mag, 1.0), 1.0)


FAR_FACTOR = 10.0
"""A pole is far (listed, not drawn) beyond this many times the largest modulus of the
baseline's poles (of the optimum's non-device poles without a baseline)."""


def _device_like(p: np.ndarray, adm: Admittance | None) -> np.ndarray:
    """Which poles sit within 5 % of a pole of ``Y(s)`` (the device's own modes)."""
    if adm is None or np.size(adm.den) < 2:
        return np.zeros(p.shape, dtype=bool)
    q = np.roots(np.asarray(adm.den, dtype=float))
    q = q[np.abs(q) > 1e-9 * max(float(np.max(np.abs(q))), 1e-300)]
    if q.size == 0:
        return np.zeros(p.shape, dtype=bool)
    return (np.abs(p[:, None] - q[None, :]) <= 0.05 * np.abs(q)[None, :]).any(axis=1)


def _grouped(poles: np.ndarray, device: np.ndarray) -> list[tuple[complex, int, bool]]:
    """Equal poles (to 4 significant figures) counted once, fastest last."""
    out: dict[tuple[float, float], list] = {}
    for p, dev in zip(poles, device, strict=True):
        key = (float(f"{p.real:.4g}"), float(f"{abs(p.imag):.4g}"))
        got = out.setdefault(key, [complex(p.real, abs(p.imag)), 0, bool(dev)])
        got[1] += 1
    return sorted(((p, n, d) for p, n, d in out.values()), key=lambda t: abs(t[0]))


def pole_data(net: Any) -> PoleData | None:
    """Pole map data of one network, or None when the file stores no poles.

    The map is zoomed to the modes that matter: the poles with ``|p| / 2 pi`` up to twice
    the top of the cost's frequency grid (the stored response's), else within
    :data:`FAR_FACTOR` times the largest modulus of the baseline's poles; the others (a
    stiff device's internal mode at hundreds of Hz, fast creep relaxations) are listed
    in :attr:`PoleData.far`.
    """
    if net.poles is None or np.size(net.poles) == 0:
        return None
    p = np.asarray(net.poles, dtype=complex)
    ld = p[int(np.argmax(p.real))]
    osc = p[np.abs(p.imag) > 1e-9 * np.maximum(np.abs(p), 1.0)]
    base = None if net.baseline_poles is None else np.asarray(net.baseline_poles, dtype=complex)
    try:
        adm = admittance_of(net)
    except Exception:  # an admittance that cannot be rebuilt: no device poles marked
        adm = None
    device = _device_like(p, adm)
    f = getattr(net, "frequency_hz", None)
    if f is not None and np.size(f) and np.all(np.isfinite(f)):
        # the cost's band (its response grid) and an octave beyond it
        limit = 2.0 * 2.0 * np.pi * float(np.max(f))
    else:
        ref = base if base is not None and base.size else p[~device] if (~device).any() else p
        limit = FAR_FACTOR * float(np.max(np.abs(ref))) if ref.size else np.inf
    upper = p.imag >= 0
    near = p[upper & (np.abs(p) <= limit)]
    far_mask = upper & (np.abs(p) > limit)
    shown = near if near.size else p[upper]
    low = float(shown.real.min()) if shown.size else -1.0
    reach = max(abs(low), 10.0 * abs(ld.real), 1e-3)
    left = 1.1 * min(low, -0.05 * reach)
    right = max(0.05 * reach, 1.2 * ld.real if ld.real > 0 else 0.05 * reach)
    top = float(shown.imag.max()) / (2 * np.pi) if shown.size else 1.0
    return PoleData(
        network=net.name,
        poles=p,
        baseline_poles=base,
        least_damped=complex(ld),
        least_damped_ratio=float(_ratio(np.array([ld]))[0]),
        min_damping_ratio=float(_ratio(osc).min()) if osc.size else float("nan"),
        xlim=(left, right),
        hidden=int(np.sum(p[upper & ~far_mask].real < left)),
        least_ratio_pole=_least_ratio_pole(osc[np.abs(osc) <= limit], ld),
        far=_grouped(p[far_mask], device[far_mask]),
        ylim=(0.0, max(top, 1e-3) * 1.15),
    )


def _least_ratio_pole(osc: np.ndarray, ld: complex) -> complex | None:
    osc = osc[osc.imag > 0]
    if osc.size == 0:
        return None
    p = complex(osc[int(np.argmin(_ratio(osc)))])
    return None if np.isclose(p, complex(ld.real, abs(ld.imag))) else p


# ----------------------------------------------------------------------------- extras


@dataclass
class ParetoData:
    """A stored Pareto front between the two cost terms.

    Attributes
    ----------
    network : str
    terms : list of str
        Names of the two terms.
    cost : ndarray, shape (n_points, 2)
        Term values at each weight's optimum.
    baseline : ndarray, shape (2,)
        Term values of the baseline.
    weight : ndarray, shape (n_points,)
        The weights ``w`` of the second term.
    feasible : ndarray of bool, shape (n_points,)
    units : list of str
    """

    network: str
    terms: list[str]
    cost: np.ndarray
    baseline: np.ndarray
    weight: np.ndarray
    feasible: np.ndarray
    units: list[str]


def pareto_data(net: Any) -> ParetoData | None:
    """The network's Pareto front, or None when it has none."""
    x = net.extra
    if "pareto_cost" not in x:
        return None
    terms = [str(t) for t in x.get("pareto_terms", ["term 1", "term 2"])]
    unit = net.extra_units.get("pareto_cost", "")
    return ParetoData(
        network=net.name,
        terms=terms,
        cost=np.asarray(x["pareto_cost"], dtype=float).reshape(-1, 2),
        baseline=np.asarray(x.get("pareto_baseline_cost", [np.nan, np.nan]), dtype=float),
        weight=np.asarray(x.get("pareto_weight", []), dtype=float),
        feasible=np.asarray(x.get("pareto_feasible", []), dtype=bool),
        units=[str(u) for u in x["pareto_term_units"]]
        if "pareto_term_units" in x
        else [unit, unit],
    )


@dataclass
class SpeedData:
    """Least damped real part against speed, baseline and optima.

    Attributes
    ----------
    speed_m_s : ndarray, shape (n_points,)
        Speed of each operating point, m/s.
    baseline : ndarray, shape (n_points,)
        Largest pole real part of the baseline at each speed, 1/s.
    optimum : dict of str to ndarray
        The same per network at its optimum.
    critical_baseline : float
        Critical speed of the baseline, m/s (NaN: no crossing between the exports).
    critical : dict of str to float
        Critical speed of each optimum, m/s.
    """

    speed_m_s: np.ndarray
    baseline: np.ndarray
    optimum: dict[str, np.ndarray]
    critical_baseline: float
    critical: dict[str, float]
    point_names: list[str] = field(default_factory=list)
    # the speed-parametric model's curve (lmopt.optimisation.speed_curve), when stored:
    # speeds (m/s), the baseline's and each optimum's largest real part of the vehicle's
    # poles (1/s, the device's own modes left out), which samples are exports, and how
    # many device poles each optimum's curve leaves out
    curve_speed_m_s: np.ndarray | None = None
    curve_baseline: np.ndarray | None = None
    curve_optimum: dict[str, np.ndarray] = field(default_factory=dict)
    curve_export: np.ndarray | None = None
    device_modes: dict[str, int] = field(default_factory=dict)
    # each optimum's own samples (speeds, export marks): its range reaches past its own
    # critical speed
    curve_speeds: dict[str, np.ndarray] = field(default_factory=dict)
    curve_exports: dict[str, np.ndarray] = field(default_factory=dict)
    # the frequency (Hz) of the mode each curve follows, per sample ("baseline" included)
    curve_frequency_hz: dict[str, np.ndarray] = field(default_factory=dict)


def speed_data(results: Any, networks: list[str] | None = None) -> SpeedData | None:
    """Speed sweep of the least damped pole, or None when the file has one export only."""
    names = networks or ranked_names(results)
    nets = [
        results.networks[n] for n in names if "point_max_real_per_s" in results.networks[n].extra
    ]
    nets = [n for n in nets if np.all(np.isfinite(n.extra.get("point_speed_m_s", [np.nan])))]
    if not nets:
        return None
    x0 = nets[0].extra
    cs = {n.name: n.extra.get("critical_speed_m_s", np.array([np.nan, np.nan])) for n in nets}
    curved = [n for n in nets if "speed_curve_m_s" in n.extra]
    curve: dict[str, Any] = {}
    if curved:
        v = np.asarray(curved[0].extra["speed_curve_m_s"], dtype=float)
        same = curved
        curve = {
            "curve_speeds": {
                n.name: np.asarray(n.extra["speed_curve_m_s"], dtype=float) for n in same
            },
            "curve_exports": {
                n.name: np.asarray(n.extra["speed_curve_export"], dtype=bool) for n in same
            },
            "curve_frequency_hz": {
                **{
                    n.name: np.asarray(n.extra["speed_curve_frequency_hz"], dtype=float)[1]
                    for n in same
                    if "speed_curve_frequency_hz" in n.extra
                },
                **(
                    {"baseline": np.asarray(same[0].extra["speed_curve_frequency_hz"])[0]}
                    if "speed_curve_frequency_hz" in same[0].extra
                    else {}
                ),
            },
            "curve_speed_m_s": v,
            "curve_baseline": np.asarray(same[0].extra["speed_curve_max_real_per_s"])[0],
            "curve_optimum": {
                n.name: np.asarray(n.extra["speed_curve_max_real_per_s"], dtype=float)[1]
                for n in same
            },
            "curve_export": np.asarray(same[0].extra["speed_curve_export"], dtype=bool),
            "device_modes": {
                n.name: int(np.asarray(n.extra["speed_curve_device_modes"])[1]) for n in same
            },
        }
    return SpeedData(
        speed_m_s=np.asarray(x0["point_speed_m_s"], dtype=float),
        baseline=np.asarray(x0["baseline_point_max_real_per_s"], dtype=float),
        optimum={n.name: np.asarray(n.extra["point_max_real_per_s"], dtype=float) for n in nets},
        critical_baseline=float(cs[nets[0].name][0]),
        critical={k: float(v[1]) for k, v in cs.items()},
        point_names=[str(p) for p in x0.get("point_names", [])],
        **curve,
    )


@dataclass
class ReportTermsData:
    """Reported quantities (e.g. T-gamma) of the baseline and each optimum.

    Attributes
    ----------
    names : list of str
        One label per quantity, e.g. ``"track_wear(gamma_x1,gamma_y1)"`` or
        ``"curving T-gamma V20"``.
    units : list of str
    baseline : ndarray, shape (n_quantities,)
    optimum : dict of str to ndarray, each (n_quantities,)
    """

    names: list[str]
    units: list[str]
    baseline: np.ndarray
    optimum: dict[str, np.ndarray]


def report_terms_data(results: Any, networks: list[str] | None = None):
    """Reported terms and curving T-gamma, or None when the file has neither."""
    names = [n for n in (networks or ranked_names(results)) if n in results.networks]
    labels: list[str] | None = None
    units: list[str] = []
    base = None
    opt: dict[str, np.ndarray] = {}
    for n in names:
        x = results.networks[n].extra
        lab, un, b, o = [], [], [], []
        if "report_names" in x:
            lab += [str(v) for v in x["report_names"]]
            un += [str(v) for v in x.get("report_units", [""] * len(x["report_names"]))]
            b += list(np.asarray(x["report_baseline"], dtype=float))
            o += list(np.asarray(x["report_optimum"], dtype=float))
        if "curving_tgamma" in x:
            tg = np.asarray(x["curving_tgamma"], dtype=float).reshape(2, -1)
            points = [str(p) for p in x.get("point_names", [])] or [
                str(i + 1) for i in range(tg.shape[1])
            ]
            lab += [f"curving T-gamma {p}" for p in points[: tg.shape[1]]]
            un += ["N"] * tg.shape[1]
            b += list(tg[0])
            o += list(tg[1])
        if not lab:
            continue
        if labels is None:
            labels, units, base = lab, un, np.array(b)
        if lab == labels:
            opt[n] = np.array(o)
    if labels is None:
        return None
    return ReportTermsData(names=labels, units=units, baseline=base, optimum=opt)


@dataclass
class ComplexityData:
    """Best cost against the number of elements, for enumerated networks.

    Attributes
    ----------
    names : list of str
    n_elements : ndarray of int, shape (n_networks,)
    cost : ndarray, shape (n_networks,)
    best_n : ndarray of int, best_cost : ndarray
        The lowest cost at each number of elements (the front).
    unit : str
    """

    names: list[str]
    n_elements: np.ndarray
    cost: np.ndarray
    best_n: np.ndarray
    best_cost: np.ndarray
    unit: str


def complexity_data(results: Any) -> ComplexityData | None:
    """For a run with enumerated networks (``E<n>-<k>``), else None."""
    nets = [
        net
        for name, net in results.networks.items()
        if ENUMERATED.match(name) and net.status not in _UNRANKED and np.isfinite(net.best_cost)
    ]
    if not nets:
        return None
    n = np.array([len(net.element_names) for net in nets])
    c = np.array([float(net.best_cost) for net in nets])
    best_n = np.unique(n)
    best_c = np.array([c[n == k].min() for k in best_n])
    return ComplexityData(
        names=[net.name for net in nets],
        n_elements=n,
        cost=c,
        best_n=best_n,
        best_cost=best_c,
        unit=nets[0].cost_unit,
    )


@dataclass
class NonlinearData:
    """The nonlinear check of a results file (``/nonlinear``, ``lmopt nonlinear``).

    Attributes
    ----------
    designs : list of str
        The designs checked, in order (``baseline`` first, then network names).
    networks : dict of str to str
        The network of each design.
    linear_critical_speed, nonlinear_critical_speed : dict of str to float
        Each design's critical speed from the eigenvalues of the linear model and from
        the continuation with the nonlinear contact, m/s (NaN: none found).
    bifurcation_speed : dict of str to ndarray
        The continuation's speeds, m/s, descending.
    bifurcation_amplitude : dict of str to ndarray
        The limit-cycle amplitude there (half peak-to-peak of the leading wheelset's
        displacement relative to the rail), m.
    bifurcation_sustained : dict of str to ndarray
        Whether the cycle was sustained at each speed (bool).
    step_time : dict of str to ndarray
        Times of the step test, s.
    step_forces : dict of str to ndarray
        The step forces, N.
    step_linear, step_nonlinear : dict of str to ndarray
        The step output (carbody lateral displacement), m, ``(n_forces, n_t)``: linear
        contact and nonlinear contact (NaN after a divergence).
    step_speed : dict of str to float
        Speed of the step test, m/s.
    table : list of dict
        One row per design: ``design``, ``network``, ``linear_critical_speed_m_s``,
        ``nonlinear_critical_speed_m_s``, ``linear_comfort``, ``nonlinear_comfort``,
        ``comfort_ratio``, ``frequency_domain_comfort``, ``flange_contact``.
    comfort_unit : str
        Unit of the comfort values.
    ranking : dict
        The order of the designs under both models and Spearman's correlation.
    settings : dict
        The check's settings (creep law, friction coefficient, time step, ...).
    flange_clearance_m : float
        The flange clearance, m (NaN when the file does not store it).
    """

    designs: list[str]
    networks: dict[str, str]
    linear_critical_speed: dict[str, float]
    nonlinear_critical_speed: dict[str, float]
    bifurcation_speed: dict[str, np.ndarray]
    bifurcation_amplitude: dict[str, np.ndarray]
    bifurcation_sustained: dict[str, np.ndarray]
    step_time: dict[str, np.ndarray]
    step_forces: dict[str, np.ndarray]
    step_linear: dict[str, np.ndarray]
    step_nonlinear: dict[str, np.ndarray]
    step_speed: dict[str, float]
    table: list[dict[str, Any]]
    comfort_unit: str
    ranking: dict[str, Any]
    settings: dict[str, Any]
    flange_clearance_m: float = float("nan")


def _float(x: Any) -> float:
    return float("nan") if x is None else float(x)


def nonlinear_data(results: Any) -> NonlinearData | None:
    """The nonlinear check stored in a results file, or None when it holds none."""
    from lmopt.io.nonlinear_results import read_nonlinear

    try:
        stored = read_nonlinear(results.path)
    except Exception:  # an unreadable group: the rest of the report stands
        return None
    if stored is None or not stored["designs"]:
        return None
    designs = list(stored["designs"])
    recs = stored["designs"]
    arr = {d: recs[d]["arrays"] for d in designs}
    table = [
        {
            "design": d,
            "network": str(recs[d]["network"]),
            **{
                k: _float(recs[d].get(k))
                for k in (
                    "linear_critical_speed_m_s",
                    "nonlinear_critical_speed_m_s",
                    "linear_comfort",
                    "nonlinear_comfort",
                    "comfort_ratio",
                    "frequency_domain_comfort",
                )
            },
            "flange_contact": any(
                bool(p.get("flange_contact")) for p in recs[d].get("operating_points", [])
            ),
        }
        for d in designs
    ]
    settings = stored["settings"]
    return NonlinearData(
        designs=designs,
        networks={d: str(recs[d]["network"]) for d in designs},
        linear_critical_speed={d: _float(recs[d]["linear_critical_speed_m_s"]) for d in designs},
        nonlinear_critical_speed={
            d: _float(recs[d]["nonlinear_critical_speed_m_s"]) for d in designs
        },
        bifurcation_speed={d: np.asarray(arr[d]["bifurcation/speed_m_s"], float) for d in designs},
        bifurcation_amplitude={
            d: np.asarray(arr[d]["bifurcation/amplitude_m"], float) for d in designs
        },
        bifurcation_sustained={
            d: np.asarray(arr[d]["bifurcation/sustained"], bool) for d in designs
        },
        step_time={d: np.asarray(arr[d]["step/time_s"], float) for d in designs},
        step_forces={d: np.asarray(arr[d]["step/forces_n"], float) for d in designs},
        step_linear={d: np.asarray(arr[d]["step/linear"], float) for d in designs},
        step_nonlinear={d: np.asarray(arr[d]["step/nonlinear"], float) for d in designs},
        step_speed={d: _float(recs[d].get("step_test", {}).get("speed_m_s")) for d in designs},
        table=table,
        comfort_unit=str(recs[designs[0]].get("comfort_unit", "")),
        ranking=dict(stored["ranking"]),
        settings=dict(settings),
        flange_clearance_m=_float(settings.get("flange_clearance_m")),
    )
