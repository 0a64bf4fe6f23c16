"""Reading YAML: a safe loader with YAML 1.2 floats, errors with line numbers.

Numbers follow YAML 1.2: ``2.55e5`` is a float (PyYAML's YAML 1.1 default
would read it as a string).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from lmopt.errors import InputError

__all__ = ["read_yaml", "yaml_text"]


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats (``1e5``, ``2.55e5``)."""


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
        raise InputError(f"malformed YAML{where}: {problem}", file=str(path)) from None
