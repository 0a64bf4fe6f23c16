"""The network expression grammar: ``||`` (parallel) and ``--`` (series) over element names.

:func:`parse_expression` turns ``k_y || (k_s -- (c_s || b_s))`` into a :class:`Node`
tree. Mixing ``||`` and ``--`` at one level without parentheses is rejected as
ambiguous, with the column of the fault. Parentheses nest at most
:data:`MAX_EXPRESSION_DEPTH` levels (the parser and every walk over the tree recurse
once per level).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from lmopt.errors import shown

MAX_EXPRESSION_DEPTH = 64
"""The deepest nesting of parentheses in a network expression (an irreducible network of
n elements nests at most n - 1 levels)."""

_TOKEN = re.compile(r"\s*(?:(\|\|)|(--)|(\()|(\))|([A-Za-z_][A-Za-z0-9_]*)|(\S))")


@dataclass(frozen=True)
class Node:
    """A node of the network tree: an element, or a parallel/series group."""

    op: str  # "element", "parallel" or "series"
    name: str = ""
    children: tuple[Node, ...] = ()

    def element_names(self) -> list[str]:
        """Element names in order of first appearance."""
        if self.op == "element":
            return [self.name]
        out: list[str] = []
        for ch in self.children:
            out += [n for n in ch.element_names() if n not in out]
        return out

    def __str__(self) -> str:
        if self.op == "element":
            return self.name
        sep = " || " if self.op == "parallel" else " -- "
        return sep.join(str(c) if c.op == "element" else f"({c})" for c in self.children)


def parse_expression(text: str) -> Node:
    """Parse a network expression into a :class:`Node` tree.

    Raises
    ------
    ValueError
        With a message pointing at the column of the problem.
    """
    tokens: list[tuple[str, str, int]] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            break
        if m.group(0).strip() == "":
            break
        kind = ("par", "ser", "lp", "rp", "name", "bad")[m.lastindex - 1]
        col = m.start(m.lastindex) + 1
        tokens.append((kind, m.group(m.lastindex), col))
        pos = m.end()
    if not tokens:
        raise ValueError("empty network expression")
    for kind, tok, col in tokens:
        if kind == "bad":
            raise ValueError(
                f"unexpected character {shown(tok)} at column {col}: use element names, "
                "'||' (parallel), '--' (series) and parentheses"
            )
    i = 0
    depth = 0

    def peek() -> tuple[str, str, int] | None:
        return tokens[i] if i < len(tokens) else None

    def group() -> Node:
        nonlocal i
        items = [atom()]
        op = None
        while (t := peek()) is not None and t[0] in ("par", "ser"):
            this = "parallel" if t[0] == "par" else "series"
            if op is not None and this != op:
                raise ValueError(
                    f"'||' and '--' mixed at one level at column {t[2]}: add parentheses "
                    "to say which binds first"
                )
            op = this
            i += 1
            items.append(atom())
        if op is None:
            return items[0]
        flat: list[Node] = []
        for it in items:  # (a || b) || c is a || b || c
            flat += list(it.children) if it.op == op else [it]
        return Node(op, children=tuple(flat))

    def atom() -> Node:
        nonlocal i
        t = peek()
        if t is None:
            raise ValueError("expression ends where an element or '(' was expected")
        kind, tok, col = t
        if kind == "name":
            i += 1
            return Node("element", name=tok)
        if kind == "lp":
            nonlocal depth
            depth += 1
            if depth > MAX_EXPRESSION_DEPTH:
                raise ValueError(
                    f"parentheses nested more than {MAX_EXPRESSION_DEPTH} levels deep at column "
                    f"{col} (the limit MAX_EXPRESSION_DEPTH); expected a network of a few "
                    "levels, e.g. k_y || (k_s -- (c_s || b_s))"
                )
            i += 1
            node = group()
            depth -= 1
            t2 = peek()
            if t2 is None or t2[0] != "rp":
                raise ValueError(
                    f"unbalanced parentheses: '(' at column {col} is never closed; expected ')'"
                )
            i += 1
            return node
        if kind == "rp":
            raise ValueError(f"unbalanced parentheses: ')' at column {col} has no matching '('")
        raise ValueError(f"{shown(tok)} at column {col} where an element or '(' was expected")

    node = group()
    if i < len(tokens):
        kind, tok, col = tokens[i]
        if kind == "rp":
            raise ValueError(f"unbalanced parentheses: ')' at column {col} has no matching '('")
        raise ValueError(f"unexpected {shown(tok)} at column {col}: expected '||' or '--'")
    return node
