"""The one error type users see.

Every problem with user input (a file, a key, a value) is raised as
:class:`InputError`. The command line prints it as one paragraph and exits
with status 2; nothing else is caught there, so a traceback always means a bug.
"""

from __future__ import annotations

import difflib
import reprlib
from collections.abc import Sequence
from typing import Any

__all__ = ["MAX_MESSAGE", "InputError", "did_you_mean", "nearest", "one_of", "shown"]

MAX_SHOWN = 60
"""The longest echo of a user's value in a message (characters)."""

MAX_MESSAGE = 2000
"""The longest message an :class:`InputError` prints (characters); longer ones are cut."""

_REPR = reprlib.Repr()
_REPR.maxlevel = 2
_REPR.maxlist = _REPR.maxtuple = _REPR.maxset = _REPR.maxdict = 4
_REPR.maxstring = _REPR.maxother = _REPR.maxlong = 40


def shown(value: Any, limit: int = MAX_SHOWN) -> str:
    """A short ``repr`` of a user's value for a message: at most ``limit`` characters.

    Containers show their first few items only, so the cost is bounded whatever the
    value (a YAML alias bomb expands to millions of items; its full ``repr`` would
    exhaust memory). Every message that echoes a value uses this.
    """
    try:
        text = _REPR.repr(value)
    except Exception:  # a hostile __repr__: name the type only
        text = f"<{type(value).__name__}>"
    if len(text) > limit:
        text = text[: max(limit - 3, 1)] + "..."
    return text


class InputError(Exception):
    """Bad user input, reported as one paragraph and exit status 2.

    Parameters
    ----------
    message:
        What is wrong and what was expected.
    file:
        The file the input came from, if any.
    key:
        The configuration key or variable name, if any (e.g. ``model.M``).
    """

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None):
        self.message = message
        self.file = None if file is None else str(file)
        self.key = key
        super().__init__(self.paragraph())

    def paragraph(self) -> str:
        """The message as one line: ``file: key: message``."""
        parts = [p for p in (self.file, self.key) if p]
        prefix = ": ".join(parts)
        text = " ".join(self.message.split())
        if len(text) > MAX_MESSAGE:
            text = text[: MAX_MESSAGE - 3] + "..."
        return f"{prefix}: {text}" if prefix else text

    def located(self, *, file: str | None = None, key: str | None = None) -> InputError:
        """A copy with the file and key filled in where they were missing."""
        return InputError(self.message, file=self.file or file, key=self.key or key)


def nearest(word: str, names: Sequence[str], n: int = 3, cutoff: float = 0.6) -> list[str]:
    """The names closest to ``word`` (case-insensitive), best first, at most ``n``."""
    folded: dict[str, str] = {}
    for name in names:
        folded.setdefault(str(name).casefold(), str(name))
    close = difflib.get_close_matches(str(word).casefold(), list(folded), n=n, cutoff=cutoff)
    return [folded[c] for c in close]


def did_you_mean(word: str, names: Sequence[str], n: int = 1, cutoff: float = 0.6) -> str:
    """``" (did you mean 'x'?)"``, or ``""`` when no name is close to ``word``."""
    close = nearest(word, names, n=n, cutoff=cutoff)
    if not close:
        return ""
    return " (did you mean " + " or ".join(f"'{c}'" for c in close) + "?)"


def one_of(word: str, names: Sequence[str], limit: int = 12) -> str:
    """``one of a, b, c (nearest: b)``, for messages about an unknown name."""
    names = [str(n) for n in names]
    if not names:
        return "a name, but there are none"
    shown = ", ".join(names[:limit])
    if len(names) > limit:
        shown += f", ... ({len(names) - limit} more)"
    near = nearest(word, names)
    hint = f" (nearest: {', '.join(near)})" if near else ""
    return f"one of {shown}{hint}"
