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

from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lmopt.config import Config, load_config
from lmopt.devices.networks import Network
from lmopt.errors import InputError, one_of
from lmopt.io.results import ResultsFile, read_results
from lmopt.model.setup import Setup, prepare
from lmopt.optimisation.check import DesignEvaluation, evaluate_design
from lmopt.optimisation.ranking import rank_records
from lmopt.optimisation.run import RunSummary, optimise_configs
from lmopt.optimisation.terms import element_plan

__all__ = ["DesignEvaluation", "OptimisationResult", "evaluate", "optimise"]


@dataclass(frozen=True)
class OptimisationResult:
    """What :func:`optimise` did for one configuration.

    Attributes
    ----------
    config_name: the configuration's ``name``.
    results_file: the HDF5 results file written (``<output_dir>/<name>.h5``).
    networks: one record per network optimised in this call (status, cost, ...),
        as in ``lmopt optimise --json``.
    skipped: networks already complete in the file (``resume=True``, or all of them
        when the file was up to date).
    up_to_date: the results file was complete and written from the same configuration,
        inputs and options: nothing was run (as ``make`` would).
    """

    config_name: str
    results_file: Path
    networks: list[dict[str, Any]]
    skipped: list[str]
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


def optimise(
    config: Config | str | Path,
    output_dir: str | Path = "results",
    *,
    jobs: int = 1,
    quick: bool = False,
    resume: bool = False,
    overwrite: bool = False,
    pareto: tuple[str | None, int] | None = None,
    executor: Executor | None = None,
) -> OptimisationResult:
    """Optimise every network of a configuration and write its results file.

    Parameters
    ----------
    config:
        A :class:`~lmopt.config.Config` or the path of a YAML configuration.
    output_dir:
        Folder of the results file ``<name>.h5``; created if missing.
    jobs:
        Worker processes (networks run in parallel; results do not depend on it).
    executor:
        Run the searches on this :class:`concurrent.futures.Executor` instead of
        ``jobs`` local processes, e.g. a Dask client's ``client.get_executor()``
        (the prepared model is then scattered to every worker once). Results do not
        depend on it; only this process writes the results file.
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
    OptimisationResult

    Raises
    ------
    InputError
        Bad configuration, model files or options (nothing is written).
    """
    (summary,) = optimise_configs(
        [_config(config)],
        Path(output_dir),
        jobs=jobs,
        quick=quick,
        resume=resume,
        overwrite=overwrite,
        pareto=pareto,
        executor=executor,
    )
    return _result(summary)


def _result(summary: RunSummary) -> OptimisationResult:
    return OptimisationResult(
        config_name=Path(summary.results_file).stem,
        results_file=Path(summary.results_file),
        networks=summary.networks,
        skipped=summary.skipped,
        up_to_date=summary.up_to_date,
    )


def _network(setup: Setup, network: str | Network) -> Network:
    if isinstance(network, Network):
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
    network: str | Network,
    values: Mapping[str, float] | Sequence[float] | None = None,
) -> DesignEvaluation:
    """Cost terms, constraints and stability of one design, without a search.

    Parameters
    ----------
    config:
        A :class:`~lmopt.config.Config` or the path of a YAML configuration.
    network:
        A network of the configuration by name, or a :class:`~lmopt.Network`.
    values:
        Element values by name (the rest: the configuration's fixed values, then
        the network's defaults) or a full vector in element order; N/m, Ns/m, kg.

    Returns
    -------
    DesignEvaluation
    """
    setup = prepare(_config(config))
    net = _network(setup, network)
    vec = _values(setup, net, values)
    return evaluate_design(setup, net, vec)
