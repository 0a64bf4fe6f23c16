"""Optional compiled inner loops (numba): built on first use, or None without numba.

The numerics keep a numpy path for every compiled loop; :func:`compiled_loops` decides
which one runs (numba installed and ``LMOPT_NUMBA`` not ``0``) and compiles a module's
loops once per process (numba's ``cache=True`` keeps them on disk beside the module).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

__all__ = ["compiled_loops"]


def compiled_loops(cache: list, build: Callable[[Any], tuple]) -> tuple | None:
    """The functions ``build(numba)`` returns, compiled on the first call.

    Parameters
    ----------
    cache:
        The calling module's list that keeps the result (empty until the first call).
    build:
        Defines the loops with ``numba.njit`` and returns them as a tuple.

    Returns
    -------
    tuple or None
        The compiled functions, or None when numba is not installed or the environment
        sets ``LMOPT_NUMBA=0`` (the caller then takes its numpy path).
    """
    if os.environ.get("LMOPT_NUMBA", "1") == "0":
        return None
    if not cache:
        try:
            import numba
        except ImportError:
            cache.append(None)
        else:
            cache.append(tuple(build(numba)))
    return cache[0]
