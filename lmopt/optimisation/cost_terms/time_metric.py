"""``time``: a metric of the outputs' time response to a step, a harmonic or a sampled input.

Exact discretisation, filtered mode by mode (:mod:`lmopt.dynamics.time_response`,
checked against :mod:`lmopt.dynamics.responses`). Metrics: ``rms`` (root of the
summed mean squares), ``peak`` (max |y|) or ``settling_time`` (s, the last time
any output is outside a band of ``settling_band`` times its peak deviation about
its final value).

Keys: ``inputs: {input_name: amplitude}`` (one input), ``signal`` (``step``,
``{harmonic: {f_hz, phase_rad}}``, ``{file: CSV t_s, u}``), ``metric``,
``duration_s`` (10), ``dt_s`` (0.005), ``settling_band`` (0.02).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from lmopt.config.context import Context
from lmopt.config.cost_keys import CostKeys, input_mapping, signal
from lmopt.config.limits import MAX_TIME_SAMPLES
from lmopt.dynamics.statespace import StateSpace
from lmopt.dynamics.time_response import harmonic_response_fast, simulate_fast, step_response_fast
from lmopt.io.tables import signal_table
from lmopt.optimisation.cost_terms.registry import CostType, register
from lmopt.optimisation.cost_terms.source import TermSource
from lmopt.optimisation.costs import CostTerm, DesignModel, unit_of

TIME_METRICS = ("rms", "peak", "settling_time")


class TimeCost(CostTerm):
    """A time-response metric (see module docstring)."""

    kind = "time"
    needs_state_space = True

    def __init__(
        self,
        dm: DesignModel,
        outputs: Sequence[int],
        input_index: int,
        amplitude: float,
        signal: dict,
        metric: str,
        duration_s: float,
        dt_s: float,
        settling_band: float,
        samples: tuple[np.ndarray, np.ndarray] | None = None,
    ):
        self.outputs = tuple(outputs)
        self.inputs = (input_index,)
        self.amplitude = amplitude
        self.signal = signal
        self.metric = metric
        self.band = settling_band
        self.t = np.arange(0.0, duration_s + 0.5 * dt_s, dt_s)
        if samples is not None:  # (t, u) from a file, resampled onto the uniform grid
            ts, us = samples
            self.t = np.arange(ts[0], ts[-1] + 0.5 * dt_s, dt_s)
            self.u = amplitude * np.interp(self.t, ts, us)
        self.unit = "s" if metric == "settling_time" else unit_of(dm, self.outputs)
        self.name = f"time_{metric}(" + ",".join(dm.outputs[o].name for o in self.outputs) + ")"

    def response(self, ss: StateSpace) -> np.ndarray:
        """Outputs (len(t), n_outputs) of this term."""
        sub = StateSpace(ss.A, ss.B, ss.C[list(self.outputs)], ss.D[list(self.outputs)])
        j = self.inputs[0]
        kind = self.signal["kind"]
        if kind == "step":
            return step_response_fast(sub, self.t, j, self.amplitude)
        if kind == "harmonic":
            return harmonic_response_fast(
                sub, self.t, j, self.signal["f_hz"], self.amplitude, self.signal["phase_rad"]
            )
        U = np.zeros((self.t.size, ss.B.shape[1]))
        U[:, j] = self.u
        return simulate_fast(sub, self.t - self.t[0], U)

    def value(self, dm, ss, network, values) -> float:
        y = self.response(ss)
        if self.metric == "rms":
            return float(np.sqrt(np.mean(np.sum(y**2, axis=1))))
        if self.metric == "peak":
            return float(np.max(np.abs(y)))
        # settling: the first time after which every output stays within the band
        dev = np.abs(y - y[-1])
        outside = np.any(dev > self.band * np.max(dev, axis=0), axis=1)
        idx = np.flatnonzero(outside)
        if idx.size == 0:
            return 0.0
        return float(self.t[min(idx[-1] + 1, self.t.size - 1)] - self.t[0])


def _parse(ctx: Context, m: Mapping, key: str, outputs: list[str]) -> dict[str, Any]:
    inputs = input_mapping(ctx, m, key)
    if len(inputs) != 1:
        raise ctx.fail(f"{key}.inputs", "a time cost takes one input: {input_name: amplitude}")
    ((iname, amp),) = inputs.items()
    params: dict[str, Any] = {"inputs": {str(iname): ctx.number(amp, f"{key}.inputs.{iname}")}}
    params["signal"] = signal(ctx, m.get("signal", "step"), f"{key}.signal")
    params["metric"] = ctx.string(m.get("metric", "rms"), f"{key}.metric", TIME_METRICS)
    params["duration_s"] = ctx.number(m.get("duration_s", 10.0), f"{key}.duration_s", positive=True)
    params["dt_s"] = ctx.number(m.get("dt_s", 0.005), f"{key}.dt_s", positive=True)
    steps = params["duration_s"] / params["dt_s"]
    if steps > MAX_TIME_SAMPLES:
        raise ctx.fail(
            f"{key}.duration_s",
            f"duration_s / dt_s = {steps:.3g} time steps is beyond the limit "
            f"{MAX_TIME_SAMPLES} (docs/configuration.md lists the limits); shorten the duration or "
            "lengthen dt_s",
        )
    params["settling_band"] = ctx.number(
        m.get("settling_band", 0.02), f"{key}.settling_band", positive=True
    )
    return params


def _build(src: TermSource) -> TimeCost:
    p = src.params
    ((k, amp),) = p["inputs"].items()
    samples = None
    if p["signal"]["kind"] == "file":
        samples = signal_table(p["signal"]["path"], f"{src.cost.key}.signal.file")
    return TimeCost(
        src.dm,
        src.outputs,
        src.input_index(k),
        amp,
        p["signal"],
        p["metric"],
        p["duration_s"],
        p["dt_s"],
        p["settling_band"],
        samples,
    )


TIME = register(
    CostType(
        CostKeys(
            "time",
            frozenset({"inputs", "signal", "metric", "duration_s", "dt_s", "settling_band"}),
            frozenset({"inputs"}),
            _parse,
        ),
        _build,
    )
)
