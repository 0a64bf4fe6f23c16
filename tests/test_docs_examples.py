"""The example tables of the README and docs/ are the ones ``docs/examples.py`` last wrote.

``docs/examples.py`` runs the shipped configs and writes ``docs/examples.md``: one block per
table, between ``<!-- example: NAME -->`` and ``<!-- /example -->``. The README and the
pages under ``docs/`` quote those blocks; a number typed by hand, or a block left behind
when the script's output changed, fails here. Refresh with ``python docs/examples.py``
(``--sync`` copies the committed blocks only).
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path
from types import ModuleType

import pytest
from support import ROOT

EXAMPLES_MD = ROOT / "docs" / "examples.md"
PAGES = [ROOT / "README.md", *sorted(p for p in (ROOT / "docs").glob("*.md") if p != EXAMPLES_MD)]


def _script() -> ModuleType:
    spec = importlib.util.spec_from_file_location("docs_examples", ROOT / "docs" / "examples.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


SCRIPT = _script()
SOURCE: dict[str, str] = SCRIPT.blocks(EXAMPLES_MD.read_text())


def test_the_script_output_holds_a_block_for_every_example():
    assert set(SOURCE) == {table.name for table in SCRIPT.TABLES}
    for name, body in SOURCE.items():
        assert body.strip(), f"docs/examples.md: block {name} is empty"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_quoted_example_block_is_the_script_output(page: Path):
    text = page.read_text()
    quoted = SCRIPT.blocks(text)
    # an opening marker the pattern did not pair is a block that can drift unchecked
    opened = re.findall(r"(?m)^<!-- example: ", text)
    assert len(opened) == len(quoted), f"{page.name}: an example marker without its end"
    for name, body in quoted.items():
        assert name in SOURCE, f"{page.name} quotes block {name}, which docs/examples.md lacks"
        assert body == SOURCE[name], (
            f"{page.name}: block {name} differs from docs/examples.md "
            "(run `python docs/examples.py --sync`, or re-run the script)"
        )


def test_the_readme_quotes_the_secondary_suspension_comparison():
    quoted = SCRIPT.blocks((ROOT / "README.md").read_text())
    assert "vehicle_secondary/compare" in quoted
    assert "recommended:" in quoted["vehicle_secondary/compare"]
