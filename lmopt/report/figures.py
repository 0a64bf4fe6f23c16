"""The report's figures, drawn with Matplotlib from the data of :mod:`lmopt.report.data`.

Each function draws the data it is given on the Axes it is handed (or on a new
figure when none is given) and returns the Axes, as python-control's
``bode_plot`` does; nothing is computed here beyond what drawing needs (unit
conversion for the axes: rad/s to Hz, radians to degrees)::

    from lmopt.io.results import read_results
    from lmopt.report import data, figures

    results = read_results("results/two_mass.h5")
    mag, phase = figures.bode_plot(data.bode_data(results.networks["L4"], results))
    mag.figure.savefig("bode_L4.svg")

Matplotlib is an optional extra (``pip install 'lmopt[plot]'``) and is imported
only when a figure is drawn; without it :func:`require_matplotlib` raises an
:class:`lmopt.errors.InputError` that names the extra.
"""

from __future__ import annotations

import io
import os
from typing import Any

import numpy as np

from lmopt.errors import InputError

__all__ = [
    "FIGSIZE",
    "bifurcation_plot",
    "bode_plot",
    "complexity_plot",
    "convergence_plot",
    "group_bode_plot",
    "new_axes",
    "pareto_plot",
    "pole_map",
    "report_terms_plot",
    "require_matplotlib",
    "save_figure",
    "spectrum_plot",
    "speed_plot",
    "step_test_plot",
    "svg_text",
]

FIGSIZE = (6.4, 3.6)
"""Default figure size, inches."""

_BASE = {"color": "0.35", "linestyle": "--", "linewidth": 1.4}


def require_matplotlib() -> Any:
    """Import Matplotlib (the ``plot`` extra) or raise an InputError naming the extra."""
    try:
        import matplotlib
        from matplotlib.figure import Figure  # noqa: F401
    except ImportError as exc:
        raise InputError(
            "drawing figures needs Matplotlib, which is not installed: install lmopt's plot "
            "extra with `pip install 'lmopt[plot]'` (or `pip install matplotlib`)"
        ) from exc
    return matplotlib


def new_axes(nrows: int = 1, *, sharex: bool = False, figsize=None, left: float = 0.13):
    """A new figure (not registered with pyplot) and its Axes (an array if ``nrows > 1``).

    Fixed margins (``left`` is the fraction of the width kept for the y labels) rather
    than a layout engine: a constrained layout costs four to six times the drawing.
    """
    require_matplotlib()
    from matplotlib.figure import Figure

    height = FIGSIZE[1] * (1.0 if nrows == 1 else 0.75 * nrows)
    fig = Figure(figsize=figsize or (FIGSIZE[0], height))
    axes = fig.subplots(nrows, 1, sharex=sharex, squeeze=False)[:, 0]
    pad = 0.42 / height  # inches kept for the title (top) and the x label (bottom)
    fig.subplots_adjust(left=left, right=0.97, top=1 - pad, bottom=1.25 * pad, hspace=0.12)
    return axes[0] if nrows == 1 else axes


def _pair(axes, sharex: bool = True):
    if axes is None:
        return new_axes(2, sharex=sharex)
    axes = np.asarray(axes, dtype=object).ravel()
    if axes.size != 2:
        raise ValueError("expected two Axes (upper and lower)")
    return axes


def _one(ax):
    return new_axes(1) if ax is None else ax


def save_figure(fig, path: str | os.PathLike[str]) -> None:
    """Write a figure; the format from the suffix (``.svg``, ``.png``, ``.pdf``)."""
    fmt = os.fspath(path).rsplit(".", 1)[-1].lower()
    if fmt not in ("svg", "png", "pdf"):
        raise InputError(
            f"cannot write a figure as .{fmt}; expected a file name ending in .svg, .png or .pdf",
            file=os.fspath(path),
        )
    fig.savefig(path, format=fmt, dpi=150 if fmt == "png" else "figure")


def svg_text(fig) -> str:
    """The figure as an ``<svg>`` element (no XML prolog), text kept as text."""
    import matplotlib

    buf = io.StringIO()
    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": "lmopt"}):
        fig.savefig(buf, format="svg")
    text = buf.getvalue()
    text = text[text.index("<svg") :]
    start, end = text.find("<metadata>"), text.find("</metadata>")
    if 0 <= start < end:  # the creator's RDF block: links, no content
        text = text[:start] + text[end + len("</metadata>") :]
    return text


# ----------------------------------------------------------------------------- figures


def bode_plot(data, axes=None):
    """Magnitude (Ns/m, log) and phase (degrees) of ``Y(j w)``, optimum against baseline.

    Parameters
    ----------
    data : lmopt.report.data.BodeData
    axes : pair of Axes, optional
        Magnitude and phase axes; new ones when not given.

    Returns
    -------
    ndarray of Axes, shape (2,)
    """
    mag, ph = _pair(axes)
    f = data.f_hz
    mag.loglog(f, np.abs(data.optimum), label=f"{data.network} optimum", color="C0", lw=2)
    ph.semilogx(f, np.degrees(np.angle(data.optimum)), color="C0", lw=2)
    if data.baseline is not None:
        mag.loglog(f, np.abs(data.baseline), label=f"baseline ({data.baseline_network})", **_BASE)
        ph.semilogx(f, np.degrees(np.angle(data.baseline)), **_BASE)
    mag.set_ylabel("|Y| [Ns/m]")
    ph.set_ylabel("phase [deg]")
    ph.set_xlabel("frequency [Hz]")
    ph.set_ylim(-95, 95)
    ph.set_yticks([-90, -45, 0, 45, 90])
    mag.set_title(f"Admittance Y(jω) of {data.network}: force / relative velocity")
    mag.legend(loc="best", fontsize="small")
    for a in (mag, ph):
        a.grid(True, which="both", alpha=0.3)
    return np.array([mag, ph], dtype=object)


def group_bode_plot(datas):
    """:func:`bode_plot` of each group of a grouped design, side by side.

    Parameters
    ----------
    datas : list of lmopt.report.data.BodeData
        One per group (:func:`lmopt.report.group_data.group_bode_data`).

    Returns
    -------
    ndarray of Axes, shape (2 * len(datas),)
    """
    require_matplotlib()
    from matplotlib.figure import Figure

    fig = Figure(figsize=(FIGSIZE[0] * len(datas), 1.5 * FIGSIZE[1]))
    axes = fig.subplots(2, len(datas), sharex="col", squeeze=False)
    fig.subplots_adjust(left=0.13 / len(datas), right=0.98, wspace=0.3, hspace=0.25)
    out = []
    for j, d in enumerate(datas):
        out.extend(bode_plot(d, axes=(axes[0, j], axes[1, j])))
    return np.array(out, dtype=object)


def spectrum_plot(data, axes=None):
    """One-sided PSD of the cost's output and its cumulative RMS, baseline against optima.

    Parameters
    ----------
    data : lmopt.report.data.SpectrumData
    axes : pair of Axes, optional

    Returns
    -------
    ndarray of Axes, shape (2,)
    """
    top, bottom = _pair(axes)
    f = data.f_hz
    for i, (label, psd) in enumerate(data.psd.items()):
        style = _BASE if label.startswith("baseline") else {"color": f"C{i - 1}", "lw": 1.6}
        rms = data.rms[label]
        top.loglog(f, np.maximum(psd, 1e-300), label=label, **style)
        bottom.semilogx(
            f, data.cumulative[label], label=f"{label}: {rms:.4g} {data.rms_unit}", **style
        )
    top.set_ylabel(f"PSD [{data.unit}]")
    bottom.set_ylabel(f"cumulative RMS [{data.rms_unit}]")
    bottom.set_xlabel("frequency [Hz]")
    point = f" at {data.operating_point}" if data.operating_point else ""
    top.set_title(f"PSD of {data.description}{point}", fontsize="medium")
    bottom.legend(loc="upper left", fontsize="small")
    for a in (top, bottom):
        a.grid(True, which="both", alpha=0.3)
    return np.array([top, bottom], dtype=object)


def convergence_plot(data, ax=None):
    """Best feasible cost so far against evaluation, each stage in its own shade.

    Parameters
    ----------
    data : lmopt.report.data.ConvergenceData or list of them
        One network (its evaluations are drawn as dots, stages shaded) or several
        (one best-so-far line each, stage changes marked).
    ax : Axes, optional

    Returns
    -------
    Axes
    """
    ax = new_axes(1, left=0.16) if ax is None else ax
    many = isinstance(data, list | tuple)
    items = list(data) if many else [data]
    for i, d in enumerate(items):
        color = f"C{i % 10}"
        if not many:
            ok = d.feasible & np.isfinite(d.cost)
            ax.plot(
                d.evaluation[ok], d.cost[ok], ".", color="0.6", ms=3, label="feasible evaluation"
            )
            for j, (label, a, b) in enumerate(d.stages):
                ax.axvspan(a - 0.5, b + 0.5, color=f"C{j + 1}", alpha=0.08, lw=0)
                late = a > 0.75 * d.evaluation.size  # a short last stage: label to its left
                ax.text(
                    b + 0.5 if late else a,
                    1.0 - 0.06 * (j % 3),  # staggered: labels of short stages never overlap
                    f"{label} " if late else f" {label}",
                    transform=ax.get_xaxis_transform(),
                    va="top",
                    ha="right" if late else "left",
                    fontsize="small",
                )
        ax.plot(
            d.evaluation,
            d.best_so_far,
            color=color,
            lw=1.8,
            label=f"{d.network}: best so far" if many else "best feasible so far",
        )
        if many:
            for _label, a, _b in d.stages[1:]:
                k = min(a - 1, d.best_so_far.size - 1)
                ax.plot(d.evaluation[k], d.best_so_far[k], "|", color=color, ms=12, mew=2)
    unit = items[0].unit if items else ""
    ax.set_xlabel("evaluation")
    ax.set_ylabel(f"cost [{unit}]")
    if ax.get_yscale() == "linear":
        ax.ticklabel_format(axis="y", useOffset=False)
    if not many:  # keep the best-so-far line readable: far outliers are clipped
        ok = items[0].feasible & np.isfinite(items[0].cost)
        if ok.sum() > 5:
            lo, hi = np.nanmin(items[0].best_so_far), np.quantile(items[0].cost[ok], 0.9)
            top = max(hi, np.nanmax(items[0].best_so_far))
            ax.set_ylim(lo - 0.05 * (top - lo), top + 0.05 * (top - lo))
    finite = np.concatenate([d.best_so_far[np.isfinite(d.best_so_far)] for d in items] or [[]])
    if finite.size and finite.min() > 0 and finite.max() / finite.min() > 20:
        ax.set_yscale("log")
    title = "Convergence: best cost against evaluation"
    ax.set_title(
        title
        + ("" if many else f" ({items[0].network})")
        + (" (| = next stage starts)" if many else ""),
        fontsize="medium",
    )
    ax.legend(loc="center right", fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax


def pole_map(data, ax=None):
    """Poles near the imaginary axis (Re in 1/s, Im in Hz), the least damped one marked.

    Parameters
    ----------
    data : lmopt.report.data.PoleData
    ax : Axes, optional

    Returns
    -------
    Axes
    """
    ax = _one(ax)
    if data.baseline_poles is not None:
        b = data.baseline_poles[data.baseline_poles.imag >= 0]
        ax.plot(b.real, b.imag / (2 * np.pi), "o", mfc="none", color="0.5", ms=6, label="baseline")
    p = data.poles[data.poles.imag >= 0]
    ax.plot(
        p.real,
        p.imag / (2 * np.pi),
        "x",
        color="C0",
        ms=6,
        mew=1.5,
        label=f"{data.network} optimum",
    )
    ld = data.least_damped
    ax.plot(
        [ld.real],
        [abs(ld.imag) / (2 * np.pi)],
        "o",
        ms=14,
        mfc="none",
        color="C3",
        mew=2,
        label=(
            f"least damped: Re {ld.real:.3g} 1/s, {abs(ld.imag) / (2 * np.pi):.3g} Hz, "
            f"ζ = {data.least_damped_ratio:.3g}"
        ),
    )
    if data.least_ratio_pole is not None:
        q = data.least_ratio_pole
        ax.plot(
            [q.real],
            [q.imag / (2 * np.pi)],
            "^",
            ms=11,
            mfc="none",
            color="C1",
            mew=2,
            label=(
                f"least damping ratio: ζ = {-q.real / abs(q):.3g}, {q.imag / (2 * np.pi):.3g} Hz"
            ),
        )
    left, right = data.xlim
    left = min(left, 1.1 * data.least_ratio_pole.real) if data.least_ratio_pole else left
    ax.set_xlim(left, right)
    if data.ylim is not None:
        ymax = data.ylim[1]
    else:
        top = p.imag[(p.real >= left)] / (2 * np.pi)
        ymax = max(float(top.max()) if top.size else 1.0, 1e-3) * 1.15
    ax.set_ylim(0, ymax)
    for q, n, dev in data.far[:4]:  # the modes too far to show, listed in the legend
        ax.plot([], [], " ", label=(
            f"off the map: {abs(q) / (2 * np.pi):.4g} Hz, Re {q.real:.3g} 1/s"
            + (f" (x{n})" if n > 1 else "") + (", device's own" if dev else "")
        ))  # fmt: skip
    if len(data.far) > 4:
        ax.plot([], [], " ", label=f"off the map: {len(data.far) - 4} more far poles")
    ax.axvline(0.0, color="k", lw=1)
    for k, zeta in enumerate((0.05, 0.1, 0.2)):  # constant damping: Im/Re = -sqrt(1-z^2)/z
        slope = np.sqrt(1 - zeta**2) / zeta
        ax.plot([0, left], [0, -left * slope / (2 * np.pi)], ":", color="0.6", lw=1)
        y = min(ymax * (0.93 - 0.09 * k), -left * slope / (2 * np.pi))
        ax.text(
            -y * 2 * np.pi / slope,
            y,
            f" ζ={zeta:g}",
            fontsize="x-small",
            color="0.4",
            ha="left",
            va="center",
        )
    ax.set_xlabel("real part [1/s]")
    ax.set_ylabel("imaginary part / 2π [Hz]")
    hidden = f"; {data.hidden} faster decaying off the left edge" if data.hidden else ""
    ax.set_title(f"Poles of {data.network}: the modes that matter{hidden}", fontsize="medium")
    ax.legend(loc="lower left", fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax


def pareto_plot(data, ax=None):
    """The Pareto front between the two cost terms, with the baseline.

    Parameters
    ----------
    data : lmopt.report.data.ParetoData
    ax : Axes, optional
    """
    ax = _one(ax)
    c = data.cost
    ok = data.feasible if data.feasible.size == len(c) else np.ones(len(c), bool)
    order = np.argsort(c[:, 0])
    ax.plot(c[order, 0], c[order, 1], "-", color="C0", lw=1, alpha=0.6)
    ax.plot(c[ok, 0], c[ok, 1], "o", color="C0", label=f"{data.network}: optimum per weight")
    if np.any(~ok):
        ax.plot(c[~ok, 0], c[~ok, 1], "x", color="C3", label="infeasible")
    if np.all(np.isfinite(data.baseline)):
        ax.plot(*data.baseline, "s", color="0.3", ms=8, label="baseline")
    # weight labels: alternately above-right and below-left of their point; margins keep
    # them inside the axes, so none is cut at the edge
    ax.margins(0.15)
    span = np.nanmax(c, axis=0) - np.nanmin(c, axis=0)
    span = np.where(span > 0, span, 1.0)
    groups: list[tuple[list[float], float, float]] = []  # coinciding optima share a label
    for w, x, y in zip(data.weight, c[:, 0], c[:, 1], strict=False):
        for ws, gx, gy in groups:
            if abs(x - gx) <= 0.01 * span[0] and abs(y - gy) <= 0.01 * span[1]:
                ws.append(float(w))
                break
        else:
            groups.append(([float(w)], float(x), float(y)))
    for k, (ws, x, y) in enumerate(groups):
        ax.annotate(
            "w=" + ", ".join(f"{w:.2g}" for w in ws),
            (x, y),
            fontsize="x-small",
            xytext=(5, 4) if k % 2 == 0 else (-5, -9),
            textcoords="offset points",
            ha="left" if k % 2 == 0 else "right",
        )
    u = [f" [{u}]" if u else "" for u in data.units]
    ax.set_xlabel(data.terms[0] + u[0] + " (lower is better)")
    ax.set_ylabel(data.terms[1] + u[1] + "\n(lower is better)")
    ax.set_title(f"Pareto front of {data.network} (w: weight of the second term)",
                 fontsize="medium")  # fmt: skip
    ax.legend(loc="upper right", fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax


def speed_plot(data, ax=None):
    """The least damped vehicle mode against speed; its crossing of 0 is the critical speed.

    With the stored curve of the speed-parametric model (``data.curve_speed_m_s``) each
    design is a line across speed, up to and past the crossing, with the exports'
    speeds marked; the device's own modes (poles of ``Y(s)``) are left out, so the line
    is the vehicle's mode that goes unstable. Without it, the exports' values only.

    Parameters
    ----------
    data : lmopt.report.data.SpeedData
    ax : Axes, optional
    """
    ax = new_axes(1, left=0.16) if ax is None else ax
    if data.curve_speed_m_s is not None:
        lines = [
            ("baseline", data.curve_speed_m_s, data.curve_export, data.curve_baseline,
             data.critical_baseline, "0.35", "--")
        ]  # fmt: skip
        lines += [
            (name, data.curve_speeds.get(name, data.curve_speed_m_s),
             data.curve_exports.get(name, data.curve_export), r,
             data.critical.get(name, np.nan), f"C{i}", "-")
            for i, (name, r) in enumerate(data.curve_optimum.items())
        ]  # fmt: skip
        lowest = min(float(np.nanmin(x[3])) for x in lines)
        for name, v, ex, r, cs, color, ls in lines:
            label = (
                _critical(name, cs, v, r)
                + _crossing_mode(v, r, data.curve_frequency_hz.get(name))
                + (
                    f"; {data.device_modes[name]} device poles left out"
                    if data.device_modes.get(name)
                    else ""
                )
            )
            ax.plot(v, r, ls, color=color, lw=1.6, label=label)
            ax.plot(v[ex], r[ex], "o", color=color, ms=6, mfc="white", mew=1.5)
            if np.isfinite(cs):
                ax.plot([cs], [0.0], "D", color=color, ms=6)
        ax.plot([], [], "o", color="0.3", mfc="white", label="an export (cost or stability)")
        ax.plot([], [], "D", color="0.3", label="critical speed (bisection)")
        # the stable side in full, the unstable side only far enough to show the crossing
        ax.set_ylim(1.15 * min(lowest, -1e-3), 0.6 * abs(min(lowest, -1e-3)))
    else:
        v = data.speed_m_s
        order = np.argsort(v)
        ax.plot(v[order], data.baseline[order], "s--", color="0.35", ms=9, mfc="none", lw=1.4,
                label=_critical("baseline", data.critical_baseline, v, data.baseline),
                zorder=5)  # fmt: skip
        for i, (name, r) in enumerate(data.optimum.items()):
            ax.plot(v[order], r[order], "o-", color=f"C{i}", lw=1.4,
                    label=_critical(name, data.critical.get(name, np.nan), v, r))  # fmt: skip
    ax.axhline(0.0, color="k", lw=1)
    ax.axhspan(0.0, max(ax.get_ylim()[1], 0.0), color="C3", alpha=0.06, lw=0)
    ax.text(0.99, 0.98, "unstable (above 0)", transform=ax.transAxes, va="top", ha="right",
            fontsize="x-small", color="C3")  # fmt: skip
    ax.set_xlabel("speed [m/s]")
    ax.set_ylabel("max Re p, vehicle modes [1/s]\n(lower is more stable)")
    ax.set_title("Least damped vehicle mode against speed", fontsize="medium")
    ax.legend(loc="center left", fontsize="x-small")
    ax.grid(True, alpha=0.3)
    return ax


def _crossing_mode(v: np.ndarray, r: np.ndarray, f_hz: np.ndarray | None) -> str:
    """``" (the 3.1 Hz mode)"``: the frequency of the mode that crosses 0, else ""."""
    if f_hz is None:
        return ""
    up = np.flatnonzero(r >= 0)
    if up.size == 0 or not np.isfinite(f_hz[up[0]]):
        return ""
    return f" (its {f_hz[up[0]]:.3g} Hz mode)"


def _critical(name: str, value: float, speeds: np.ndarray, max_real: np.ndarray) -> str:
    if np.isfinite(value):
        return f"{name}: critical speed {value:.4g} m/s"
    if np.all(max_real < 0):
        return f"{name}: stable at every export (critical speed above {np.max(speeds):.4g} m/s)"
    if np.all(max_real >= 0):
        return f"{name}: unstable at every export (critical speed below {np.min(speeds):.4g} m/s)"
    return f"{name}: no crossing from stable to unstable between the exports"


def report_terms_plot(data, ax=None):
    """Reported quantities (T-gamma, ...) of each optimum relative to the baseline, %.

    Horizontal bars, one group per quantity (labelled with the baseline's value).

    Parameters
    ----------
    data : lmopt.report.data.ReportTermsData
    ax : Axes, optional
    """
    ax = new_axes(1, left=0.34) if ax is None else ax
    names = list(data.optimum)
    n_q = len(data.names)
    height = 0.8 / max(1, len(names))
    y = np.arange(n_q)
    for i, name in enumerate(names):
        rel = (
            100.0
            * (data.optimum[name] - data.baseline)
            / np.where(data.baseline != 0, data.baseline, np.nan)
        )
        pos = y + (i - (len(names) - 1) / 2) * height
        ax.barh(pos, rel, height, label=name, color=f"C{i}")
        for yy, v, d in zip(pos, data.optimum[name], rel, strict=True):
            d = float(d) if np.isfinite(d) else 0.0
            ax.annotate(  # at the bar's end, outside it: never over a bar
                f"{v:.4g}",
                (d, yy),
                xytext=(3 if d >= 0 else -3, 0),
                textcoords="offset points",
                ha="left" if d >= 0 else "right",
                va="center",
                fontsize="x-small",
            )
    ax.axvline(0.0, color="k", lw=1)
    rels = np.concatenate(
        [[0.0]]
        + [
            100.0
            * (data.optimum[n] - data.baseline)
            / np.where(data.baseline != 0, data.baseline, 1.0)
            for n in names
        ]
    )
    rels = rels[np.isfinite(rels)]
    lo, hi = float(rels.min()), float(rels.max())
    span = max(hi - lo, 1e-3)
    ax.set_xlim(lo - 0.25 * span, hi + 0.25 * span)  # room for the value labels
    labels = [
        f"{n}\nbaseline {b:.4g} {u}"
        for n, b, u in zip(data.names, data.baseline, data.units, strict=True)
    ]
    ax.set_yticks(y, labels, fontsize="x-small")
    ax.invert_yaxis()
    ax.set_xlabel("change against the baseline [%] (< 0 is better)")
    ax.set_title("Reported quantities at each optimum (bar labels: its value)",
                 fontsize="medium")  # fmt: skip
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, axis="x", alpha=0.3)
    return ax


def complexity_plot(data, ax=None):
    """Best cost against number of elements for enumerated networks.

    Parameters
    ----------
    data : lmopt.report.data.ComplexityData
    ax : Axes, optional
    """
    ax = _one(ax)
    ax.plot(data.n_elements, data.cost, "o", color="0.6", ms=4, label="each network")
    ax.plot(data.best_n, data.best_cost, "o-", color="C0", lw=2, label="best per complexity")
    for n, c in zip(data.best_n, data.best_cost, strict=True):
        name = data.names[int(np.flatnonzero((data.n_elements == n) & (data.cost == c))[0])]
        ax.annotate(name, (n, c), fontsize="x-small", xytext=(4, -10), textcoords="offset points")
    ax.set_xlabel("number of elements")
    ax.set_ylabel(f"best cost [{data.unit}]")
    ax.set_xticks(data.best_n)
    ax.set_title("Best cost against network complexity", fontsize="medium")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax


_MARKERS = ("o", "s", "^", "v", "D", "P", "X", "<", ">")


def bifurcation_plot(data, ax=None):
    """The nonlinear check's bifurcation diagram: limit-cycle amplitude against speed.

    Each design's continuation (down in speed from above its linear critical speed, each
    speed starting from the last state) with filled markers where the cycle was sustained
    and an open one where it died out; a diamond marks the nonlinear critical speed (the
    lowest sustained speed) and a dotted vertical line of the same colour the linear
    critical speed (eigenvalues). Only the stable large-amplitude branch is computed (the
    unstable one between it and zero is not). Designs whose curves coincide are drawn
    with shrinking markers, so each stays visible.

    Parameters
    ----------
    data : lmopt.report.data.NonlinearData
    ax : Axes, optional
    """
    ax = new_axes(1, left=0.12) if ax is None else ax
    n = len(data.designs)
    for i, d in enumerate(data.designs):
        color = "0.35" if d == "baseline" else f"C{i % 10}"
        v = data.bifurcation_speed[d]
        a = 1e3 * data.bifurcation_amplitude[d]  # mm
        ok = data.bifurcation_sustained[d]
        m = _MARKERS[i % len(_MARKERS)]
        ms = 4.0 + 1.2 * (n - 1 - i)
        v_nl, v_lin = data.nonlinear_critical_speed[d], data.linear_critical_speed[d]
        label = (
            f"{d}: nonlinear {v_nl:.0f} m/s, linear {v_lin:.1f} m/s"
            if np.isfinite(v_nl)
            else f"{d}: no sustained cycle, linear {v_lin:.1f} m/s"
        )
        # the sustained branch as a line; the speed where the cycle died out is a lone
        # open marker (the amplitude collapses there: no branch joins it)
        ax.plot(v[ok], a[ok], m, color=color, ms=ms, label=label,
                ls="--" if d == "baseline" else "-", lw=1.2)  # fmt: skip
        ax.plot(v[~ok], a[~ok], m, color=color, ms=ms, mfc="white")
        if np.isfinite(v_nl) and np.any(v == v_nl):
            j = int(np.flatnonzero(v == v_nl)[0])
            ax.plot([v_nl], [a[j]], "D", color=color, ms=ms + 3, mfc="none", mew=1.5)
        if np.isfinite(v_lin):
            ax.axvline(v_lin, color=color, ls=":", lw=1.3)
    if np.isfinite(data.flange_clearance_m):
        c = 1e3 * data.flange_clearance_m
        ax.axhline(c, color="k", lw=0.8, ls="-.")
        ax.text(0.01, c, f" flange clearance {c:g} mm", transform=ax.get_yaxis_transform(),
                va="bottom", ha="left", fontsize="x-small")  # fmt: skip
    ax.plot([], [], "o", color="0.3", mfc="white", label="cycle died out")
    ax.plot([], [], "D", color="0.3", mfc="none", label="nonlinear critical speed")
    ax.plot([], [], ":", color="0.3", label="linear critical speed (eigenvalues)")
    lo = min(float(np.min(data.bifurcation_speed[d])) for d in data.designs if
             data.bifurcation_speed[d].size)  # fmt: skip
    hi = max([float(np.max(data.bifurcation_speed[d])) for d in data.designs
              if data.bifurcation_speed[d].size]
             + [v for v in data.linear_critical_speed.values() if np.isfinite(v)])  # fmt: skip
    ax.set_xlim(lo - 2.0, hi + 0.25 * (hi - lo) + 2.0)  # room on the right for the legend
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("speed [m/s]")
    ax.set_ylabel("limit-cycle amplitude [mm]\n(leading wheelset, to the rail)")
    ax.set_title("Nonlinear contact: limit cycle against speed", fontsize="medium")
    ax.legend(loc="lower right", fontsize="x-small")
    ax.grid(True, alpha=0.3)
    return ax


def step_test_plot(data, designs=None, axes=None):
    """The seed paper's step test: carbody lateral displacement, linear against nonlinear.

    One panel per step force (the force acts on the leading wheelset during the first
    second and reversed during the sixth, both shaded); per design the linear contact
    dashed and the nonlinear contact solid, in the same colour.

    Parameters
    ----------
    data : lmopt.report.data.NonlinearData
    designs : list of str, optional
        The designs drawn (default: the baseline and the best under each model).
    axes : two or more Axes, optional
    """
    if designs is None:
        best = [data.ranking.get("best_linear"), data.ranking.get("best_nonlinear")]
        designs = list(dict.fromkeys(["baseline", *[b for b in best if b]]))
        designs = [d for d in designs if d in data.designs]
    forces = data.step_forces[designs[0]]
    k = max(len(forces), 1)
    if axes is None:
        axes = new_axes(k, sharex=True, figsize=(FIGSIZE[0], 2.6 * k + 0.6), left=0.13)
    axes = np.atleast_1d(np.asarray(axes, dtype=object))
    for j, ax in enumerate(axes[:k]):
        for d in designs:
            color = "0.35" if d == "baseline" else f"C{data.designs.index(d) % 10}"
            t = data.step_time[d]
            ax.plot(t, 1e3 * data.step_linear[d][j], "--", color=color, lw=1.3,
                    label=f"{d}, linear")  # fmt: skip
            ax.plot(t, 1e3 * data.step_nonlinear[d][j], "-", color=color, lw=1.3,
                    label=f"{d}, nonlinear")  # fmt: skip
        ax.axvspan(0.0, 1.0, color="C1", alpha=0.10, lw=0)
        ax.axvspan(5.0, 6.0, color="C0", alpha=0.10, lw=0)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.text(0.99, 0.95, f"{forces[j] / 1e3:g} kN", transform=ax.transAxes, ha="right",
                va="top", fontsize="small", fontweight="bold")  # fmt: skip
        ax.set_ylabel("carbody lateral [mm]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="lower right", fontsize="x-small", ncol=2)
    axes[0].set_title(
        f"Step test at {data.step_speed[designs[0]]:g} m/s: +F in 0-1 s, -F in 5-6 s (shaded)",
        fontsize="medium",
    )
    axes[k - 1].set_xlabel("time [s]")
    return axes[:k]
