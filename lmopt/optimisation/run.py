"""``lmopt optimise``: global then local search of every network, results to HDF5.

For each configuration: prepare the setup (:func:`lmopt.model.setup.prepare`),
build the cost, evaluate the baseline design (it must be stable: an unstable
baseline is an input error), then optimise each network, in parallel processes
when ``jobs > 1``: by increasing element count, each warm-started from the
optima of the networks it contains (:mod:`lmopt.optimisation.warmstart`; a
network waits for them). Only this (parent) process writes the results file,
one network at a time, atomically, as each finishes; an interrupted run keeps
every finished network and ``resume`` skips them (and reads their optima for
the warm starts).

Seeds are derived per network from the master seed and the network's name,
so results do not depend on ``jobs`` or on the order of networks (budgets by
evaluation count are deterministic; ``max_time_s`` is a safety net whose
cut-off can depend on machine load). With warm starts a network's result also
depends on which of the networks it contains are in the run (never on ``jobs``).
"""

from __future__ import annotations

import contextlib
import logging
import os
import shlex
import sys
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from lmopt.config import Config, load_config
from lmopt.config.limits import MAX_JOBS
from lmopt.devices.networks import Network
from lmopt.errors import InputError
from lmopt.io import results as res
from lmopt.io.network_files import network_catalogue
from lmopt.io.output_folder import check_not_a_file, check_output_folder
from lmopt.io.results_store import (
    ResultsLock,
    ResultsWriter,
    create_results_file,
    open_for_resume,
    remove_stale_temporaries,
)
from lmopt.model.setup import Setup, prepare
from lmopt.optimisation.element_names import check_element_names
from lmopt.optimisation.executors import (
    DASK_EXTRA,
    InlineBackend,
    Task,
    TaskFailure,
    dask_executor,
    make_backend,
    run_tasks,
)
from lmopt.optimisation.network_run import (
    failed_result,
    network_task,
)
from lmopt.optimisation.pareto import (
    ParetoPoint,
    pareto_front,
    pareto_request,
    pareto_starts,
    pareto_units,
)
from lmopt.optimisation.search import baseline_cost
from lmopt.optimisation.term_builder import (
    build_all_terms,
    element_plan,
    make_evaluator,
    prepare_points,
)
from lmopt.optimisation.uptodate import inputs_sha256, run_options, stamp, up_to_date
from lmopt.optimisation.warmstart import WarmStart, dependencies, search_order, warm_starts

# ---------------------------------------------------------------------------
# Building the problem
# ---------------------------------------------------------------------------

LOG = logging.getLogger("lmopt")


# ---------------------------------------------------------------------------
# A whole run
# ---------------------------------------------------------------------------


@dataclass
class RunSummary:
    config: str
    results_file: str
    networks: list[dict]
    skipped: list[str]
    up_to_date: bool = False  # nothing run: the results file was complete and current

    @property
    def ok(self) -> bool:
        return all(n["status"] in ("converged", "budget") for n in self.networks)


def _versions() -> dict[str, str]:
    import h5py
    import nlopt
    import scipy

    return {
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "nlopt": getattr(nlopt, "__version__", "unknown"),
        "h5py": h5py.__version__,
    }


def results_path(config: Config, output_dir: Path) -> Path:
    return Path(output_dir) / f"{config.name}.h5"


def _record(r: res.NetworkResult) -> dict:
    return {
        "network": r.name,
        "expression": r.expression,
        "status": r.status,
        "message": r.message,
        "cost": r.best_cost,
        "cost_unit": r.cost_unit,
        "baseline_cost": r.baseline_cost,
        "improvement_pct": r.improvement_pct,
        "values": dict(zip(r.element_names, map(float, r.best_values), strict=True)),
        "units": dict(zip(r.element_names, r.units, strict=True)),
        "n_evaluations": r.n_evaluations,
        "wall_s": r.wall_s,
        "flags": flag_records(r),
    }


def flag_records(r: res.NetworkResult) -> list[dict[str, str]]:
    """The flags stored with a network's optimum, as ``{"flag": kind, "message": text}``."""
    kinds = r.extra.get("flags", np.zeros(0, dtype=str))
    messages = r.extra.get("flag_messages", np.zeros(0, dtype=str))
    return [{"flag": str(k), "message": str(m)} for k, m in zip(kinds, messages, strict=True)]


def validate_setup(setup: Setup) -> None:
    """Every check ``optimise`` makes before it runs, on one prepared setup.

    ``lmopt check`` runs exactly this (its dry run), so whatever ``optimise``
    rejects, ``check`` rejects: every cost, constraint and report term built at
    every operating point, the baseline stable and its cost finite, and for each
    network its element plan (``fixed`` / ``bounds`` naming elements it has) and
    every term's applicability (e.g. an h2 cost on an output with a direct
    feedthrough).

    Raises
    ------
    InputError
        Naming the configuration file and the key.
    """
    try:
        folders = network_catalogue(setup.config.network_paths).values()
        known = {name for net in folders for name in net.element_names}
        check_element_names(setup.config, setup.networks, sorted(known))
        build_all_terms(setup)
        prepare_points(setup)  # every point's precompute, in parallel for a large model
        baseline_cost(setup)
        points = setup.config.optimisation.pareto_points
        if points:
            if points < 2:
                raise InputError(
                    f"is {points}; expected 0 (no sweep) or at least 2 weights",
                    file=str(setup.config.path),
                    key="optimisation.pareto_points",
                )
            pareto_request(setup, "all", points)
        for net in setup.networks:
            plan = element_plan(setup.config, net)
            make_evaluator(setup, net).check(plan.start)
            if setup.config.optimisation.report:  # a report that cannot be evaluated is bad input
                report = list(setup.config.optimisation.report)
                make_evaluator(setup, net, constraints=False, cost_terms=report).check(plan.start)
    except InputError as exc:  # e.g. feedthrough: name the config it came from
        raise exc.located(file=str(setup.config.path)) from None


def validate(configs: Sequence[Config | Path]) -> list[Setup]:
    """Load and check every configuration before anything runs (bad input: exit 2)."""
    setups = []
    for p in configs:
        setup = prepare(p if isinstance(p, Config) else load_config(p))
        validate_setup(setup)
        setups.append(setup)
    names = [s.config.name for s in setups]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        files = ", ".join(str(s.config.path) for s in setups if s.config.name in dup)
        raise InputError(
            f"several configurations ({files}) are named {sorted(dup)}: their results files "
            "would collide; give each a distinct top-level 'name'"
        )
    return setups


def optimise_configs(
    configs: Sequence[Config | Path],
    output_dir: Path,
    *,
    jobs: int | None = None,
    quick: bool = False,
    resume: bool = False,
    overwrite: bool = False,
    pareto: tuple[str | None, int] | None = None,
    executor: Executor | None = None,
    dask_local: int | None = None,
    scheduler: str | None = None,
) -> list[RunSummary]:
    """Check every configuration and results file, then optimise each configuration.

    Nothing is written until every configuration, model and existing results
    file has been checked (bad input: :class:`InputError`, nothing written but
    the output folder and the lock files). ``pareto = (network or None, N)``
    sweeps N weights for that network (default: each configuration's first)
    between its two cost terms.

    The searches run on ``executor`` (any :class:`concurrent.futures.Executor`,
    e.g. a Dask client's ``client.get_executor()``), else on a new Dask
    ``LocalCluster`` of ``dask_local`` processes, else on the Dask scheduler at
    ``scheduler``, else in ``jobs`` local processes (``None``: one, this process).
    Results do not depend on it. ``jobs`` with any of the other three is an
    InputError. Each results file is locked for the whole call (a second writer:
    InputError).
    """
    if jobs is not None and (dask_local is not None or scheduler is not None):
        raise InputError(
            "--jobs sets local worker processes; with Dask give the workers by --dask-local N "
            "or by the cluster at --scheduler",
            key="--jobs",
        )
    if jobs is not None and executor is not None:
        raise InputError(
            "--jobs sets local worker processes; an executor brings its own workers",
            key="--jobs",
        )
    jobs = 1 if jobs is None else jobs
    if not 1 <= jobs <= MAX_JOBS:
        raise InputError(f"expected 1 to {MAX_JOBS} worker processes, got {jobs}", key="--jobs")
    if resume and overwrite:
        raise InputError("--resume and --overwrite exclude each other", key="--resume")
    chosen = [
        k
        for k, v in (
            ("executor", executor),
            ("--dask-local", dask_local),
            ("--scheduler", scheduler),
        )
        if v is not None
    ]
    if len(chosen) > 1:
        raise InputError(f"{' and '.join(chosen)} exclude each other", key=chosen[1])
    if dask_local is not None and dask_local < 1:
        raise InputError(f"expected at least 1 worker, got {dask_local}", key="--dask-local")
    output_dir = Path(output_dir)
    check_not_a_file(output_dir, "the results files")
    setups = validate(list(configs))
    sweeps = {
        s.config.name: pareto_request(s, pareto[0], pareto[1]) for s in setups if pareto is not None
    }
    if dask_local is not None or scheduler is not None:
        _require_dask(scheduler)  # Dask missing: an input error before anything is written
    check_output_folder(output_dir)  # read-only or full: exit 2 before anything is written
    with contextlib.ExitStack() as stack:
        command = shlex.join(sys.argv)
        locks = {
            s.config.name: stack.enter_context(
                ResultsLock(results_path(s.config, output_dir), command)
            )
            for s in setups
        }
        for setup in setups:  # every existing results file is checked before anything runs
            check_results_file(
                setup,
                output_dir,
                resume=resume,
                overwrite=overwrite,
                fresh=freshness(setup, quick, sweeps.get(setup.config.name)),
            )
        if dask_local is not None or scheduler is not None:
            executor = stack.enter_context(
                dask_executor(local_workers=dask_local, scheduler=scheduler)
            )
        return [
            run(
                setup,
                output_dir,
                jobs=jobs,
                quick=quick,
                resume=resume,
                overwrite=overwrite,
                pareto=sweeps.get(setup.config.name),
                executor=executor,
                lock=locks[setup.config.name],
            )
            for setup in setups
        ]


def _require_dask(scheduler: str | None) -> None:
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise InputError(
            "needs Dask, which is not installed; install the optional extra with "
            f"`{DASK_EXTRA}` (dask[distributed] and dask-jobqueue)",
            key="--scheduler" if scheduler else "--dask-local",
        ) from None


def freshness(setup: Setup, quick: bool, pareto: tuple[str, int] | None) -> tuple[str, str]:
    """What makes a results file current (:mod:`lmopt.optimisation.uptodate`): the digest
    of the configuration and every file it names, and the run options."""
    return inputs_sha256(setup.config, setup.networks), run_options(quick, pareto)


def check_results_file(
    setup: Setup,
    output_dir: Path,
    *,
    resume: bool,
    overwrite: bool,
    fresh: tuple[str, str] | None = None,
) -> set[str]:
    """Refuse to touch an existing results file unless resuming (same config) or overwriting,
    or (``fresh``: :func:`freshness` of this run) it is up to date: nothing to do then.

    Returns the networks already complete when resuming (empty otherwise).
    """
    path = results_path(setup.config, output_dir)
    if not path.exists():
        return set()
    if not (resume or overwrite):
        names = [n.name for n in setup.networks]
        if fresh is not None and up_to_date(path, names, *fresh):
            return set()
        raise InputError(
            "the results file already exists and is not up to date with this configuration "
            "(its text, a file it names, --quick or --pareto differ, or a network is missing "
            "or failed); pass --resume to finish it, --overwrite to replace it, or -o for "
            "another folder",
            file=str(path),
        )
    return open_for_resume(path, setup.config.sha256) if resume else set()


def run(
    setup: Setup,
    output_dir: Path,
    *,
    jobs: int = 1,
    quick: bool = False,
    resume: bool = False,
    overwrite: bool = False,
    pareto: tuple[str, int] | None = None,
    executor: Executor | None = None,
    lock: ResultsLock | None = None,
) -> RunSummary:
    """Optimise every network of one configuration and write the results file.

    ``pareto = (network name, N)`` adds an N-point comfort/wear sweep for that
    network. The searches run on ``executor`` if given, else in ``jobs`` local
    processes (see :mod:`lmopt.optimisation.executors`); only this process writes.
    ``lock`` is the results file's lock if the caller holds it; otherwise it is
    taken here for the run.
    """

    def sweep(name: str) -> int:
        if pareto is not None:
            return pareto[1] if pareto[0] in (name, "all") else 0
        return setup.config.optimisation.pareto_points  # every network, from the config

    config = setup.config
    path = results_path(config, output_dir)
    Path(output_dir).mkdir(parents=True, exist_ok=True)
    with contextlib.ExitStack() as stack:
        if lock is None:
            lock = stack.enter_context(ResultsLock(path, shlex.join(sys.argv)))
        fresh = freshness(setup, quick, pareto)
        names = [n.name for n in setup.networks]
        if path.exists() and not (resume or overwrite) and up_to_date(path, names, *fresh):
            LOG.info(
                f"{config.name}: {path} is up to date (the same configuration, inputs and "
                "options; every network complete): nothing to do"
            )
            stored = res.read_results(path, summary=True).networks
            return RunSummary(
                str(config.path), str(path), [_record(stored[n]) for n in names], names, True
            )
        skipped = check_results_file(setup, output_dir, resume=resume, overwrite=overwrite)
        for stale in remove_stale_temporaries(path):  # a killed run's, under our lock
            LOG.info(f"{config.name}: removed a killed run's temporary file {stale}")
        if path.exists() and resume:
            legacy = Path(str(path) + ".tmp")  # the fixed temporary name of older versions
            if legacy.is_file() and not legacy.is_symlink():
                legacy.unlink()
        else:
            new_results_file(path, config, overwrite=True, attributes=stamp(*fresh))
        writer = ResultsWriter(path, config.sha256)
        if resume:
            _merge(writer)  # the parts a killed run left: the main file holds them again
        stack.callback(_merge, writer)  # on every exit: the main file alone holds the run
        return _run_networks(setup, writer, skipped, quick, sweep, jobs, executor)
    raise AssertionError("unreachable")  # pragma: no cover


def new_results_file(
    path: Path, config: Config, *, overwrite: bool = False, attributes: dict[str, str] | None = None
) -> None:
    """Create the results file of ``config`` (root attributes, the config text)."""
    create_results_file(
        path,
        config_text=config.text,
        config_sha256=config.sha256,
        seed=config.optimisation.seed,
        command_line=shlex.join(sys.argv),
        versions=_versions(),
        overwrite=overwrite,
        attributes=attributes,
    )


def _merge(writer: ResultsWriter) -> None:
    parts = [p for _, p in res.list_parts(writer.path)]
    if not parts:
        return
    need = os.path.getsize(writer.path) + sum(os.path.getsize(p) for p in parts)
    st = os.statvfs(os.path.dirname(os.path.abspath(writer.path)))
    if st.f_bavail * st.f_frsize < 1.2 * need + 2**20:  # a merge writes a whole new copy
        LOG.warning(
            f"{writer.path}: finished networks kept as part files (no room to merge them: "
            f"{need / 2**20:.1f} MiB needed); readers and --resume use them"
        )
        return
    try:
        writer.merge()
    except (OSError, InputError) as exc:  # the parts stay: readers and --resume use them
        LOG.warning(f"{writer.path}: finished networks kept as part files (merge failed: {exc})")


def _run_networks(
    setup: Setup,
    writer: ResultsWriter,
    skipped: set[str],
    quick: bool,
    sweep: Any,
    jobs: int,
    executor: Executor | None,
) -> RunSummary:
    config = setup.config
    path = Path(writer.path)
    todo = [n for n in setup.networks if n.name not in skipped]
    by_name = {n.name: n for n in setup.networks}
    for name in sorted(skipped):
        LOG.info(f"{config.name} {name}: already complete in {path.name}, skipped")
    done: list[dict] = []
    # warm starts: each network after the networks it contains, from their optima
    warm_on = config.optimisation.warm_start
    deps = dependencies(setup.networks) if warm_on else {}
    if warm_on:
        todo = search_order(todo)
    finished: dict[str, tuple[np.ndarray, float]] = {}
    if warm_on and skipped:
        for name, nr in res.read_results(path).networks.items():
            finished[name] = (np.asarray(nr.best_values, dtype=float), float(nr.best_cost))
    in_run = {n.name for n in setup.networks}

    def starts_for(net: Network) -> list[WarmStart]:
        # the feasible optima of its own sweep, which ran first (pareto_starts)
        own = [p for k, p in sorted(parts.get(net.name, {}).items()) if k >= 0]
        swept = pareto_starts(net.name, [p for p in own if isinstance(p, ParetoPoint)])
        if not warm_on:
            return swept
        plan = element_plan(config, net)
        free = {int(i) for i in plan.free}
        fixed = {i: float(plan.start[i]) for i in range(len(net.elements)) if i not in free}
        contained = warm_starts(deps.get(net.name, []), finished, plan.lower, plan.upper, fixed)
        return contained + swept

    def ready(net: Network) -> bool:
        return all(c.smaller in finished for c in deps.get(net.name, []) if c.smaller in in_run)

    sweeps: dict[str, int] = {}  # network -> points of its sweep, sent as separate tasks
    parts: dict[str, dict[int, Any]] = {}  # network -> its finished tasks (-1: the search)

    def finish(task: Task, outcome: Any) -> None:
        if task.network in sweeps:  # a network with a sweep: written when all its tasks are
            got = parts.setdefault(task.network, {})
            got[task.weight] = outcome
            if len(got) < 1 + sweeps[task.network]:
                return
            outcome = _with_sweep(setup, parts.pop(task.network))
        write(task, outcome)

    def write(task: Task, outcome: Any) -> None:
        if isinstance(outcome, TaskFailure):
            LOG.error(f"{config.name} {task.network}: failed: {outcome.reason}")
            LOG.debug(outcome.details)
            r = failed_result(setup, by_name[task.network], outcome.reason)
        else:
            r = outcome
        writer.add(r)
        if r.status != "failed":
            finished[r.name] = (np.asarray(r.best_values, dtype=float), float(r.best_cost))
        done.append(_record(r))
        imp = (
            ""
            if not np.isfinite(r.improvement_pct)
            else f" ({r.improvement_pct:+.2f}% vs baseline)"
        )
        if r.status != "failed":
            LOG.info(
                f"{config.name} {r.name}: {r.status}, cost {r.best_cost:.6g} {r.cost_unit}{imp}, "
                f"{r.n_evaluations} evaluations, {r.wall_s:.1f} s",
                extra={"finished": f"{config.name}/{r.name}"},
            )

    def warn_flags() -> None:
        for rec in done:
            for fl in rec["flags"]:
                LOG.warning(f"{config.name} {rec['network']}: {fl['flag']}: {fl['message']}")

    if todo:
        backend = make_backend(
            setup, network_task, jobs=jobs if len(todo) > 1 else 1, executor=executor
        )
        LOG.info(f"{config.name}: {len(setup.networks)} networks on {backend.description}")
        tasks = []
        for n in todo:
            # each weight of its Pareto sweep: a task of its own, before its search
            points = sweep(n.name)
            swept = []
            if points > 1:
                sweeps[n.name] = points
                swept = [Task(n.name, quick=quick, pareto=points, weight=k) for k in range(points)]
            tasks.append(
                Task(
                    n.name,
                    quick=quick,
                    # a network waits for the networks it contains and for its own sweep
                    # (its warm starts)
                    needs=tuple(
                        dict.fromkeys(
                            [
                                *(
                                    c.smaller
                                    for c in deps.get(n.name, [])
                                    if c.smaller in in_run and c.smaller != n.name
                                ),
                                *(t.key for t in swept),
                            ]
                        )
                    ),
                )
            )
            tasks += swept
        if not isinstance(backend, InlineBackend):
            for t in tasks:
                if t.weight < 0:
                    LOG.info(f"{config.name} {t.network}: queued")
        try:
            run_tasks(
                backend,
                tasks,
                finish,
                done=sorted(skipped),
                before_submit=lambda t: replace(t, warm=tuple(starts_for(by_name[t.network]))),
            )
        except BaseException:
            backend.close(cancel=True)
            raise
        backend.close()
    order = {n.name: i for i, n in enumerate(setup.networks)}
    done.sort(key=lambda d: order[d["network"]])
    warn_flags()  # at the end of the run, where the engineer reads
    return RunSummary(str(config.path), str(path), done, sorted(skipped))


def _with_sweep(setup: Setup, outcomes: dict[int, Any]) -> Any:
    """A network's result with its Pareto front, from its search (key -1) and its sweep's
    points (keys 0..N-1); the first failure among them, when one failed."""
    for k in sorted(outcomes):
        if isinstance(outcomes[k], TaskFailure):
            failure = outcomes[k]
            where = "" if k < 0 else f"Pareto weight {k + 1} of {len(outcomes) - 1}: "
            return replace(failure, reason=where + failure.reason)
    r = outcomes[-1]
    points: list[ParetoPoint] = [outcomes[k] for k in sorted(outcomes) if k >= 0]
    return replace(
        r,
        extra={**r.extra, **pareto_front(setup, points)},
        extra_units={**r.extra_units, **pareto_units(setup)},
    )
