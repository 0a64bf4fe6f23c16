"""``lmopt report``: one self-contained HTML page of every figure the results support.

The page needs no network access: the figures are inline SVG (Matplotlib, text
kept as text), the style sheet is inline and there is no script. For each
results file it shows

* the recommendation (:mod:`lmopt.optimisation.recommendation`), the ranking table
  as ``lmopt compare`` prints it (columns chosen to fit the page, long cells
  wrapped), the flags with their advice, and the ceiling when the file stores it;
* the PSD of the cost's output and its cumulative RMS, baseline against the
  best networks (when the file stores ``spectrum/``);
* the convergence of every network; the critical-speed sweep, reported terms
  (e.g. T-gamma) and the cost against complexity of enumerated networks, when
  present;
* the nonlinear check when the file stores it (``lmopt nonlinear``): the linear
  against nonlinear table, the bifurcation diagram and the step test;
* per network: element values with units and bounds (values at a bound are
  flagged), ``Y(s)`` as a formula, the Bode plot of ``Y(j w)`` against the
  baseline, its convergence, its pole map and its Pareto front (when stored).

Several files are shown side by side (one column each on a wide screen).
Every figure is a ``<figure class="lmopt-figure" data-kind=... data-network=...>``
holding one ``<svg>``.
"""

from __future__ import annotations

import datetime
import html
import os
from collections.abc import Callable
from typing import Any

import numpy as np

from lmopt._version import __version__
from lmopt.report import data as rd
from lmopt.report import figures as rf
from lmopt.report.group_data import group_admittance_list, group_bode_data, is_grouped_result

__all__ = ["build_report", "write_report"]

_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;margin:1.5em;color:#222;
 max-width:2600px}
h1{font-size:1.5em;margin-bottom:.2em} h2{font-size:1.25em;border-bottom:2px solid #ccd;
 padding-bottom:.2em;margin-top:1.4em} h3{font-size:1.1em;margin:1.2em 0 .4em}
.meta{color:#555;font-size:.9em}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}
th,td{border:1px solid #ccd;padding:.25em .5em;vertical-align:top}
th{background:#eef} td.num{text-align:right;font-variant-numeric:tabular-nums}
.files{display:grid;grid-template-columns:repeat(auto-fit,minmax(640px,1fr));gap:2em}
.lmopt-figure{margin:.6em 0;max-width:100%} .lmopt-figure svg{max-width:100%;height:auto}
figcaption{font-size:.85em;color:#444;margin-top:.2em}
.formula{display:inline-flex;flex-direction:column;text-align:center;vertical-align:middle;
 font-family:'DejaVu Serif',Georgia,serif;margin-left:.4em}
.formula .num{border-bottom:1px solid #222;padding:0 .3em} .formula .den{padding:0 .3em}
.flag{color:#a40;font-weight:600} .network{border-left:3px solid #ccd;padding-left:1em}
.note{color:#555;font-size:.85em}
table.ranking{max-width:100%} table.ranking th{overflow-wrap:break-word;font-size:.95em}
table.ranking td.num,table.ranking .v{white-space:nowrap}
.recommendation{background:#f3f8f0;border-left:4px solid #4a7;padding:.3em .8em;margin:.5em 0}
.recommendation ul,.flags ul{margin:.2em 0;font-size:.9em} details.flags{font-size:.9em}
"""


FLAGS_SHOWN_OPEN = 30
"""Up to this many flags the report lists them open; a longer list starts folded."""


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _num(x: Any) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return _e(x)
    return "-" if not np.isfinite(v) else f"{v:.4g}"


def _figure(draw: Callable[[], Any], kind: str, caption: str, network: str = "") -> str:
    """Draw one figure and wrap its SVG; a figure that fails to draw becomes a note."""
    handle = draw()
    first = np.asarray(handle, dtype=object).ravel()[0]
    fig = first.figure
    svg = rf.svg_text(fig)
    attrs = f'class="lmopt-figure" data-kind="{_e(kind)}"'
    if network:
        attrs += f' data-network="{_e(network)}"'
    return f"<figure {attrs}>{svg}<figcaption>{_e(caption)}</figcaption></figure>"


_DROPPED = ("curving:", "expression", "baseline_critical_speed")
"""Columns of ``compare`` the page leaves out of its ranking table so that it fits: the
per-output curving quantities (the T-gamma in curves stays), the expression (in each
network's section) and the baseline's critical speed (in the recommendation)."""


def _ranking_table(results_list: list[Any]) -> str:
    """Per file: the recommendation, the ranking (columns chosen to fit the page, long
    cells wrapped), the flags' advice and the ceiling when stored."""
    from lmopt.optimisation.ranking import rank_records
    from lmopt.optimisation.ranking_format import (
        _columns,
        _group_title,
        _groups,
        available_columns,
    )
    from lmopt.optimisation.recommendation import recommendations

    records = rank_records(results_list)
    recs = {r.file: r for r in recommendations(results_list, records)}
    by_path = {str(r.path): r for r in results_list}
    blocks = []
    for file, group in _groups(records):
        keys = [k for k in available_columns(group) if not k.startswith(_DROPPED)]
        columns = list(_columns(group, keys))
        rows = ["<tr>" + "".join(f"<th>{_header(h)}</th>" for h, _, _ in columns) + "</tr>"]
        for r in group:
            cells = "".join(
                f'<td class="num">{_e(cell(r))}</td>'
                if right
                else "<td>"
                + "<br>".join(f'<span class="v">{_e(x)}</span>' for x in cell(r).split(", "))
                + "</td>"
                for _, right, cell in columns
            )
            rows.append(f"<tr>{cells}</tr>")
        title = _e(_group_title(file, group))
        parts = [f'<p class="meta">{title}</p>']
        if file in recs:
            parts.append(_recommendation(recs[file]))
        parts.append(f'<table class="ranking">{"".join(rows)}</table>')
        notes = [(r["network"], f["flag"], f["message"]) for r in group for f in r["flags"]]
        if notes:
            items = "".join(
                f"<li><b>{_e(n)}</b> <span class='flag'>{_e(k)}</span>: {_e(m)}</li>"
                for n, k, m in notes
            )
            shown = " open" if len(notes) <= FLAGS_SHOWN_OPEN else ""  # a long list folds
            parts.append(
                f"<details class='flags'{shown}><summary>flags and their advice "
                f"({len(notes)})</summary><ul>{items}</ul></details>"
            )
        if file in by_path:
            parts.append(_ceiling_table(by_path[file], recs.get(file)))
        blocks.append("\n".join(p for p in parts if p))
    return "\n".join(blocks)


def _header(text: str) -> str:
    """A column header that may wrap after ``(``, ``,`` and ``_`` (long term labels)."""
    out = _e(text)
    for ch in ("(", ",", "_"):
        out = out.replace(ch, ch + "<wbr>")
    return out


def _recommendation(rec: Any) -> str:
    """The recommendation as ``compare`` leads with it: the line, then its details."""
    first, *rest = rec.text().splitlines()
    items = "".join(f"<li>{_e(x.strip())}</li>" for x in rest)
    return f'<div class="recommendation"><p><b>{_e(first)}</b></p><ul>{items}</ul></div>'


def _ceiling_table(results: Any, rec: Any) -> str:
    """The ceiling (``lmopt ceiling``) of each order when the file stores it, else ""; with
    device groups, one table per group, headed by the design the other groups are held at."""
    from lmopt.io.ceiling_results import read_ceilings, read_group_ceilings

    try:
        ceilings = read_ceilings(results.path)
        groups = read_group_ceilings(results.path)
    except Exception:  # an unreadable ceiling group: the rest of the page stands
        return ""
    if groups:
        out = []
        for g, recs in groups.items():
            last = recs[max(recs)]
            held = ", ".join(f"{k} = {v:.4g}" for k, v in last.held_values.items())
            out.append(
                f"<p class='meta'>The ceiling of group <code>{_e(g)}</code>: the best cost any "
                "passive device of each order on its devices reaches, the other groups held at "
                f"<code>{_e(last.held_design)}</code>'s optimum ({_e(last.held_basis)}: "
                f"{_e(held)}).</p>" + _orders_table(recs, rec)
            )
        return "\n".join(out)
    if not ceilings:
        return ""
    return (
        "<p class='meta'>The ceiling: the best cost any passive device of each order reaches "
        "(<code>lmopt ceiling</code>).</p>" + _orders_table(ceilings, rec)
    )


def _orders_table(ceilings: dict, rec: Any) -> str:
    """The stored ceilings by order, against the recommendation's cost."""
    rows = [
        "<tr><th>order</th><th>cost</th><th>below the recommendation [%]</th>"
        "<th>feasible</th><th>passive</th><th>realised as</th></tr>"
    ]
    for d in sorted(ceilings):
        c = ceilings[d]
        gap = 100.0 * (rec.cost - c.cost) / abs(rec.cost) if rec is not None else float("nan")
        rows.append(
            f"<tr><td class='num'>{d}</td><td class='num'>{_num(c.cost)} {_e(c.cost_unit)}</td>"
            f"<td class='num'>{_num(gap)}</td><td>{'yes' if c.feasible else 'no'}</td>"
            f"<td>{'yes' if c.passive else 'no'}</td><td><code>{_e(c.expression)}</code></td></tr>"
        )
    return f"<table class='ceiling'>{''.join(rows)}</table>"


def _nonlinear_table(nl: rd.NonlinearData) -> str:
    """Linear against nonlinear, one row per design, as ``lmopt nonlinear`` prints it."""
    u = _e(nl.comfort_unit)
    rows = [
        "<tr><th>design</th><th>network</th><th>critical speed, linear [m/s]</th>"
        "<th>critical speed, nonlinear [m/s]</th>"
        f"<th>comfort, linear [{u}]</th><th>comfort, nonlinear [{u}]</th>"
        f"<th>nonlinear / linear</th><th>comfort, frequency domain [{u}]</th>"
        "<th>flange contact on the track</th></tr>"
    ]
    for r in nl.table:
        rows.append(
            f"<tr><td>{_e(r['design'])}</td><td>{_e(r['network'])}</td>"
            + "".join(
                f"<td class='num'>{_num(r[k])}</td>"
                for k in (
                    "linear_critical_speed_m_s",
                    "nonlinear_critical_speed_m_s",
                    "linear_comfort",
                    "nonlinear_comfort",
                    "comfort_ratio",
                    "frequency_domain_comfort",
                )
            )
            + f"<td>{'yes' if r['flange_contact'] else 'no'}</td></tr>"
        )
    return f"<table class='nonlinear'>{''.join(rows)}</table>"


def _nonlinear_section(results: Any) -> str:
    """The nonlinear check (``lmopt nonlinear``) when the file stores it, else ""."""
    nl = rd.nonlinear_data(results)
    if nl is None:
        return ""
    s = nl.settings
    rank = nl.ranking
    rho = rank.get("rank_correlation")
    order = (
        f"Linear order {' &lt; '.join(_e(x) for x in rank.get('linear_order', []))}; "
        f"nonlinear order {' &lt; '.join(_e(x) for x in rank.get('nonlinear_order', []))}; "
        f"Spearman {_num(rho)}"
        + (" (the nonlinear check changes the order)." if rank.get("order_changes") else ".")
    )
    clearance = (
        f", flange clearance {1e3 * nl.flange_clearance_m:g} mm"
        if np.isfinite(nl.flange_clearance_m)
        else ""
    )
    return "\n".join(
        [
            "<h3>Nonlinear check</h3>",
            f"<p class='meta'>The best designs with saturating creep forces "
            f"({_e(s.get('creep_law', ''))}, friction coefficient "
            f"{_num(s.get('friction_coefficient'))}{clearance}, time step "
            f"{_num(1e3 * float(s.get('time_step_s', np.nan)))} ms): comfort on one seeded "
            f"track of {_num(s.get('track_length_m'))} m, linear and nonlinear contact "
            "from the same track (<code>lmopt nonlinear</code>).</p>",
            _nonlinear_table(nl),
            f"<p class='meta'>{order}</p>",
            _figure(
                lambda: rf.bifurcation_plot(nl),
                "bifurcation",
                "Limit-cycle amplitude of the leading wheelset against speed with the "
                "nonlinear contact, stepping down in speed from above the linear critical "
                "speed, each step from the last state: filled markers sustained, an open "
                "marker where the cycle died out, a diamond at the nonlinear critical speed; "
                "dotted lines mark each design's linear critical speed (eigenvalues). Only "
                "the large-amplitude branch is traced.",
            ),
            _figure(
                lambda: rf.step_test_plot(nl),
                "step-test",
                "The seed paper's step test: a lateral force on the leading wheelset for "
                "the first second and the opposite force for the sixth; carbody lateral "
                "displacement with the linear contact (dashed) and the nonlinear one (solid).",
            ),
        ]
    )


def _formula(adm) -> str:
    num, den = rd.admittance_text(adm)
    return (
        f'Y(s) = <span class="formula"><span class="num">{_e(num)}</span>'
        f'<span class="den">{_e(den)}</span></span> Ns/m'
    )


def _at_bound(value: float, lo: float, hi: float) -> str:
    if not (lo > 0 and hi > 0 and value > 0):
        return ""
    tol = 0.01 * np.log10(hi / lo)  # within 1 % of the log range
    if np.log10(value / lo) <= tol:
        return "at lower bound"
    if np.log10(hi / value) <= tol:
        return "at upper bound"
    return ""


def _elements_table(net: Any) -> str:
    free = net.extra.get("free")
    rows = ["<tr><th>element</th><th>value</th><th>unit</th><th>bounds</th><th></th></tr>"]
    for i, (name, unit, v, lo, hi) in enumerate(
        zip(net.element_names, net.units, net.best_values, net.lower, net.upper, strict=True)
    ):
        fixed = free is not None and i < len(free) and not bool(free[i])
        note = "fixed" if fixed else _at_bound(float(v), float(lo), float(hi))
        rows.append(
            f"<tr><td>{_e(name)}</td><td class='num'>{_num(v)}</td><td>{_e(unit)}</td>"
            f"<td class='num'>{_num(lo)} – {_num(hi)}</td>"
            f"<td class='{'flag' if 'bound' in note else ''}'>{_e(note)}</td></tr>"
        )
    return f'<table class="elements">{"".join(rows)}</table>'


def _group_admittances(net: Any, name: str) -> list[str]:
    """Each group's formula (optimum, baseline) and Bode plot of a grouped design."""
    out = []
    for (g, nw, opt, base), bode in zip(
        group_admittance_list(net), group_bode_data(net), strict=True
    ):
        out.append(f"<p>group {_e(g)} ({_e(nw)}): {_formula(opt)}</p>")
        out.append(f'<p class="note">baseline {_e(bode.baseline_network)}: {_formula(base)}</p>')
        out.append(
            _figure(
                lambda bode=bode: rf.bode_plot(bode),
                "bode",
                f"Bode plot of group {g}'s admittance in {name} at its optimum against the "
                "baseline.",
                name,
            )
        )
    return out


def _network_section(results: Any, name: str) -> str:
    net = results.networks[name]
    parts = [f'<div class="network" id="{_e(_anchor(results, name))}">']
    parts.append(f"<h3>{_e(name)}: <code>{_e(net.expression)}</code></h3>")
    parts.append(
        f'<p class="meta">status {_e(net.status)} ({_e(net.message)}); cost '
        f"{_num(net.best_cost)} {_e(net.cost_unit)}, baseline {_num(net.baseline_cost)} "
        f"({_e(net.baseline_network)}), improvement {_num(net.improvement_pct)} %; "
        f"{net.n_evaluations} evaluations</p>"
    )
    parts.append(_elements_table(net))
    if is_grouped_result(net):  # several device groups: each group's Y_g(s) and Bode plot
        parts.extend(_group_admittances(net, name))
    else:
        parts.append(f"<p>{_formula(rd.admittance_of(net))}</p>")
        base = rd.baseline_admittance_of(net, results)
        if base is not None:
            parts.append(
                f'<p class="note">baseline {_e(net.baseline_network)}: {_formula(base)}</p>'
            )
        bode = rd.bode_data(net, results)
        parts.append(
            _figure(
                lambda: rf.bode_plot(bode),
                "bode",
                f"Bode plot of the admittance of {name} at its optimum against the baseline.",
                name,
            )
        )
    conv = rd.convergence_data(net)
    if conv.evaluation.size:
        parts.append(
            _figure(
                lambda: rf.convergence_plot(conv),
                "convergence",
                f"{name}: cost of every feasible evaluation and the best so far, per stage.",
                name,
            )
        )
    poles = rd.pole_data(net)
    if poles is not None:
        note = net.extra.get("poles_note")
        what = (
            f"Poles of the whole system with {name} at its optimum (first operating point); "
            if note is None
            else f"Poles with {name} at its optimum: {np.asarray(note).reshape(-1)[0]!s}; "
        )
        parts.append(
            _figure(
                lambda: rf.pole_map(poles),
                "poles",
                what + "the least damped pole is circled.",
                name,
            )
        )
    pareto = rd.pareto_data(net)
    if pareto is not None:
        parts.append(
            _figure(
                lambda: rf.pareto_plot(pareto),
                "pareto",
                f"Pareto front of {name} between the two cost terms.",
                name,
            )
        )
    parts.append("</div>")
    return "\n".join(parts)


def _anchor(results: Any, name: str) -> str:
    return f"{os.path.basename(str(results.path))}-{name}".replace(" ", "_")


def _file_section(results: Any, *, n_best: int) -> str:
    names = rd.ranked_names(results)
    label = os.path.basename(str(results.path))
    parts = [f'<section class="results-file" data-file="{_e(label)}">', f"<h2>{_e(label)}</h2>"]
    parts.append(
        f'<p class="meta">{_e(results.path)}; written {_e(results.created_utc)} by lmopt '
        f"{_e(results.lmopt_version)}; seed {results.seed}; {len(names)} networks"
        + (f"; incomplete: {_e(', '.join(results.incomplete))}" if results.incomplete else "")
        + "</p>"
    )
    spec = rd.spectrum_data(results, n_best=n_best)
    if spec is not None:
        parts.append(
            _figure(
                lambda: rf.spectrum_plot(spec),
                "spectrum",
                "PSD of the cost's output (input spectrum and weighting included) and its "
                "cumulative RMS: baseline against the best networks."
                + (
                    " The cost has several terms: this is its first term only."
                    if " + " in next(iter(results.networks.values())).cost_name
                    else ""
                ),
            )
        )
    else:
        parts.append('<p class="note">No output spectrum stored for this cost.</p>')
    convs = [rd.convergence_data(results.networks[n]) for n in names]
    convs = [c for c in convs if c.evaluation.size]
    if convs:
        parts.append(
            _figure(
                lambda: rf.convergence_plot(convs),
                "convergence-all",
                "Best feasible cost against evaluation for every network.",
            )
        )
    speed = rd.speed_data(results, names[:n_best])
    if speed is not None:
        parts.append(
            _figure(
                lambda: rf.speed_plot(speed),
                "speed",
                "The largest real part of the vehicle's poles across speed, on the "
                "speed-parametric model fitted to the exports (the device's own modes, poles "
                "of Y(s), left out); circles mark the exports, diamonds the critical speed "
                "found by bisection where the curve crosses 0."
                if speed.curve_speed_m_s is not None
                else "Largest real part of the poles at each exported speed (the exports are "
                "not speed-parametric: no curve between them).",
            )
        )
    terms = rd.report_terms_data(results, names[:n_best])
    if terms is not None:
        parts.append(
            _figure(
                lambda: rf.report_terms_plot(terms),
                "report-terms",
                "Reported quantities (not optimised), each optimum against the baseline.",
            )
        )
    parts.append(_nonlinear_section(results))
    comp = rd.complexity_data(results)
    if comp is not None:
        parts.append(
            _figure(
                lambda: rf.complexity_plot(comp),
                "complexity",
                "Best cost against number of elements of the enumerated networks.",
            )
        )
    for name in names:
        parts.append(_network_section(results, name))
    parts.append("</section>")
    return "\n".join(parts)


def build_report(results_list: list[Any], *, n_best: int = 3) -> str:
    """The HTML page for one or more results files.

    Parameters
    ----------
    results_list : list of lmopt.results.ResultsFile
        The files, in the order shown.
    n_best : int
        How many of the best networks the spectrum and speed figures compare
        with the baseline.

    Returns
    -------
    str
        A complete HTML document.

    Raises
    ------
    lmopt.errors.InputError
        Matplotlib (the ``plot`` extra) is not installed.
    """
    rf.require_matplotlib()
    files = ", ".join(os.path.basename(str(r.path)) for r in results_list)
    now = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    body = [
        "<h1>lmopt report</h1>",
        f'<p class="meta">{_e(files)}; made {_e(now)} by lmopt {_e(__version__)}</p>',
        "<h2>Ranking</h2>",
        _ranking_table(results_list),
        '<div class="files">',
        *(_file_section(r, n_best=n_best) for r in results_list),
        "</div>",
    ]
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>lmopt report: {_e(files)}</title>"
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<style>{_CSS}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n"
    )


def write_report(results_list: list[Any], path: str | os.PathLike[str], **kw: Any) -> None:
    """Write :func:`build_report` to ``path`` (through a temporary file and a rename)."""
    text = build_report(results_list, **kw)
    path = os.fspath(path)
    from lmopt.io.safe_files import safe_temporary

    with safe_temporary(path) as (tmp, fd):  # a random name, never through a link
        with os.fdopen(os.dup(fd), "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
