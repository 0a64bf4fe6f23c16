"""The single figures of ``lmopt plot KIND``: which data each kind draws, and how.

=================  ===========================================================  ========
kind               figure                                                       network
=================  ===========================================================  ========
``bode``           ``Y(j w)`` at the optimum against the baseline               one
``spectrum``       PSD of the cost's output and cumulative RMS, baseline and    any
                   the best networks (or the one given)
``convergence``    best cost against evaluation, per stage                      one/all
``poles``          pole map near the imaginary axis, least damped marked        one
``pareto``         the Pareto front                                             one
``speed``          largest pole real part against speed, critical speed         any
``report``         reported quantities (T-gamma, ...) against the baseline      any
``complexity``     best cost against number of elements (enumerated networks)   all
``bifurcation``    limit-cycle amplitude against speed, the nonlinear check     all
                   (``lmopt nonlinear``), linear critical speeds marked
``step-test``      the step test, carbody lateral, linear against nonlinear     any
=================  ===========================================================  ========

"one": the network given (default: the best ranked); "any": the network given,
or the best ranked ones; "all": every network of the file.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lmopt.errors import InputError
from lmopt.report import KINDS
from lmopt.report import data as rd
from lmopt.report import figures as rf
from lmopt.report.group_data import group_bode_data, is_grouped_result

__all__ = ["KINDS", "draw_kind"]


def _network(results: Any, network: str | None) -> Any:
    if network is None:
        names = rd.ranked_names(results)
        if not names:
            raise InputError("has no complete network to plot", file=str(results.path))
        return results.networks[names[0]]
    if network not in results.networks:
        raise InputError(
            f"has no complete network {network!r}; networks: {', '.join(results.networks)}",
            file=str(results.path),
            key="--network",
        )
    return results.networks[network]


def _missing(results: Any, what: str) -> InputError:
    return InputError(f"holds no {what} to plot", file=str(results.path))


def draw_kind(kind: str, results: Any, network: str | None = None):
    """Draw one figure kind of one results file on a new figure.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    results : lmopt.results.ResultsFile
        The file.
    network : str, optional
        The network (see the module docstring).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    lmopt.errors.InputError
        Unknown kind or network, the file lacks the data, or Matplotlib is missing.
    """
    rf.require_matplotlib()
    only = None if network is None else [network]
    if network is not None:
        _network(results, network)
    if kind == "bode":
        net = _network(results, network)
        if is_grouped_result(net):  # several device groups: one pair of axes per group
            out = rf.group_bode_plot(group_bode_data(net))
        else:
            out = rf.bode_plot(rd.bode_data(net, results))
    elif kind == "spectrum":
        d = rd.spectrum_data(results, only)
        if d is None:
            raise _missing(results, "output spectrum (spectrum/*)")
        out = rf.spectrum_plot(d)
    elif kind == "convergence":
        if network is None:
            out = rf.convergence_plot(
                [rd.convergence_data(results.networks[n]) for n in rd.ranked_names(results)]
            )
        else:
            out = rf.convergence_plot(rd.convergence_data(_network(results, network)))
    elif kind == "poles":
        d = rd.pole_data(_network(results, network))
        if d is None:
            raise _missing(results, "poles")
        out = rf.pole_map(d)
    elif kind == "pareto":
        net = _network(results, network)
        if network is None:
            with_front = [
                n for n in rd.ranked_names(results) if "pareto_cost" in results.networks[n].extra
            ]
            net = results.networks[with_front[0]] if with_front else net
        d = rd.pareto_data(net)
        if d is None:
            raise _missing(results, f"Pareto front for {net.name} (run optimise --pareto N)")
        out = rf.pareto_plot(d)
    elif kind == "speed":
        d = rd.speed_data(results, only or rd.ranked_names(results)[:3])
        if d is None:
            raise _missing(results, "speed sweep (needs several operating points with speeds)")
        out = rf.speed_plot(d)
    elif kind == "report":
        d = rd.report_terms_data(results, only or rd.ranked_names(results)[:3])
        if d is None:
            raise _missing(results, "reported quantities (extra/report_*, extra/curving_*)")
        out = rf.report_terms_plot(d)
    elif kind == "complexity":
        d = rd.complexity_data(results)
        if d is None:
            raise _missing(results, "enumerated networks (names like E4-017)")
        out = rf.complexity_plot(d)
    elif kind in ("bifurcation", "step-test"):
        d = rd.nonlinear_data(results)
        if d is None:
            raise _missing(results, "nonlinear check (/nonlinear: run `lmopt nonlinear`)")
        if network is not None and network not in d.designs:
            raise InputError(
                f"the nonlinear check holds no design {network!r}; it holds {', '.join(d.designs)}",
                file=str(results.path),
                key="--network",
            )
        if kind == "bifurcation":
            out = rf.bifurcation_plot(d)
        else:
            only = None if network is None else list(dict.fromkeys(["baseline", network]))
            out = rf.step_test_plot(d, only)
    else:
        raise InputError(f"unknown figure kind {kind!r}; expected one of {', '.join(KINDS)}")
    return np.asarray(out, dtype=object).ravel()[0].figure
