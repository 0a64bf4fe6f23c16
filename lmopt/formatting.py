"""Plain-text and JSON forms of numbers, shared by messages, ``check`` and ``compare``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["format_complex", "json_safe"]


def format_complex(z: complex, digits: int = 6, real_rtol: float = 0.0) -> str:
    """``-0.5 + 3.1j`` with ``digits`` significant digits.

    The imaginary part is left out when ``|Im z| <= real_rtol |z|`` (``real_rtol=0``
    keeps it unless it is exactly zero and the caller asked for that).
    """
    z = complex(z)
    if real_rtol > 0.0 and abs(z.imag) <= real_rtol * abs(z):
        return f"{z.real:.{digits}g}"
    sign = "+" if z.imag >= 0 else "-"
    return f"{z.real:.{digits}g} {sign} {abs(z.imag):.{digits}g}j"


def json_safe(value: Any) -> Any:
    """Plain JSON types: NaN and infinities become ``None``, complex ``{"re", "im"}``.

    Mappings, sequences and numpy arrays are converted element by element; numpy
    scalars become Python numbers; anything else unknown becomes its ``str``.
    """
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return [json_safe(v) for v in value.tolist()]
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if hasattr(value, "item") and not isinstance(value, int | float | complex):  # numpy scalar
        value = value.item()
    if isinstance(value, bool | int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, complex):
        return {"re": json_safe(value.real), "im": json_safe(value.imag)}
    return str(value)
