"""Flags of a design of several device groups: one group's network at a time.

``reduces_to``:

For each group whose network has free elements at a bound,
:func:`lmopt.optimisation.flags.reduces_to_flag` is asked about that group's network
alone, the design's cost of a reduced network being the cost of the design with that
group's network replaced (the other groups' networks and values kept). The reduced
layout is named by the group's own networks (``secondary: L3 reduces to L1``).
Reductions of several groups at once are not tried.

``negligible`` and ``device_mode_outside_band``: each group's network judged as one
device (:func:`lmopt.optimisation.flags.negligible_flags`,
:func:`~lmopt.optimisation.flags.device_mode_flags`), the mass it moves that of the
group's first device column.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from lmopt.devices.group_design import GroupDesign
from lmopt.devices.networks import Network
from lmopt.optimisation.flags import (
    Flag,
    device_mass,
    device_mode_flags,
    negligible_flags,
    reduces_to_flag,
)


def group_reduces_to_flags(
    design: GroupDesign,
    values: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    free: np.ndarray,
    cost: float,
    cost_of: Callable[[GroupDesign, np.ndarray], float],
    designs: Sequence[GroupDesign] = (),
) -> list[Flag]:
    """One ``reduces_to`` flag per group whose network reduces at this optimum.

    Parameters
    ----------
    design, values: the design and its element values (qualified order).
    lower, upper, free: the element plan's bounds and free indices (qualified order).
    cost: the optimum's cost; ``cost_of(design, values)`` evaluates a design as the search
        does (NaN when infeasible).
    designs: the run's designs, whose groups' networks name the reduced layouts.
    """
    parts = design.split(values)
    free = np.asarray(free, dtype=int)
    flags = []
    start = 0
    for g, (name, net) in enumerate(zip(design.groups, design.networks, strict=True)):
        p = len(net.elements)
        sl = slice(start, start + p)
        start += p
        free_g = free[(free >= sl.start) & (free < sl.stop)] - sl.start
        if free_g.size == 0:
            continue

        def part_cost(reduced: Network, v: np.ndarray, g: int = g) -> float:
            nets = list(design.networks)
            nets[g] = reduced
            vals = list(parts)
            vals[g] = v
            sub = GroupDesign(design.groups, tuple(nets), design.columns)
            return cost_of(sub, np.concatenate(vals))

        catalogue = list({d.networks[g].name: d.networks[g] for d in designs}.values())
        flag = reduces_to_flag(
            net, parts[g], lower[sl], upper[sl], free_g, cost, part_cost, catalogue
        )
        if flag is not None:
            flags.append(
                Flag(flag.kind, f"group {name}: {flag.message}", {**flag.data, "group": name})
            )
    return flags


def group_realism_flags(
    design: GroupDesign,
    values: np.ndarray,
    band: tuple[float, float],
    M: np.ndarray,
    location,
    label: str,
) -> list[Flag]:
    """``negligible`` and ``device_mode_outside_band`` of every group's network, each
    message naming its group.

    Parameters
    ----------
    design, values: the design and its element values (qualified order).
    band: the cost's frequency band (Hz); ``label`` its name.
    M: the model's mass matrix; ``location`` the groups' location
        (:class:`lmopt.dynamics.group_location.GroupedLocation`).
    """
    out = []
    for g, (name, net, part) in enumerate(
        zip(design.groups, design.networks, design.split(values), strict=True)
    ):
        if net.tree is None:
            continue
        mass = device_mass(M, location.parts[g].U)
        for f in negligible_flags(net, part, band, mass, label) + device_mode_flags(
            net, part, band, label
        ):
            out.append(Flag(f.kind, f"group {name}: {f.message}", {**f.data, "group": name}))
    return out
