"""``lmopt nonlinear``: check the best designs of a results file with the nonlinear contact."""

from __future__ import annotations

import hashlib
import json
import logging
import math
import shlex
import sys
from pathlib import Path

import click

from lmopt.cli.options import EXIT_FAILED, EXIT_HELP, handle_errors, json_option
from lmopt.errors import InputError
from lmopt.formatting import json_safe

log = logging.getLogger("lmopt.nonlinear")


def _find_config(results_path: Path, command_line: str, sha256: str) -> Path:
    """The configuration named on the results' command line whose text has ``sha256``."""
    try:
        words = shlex.split(command_line)
    except ValueError:
        words = command_line.split()
    for w in words:
        p = Path(w)
        if p.suffix in (".yaml", ".yml"):
            for cand in (p, results_path.parent / p):
                if cand.is_file():
                    text = cand.read_text(encoding="utf-8", errors="replace")
                    if hashlib.sha256(text.encode("utf-8")).hexdigest() == sha256:
                        return cand
    raise InputError(
        "cannot find the configuration the results were made with (its file named on the "
        f"results' command line, {command_line!r}, is missing or has changed); give it "
        "with --config",
        file=str(results_path),
        key="--config",
    )


def _fmt(v: float, spec: str = ".4g") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


@click.command(epilog=EXIT_HELP)
@click.argument("results", type=click.Path(path_type=Path))
@click.option(
    "--config",
    "-c",
    "config_path",
    type=click.Path(path_type=Path),
    default=None,
    help="The configuration (default: the one named on the results' command line, if "
    "unchanged). Its 'nonlinear' section gives the contact.",
)
@click.option(
    "--top", "-k", type=click.IntRange(0, 100), default=None,
    help="How many of the best networks, besides the baseline [default: 3].",
)
@click.option("--network", "-n", default=None, help="Check only this network (and the baseline).")
@json_option
@click.option("--no-write", is_flag=True, help="Do not store /nonlinear in the results file.")
@handle_errors
def nonlinear(
    results: Path,
    config_path: Path | None,
    top: int | None,
    network: str | None,
    as_json: bool,
    no_write: bool,
) -> None:
    """Does the optimum survive the real contact? For the baseline and the best designs of
    RESULTS (written by `lmopt optimise`): comfort linear against nonlinear on one seeded
    track at each operating speed, whether the ranking holds, the linear and the nonlinear
    critical speed (with the limit-cycle amplitude against speed), and the seed paper's
    10 kN / 100 kN step test. Stored under /nonlinear of RESULTS.

    Exit status: 0 success; 1 a nonlinear simulation left the rail; 2 bad input.
    """
    from lmopt.config import load_config
    from lmopt.io import results as res
    from lmopt.io.nonlinear_results import write_nonlinear
    from lmopt.io.results_store import ResultsLock
    from lmopt.model.setup import prepare
    from lmopt.optimisation.nonlinear_check import check_designs, designs_from_results, ranking

    if top is not None and network is not None:
        raise InputError("give --top or --network, not both", key="--network")
    rf = res.read_results(results)
    if config_path is None:
        config_path = _find_config(results, rf.command_line, rf.config_sha256)
    config = load_config(config_path)
    if config.sha256 != rf.config_sha256:
        log.warning(
            "%s differs from the configuration the results were made with; the designs are "
            "checked on %s's model", config_path, config_path,
        )
    setup = prepare(config)
    if config.nonlinear is None:
        raise InputError(
            "the configuration has no 'nonlinear' section (contact rows, friction "
            "coefficient, flange); `lmopt example vehicle` writes one",
            file=str(config_path),
            key="nonlinear",
        )
    designs = designs_from_results(setup, rf, top=3 if top is None else top, network=network)
    checks = check_designs(setup, designs)
    rank = ranking(checks)
    nl = config.nonlinear
    if not no_write:
        settings = {
            "creep_law": nl.creep_law,
            "friction_coefficient": nl.friction_coefficient,
            "time_step_s": nl.time_step_s,
            "track_length_m": nl.track_length_m,
            "seed": -1 if nl.seed is None else nl.seed,
            "config_sha256": config.sha256,
        }
        with ResultsLock(results, shlex.join(sys.argv)):
            write_nonlinear(results, checks, rank, settings)
    records = [c.record() for c in checks]
    if as_json:
        click.echo(json.dumps(json_safe({"designs": records, "ranking": rank}), indent=2))
    else:
        unit = records[0]["comfort_unit"] if records else ""
        lines = [
            f"nonlinear check ({nl.creep_law}, mu {nl.friction_coefficient:g}, flange "
            f"clearance {nl.clearance_m * 1e3:g} mm, dt {nl.time_step_s * 1e3:g} ms)",
            f"{'design':<10} {'network':<8} {'V_crit lin':>10} {'V_crit nl':>10} "
            f"{'comfort lin':>12} {'comfort nl':>12} {'ratio':>7} {'freq.dom.':>10}  flange",
        ]
        for r in records:
            lines.append(
                f"{r['design']:<10} {r['network']:<8} "
                f"{_fmt(r['linear_critical_speed_m_s'], '.1f'):>10} "
                f"{_fmt(r['nonlinear_critical_speed_m_s'], '.1f'):>10} "
                f"{_fmt(r['linear_comfort']):>12} {_fmt(r['nonlinear_comfort']):>12} "
                f"{_fmt(r['comfort_ratio'], '.4f'):>7} {_fmt(r['frequency_domain_comfort']):>10}"
                f"  {'yes' if any(p['flange_contact'] for p in r['operating_points']) else 'no'}"
            )
        lines.append(f"(comfort in {unit}; critical speeds in m/s)")
        lines.append(
            f"ranking: linear {' < '.join(rank['linear_order'])}; nonlinear "
            f"{' < '.join(rank['nonlinear_order'])}; Spearman {_fmt(rank['rank_correlation'])}"
        )
        if rank["order_changes"]:
            lines.append("the nonlinear check changes the order of the designs")
        click.echo("\n".join(lines))
    if any(not math.isfinite(c.nonlinear_comfort) or c.critical.diverged for c in checks):
        sys.exit(EXIT_FAILED)
