"""Upper limits on every size and count a configuration can ask for, checked at load.

A value beyond its limit is an :class:`~lmopt.errors.InputError` (exit 2) naming the key,
so a typo such as ``n_frequencies: 10000000000`` fails in ``lmopt check`` instead of
exhausting memory, overflowing a C integer (NLopt) or running for a year. The limits
are far above what a vehicle study needs; the README lists them.
"""

from __future__ import annotations

from lmopt.config.yaml import MAX_YAML_BYTES, MAX_YAML_NODES
from lmopt.devices.networks import MAX_ELEMENT_VALUE

__all__ = [
    "MAX_CONFIG_NUMBER",
    "MAX_DOFS",
    "MAX_ELEMENT_VALUE",
    "MAX_EVALUATIONS",
    "MAX_FREQUENCIES",
    "MAX_JOBS",
    "MAX_LIST",
    "MAX_MODEL_ENTRY",
    "MAX_PARETO",
    "MAX_POPULATION",
    "MAX_SEED",
    "MAX_TIME_S",
    "MAX_TIME_SAMPLES",
    "MAX_YAML_BYTES",
    "MAX_YAML_NODES",
]

MAX_CONFIG_NUMBER = 1e15
"""Largest magnitude of any number in a configuration (weights, intensities, frequencies,
coefficients, limits) unless a tighter limit below applies."""

MAX_FREQUENCIES = 100_000
"""Most frequency points of one ``psd_rms``/``track_rms``/``track_wear`` cost."""

MAX_TIME_SAMPLES = 1_000_000
"""Most time steps (``duration_s / dt_s``) of one time-domain cost."""

MAX_EVALUATIONS = 10_000_000
"""Most evaluations of one optimisation stage (NLopt takes a C int)."""

MAX_TIME_S = 7 * 24 * 3600.0
"""Longest ``max_time_s`` of one stage (s): a week."""

MAX_POPULATION = 100_000
"""Largest population of a stochastic global stage."""

MAX_SEED = 2**32 - 1
"""Largest random seed (NumPy and NLopt take 32-bit seeds)."""

MAX_DOFS = 5_000
"""Most degrees of freedom of an exported model (dense eigenvalues of 2n states)."""

MAX_MODEL_ENTRY = 1e15
"""Largest magnitude of an entry of M, C, K or B: beyond it, products in the state
space overflow double precision (and overflow would be misread as instability)."""

MAX_JOBS = 1_024
"""Most parallel processes of ``lmopt optimise -j``."""

MAX_PARETO = 1_000
"""Most weights of one ``--pareto N`` sweep."""

MAX_LIST = 1_000
"""Most networks, outputs, operating points, devices or cost terms in one configuration."""
