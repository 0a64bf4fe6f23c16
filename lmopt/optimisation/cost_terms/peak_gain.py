"""``peak_gain``: the largest gain of the outputs per unit input over a frequency band.

``max_{f, o, i} |H_oi(j 2 pi f)|`` on the term's grid from ``f_min_hz`` to
``f_max_hz``: the peak of the frequency response (the H-infinity norm of each
output/input pair, sampled on the grid), e.g. the resonance peak of a body
acceleration per unit force, or of a device deflection per unit input. A peak
narrower than the grid spacing is under-estimated: the grid bounds it from below.

Keys: ``inputs`` (an input name or a list of names), and the band (``f_min_hz``,
``f_max_hz`` default 100, ``n_frequencies``, ``grid``). Through the frequency
engine (:func:`lmopt.optimisation.costs.input_engine`), as ``psd_rms``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from lmopt.config.context import Context
from lmopt.config.cost_keys import BAND_KEYS, CostKeys, band
from lmopt.devices.networks import Network
from lmopt.optimisation.cost_terms.registry import CostType, register
from lmopt.optimisation.cost_terms.source import TermSource
from lmopt.optimisation.costs import CostTerm, DesignModel, input_engine, unit_of


class PeakGainCost(CostTerm):
    """The peak over the band of ``|H_oi|`` of the outputs ``o`` and inputs ``i``."""

    kind = "peak_gain"

    def __init__(
        self,
        dm: DesignModel,
        outputs: Sequence[int],
        inputs: Sequence[int],
        f_hz: np.ndarray,
        *,
        method: str = "auto",
        Y_ref=None,
    ):
        self.outputs = tuple(outputs)
        self.inputs = tuple(inputs)
        self.f_hz = np.asarray(f_hz, dtype=float)
        self.output_unit = unit_of(dm, self.outputs)
        self.unit = f"{self.output_unit} per unit input"
        self.name = "peak_gain(" + ",".join(dm.outputs[o].name for o in self.outputs) + ")"
        self.engine = input_engine(
            dm, self.outputs, self.inputs, 2j * np.pi * self.f_hz, method=method, Y_ref=Y_ref
        )

    def response(self, dm: DesignModel, network: Network, values: np.ndarray) -> np.ndarray:
        """H (n_f, n_outputs, n_inputs) of this term's outputs and inputs."""
        return self.engine.transfer(network, values)

    def value(self, dm, ss, network, values) -> float:
        return float(np.max(np.abs(self.response(dm, network, values))))

    def values_batch(self, dm, network, values, *, rational=None) -> np.ndarray:
        H = self.engine.transfer_batch(network, values)  # (n_f, o, i, Q)
        return np.max(np.abs(H), axis=(0, 1, 2))

    def report_response(self, dm, network, values):
        """The response on the term's own grid, by its frequency engine."""
        return self.f_hz, self.response(dm, network, values)[:, 0, 0]

    def response_unit(self, input_names: Sequence[str]) -> str:
        return f"{self.output_unit} per unit of input {input_names[self.inputs[0]]}"


def _parse(ctx: Context, m: Mapping, key: str, outputs: list[str]) -> dict[str, Any]:
    inputs = ctx.string_list(m["inputs"], f"{key}.inputs")
    params: dict[str, Any] = {"inputs": inputs}
    params.update(band(ctx, m, key, f_max_default=100.0))
    del params["quadrature"]  # a peak integrates nothing
    return params


def _build(src: TermSource) -> PeakGainCost:
    inputs = [src.input_index(k) for k in src.params["inputs"]]
    return PeakGainCost(src.dm, src.outputs, inputs, src.frequency_grid(), **src.engine())


PEAK_GAIN = register(
    CostType(
        CostKeys(
            "peak_gain",
            frozenset({"inputs"}) | (BAND_KEYS - {"quadrature"}),
            frozenset({"inputs"}),
            _parse,
        ),
        _build,
        on_band=lambda params: True,
    )
)
