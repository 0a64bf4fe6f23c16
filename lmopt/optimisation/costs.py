"""Costs of a design: what the optimiser minimises.

Each cost term maps a candidate device (its admittance) to a number in the
unit of its outputs. A design's cost is the weighted sum of its terms.

``h2``
    RMS of the outputs under stationary white-noise inputs, by a Lyapunov
    solve on the realisation without spurious states: inputs ``u_i`` with
    ``E[u_i(t) u_i(t')] = W_i delta(t - t')`` (intensity ``W_i`` in
    input-unit^2 s; a one-sided PSD of ``2 W_i`` per Hz), ``A P + P A^T + B W
    B^T = 0`` and cost ``sqrt(trace(C P C^T))``. With several outputs this is
    the root of the summed mean squares. An output with direct feedthrough
    from a noisy input (an acceleration under force input, a device force
    through an inerter) has infinite variance under white noise: that is
    reported as an input error naming the output and the remedy
    (``psd_rms`` on a band-limited grid), never returned as inf.

``psd_rms``
    RMS over a frequency band, ``sqrt(sum_o integral |H_oi(f)|^2 S_i(f) df)``
    for uncorrelated inputs with one-sided PSDs ``S_i`` (input-unit^2/Hz),
    on a log-spaced grid from ``f_min_hz`` to ``f_max_hz`` by the trapezoidal
    rule in ln f. Uses the direct Laplace solve (:mod:`lmopt.dynamics.laplace`).

``track_rms``
    RMS of the outputs under lateral track alignment reaching wheelset ``i``
    delayed by ``tau_i = x_i / V`` (exact delays ``exp(-s tau_i)``, no Pade),
    optionally weighted by the EN 12299 / ISO 2631 ``Wd`` filter. In the
    frequency domain: ``sqrt(integral |W H_track(j w)|^2 S(w/V)/V dw)`` with
    ``H_track = sum_i H_i exp(-j w tau_i)`` and ``S`` the one-sided spatial
    alignment PSD (m^2/(rad/m)), on a log grid. In the time domain, for a
    track geometry file: the alignment is replayed at speed ``V`` (exact
    first-order-hold discretisation), the output weighted by ``Wd`` in time,
    and the RMS taken after a settling interval (the first 20 % of the run,
    at most 5 s, is discarded as start-up transient).

``time``
    A metric of the outputs' time response to a step, a harmonic or a
    sampled input (exact discretisation, filtered mode by mode:
    :mod:`lmopt.dynamics.time_response`, checked against :mod:`lmopt.dynamics.responses`): ``rms``
    (root of the summed mean squares), ``peak`` (max |y|) or
    ``settling_time`` (s, the last time any output is outside a band of
    ``settling_band`` times its peak deviation about its final value).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from lmopt.devices.batch import RationalBatch
from lmopt.devices.networks import Network
from lmopt.dynamics.laplace import transfer
from lmopt.dynamics.location import LocationMatrix
from lmopt.dynamics.statespace import Output, StateSpace
from lmopt.dynamics.time_response import harmonic_response_fast, simulate_fast, step_response_fast
from lmopt.errors import InputError


@dataclass(frozen=True)
class DesignModel:
    """The fixed part of every evaluation: base matrices, location, outputs, inputs."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    B: np.ndarray  # selected input columns, n x m
    location: LocationMatrix
    outputs: tuple[Output, ...]
    input_names: tuple[str, ...]
    input_columns: tuple[int, ...] | None = None  # which model inputs the columns of B are


class CostTerm:
    """One term of a cost. Subclasses set ``kind``, ``unit``, ``outputs``, ``inputs``."""

    kind: str = ""
    outputs: tuple[int, ...] = ()
    inputs: tuple[int, ...] = ()
    unit: str = ""
    name: str = ""

    def value(self, dm: DesignModel, ss: StateSpace, network: Network, values: np.ndarray) -> float:
        raise NotImplementedError

    def check_design(self, dm: DesignModel, ss: StateSpace, network: Network) -> None:
        """Raise InputError if this term cannot be evaluated for ``network`` (e.g. feedthrough)."""

    def values_batch(
        self,
        dm: DesignModel,
        network: Network,
        values: np.ndarray,
        *,
        rational: RationalBatch | None = None,
    ) -> np.ndarray:
        """:meth:`value` of a batch of element values (Q, p) for terms that need no state
        space (the frequency-domain terms override it with one vectorised evaluation;
        ``rational``, when given, is :func:`lmopt.devices.batch.rational_batch` of ``values``,
        whose coefficients they then use instead of evaluating the network tree)."""
        return np.array([self.value(dm, None, network, v) for v in np.atleast_2d(values)])


def admittance_batch(network: Network, s: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``Y(s)`` (Ns/m) of a batch of element values: (Q, p) values, (n_f,) s -> (Q, n_f).

    :meth:`lmopt.devices.networks.Network.admittance` with every element value a column: the same
    operations on (Q, n_f) arrays, row q equal to ``network.admittance(s, values[q])``.
    """
    s = np.asarray(s, dtype=complex)
    V = np.atleast_2d(np.asarray(values, dtype=float))
    if network.fixed is not None:
        return np.broadcast_to(network.fixed(s), (V.shape[0], s.size)).copy()
    if V.shape[1] != len(network.elements):
        raise ValueError(
            f"network {network.name} takes {len(network.elements)} element values, got {V.shape[1]}"
        )
    index = {e.name: i for i, e in enumerate(network.elements)}
    shape = (V.shape[0], s.size)

    def ev(node) -> np.ndarray:
        if node.op == "element":
            i = index[node.name]
            kind, v = network.elements[i].kind, V[:, i, None]
            if kind == "spring":
                return v / s[None]
            if kind == "damper":
                return np.broadcast_to(v.astype(complex), shape)
            return v * s[None]
        parts = [ev(c) for c in node.children]
        if node.op == "parallel":
            return sum(parts[1:], parts[0])
        return 1.0 / sum((1.0 / p for p in parts[1:]), 1.0 / parts[0])

    with np.errstate(divide="ignore", invalid="ignore"):
        return np.ascontiguousarray(np.broadcast_to(ev(network.tree), shape))


def quadrature_weights(f: np.ndarray, rule: str = "trapezoid_ln_f") -> np.ndarray:
    """Weights ``w`` (Hz) with ``sum(w * g(f)) ~ integral g df`` over the grid ``f`` (Hz).

    ``trapezoid_ln_f`` (the default): the trapezoidal rule in ln f, natural on a log grid.
    Its known bias: for an integrand that is a power law ``g f ~ f^a`` between grid
    points (spacing ``h`` in ln f) it returns ``(a h / 2) coth(a h / 2)`` times the exact
    integral, always an overestimate, ``1 + (a h)^2 / 12`` for small ``a h``: 400
    points over 0.1-20 Hz (h = 0.0133) and a flank falling as ``f^-4`` (``a = -3``) give
    +0.013 %. Lightly damped resonances narrower than the spacing are not resolved by
    either rule. ``trapezoid_f``: the trapezoidal rule in f (exact for piecewise-linear
    ``g``), natural on a linear grid.
    """
    f = np.asarray(f, dtype=float)
    if rule == "trapezoid_ln_f":
        return log_trapezoid_weights(f)
    if rule != "trapezoid_f":
        raise ValueError(f"unknown quadrature {rule!r}")
    w = np.zeros_like(f)
    w[1:] += 0.5 * np.diff(f)
    w[:-1] += 0.5 * np.diff(f)
    return w


def log_trapezoid_weights(f: np.ndarray) -> np.ndarray:
    """Weights ``w`` with ``sum(w * g(f)) ~ integral g df``: the trapezoidal rule in ln f
    (``integral g df = integral g f dln f``) on a log-spaced (or any increasing) grid."""
    lnf = np.log(f)
    w = np.zeros_like(lnf)
    w[1:] += 0.5 * np.diff(lnf)
    w[:-1] += 0.5 * np.diff(lnf)
    return w * f


def _unit_of(dm: DesignModel, outs: Sequence[int]) -> str:
    units = {dm.outputs[o].unit for o in outs}
    return units.pop() if len(units) == 1 else "mixed"


H2_RESIDUAL_RTOL = 1e-8
"""An H2 Lyapunov solution whose residual ``||A P + P A^T + B W B^T||`` exceeds this times
``2 ||A P|| + ||B W B^T||`` is rejected (the candidate then counts as failed)."""


class H2Cost(CostTerm):
    """RMS under white noise, by Lyapunov (see module docstring)."""

    kind = "h2"

    def __init__(self, dm: DesignModel, outputs: Sequence[int], intensities: dict[int, float]):
        self.outputs = tuple(outputs)
        self.inputs = tuple(intensities)
        self.W = np.array([intensities[i] for i in self.inputs])
        self.unit = _unit_of(dm, self.outputs)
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


class FrequencyEngine:
    """A term's transfer on its fixed grid: the rank-r fast path or the direct solve.

    ``method="direct"``: one n x n solve per frequency (:func:`lmopt.dynamics.laplace.transfer`),
    the reference. Otherwise :class:`lmopt.dynamics.frequency.FrequencyPrecompute` does the n-sized
    work once (built on first use, with the baseline design as its reference ``Y_ref``)
    and each candidate is one batched r x r solve; ``combination`` outputs are split
    into their displacement and velocity rows plus their exact input term. If the
    precompute cannot be built the direct path is used (``fallback`` says why).
    """

    def __init__(
        self,
        dm: DesignModel,
        outputs: Sequence[Output],
        s: np.ndarray,
        B: np.ndarray,
        *,
        inputs: np.ndarray | None = None,
        input_columns: Sequence[int] | None = None,
        method: str = "auto",
        Y_ref=None,
    ):
        self.dm, self.outputs, self.s, self.B = dm, list(outputs), s, B
        self.inputs, self.input_columns = inputs, input_columns
        self.method, self.Y_ref = method, Y_ref
        self._fast = None
        self.fallback = ""

    def build(self, basis=None) -> None:
        """Build the fast precompute now (else on first use), with an optional shared
        :class:`lmopt.dynamics.frequency.ModalBasis` of the same model and reference."""
        if self.method != "direct" and self._fast is None and not self.fallback:
            try:
                self._build(basis)
            except (ValueError, np.linalg.LinAlgError) as exc:
                self.fallback = f"direct solve used: {exc}"

    def _build(self, basis=None) -> None:
        from lmopt.dynamics.frequency import FrequencyPrecompute

        aux, plan = [], []
        for o in self.outputs:
            if o.kind == "combination":
                parts = []
                if o.weights is not None:
                    parts.append(len(aux))
                    aux.append(Output(o.name + ".x", "displacement", weights=o.weights))
                if o.rates is not None:
                    parts.append(len(aux))
                    aux.append(Output(o.name + ".v", "velocity", weights=o.rates))
                plan.append((parts, o.input_terms(self.input_columns, self.B.shape[1])))
            else:
                plan.append(([len(aux)], None))
                aux.append(o)
        kw = {"B": self.B}
        if self.inputs is not None:  # B(s_f) = B @ inputs[f]: model-sized work on B only
            kw["input_mix"] = self.inputs
        dm = self.dm
        self._fast = FrequencyPrecompute(
            dm.M,
            dm.C,
            dm.K,
            dm.location.U,
            aux,
            self.s,
            Y_ref=self.Y_ref,
            method=self.method,
            basis=basis,
            **kw,
        )
        self._plan = plan

    def _ensure_built(self) -> None:
        """Build the fast path once; a failed build falls back to the direct solve."""
        if self.method != "direct" and self._fast is None and not self.fallback:
            try:
                self._build()
            except (ValueError, np.linalg.LinAlgError) as exc:
                self.fallback = f"direct solve used: {exc}"

    def transfer(self, network: Network, values: np.ndarray) -> np.ndarray:
        """H (n_f, n_outputs, n_inputs or n_input_vectors) for one candidate."""
        Y = network.admittance(self.s, values)
        dm = self.dm
        self._ensure_built()
        if self._fast is None:
            return transfer(
                dm.M,
                dm.C,
                dm.K,
                self.B,
                dm.location.U,
                Y,
                self.s,
                self.outputs,
                inputs=self.inputs,
                input_columns=self.input_columns,
            )
        Haux = self._fast.transfer(Y)
        H = np.empty((self.s.size, len(self.outputs), Haux.shape[2]), dtype=complex)
        for j, (parts, g) in enumerate(self._plan):
            H[:, j] = Haux[:, parts].sum(axis=1) if parts else 0.0
            if g is not None:
                H[:, j] += g if self.inputs is None else np.einsum("m,fmk->fk", g, self.inputs)
        return H

    def mean_square_batch(
        self,
        network: Network,
        values: np.ndarray,
        spectra: np.ndarray,
        weights: np.ndarray,
        output_weights: np.ndarray | None = None,
        rational: RationalBatch | None = None,
    ) -> np.ndarray:
        """``sum_f weights_f sum_o ow_o sum_i |H_foi|^2 S_fi`` of a batch (Q, p) -> (Q,):
        :meth:`lmopt.dynamics.frequency.FrequencyPrecompute.mean_square_batch` when the outputs are
        the precompute's own (:meth:`~lmopt.dynamics.frequency.FrequencyPrecompute.
        mean_square_rational_batch` from the coefficients of ``rational``, the
        :func:`lmopt.devices.batch.rational_batch` of ``values``, when given), else from
        :meth:`transfer_batch`."""
        V = np.atleast_2d(np.asarray(values, dtype=float))
        H = None
        if self.method != "direct" and self._fast is None and not self.fallback:
            self.build()
        trivial = self._fast is not None and all(
            parts == [j] and g is None for j, (parts, g) in enumerate(self._plan)
        )
        if trivial and rational is not None:
            return self._fast.mean_square_rational_batch(
                rational.num, rational.den, spectra, weights, output_weights
            )
        if trivial:
            Y = admittance_batch(network, self.s, V)
            return self._fast.mean_square_batch(Y, spectra, weights, output_weights)
        H = self.transfer_batch(network, V)  # (n_f, o, i, Q)
        S = np.broadcast_to(np.asarray(spectra, dtype=float), (self.s.size, H.shape[2]))
        per_out = np.einsum("foiq,fi->foq", H.real**2 + H.imag**2, S)
        if output_weights is not None:
            ow = np.asarray(output_weights, dtype=float)
            per_out = per_out * np.broadcast_to(ow, per_out.shape[:2])[:, :, None]
        return np.asarray(weights, dtype=float) @ per_out.sum(axis=1)

    def transfer_batch(self, network: Network, values: np.ndarray) -> np.ndarray:
        """H frequency-major, (n_f, n_outputs, n_inputs, Q), for a batch of element values
        (Q, p): the diagonal form of the fast path
        (:meth:`lmopt.dynamics.frequency.FrequencyPrecompute.transfer_batch`), or :meth:`transfer`
        per candidate where there is no fast path."""
        V = np.atleast_2d(np.asarray(values, dtype=float))
        self._ensure_built()
        if self._fast is None:
            return np.stack([self.transfer(network, v) for v in V], axis=-1)
        Haux = self._fast._transfer_fq(admittance_batch(network, self.s, V))
        nq = V.shape[0]
        trivial = all(parts == [j] and g is None for j, (parts, g) in enumerate(self._plan))
        if trivial:
            return Haux
        H = np.empty((self.s.size, len(self.outputs), Haux.shape[2], nq), dtype=complex)
        for j, (parts, g) in enumerate(self._plan):
            H[:, j] = Haux[:, parts].sum(axis=1) if parts else 0.0
            if g is not None:
                gin = g if self.inputs is None else np.einsum("m,fmk->fk", g, self.inputs)
                H[:, j] += np.asarray(gin)[..., None]
        return H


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
        self.unit = _unit_of(dm, self.outputs)
        self.name = "psd_rms(" + ",".join(dm.outputs[o].name for o in self.outputs) + ")"
        self.weights = quadrature_weights(self.f_hz, quadrature)
        self._outs = [dm.outputs[o] for o in self.outputs]
        self.engine = FrequencyEngine(
            dm,
            self._outs,
            self.s,
            dm.B[:, list(self.inputs)],
            input_columns=[dm.input_columns[i] for i in self.inputs]
            if dm.input_columns is not None
            else None,
            method=method,
            Y_ref=Y_ref,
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


class TimeCost(CostTerm):
    """A time-response metric (see module docstring)."""

    kind = "time"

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
        self.unit = "s" if metric == "settling_time" else _unit_of(dm, self.outputs)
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
        self.unit = _unit_of(dm, self.outputs)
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


@dataclass(frozen=True)
class WeightedCost:
    """``sum_i weight_i * term_i``."""

    terms: tuple[CostTerm, ...]
    weights: tuple[float, ...]

    def _active(self) -> list[tuple[float, CostTerm]]:
        """The terms with a non-zero weight (a zero-weight term is there for a Pareto sweep)."""
        active = [(w, t) for w, t in zip(self.weights, self.terms, strict=True) if w != 0.0]
        return active or list(zip(self.weights, self.terms, strict=True))

    @property
    def name(self) -> str:
        active = self._active()
        if len(active) == 1 and active[0][0] == 1.0:
            return active[0][1].name
        return " + ".join(f"{w:g}*{t.name}" for w, t in active)

    @property
    def unit(self) -> str:
        units = {t.unit for _, t in self._active()}
        return units.pop() if len(units) == 1 else "weighted"

    def needs_state_space(self) -> bool:
        return any(t.kind in ("h2", "time") for t in self.terms)

    def value(self, dm: DesignModel, ss: StateSpace, network: Network, values: np.ndarray):
        return sum(
            w * t.value(dm, ss, network, values)
            for w, t in zip(self.weights, self.terms, strict=True)
        )

    def check_design(self, dm: DesignModel, ss: StateSpace, network: Network) -> None:
        for t in self.terms:
            t.check_design(dm, ss, network)

    def values_batch(
        self,
        dm: DesignModel,
        network: Network,
        values: np.ndarray,
        *,
        rational: RationalBatch | None = None,
    ) -> np.ndarray:
        """:meth:`value` of a batch of element values (Q, p), for terms without a state space
        (``rational``: see :meth:`CostTerm.values_batch`)."""
        return sum(
            w * t.values_batch(dm, network, values, rational=rational)
            for w, t in zip(self.weights, self.terms, strict=True)
        )
