"""The PSD of a cost's output, stored with each network for the report's spectrum figure.

A frequency-domain cost integrates a PSD it never stores: the response
(``response/*`` in the results file) is per unit input, without the input
spectrum, the wheelset delays' sum or the ``Wd`` weighting, and at the first
operating point only. :func:`spectrum_of` computes the one-sided PSD of the
cost's first term, its outputs summed, with all of those included, at the
operating point that decides the cost, for the baseline and the optimum. Its
integral over frequency is the term's mean square, so the report's cumulative
RMS ends at the cost itself.
"""

from __future__ import annotations

import numpy as np

from lmopt.devices.networks import Network
from lmopt.io import results as res
from lmopt.model.setup import OperatingPoint, Setup
from lmopt.optimisation.reported import for_baseline
from lmopt.optimisation.term_builder import build_cost, design_model

__all__ = ["output_spectrum", "spectrum_of"]


def _rms_unit(unit: str) -> str:
    return unit if unit.isalnum() else f"({unit})"


def output_spectrum(
    setup: Setup, network: Network, values: np.ndarray, point: OperatingPoint | None = None
) -> tuple[np.ndarray, np.ndarray, str] | None:
    """One-sided PSD of the cost's first term, its outputs summed, at one operating point.

    The term's :meth:`~lmopt.optimisation.costs.CostTerm.output_spectrum`: the PSD
    includes what the term integrates (its input spectra, the track alignment
    spectrum with the wheelset delays and the ``Wd`` weighting, or the white-noise
    inputs' PSD ``2 W`` per Hz), by the direct Laplace solve
    (:func:`lmopt.dynamics.laplace.transfer`), independent of the fast engine the cost
    uses, up to a size the cost type sets.

    Returns
    -------
    (f_hz, psd, description) or None
        Frequencies (Hz, ``(n_freq,)``), the PSD (output unit^2/Hz, ``(n_freq,)``)
        and what it is; ``None`` for terms without a spectrum (time-domain,
        wear numbers).
    """
    point = point or setup.points[0]
    term = build_cost(setup, point).terms[0]
    return term.output_spectrum(design_model(setup, point), network, values)


def spectrum_of(setup: Setup, network: Network, values: np.ndarray, point_costs=None):
    """The :class:`lmopt.results.Spectrum` of the baseline and of ``values``, at the
    operating point deciding the cost (the worst one for ``aggregate: max``)."""
    point = setup.points[0]
    if point_costs is not None and setup.config.aggregate == "max":
        pc = np.asarray(point_costs, dtype=float)
        if np.any(np.isfinite(pc)):
            point = setup.points[int(np.nanargmax(pc))]
    opt = output_spectrum(setup, network, values, point)
    base = for_baseline(
        setup,
        f"spectrum {point.name}",
        lambda: output_spectrum(setup, setup.baseline, setup.baseline_values, point),
    )
    if opt is None or base is None:
        return None
    unit = build_cost(setup, point).terms[0].unit
    return res.Spectrum(
        frequency_hz=opt[0],
        psd_baseline=base[1],
        psd_optimum=opt[1],
        unit=f"{_rms_unit(unit)}^2/Hz",
        rms_unit=unit,
        operating_point=point.name if len(setup.points) > 1 else "",
        description=opt[2],
    )
