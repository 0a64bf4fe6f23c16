"""Run the shipped examples and write every table the README and docs/ quote.

    python docs/examples.py                    # optimise each shipped config, -j 2
    python docs/examples.py --results DIR      # reuse DIR/<name>.h5 where it exists

Writes ``docs/examples.md``: one block per table, between ``<!-- example: NAME -->``
and ``<!-- /example -->``, with the command that made it. The README and the pages
under ``docs/`` hold copies of these blocks; ``tests/test_docs_examples.py`` fails when
a copy differs from this file's last committed output, so a quoted number is always one
that a run of the shipped configs printed. After running, paste changed blocks with
``python docs/examples.py --sync`` (rewrites the copies in place).
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "examples.md"
BLOCK = re.compile(r"<!-- example: (?P<name>[\w/.-]+) -->\n(?P<body>.*?)<!-- /example -->", re.S)

#: (block name, config, arguments of `lmopt compare` after the results file)
EXAMPLES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("two_mass/compare", "configs/two_mass.yaml", ("--format", "markdown")),
    (
        "vehicle_secondary/compare",
        "configs/vehicle_secondary.yaml",
        (
            "--format",
            "markdown",
            "--top",
            "8",
            "--columns",
            "rank,network,cost,improvement,report:track_rms_wd(floor_front),"
            "report:track_rms_wd(floor_centre),critical_speed,"
            "constraint:track_rms(deflection_rear),status,flags,values",
        ),
    ),
    (
        "vehicle/compare",
        "configs/vehicle.yaml",
        (
            "--format",
            "markdown",
            "--columns",
            "rank,network,cost,improvement,report:track_wear(gamma_x1,gamma_y1),"
            "tgamma_curve,critical_speed,constraint:track_rms(deflection1),status,flags,values",
        ),
    ),
)


def _lmopt(*args: str) -> str:
    cmd = [sys.executable, "-m", "lmopt.cli", *args]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)
    if done.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(args)} failed ({done.returncode}):\n{done.stderr}")
    return done.stdout


def _run(config: str, results: Path, jobs: int) -> tuple[Path, str]:
    """The results file of ``config`` in ``results``, optimised unless it exists."""
    name = Path(config).stem
    h5 = results / f"{name}.h5"
    if h5.exists():
        return h5, "reused"
    t0 = time.perf_counter()
    _lmopt("optimise", config, "-o", str(results), "-j", str(jobs), "-q")
    return h5, f"{time.perf_counter() - t0:.0f} s wall with -j {jobs}"


def _commit() -> str:
    done = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    )
    return done.stdout.strip() or "unknown"


def blocks(text: str) -> dict[str, str]:
    """The example blocks of a markdown text, by name."""
    return {m["name"]: m["body"] for m in BLOCK.finditer(text)}


def sync(source: dict[str, str]) -> list[Path]:
    """Rewrite every copy of a block in README.md and docs/*.md from ``source``."""
    changed = []
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        if page == OUT:
            continue
        text = page.read_text()
        new = BLOCK.sub(
            lambda m: f"<!-- example: {m['name']} -->\n{source[m['name']]}<!-- /example -->",
            text,
        )
        if new != text:
            page.write_text(new)
            changed.append(page)
    return changed


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=ROOT / "results", help="results folder")
    ap.add_argument("-j", "--jobs", type=int, default=2)
    ap.add_argument("--sync", action="store_true", help="only copy docs/examples.md's blocks")
    args = ap.parse_args()
    if args.sync:
        for page in sync(blocks(OUT.read_text())):
            print(f"updated {page.relative_to(ROOT)}")
        return 0
    parts = [
        "# Example outputs\n\n",
        "Written by `python docs/examples.py` from the shipped configs "
        f"(commit {_commit()}); the README and docs/ quote these blocks.\n\n",
    ]
    for name, config, compare_args in EXAMPLES:
        h5, how = _run(config, args.results, args.jobs)
        rel = h5.relative_to(ROOT) if h5.is_relative_to(ROOT) else h5
        shown = " ".join(f"'{a}'" if "," in a or "(" in a else a for a in compare_args)
        out = _lmopt("compare", str(h5), *compare_args)
        parts.append(
            f"## {name}\n\n`lmopt optimise {config}` ({how}), then\n"
            f"`lmopt compare {rel} {shown}`:\n\n"
            f"<!-- example: {name} -->\n{out.rstrip()}\n\n<!-- /example -->\n\n"
        )
    OUT.write_text("".join(parts).rstrip() + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")
    for page in sync(blocks(OUT.read_text())):
        print(f"updated {page.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
