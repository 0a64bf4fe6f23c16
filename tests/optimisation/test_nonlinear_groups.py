"""The nonlinear check of a grouped design: the co-design (configs/vehicle.yaml).

The grouped designs' devices go into the nonlinear simulation through the assembled grouped
state space, each group on its own location. Checked against computations independent of
the check: the frequency-domain comfort the optimiser used (time against frequency
domain, on a seeded track), the linear critical speed against dense eigenvalues of the
vehicle rebuilt by :func:`lmopt.railway.vehicle.build_vehicle` at speeds either side of
it (not the exports' speed fit), and the step test's linearity.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from optimisation.test_nonlinear_check import _fast
from support import ROOT, invoke

from lmopt.config import load_config
from lmopt.dynamics.group_location import grouped_location
from lmopt.dynamics.location import from_v
from lmopt.dynamics.statespace import physical_poles
from lmopt.io.results import read_results
from lmopt.model.setup import prepare
from lmopt.railway.vehicle import build_vehicle


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new))


@pytest.fixture(scope="module")
def codesign_checked(tmp_path_factory) -> tuple[Path, Path, dict]:
    """A quick co-design run (secondary L1 and L2 only, no Pareto sweep), then
    ``lmopt nonlinear --top 1 --json`` on it with a short track and coarse speed steps."""
    d = tmp_path_factory.mktemp("nlg") / "configs"
    shutil.copytree(ROOT / "configs", d)
    cfg = d / "vehicle.yaml"
    _edit(cfg, "networks: [L1, L2, L3, L4, L5, L6]", "networks: [L1, L2]")
    _edit(cfg, "pareto_points: 5", "pareto_points: 0")
    _fast(cfg)  # the check's track, speed steps and step test shortened
    r = invoke("optimise", cfg, "--quick", "-o", d.parent / "out")
    assert r.exit_code in (0, 1), r.output
    h5 = d.parent / "out" / "vehicle.h5"
    r = invoke("nonlinear", h5, "--config", cfg, "--top", "1", "--json")
    assert r.exit_code == 0, r.output + r.stderr
    return h5, cfg, json.loads(r.stdout)


@pytest.mark.slow
def test_grouped_designs_through_the_nonlinear_check(codesign_checked) -> None:
    h5, cfg, data = codesign_checked
    recs = data["designs"]
    rf = read_results(h5)
    assert recs[0]["design"] == "baseline"
    assert all("+" in rec["network"] for rec in recs)  # every design is a grouped one
    setup = prepare(load_config(cfg))
    p = build_vehicle(30.0, include_primary_lateral=False, include_secondary_lateral=False)
    loc = grouped_location(("primary", "secondary"), [from_v(p.V_primary), from_v(p.V_secondary)])
    for rec in recs:
        # the time-domain linear comfort on the seeded track against the optimiser's
        # frequency-domain value
        assert rec["linear_comfort"] == pytest.approx(rec["frequency_domain_comfort"], rel=0.2)
        assert rec["nonlinear_critical_speed_m_s"] <= rec["linear_critical_speed_m_s"]
        st = rec["step_test"]
        assert st["peak_linear_m"][1] == pytest.approx(10 * st["peak_linear_m"][0], rel=1e-9)
        # the linear critical speed: stable just below it, unstable just above, on the
        # vehicle rebuilt at those speeds with the design's two groups
        net = next(n for n in setup.networks if n.name == rec["network"])
        values = np.array([rec["values"][nm] for nm in net.element_names])
        adm = net.rational(values)
        vc = rec["linear_critical_speed_m_s"]
        tops = []
        for v in (vc - 1.0, vc + 1.0):
            m = build_vehicle(v, include_primary_lateral=False, include_secondary_lateral=False)
            tops.append(float(np.max(physical_poles(m.M0, m.C0, m.K0, loc, adm).real)))
        assert tops[0] < 0 < tops[1], (rec["design"], vc, tops)
    assert rf.checksums == "verified"
