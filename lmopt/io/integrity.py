"""Checksums of results files: one over the whole file, one per dataset and attribute.

Every results file and part file is written whole from memory
(:func:`lmopt.io.safe_files.written_from_memory`), and readers verify what it holds:

The file
    Its first :data:`HEADER_SIZE` bytes are an HDF5 *user block* (HDF5, h5py and
    MATLAB skip it and find the superblock after it) holding a text header::

        lmopt-checksums 1
        crc32 1c291ca3
        length 2128
        header 0b1e5a4c

    ``crc32`` and ``length`` cover every byte after the header; ``header`` is the
    CRC-32 of the lines above it. One pass over the file (zlib's CRC-32, about
    2 GB/s here) proves it is byte for byte what lmopt wrote: the fast path of
    every read, including ``lmopt compare``'s read of the summary index.
The objects
    Each network group carries an attribute ``checksums``, a JSON text
    ``{"v": 1, "crc32": {item: hex}}`` with one entry per attribute (``@best_cost``,
    ``stages/0_global@status``) and per dataset (``best_values``: its dtype, shape,
    bytes and attributes), the whole tree below the group included; the root carries
    the same for its attributes and ``/config``, and ``/summary_index`` an attribute
    ``checksum`` over its bytes. When the file's check fails, these name what is
    damaged (the network and the dataset or attribute, or an item that is missing or
    was added), and a salvaging read takes the networks whose every item verifies.
The additions
    The groups other commands add to a results file (:data:`ADDITIONS`: ``/nonlinear``
    of ``lmopt nonlinear``, ``/ceiling`` of ``lmopt ceiling``) carry the same
    ``checksums`` attribute over their tree, so damage to them is named as theirs, not
    as damage outside every network.

Why not HDF5's Fletcher32 filter: it covers the raw data of chunked datasets only, not
attributes (``best_cost`` edited into a string), not a deleted dataset, not the
summary copies ``compare`` reads; and it makes every small dataset chunked.
CRC-32 detects accidental damage (every burst of up to 32 bits, other damage but for
a chance of 2^-32); like any unkeyed digest it is no defence against someone who
rewrites the checksums too.

A file whose superblock starts at byte 0 has no header: it was written by an older
lmopt and reads as before, with a warning that its damage cannot be detected.
"""

from __future__ import annotations

import json
import logging
import os
import re
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import h5py
import numpy as np

__all__ = [
    "ADDITIONS",
    "CHECKSUM_ATTR",
    "HEADER_SIZE",
    "MANIFEST_ATTR",
    "Damage",
    "FileCheck",
    "Findings",
    "check_file",
    "damaged_parts",
    "file_header",
    "locate",
    "manifest",
    "stamp",
    "stamp_dataset",
    "verify",
    "verify_dataset",
]

HEADER_SIZE = 512
"""Bytes of the header before the HDF5 superblock (the smallest HDF5 user block)."""

MAGIC = b"lmopt-checksums 1\n"
"""The first line of the header."""

MANIFEST_ATTR = "checksums"
"""The attribute of a network group (and of the root) holding its items' checksums."""

CHECKSUM_ATTR = "checksum"
"""The attribute of ``/summary_index`` holding the CRC-32 of its bytes."""

ADDITIONS = {"nonlinear": "the nonlinear check", "ceiling": "the ceiling"}
"""The groups at the root that other commands add, with their manifests: name -> what
they hold (how a damage names them)."""

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
LOG = logging.getLogger("lmopt")
_CHUNK = 1 << 22


def _crc(data: bytes | memoryview, crc: int = 0) -> int:
    return zlib.crc32(data, crc) & 0xFFFFFFFF


# ----------------------------------------------------------------------------- the file


def file_header(image: memoryview | bytes) -> bytes:
    """The :data:`HEADER_SIZE` bytes written before ``image`` (an HDF5 file's bytes)."""
    body = MAGIC + f"crc32 {_crc(image):08x}\nlength {len(image)}\n".encode("ascii")
    body += f"header {_crc(body):08x}\n".encode("ascii")
    return body + b"\0" * (HEADER_SIZE - len(body))


@dataclass
class FileCheck:
    """The outcome of :func:`check_file`.

    ``status``: ``"verified"`` (every byte as written), ``"absent"`` (no header: an older
    lmopt's file) or ``"damaged"`` (``problem`` says how).
    """

    status: str
    problem: str = ""


def _parse_header(head: bytes) -> tuple[int, int] | None:
    if not head.startswith(MAGIC):
        return None
    text = head.rstrip(b"\0")
    lines = text.split(b"\n")
    try:
        crc_line, length_line, header_line = lines[1], lines[2], lines[3]
        body = MAGIC + crc_line + b"\n" + length_line + b"\n"
        if header_line != f"header {_crc(body):08x}".encode("ascii"):
            return None
        if not (crc_line.startswith(b"crc32 ") and length_line.startswith(b"length ")):
            return None
        return int(crc_line[6:], 16), int(length_line[7:])
    except (IndexError, ValueError):
        return None


def _descriptor(source: h5py.File | str | os.PathLike[str]) -> tuple[int, bool]:
    """A file descriptor to read ``source`` through, and whether it is ours to close."""
    if isinstance(source, h5py.File):
        try:
            fd = int(source.id.get_vfd_handle())
            os.fstat(fd)
            return fd, False
        except (OSError, ValueError, TypeError):
            source = source.filename
    return os.open(os.fspath(source), os.O_RDONLY | getattr(os, "O_CLOEXEC", 0)), True


def check_file(source: h5py.File | str | os.PathLike[str]) -> FileCheck:
    """Whether a results or part file is byte for byte what lmopt wrote.

    ``source`` is an open :class:`h5py.File` (read through its own descriptor, so the
    bytes checked are the ones it reads even if the path is replaced meanwhile) or a path.
    """
    fd, close = _descriptor(source)
    try:
        size = os.fstat(fd).st_size
        head = os.pread(fd, HEADER_SIZE, 0)
        if head[:8] == HDF5_SIGNATURE:
            return FileCheck("absent")
        parsed = _parse_header(head)
        if parsed is None:
            return FileCheck(
                "damaged", "its checksum header (the first 512 bytes of the file) is damaged"
            )
        crc, length = parsed
        if size - HEADER_SIZE != length:
            return FileCheck(
                "damaged",
                f"it holds {size - HEADER_SIZE} bytes after its header where {length} were "
                "written (truncated or extended)",
            )
        got, offset = 0, HEADER_SIZE
        while offset < size:
            block = os.pread(fd, min(_CHUNK, size - offset), offset)
            if not block:
                break
            got = _crc(block, got)
            offset += len(block)
        if got != crc:
            return FileCheck(
                "damaged",
                f"its bytes do not match the file's checksum (CRC-32 {got:08x}, written {crc:08x})",
            )
        return FileCheck("verified")
    finally:
        if close:
            os.close(fd)


# ----------------------------------------------------------------------------- the objects


def _value_bytes(value: Any) -> bytes:
    """Canonical bytes of an attribute or dataset value as h5py returns it."""
    if isinstance(value, str):
        return b"s" + value.encode("utf-8", "surrogatepass")
    if isinstance(value, bytes):
        return b"b" + value
    if isinstance(value, h5py.Empty):
        return b"e" + str(value.dtype).encode("ascii")
    array = np.asarray(value)
    head = f"{array.dtype.str}{array.shape}".encode("ascii")
    if array.dtype.kind == "O":
        parts = [_value_bytes(v) for v in array.reshape(-1)]
        return b"O" + head + b"".join(len(p).to_bytes(8, "little") + p for p in parts)
    return b"a" + head + np.ascontiguousarray(array).tobytes()


def _read(oid: Any) -> bytes:
    """Canonical bytes of a low-level attribute or dataset identifier's value."""
    if oid.shape is None:  # an empty dataspace
        return b"e" + str(oid.dtype).encode("ascii")
    out = np.empty(oid.shape, dtype=oid.dtype)
    if isinstance(oid, h5py.h5a.AttrID):
        oid.read(out)
    else:
        oid.read(h5py.h5s.ALL, h5py.h5s.ALL, out)
    return _value_bytes(out)


def _attrs_bytes(oid: Any, skip: str | None = None) -> Iterator[tuple[str, bytes]]:
    """``(name, bytes)`` of every attribute of an object, in name order (low-level reads:
    three to five times faster than h5py's attribute manager)."""
    for index in range(h5py.h5a.get_num_attrs(oid)):
        attr = h5py.h5a.open(oid, index=index, index_type=h5py.h5.INDEX_NAME)
        name = attr.name.decode("utf-8", "surrogateescape")
        if name != skip:
            yield name, _read(attr)


def _dataset_crc(did: Any) -> int:
    crc = _crc(_read(did))
    for name, data in _attrs_bytes(did):
        crc = _crc(name.encode("utf-8", "surrogateescape") + b"=" + data, crc)
    return crc


def manifest(obj: h5py.Group, *, root: bool = False) -> dict[str, str]:
    """``{item: crc32 hex}`` of a network group's tree (``root``: the file's attributes and
    ``/config`` only); an item that cannot be read gets the text ``"unreadable: ..."``."""
    items: dict[str, str] = {}
    gid = obj["/"].id if isinstance(obj, h5py.File) else obj.id

    def unreadable(exc: BaseException) -> str:
        return "unreadable: " + " ".join(str(exc).split())[:120]

    def attrs(prefix: str, oid: Any, skip: str | None = None) -> None:
        try:
            pairs = list(_attrs_bytes(oid, skip))
        except Exception as exc:  # any failure of HDF5 on damaged data
            items[f"{prefix}@"] = unreadable(exc)
            return
        for name, data in pairs:
            items[f"{prefix}@{name}"] = f"{_crc(data):08x}"

    def dataset(name: str, did: Any) -> None:
        try:
            items[name] = f"{_dataset_crc(did):08x}"
        except Exception as exc:
            items[name] = unreadable(exc)

    attrs("", gid, MANIFEST_ATTR)
    if root:
        try:
            has_config = gid.links.exists(b"config")
        except Exception:  # a damaged root group: reported as an unreadable /config
            has_config = True
        if has_config:
            try:
                dataset("config", h5py.h5o.open(gid, b"config"))
            except Exception as exc:
                items["config"] = unreadable(exc)
        return items
    names: list[bytes] = []
    try:
        h5py.h5o.visit(gid, names.append)
    except Exception as exc:
        items["/"] = unreadable(exc)
    for raw in sorted(names):
        name = raw.decode("utf-8", "surrogateescape")
        try:
            oid = h5py.h5o.open(gid, raw)
        except Exception as exc:
            items[name] = unreadable(exc)
            continue
        if isinstance(oid, h5py.h5d.DatasetID):
            dataset(name, oid)
        else:
            attrs(name, oid)
    return items


def stamp(obj: h5py.Group, *, root: bool = False) -> None:
    """Write the :data:`MANIFEST_ATTR` attribute of a network group (or of the root)."""
    text = json.dumps({"v": 1, "crc32": manifest(obj, root=root)}, separators=(",", ":"))
    obj.attrs.create(MANIFEST_ATTR, text, dtype=h5py.string_dtype("utf-8"))


def _describe(item: str) -> str:
    if item in ("", "/"):
        return "its tree of groups"
    if "@" in item:
        where, _, name = item.partition("@")
        if not name:
            return f"the attributes of {where or 'the group'}"
        return f"attribute {name}" + (f" of {where}" if where else "")
    return f"dataset {item}"


@dataclass
class Damage:
    """What a check found: ``network`` (None: the file's root, config or index, or the
    addition ``group``), and the items that are damaged, missing or unexpected, described."""

    network: str | None
    problems: list[str] = field(default_factory=list)
    group: str | None = None
    """One of :data:`ADDITIONS` when the damage lies in it."""

    def text(self) -> str:
        if self.network is not None:
            who = f"network {self.network} (networks/{self.network})"
        elif self.group is not None:
            who = f"{ADDITIONS.get(self.group, 'the group')} (/{self.group})"
        else:
            who = "the file"
        shown = "; ".join(self.problems[:4])
        more = f"; and {len(self.problems) - 4} more" if len(self.problems) > 4 else ""
        return f"{who}: {shown}{more}"


def verify(obj: h5py.Group, *, root: bool = False) -> list[str] | None:
    """The problems of a group (or the root) against its :data:`MANIFEST_ATTR`: ``[]`` when
    every item verifies, ``None`` when it has no manifest (an older lmopt's group)."""
    try:
        if MANIFEST_ATTR not in obj.attrs:
            return None
        stored = json.loads(str(obj.attrs[MANIFEST_ATTR]))["crc32"]
        if not isinstance(stored, dict):
            raise ValueError("not a mapping")
    except Exception as exc:
        return [f"its checksums attribute is unreadable ({' '.join(str(exc).split())[:80]})"]
    now = manifest(obj, root=root)
    problems = []
    for item, crc in stored.items():
        if item not in now:
            problems.append(f"{_describe(item)} is missing")
        elif now[item] != crc:
            how = now[item] if now[item].startswith("unreadable") else "does not match its checksum"
            problems.append(f"{_describe(item)} {how}")
    problems += [f"{_describe(item)} was added after writing" for item in now if item not in stored]
    return problems


def stamp_dataset(ds: h5py.Dataset) -> None:
    """Write the :data:`CHECKSUM_ATTR` attribute of a dataset (its bytes)."""
    ds.attrs[CHECKSUM_ATTR] = f"{_crc(_value_bytes(ds[()])):08x}"


def verify_dataset(ds: h5py.Dataset) -> bool | None:
    """Whether a dataset's bytes match its :data:`CHECKSUM_ATTR` (None: it has none)."""
    try:
        if CHECKSUM_ATTR not in ds.attrs:
            return None
        return str(ds.attrs[CHECKSUM_ATTR]) == f"{_crc(_value_bytes(ds[()])):08x}"
    except Exception:
        return False


def locate(f: h5py.File) -> list[Damage]:
    """Every damaged item of a results or part file, by network (the slow path, taken when
    :func:`check_file` fails): the root's attributes and ``/config``, ``/summary_index``,
    the :data:`ADDITIONS` that carry a manifest, and every complete network group against
    its manifest.

    A network group that cannot be opened is damaged; when ``/networks`` itself cannot be
    listed, that is the one damage returned (no network can be told from another).
    """
    out: list[Damage] = []
    root = verify(f, root=True)
    if root:
        out.append(Damage(None, root))
    try:
        index = f.get("summary_index")
        if isinstance(index, h5py.Dataset) and verify_dataset(index) is False:
            out.append(Damage(None, ["dataset summary_index does not match its checksum"]))
    except Exception as exc:
        out.append(Damage(None, [f"dataset summary_index is unreadable ({_short(exc)})"]))
    for name in ADDITIONS:
        try:
            group = f.get(name)
            problems = verify(group) if isinstance(group, h5py.Group) else None
        except Exception as exc:
            problems = [f"its group cannot be opened ({_short(exc)})"]
        if problems:
            out.append(Damage(None, problems, group=name))
    try:
        networks = f["networks"]
        names = list(networks.keys())
    except Exception as exc:
        out.append(Damage(None, [f"the group /networks cannot be listed ({_short(exc)})"]))
        return out
    for name in names:
        try:
            group = networks[name]
            if not isinstance(group, h5py.Group) or not bool(group.attrs.get("complete", False)):
                continue  # incomplete: never read
        except Exception as exc:
            out.append(Damage(name, [f"its group cannot be opened ({_short(exc)})"]))
            continue
        problems = verify(group)
        if problems:
            out.append(Damage(name, problems))
    return out


def _short(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:120]


# ----------------------------------------------------------------------------- a read


_PART_NAME = re.compile(r"^[0-9a-f]{24}\.h5$")
"""A part file's name (:func:`lmopt.io.results_store.part_name`)."""


def damaged_parts(folder: str) -> list[str]:
    """The part files (lmopt's names) in ``folder`` that fail their checksum, each as
    ``"<path>: <problem>"`` (a part of an older lmopt, without checksums, passes)."""
    try:
        entries = sorted(os.listdir(folder))
    except OSError:
        return []
    out = []
    for entry in entries:
        if not _PART_NAME.match(entry):
            continue
        part = os.path.join(folder, entry)
        try:
            result = check_file(part)
        except OSError as exc:
            result = FileCheck("damaged", f"it cannot be read ({_short(exc)})")
        if result.status == "damaged":  # one that verifies is as written: it opens
            out.append(f"{part}: {result.problem}")
    return out


class Findings:
    """What one read of a results file (its main file and part files) found, and its policy.

    A strict read (``salvage=False``) raises :class:`~lmopt.errors.InputError` at the end
    (:meth:`outcome`) when anything is damaged, naming the file, the network and the
    dataset or attribute; a salvaging read leaves the damaged networks out and lists them.
    """

    def __init__(self, path: str, salvage: bool) -> None:
        self.path = path
        self.salvage = salvage
        self.damaged = False  # the main file failed its check
        self.older: list[str] = []  # files without checksums
        self.lines: list[str] = []

    def _add(self, where: str, damage: Damage) -> None:
        self.lines.append(f"{where}: {damage.text()}")

    def check_main(self, f: h5py.File) -> frozenset[str]:
        """Check the main file; the networks to leave out (found damaged)."""
        return self._check(f, self.path, main=True)

    def check_part(self, f: h5py.File, part: str) -> frozenset[str]:
        """Check a part file; its networks to leave out."""
        return self._check(f, part, main=False)

    def _check(self, f: h5py.File, where: str, *, main: bool) -> frozenset[str]:
        try:
            result = check_file(f)
        except OSError as exc:
            result = FileCheck("damaged", f"it cannot be read ({_short(exc)})")
        if result.status == "absent":
            self.older.append(where)
            return frozenset()
        if result.status == "verified":
            return frozenset()
        if main:
            self.damaged = True
        try:
            found = locate(f)
        except Exception as exc:  # damage that even the search trips over
            found = [Damage(None, [f"its structure cannot be examined ({_short(exc)})"])]
        for damage in found:
            self._add(where, damage)
        if not found:
            self.lines.append(
                f"{where}: {result.problem}; every network's data in it verifies, so the "
                "damage lies outside it (free space or HDF5's own structures)"
            )
        return frozenset(d.network for d in found if d.network is not None)

    def unreadable(self, network: str, exc: BaseException, where: str | None = None) -> None:
        """A network h5py cannot read (a salvaging read goes on without it)."""
        self._add(where or self.path, Damage(network, [f"it cannot be read ({_short(exc)})"]))

    def unopenable_part(self, part: str, exc: BaseException) -> None:
        """A file in the part folder that HDF5 cannot open: damage when lmopt named it."""
        if _PART_NAME.match(os.path.basename(part)):
            self.lines.append(f"{part}: this part file cannot be opened ({_short(exc)})")

    def outcome(self) -> dict[str, Any]:
        """``checksums`` and ``damage`` of the :class:`~lmopt.io.results.ResultsFile`.

        Raises
        ------
        InputError
            Damage was found and the read does not salvage.
        """
        from lmopt.errors import InputError

        if self.lines and not self.salvage:
            shown = "; ".join(self.lines[:5])
            more = f"; and {len(self.lines) - 5} more" if len(self.lines) > 5 else ""
            raise InputError(
                f"the results file is damaged (corrupt): {shown}{more}. Nothing was read from it. "
                "`--salvage` (lmopt compare, report, export; read_results(..., "
                "salvage=True)) reads the intact networks and exits 1; `lmopt optimise "
                "--overwrite` writes it again",
                file=self.path,
            )
        if self.older:
            LOG.warning(
                f"{self.path}: no checksums: written by an older lmopt ({len(self.older)} "
                "of its files), so damage to it cannot be detected"
            )
        status = "damaged" if self.lines else ("absent" if self.older else "verified")
        return {"checksums": status, "damage": list(self.lines)}
