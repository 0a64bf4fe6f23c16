"""Run the shipped examples and write every table the README and docs/ quote.

    python docs/examples.py                    # optimise each shipped config, -j 2
    python docs/examples.py --results DIR      # reuse the runs kept in DIR
    python docs/examples.py --sync             # only copy docs/examples.md's blocks

For each config of :data:`TABLES` it runs ``lmopt optimise`` (and ``lmopt ceiling`` where a
table asks for it) into the results folder, then ``lmopt compare`` with each table's
options. It writes ``docs/examples.md``: one block per table, between
``<!-- example: NAME -->`` and ``<!-- /example -->``, with the command that made it and
its wall time. The README and the pages under ``docs/`` hold copies of these blocks;
``tests/test_docs_examples.py`` fails when a copy differs from this file's last committed
output, so a quoted number is always one that a run of the shipped configs printed.
The copies are rewritten in place at the end of a run (``--sync`` does only that).

A run keeps each command's wall time and output beside its results
(``DIR/<name>.optimise.txt``, ``DIR/<name>.ceiling.txt``); ``--results DIR`` on a later
call reuses them instead of running again. A results file without them counts as made
by an earlier run.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "examples.md"
BLOCK = re.compile(r"<!-- example: (?P<name>[\w/.-]+) -->\n(?P<body>.*?)<!-- /example -->", re.S)


@dataclass(frozen=True)
class Table:
    """One quoted table: the output of ``lmopt COMMAND`` on a shipped config's results."""

    name: str
    """The block's name (``<config>/<what>``)."""
    config: str
    """The shipped config, relative to the repository."""
    command: str
    """``compare`` (of the results file), ``ceiling`` (of the config) or ``ladder``: the
    networks named in ``args`` side by side, from ``lmopt compare --format json`` and the
    stored admittances."""
    args: tuple[str, ...] = ()
    """The command's options (for ``ladder``: network names)."""


#: Every table, in the order they are made: a config's ceiling before its comparisons (the
#: ceiling is stored in the results file, and the recommendation then says what it adds).
TABLES: tuple[Table, ...] = (
    Table("two_mass/ceiling", "configs/two_mass.yaml", "ceiling"),
    Table("two_mass/compare", "configs/two_mass.yaml", "compare", ("--format", "markdown")),
    Table("vehicle_secondary/ceiling", "configs/vehicle_secondary.yaml", "ceiling"),
    Table(
        "vehicle_secondary/complexity",
        "configs/vehicle_secondary.yaml",
        "compare",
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
    Table(
        "vehicle_secondary/compare",
        "configs/vehicle_secondary.yaml",
        "compare",
        (
            "--format",
            "markdown",
            "--top",
            "3",
            "--no-complexity",
            "--columns",
            "rank,network,cost,improvement,critical_speed,constraint:track_rms(deflection_front),"
            "constraint:track_rms(deflection_rear),status,flags,values",
        ),
    ),
    Table(
        "vehicle_secondary/ladder",
        "configs/vehicle_secondary.yaml",
        "ladder",
        ("L1", "L2", "L3", "E3-010", "E4-082"),
    ),
    Table(
        "vehicle_primary/compare",
        "configs/vehicle_primary.yaml",
        "compare",
        (
            "--format",
            "markdown",
            "--columns",
            "rank,network,cost,improvement,report:track_wear(gamma_x1,gamma_y1),"
            "tgamma_curve,critical_speed,constraint:track_rms(deflection1),status,values",
        ),
    ),
    Table(
        "vehicle/compare",
        "configs/vehicle.yaml",
        "compare",
        (
            "--format",
            "markdown",
            "--no-complexity",
            "--columns",
            "rank,network,cost,improvement,report:track_wear(gamma_x1,gamma_y1),"
            "tgamma_curve,critical_speed,constraint:track_rms(primary1),status,values",
        ),
    ),
    Table(
        "vehicle/fronts", "configs/vehicle.yaml", "compare", ("--format", "markdown", "--fronts")
    ),
)


def _lmopt(*args: str) -> str:
    """The stdout of ``lmopt ARGS`` run from the repository (exit 0 or 1)."""
    cmd = [sys.executable, "-m", "lmopt.cli", *args]
    # the lmopt of this checkout, whichever one is installed
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, check=False)
    if done.returncode not in (0, 1):
        raise SystemExit(f"lmopt {' '.join(args)} failed ({done.returncode}):\n{done.stderr}")
    return done.stdout


def _timed(stamp: Path, *args: str) -> tuple[str, str]:
    """``lmopt ARGS``'s stdout and wall time, or both as stored in ``stamp`` by a run before."""
    if stamp.exists():
        how, _, out = stamp.read_text().partition("\n")
        return out, how
    t0 = time.perf_counter()
    out = _lmopt(*args)
    how = f"{time.perf_counter() - t0:.0f} s wall"
    stamp.write_text(f"{how}\n{out}")
    return out, how


def _optimised(config: str, results: Path, jobs: int) -> tuple[Path, str]:
    """The results file of ``config`` in ``results``, optimised unless a run made it."""
    name = Path(config).stem
    h5 = results / f"{name}.h5"
    if h5.exists() and not (results / f"{name}.optimise.txt").exists():
        return h5, "an earlier run"
    _, how = _timed(
        results / f"{name}.optimise.txt",
        *("-q", "optimise", config, "-o", str(results), "-j", str(jobs)),
    )
    return h5, f"{how} with -j {jobs}"


def _significant(x: float) -> str:
    return f"{x:.4g}"


def _anti_resonances(h5: Path, network: str) -> str:
    """The complex zeros of the stored optimum's ``Y(s)``: where the device passes no force.

    Each as its frequency ``|z| / 2 pi`` (Hz) with its damping ratio ``-Re z / |z|``; real
    zeros and the zero at ``s = 0`` are left out.
    """
    import numpy as np  # the script's own arithmetic; lmopt of this checkout reads the file

    sys.path.insert(0, str(ROOT))
    from lmopt import read_results

    num = np.asarray(read_results(h5).networks[network].admittance_num, dtype=float)
    zeros = [z for z in np.roots(np.trim_zeros(num, "f")) if z.imag > 1e-9 * max(1, abs(z))]
    shown = [f"{abs(z) / (2 * np.pi):.3g} ({-z.real / abs(z):.2f})" for z in sorted(zeros, key=abs)]
    return ", ".join(shown) or "-"


def _ladder(h5: Path, config: str, networks: tuple[str, ...]) -> str:
    """The named networks side by side, with the baseline first: a markdown table."""
    import yaml

    records = json.loads(_lmopt("compare", str(h5), "--format", "json"))["networks"]
    by_name = {r["network"]: r for r in records}
    first = by_name[networks[0]]
    base = yaml.safe_load((ROOT / config).read_text())["baseline"]
    limits = first["constraint_limits"]
    head = [
        "network",
        "device Y(s)",
        f"cost [{first['cost_unit']}]",
        "improvement %",
        "critical speed [m/s]",
        *(
            f"{k.removeprefix('track_rms(').rstrip(')')} RMS [mm] (max {v * 1e3:g})"
            for k, v in limits.items()
        ),
        "anti-resonances [Hz] (damping ratio)",
        "values",
    ]
    rows = [
        [
            f"baseline ({base['network']})",
            by_name[base["network"]]["expression"],
            _significant(first["baseline_cost"]),
            "0",
            _significant(first["baseline_critical_speed_m_s"]),
            *("" for _ in limits),
            "",
            ", ".join(f"{k}={v:.4g} {first['units'][k]}" for k, v in base["values"].items()),
        ]
    ]
    for name in networks:
        r = by_name[name]
        rows.append(
            [
                name,
                r["expression"],
                _significant(r["cost"]),
                f"{r['improvement_pct']:.1f}",
                _significant(r["critical_speed_m_s"]),
                *(f"{r['constraints'][k] * 1e3:.3g}" for k in limits),
                _anti_resonances(h5, name),
                ", ".join(f"{k}={v:.4g} {r['units'][k]}" for k, v in r["values"].items()),
            ]
        )
    cells = [[c.replace("|", "\\|") for c in row] for row in [head, *rows]]
    align = ["---" if i < 2 or i >= len(head) - 2 else "---:" for i in range(len(head))]
    return "\n".join("| " + " | ".join(row) + " |" for row in [cells[0], align, *cells[1:]])


def _commit() -> str:
    done = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    )
    return done.stdout.strip() or "unknown"


def _machine() -> str:
    """The machine the runs were timed on: cores and the load average at the end."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{os.cpu_count()} cores, load average {load:.1f} at the end"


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
            # a block the source lacks stays as it is (the test names it)
            lambda m: (
                f"<!-- example: {m['name']} -->\n"
                f"{source.get(m['name'], m['body'])}<!-- /example -->"
            ),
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
    args.results.mkdir(parents=True, exist_ok=True)
    parts = [
        "# Example outputs\n\n",
        "Written by `python docs/examples.py` from the shipped configs "
        f"(commit {_commit()}, {_machine()}); the README and docs/ quote these blocks, "
        "and `tests/test_docs_examples.py` holds them to it. Results files are shown as "
        "`results/<name>.h5` (the script's `--results` folder).\n\n",
    ]
    for table in TABLES:
        h5, how = _optimised(table.config, args.results, args.jobs)
        stem = Path(table.config).stem
        if table.command == "ceiling":
            out, ran = _timed(
                args.results / f"{stem}.ceiling.txt",
                *("-q", "ceiling", table.config, "-o", str(args.results), *table.args),
            )
            made = f"`lmopt ceiling {table.config} {' '.join(table.args)}`".replace(" `", "`")
            made = f"`lmopt optimise {table.config}` ({how}), then {made} ({ran})"
        elif table.command == "ladder":
            out = _ladder(h5, table.config, table.args)
            made = (
                f"`lmopt optimise {table.config}` ({how}), then `lmopt compare "
                f"results/{stem}.h5 --format json` for {', '.join(table.args)}, with the "
                "complex zeros of each optimum's stored Y(s)"
            )
        else:
            out = _lmopt("compare", str(h5), *table.args)
            shown = " ".join(f"'{a}'" if "," in a or "(" in a else a for a in table.args)
            made = (
                f"`lmopt optimise {table.config}` ({how}), then\n"
                f"`lmopt compare results/{stem}.h5 {shown}`"
            )
        out = out.replace(str(args.results), "results")
        parts.append(
            f"## {table.name}\n\n{made}:\n\n"
            f"<!-- example: {table.name} -->\n{out.rstrip()}\n\n<!-- /example -->\n\n"
        )
    OUT.write_text("".join(parts).rstrip() + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")
    for page in sync(blocks(OUT.read_text())):
        print(f"updated {page.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
