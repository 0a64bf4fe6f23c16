"""A nonlinear run: the check of a results file's best designs, stored under ``/nonlinear``.

:func:`run_nonlinear_check` is what ``lmopt nonlinear`` calls: it finds the configuration
the results were made with, checks the baseline and the best designs with the nonlinear
contact of its ``nonlinear:`` section (:mod:`lmopt.optimisation.nonlinear_check`), and
writes the group ``/nonlinear`` of the results file (:mod:`lmopt.io.nonlinear_results`)
under the file's lock. :func:`format_nonlinear` is the table the command prints.
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
import shlex
import sys
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lmopt.config import Config, load_config
from lmopt.errors import InputError
from lmopt.io import results as res
from lmopt.io.nonlinear_results import write_nonlinear
from lmopt.io.results_lock import ResultsLock
from lmopt.model.setup import prepare
from lmopt.optimisation.nonlinear_check import (
    DesignCheck,
    check_designs,
    designs_from_results,
    ranking,
)

__all__ = ["NonlinearRun", "find_config", "format_nonlinear", "run_nonlinear_check"]

log = logging.getLogger("lmopt.nonlinear")


@dataclass
class NonlinearRun:
    """What :func:`run_nonlinear_check` did.

    Attributes
    ----------
    results_file: the results file checked.
    config: the configuration the designs were checked on.
    checks: one check per design, the baseline first.
    ranking: the designs' order under both models (:func:`~lmopt.optimisation.
        nonlinear_check.ranking`).
    settings: the attributes stored on ``/nonlinear`` (creep law, friction coefficient,
        time step, track length, seed, flange clearance, the configuration's SHA-256).
    written: whether ``/nonlinear`` was written.
    """

    results_file: Path
    config: Config
    checks: list[DesignCheck]
    ranking: dict[str, Any]
    settings: dict[str, Any]
    written: bool

    @property
    def records(self) -> list[dict[str, Any]]:
        """One record per design: what ``lmopt nonlinear --json`` prints under ``designs``."""
        return [c.record() for c in self.checks]

    @property
    def ok(self) -> bool:
        """No nonlinear simulation left the rail (exit status 0 of the command)."""
        return all(
            math.isfinite(c.nonlinear_comfort) and not c.critical.diverged for c in self.checks
        )

    def to_dict(self) -> dict[str, Any]:
        """``{"designs": records, "ranking": ranking}``: the command's JSON."""
        return {"designs": self.records, "ranking": self.ranking}


def find_config(results_path: Path, command_line: str, sha256: str) -> Path:
    """The configuration named on the results' command line whose text has ``sha256``.

    Each ``.yaml``/``.yml`` word of ``command_line`` is tried as given and relative to the
    results file's folder.

    Raises
    ------
    InputError
        When none is found unchanged (naming ``--config``).
    """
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


def run_nonlinear_check(
    results_path: str | os.PathLike[str],
    config_path: str | os.PathLike[str] | None = None,
    *,
    top: int | None = None,
    network: str | None = None,
    write: bool = True,
) -> NonlinearRun:
    """Check the baseline and the best designs of a results file with the nonlinear contact.

    What ``lmopt nonlinear`` does, option for option.

    Parameters
    ----------
    results_path:
        A results file written by :func:`lmopt.optimise`.
    config_path:
        The configuration (its ``nonlinear:`` section gives the contact); ``None``: the
        one named on the results' command line, if its text is unchanged.
    top:
        How many of the best networks (lowest cost, complete) besides the baseline;
        ``None``: 3, or none beside ``network``. The recommended network (``lmopt
        compare``'s ``recommended:``, e.g. a simpler one the best reduce to) is checked
        too.
    network:
        Check only this network and the baseline (not with ``top``).
    write:
        Store the checks as ``/nonlinear`` of the results file (replacing an earlier
        one). The file's lock is held for the whole run.

    Returns
    -------
    NonlinearRun

    Raises
    ------
    InputError
        A missing or damaged results file, no configuration found, no ``nonlinear:``
        section, an unknown network, or both ``top`` and ``network``.
    """
    results_path = Path(results_path)
    if network is not None and top is not None:
        raise InputError("give --top or --network, not both", key="--network")
    rf = res.read_results(results_path)
    if config_path is None:
        config_path = find_config(results_path, rf.command_line, rf.config_sha256)
    config = load_config(config_path)
    if config.sha256 != rf.config_sha256:
        log.warning(
            "%s differs from the configuration the results were made with; the designs are "
            "checked on %s's model",
            config_path,
            config_path,
        )
    nl = config.nonlinear
    if nl is None:
        raise InputError(
            "the configuration has no 'nonlinear' section (contact rows, friction "
            "coefficient, flange); `lmopt example vehicle` writes one",
            file=str(config_path),
            key="nonlinear",
        )
    settings = {
        "creep_law": nl.creep_law,
        "friction_coefficient": nl.friction_coefficient,
        "time_step_s": nl.time_step_s,
        "track_length_m": nl.track_length_m,
        "seed": -1 if nl.seed is None else nl.seed,
        "flange_clearance_m": nl.clearance_m,
        "config_sha256": config.sha256,
    }
    lock = ResultsLock(results_path, shlex.join(sys.argv)) if write else nullcontext()
    with lock:
        if write:  # read again under the lock: what is checked is what the group joins
            rf = res.read_results(results_path)
        setup = prepare(config)
        recommended = [] if network is not None else _recommended(rf)
        designs = designs_from_results(
            setup, rf, top=3 if top is None else top, network=network, include=recommended
        )
        checks = check_designs(setup, designs)
        rank = ranking(checks)
        if write:
            write_nonlinear(results_path, checks, rank, settings)
    return NonlinearRun(results_path, config, checks, rank, settings, write)


def _recommended(rf: res.ResultsFile) -> list[str]:
    """The network the recommendation of ``lmopt compare`` comes from (none if unranked)."""
    from lmopt.optimisation.ranking import rank_records
    from lmopt.optimisation.recommendation import recommend

    rec = recommend(rank_records([rf]), rf.config_text)
    return [] if rec is None else [rec.network]


def _fmt(v: float | None, spec: str = ".4g") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def format_nonlinear(run: NonlinearRun) -> str:
    """The table ``lmopt nonlinear`` prints: one row per design, then the ranking."""
    nl = run.config.nonlinear
    records = run.records
    rank = run.ranking
    unit = records[0]["comfort_unit"] if records else ""
    # the columns as wide as their longest entry (grouped designs have long names)
    wd = max([10, *(len(str(r["design"])) for r in records)])
    wn = max([8, *(len(str(r["network"])) for r in records)])
    lines = [
        f"nonlinear check ({nl.creep_law}, mu {nl.friction_coefficient:g}, flange "
        f"clearance {nl.clearance_m * 1e3:g} mm, dt {nl.time_step_s * 1e3:g} ms)",
        f"{'design':<{wd}} {'network':<{wn}} {'V_crit lin':>10} {'V_crit nl':>10} "
        f"{'comfort lin':>12} {'comfort nl':>12} {'ratio':>7} {'freq.dom.':>10}  flange on track",
    ]
    for r in records:
        flange = any(p["flange_contact"] for p in r["operating_points"])
        lines.append(
            f"{r['design']:<{wd}} {r['network']:<{wn}} "
            f"{_fmt(r['linear_critical_speed_m_s'], '.1f'):>10} "
            f"{_fmt(r['nonlinear_critical_speed_m_s'], '.1f'):>10} "
            f"{_fmt(r['linear_comfort']):>12} {_fmt(r['nonlinear_comfort']):>12} "
            f"{_fmt(r['comfort_ratio'], '.4f'):>7} {_fmt(r['frequency_domain_comfort']):>10}"
            f"  {'yes' if flange else 'no'}"
        )
    lines.append(
        f"(comfort in {unit} on the seeded track; critical speeds in m/s; flange on track: the "
        "wheelset passed the flange clearance there)"
    )
    lines.append(
        f"ranking: linear {' < '.join(rank['linear_order'])}; nonlinear "
        f"{' < '.join(rank['nonlinear_order'])}; Spearman {_fmt(rank['rank_correlation'])}"
    )
    if rank["order_changes"]:
        lines.append("the nonlinear check changes the order of the designs")
    return "\n".join(lines) + "\n"
