"""A design of several device groups: one network per group, element names qualified.

The Location Matrix model with groups ``g = 1..G`` of identical devices,

    (s^2 M0 + s C0 + K0 + s sum_g Y_g(s) U_g U_g^T) X(s) = B U(s),

takes one network per group. :class:`GroupDesign` joins them into one candidate with
one value vector (each group's elements in turn, named ``<group>.<element>``, e.g.
``secondary.c_s``) and the admittance of every device column
(:class:`GroupedAdmittance`). It offers the parts of the
:class:`~lmopt.devices.networks.Network` interface the search and the results use.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.devices.networks import Element, Network

GROUP_SEPARATOR = "."
"""Joins a group's name and an element (or device) name: ``secondary.c_s``."""

DESIGN_SEPARATOR = "+"
"""Joins the groups' parts of a design's name: ``primary=PK+secondary=L2``."""

PART_SEPARATOR = "="
"""Joins a group's name and its network's name in a design's name."""


def qualified(group: str, name: str) -> str:
    """``<group>.<name>``: an element or device name qualified by its group."""
    return f"{group}{GROUP_SEPARATOR}{name}"


@dataclass(frozen=True, eq=False)
class GroupedAdmittance:
    """The admittances of a design's groups, ``parts[g]`` acting on ``columns[g]`` devices."""

    parts: tuple[Admittance, ...]
    columns: tuple[int, ...]

    def column_values(self, s: np.ndarray) -> np.ndarray:
        """``Y`` (Ns/m) of every device column at ``s``: (n_f, r), r = sum of columns."""
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        return np.concatenate(
            [
                np.repeat(a(s)[:, None], c, axis=1)
                for a, c in zip(self.parts, self.columns, strict=True)
            ],
            axis=1,
        )

    @property
    def n_states(self) -> int:
        """Internal states of the whole design's realisation without spurious states."""
        return sum(a.split().n_states * c for a, c in zip(self.parts, self.columns, strict=True))

    def __str__(self) -> str:
        return "; ".join(str(a) for a in self.parts)


@dataclass(frozen=True, eq=False)
class GroupDesign:
    """One network per group, as one candidate.

    Attributes
    ----------
    groups: the groups' names, in configuration order.
    networks: each group's network.
    columns: each group's device count r_g (columns of its U_g).
    """

    groups: tuple[str, ...]
    networks: tuple[Network, ...]
    columns: tuple[int, ...]
    description: str = ""
    source: str = ""
    fixed: None = None
    tree: None = None
    _slices: tuple[slice, ...] = field(default=(), compare=False, repr=False)

    def __post_init__(self) -> None:
        bounds = np.cumsum([0] + [len(n.elements) for n in self.networks])
        object.__setattr__(
            self,
            "_slices",
            tuple(slice(a, b) for a, b in itertools.pairwise(bounds)),
        )

    @property
    def name(self) -> str:
        """``<group>=<network>`` joined by ``+``, e.g. ``primary=PK+secondary=L2``."""
        return DESIGN_SEPARATOR.join(
            f"{g}{PART_SEPARATOR}{n.name}" for g, n in zip(self.groups, self.networks, strict=True)
        )

    @property
    def expression(self) -> str:
        """Each group's expression with its qualified element names, ``; `` between groups."""
        return "; ".join(
            f"{g}: {n.expression}" for g, n in zip(self.groups, self.networks, strict=True)
        )

    @cached_property
    def elements(self) -> tuple[Element, ...]:
        """Every group's elements in turn, named ``<group>.<element>``."""
        return tuple(
            replace(e, name=qualified(g, e.name))
            for g, n in zip(self.groups, self.networks, strict=True)
            for e in n.elements
        )

    @cached_property
    def _names(self) -> tuple[str, ...]:
        return tuple(e.name for e in self.elements)

    @property
    def element_names(self) -> list[str]:
        return list(self._names)

    @property
    def defaults(self) -> np.ndarray:
        return np.concatenate([n.defaults for n in self.networks]) if self.networks else np.zeros(0)

    def part(self, group: str) -> Network:
        """The network of group ``group``."""
        return self.networks[self.groups.index(group)]

    def split(self, values: Mapping[str, float] | Sequence[float] | None) -> list[np.ndarray]:
        """Each group's value vector from the design's (vector or qualified mapping)."""
        vec = self.values_vector(values)
        return [vec[sl] for sl in self._slices]

    def values_vector(self, values: Mapping[str, float] | Sequence[float] | None) -> np.ndarray:
        """Element values in element order (defaults where a mapping is silent); a mapping
        takes qualified names; an unknown one raises KeyError."""
        if values is None:
            return self.defaults
        if isinstance(values, Mapping):
            vec = self.defaults
            index = {nm: i for i, nm in enumerate(self.element_names)}
            for k, v in values.items():
                if k not in index:
                    raise KeyError(k)
                vec[index[k]] = float(v)
            return vec
        vec = np.asarray(values, dtype=float)
        if vec.shape != (len(self.elements),):
            raise ValueError(
                f"design {self.name} takes {len(self.elements)} element values, got {vec.shape}"
            )
        return vec

    def rational(
        self, values: Mapping[str, float] | Sequence[float] | None = None
    ) -> GroupedAdmittance:
        """Every group's ``Y_g(s)`` as an exact polynomial ratio."""
        parts = self.split(values)
        return GroupedAdmittance(
            tuple(n.rational(v) for n, v in zip(self.networks, parts, strict=True)), self.columns
        )

    def admittance(
        self, s: complex | np.ndarray, values: Mapping[str, float] | Sequence[float] | None = None
    ) -> np.ndarray:
        """``Y`` (Ns/m) of every device column at ``s``: (n_f, r), from each group's tree."""
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        parts = self.split(values)
        return np.concatenate(
            [
                np.repeat(np.broadcast_to(n.admittance(s, v), s.shape)[:, None], c, axis=1)
                for n, v, c in zip(self.networks, parts, self.columns, strict=True)
            ],
            axis=1,
        )

    def static_stiffness(self, values=None) -> float:
        """The largest group static stiffness ``lim s->0 s Y_g(s)`` (N/m)."""
        return max(a.static_stiffness for a in self.rational(values).parts)

    def n_states(self, values=None) -> int:
        """Internal states of the design's realisation without spurious states."""
        return self.rational(values).n_states


def is_grouped(obj: object) -> bool:
    """Whether ``obj`` is a :class:`GroupDesign` or a :class:`GroupedAdmittance`."""
    return isinstance(obj, GroupDesign | GroupedAdmittance)
