"""The ``nonlinear:`` config section, the check of designs, ``/nonlinear`` and the CLI."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from lmopt.config import load_config
from lmopt.errors import InputError
from lmopt.io.nonlinear_results import read_nonlinear

FAST = """
  comfort: {track_length_m: 300, seed: 5}
  critical_speed: {stop_m_s: 50, step_m_s: 4, disturbance_m: 0.006,
    settle_s: 6, step_s: 4, window_s: 1, amplitude_tol_m: 2.0e-4}
  step_test: {forces_n: [1.0e4, 1.0e5], wheelset: 1, output: carbody_y,
    speed_m_s: 40, duration_s: 8}
"""


def _edit(cfg: Path, old: str, new: str) -> Path:
    text = cfg.read_text()
    assert old in text
    cfg.write_text(text.replace(old, new, 1))
    return cfg


def _fast(cfg: Path) -> Path:
    text = cfg.read_text()
    text = re.sub(
        r"\n  comfort: .*?duration_s: 12}\n", "\n" + FAST.strip("\n") + "\n", text, flags=re.S
    )
    cfg.write_text(text)
    return cfg


def test_shipped_vehicle_config_has_the_section(shipped_configs: Path) -> None:
    nl = load_config(shipped_configs / "vehicle_primary.yaml").nonlinear
    assert nl is not None and nl.creep_law == "polach"
    assert nl.friction_coefficient == 0.3 and nl.clearance_m == 0.0075
    assert nl.step_forces_n == (1.0e4, 1.0e5)


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("creep_law: polach", "creep_law: polak", "nonlinear.creep_law"),
        (
            "friction_coefficient: 0.3",
            "friction_coefficient: -0.3",
            "nonlinear.friction_coefficient",
        ),
        ("time_step_s: 0.001", "time_step_s: 0.001\n  time_stepp: 1", "nonlinear.time_stepp"),
        ("clearance_m: 0.0075", "clearance_m: fast", "nonlinear.flange.clearance_m"),
    ],
)
def test_bad_nonlinear_keys_name_file_and_key(shipped_configs: Path, old, new, key) -> None:
    cfg = _edit(shipped_configs / "vehicle_primary.yaml", old, new)
    with pytest.raises(InputError) as e:
        load_config(cfg)
    assert e.value.key == key
    assert str(cfg) in e.value.paragraph()


def test_missing_contact_variable_is_reported(shipped_configs: Path) -> None:
    from lmopt.model.contact_setup import SpeedFamily
    from lmopt.model.setup import prepare

    cfg = _edit(
        shipped_configs / "vehicle_primary.yaml", "force_map: contact_W", "force_map: contact_Q"
    )
    with pytest.raises(InputError) as e:
        SpeedFamily.build(prepare(load_config(cfg)))
    assert "contact_Q" in e.value.paragraph()
    assert e.value.key == "nonlinear.force_map"


def test_speed_family_fit_reproduces_an_export(shipped_configs: Path) -> None:
    """The A_a + A_b/V fit over 20, 30, 60 m/s gives the 40 m/s export's matrices."""
    from dataclasses import replace

    from lmopt.model.contact_setup import SpeedFamily
    from lmopt.model.setup import prepare

    setup = prepare(load_config(shipped_configs / "vehicle_primary.yaml"))
    fam = SpeedFamily.build(setup)
    i = [p.name for p in fam.points].index("V40")
    exact = fam.points[i].model, fam.contacts[i]
    fam2 = replace(
        fam,
        points=fam.points[:i] + fam.points[i + 1 :],
        contacts=fam.contacts[:i] + fam.contacts[i + 1 :],
        _fits=None,
    )
    _, C, _, _, c = fam2.at(40.0)
    np.testing.assert_allclose(C, exact[0].C, atol=1e-9 * np.abs(exact[0].C).max())
    np.testing.assert_allclose(c.Gv, exact[1].Gv, atol=1e-12)
    np.testing.assert_allclose(c.Gqv, exact[1].Gqv, atol=1e-9 * np.abs(exact[1].Gqv).max())


@pytest.fixture(scope="module")
def vehicle_results(tmp_path_factory) -> tuple[Path, Path]:
    """A quick optimisation of L1 and L5 on the shipped vehicle, with a fast check section."""
    import shutil

    from support import invoke

    root = Path(__file__).resolve().parents[2]
    d = tmp_path_factory.mktemp("nl") / "configs"
    shutil.copytree(root / "configs", d)
    cfg = _fast(d / "vehicle_primary.yaml")
    _edit(cfg, "networks: [L1, L2, L3, L4, L5, L6]", "networks: [L1, L5]")
    _edit(cfg, "pareto_points: 5", "pareto_points: 0")
    r = invoke("optimise", cfg, "--quick", "-o", d.parent / "out")
    assert r.exit_code in (0, 1), r.output
    return d.parent / "out" / "vehicle_primary.h5", cfg


@pytest.fixture(scope="module")
def checked(vehicle_results: tuple[Path, Path]) -> tuple[Path, Path, dict]:
    """``lmopt nonlinear --top 1 --json`` run once on the quick vehicle results."""
    from support import invoke

    h5, cfg = vehicle_results
    r = invoke("nonlinear", h5, "--config", cfg, "--top", "1", "--json")
    assert r.exit_code == 0, r.output + r.stderr
    return h5, cfg, json.loads(r.stdout)


@pytest.mark.slow
def test_cli_writes_records_and_the_group(checked: tuple[Path, Path, dict]) -> None:
    from lmopt.io.results import read_results
    from lmopt.optimisation.ranking import rank_records
    from lmopt.optimisation.recommendation import recommend

    h5, _, data = checked
    recs = data["designs"]
    rf = read_results(h5)
    best = min(rf.networks.values(), key=lambda r: r.best_cost).name
    recommended = recommend(rank_records([rf]), rf.config_text).network
    # the baseline, the best network and the recommended one (when it is another)
    assert [r["design"] for r in recs] == list(dict.fromkeys(["baseline", best, recommended]))
    for rec in recs:
        for k in (
            "network",
            "linear_critical_speed_m_s",
            "nonlinear_critical_speed_m_s",
            "linear_comfort",
            "nonlinear_comfort",
        ):
            assert k in rec
        # frequency-domain and time-domain linear comfort agree on a 300 m seeded track
        assert rec["linear_comfort"] == pytest.approx(rec["frequency_domain_comfort"], rel=0.2)
        assert rec["nonlinear_critical_speed_m_s"] <= rec["linear_critical_speed_m_s"]
        st = rec["step_test"]
        # the step response: linear scales with the force exactly
        assert st["peak_linear_m"][1] == pytest.approx(10 * st["peak_linear_m"][0], rel=1e-9)
    stored = read_nonlinear(h5)
    assert stored is not None
    assert set(stored["designs"]) == {x["design"] for x in recs}
    b = stored["designs"]["baseline"]
    assert b["linear_comfort"] == pytest.approx(recs[0]["linear_comfort"], rel=1e-12)
    assert b["arrays"]["step/linear"].shape[0] == 2
    assert stored["ranking"]["linear_order"] == data["ranking"]["linear_order"]
    assert stored["settings"]["flange_clearance_m"] == 0.0075
    assert rf.checksums == "verified"  # /nonlinear written under the file's checksums


@pytest.mark.slow
def test_compare_shows_the_check_and_the_recommendation_says_if_it_holds(
    checked: tuple[Path, Path, dict],
) -> None:
    from support import invoke

    h5, _, data = checked
    by = {r["design"]: r for r in data["designs"]}
    r = invoke("compare", h5, "--format", "json")
    assert r.exit_code == 0, r.stderr
    out = json.loads(r.stdout)
    for row in out["networks"]:
        rec = by.get(row["network"])
        if rec is None:
            assert "nonlinear_critical_speed_m_s" not in row
            continue
        assert row["nonlinear_critical_speed_m_s"] == rec["nonlinear_critical_speed_m_s"]
        assert row["nonlinear_comfort_ratio"] == pytest.approx(
            rec["nonlinear_comfort"] / rec["linear_comfort"], rel=1e-12
        )
    (recommendation,) = out["recommendations"]
    verdict = recommendation["nonlinear"]
    mine = by[recommendation["network"]]
    nets = [d for d in by if d != "baseline"]
    best_nl = min(by, key=lambda d: by[d]["nonlinear_comfort"])
    tied = abs(by[best_nl]["nonlinear_comfort"] - mine["nonlinear_comfort"]) <= 1e-3 * max(
        by[best_nl]["nonlinear_comfort"], mine["nonlinear_comfort"]
    )
    assert verdict["holds"] is (best_nl == mine["design"] or tied)
    assert verdict["nonlinear_critical_speed_m_s"] == mine["nonlinear_critical_speed_m_s"]
    assert len(nets) >= 1
    text = invoke("compare", h5)
    assert text.exit_code == 0
    assert "nonlinear crit. [m/s]" in text.stdout and "nonlinear/linear comfort" in text.stdout
    line = next(x for x in text.stdout.splitlines() if "nonlinear check:" in x)
    v = mine["nonlinear_critical_speed_m_s"]
    assert ("holds (" if verdict["holds"] else "changes it:") in line
    assert f"V_crit {v:.3g} m/s nonlinear" in line


@pytest.mark.slow
def test_report_and_plot_draw_the_check(checked: tuple[Path, Path, dict], tmp_path) -> None:
    from support import invoke

    h5, _, data = checked
    html = tmp_path / "r.html"
    r = invoke("report", h5, "-o", html)
    assert r.exit_code == 0, r.stderr
    page = html.read_text()
    assert "<h3>Nonlinear check</h3>" in page
    for kind in ("bifurcation", "step-test"):
        assert page.count(f'data-kind="{kind}"') == 1
    assert "limit-cycle amplitude [mm]" in page and "carbody lateral [mm]" in page
    assert "critical speed, nonlinear [m/s]" in page
    for d in data["designs"]:
        assert f"<td>{d['design']}</td>" in page
    for kind in ("bifurcation", "step-test"):
        png = tmp_path / f"{kind}.png"
        r = invoke("plot", kind, h5, "-o", png)
        assert r.exit_code == 0 and png.stat().st_size > 10_000, r.stderr


@pytest.mark.slow
def test_damage_in_the_stored_check_is_named(checked: tuple[Path, Path, dict], tmp_path) -> None:
    import shutil

    import h5py
    from support import invoke

    h5, _, _ = checked
    copy = tmp_path / "damaged.h5"
    shutil.copy(h5, copy)
    with h5py.File(copy, "r") as f:
        ds = f["nonlinear/designs/baseline/step/nonlinear"]
        offset = ds.id.get_offset()
    data = bytearray(copy.read_bytes())
    data[offset + 8] ^= 0x01
    copy.write_bytes(bytes(data))
    r = invoke("compare", copy)
    assert r.exit_code == 2
    assert (
        "the nonlinear check (/nonlinear): dataset designs/baseline/step/nonlinear does not "
        "match its checksum" in r.stderr
    ), r.stderr


@pytest.mark.slow
def test_cli_bad_input_exit_2(vehicle_results: tuple[Path, Path], tmp_path: Path) -> None:
    from support import invoke

    h5, cfg = vehicle_results
    r = invoke("nonlinear", h5, "--config", cfg, "--network", "L9")
    assert r.exit_code == 2 and "L9" in r.stderr
    r = invoke("nonlinear", h5, "--config", cfg, "--network", "L1", "--top", "2")
    assert r.exit_code == 2
    # the results' command line names no configuration here (an in-process run)
    r = invoke("nonlinear", h5)
    assert r.exit_code == 2 and "--config" in r.stderr
    r = invoke("nonlinear", tmp_path / "missing.h5")
    assert r.exit_code == 2


def test_library_run_refuses_bad_requests_before_any_simulation(tmp_path: Path) -> None:
    import lmopt
    from lmopt.optimisation.nonlinear_run import find_config

    with pytest.raises(InputError) as e:
        lmopt.run_nonlinear_check(tmp_path / "x.h5", top=2, network="L1")
    assert e.value.key == "--network"
    with pytest.raises(InputError) as e:
        lmopt.run_nonlinear_check(tmp_path / "missing.h5")
    assert str(tmp_path / "missing.h5") in e.value.paragraph()
    cfg = tmp_path / "a.yaml"
    cfg.write_text("name: a\n")
    import hashlib

    sha = hashlib.sha256(cfg.read_bytes()).hexdigest()
    assert find_config(tmp_path / "r.h5", f"lmopt optimise {cfg} --quick", sha) == cfg
    with pytest.raises(InputError) as e:
        find_config(tmp_path / "r.h5", f"lmopt optimise {cfg}", "0" * 64)
    assert e.value.key == "--config"
