"""Upper limits on every size and count a configuration can ask for, checked at load.

A value beyond its limit is an :class:`~lmopt.errors.InputError` (exit 2) naming the key,
so a typo such as ``n_frequencies: 10000000000`` fails in ``lmopt check`` instead of
exhausting memory, overflowing a C integer (NLopt) or running for a year. The limits
are far above what a vehicle study needs; docs/configuration.md lists them.
"""

from __future__ import annotations

from lmopt.config.yaml import MAX_INT_BITS, MAX_YAML_BYTES, MAX_YAML_DEPTH, MAX_YAML_NODES
from lmopt.devices.grammar import MAX_EXPRESSION_DEPTH
from lmopt.devices.networks import MAX_ELEMENT_VALUE

__all__ = [
    "MAX_CONFIG_NUMBER",
    "MAX_DESIGNS",
    "MAX_DOFS",
    "MAX_ELEMENT_VALUE",
    "MAX_EVALUATIONS",
    "MAX_EXPRESSION_DEPTH",
    "MAX_FREQUENCIES",
    "MAX_GROUPS",
    "MAX_JOBS",
    "MAX_LIST",
    "MAX_MODEL_ENTRY",
    "MAX_PARETO",
    "MAX_POPULATION",
    "MAX_SEED",
    "MAX_TIME_S",
    "MAX_TIME_SAMPLES",
    "MAX_YAML_BYTES",
    "MAX_YAML_DEPTH",
    "MAX_YAML_NODES",
    "check_nesting",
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

MAX_GROUPS = 8
"""Most device groups (``groups:``) in one configuration."""

MAX_DESIGNS = 10_000
"""Most designs one run searches: with device groups, the product of the groups' network
counts (each design is one network per group)."""


def check_nesting(data: object, *, file: str | None = None, limit: int = MAX_YAML_DEPTH) -> None:
    """Refuse ``data`` (a configuration as a mapping) nested deeper than ``limit`` levels.

    The same limit as a YAML file's (:data:`MAX_YAML_DEPTH`), for data given from Python
    (:meth:`lmopt.config.Config.from_dict`), which no YAML reader has checked. A list or
    mapping that contains itself is refused too. Iterative: any depth is measured
    without recursion.

    Raises
    ------
    InputError
        Naming the limit and the key path where it is exceeded.
    """
    from collections.abc import Mapping

    from lmopt.errors import InputError

    stack: list[tuple[object, int, str, frozenset[int]]] = [(data, 1, "", frozenset())]
    while stack:
        value, depth, path, inside = stack.pop()
        if isinstance(value, int) and value.bit_length() > MAX_INT_BITS:
            raise InputError(
                f"number out of range: an integer of {value.bit_length()} bits (a double holds "
                "1024)",
                file=file,
                key=path[:200] or None,
            )
        if isinstance(value, Mapping):
            for k in value:
                if isinstance(k, int) and k.bit_length() > MAX_INT_BITS:
                    raise InputError(
                        f"number out of range: a key of {k.bit_length()} bits",
                        file=file,
                        key=path[:200] or None,
                    )
            items = [(f"{path}.{k}" if path else str(k), v) for k, v in value.items()]
        elif isinstance(value, list | tuple):
            items = [(f"{path}[{i}]", v) for i, v in enumerate(value)]
        else:
            continue
        if id(value) in inside:
            raise InputError(
                "a list or mapping contains itself; expected plain configuration data",
                file=file,
                key=path or None,
            )
        if depth > limit:
            raise InputError(
                f"lists and mappings are nested more than {limit} levels deep (the limit "
                "MAX_YAML_DEPTH; a configuration needs about six)",
                file=file,
                key=path[:200] or None,
            )
        below = inside | {id(value)}
        stack.extend((v, depth + 1, key, below) for key, v in items)
