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
from lmopt.dynamics.laplace import transfer
from lmopt.io import results as res
from lmopt.model.setup import OperatingPoint, Setup
from lmopt.optimisation.costs import H2Cost, PsdRmsCost, TrackRmsCost, log_trapezoid_weights
from lmopt.optimisation.reported import for_baseline
from lmopt.optimisation.term_builder import build_cost, design_model

__all__ = ["DIRECT_SPECTRUM_MAX_DOFS", "H2_SPECTRUM_F_HZ", "output_spectrum", "spectrum_of"]

DIRECT_SPECTRUM_MAX_DOFS = 200
"""Largest model (DOFs) whose stored ``track_rms`` spectrum is the direct Laplace solve,
independent of the cost's frequency engine; above it, an n x n solve per frequency costs
minutes (n = 2000), and the spectrum is the engine's (equal to the direct solve to 1e-9,
``tests/optimisation/test_fast_costs.py``)."""

H2_SPECTRUM_F_HZ = np.logspace(-2, 3, 1500)
"""Grid (Hz) of the stored output PSD of an ``h2`` cost: wide and fine enough that its
integral is the H2 mean square to well under 1 % for lightly damped resonances."""


def _rms_unit(unit: str) -> str:
    return unit if unit.isalnum() else f"({unit})"


def output_spectrum(
    setup: Setup, network: Network, values: np.ndarray, point: OperatingPoint | None = None
) -> tuple[np.ndarray, np.ndarray, str] | None:
    """One-sided PSD of the cost's first term, its outputs summed, at one operating point.

    The PSD includes what the term integrates: the input spectra (``psd_rms``),
    the track alignment spectrum with the wheelset delays and the ``Wd``
    weighting when configured (``track_rms``), or the white-noise inputs' PSD
    ``2 W`` per Hz (``h2``, on the grid :data:`H2_SPECTRUM_F_HZ`, so its
    integral is the band-limited part of the H2 mean square). The transfer is
    the direct Laplace solve (:func:`lmopt.dynamics.laplace.transfer`), independent of the
    fast engine the cost uses, up to :data:`DIRECT_SPECTRUM_MAX_DOFS` DOFs (a
    ``track_rms`` term of a larger model uses its own engine).

    Returns
    -------
    (f_hz, psd, description) or None
        Frequencies (Hz, ``(n_freq,)``), the PSD (output unit^2/Hz, ``(n_freq,)``)
        and what it is; ``None`` for terms without a spectrum (time-domain,
        wear numbers).
    """
    point = point or setup.points[0]
    term = build_cost(setup, point).terms[0]
    dm = design_model(setup, point)
    if type(term) is TrackRmsCost and term.geometry is None:
        if dm.M.shape[0] > DIRECT_SPECTRUM_MAX_DOFS and term.engine is not None:
            H = term.response(dm, network, values)[:, :, 0]  # the cost's own engine
        else:
            H = term.response_on(dm, network, values, term.f_hz)[:, :, 0]
        density = term.weights / log_trapezoid_weights(term.f_hz)  # per Hz
        psd = (np.abs(H) ** 2).sum(axis=1) * density
        what = ", Wd-weighted" if term.weighting == "wd" else ""
        return term.f_hz, psd, f"{term.name}: track alignment spectrum{what}"
    if isinstance(term, PsdRmsCost | H2Cost):
        f = term.f_hz if isinstance(term, PsdRmsCost) else H2_SPECTRUM_F_HZ
        S = term.S if isinstance(term, PsdRmsCost) else 2.0 * term.W[:, None] * np.ones(f.size)
        s = 2j * np.pi * f
        H = transfer(
            dm.M,
            dm.C,
            dm.K,
            dm.B[:, list(term.inputs)],
            dm.location.U,
            network.admittance(s, values),
            s,
            [dm.outputs[o] for o in term.outputs],
        )
        psd = np.einsum("foi,if->f", np.abs(H) ** 2, S)
        what = (
            f"white-noise inputs, {f[0]:g}-{f[-1]:g} Hz"
            if isinstance(term, H2Cost)
            else ("input PSDs")
        )
        return f, psd, f"{term.name}: {what}"
    return None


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
