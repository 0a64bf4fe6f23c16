"""Report data of a design of several device groups: each group's ``Y_g(s)``.

A grouped result stores one admittance per group (:mod:`lmopt.io.group_results`); the
report draws one Bode plot per group (optimum against the baseline's network of that
group) and writes each group's formula.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lmopt.devices.admittance import Admittance
from lmopt.io.group_results import group_admittances, group_networks, is_group_result
from lmopt.report.data import BodeData

__all__ = ["group_admittance_list", "group_bode_data", "is_grouped_result"]


def is_grouped_result(net: Any) -> bool:
    """Whether a stored network is a design of several device groups."""
    return is_group_result(getattr(net, "extra", {}) or {})


def group_admittance_list(net: Any) -> list[tuple[str, str, Admittance, Admittance]]:
    """``(group, network, Y_g at the optimum, Y_g of the baseline)`` for every group."""
    opt, base = group_admittances(net.extra), group_admittances(net.extra, baseline=True)
    nets = group_networks(net.extra)
    return [(g, nets[g], opt[g], base[g]) for g in opt]


def group_bode_data(net: Any, f_hz: np.ndarray | None = None) -> list[BodeData]:
    """One :class:`~lmopt.report.data.BodeData` per group, on the stored response's band
    (or 0.1-100 Hz) unless ``f_hz`` (Hz) is given."""
    if f_hz is None:
        band = net.frequency_hz if net.frequency_hz is not None else np.array([0.1, 100.0])
        f_hz = np.logspace(np.log10(band.min()), np.log10(band.max()), 300)
    f_hz = np.asarray(f_hz, dtype=float)
    s = 2j * np.pi * f_hz
    base_nets = [
        x.decode() if isinstance(x, bytes) else str(x)
        for x in np.atleast_1d(net.extra["baseline_group_networks"])
    ]
    return [
        BodeData(f_hz, opt(s), base(s), f"{g}: {nw}", f"{g}: {bn}")
        for (g, nw, opt, base), bn in zip(group_admittance_list(net), base_nets, strict=True)
    ]
