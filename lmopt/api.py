"""The Python entry points: load a configuration, optimise it, evaluate one design, read results.

These are the functions ``lmopt optimise``, ``lmopt compare`` and ``lmopt
check`` call, for a notebook or a script::

    import lmopt
    cfg = lmopt.load_config("configs/two_mass.yaml")
    res = lmopt.optimise(cfg, output_dir="results", jobs=2)
    res.ranking()                                  # the records compare prints
    d = lmopt.evaluate(cfg, "L4", {"c_s": 4e4})    # one design, no search
    d.cost, d.least_damped_pole

Nothing here prints: progress goes to the ``lmopt`` logger
(:mod:`lmopt.optimisation.progress`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, overload

import numpy as np

from lmopt.config import Config, load_config
from lmopt.devices.group_design import GroupDesign
from lmopt.devices.networks import Network
from lmopt.errors import InputError, one_of
from lmopt.io.results import ResultsFile, read_results
from lmopt.model.setup import Setup, prepare
from lmopt.optimisation.check import DesignEvaluation, check_summary, evaluate_design
from lmopt.optimisation.ranking import rank_records
from lmopt.optimisation.run import RunSummary, optimise_configs, validate_setup
from lmopt.optimisation.term_builder import element_plan

__all__ = ["DesignEvaluation", "OptimisationResult", "check", "evaluate", "optimise"]


@dataclass(frozen=True)
class OptimisationResult:
    """What :func:`optimise` did for one configuration.

    Attributes
    ----------
    config_name: the configuration's ``name``.
    results_file: the HDF5 results file written (``<output_dir>/<name>.h5``).
    networks: one record per network optimised in this call (status, cost, ...),
        as in ``lmopt optimise --json``.
    config_file: the configuration's file (as ``lmopt optimise`` prints it).
    skipped: networks already complete in the file (``resume=True``, or all of them
        when the file was up to date).
    up_to_date: the results file was complete and written from the same configuration,
        inputs and options: nothing was run (as ``make`` would).
    """

    config_name: str
    results_file: Path
    networks: list[dict[str, Any]]
    skipped: list[str]
    config_file: str = ""
    up_to_date: bool = False

    @property
    def ok(self) -> bool:
        """Every network converged or spent its budget (exit status 0 of the CLI)."""
        return all(n["status"] in ("converged", "budget") for n in self.networks)

    def read(self) -> ResultsFile:
        """The results file's contents (:func:`lmopt.read_results`)."""
        return read_results(self.results_file)

    def ranking(self) -> list[dict[str, Any]]:
        """The networks ranked by cost: the same records ``lmopt compare`` prints."""
        return rank_records([self.read()])


def _config(config: Config | str | Path) -> Config:
    return config if isinstance(config, Config) else load_config(config)


ConfigLike = Config | str | os.PathLike[str]
"""A :class:`~lmopt.config.Config` or the path of a YAML configuration."""


@overload
def optimise(
    config: ConfigLike,
    output_dir: str | Path = ...,
    *,
    jobs: int | None = ...,
    quick: bool = ...,
    resume: bool = ...,
    overwrite: bool = ...,
    pareto: tuple[str | None, int] | None = ...,
    executor: Executor | None = ...,
    dask_local: int | None = ...,
    scheduler: str | None = ...,
) -> OptimisationResult: ...


@overload
def optimise(
    config: Sequence[ConfigLike],
    output_dir: str | Path = ...,
    *,
    jobs: int | None = ...,
    quick: bool = ...,
    resume: bool = ...,
    overwrite: bool = ...,
    pareto: tuple[str | None, int] | None = ...,
    executor: Executor | None = ...,
    dask_local: int | None = ...,
    scheduler: str | None = ...,
) -> list[OptimisationResult]: ...


def optimise(
    config: ConfigLike | Sequence[ConfigLike],
    output_dir: str | Path = "results",
    *,
    jobs: int | None = None,
    quick: bool = False,
    resume: bool = False,
    overwrite: bool = False,
    pareto: tuple[str | None, int] | None = None,
    executor: Executor | None = None,
    dask_local: int | None = None,
    scheduler: str | None = None,
) -> OptimisationResult | list[OptimisationResult]:
    """Optimise every network of a configuration (or of several) and write its results file.

    What ``lmopt optimise`` does, option for option.

    Parameters
    ----------
    config:
        A :class:`~lmopt.config.Config` or the path of a YAML configuration, or a
        list of them: every one is checked before any runs, and one list is
        returned, in order.
    output_dir:
        Folder of the results files ``<name>.h5``; created if missing.
    jobs:
        Local worker processes (networks run in parallel; results do not depend on
        it); ``None``: one, this process. Not with the three options below.
    executor:
        Run the searches on this :class:`concurrent.futures.Executor` instead of
        local processes, e.g. a Dask client's ``client.get_executor()`` (the
        prepared model is then scattered to every worker once). Results do not
        depend on it; only this process writes the results file.
    dask_local:
        Run the searches on a Dask ``LocalCluster`` of this many worker processes,
        started for the call and closed at its end (needs the ``dask`` extra).
    scheduler:
        Run the searches on the running Dask cluster at this address, e.g.
        ``tcp://host:8786`` (needs the ``dask`` extra).
    quick:
        Small budgets, for smoke runs.
    resume, overwrite:
        What to do with an existing results file: finish it (same configuration
        only) or replace it. Neither: a complete file written from the same
        configuration, inputs and options is up to date (nothing runs,
        ``up_to_date``); any other existing file is an :class:`InputError`.
    pareto:
        ``(network or None, N)``: also sweep N weights between the configuration's
        two cost terms for that network (default: the first).

    Returns
    -------
    OptimisationResult, or a list of them for a list of configurations

    Raises
    ------
    InputError
        Bad configuration, model files or options (nothing is written).
    """
    one = isinstance(config, (Config, str, os.PathLike))
    configs = [config] if one else list(config)  # type: ignore[list-item]
    summaries = optimise_configs(
        [c if isinstance(c, Config) else Path(c) for c in configs],
        Path(output_dir),
        jobs=jobs,
        quick=quick,
        resume=resume,
        overwrite=overwrite,
        pareto=pareto,
        executor=executor,
        dask_local=dask_local,
        scheduler=scheduler,
    )
    results = [_result(s) for s in summaries]
    return results[0] if one else results


def _result(summary: RunSummary) -> OptimisationResult:
    return OptimisationResult(
        config_name=Path(summary.results_file).stem,
        results_file=Path(summary.results_file),
        networks=summary.networks,
        skipped=summary.skipped,
        config_file=summary.config,
        up_to_date=summary.up_to_date,
    )


def _network(setup: Setup, network: str | Network | GroupDesign) -> Network | GroupDesign:
    if isinstance(network, Network | GroupDesign):
        return network
    for net in setup.networks:
        if net.name == network:
            return net
    raise InputError(
        f"no network '{network}' in the configuration; expected "
        f"{one_of(str(network), [n.name for n in setup.networks])}",
        file=str(setup.config.path),
        key="networks",
    )


def _values(
    setup: Setup, net: Network, values: Mapping[str, float] | Sequence[float] | None
) -> np.ndarray:
    plan = element_plan(setup.config, net)
    vec = net.defaults  # the free elements: the network's values, not the search's start
    fixed = np.setdiff1d(np.arange(vec.size), plan.free)
    vec[fixed] = plan.start[fixed]
    if values is None:
        return vec
    if isinstance(values, Mapping):
        for name, v in values.items():
            if name not in net.element_names:
                raise InputError(
                    f"network {net.name} has no element '{name}'; expected "
                    f"{one_of(name, net.element_names)}",
                    key="values",
                )
            vec[net.element_names.index(name)] = float(v)
    else:
        vec = np.asarray(values, dtype=float)
        if vec.shape != (len(net.elements),):
            raise InputError(
                f"network {net.name} takes {len(net.elements)} element values "
                f"({net.element_names}), got {vec.shape}",
                key="values",
            )
    if not np.all(np.isfinite(vec)) or np.any(vec <= 0):
        raise InputError(
            f"element values must be finite and positive, got {vec.tolist()}", key="values"
        )
    return vec


def evaluate(
    config: Config | str | Path,
    network: str | Network | GroupDesign,
    values: Mapping[str, float] | Sequence[float] | None = None,
) -> DesignEvaluation:
    """Cost terms, constraints and stability of one design, without a search.

    Parameters
    ----------
    config:
        A :class:`~lmopt.config.Config` or the path of a YAML configuration.
    network:
        A network of the configuration by name, or a :class:`~lmopt.Network`; with
        device groups a design name (``primary=KC+secondary=L2``) or a
        :class:`~lmopt.devices.group_design.GroupDesign`.
    values:
        Element values by name (the rest: the configuration's fixed values, then
        the network's defaults) or a full vector in element order; N/m, Ns/m, kg.
        With device groups the names are qualified (``secondary.c_s``).

    Returns
    -------
    DesignEvaluation
    """
    setup = prepare(_config(config))
    net = _network(setup, network)
    vec = _values(setup, net, values)
    return evaluate_design(setup, net, vec)


def check(config: Config | str | Path) -> dict[str, Any]:
    """The dry run of :func:`optimise`: every check it makes, then a summary as plain data.

    What ``lmopt check`` prints: the model, the location, each network's Y(s) with the
    configuration's fixed values, and each cost, report and constraint term at the
    baseline, evaluated exactly as :func:`optimise` evaluates it.

    Raises
    ------
    InputError
        Whatever :func:`optimise` would reject.
    """
    setup = prepare(_config(config))
    if setup.config.optimisation is not None:
        validate_setup(setup)
    return check_summary(setup)
