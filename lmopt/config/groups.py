"""The ``groups:`` section: several groups of identical devices, one network per group.

``location:`` with ``networks:`` is one group of devices. A configuration may give
``groups:`` instead, a list of groups, each with

* ``name``: the group's name, qualifying its element and device names
  (``secondary.c_s``, ``secondary.device1``);
* ``location``: where its devices act (``V``, ``Lm`` or ``devices``, as ``location:``);
* ``networks``: its candidate networks (names, files, definitions, ``{enumerate}``);
* ``fixed``, ``bounds``, ``start``: element settings of its networks, as under
  ``optimisation`` (element names without the group's prefix);
* ``baseline``: its baseline network and values, as ``baseline:``.

A design is one network per group; a run searches the product of the groups'
network lists (at most :data:`lmopt.config.limits.MAX_DESIGNS` designs, checked once the
lists are resolved).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from lmopt.config.context import Context
from lmopt.config.limits import MAX_GROUPS
from lmopt.config.names import check_name
from lmopt.config.schema import BaselineConfig, ElementOverrides, LocationConfig, NetworkRef
from lmopt.devices.group_design import DESIGN_SEPARATOR, GROUP_SEPARATOR, PART_SEPARATOR

GROUP_KEYS = frozenset({"name", "location", "networks", "fixed", "bounds", "start", "baseline"})
"""The keys of one group."""

RESERVED = (GROUP_SEPARATOR, DESIGN_SEPARATOR, PART_SEPARATOR)
"""Characters a group name cannot hold: they join group, element and design names."""


@dataclass(frozen=True)
class GroupConfig:
    """One group of identical devices: where they act, their networks and settings.

    ``key`` is the group's place in the file (``groups[1]``), for messages.
    """

    name: str
    location: LocationConfig
    networks: list[NetworkRef]
    overrides: ElementOverrides = field(default_factory=ElementOverrides)
    baseline: BaselineConfig = field(default_factory=BaselineConfig)
    key: str = "groups"


def parse_groups(ctx: Context, value: Any, parse_location, parse_networks, parse_baseline):
    """The validated groups of ``groups:``.

    ``parse_location(value, prefix)``, ``parse_networks(value, key)`` and
    ``parse_baseline(value, key)`` are the single-group parsers of
    :mod:`lmopt.config.load`, given each group's key path.

    Raises
    ------
    InputError
        Not a non-empty list of mappings, an unknown key, a missing ``name``,
        ``location`` or ``networks``, a name reused or holding ``.``, ``+`` or ``=``,
        more than :data:`~lmopt.config.limits.MAX_GROUPS` groups.
    """
    from lmopt.config.optimisation import _overrides

    if not isinstance(value, list) or not value:
        raise ctx.fail(
            "groups", "expected a list of groups, each {name, location, networks, bounds, ...}"
        )
    ctx.count(value, "groups", MAX_GROUPS)
    out: list[GroupConfig] = []
    seen: dict[str, int] = {}
    for i, item in enumerate(value):
        key = f"groups[{i}]"
        m = ctx.mapping(item, key, set(GROUP_KEYS), required={"name", "location", "networks"})
        name = check_name(
            ctx.string(m["name"], f"{key}.name"), "group", file=str(ctx.file), key=f"{key}.name"
        )
        bad = [c for c in RESERVED if c in name]
        if bad:
            raise ctx.fail(
                f"{key}.name",
                f"group name '{name}' holds '{bad[0]}', which joins group, element and design "
                "names; use letters, digits, '_' or '-'",
            )
        if name in seen:
            raise ctx.fail(
                f"{key}.name", f"group name '{name}' is used twice (also groups[{seen[name]}])"
            )
        seen[name] = i
        if m["networks"] is None or m["networks"] == []:
            raise ctx.fail(f"{key}.networks", "a group needs at least one network")
        over = _overrides(ctx, {k: m[k] for k in ("fixed", "bounds", "start") if k in m}, key)
        out.append(
            GroupConfig(
                name=name,
                location=parse_location(m["location"], f"{key}.location"),
                networks=parse_networks(m["networks"], f"{key}.networks"),
                overrides=over,
                baseline=parse_baseline(m.get("baseline"), f"{key}.baseline"),
                key=key,
            )
        )
    return tuple(out)


def check_exclusive(ctx: Context, top: Mapping) -> None:
    """``groups:`` replaces ``location:``, ``networks:`` and ``baseline:``: refuse a mix."""
    for k in ("location", "networks", "baseline"):
        if k in top:
            raise ctx.fail(
                k,
                f"'{k}' and 'groups' are both given; with 'groups' each group has its own "
                f"'{k}' (groups[i].{k}): move it into a group or drop 'groups'",
            )
