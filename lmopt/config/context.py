"""The validation toolkit: where we are (file, key path) and typed reads that fail with both."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from lmopt.config.limits import MAX_CONFIG_NUMBER, MAX_ELEMENT_VALUE, MAX_LIST
from lmopt.errors import InputError, did_you_mean, shown


class Context:
    """Where we are: the file and the key path, for error messages."""

    def __init__(self, file: Path):
        self.file = file

    def fail(self, key: str, msg: str) -> InputError:
        return InputError(msg, file=str(self.file), key=key)

    def mapping(self, value: Any, key: str, allowed: set[str], required: set[str] = frozenset()):
        if value is None:
            value = {}
        if not isinstance(value, Mapping):
            raise self.fail(
                key, f"expected a mapping with keys {sorted(allowed)}, got {shown(value)}"
            )
        for k in value:
            if k not in allowed:
                hint = did_you_mean(str(k), sorted(allowed), cutoff=0.5)
                raise self.fail(
                    join_key(key, str(k)), f"unknown key '{k}'{hint}; valid keys: {sorted(allowed)}"
                )
        for k in required:
            if k not in value:
                raise self.fail(join_key(key, k), f"missing required key '{k}'")
        return value

    def free_mapping(self, value: Any, key: str, expected: str) -> Mapping:
        """A mapping whose keys are user names (DOFs, elements): ``{}`` for None."""
        if value is None:
            return {}
        if not isinstance(value, Mapping):
            raise self.fail(key, f"expected {expected}, got {shown(value)}")
        return value

    def number(
        self,
        value: Any,
        key: str,
        *,
        positive: bool = False,
        minimum: float | None = None,
        maximum: float = MAX_CONFIG_NUMBER,
    ) -> float:
        """A finite float of magnitude at most ``maximum`` (default :data:`MAX_CONFIG_NUMBER`)."""
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(key, f"expected a number, got {shown(value)}")
        v = _as_float(value)
        if v is None:
            raise self.fail(key, out_of_range(value, maximum))
        if not math.isfinite(v):
            raise self.fail(key, f"expected a finite number, got {shown(value)}")
        if positive and v <= 0:
            raise self.fail(key, f"expected a positive number, got {shown(value)}")
        if minimum is not None and v < minimum:
            raise self.fail(key, f"expected a number >= {minimum:g}, got {shown(value)}")
        if abs(v) > maximum:
            raise self.fail(
                key,
                f"{v:g} is beyond the limit {maximum:g} for this key "
                "(docs/configuration.md lists the limits)",
            )
        return v

    def integer(self, value: Any, key: str, *, minimum: int = 0, maximum: int = 10**9) -> int:
        """A whole number from ``minimum`` to ``maximum``."""
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.fail(key, f"expected a whole number >= {minimum}, got {shown(value)}")
        if value > maximum:
            raise self.fail(
                key,
                f"{shown(value)} is beyond the limit {maximum} for this key "
                "(docs/configuration.md lists the limits)",
            )
        return int(value)

    def string(self, value: Any, key: str, choices: tuple[str, ...] | None = None) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"expected a non-empty string, got {shown(value)}")
        if choices is not None and value not in choices:
            hint = did_you_mean(value, choices)
            raise self.fail(key, f"'{value}' is not one of {list(choices)}{hint}")
        return value

    def path(self, value: Any, key: str) -> Path:
        s = self.string(value, key)
        p = Path(s).expanduser()
        return p if p.is_absolute() else (self.file.parent / p)

    def string_list(self, value: Any, key: str) -> list[str]:
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list) or not value:
            raise self.fail(key, f"expected a list of names, got {shown(value)}")
        self.count(value, key)
        return [self.string(v, f"{key}[{i}]") for i, v in enumerate(value)]

    def bounds(self, value: Any, key: str) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) != 2:
            raise self.fail(key, f"expected [lower, upper], got {shown(value)}")
        lo = self.number(value[0], key, positive=True, maximum=MAX_ELEMENT_VALUE)
        hi = self.number(value[1], key, positive=True, maximum=MAX_ELEMENT_VALUE)
        if not lo < hi:
            raise self.fail(key, f"bounds [{lo:g}, {hi:g}] are empty: need 0 < lower < upper")
        return lo, hi

    def count(self, value: list, key: str, limit: int = MAX_LIST) -> list:
        """``value`` unless it has more than ``limit`` items."""
        if len(value) > limit:
            raise self.fail(
                key,
                f"{len(value)} items is beyond the limit {limit} "
                "(docs/configuration.md lists the limits)",
            )
        return value


def _as_float(value: int | float) -> float | None:
    """``float(value)``, or None for an integer beyond double precision (``10**400``)."""
    try:
        return float(value)
    except OverflowError:
        return None


def out_of_range(value: object, maximum: float) -> str:
    """The message for a number beyond what a double holds (an integer of 309 digits or more)."""
    digits = ""
    if isinstance(value, int):  # about that many digits, without str() (limited to 4300)
        digits = f" (an integer of about {int(abs(value).bit_length() * 0.30103) + 1} digits)"
    return (
        f"number out of range{digits}: beyond the limit {maximum:g} for this key "
        "(docs/configuration.md lists the limits) and beyond what a double-precision number holds"
    )


def join_key(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key
