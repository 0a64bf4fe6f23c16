"""Reading YAML: a safe loader with YAML 1.2 floats, errors with line numbers.

Numbers follow YAML 1.2: ``2.55e5`` is a float (PyYAML's YAML 1.1 default
would read it as a string).

Hostile or ambiguous YAML is refused (an :class:`~lmopt.errors.InputError`, exit 2)
before any value is built:

* a key given twice in one mapping (at any level), naming the key and both lines:
  PyYAML would silently keep the second;
* aliases (``*name``) whose expansion would exceed :data:`MAX_YAML_NODES` nodes in
  all (an "alias bomb" of nested anchors), and recursive aliases;
* a document of more than :data:`MAX_YAML_NODES` values without aliases, or nested
  deeper than :data:`MAX_YAML_DEPTH` levels (aliases followed): each message names
  the limit that was hit.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from lmopt.errors import InputError, shown

__all__ = ["MAX_YAML_BYTES", "MAX_YAML_DEPTH", "MAX_YAML_NODES", "read_yaml", "yaml_text"]

MAX_YAML_BYTES = 10_000_000
"""The largest configuration or network file read (bytes)."""

MAX_YAML_NODES = 100_000
"""The most nodes (scalars, lists, mappings) a YAML document may expand to, aliases
followed: a configuration has a few hundred; nested aliases can reach billions."""

MAX_INT_BITS = 4096
"""Integers are refused beyond this many bits (far beyond double precision, 1024 bits, and
below Python's 4300-digit limit of printing an integer)."""

MAX_YAML_DEPTH = 64
"""The deepest nesting of lists and mappings a YAML document may have, aliases followed: a
configuration nests about six levels; readers that recurse over the data stay bounded."""


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats (``1e5``, ``2.55e5``), no duplicate keys, no alias bombs."""

    def construct_document(self, node):
        _check_tree(node)
        return super().construct_document(node)

    def construct_object(self, node, deep=False):
        """A scalar PyYAML cannot convert (an integer of 5,000 digits, ``!!int 12x``, a date
        ``2020-02-30``) is refused with its line, as malformed YAML is."""
        try:
            data = super().construct_object(node, deep)
        except (ValueError, TypeError, OverflowError) as exc:
            if isinstance(exc, yaml.YAMLError):
                raise
            text = " ".join(str(exc).split())
            if "integer string conversion" in text:
                text = "number out of range (an integer of more than 4300 digits)"
            raise _Refused(
                f"the value {shown(getattr(node, 'value', '?'))} cannot be read: {text[:120]}",
                node.start_mark,
            ) from None
        if isinstance(data, int) and data.bit_length() > MAX_INT_BITS:  # 0x of 4,000 digits
            raise _Refused(
                f"the value {shown(getattr(node, 'value', '?'))} cannot be read: number out "
                "of range (an integer beyond what any limit allows)",
                node.start_mark,
            )
        return data

    def compose_node(self, parent, index):
        """PyYAML's composer recurses once per level: refuse a document nested too deeply."""
        event = self.peek_event()
        nested = isinstance(event, yaml.SequenceStartEvent | yaml.MappingStartEvent)
        depth = getattr(self, "_lmopt_depth", 0) + int(nested)
        if depth > MAX_YAML_DEPTH:
            raise _Refused(_too_deep(), event.start_mark)
        self._lmopt_depth = depth
        try:
            return super().compose_node(parent, index)
        finally:
            self._lmopt_depth = depth - 1


def _too_deep(how: str = "") -> str:
    return (
        f"lists and mappings are nested more than {MAX_YAML_DEPTH} levels deep{how} (the "
        "limit MAX_YAML_DEPTH; a configuration needs about six)"
    )


class _Refused(yaml.YAMLError):
    """YAML that parses but is refused: a duplicate key, an alias bomb, a recursive alias."""

    def __init__(self, problem: str, mark, key: str | None = None):
        super().__init__(problem)
        self.problem = problem
        self.problem_mark = mark
        self.key = key


def _line(node: yaml.Node) -> int:
    return node.start_mark.line + 1


def _check_tree(root: yaml.Node) -> None:
    """Raise yaml errors for duplicate keys, recursive aliases or an oversized expansion."""
    sizes: dict[int, int] = {}
    active: set[int] = set()
    aliased = False  # whether some node is reached twice (an alias followed)

    def size(node: yaml.Node, path: str, depth: int = 1) -> int:
        nonlocal aliased
        ident = id(node)
        scalar = isinstance(node, yaml.ScalarNode)
        if depth > MAX_YAML_DEPTH and not scalar:
            raise _Refused(_too_deep(" once aliases are followed"), node.start_mark, path)
        if ident in sizes:
            aliased = True
            if depth + heights[ident] - 1 > MAX_YAML_DEPTH:
                raise _Refused(_too_deep(" once aliases are followed"), node.start_mark, path)
            return sizes[ident]
        if ident in active:
            raise _Refused(
                "a recursive alias (an anchor used inside itself)", node.start_mark, path
            )
        active.add(ident)
        total = 1
        if isinstance(node, yaml.SequenceNode):
            total += sum(size(item, f"{path}[{i}]", depth + 1) for i, item in enumerate(node.value))
        elif isinstance(node, yaml.MappingNode):
            seen: dict[Any, yaml.Node] = {}
            for key, value in node.value:
                if isinstance(key, yaml.ScalarNode) and key.tag != "tag:yaml.org,2002:merge":
                    if key.value in seen:
                        first = seen[key.value]
                        raise _Refused(
                            f"the key {shown(key.value)} is given twice in one mapping, at "
                            f"lines {_line(first)} and {_line(key)}; give it once",
                            key.start_mark,
                            f"{path}.{key.value}" if path else str(key.value),
                        )
                    seen[key.value] = key
                name = str(key.value) if isinstance(key, yaml.ScalarNode) else "?"
                total += size(key, path, depth + 1) + size(
                    value, f"{path}.{name}" if path else name, depth + 1
                )
        active.discard(ident)
        sizes[ident] = total
        heights[ident] = 0 if scalar else 1 + max(
            (heights.get(id(child), 0) for child in _children(node)), default=0
        )
        if total > MAX_YAML_NODES:
            if aliased:
                problem = (
                    f"the document expands to more than {MAX_YAML_NODES} values once aliases "
                    "are followed (the limit MAX_YAML_NODES): nested aliases (an 'alias "
                    "bomb') are refused"
                )
            else:
                problem = (
                    f"the document has more than {MAX_YAML_NODES} values (the limit "
                    "MAX_YAML_NODES; a configuration has a few hundred)"
                )
            raise _Refused(problem, node.start_mark, path or None)
        return total

    heights: dict[int, int] = {}
    size(root, "")


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


_FLOAT_12 = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)?
    |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)
_Loader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:float"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))
# integers still win where they match (resolvers are tried in order: int was added first)


def read_yaml(path: Path, *, what: str = "configuration") -> Any:
    """Parse a YAML file, turning every problem into an InputError with the line number."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"this is a folder; expected a {what} file (YAML)", file=str(path))
    if not path.is_file():
        raise InputError(f"{what} file not found", file=str(path))
    try:
        size = path.stat().st_size
        if size > MAX_YAML_BYTES:
            raise InputError(
                f"the {what} file has {size} bytes, beyond the limit {MAX_YAML_BYTES}; "
                f"expected a {what} file (YAML) of at most a few kilobytes",
                file=str(path),
            )
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the {what} file: {exc}", file=str(path)) from None
    return yaml_text(text, path)


def yaml_text(text: str, path: Path) -> tuple[Any, str]:
    """Parse YAML ``text`` (named ``path`` in messages); returns ``(data, text)``."""
    try:
        return yaml.load(text, Loader=_Loader), text
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        if isinstance(exc, _Refused):
            raise InputError(
                f"refused YAML{where}: {problem}", file=str(path), key=exc.key
            ) from None
        raise InputError(f"malformed YAML{where}: {problem}", file=str(path)) from None
