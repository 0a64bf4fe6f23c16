"""Mutations of the shipped inputs for the fuzz harness: configs, network files, matrix files.

A *case* is a folder of files made from one shipped config (``configs/two_mass.yaml`` or
``configs/vehicle_primary.yaml``, with its exported matrices) and one mutation of one class:

=====================  =====================================================================
class                  what it does
=====================  =====================================================================
``config:delete``      deletes a key anywhere in the config
``config:duplicate``   gives a line's key twice in its mapping (text)
``config:type``        replaces a value with one of another type
``config:number``      replaces a value with an extreme number (1e308, NaN, 10**400, 5e-324..)
``config:nesting``     wraps a value in lists or mappings up to 2000 levels deep
``config:alias``       anchors a section and aliases it elsewhere, or an alias bomb (text)
``config:name``        replaces a string with unicode, traversal or control characters
``config:list``        empties, repeats or floods a list
``network:*``          the same on a network file placed beside the config, and
``network:expression`` mangles its expression (parentheses, operators, 1000 elements)
``matrix:truncate``    cuts a matrix file short, or replaces it with garbage or nothing
``matrix:array``       replaces an array: wrong shape, NaN, 1e300, complex, text, int8
``matrix:csv``         points a matrix at a malformed CSV file
=====================  =====================================================================

Every choice goes through a :class:`Chooser`: :class:`RandomChooser` (seeded, for the
benchmark's 10,000 cases) or hypothesis' ``data.draw`` (the tests, which then shrink a
failure to its simplest choices).
"""

from __future__ import annotations

import copy
import functools
import io
import json
import math
import random
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = {
    "two_mass": ROOT / "configs" / "two_mass.yaml",
    "vehicle": ROOT / "configs" / "vehicle_primary.yaml",  # one group: every key mutable
}
NETWORK_FILES = sorted((ROOT / "networks").glob("*.yaml"))


@functools.cache
def _shipped(path: Path) -> Any:
    return yaml.safe_load(path.read_text())


def shipped(path: Path) -> Any:
    """The parsed shipped file (parsed once per process, a fresh copy each call)."""
    return copy.deepcopy(_shipped(path))


class Chooser(Protocol):
    def choice(self, seq: Sequence[Any]) -> Any: ...

    def integer(self, lo: int, hi: int) -> int: ...


class RandomChooser:
    """Choices from a seeded :class:`random.Random`."""

    def __init__(self, seed: int) -> None:
        self.rng = random.Random(seed)

    def choice(self, seq: Sequence[Any]) -> Any:
        return seq[self.rng.randrange(len(seq))]

    def integer(self, lo: int, hi: int) -> int:
        return self.rng.randint(lo, hi)


class DataChooser:
    """Choices drawn by hypothesis (``st.data()``), so a failure shrinks."""

    def __init__(self, data: Any) -> None:
        from hypothesis import strategies as st

        self.data, self.st = data, st

    def choice(self, seq: Sequence[Any]) -> Any:
        return seq[self.data.draw(self.st.integers(0, len(seq) - 1))]

    def integer(self, lo: int, hi: int) -> int:
        return self.data.draw(self.st.integers(lo, hi))


@dataclass
class Case:
    """One fuzz case: a config (by its shipped name), the files that replace or join it."""

    klass: str
    description: str
    base: str  # "two_mass" or "vehicle"
    files: dict[str, bytes] = field(default_factory=dict)  # relative path -> content
    command: str = "check"

    def write(self, folder: Path) -> Path:
        """Lay the case out in ``folder`` (the shipped matrices linked, not copied); the config."""
        src = CONFIGS[self.base]
        matrices = src.parent / self.base
        (folder / self.base).mkdir(parents=True, exist_ok=True)
        for f in matrices.iterdir():
            target = folder / self.base / f.name
            if f"{self.base}/{f.name}" not in self.files and not target.exists():
                target.symlink_to(f)
        for rel, data in self.files.items():
            path = folder / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            if path.is_symlink():
                path.unlink()
            path.write_bytes(data)
        return folder / f"{self.base}.yaml"


# ----------------------------------------------------------------------------- trees


def _paths(tree: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path to a value in a tree of dicts and lists (the root excluded)."""
    out = []
    if isinstance(tree, dict):
        for k, v in tree.items():
            out.append((*prefix, k))
            out += _paths(v, (*prefix, k))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out.append((*prefix, i))
            out += _paths(v, (*prefix, i))
    return out


def _get(tree: Any, path: tuple) -> Any:
    for p in path:
        tree = tree[p]
    return tree


def _set(tree: Any, path: tuple, value: Any) -> None:
    _get(tree, path[:-1])[path[-1]] = value


HOSTILE_STRINGS = [
    "../../../../etc/passwd",
    "/etc/passwd",
    "..",
    ".",
    "a/b",
    "a\\b",
    "nul\x00byte",
    "bell\x07",
    "\u202eevil.yaml",
    "ünïcödé ζ",
    "😀",
    "\ud800",  # a lone surrogate: no UTF-8 exists for it
    "x" * 5000,
    "-o",
    "--overwrite",
    "~/x",
    "$HOME",
    " lead",
    "trail ",
    "tab\there",
    "",
    "CON",
    "*",
    "L1; rm -rf /",
    "%s%s%n",
    "{name}",
]

EXTREME_NUMBERS = [
    1e308,
    -1e308,
    math.inf,
    -math.inf,
    math.nan,
    0,
    -0.0,
    5e-324,
    -1,
    2**31,
    2**63,
    2**64 + 1,
    10**400,
    -(10**20),
    1e15 + 1,
    1e13,
    1.0000000000000002,
    0.1,
]

OTHER_TYPES: list[Any] = ["text", 0, -1, 1.5, True, False, None, [], {}, [1, 2], {"a": 1}, "1e5"]


def _hostile_value(ch: Chooser) -> Any:
    pool = ch.choice(["string", "number", "type"])
    if pool == "string":
        return ch.choice(HOSTILE_STRINGS)
    if pool == "number":
        return ch.choice(EXTREME_NUMBERS)
    return copy.deepcopy(ch.choice(OTHER_TYPES))


def mutate_tree(tree: Any, ch: Chooser, kind: str) -> tuple[Any, str]:
    """One mutation of class ``kind`` of a tree (copied); the new tree and what was done."""
    tree = copy.deepcopy(tree)
    paths = _paths(tree)
    if not paths:
        return tree, "empty tree"
    path = ch.choice(paths)
    where = ".".join(str(p) for p in path)
    if kind == "delete":
        parent = _get(tree, path[:-1])
        del parent[path[-1]]
        return tree, f"deleted {where}"
    if kind == "type":
        _set(tree, path, copy.deepcopy(ch.choice(OTHER_TYPES)))
        return tree, f"{where} -> {_get(tree, path)!r:.40}"
    if kind == "number":
        _set(tree, path, ch.choice(EXTREME_NUMBERS))
        return tree, f"{where} -> {_get(tree, path)!r:.40}"
    if kind == "nesting":
        depth = ch.choice([2, 10, 63, 64, 65, 200, 2000])
        value = _get(tree, path)
        for k in range(depth):
            value = [value] if k % 2 == 0 else {"a": value}
        _set(tree, path, value)
        return tree, f"{where} nested {depth} deep"
    if kind == "name":
        strings = [p for p in paths if isinstance(_get(tree, p), str)]
        keys = [p for p in paths if isinstance(p[-1], str)]
        if strings and ch.choice([True, False]):
            p = ch.choice(strings)
            _set(tree, p, ch.choice(HOSTILE_STRINGS))
            return tree, f"{'.'.join(map(str, p))} -> hostile string"
        if keys:
            p = ch.choice(keys)
            parent = _get(tree, p[:-1])
            parent[ch.choice(HOSTILE_STRINGS)] = parent.pop(p[-1])
            return tree, f"key {'.'.join(map(str, p))} -> hostile string"
    if kind == "list":
        lists = [p for p in paths if isinstance(_get(tree, p), list)]
        if lists:
            p = ch.choice(lists)
            value = _get(tree, p)
            how = ch.choice(["empty", "repeat", "flood", "drop", "hostile"])
            if how == "empty":
                value.clear()
            elif how == "repeat" and value:
                value.append(copy.deepcopy(value[0]))
            elif how == "flood" and value:
                value.extend(copy.deepcopy(value[0]) for _ in range(ch.choice([10, 1001])))
            elif how == "drop" and value:
                value.pop(ch.integer(0, len(value) - 1))
            else:
                value.append(_hostile_value(ch))
            return tree, f"{'.'.join(map(str, p))}: list {how}"
    _set(tree, path, _hostile_value(ch))
    return tree, f"{where} -> hostile value"


def dump(tree: Any) -> bytes:
    """YAML text of a tree: PyYAML's, else (nested too deeply for its recursion) flow style."""
    try:
        return yaml.safe_dump(tree, sort_keys=False, allow_unicode=False).encode("utf-8")
    except RecursionError:
        return (flow(tree) + "\n").encode("utf-8")


def _scalar(x: Any) -> str:
    if isinstance(x, bool) or x is None:
        return {True: "true", False: "false", None: "null"}[x]
    if isinstance(x, float):
        if math.isnan(x):
            return ".nan"
        return (".inf" if x > 0 else "-.inf") if math.isinf(x) else repr(x)
    if isinstance(x, int):
        return str(x)
    return json.dumps(str(x))  # a JSON string is a YAML double-quoted string


def flow(tree: Any) -> str:
    """Flow-style YAML of a tree of any depth (no recursion)."""
    out: list[str] = []
    stack: list[tuple[bool, Any]] = [(False, tree)]
    while stack:
        literal, x = stack.pop()
        if literal:
            out.append(x)
        elif isinstance(x, dict):
            seq: list[tuple[bool, Any]] = [(True, "{")]
            for i, (k, v) in enumerate(x.items()):
                seq += [(True, (", " if i else "") + _scalar(k) + ": "), (False, v)]
            stack.extend(reversed([*seq, (True, "}")]))
        elif isinstance(x, list):
            seq = [(True, "[")]
            for i, v in enumerate(x):
                seq += [(True, ", " if i else ""), (False, v)]
            stack.extend(reversed([*seq, (True, "]")]))
        else:
            out.append(_scalar(x))
    return "".join(out)


def duplicate_line(text: bytes, ch: Chooser) -> tuple[bytes, str]:
    lines = text.decode("utf-8").splitlines(keepends=True)
    keyed = [i for i, line in enumerate(lines) if re.match(r"^\s*[A-Za-z_][\w]*:", line)]
    if not keyed:
        return text, "no key line"
    i = ch.choice(keyed)
    lines.insert(i + 1, lines[i] if ch.choice([True, False]) else lines[i].rstrip() + "  # again\n")
    return "".join(lines).encode("utf-8"), f"line {i + 1} given twice"


def alias_text(text: bytes, ch: Chooser) -> tuple[bytes, str]:
    lines = text.decode("utf-8").splitlines(keepends=True)
    how = ch.choice(["reuse", "bomb", "recursive", "undefined"])
    if how == "bomb":
        depth = ch.choice([3, 5, 9])
        bomb = ["x0: &x0 [" + ", ".join(["lol"] * 10) + "]\n"]
        for k in range(1, depth):
            bomb.append(f"x{k}: &x{k} [" + ", ".join([f"*x{k - 1}"] * 10) + "]\n")
        return ("".join(bomb) + "".join(lines)).encode("utf-8"), f"alias bomb 10^{depth}"
    if how == "recursive":
        return (text + b"loop: &loop [*loop]\n"), "recursive alias"
    if how == "undefined":
        return (text + b"extra: *nowhere\n"), "undefined alias"
    tops = [i for i, line in enumerate(lines) if re.match(r"^[A-Za-z_]\w*:", line)]
    if len(tops) < 2:
        return text, "no sections"
    a, b = ch.choice(tops), ch.choice(tops)
    key_a = lines[a].split(":", 1)[0]
    lines[a] = lines[a].replace(f"{key_a}:", f"{key_a}: &anchor", 1)
    key_b = lines[b].split(":", 1)[0]
    end = b + 1
    while end < len(lines) and (lines[end].startswith((" ", "-")) or not lines[end].strip()):
        end += 1
    if a == b:
        return "".join(lines).encode("utf-8") + b"again: *anchor\n", "anchor reused"
    new = [*lines[:b], f"{key_b}: *anchor\n", *lines[end:]]
    return "".join(new).encode("utf-8"), f"{key_b} aliases {key_a}"


def mangle_expression(expression: str, ch: Chooser) -> tuple[str, str]:
    how = ch.choice(["parens", "deep", "operator", "char", "wide", "empty", "unknown"])
    if how == "parens":
        i = ch.integer(0, len(expression))
        return expression[:i] + ch.choice(["(", ")", "()", ")("]) + expression[i:], how
    if how == "deep":
        d = ch.choice([10, 64, 65, 1000, 5000])
        return "(" * d + expression + ")" * d, f"deep {d}"
    if how == "operator":
        i = ch.integer(0, len(expression))
        op = ch.choice([" || ", " -- ", "||", "-", "|", " || --"])
        return expression[:i] + op + expression[i:], how
    if how == "char":
        i = ch.integer(0, len(expression))
        char = ch.choice(["\x00", "é", "$", "\n", "k_y", "𝑘"])
        return expression[:i] + char + expression[i:], how
    if how == "wide":
        n = ch.choice([50, 1000])
        return " || ".join(f"k{i}" for i in range(n)), f"{n} springs in parallel"
    if how == "empty":
        return "", how
    return expression + " || k_nowhere", how


# ----------------------------------------------------------------------------- matrices


def _npz(arrays: dict[str, np.ndarray]) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def mutate_matrix_file(case: Case, ch: Chooser, config: dict) -> str:
    base = case.base
    folder = ROOT / "configs" / base
    files = sorted(folder.iterdir())
    target = ch.choice(files)
    rel = f"{base}/{target.name}"
    raw = target.read_bytes()
    how = ch.choice(["truncate", "garbage", "empty", "flip"])
    if case.klass == "matrix:truncate":
        if how == "truncate":
            case.files[rel] = raw[: ch.integer(0, len(raw) - 1)]
        elif how == "garbage":
            case.files[rel] = random.Random(ch.integer(0, 2**31)).randbytes(len(raw))
        elif how == "empty":
            case.files[rel] = b""
        else:
            i = ch.integer(0, len(raw) - 1)
            case.files[rel] = raw[:i] + bytes([raw[i] ^ 0xFF]) + raw[i + 1 :]
        return f"{rel}: {how}"
    if case.klass == "matrix:array" and target.suffix == ".npz":
        arrays = dict(np.load(target))
        name = ch.choice(sorted(arrays))
        a = arrays[name]
        change = ch.choice(
            ["shape3", "nonsquare", "1d", "empty", "3d", "nan", "inf", "huge", "complex", "text",
             "int8", "drop", "scalar", "singular", "asymmetric", "negative"]
        )  # fmt: skip
        if change == "shape3":
            a = np.eye(3)
        elif change == "nonsquare":
            a = np.ones((2, 3))
        elif change == "1d":
            a = np.ones(2)
        elif change == "empty":
            a = np.zeros((0, 0))
        elif change == "3d":
            a = np.ones((2, 2, 2))
        elif change == "nan":
            a = np.where(np.ones_like(a, dtype=bool), np.nan, 0.0) if a.dtype.kind == "f" else a
        elif change == "inf":
            a = np.full(a.shape, np.inf) if a.dtype.kind == "f" else a
        elif change == "huge":
            a = np.full(a.shape, 1e300) if a.dtype.kind == "f" else a
        elif change == "complex":
            a = a.astype(complex) * (1 + 1j) if a.dtype.kind == "f" else a
        elif change == "text":
            a = np.array([["x"] * 2] * 2)
        elif change == "int8":
            a = np.ones((2, 2), dtype=np.int8)
        elif change == "scalar":
            a = np.array(3.0)
        elif change == "singular":
            a = np.zeros((2, 2))
        elif change == "asymmetric":
            a = np.array([[1.0, 5.0], [0.0, 1.0]]) * 1000
        elif change == "negative":
            a = -np.abs(a) if a.dtype.kind == "f" else a
        if change == "drop":
            del arrays[name]
        else:
            arrays[name] = a
        case.files[rel] = _npz(arrays)
        return f"{rel}: {name} {change}"
    # CSV: the model's M (or K) read from a malformed text file
    key = ch.choice(["M", "C", "K", "B"])
    content = ch.choice(
        ["1,0\n0,1\n", "1,0\n0\n", "a,b\nc,d\n", "", "1;0\n0;1\n", "nan,0\n0,1\n",
         "1e400,0\n0,1\n", "1,0,0\n0,1,0\n0,0,1\n", "\x00\x01\x02", "# only a comment\n",
         "1," * 10000 + "1\n"]
    )  # fmt: skip
    case.files[f"{base}/{key}.csv"] = content.encode("utf-8")
    model = config.get("model")
    if isinstance(model, dict):
        model[key] = {"file": f"{base}/{key}.csv"}
    return f"model.{key} from CSV {content[:20]!r}"


# ----------------------------------------------------------------------------- a case


CONFIG_KINDS = ["delete", "duplicate", "type", "number", "nesting", "alias", "name", "list"]
NETWORK_KINDS = ["delete", "type", "number", "nesting", "name", "expression"]
MATRIX_KINDS = ["truncate", "array", "csv"]
CLASSES = (
    [f"config:{k}" for k in CONFIG_KINDS]
    + [f"network:{k}" for k in NETWORK_KINDS]
    + [f"matrix:{k}" for k in MATRIX_KINDS]
)


def make_case(ch: Chooser, *, vehicle_share: int = 20, optimise_share: int = 40) -> Case:
    """One case: a class, a shipped config (vehicle one time in ``vehicle_share``), its
    mutation; ``optimise --quick`` one time in ``optimise_share`` (else ``check``)."""
    klass = ch.choice(CLASSES)
    base = "vehicle" if ch.integer(1, vehicle_share) == 1 else "two_mass"
    command = "optimise" if ch.integer(1, optimise_share) == 1 else "check"
    case = Case(klass, "", base, command=command)
    config = shipped(CONFIGS[base])
    group, kind = klass.split(":")
    if group == "config":
        if kind == "duplicate":
            text, what = duplicate_line(dump(config), ch)
        elif kind == "alias":
            text, what = alias_text(dump(config), ch)
        else:
            tree, what = mutate_tree(config, ch, kind)
            text = dump(tree)
        case.files[f"{base}.yaml"] = text
    elif group == "network":
        source = ch.choice(NETWORK_FILES)
        net = shipped(source)
        if kind == "expression":
            net["expression"], what = mangle_expression(str(net.get("expression", "")), ch)
        else:
            net, what = mutate_tree(net, ch, kind)
        what = f"{source.name}: {what}"
        case.files[f"networks/{source.name}"] = dump(net)
        case.files[f"{base}.yaml"] = dump(config)
    else:
        what = mutate_matrix_file(case, ch, config)
        case.files[f"{base}.yaml"] = dump(config)
    if command == "optimise":  # keep the run short: tiny budgets, one network
        text = case.files[f"{base}.yaml"]
        case.files[f"{base}.yaml"] = _small_budgets(text, base)
    case.description = what
    return case


def _small_budgets(text: bytes, base: str) -> bytes:
    try:
        data = yaml.safe_load(text)
    except (yaml.YAMLError, RecursionError, ValueError):  # too deep or odd for PyYAML: as is
        return text
    if not isinstance(data, dict) or not isinstance(data.get("optimisation"), dict):
        return text
    opt = data["optimisation"]
    opt["global"] = {"algorithm": "GN_DIRECT_L", "max_evaluations": 10, "max_time_s": 10}
    opt["local"] = {"algorithm": "LN_BOBYQA", "max_evaluations": 10, "max_time_s": 10}
    opt.pop("pareto_points", None)
    if base == "vehicle" and isinstance(data.get("networks"), list):
        data["networks"] = data["networks"][:1]
    return dump(data)


MakeCase = Callable[[Chooser], Case]
