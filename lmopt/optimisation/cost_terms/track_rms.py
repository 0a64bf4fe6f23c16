"""``track_rms``: RMS of outputs under lateral track alignment with exact wheelset delays.

The alignment reaches wheelset ``i`` delayed by ``tau_i = x_i / V`` (exact delays
``exp(-s tau_i)``, no Pade), optionally weighted by the EN 12299 / ISO 2631
``Wd`` filter. In the frequency domain: ``sqrt(integral |W H_track(j w)|^2
S(w/V)/V dw)`` with ``H_track = sum_i H_i exp(-j w tau_i)`` and ``S`` the
one-sided spatial alignment PSD (m^2/(rad/m)), on the term's grid. In the time
domain, for a track geometry file: the alignment is replayed at speed ``V``
(exact first-order-hold discretisation), the output weighted by ``Wd`` in time,
and the RMS taken after a settling interval (the first 20 % of the run, at most
5 s, is discarded as start-up transient).

Keys: ``weighting`` (``none`` | ``wd``), ``domain`` (``frequency`` | ``time``),
the band (``f_max_hz`` default 30) and ``dt_s`` (0.002, time domain). Needs the
``track`` section. :func:`track_params` and :func:`build_track_term` serve
``track_wear`` too.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from lmopt.config.context import Context
from lmopt.config.cost_keys import BAND_KEYS, CostKeys, band
from lmopt.devices.networks import Network
from lmopt.dynamics.laplace import transfer
from lmopt.dynamics.time_response import simulate_fast
from lmopt.errors import InputError
from lmopt.io.tables import read_track_csv, spatial_psd_table
from lmopt.model.setup import Setup
from lmopt.optimisation.cost_terms.registry import CostType, register
from lmopt.optimisation.cost_terms.source import TermSource
from lmopt.optimisation.costs import (
    RESPONSE_F_HZ,
    CostTerm,
    DesignModel,
    FrequencyEngine,
    log_trapezoid_weights,
    quadrature_weights,
    unit_of,
)

DIRECT_SPECTRUM_MAX_DOFS = 200
"""Largest model (DOFs) whose stored ``track_rms`` spectrum is the direct Laplace solve,
independent of the cost's frequency engine; above it, an n x n solve per frequency costs
minutes (n = 2000), and the spectrum is the engine's (equal to the direct solve to 1e-9,
``tests/optimisation/test_fast_costs.py``)."""


class TrackRmsCost(CostTerm):
    """RMS under track alignment with exact wheelset delays (see module docstring)."""

    kind = "track_rms"

    def __init__(
        self,
        dm: DesignModel,
        outputs: Sequence[int],
        B_full: np.ndarray,
        track_inputs: Sequence[int],
        velocity_inputs: Sequence[int] | None,
        positions_m: Sequence[float],
        speed_m_s: float,
        *,
        weighting: str = "none",
        spectrum=None,
        f_hz: np.ndarray | None = None,
        geometry: tuple[np.ndarray, np.ndarray] | None = None,
        dt_s: float = 0.002,
        method: str = "auto",
        Y_ref=None,
        quadrature: str = "trapezoid_ln_f",
    ):
        from lmopt.railway.comfort import wd_weighting

        self.outputs = tuple(outputs)
        self.inputs = ()
        self.unit = unit_of(dm, self.outputs)
        self.weighting = weighting
        self.name = (
            f"track_rms{'_wd' if weighting == 'wd' else ''}("
            + ",".join(dm.outputs[o].name for o in self.outputs)
            + ")"
        )
        self._outs = [dm.outputs[o] for o in self.outputs]
        self.V = float(speed_m_s)
        self.tau = np.asarray(positions_m, dtype=float) / self.V  # s
        self.positions = np.asarray(positions_m, dtype=float)
        self.B_full = B_full
        self.cols_d = list(track_inputs)
        self.cols_v = None if velocity_inputs is None else list(velocity_inputs)
        self.geometry = geometry
        self.dt = dt_s
        if geometry is None:
            self.f_hz = np.asarray(f_hz, dtype=float)
            self.s = 2j * np.pi * self.f_hz
            self.b_of_s = self.input_vectors(self.s)
            w = 2 * np.pi * self.f_hz
            S_t = spectrum(w / self.V) / self.V  # m^2/(rad/s)
            weight2 = np.abs(wd_weighting(self.s)) ** 2 if weighting == "wd" else 1.0
            # integral g(w) dw = 2 pi integral g df
            self.weights = S_t * weight2 * 2 * np.pi * quadrature_weights(self.f_hz, quadrature)
            self.engine = FrequencyEngine(
                dm,
                self._outs,
                self.s,
                self.B_full,
                inputs=self.b_of_s,
                method=method,
                Y_ref=Y_ref,
            )

    def input_vectors(self, s: np.ndarray) -> np.ndarray:
        """Per frequency, the model inputs of a unit alignment: (len(s), m, 1), delays included.

        Wheelset i's displacement input carries ``exp(-s tau_i)``, its velocity
        input (if any) ``s exp(-s tau_i)``; other inputs are zero.
        """
        delay = np.exp(-np.outer(s, self.tau))  # (n_f, n_wheelsets)
        u = np.zeros((s.size, self.B_full.shape[1], 1), dtype=complex)
        u[:, self.cols_d, 0] = delay
        if self.cols_v is not None:
            u[:, self.cols_v, 0] = s[:, None] * delay
        return u

    def response_on(self, dm: DesignModel, network: Network, values, f_hz) -> np.ndarray:
        """Output per unit alignment at ``f_hz`` (no weighting): (n_f, n_outputs, 1)."""
        s = 2j * np.pi * np.asarray(f_hz, dtype=float)
        Y = network.admittance(s, values)
        return transfer(
            dm.M,
            dm.C,
            dm.K,
            self.B_full,
            dm.location.U,
            Y,
            s,
            self._outs,
            inputs=self.input_vectors(s),
        )

    def response(self, dm: DesignModel, network: Network, values: np.ndarray) -> np.ndarray:
        """Output per unit alignment, (n_f, n_outputs, 1), delays included (no weighting)."""
        return self.engine.transfer(network, values)

    def mean_squares(self, dm, network, values) -> np.ndarray:
        """Mean square of each output under the track input (unit^2)."""
        if self.geometry is not None:
            y = self._time_outputs(dm, network, values)
            return np.mean(y**2, axis=0)
        H = self.response(dm, network, values)
        return np.maximum((np.abs(H[:, :, 0]) ** 2).T @ self.weights, 0.0)

    def value(self, dm, ss, network, values) -> float:
        return float(np.sqrt(np.sum(self.mean_squares(dm, network, values))))

    def mean_squares_batch(self, dm, network, values) -> np.ndarray:
        """:meth:`mean_squares` of a batch of element values (Q, p): (Q, n_outputs)."""
        V = np.atleast_2d(np.asarray(values, dtype=float))
        if self.geometry is not None:
            return np.array([self.mean_squares(dm, network, v) for v in V])
        H = self.engine.transfer_batch(network, V)[:, :, 0]  # (n_f, o, Q)
        return np.maximum(np.einsum("foq,f->qo", H.real**2 + H.imag**2, self.weights), 0.0)

    def values_batch(self, dm, network, values, *, rational=None) -> np.ndarray:
        if self.geometry is not None:
            return np.sqrt(np.sum(self.mean_squares_batch(dm, network, values), axis=1))
        ms = self.engine.mean_square_batch(network, values, 1.0, self.weights, None, rational)
        return np.sqrt(np.maximum(ms, 0.0))

    def track_signals(self) -> tuple[np.ndarray, np.ndarray]:
        """Times (s) and the model inputs (len(t), m) replayed from the geometry file."""
        x, y = self.geometry
        lead = self.positions.max()
        t = np.arange(0.0, (x[-1] - x[0] - lead) / self.V, self.dt)
        pos = x[0] + lead + self.V * t[:, None] - self.positions[None, :]
        u = np.zeros((t.size, self.B_full.shape[1]))
        u[:, self.cols_d] = np.interp(pos, x, y)
        if self.cols_v is not None:
            u[:, self.cols_v] = self.V * np.interp(pos, x, np.gradient(y, x))
        return t, u

    def _time_outputs(self, dm: DesignModel, network: Network, values: np.ndarray) -> np.ndarray:
        """Output time series (after the start-up transient), (n_t, n_outputs)."""
        from lmopt.dynamics.statespace import assemble
        from lmopt.railway.comfort import weight_time_series

        adm = network.rational(values)
        ss = assemble(dm.M, dm.C, dm.K, self.B_full, dm.location, adm, self._outs)
        t, u = self.track_signals()
        y = simulate_fast(ss, t, u)
        if self.weighting == "wd":
            y = np.column_stack([weight_time_series(y[:, j], self.dt) for j in range(y.shape[1])])
        keep = t >= min(5.0, 0.2 * t[-1])
        return y[keep]

    def report_response(self, dm, network, values):
        """Output per unit alignment: on the term's grid by its frequency engine (frequency
        domain), else by the direct solve on :data:`~lmopt.optimisation.costs.RESPONSE_F_HZ`."""
        if self.geometry is None:
            return self.f_hz, self.response(dm, network, values)[:, 0, 0]
        return RESPONSE_F_HZ, self.response_on(dm, network, values, RESPONSE_F_HZ)[:, 0, 0]

    def response_unit(self, input_names: Sequence[str]) -> str:
        return f"{self.unit}/m"

    def output_spectrum(self, dm, network, values):
        """The track alignment spectrum through the wheelset delays (and ``Wd`` when
        configured), on the term's grid: the direct solve up to
        :data:`DIRECT_SPECTRUM_MAX_DOFS` DOFs, the term's engine above. None in the time
        domain."""
        if self.geometry is not None:
            return None
        if dm.M.shape[0] > DIRECT_SPECTRUM_MAX_DOFS and self.engine is not None:
            H = self.response(dm, network, values)[:, :, 0]  # the cost's own engine
        else:
            H = self.response_on(dm, network, values, self.f_hz)[:, :, 0]
        density = self.weights / log_trapezoid_weights(self.f_hz)  # per Hz
        psd = (np.abs(H) ** 2).sum(axis=1) * density
        what = ", Wd-weighted" if self.weighting == "wd" else ""
        return self.f_hz, psd, f"{self.name}: track alignment spectrum{what}"


TRACK_KEYS = frozenset({"domain", "dt_s"}) | BAND_KEYS


def track_params(ctx: Context, m: Mapping, key: str) -> dict[str, Any]:
    """The keys every track term shares: weighting, domain, the band and dt_s."""
    params: dict[str, Any] = {
        "weighting": ctx.string(m.get("weighting", "none"), f"{key}.weighting", ("none", "wd")),
        "domain": ctx.string(m.get("domain", "frequency"), f"{key}.domain", ("frequency", "time")),
    }
    params.update(band(ctx, m, key, f_max_default=30.0))
    params["dt_s"] = ctx.number(m.get("dt_s", 0.002), f"{key}.dt_s", positive=True)
    return params


def spatial_psd(setup: Setup):
    """The configured spatial alignment PSD, a function of wavenumber (rad/m), or None."""
    from lmopt.railway import track as trk

    spec = setup.config.track.spectrum
    if spec is None:
        return None
    if spec["type"] == "erri_b176":
        return lambda om: trk.erri_b176(om, spec["level"])
    if spec["type"] == "fra":
        return lambda om: trk.fra_alignment(om, spec["class"])
    if spec["type"] == "power_law":
        return lambda om: trk.power_law(om, spec["A"], spec["cutoff"])
    try:
        return spatial_psd_table(spec["file"])
    except InputError as exc:
        raise exc.located(file=str(spec["file"]), key="track.spectrum.file") from None


def build_track_term(src: TermSource, cls: type[TrackRmsCost], *head: Any) -> TrackRmsCost:
    """A track term ``cls(dm, outputs, *head, ...)`` at the source's operating point: the
    track's inputs, positions and speed, its geometry (time domain) or spectrum."""
    setup, p = src.setup, src.params
    tc = setup.config.track
    f = src.frequency_grid()
    geometry = None
    if p["domain"] == "time":
        if tc.geometry is None:
            raise src.fail(
                "a time-domain track cost needs 'track.geometry' (a CSV of distance_m, "
                "alignment_m)",
                "domain",
            )
        try:
            geometry = read_track_csv(tc.geometry)
        except InputError as exc:
            raise exc.located(file=str(tc.geometry), key="track.geometry") from None
    elif tc.spectrum is None:
        raise src.fail("a frequency-domain track cost needs 'track.spectrum'", "domain")
    return cls(
        src.dm,
        src.outputs,
        *head,
        src.point.model.B,
        setup.track_inputs,
        setup.track_velocity_inputs,
        tc.positions_m,
        src.point.speed_m_s,
        weighting=p["weighting"],
        spectrum=spatial_psd(src.setup) if geometry is None else None,
        f_hz=f,
        geometry=geometry,
        dt_s=p["dt_s"],
        quadrature=p.get("quadrature", "trapezoid_ln_f"),
        **src.engine(),
    )


def on_track_band(params: Mapping[str, Any]) -> bool:
    """A track term is on its band in the frequency domain."""
    return params["domain"] != "time"


TRACK_RMS = register(
    CostType(
        CostKeys(
            "track_rms",
            TRACK_KEYS | {"weighting"},
            frozenset(),
            lambda ctx, m, key, outputs: track_params(ctx, m, key),
            sections=("track",),
        ),
        lambda src: build_track_term(src, TrackRmsCost),
        on_band=on_track_band,
    )
)
