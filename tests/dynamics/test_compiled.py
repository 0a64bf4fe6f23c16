"""lmopt.dynamics.compiled: optional numba loops, built once, or None."""

from __future__ import annotations

import sys

from lmopt.dynamics.compiled import compiled_loops


def test_built_once_off_by_environment_and_without_numba(monkeypatch):
    calls = []

    def build(numba):
        calls.append(numba)
        return (lambda: 1, lambda: 2)

    monkeypatch.setenv("LMOPT_NUMBA", "0")
    cache: list = []
    assert compiled_loops(cache, build) is None and cache == [] and calls == []
    monkeypatch.setenv("LMOPT_NUMBA", "1")
    monkeypatch.setitem(sys.modules, "numba", None)  # import numba raises ImportError
    assert compiled_loops(cache, build) is None and cache == [None] and calls == []
    fake = type(sys)("numba")
    monkeypatch.setitem(sys.modules, "numba", fake)
    cache = []
    loops = compiled_loops(cache, build)
    assert calls == [fake] and [f() for f in loops] == [1, 2]
    assert compiled_loops(cache, build) is loops and len(calls) == 1  # kept, not rebuilt
