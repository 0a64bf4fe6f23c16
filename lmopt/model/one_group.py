"""One group of devices from the configuration: its location matrix and its baseline.

:func:`build_location` turns a ``location:`` (or a group's ``location``) into a
:class:`~lmopt.dynamics.location.LocationMatrix`, checked against the model;
:func:`baseline_design` picks the network and values improvements are measured against.
Both serve :mod:`lmopt.model.setup` (one group) and :mod:`lmopt.model.group_setup`
(each of several groups).
"""

from __future__ import annotations

import numpy as np

from lmopt.config import Config, MatrixSource
from lmopt.devices.networks import Network
from lmopt.dynamics import location as loc_mod
from lmopt.dynamics.location import LocationMatrix
from lmopt.errors import InputError, one_of
from lmopt.io.matrices import read_matrix
from lmopt.io.network_files import network_catalogue
from lmopt.model.exported import ExportedModel

__all__ = ["baseline_design", "build_location"]


def _read(src: MatrixSource) -> np.ndarray:
    return read_matrix(src.file, src.variable, key=src.key)


def build_location(
    config: Config, model: ExportedModel, lc=None, prefix: str = "location"
) -> LocationMatrix:
    """The location matrix ``lc`` (default ``config.location``) describes; ``prefix`` its key."""
    lc = lc or config.location
    try:
        if lc.kind == "devices":
            return loc_mod.from_devices(lc.devices, model.dof_names)
        A = _read(lc.source)
        if A.shape[0] != model.n:
            raise InputError(
                f"has {A.shape[0]} rows but the model has {model.n} DOFs "
                f"(expected {'n x m' if lc.kind == 'V' else 'n x n'} with n = {model.n})"
            )
        if lc.kind == "V":
            return loc_mod.from_v(A, lc.device_names)
        return loc_mod.from_lm(A, method=lc.decomposition, rank_tol=lc.rank_tol)
    except InputError as exc:
        file = str(lc.source.file) if lc.source else str(config.path)
        key = lc.source.key if lc.source else f"{prefix}.devices"
        raise exc.located(file=file, key=key) from None


def baseline_design(
    config: Config, networks: list[Network], bc=None, prefix: str = "baseline"
) -> tuple[Network, np.ndarray]:
    """The design improvements are measured against (default: first network at defaults);
    ``bc`` (default ``config.baseline``) at key ``prefix``."""
    bc = bc or config.baseline
    net = networks[0]
    if bc.network is not None:
        match = [n for n in networks if n.name == bc.network]
        if match:
            net = match[0]
        else:
            catalogue = network_catalogue(config.network_paths)
            if bc.network not in catalogue:
                raise InputError(
                    f"baseline network '{bc.network}' is neither listed under 'networks' nor "
                    "found in the network folders; expected "
                    + one_of(
                        bc.network, dict.fromkeys([n.name for n in networks] + sorted(catalogue))
                    ),
                    file=str(config.path),
                    key=f"{prefix}.network",
                )
            net = catalogue[bc.network]
    try:
        values = net.values_vector(bc.values)
    except KeyError as exc:
        name = str(exc.args[0])
        raise InputError(
            f"network {net.name} has no element '{name}'; expected "
            f"{one_of(name, net.element_names)}",
            file=str(config.path),
            key=f"{prefix}.values.{name}",
        ) from None
    return net, values
