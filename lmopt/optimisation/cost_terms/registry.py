"""The registry of cost types: what a cost type declares, and where it is looked up.

A cost type is one module of this package that calls :func:`register` with a
:class:`CostType`: its configuration keys (:class:`lmopt.config.cost_keys.CostKeys`,
registered with the config layer at the same time), its builder, and whether it
is evaluated on a frequency band (which shapes the operating point's shared modal
basis). Its term class carries the rest: whether it needs the state space, and
its report and spectrum hooks (:class:`lmopt.optimisation.costs.CostTerm`).
The term builder, the evaluator, the search and the report ask the registry or
the term; nothing switches on the type's name.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from lmopt.config.cost_keys import CostKeys, register_cost_keys

if TYPE_CHECKING:
    from lmopt.optimisation.cost_terms.source import TermSource
    from lmopt.optimisation.costs import CostTerm


def _no_band(params: Mapping[str, Any]) -> bool:
    return False


@dataclass(frozen=True)
class CostType:
    """One cost type.

    ``keys``: its configuration (name, keys, validation). ``build``: the term at one
    operating point from a :class:`~lmopt.optimisation.cost_terms.source.TermSource`.
    ``on_band``: whether a term with these validated ``params`` is evaluated on its
    ``f_min_hz``-``f_max_hz`` band (the operating point's modal basis is then shifted
    for it).
    """

    keys: CostKeys
    build: Callable[[TermSource], CostTerm]
    on_band: Callable[[Mapping[str, Any]], bool] = _no_band

    @property
    def name(self) -> str:
        return self.keys.name


_TYPES: dict[str, CostType] = {}


def register(cost_type: CostType) -> CostType:
    """Register ``cost_type`` here and its keys with the config (a name registered twice
    is an error)."""
    if cost_type.name in _TYPES and _TYPES[cost_type.name] is not cost_type:
        raise ValueError(f"cost type {cost_type.name!r} is registered twice")
    register_cost_keys(cost_type.keys)
    _TYPES[cost_type.name] = cost_type
    return cost_type


def cost_type(name: str) -> CostType:
    """The registered cost type ``name`` (KeyError when not registered)."""
    return _TYPES[name]


def cost_types() -> tuple[CostType, ...]:
    """Every registered cost type, in registration order."""
    return tuple(_TYPES.values())
