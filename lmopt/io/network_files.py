"""Network files: read one, build the catalogue of a config's network paths, resolve names."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

from lmopt.config import (
    NetworkRef,
    read_yaml,
)
from lmopt.config.names import check_name
from lmopt.devices.networks import (
    ELEMENT_DEFAULTS,
    MAX_ELEMENT_VALUE,
    Element,
    Network,
    network_from_mapping,
)
from lmopt.errors import InputError, one_of


def read_network_file(path: Path) -> Network:
    """One network definition file (YAML) -> :class:`Network`."""
    data, _ = read_yaml(path, what="network")
    return network_from_mapping(data, source=str(path), name=path.stem)


def network_catalogue(paths: Sequence[Path]) -> dict[str, Network]:
    """Every network in the ``*.yaml`` files of ``paths``; the first folder wins a name."""
    found: dict[str, Network] = {}
    for folder in paths:
        if not Path(folder).is_dir():
            continue
        for f in sorted(Path(folder).glob("*.y*ml")):
            net = read_network_file(f)
            found.setdefault(net.name, net)
    return found


def resolve_networks(
    refs: Sequence[NetworkRef], paths: Sequence[Path], cfg_file: Path
) -> list[Network]:
    catalogue: dict[str, Network] | None = None
    nets: list[Network] = []
    for ref in refs:
        if ref.enumerate is not None:
            continue  # expanded below, once the listed networks are known
        if ref.inline is not None:
            try:
                net = network_from_mapping(ref.inline, source=str(cfg_file))
            except InputError as exc:
                key = f"{ref.key}.{exc.key}" if exc.key else ref.key
                raise InputError(exc.message, file=exc.file, key=key) from None
        elif ref.file is not None:
            if not ref.file.is_file():
                raise InputError("network file not found", file=str(ref.file), key=ref.key)
            net = read_network_file(ref.file)
        else:
            if catalogue is None:
                catalogue = network_catalogue(paths)
            if ref.name not in catalogue:
                where = ", ".join(str(p) for p in paths)
                raise InputError(
                    f"no network named '{ref.name}' in {where}; "
                    f"expected {one_of(ref.name or '', catalogue)}",
                    file=str(cfg_file),
                    key=ref.key,
                )
            net = catalogue[ref.name]
        where = str(cfg_file) if ref.file is None and ref.inline is not None else net.source
        check_name(net.name, "network", file=where or str(cfg_file), key=ref.key)
        for el in net.elements:
            check_name(el.name, f"element (network {net.name})", file=where, key=ref.key)
            big = max(el.value, el.upper)
            if big > MAX_ELEMENT_VALUE:
                raise InputError(
                    f"element {el.name} of network {net.name}: {big:g} (value or upper bound) "
                    f"is beyond the limit {MAX_ELEMENT_VALUE:g} for element values (N/m, Ns/m, kg)",
                    file=where,
                    key=f"{ref.key}.elements.{el.name}" if ref.inline is not None else ref.key,
                )
        if any(n.name == net.name for n in nets):
            raise InputError(
                f"network '{net.name}' is listed twice", file=str(cfg_file), key=ref.key
            )
        nets.append(net)
    for i, ref in enumerate(refs):
        if ref.enumerate is None:
            continue
        pw = ref.enumerate.parallel_with
        element = None
        if isinstance(pw, str):
            if catalogue is None:
                catalogue = network_catalogue(paths)
            element = parallel_element(pw, [*nets, *catalogue.values()])
        try:
            found = ref.enumerate.networks(element)
        except InputError as exc:
            key = f"{ref.key}.enumerate" + (f".{exc.key}" if exc.key else "")
            raise InputError(exc.message, file=str(cfg_file), key=key) from None
        clash = sorted({n.name for n in found} & {n.name for n in nets})
        if clash:
            raise InputError(
                f"networks {clash} are both listed and enumerated: rename the listed ones",
                file=str(cfg_file),
                key=ref.key,
            )
        at = sum(1 for r in refs[:i] if r.enumerate is None)
        nets[at:at] = found
    return nets


def parallel_element(name: str, networks: Iterable[Network]) -> Element:
    """The spring ``name`` for ``parallel_with``: from the first network that has it.

    Its value and bounds come from the first of ``networks`` (the listed ones,
    then the catalogue's) with an element of that name, else the default
    spring of :data:`lmopt.devices.networks.ELEMENT_DEFAULTS`.
    """
    for net in networks:
        for e in net.elements:
            if e.name == name:
                return e
    value, lo, hi = ELEMENT_DEFAULTS["spring"]
    return Element(name, "spring", value, lo, hi, "parallel spring")
