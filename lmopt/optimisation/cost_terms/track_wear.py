"""``track_wear``: ``sum_o c_o E[y_o^2]`` under the track input (:mod:`.track_rms`).

With creepage outputs and ``c = 2 f`` (Kalker coefficients) this is the wheelset
wear number T-gamma (N). Keys: ``coefficients`` (one per output, N), and those
of ``track_rms`` but ``weighting``. Needs the ``track`` section.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from lmopt.config.context import Context
from lmopt.config.cost_keys import CostKeys
from lmopt.optimisation.cost_terms.registry import CostType, register
from lmopt.optimisation.cost_terms.track_rms import (
    TRACK_KEYS,
    TrackRmsCost,
    build_track_term,
    on_track_band,
    track_params,
)
from lmopt.optimisation.costs import DesignModel


class TrackWearCost(TrackRmsCost):
    """``sum_o c_o E[y_o^2]`` under the track input: with creepage outputs and
    ``c = 2 f`` (Kalker coefficients) the wheelset wear number T-gamma (N)."""

    kind = "track_wear"

    def __init__(self, dm: DesignModel, outputs, coefficients, *args, **kwargs):
        super().__init__(dm, outputs, *args, **kwargs)
        self.coefficients = np.asarray(coefficients, dtype=float)
        self.unit = "N"
        self.name = "track_wear(" + ",".join(dm.outputs[o].name for o in self.outputs) + ")"

    def value(self, dm, ss, network, values) -> float:
        return float(self.coefficients @ self.mean_squares(dm, network, values))

    def values_batch(self, dm, network, values, *, rational=None) -> np.ndarray:
        if self.geometry is not None:
            return self.mean_squares_batch(dm, network, values) @ self.coefficients
        return self.engine.mean_square_batch(
            network, values, 1.0, self.weights, self.coefficients, rational
        )

    def output_spectrum(self, dm, network, values):
        """None: a wear number is a weighted sum of mean squares, not one output's PSD."""
        return None


def _parse(ctx: Context, m: Mapping, key: str, outputs: list[str]) -> dict[str, Any]:
    co = m["coefficients"]
    if not isinstance(co, list) or len(co) != len(outputs):
        raise ctx.fail(
            f"{key}.coefficients",
            f"expected one coefficient (N) per output ({len(outputs)}), e.g. 2 f11 and "
            "2 f22 for longitudinal and lateral creepages",
        )
    params: dict[str, Any] = {
        "coefficients": [
            ctx.number(c, f"{key}.coefficients[{j}]", minimum=0.0) for j, c in enumerate(co)
        ]
    }
    params.update(track_params(ctx, m, key))
    return params


TRACK_WEAR = register(
    CostType(
        CostKeys(
            "track_wear",
            TRACK_KEYS | {"coefficients"},
            frozenset({"coefficients"}),
            _parse,
            sections=("track",),
        ),
        lambda src: build_track_term(src, TrackWearCost, src.params["coefficients"]),
        on_band=on_track_band,
    )
)
