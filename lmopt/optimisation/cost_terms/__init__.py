"""The cost types, one module each, and the registry they join.

A cost type's module declares everything about it: its configuration keys and
their validation (:class:`lmopt.config.cost_keys.CostKeys`), its term class
(:class:`lmopt.optimisation.costs.CostTerm`: its value, whether it needs the
state space, its report and spectrum hooks), its builder from a
:class:`~lmopt.optimisation.cost_terms.source.TermSource`, and whether it is
evaluated on a frequency band; it ends with ``register(CostType(...))``
(:mod:`~lmopt.optimisation.cost_terms.registry`).

Every module of this package is imported here, so a new cost type is one new
module (and its tests): nothing else names it.
"""

from __future__ import annotations

import importlib
import pkgutil

from lmopt.optimisation.cost_terms.registry import CostType, cost_type, cost_types, register
from lmopt.optimisation.cost_terms.source import TermSource, design_model, frequency_grid

_INFRASTRUCTURE = {"registry", "source"}

for _module in pkgutil.iter_modules(__path__):
    if _module.name not in _INFRASTRUCTURE:
        importlib.import_module(f"{__name__}.{_module.name}")

__all__ = [
    "CostType",
    "TermSource",
    "cost_type",
    "cost_types",
    "design_model",
    "frequency_grid",
    "register",
]
