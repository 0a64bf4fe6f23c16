"""Digest of the shipped examples' optimisation results, to prove behaviour unchanged.

Runs ``lmopt optimise`` on the shipped configs (full budgets, ``-j 1``) into a
temporary folder and prints, per config and network, the status, best cost and
best element values as exact hexadecimal floats. With ``--against FILE`` the
digest is compared with one saved earlier and every difference is listed
(exit status 1 when any bit differs).

    python benchmarks/behaviour_digest.py -o before.json          # on the old code
    python benchmarks/behaviour_digest.py --against before.json   # on the new code
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import h5py

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ("configs/two_mass.yaml", "configs/vehicle_primary.yaml")


def digest() -> dict[str, dict[str, dict[str, object]]]:
    """Run every shipped config and collect the exact results."""
    out: dict[str, dict[str, dict[str, object]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for cfg in CONFIGS:
            cmd = [sys.executable, "-m", "lmopt.cli", "optimise", str(ROOT / cfg), "-o", tmp]
            subprocess.run(cmd, check=False, cwd=ROOT, capture_output=True)
            name = Path(cfg).stem
            with h5py.File(Path(tmp) / f"{name}.h5", "r") as f:
                nets = {}
                for net, g in f["networks"].items():
                    nets[net] = {
                        "status": str(g.attrs["status"]),
                        "best_cost": float(g.attrs["best_cost"]).hex(),
                        "best_values": [float(v).hex() for v in g["best_values"][...]],
                        "n_evaluations": int(g.attrs["n_evaluations"]),
                    }
            out[name] = nets
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, help="write the digest to this JSON file")
    ap.add_argument("--against", type=Path, help="compare with a digest saved earlier")
    args = ap.parse_args()
    d = digest()
    text = json.dumps(d, indent=1, sort_keys=True)
    if args.output:
        args.output.write_text(text + "\n")
    if not args.against:
        print(text)
        return 0
    ref = json.loads(args.against.read_text())
    diffs = [
        f"{cfg}/{net}: {ref[cfg].get(net)} != {d.get(cfg, {}).get(net)}"
        for cfg in ref
        for net in ref[cfg]
        if ref[cfg][net] != d.get(cfg, {}).get(net)
    ]
    for line in diffs:
        print(line)
    n = sum(len(v) for v in ref.values())
    print(f"{n - len(diffs)} of {n} networks bit-identical")
    return 1 if diffs else 0


if __name__ == "__main__":
    raise SystemExit(main())
