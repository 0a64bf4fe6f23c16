"""Direct Laplace-domain solves of the Location Matrix equation of motion.

    D(s) X(s) = B U(s),   D(s) = s^2 M0 + s C0 + K0 + s Y(s) U U^T     (paper eq. 1)

This is the reference every realisation is checked against ("Tfsys Lm" in the
paper) and the path frequency-domain costs use: one n x n solve per
frequency, no state space formed. ``Y(s)`` is passed as its values at the
frequencies, so any network (or fitted admittance) can be used.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from lmopt.dynamics.statespace import Output


def transfer(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    B: np.ndarray,
    U: np.ndarray,
    Y: np.ndarray,
    s: np.ndarray,
    outputs: Sequence[Output],
    *,
    inputs: np.ndarray | None = None,
    input_columns: Sequence[int] | None = None,
) -> np.ndarray:
    """Transfer matrix from the inputs (columns of B) to the outputs.

    Parameters
    ----------
    M, C, K: base model matrices (kg, Ns/m, N/m).
    B: inputs, n x m, or one n x m matrix per frequency, shape (len(s), n, m)
        (e.g. track inputs carrying the wheelset delays exp(-s tau_i)).
    U: location, n x r.
    Y: device admittance (Ns/m) at each ``s``.
    s: complex frequencies (rad/s), e.g. ``2j * pi * f``.
    outputs: what to observe.
    inputs: optional input vectors per frequency, (len(s), m, k): the response
        is then to ``u = inputs[f]`` (e.g. one track alignment reaching each
        wheelset with its delay) instead of to each column of B.
    input_columns: which of the model's inputs the columns of B are (for the
        input terms of ``combination`` outputs); default all, in order.

    Returns
    -------
    H: (len(s), n_outputs, n_inputs), complex.
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    if np.ndim(Y) == 2:  # one admittance per device column (several device groups)
        return _transfer_columns(M, C, K, B, U, Y, s, outputs, inputs, input_columns)
    Y = np.broadcast_to(np.asarray(Y, dtype=complex), s.shape)
    Lm = U @ U.T
    return _solve_frequencies(
        M, C, K, B, U, Y, s, outputs, inputs, input_columns,
        device=lambda sk, yk: (sk * yk) * Lm,
        admittance=lambda yk, out: yk,
    )  # fmt: skip


def _transfer_columns(M, C, K, B, U, Y, s, outputs, inputs, input_columns) -> np.ndarray:
    """:func:`transfer` with ``Y`` (n_f, r), one admittance per column of U:
    ``D(s) = s^2 M + s C + K + s U diag(Y(s)) U^T``."""
    Y = np.asarray(Y, dtype=complex)
    if Y.shape != (s.size, U.shape[1]):
        raise ValueError(f"Y must be (n_f, r) = {(s.size, U.shape[1])}, got {Y.shape}")

    def admittance(yk: np.ndarray, out: Output) -> complex:
        return yk[out.device] if out.kind.startswith("device_") else 0.0

    return _solve_frequencies(
        M, C, K, B, U, Y, s, outputs, inputs, input_columns,
        device=lambda sk, yk: sk * ((U * yk) @ U.T),
        admittance=admittance,
    )  # fmt: skip


def _solve_frequencies(
    M, C, K, B, U, Y, s, outputs, inputs, input_columns, *, device, admittance
) -> np.ndarray:
    """The direct solve at each frequency: ``D(s_k) = s_k^2 M + s_k C + K + device(s_k,
    Y_k)``, each output observed with the admittance ``admittance(Y_k, output)``."""
    B = np.asarray(B)
    per_freq = B.ndim == 3
    m = B.shape[-1]
    ncol = m if inputs is None else inputs.shape[-1]
    G = [o.input_terms(input_columns, m) if o.kind == "combination" else None for o in outputs]
    H = np.empty((s.size, len(outputs), ncol), dtype=complex)
    eye = np.eye(m)
    for k, (sk, yk) in enumerate(zip(s, Y, strict=True)):
        Bk = B[k] if per_freq else B
        u = eye if inputs is None else inputs[k]
        X = np.linalg.solve(sk * sk * M + sk * C + K + device(sk, yk), Bk @ u)
        for j, out in enumerate(outputs):
            H[k, j] = _observe(out, X, U, sk, admittance(yk, out))
            if G[j] is not None:
                H[k, j] += G[j] @ u
    return H


def _observe(out: Output, X: np.ndarray, U: np.ndarray, s: complex, Y: complex) -> np.ndarray:
    if out.kind == "displacement":
        return out.weights @ X
    if out.kind == "velocity":
        return s * (out.weights @ X)
    if out.kind == "acceleration":
        return s * s * (out.weights @ X)
    if out.kind == "device_deflection":
        return U[:, out.device] @ X
    if out.kind == "device_force":
        return Y * s * (U[:, out.device] @ X)
    if out.kind == "combination":
        y = np.zeros(X.shape[1], dtype=complex)
        if out.weights is not None:
            y = y + out.weights @ X
        if out.rates is not None:
            y = y + s * (out.rates @ X)
        return y
    raise ValueError(f"unknown output kind {out.kind!r}")
