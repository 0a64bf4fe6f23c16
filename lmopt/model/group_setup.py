"""The setup of a configuration with device groups: the groups' location and the designs.

:func:`build_group_location` puts the groups' location matrices side by side
(:class:`~lmopt.dynamics.group_location.GroupedLocation`); :func:`group_designs` resolves
each group's networks and forms the product of the lists, one
:class:`~lmopt.devices.group_design.GroupDesign` per combination (the first group's
network changing slowest), with the baseline design of every group's baseline.
"""

from __future__ import annotations

import itertools
import logging
import math

import numpy as np

from lmopt.config import Config
from lmopt.config.limits import MAX_DESIGNS
from lmopt.config.names import check_name
from lmopt.config.schema import ElementOverrides
from lmopt.devices.group_design import GroupDesign, qualified
from lmopt.dynamics.group_location import GroupedLocation, grouped_location
from lmopt.errors import InputError, one_of
from lmopt.io.network_files import network_catalogue, resolve_networks
from lmopt.model.exported import ExportedModel
from lmopt.model.one_group import baseline_design, build_location

LOG = logging.getLogger("lmopt")


def build_group_location(config: Config, model: ExportedModel) -> GroupedLocation:
    """Every group's location matrix (each checked as ``location:`` is), side by side."""
    parts = [build_location(config, model, g.location, f"{g.key}.location") for g in config.groups]
    return grouped_location([g.name for g in config.groups], parts)


def qualified_overrides(group) -> ElementOverrides:
    """A group's ``fixed``, ``bounds`` and ``start`` with the group's element names qualified
    (``k_y`` of group ``secondary`` -> ``secondary.k_y``)."""
    ov = group.overrides
    return ElementOverrides(
        fixed={qualified(group.name, k): v for k, v in ov.fixed.items()},
        bounds={qualified(group.name, k): v for k, v in ov.bounds.items()},
        start={qualified(group.name, k): v for k, v in ov.start.items()},
    )


def _check_overrides(config: Config, group, networks) -> None:
    """Every element a group's ``fixed``, ``bounds`` or ``start`` names is in one of its
    networks; one that only networks of the config's network folders outside the run have
    (a group cut down to ``[L1]`` keeping ``b_s2``'s bound) is logged, not refused."""
    known = {e.name for n in networks for e in n.elements}
    ov = group.overrides
    folders = None
    for part, names in (("fixed", ov.fixed), ("bounds", ov.bounds), ("start", ov.start)):
        for nm in names:
            if nm in known:
                continue
            if folders is None:
                folders = {e.name for n in network_catalogue(config.network_paths).values()
                           for e in n.elements}  # fmt: skip
            if nm in folders:
                LOG.info(
                    f"{config.path}: {group.key}.{part} names '{nm}', which no network of "
                    f"group '{group.name}' has (networks outside the run do): it applies to "
                    "none here"
                )
                continue
            raise InputError(
                f"no network of group '{group.name}' has an element '{nm}'; expected "
                + one_of(nm, sorted(known)),
                file=str(config.path),
                key=f"{group.key}.{part}.{nm}",
            )


def group_designs(
    config: Config, location: GroupedLocation
) -> tuple[list[GroupDesign], GroupDesign, np.ndarray]:
    """The designs (the product of the groups' networks), the baseline design and its values.

    Raises
    ------
    InputError
        A group's network that cannot be resolved, an element setting no network of the
        group has, more than :data:`~lmopt.config.limits.MAX_DESIGNS` designs, or a design
        name beyond the name length limit.
    """
    lists, bases = [], []
    for g in config.groups:
        nets = resolve_networks(g.networks, config.network_paths, config.path)
        _check_overrides(config, g, nets)
        lists.append(nets)
        bases.append(baseline_design(config, nets, g.baseline, f"{g.key}.baseline"))
    count = math.prod(len(n) for n in lists)
    if count > MAX_DESIGNS:
        sizes = " x ".join(
            f"{len(n)} ({g.name})" for n, g in zip(lists, config.groups, strict=True)
        )
        raise InputError(
            f"the groups' networks make {sizes} = {count} designs, beyond the limit "
            f"{MAX_DESIGNS} (lmopt.config.limits.MAX_DESIGNS); search fewer networks per group",
            file=str(config.path),
            key="groups",
        )
    names = tuple(g.name for g in config.groups)
    cols = location.columns
    designs = [GroupDesign(names, combo, cols) for combo in itertools.product(*lists)]
    for d in designs:
        check_name(d.name, "design", file=str(config.path), key="groups")
    base = GroupDesign(names, tuple(b[0] for b in bases), cols)
    values = np.concatenate([b[1] for b in bases])
    return designs, base, values
