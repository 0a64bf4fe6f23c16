"""``lmopt optimise``: optimise every network of each config into one results file."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import click

from lmopt.cli.options import (
    EXIT_FAILED,
    EXIT_HELP,
    handle_errors,
    json_option,
    output_dir_option,
    overwrite_option,
    quick_option,
)
from lmopt.config.limits import MAX_JOBS, MAX_PARETO
from lmopt.errors import InputError
from lmopt.formatting import json_safe
from lmopt.io.output_folder import write_failure


@click.command(epilog=EXIT_HELP)
@click.argument("configs", nargs=-1, required=True, type=click.Path(path_type=Path))
@output_dir_option
@click.option(
    "--jobs",
    "-j",
    type=click.IntRange(min=1, max=MAX_JOBS),
    default=None,
    help=f"Networks optimised in parallel processes, at most {MAX_JOBS} [default: the CPU count].",
)
@click.option(
    "--dask-local",
    type=click.IntRange(min=1),
    default=None,
    metavar="N",
    help="Run the searches on a Dask LocalCluster of N worker processes started for this run "
    "(needs the extra: pip install 'lmopt[dask]').",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="Run the searches on the running Dask cluster at ADDRESS, e.g. tcp://host:8786 "
    "(needs the extra: pip install 'lmopt[dask]').",
)
@quick_option
@click.option("--resume", is_flag=True, help="Skip networks already complete in the results file.")
@overwrite_option
@json_option
@click.option(
    "--pareto",
    type=click.IntRange(min=2, max=MAX_PARETO),
    default=None,
    help=f"Also sweep N weights (2 to {MAX_PARETO}) between the config's two cost terms "
    "(e.g. comfort and wear) for one network; the front is stored with its results.",
)
@click.option(
    "--pareto-network",
    default=None,
    help="The network swept by --pareto [default: the first network of each config].",
)
@handle_errors
def optimise(
    configs: tuple[Path, ...],
    output_dir: Path,
    jobs: int | None,
    quick: bool,
    resume: bool,
    overwrite: bool,
    as_json: bool,
    pareto: int | None,
    pareto_network: str | None,
    dask_local: int | None,
    scheduler: str | None,
) -> None:
    """Optimise every network of each CONFIG and write one HDF5 results file per config.

    Exit status: 0 when every network finished (converged or budget spent), 1 when
    some network failed or found no stable design (the others are written), 2 for
    bad input, 130 interrupted. Searches run in local processes (--jobs), on a Dask
    LocalCluster (--dask-local N) or on a running Dask cluster (--scheduler); the
    results are the same. Only this process writes the results file, which it locks
    for the whole run.
    """
    import lmopt

    if pareto_network is not None and pareto is None:
        raise InputError("--pareto-network needs --pareto N", key="--pareto-network")
    if jobs is None and dask_local is None and scheduler is None:
        jobs = os.cpu_count() or 1  # the default of --jobs
    try:
        results = lmopt.optimise(
            list(configs),
            output_dir,
            jobs=jobs,
            quick=quick,
            resume=resume,
            overwrite=overwrite,
            pareto=None if pareto is None else (pareto_network, pareto),
            dask_local=dask_local,
            scheduler=scheduler,
        )
    except InputError:
        raise
    except Exception as exc:
        reason = write_failure(exc)
        if reason is None:
            raise
        click.echo(
            f"lmopt: error: writing the results in {output_dir} failed midway: {reason}. "
            "The run stopped; the networks finished before are kept in the results file "
            "(finish it with --resume once there is room or write access).",
            err=True,
        )
        sys.exit(EXIT_FAILED)
    ok = all(r.ok for r in results)
    answers = {r.results_file: _recommendation(r.results_file) for r in results}
    if as_json:
        payload = [
            {
                "config": r.config_file,
                "results_file": str(r.results_file),
                "recommendation": None
                if answers[r.results_file] is None
                else answers[r.results_file].as_dict(),
                "skipped": r.skipped,
                "up_to_date": r.up_to_date,
                "networks": r.networks,
            }
            for r in results
        ]
        click.echo(json.dumps(json_safe({"ok": ok, "runs": payload}), indent=2))
    else:
        for r in results:
            note = " (up to date: nothing to do)" if r.up_to_date else ""
            click.echo(f"{r.config_file} -> {r.results_file}{note}")
            rec = answers[r.results_file]
            if rec is not None:
                click.echo(rec.text().splitlines()[0])
    sys.exit(0 if ok else EXIT_FAILED)


def _recommendation(path: str):
    """The results file's recommended design (None when nothing is ranked or unreadable)."""
    from lmopt.io.results import read_results
    from lmopt.optimisation.ranking import rank_records
    from lmopt.optimisation.recommendation import recommendations

    try:
        files = [read_results(path, summary=True)]
    except Exception:  # a write failure left no readable file: the summary says the rest
        return None
    found = recommendations(files, rank_records(files))
    return found[0] if found else None
