"""``psd_rms``: RMS over a frequency band for inputs given by one-sided PSDs.

``sqrt(sum_o integral |H_oi(f)|^2 S_i(f) df)`` for uncorrelated inputs with
one-sided PSDs ``S_i`` (input-unit^2/Hz), on the term's grid from ``f_min_hz``
to ``f_max_hz`` (:func:`lmopt.optimisation.costs.quadrature_weights`), through
the frequency engine (:class:`lmopt.optimisation.costs.FrequencyEngine`).

Keys: ``inputs: {input_name: PSD}`` (a constant in units^2/Hz or ``{table: CSV}``),
and the band (``f_min_hz``, ``f_max_hz`` default 100, ``n_frequencies``, ``grid``,
``quadrature``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from lmopt.config.context import Context
from lmopt.config.cost_keys import BAND_KEYS, CostKeys, band, input_mapping, spectrum
from lmopt.devices.networks import Network
from lmopt.io.tables import frequency_psd_table
from lmopt.optimisation.cost_terms.registry import CostType, register
from lmopt.optimisation.cost_terms.source import TermSource
from lmopt.optimisation.costs import (
    CostTerm,
    DesignModel,
    input_engine,
    input_psd,
    quadrature_weights,
    unit_of,
)


class PsdRmsCost(CostTerm):
    """RMS over a band for inputs given by one-sided PSDs (see module docstring)."""

    kind = "psd_rms"

    def __init__(
        self,
        dm: DesignModel,
        outputs: Sequence[int],
        spectra: dict[int, np.ndarray],
        f_hz: np.ndarray,
        *,
        method: str = "auto",
        Y_ref=None,
        quadrature: str = "trapezoid_ln_f",
    ):
        self.outputs = tuple(outputs)
        self.inputs = tuple(spectra)
        self.f_hz = np.asarray(f_hz, dtype=float)
        self.s = 2j * np.pi * self.f_hz
        self.S = np.array([spectra[i] for i in self.inputs])  # (n_in, n_f), unit^2/Hz
        self.unit = unit_of(dm, self.outputs)
        self.name = "psd_rms(" + ",".join(dm.outputs[o].name for o in self.outputs) + ")"
        self.weights = quadrature_weights(self.f_hz, quadrature)
        self.engine = input_engine(
            dm, self.outputs, self.inputs, self.s, method=method, Y_ref=Y_ref
        )

    def response(self, dm: DesignModel, network: Network, values: np.ndarray) -> np.ndarray:
        """H (n_f, n_outputs, n_inputs) of this term's outputs and inputs."""
        return self.engine.transfer(network, values)

    def value(self, dm, ss, network, values) -> float:
        H = self.response(dm, network, values)
        power = np.einsum("foi,if->f", np.abs(H) ** 2, self.S)
        return float(np.sqrt(max(power @ self.weights, 0.0)))

    def values_batch(self, dm, network, values, *, rational=None) -> np.ndarray:
        ms = self.engine.mean_square_batch(network, values, self.S.T, self.weights, None, rational)
        return np.sqrt(np.maximum(ms, 0.0))

    def report_response(self, dm, network, values):
        """The response on the term's own grid, by its frequency engine (equal to the
        direct solve to 1e-9, ``tests/optimisation/test_fast_costs.py``; not n x n solves
        per frequency, minutes at n = 2000)."""
        return self.f_hz, self.response(dm, network, values)[:, 0, 0]

    def output_spectrum(self, dm, network, values):
        """The input PSDs through the direct solve, on the term's grid."""
        psd = input_psd(dm, self, network, values, self.f_hz, self.S)
        return self.f_hz, psd, f"{self.name}: input PSDs"


def _parse(ctx: Context, m: Mapping, key: str, outputs: list[str]) -> dict[str, Any]:
    inputs = input_mapping(ctx, m, key)
    params: dict[str, Any] = {
        "inputs": {str(k): spectrum(ctx, v, f"{key}.inputs.{k}") for k, v in inputs.items()}
    }
    params.update(band(ctx, m, key, f_max_default=100.0))
    return params


def _build(src: TermSource) -> PsdRmsCost:
    p = src.params
    f = src.frequency_grid()
    spectra = {}
    for k, spec in p["inputs"].items():
        j = src.input_index(k)
        if "constant" in spec:
            spectra[j] = np.full(f.size, spec["constant"])
        else:
            spectra[j] = frequency_psd_table(spec["table"], f"{src.cost.key}.inputs.{k}.table", f)
    return PsdRmsCost(
        src.dm,
        src.outputs,
        spectra,
        f,
        quadrature=p.get("quadrature", "trapezoid_ln_f"),
        **src.engine(),
    )


PSD_RMS = register(
    CostType(
        CostKeys("psd_rms", frozenset({"inputs"}) | BAND_KEYS, frozenset({"inputs"}), _parse),
        _build,
        on_band=lambda params: True,
    )
)
