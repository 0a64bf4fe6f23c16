"""The fuzz harness (issue 26): mutated shipped configs, network files and matrix files.

Each case runs ``lmopt check`` (one in 40 ``optimise --quick``) in-process and must exit
0, 1 or 2, print no traceback, finish in bounded time and memory and write nothing
outside ``-o`` (:mod:`fuzz_harness`). Hypothesis draws the mutations' choices
(:mod:`fuzz_mutations`), so a failure shrinks to its simplest case: a seeded sample in
the default suite (25 cases), a larger run (400) marked slow; ``benchmarks/fuzz.py``
runs 10,000 cases and counts them by class.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from fuzz_harness import run_case
from fuzz_mutations import CLASSES, DataChooser, RandomChooser, make_case
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

_SETTINGS = {
    "deadline": None,
    "derandomize": True,  # the same sample every run: the default suite's seeded sample
    "database": None,
    "suppress_health_check": list(HealthCheck),
}


def _check(case) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        outcome = run_case(case, Path(tmp))
    assert not outcome.failure, (case.klass, case.description, outcome.failure, outcome.stderr)


@settings(max_examples=25, **_SETTINGS)
@given(st.data())
def test_fuzz_sample(data) -> None:
    _check(make_case(DataChooser(data), vehicle_share=1000, optimise_share=40))


@pytest.mark.slow
@settings(max_examples=400, **{**_SETTINGS, "derandomize": False})
@given(st.data())
def test_fuzz_larger(data) -> None:
    _check(make_case(DataChooser(data), vehicle_share=20, optimise_share=20))


def test_every_class_makes_cases_that_change_a_shipped_file() -> None:
    """The harness really mutates: each class appears and changes the file it targets."""
    from fuzz_mutations import CONFIGS, ROOT

    seen: dict[str, int] = dict.fromkeys(CLASSES, 0)
    for seed in range(120):
        case = make_case(RandomChooser(seed), vehicle_share=1000)
        seen[case.klass] += 1
        originals = {f"{case.base}.yaml": CONFIGS[case.base].read_bytes()}
        changed = False
        for rel, data in case.files.items():
            src = ROOT / rel if rel.startswith("networks/") else ROOT / "configs" / rel
            original = originals.get(rel, src.read_bytes() if src.exists() else None)
            changed |= original is None or data != original
        assert changed, (case.klass, case.description)
    assert min(seen.values()) >= 3, seen
