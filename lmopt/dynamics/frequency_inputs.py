"""Inputs of the frequency engine that reach several DOFs with time delays.

One track input (e.g. lateral alignment) reaches the wheelsets one after another: the
generalised force is ``b(s) = sum_i B[:, i] exp(-s tau_i)``. :func:`delayed_input` forms it
per frequency (``B_of_s`` of :class:`~lmopt.dynamics.frequency.FrequencyPrecompute`),
:func:`delay_mix` the factors ``exp(-s tau_i)`` alone (its ``input_mix``, which keeps the
n-sized work to the k entry points). Delays in s, frequencies in rad/s.
"""

from __future__ import annotations

import numpy as np

__all__ = ["delay_mix", "delayed_input"]


def delayed_input(B: np.ndarray, delays: np.ndarray, s: np.ndarray) -> np.ndarray:
    """One input seen by several DOFs with time delays: ``b(s) = sum_i B[:, i] exp(-s tau_i)``.

    Parameters
    ----------
    B:
        (n, k) generalised force per unit input at each entry point (e.g. N/m per m of
        track alignment under wheelset i).
    delays:
        (k,) delays ``tau_i`` in s (e.g. ``x_i / V`` behind the leading wheelset).
    s:
        (n_f,) complex frequencies, rad/s.

    Returns
    -------
    numpy.ndarray
        ``B_of_s``, (n_f, n, 1) complex: the per-frequency input vector of one input.
    """
    B = np.asarray(B, dtype=float)
    tau = np.asarray(delays, dtype=float).reshape(-1)
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    if B.ndim != 2 or B.shape[1] != tau.size:
        raise ValueError(f"B is {B.shape} but there are {tau.size} delays")
    return (np.exp(-np.outer(s, tau)) @ B.T)[:, :, None]


def delay_mix(delays: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``input_mix`` for one input reaching k entry points with delays: ``exp(-s tau_i)``.

    With ``B`` (n, k) the columns of the entry points, ``B @ delay_mix(tau, s)[f]`` is
    :func:`delayed_input` at ``s_f``.

    Parameters
    ----------
    delays:
        (k,) delays ``tau_i`` in s.
    s:
        (n_f,) complex frequencies, rad/s.

    Returns
    -------
    numpy.ndarray
        (n_f, k, 1) complex.
    """
    tau = np.asarray(delays, dtype=float).reshape(-1)
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    return np.exp(-np.outer(s, tau))[:, :, None]
