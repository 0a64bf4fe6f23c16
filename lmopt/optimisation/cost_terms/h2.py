"""``h2``: RMS of outputs under stationary white-noise inputs, by a Lyapunov solve.

Inputs ``u_i`` with ``E[u_i(t) u_i(t')] = W_i delta(t - t')`` (intensity ``W_i``
in input-unit^2 s; a one-sided PSD of ``2 W_i`` per Hz) on the realisation
without spurious states: ``A P + P A^T + B W B^T = 0`` and cost
``sqrt(trace(C P C^T))``. With several outputs this is the root of the summed
mean squares. An output with direct feedthrough from a noisy input (an
acceleration under force input, a device force through an inerter) has infinite
variance under white noise: that is reported as an input error naming the output
and the remedy (``psd_rms`` on a band-limited grid), never returned as inf.

Keys: ``inputs: {input_name: intensity}`` (a bare name: intensity 1).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from lmopt.config.context import Context
from lmopt.config.cost_keys import CostKeys, input_mapping
from lmopt.errors import InputError
from lmopt.optimisation.cost_terms.registry import CostType, register
from lmopt.optimisation.cost_terms.source import TermSource
from lmopt.optimisation.costs import CostTerm, DesignModel, input_psd, unit_of

H2_SPECTRUM_F_HZ = np.logspace(-2, 3, 1500)
"""Grid (Hz) of the stored output PSD of an ``h2`` cost: wide and fine enough that its
integral is the H2 mean square to well under 1 % for lightly damped resonances."""

H2_RESIDUAL_RTOL = 1e-8
"""An H2 Lyapunov solution whose residual ``||A P + P A^T + B W B^T||`` exceeds this times
``2 ||A P|| + ||B W B^T||`` is rejected (the candidate then counts as failed)."""


class H2Cost(CostTerm):
    """RMS under white noise, by Lyapunov (see module docstring)."""

    kind = "h2"
    needs_state_space = True

    def __init__(self, dm: DesignModel, outputs: Sequence[int], intensities: dict[int, float]):
        self.outputs = tuple(outputs)
        self.inputs = tuple(intensities)
        self.W = np.array([intensities[i] for i in self.inputs])
        self.unit = unit_of(dm, self.outputs)
        self.name = "h2(" + ",".join(dm.outputs[o].name for o in self.outputs) + ")"

    def check_design(self, dm, ss, network) -> None:
        D = ss.D[np.ix_(self.outputs, self.inputs)]
        if np.any(D != 0.0):
            o, i = np.argwhere(D != 0.0)[0]
            out = dm.outputs[self.outputs[o]]
            raise InputError(
                f"h2 cost: output '{out.name}' ({out.kind}) has a direct feedthrough from input "
                f"'{dm.input_names[self.inputs[i]]}' with network {network.name}, so its RMS "
                "under white noise is infinite; use a 'psd_rms' cost over a band-limited "
                "frequency grid instead"
            )

    def value(self, dm, ss, network, values) -> float:
        Bw = ss.B[:, self.inputs] * np.sqrt(self.W)
        Q = Bw @ Bw.T
        P = solve_continuous_lyapunov(ss.A, -Q)
        # a nearly undamped or very stiff design (poles near the axis, eigenvalue sums
        # near 0) can make the solve meaningless: a wrong RMS is worse than a penalty
        AP = ss.A @ P
        scale = 2.0 * np.linalg.norm(AP) + np.linalg.norm(Q)
        if not np.all(np.isfinite(P)) or np.linalg.norm(AP + AP.T + Q) > H2_RESIDUAL_RTOL * scale:
            raise ValueError("the Lyapunov solve of the H2 cost is inaccurate")
        C = ss.C[list(self.outputs)]
        ms = float(np.trace(C @ P @ C.T))
        if ms < -H2_RESIDUAL_RTOL * float(np.trace(np.abs(C) @ np.abs(P) @ np.abs(C).T)):
            raise ValueError("the Lyapunov solve of the H2 cost gave a negative mean square")
        return float(np.sqrt(max(ms, 0.0)))

    def output_spectrum(self, dm, network, values):
        """The white-noise inputs' PSD ``2 W`` per Hz through the direct solve, on
        :data:`H2_SPECTRUM_F_HZ` (its integral is the band-limited part of the mean square)."""
        f = H2_SPECTRUM_F_HZ
        S = 2.0 * self.W[:, None] * np.ones(f.size)
        psd = input_psd(dm, self, network, values, f, S)
        return f, psd, f"{self.name}: white-noise inputs, {f[0]:g}-{f[-1]:g} Hz"


def _parse(ctx: Context, m: Mapping, key: str, outputs: list[str]) -> dict[str, Any]:
    inputs = input_mapping(ctx, m, key)
    return {
        "inputs": {
            str(k): ctx.number(v, f"{key}.inputs.{k}", positive=True) for k, v in inputs.items()
        }
    }


def _build(src: TermSource) -> H2Cost:
    W = {src.input_index(k): v for k, v in src.params["inputs"].items()}
    return H2Cost(src.dm, src.outputs, W)


H2 = register(
    CostType(CostKeys("h2", frozenset({"inputs"}), frozenset({"inputs"}), _parse), _build)
)
