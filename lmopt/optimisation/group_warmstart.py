"""Warm starts across the product of the groups' networks.

A design contains another when one group's network contains the other design's
network of that group (one element at a limit, :mod:`lmopt.devices.containment`) and
every other group holds the same network. The smaller design's optimum then maps into
the larger's element vector: that group's part by the group's containment, the other
groups' parts as they are. :func:`group_dependencies` gives these containments in the
form :func:`lmopt.optimisation.warmstart.warm_starts` takes.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lmopt.devices.containment import Containment, contained_networks
from lmopt.devices.group_design import GroupDesign, qualified


@dataclass(frozen=True)
class GroupContainment:
    """A smaller design contained in a larger one through one group's network.

    ``larger``, ``smaller``: design names; ``element``: the larger design's qualified
    element at its ``limit``; ``group``: the group's index; ``inner``: the group's
    network containment; ``slices``: each group's elements in the larger design and
    ``small_slices`` in the smaller.
    """

    larger: str
    smaller: str
    element: str
    limit: str
    group: int
    inner: Containment
    slices: tuple[slice, ...]
    small_slices: tuple[slice, ...]

    def map_values(
        self, smaller_values: Sequence[float], lower: Sequence[float], upper: Sequence[float]
    ) -> np.ndarray:
        """The larger design's element vector for the smaller design's values (SI units)."""
        sv = np.asarray(smaller_values, dtype=float)
        lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        out = np.empty(self.slices[-1].stop)
        for g, (big, small) in enumerate(zip(self.slices, self.small_slices, strict=True)):
            if g == self.group:
                out[big] = self.inner.map_values(sv[small], lo[big], hi[big])
            else:
                out[big] = np.clip(sv[small], lo[big], hi[big])
        return out


def _slices(design: GroupDesign) -> tuple[slice, ...]:
    ends = np.cumsum([0] + [len(n.elements) for n in design.networks])
    return tuple(slice(int(a), int(b)) for a, b in itertools.pairwise(ends))


def group_dependencies(designs: Sequence[GroupDesign]) -> dict[str, list[GroupContainment]]:
    """For each design of a run, the designs of the run it contains (see module docstring)."""
    by_parts = {tuple(n.name for n in d.networks): d for d in designs}
    n_groups = len(designs[0].groups) if designs else 0
    inner: list[dict[str, list[Containment]]] = []
    for g in range(n_groups):
        nets = list({d.networks[g].name: d.networks[g] for d in designs}.values())
        inner.append(contained_networks([n for n in nets if n.tree is not None]))
    out: dict[str, list[GroupContainment]] = {}
    for d in designs:
        found = []
        names = tuple(n.name for n in d.networks)
        for g in range(n_groups):
            for c in inner[g].get(names[g], []):
                small = by_parts.get((*names[:g], c.smaller, *names[g + 1 :]))
                if small is None:
                    continue
                found.append(
                    GroupContainment(
                        d.name,
                        small.name,
                        qualified(d.groups[g], c.element),
                        c.limit,
                        g,
                        c,
                        _slices(d),
                        _slices(small),
                    )
                )
        out[d.name] = found
    return out
