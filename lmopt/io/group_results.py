"""What the results hold for a design of several device groups, and reading it back.

A design's results group (named ``primary=PK+secondary=L2``) holds, under ``extra``:

* ``group_names``: the groups, in configuration order;
* ``group_networks``, ``group_expressions``: the network each group holds;
* ``baseline_group_networks``: the baseline design's network of each group;
* ``admittance_num_<group>``, ``admittance_den_<group>`` (and ``baseline_...``): each
  group's ``Y_g(s) = num(s) / den(s)`` (Ns/m, s in rad/s, highest power first) at the
  optimum (and the baseline).

The group's attributes ``groups`` and ``group_networks`` repeat the first two, so a
reader finds which network each group holds without reading datasets. The single
``admittance`` group of a one-group result is absent.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.devices.group_design import GroupDesign, GroupedAdmittance


def group_extra(
    design: GroupDesign,
    adm: GroupedAdmittance,
    baseline: GroupDesign,
    baseline_adm: GroupedAdmittance,
) -> dict[str, np.ndarray]:
    """The ``extra`` arrays of a grouped design's result (see the module docstring)."""
    out: dict[str, np.ndarray] = {
        "group_names": np.array(design.groups, dtype=str),
        "group_networks": np.array([n.name for n in design.networks], dtype=str),
        "group_expressions": np.array([n.expression for n in design.networks], dtype=str),
        "baseline_group_networks": np.array([n.name for n in baseline.networks], dtype=str),
    }
    for g, a, b in zip(design.groups, adm.parts, baseline_adm.parts, strict=True):
        out[f"admittance_num_{g}"] = np.asarray(a.num, dtype=float)
        out[f"admittance_den_{g}"] = np.asarray(a.den, dtype=float)
        out[f"baseline_admittance_num_{g}"] = np.asarray(b.num, dtype=float)
        out[f"baseline_admittance_den_{g}"] = np.asarray(b.den, dtype=float)
    return out


def is_group_result(extra: Mapping[str, np.ndarray]) -> bool:
    """Whether a result's ``extra`` is that of a grouped design."""
    return "group_names" in extra


def group_admittances(
    extra: Mapping[str, np.ndarray], baseline: bool = False
) -> dict[str, Admittance]:
    """Each group's ``Y_g(s)`` at the optimum (or the baseline) from a result's ``extra``."""
    pre = "baseline_" if baseline else ""
    return {
        str(g): Admittance.from_coefficients(
            np.asarray(extra[f"{pre}admittance_num_{g}"], dtype=float),
            np.asarray(extra[f"{pre}admittance_den_{g}"], dtype=float),
        )
        for g in _names(extra["group_names"])
    }


def _names(a) -> list[str]:
    return [x.decode() if isinstance(x, bytes) else str(x) for x in np.atleast_1d(a)]


def group_networks(extra: Mapping[str, np.ndarray]) -> dict[str, str]:
    """``{group: network name}`` of a grouped result."""
    return dict(zip(_names(extra["group_names"]), _names(extra["group_networks"]), strict=True))
