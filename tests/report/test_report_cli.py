"""``lmopt report`` and ``lmopt plot`` as a user runs them, and without Matplotlib."""

from __future__ import annotations

import logging
import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import support

pytestmark = pytest.mark.slow  # the shared optimisation runs of tests/report/conftest.py

pytest.importorskip("matplotlib")

ROOT = Path(__file__).resolve().parents[2]
NO_MPL = "import sys; sys.modules['matplotlib'] = None; from lmopt.cli import main; main()"


def invoke(*args):
    """Run ``lmopt ARGS...`` in-process; the command's stderr log handler is removed after it
    (it would otherwise outlive the command and write later library logs to stderr)."""
    try:
        return support.invoke(*args)
    finally:
        logger = logging.getLogger("lmopt")
        for h in [h for h in logger.handlers if getattr(h, "_lmopt_cli", False)]:
            logger.removeHandler(h)
        logger.setLevel(logging.NOTSET)


def test_report_holds_every_figure_the_data_supports(report_html, results):
    text = report_html.read_text()
    kinds = re.findall(r'<figure class="lmopt-figure" data-kind="([a-z-]+)"', text)
    n_networks = sum(len(r.networks) for r in results.values())
    assert kinds.count("bode") == n_networks
    assert kinds.count("poles") == n_networks
    assert kinds.count("convergence") == n_networks
    assert kinds.count("spectrum") == 3
    assert kinds.count("convergence-all") == 3
    assert kinds.count("speed") == 1 and kinds.count("report-terms") == 1  # vehicle only
    # enum's swept network, and every vehicle network (optimisation.pareto_points)
    assert kinds.count("pareto") == 1 + len(results["vehicle"].networks)
    assert kinds.count("complexity") == 1  # enum only
    assert text.count("<svg") == len(kinds)
    # the ranking as compare prints it, one table per file
    assert text.count('<table class="ranking">') == 3
    # Y(s) of each network as a formula, and values at a bound flagged
    assert text.count('<span class="formula">') >= n_networks
    assert "at lower bound" in text


def test_report_is_self_contained(report_html):
    text = report_html.read_text()
    assert "<script" not in text
    assert not re.search(r'(src|href)\s*=\s*"(https?:)?//', text)
    urls = set(re.findall(r"https?://[^\s\"'<>)]+", text))
    assert urls <= {"http://www.w3.org/2000/svg", "http://www.w3.org/1999/xlink"}, urls


def test_report_shows_y_of_s_with_the_stored_coefficients(report_html, results):
    from lmopt.devices.polynomials import format_polynomial

    net = results["two_mass"].networks["L4"]
    with h5py.File(results["two_mass"].path) as f:
        num = f["networks/L4/admittance/num"][()]
    assert np.allclose(num, net.admittance_num)
    assert format_polynomial(num) in report_html.read_text()


@pytest.mark.parametrize("suffix", [".svg", ".png", ".pdf"])
def test_plot_writes_the_figure_in_the_format_of_the_suffix(runs, tmp_path, suffix):
    out = tmp_path / f"fig{suffix}"
    r = invoke("plot", "bode", runs["two_mass"], "--network", "L4", "-o", out)
    assert r.exit_code == 0, r.output
    head = out.read_bytes()[:400]
    magic = {".svg": b"<svg", ".png": b"\x89PNG", ".pdf": b"%PDF"}[suffix]
    assert magic in head


def test_plot_of_an_svg_holds_the_drawn_curves(runs, tmp_path):
    out = tmp_path / "spectrum.svg"
    assert invoke("plot", "spectrum", runs["vehicle"], "-o", out).exit_code == 0
    text = out.read_text()
    assert text.count("<path") > 20 and "cumulative RMS" in text


@pytest.mark.parametrize(
    "args, words",
    [
        (["plot", "bode", "{two_mass}", "--network", "L9", "-o", "{tmp}/a.svg"], ["L9", "L1"]),
        (["plot", "bode", "{two_mass}", "-o", "{tmp}/a.jpg"], [".svg", ".png", ".pdf"]),
        (["plot", "pareto", "{two_mass}", "-o", "{tmp}/a.svg"], ["Pareto", "--pareto"]),
        (["plot", "bode", "{tmp}/missing.h5", "-o", "{tmp}/a.svg"], ["missing.h5", "no such"]),
        (["report", "{two_mass}", "-o", "{tmp}/no/such/dir/r.html"], ["no folder"]),
    ],
)
def test_bad_input_is_one_paragraph_and_exit_2(runs, tmp_path, args, words):
    args = [a.format(two_mass=runs["two_mass"], tmp=tmp_path) for a in args]
    r = invoke(*args)
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output
    for w in words:
        assert w in r.output
    assert not list(tmp_path.glob("a.*"))


def _run_without_matplotlib(*args, cwd: Path):
    return subprocess.run(
        [sys.executable, "-c", NO_MPL, *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_without_matplotlib_report_and_plot_name_the_extra_and_compare_still_works(runs, tmp_path):
    for args in (
        ["report", runs["two_mass"], "-o", tmp_path / "r.html"],
        ["plot", "bode", runs["two_mass"], "-o", tmp_path / "b.svg"],
    ):
        p = _run_without_matplotlib(*args, cwd=tmp_path)
        assert p.returncode == 2, p.stderr
        assert "lmopt[plot]" in p.stderr and "Traceback" not in p.stderr
    assert not list(tmp_path.iterdir())
    p = _run_without_matplotlib("compare", runs["two_mass"], cwd=tmp_path)
    assert p.returncode == 0 and "L4" in p.stdout
    p = _run_without_matplotlib(
        "export", runs["two_mass"], "L4", "-o", tmp_path / "L4.json", cwd=tmp_path
    )
    assert p.returncode == 0, p.stderr


@pytest.mark.slow
def test_report_leads_with_the_recommendation_the_flags_advice_and_the_ceiling(runs, tmp_path):
    """Issue 23.2: the answer first, the flags' advice text, the ceiling when stored, and a
    ranking table without the per-output curving columns (it fits the page)."""
    import html
    import json
    import shutil

    from lmopt.io.ceiling_results import CeilingRecord, write_ceiling
    from lmopt.io.results import read_results
    from lmopt.report.html import build_report

    path = tmp_path / "two_mass.h5"
    shutil.copy(runs["two_mass"], path)
    answer = json.loads(invoke("compare", path, "--format", "json").stdout)
    rec = answer["recommendations"][0]
    ceiling = 0.9 * rec["cost"]  # a ceiling 10 % below the recommendation
    write_ceiling(
        path,
        CeilingRecord(
            degree=1, total_degree=2, family="n1", cost=ceiling, cost_name="h2(x1)",
            cost_unit="m", feasible=True, k_y=2.55e5, k_y_fixed=True, passive=True,
            certificate="kyp", passivity_reason="", n_evaluations=10, wall_s=1.0,
            num=np.array([1.0, 2.0]), den=np.array([1.0, 0.0]), expression="k || c",
            element_names=["k", "c"], element_types=["spring", "damper"],
            element_values=np.array([2.55e5, 1.0e3]), realisation_error=0.0,
        ),
    )  # fmt: skip
    page = html.unescape(build_report([read_results(path), read_results(runs["vehicle"])]))
    first = rec["text"].splitlines()[0]
    assert page.index(first) < page.index('<table class="ranking">')
    for net in answer["networks"]:
        for flag in net["flags"]:
            assert flag["message"] in page  # the advice, not only the flag's name
    gap = 100 * (rec["cost"] - ceiling) / rec["cost"]
    assert re.search(rf"<td class='num'>1</td><td class='num'>{ceiling:.4g} m</td>"
                     rf"<td class='num'>{gap:.4g}</td>", page)  # fmt: skip
    assert "the ceiling (any passive device up to order 1) would add 10 %" in page
    vehicle = page[page.index("vehicle_primary.h5 (6 networks") :]
    table = vehicle[: vehicle.index("</table>")]
    assert "curve aoa1" not in table and "T-gamma curve [N]" in table


def test_a_long_list_of_flags_starts_folded(runs, monkeypatch):
    """The flags' list is open up to FLAGS_SHOWN_OPEN entries and folded beyond (a run of a
    hundred networks has hundreds of flags, which would bury the figures)."""
    from lmopt.io.results import read_results
    from lmopt.optimisation.ranking import rank_records
    from lmopt.report import html as report_html

    loaded = [read_results(runs["two_mass"])]
    n = sum(len(r["flags"]) for r in rank_records(loaded))
    assert n > 1
    monkeypatch.setattr(report_html, "FLAGS_SHOWN_OPEN", n)
    assert "<details class='flags' open>" in report_html._ranking_table(loaded)
    monkeypatch.setattr(report_html, "FLAGS_SHOWN_OPEN", n - 1)
    table = report_html._ranking_table(loaded)
    assert "<details class='flags'>" in table and "<details class='flags' open>" not in table
