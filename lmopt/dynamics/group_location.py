"""Where several groups of identical devices act: one location matrix per group.

Group ``g`` has its own ``U_g`` (n x r_g); the groups' devices together are the
columns of ``U = [U_1 .. U_G]`` (n x r, r = sum r_g), named ``<group>.<device>``.
With one admittance per group, ``sum_g Y_g(s) U_g U_g^T = U diag(Y_col(s)) U^T``,
``Y_col`` repeating each ``Y_g`` over its r_g columns.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lmopt.devices.group_design import qualified
from lmopt.dynamics.location import LocationMatrix


@dataclass(frozen=True)
class GroupedLocation(LocationMatrix):
    """The groups' location matrices side by side (``U``, n x r), with each group's own.

    Attributes
    ----------
    groups: the groups' names.
    parts: each group's :class:`~lmopt.dynamics.location.LocationMatrix`.
    """

    groups: tuple[str, ...] = ()
    parts: tuple[LocationMatrix, ...] = ()

    @property
    def columns(self) -> tuple[int, ...]:
        """r_g of each group."""
        return tuple(p.r for p in self.parts)

    def device_physical(self, j: int) -> bool:
        """Whether column ``j`` of ``U`` is a physical device (its group's V or devices)."""
        ends = np.cumsum(self.columns)
        return self.parts[int(np.searchsorted(ends, j, side="right"))].physical

    def group_columns(self, group: str) -> slice:
        """The columns of ``U`` that are group ``group``'s devices."""
        i = self.groups.index(group)
        start = sum(self.columns[:i])
        return slice(start, start + self.columns[i])


def grouped_location(groups: Sequence[str], parts: Sequence[LocationMatrix]) -> GroupedLocation:
    """The :class:`GroupedLocation` of ``parts`` (one per group, same n)."""
    U = np.hstack([p.U for p in parts])
    names = tuple(
        qualified(g, d) for g, p in zip(groups, parts, strict=True) for d in p.device_names
    )
    return GroupedLocation(
        U,
        names,
        physical=all(p.physical for p in parts),
        method="groups",
        groups=tuple(groups),
        parts=tuple(parts),
    )
