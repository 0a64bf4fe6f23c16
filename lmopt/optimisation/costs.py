"""What every cost term shares: the design model, the term interface, the frequency engine.

Each cost term maps a candidate device (its admittance) to a number in the
unit of its outputs; a design's cost is the weighted sum of its terms
(:class:`WeightedCost`). The cost types themselves, each with its keys, its
builder and its hooks, are the modules of :mod:`lmopt.optimisation.cost_terms`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lmopt.devices.batch import RationalBatch
from lmopt.devices.networks import Network
from lmopt.dynamics.laplace import transfer
from lmopt.dynamics.location import LocationMatrix
from lmopt.dynamics.statespace import Output, StateSpace

RESPONSE_F_HZ = np.logspace(-1, 2, 300)
"""Grid (Hz) of the stored response of a term without a frequency grid of its own."""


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
    """One term of a cost. Subclasses set ``kind``, ``unit``, ``outputs``, ``inputs``.

    ``needs_state_space``: :meth:`value` reads the realisation ``ss`` (otherwise it is
    given None, and :meth:`values_batch` evaluates a batch without one). The hooks
    :meth:`report_response`, :meth:`response_unit` and :meth:`output_spectrum` give what
    the results store for the term when it is a cost's first term.
    """

    kind: str = ""
    outputs: tuple[int, ...] = ()
    inputs: tuple[int, ...] = ()
    unit: str = ""
    name: str = ""
    needs_state_space: bool = False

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

    def report_response(
        self, dm: DesignModel, network: Network, values: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Frequencies (Hz) and the complex response of the term's first output to its first
        input, as stored with each network: here the direct Laplace solve on
        :data:`RESPONSE_F_HZ` (a term with a grid and engine of its own overrides it)."""
        f = RESPONSE_F_HZ
        s = 2j * np.pi * f
        H = transfer(
            dm.M,
            dm.C,
            dm.K,
            dm.B[:, [self.inputs[0]]],
            dm.location.U,
            network.admittance(s, values),
            s,
            [dm.outputs[self.outputs[0]]],
        )
        return f, H[:, 0, 0]

    def response_unit(self, input_names: Sequence[str]) -> str:
        """The unit of :meth:`report_response`."""
        if self.inputs:
            return f"{self.unit} per unit of input {input_names[self.inputs[0]]}"
        return self.unit

    def output_spectrum(
        self, dm: DesignModel, network: Network, values: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, str] | None:
        """The one-sided PSD (output unit^2/Hz) of the term's outputs summed, with what the
        term integrates included, as (f_hz, psd, description); None for a term without a
        spectrum (:mod:`lmopt.optimisation.spectrum`)."""
        return None


def input_psd(
    dm: DesignModel,
    term: CostTerm,
    network: Network,
    values: np.ndarray,
    f: np.ndarray,
    S: np.ndarray,
) -> np.ndarray:
    """``sum_o sum_i |H_oi(f)|^2 S_i(f)`` of a term's outputs and inputs by the direct Laplace
    solve, for inputs with one-sided PSDs ``S`` (n_inputs, n_f) (unit^2/Hz)."""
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
    return np.einsum("foi,if->f", np.abs(H) ** 2, S)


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


def unit_of(dm: DesignModel, outs: Sequence[int]) -> str:
    """The common unit of outputs ``outs`` ("mixed" when they differ)."""
    units = {dm.outputs[o].unit for o in outs}
    return units.pop() if len(units) == 1 else "mixed"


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
        Haux = self._fast.transfer_fq(admittance_batch(network, self.s, V))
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


def input_engine(
    dm: DesignModel,
    outputs: Sequence[int],
    inputs: Sequence[int],
    s: np.ndarray,
    *,
    method: str = "auto",
    Y_ref=None,
) -> FrequencyEngine:
    """The :class:`FrequencyEngine` of outputs ``outputs`` (indices into ``dm.outputs``) to
    the selected inputs ``inputs`` (columns of ``dm.B``) at ``s``."""
    return FrequencyEngine(
        dm,
        [dm.outputs[o] for o in outputs],
        s,
        dm.B[:, list(inputs)],
        input_columns=[dm.input_columns[i] for i in inputs]
        if dm.input_columns is not None
        else None,
        method=method,
        Y_ref=Y_ref,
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
        return any(t.needs_state_space for t in self.terms)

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
