"""Element and network names in the optimisation section, checked against the run's networks.

``optimisation.fixed`` and ``optimisation.bounds`` apply to every network of the run
that has the element; ``per_network`` names networks of the run and their elements.
A name that matches nothing is a typo (``fixed: [k_yy]``) that would otherwise pass
silently: it is an :class:`~lmopt.errors.InputError` naming the key and the nearest
valid name. A common ``fixed`` or ``bounds`` entry for an element that only networks of
the config's network folders outside this run have (``bounds: {b_s2: ...}`` in a run
cut down to ``networks: [L1]``) is no typo: it is logged, not refused.
(``baseline.values`` is checked against the baseline network where it is read,
:func:`lmopt.model.setup.baseline_design`.)
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

from lmopt.config.load import Config
from lmopt.config.schema import ElementOverrides
from lmopt.devices.networks import Network
from lmopt.errors import InputError, one_of

__all__ = ["check_element_names"]

LOG = logging.getLogger("lmopt")


def check_element_names(
    config: Config, networks: Sequence[Network], known: Sequence[str] = ()
) -> None:
    """Raise InputError for a name under ``optimisation`` that no network of the run has.

    Parameters
    ----------
    config:
        The validated configuration.
    networks:
        Every network of the run (named, from files, inline and enumerated).
    known:
        The element names of the networks in the config's network folders; a common
        entry naming one of them (but no network of the run) is logged, not refused.

    Raises
    ------
    InputError
        ``optimisation.fixed`` or ``optimisation.bounds`` naming an element that no
        network has; ``optimisation.per_network`` naming a network that is not in the
        run, or an element that network does not have. The message gives the nearest
        valid name.
    """
    opt = config.optimisation
    if opt is None:
        return
    run_elements = list(dict.fromkeys(n for net in networks for n in net.element_names))
    _check_overrides(
        config, opt.common, "optimisation", run_elements, "no network of the run", known
    )
    by_name = {net.name: net for net in networks}
    for name, overrides in opt.per_network.items():
        key = f"optimisation.per_network.{name}"
        if name not in by_name:
            raise InputError(
                f"'{name}' is not a network of this run; expected {one_of(name, list(by_name))}",
                file=str(config.path),
                key=key,
            )
        net = by_name[name]
        _check_overrides(config, overrides, key, net.element_names, f"network {name}")


def _check_overrides(
    config: Config,
    overrides: ElementOverrides,
    key: str,
    elements: Sequence[str],
    who: str,
    known: Sequence[str] = (),
) -> None:
    for what, names in (("fixed", overrides.fixed), ("bounds", overrides.bounds)):
        for name in names:
            if name not in elements and name in known:
                LOG.info(
                    f"{config.path}: {key}.{what} names '{name}', which no network of this run "
                    "has (networks outside the run do): it applies to none here"
                )
            elif name not in elements:
                raise InputError(
                    f"{who} has an element '{name}'; expected {one_of(name, list(elements))}",
                    file=str(config.path),
                    key=f"{key}.{what}" + (f".{name}" if what == "bounds" else ""),
                )
