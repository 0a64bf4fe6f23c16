"""End to end: ``lmopt optimise`` on a large flexible-carbody export, L1..L6, three speeds.

Writes the exports first (:func:`lmopt.examples.testmodels.flexible_vehicle` with
``--n-flex`` bending modes, n = 17 + n_flex DOFs, r = 4; base vehicle without the primary
lateral, one MATLAB v5 file per speed), a configuration (Wd-weighted RMS floor acceleration
over the leading bogie under ERRI B176 low track with exact wheelset delays, worst of the
three speeds, stability margin 0.05 1/s at every speed, k_y fixed; global stage
``scipy.differential_evolution`` passing whole generations to the batched evaluator, local
``LN_BOBYQA`` one candidate at a time), then times ``python -m lmopt.cli optimise`` on it.
Every operating point's precomputes (one eigendecomposition shared by the frequency terms
and the stability check) are built once; with ``-j 1`` one process does all networks.

The last line is ``wall_s=<t> target_s=180 n=<n>``.

    python benchmarks/flexible_optimise.py [--n-flex 1983] [--jobs 1] [--keep DIR]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.io
from _common import ROOT, set_blas_threads

SPEEDS = (20.0, 30.0, 40.0)

CONFIG = """\
name: flexible
model:
  file: exports/flex_V20.mat
  M: M0
  C: C0
  K: K0
  B: B
  dof_names: dof_names
  input_names: input_names
operating_points:
{points}
aggregate: max
location:
  V: V
  device_names: [primary1, primary2, primary3, primary4]
track:
  inputs: [track_y1, track_y2, track_y3, track_y4]
  positions_m: [{positions}]
  spectrum: {{type: erri_b176, level: low}}
networks: [L1, L2, L3, L4, L5, L6]
outputs:
  - name: floor_front
    kind: acceleration
    dofs: {{{floor}}}
baseline:
  network: L1
  values: {{k_y: {k_y:.6g}, c_s: 1.0e4}}
stability:
  min_decay_rate: 0.05
optimisation:
  seed: 2026
  fixed: {{k_y: {k_y:.6g}}}
  bounds:
    c_s: [1.0e2, 1.0e6]
    k_s: [1.0e5, 1.0e8]
    b_s: [1.0, 2.0e4]
    b_s2: [1.0, 2.0e4]
  cost:
    type: track_rms
    outputs: [floor_front]
    weighting: wd
    f_min_hz: 0.1
    f_max_hz: 20.0
    n_frequencies: 400
  global: {{algorithm: scipy.differential_evolution, max_evaluations: {g_evals},
           max_time_s: 120, population: 8}}
  local: {{algorithm: LN_BOBYQA, max_evaluations: {l_evals}, max_time_s: 60,
          xtol_rel: 1.0e-4}}
"""


def write_case(
    directory: Path, n_flex: int, g_evals: int, l_evals: int, f_max_hz: float = 2000.0
) -> Path:
    """The exports and the configuration; returns the configuration's path."""
    from lmopt.examples.testmodels import flexible_vehicle

    (directory / "exports").mkdir(parents=True, exist_ok=True)
    model = None
    for v in SPEEDS:
        model = flexible_vehicle(n_flex, v, f_max_hz=f_max_hz)
        scipy.io.savemat(
            directory / "exports" / f"flex_V{v:g}.mat",
            {
                "M0": model.M0, "C0": model.C0, "K0": model.K0, "B": model.B, "V": model.V,
                "dof_names": np.array(model.dof_names, dtype=object),
                "input_names": np.array(model.input_names, dtype=object),
            },
            format="5", do_compression=False,
        )  # fmt: skip
    w = model.carbody_lateral(9.5, 1.0)
    floor = ", ".join(
        f"{nm}: {wi:.17g}" for nm, wi in zip(model.dof_names, w, strict=True) if wi != 0.0
    )
    points = "\n".join(
        f"  - {{name: V{v:g}, file: exports/flex_V{v:g}.mat, speed_m_s: {v:g}}}" for v in SPEEDS
    )
    cfg = directory / "flexible.yaml"
    cfg.write_text(
        CONFIG.format(
            points=points,
            positions=", ".join(f"{p:g}" for p in model.positions),
            floor=floor,
            k_y=model.k_primary,
            g_evals=g_evals,
            l_evals=l_evals,
        )
    )
    return cfg


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n-flex", type=int, default=1983)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--global-evals", type=int, default=256)
    ap.add_argument("--local-evals", type=int, default=100)
    ap.add_argument("--keep", type=Path, default=None, help="write the case here and keep it")
    ap.add_argument("--blas-threads", type=int, default=1)
    ap.add_argument(
        "--f-max-hz",
        type=float,
        default=2000.0,
        help="highest bending frequency of the export, Hz (spread geometrically from 9.5 Hz)",
    )
    args = ap.parse_args()
    set_blas_threads(args.blas_threads)
    with tempfile.TemporaryDirectory() as tmp:
        base = args.keep or Path(tmp)
        t0 = time.perf_counter()
        cfg = write_case(base, args.n_flex, args.global_evals, args.local_evals, args.f_max_hz)
        t_write = time.perf_counter() - t0
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        cmd = [sys.executable, "-m", "lmopt.cli", "optimise", str(cfg), "-o", str(base / "out"),
               "-j", str(args.jobs), "--overwrite"]  # fmt: skip
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
        wall = time.perf_counter() - t0
        print(f"exports and config written in {t_write:.1f} s (n = {17 + args.n_flex}, bending "
              f"modes 9.5 Hz .. {args.f_max_hz:g} Hz)")  # fmt: skip
        print(proc.stdout[-4000:])
        lines = proc.stderr.splitlines()  # the per-network log, without the flags' warnings
        print("\n".join(line for line in lines if ": warning: " not in line))
        print(f"({sum(': warning: ' in line for line in lines)} warning lines not shown)")
        print(f"load average {os.getloadavg()[0]:.1f} (shared machine)")
        print(f"wall_s={wall:.1f} target_s=180 n={17 + args.n_flex} rc={proc.returncode}")


if __name__ == "__main__":
    main()
