"""Flags at an optimum and ties in a ranking (issue 11.1), against independent numbers."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import yaml
from twomass import C0, K0, M0, V1, ky

import lmopt
from lmopt.io.network_files import network_catalogue
from lmopt.io.results import NetworkResult, ResultsFile
from lmopt.optimisation.flags import (
    at_bound_flags,
    reduce_expression,
    reduces_to_flag,
    worse_than_baseline_flag,
)
from lmopt.optimisation.ranking import rank_records
from lmopt.optimisation.ranking_format import format_ranking

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "two_mass.yaml"
MODEL = ROOT / "configs" / "two_mass" / "model.npz"


@pytest.fixture(scope="module")
def nets():
    return network_catalogue([ROOT / "networks"])


@pytest.mark.parametrize(
    ("expr", "limits", "reduced"),
    [
        ("k_y || (k_s -- (c_s || b_s))", {"k_s": "rigid", "c_s": "zero"}, "k_y || b_s"),
        ("k_y || (k_s -- (c_s || b_s))", {"k_s": "zero"}, "k_y"),
        ("k_y || (c_s -- b_s)", {"b_s": "rigid"}, "k_y || c_s"),
        ("k_y || (c_s -- (k_s || b_s))", {"k_s": "rigid"}, "k_y || c_s"),
        ("k_y || (c_s -- (k_s || b_s))", {"k_s": "zero"}, "k_y || (c_s -- b_s)"),
        ("k_y || c_s || b_s", {"b_s": "rigid"}, None),
    ],
)
def test_reduce_expression(expr, limits, reduced):
    assert reduce_expression(expr, limits) == reduced


def test_at_bound_within_one_percent_of_the_log_width(nets):
    net = nets["L4"]  # k_y, k_s, c_s, b_s
    lower = np.array([1e4, 1e4, 1e2, 1.0])
    upper = np.array([1e7, 1e7, 1e6, 1e4])
    # log10 widths 3, 3, 4, 4 decades: 1 % is 0.03, 0.03, 0.04, 0.04 decades
    values = np.array([2e5, 1e7 / 10**0.029, 1e2 * 10**0.041, 1.0])
    flags = at_bound_flags(net, values, lower, upper, np.array([1, 2, 3]))
    text = [f.message for f in flags]
    assert [f.kind for f in flags] == ["at_bound", "at_bound"]
    assert text[0].startswith("k_s = ") and "upper bound" in text[0] and "rigid" in text[0]
    assert text[1].startswith("b_s = 1 kg") and "lower bound" in text[1] and "vanishing" in text[1]


def _h2_x1_spring_only(k: float) -> float:
    """RMS x1 (m) of the two-mass system with only a spring k between the masses, under
    unit-intensity white forces on both masses: the Lyapunov equation by hand."""
    K = K0 + k * V1 @ V1.T
    Minv = np.linalg.inv(M0)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, -Minv @ C0]])
    Bw = np.vstack([np.zeros((2, 2)), Minv])
    P = scipy.linalg.solve_continuous_lyapunov(A, -Bw @ Bw.T)
    return math.sqrt(P[0, 0])


def _config(tmp_path: Path, edit) -> Path:
    (tmp_path / "two_mass").mkdir(parents=True, exist_ok=True)
    shutil.copy(MODEL, tmp_path / "two_mass" / "model.npz")
    data = yaml.safe_load(CONFIG.read_text())
    edit(data)
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_reduces_to_names_the_simpler_network_and_its_cost(tmp_path, nets):
    cfg = _config(tmp_path, lambda d: d.update(networks=["L1", "L3"]))
    setup = lmopt.config.load_config(cfg)
    from lmopt.model.setup import prepare

    s = prepare(setup)
    l3 = nets["L3"]  # k_y || (c_s -- b_s), b_s at its upper bound: -> k_y || c_s (L1)
    values = np.array([ky, 3.0e3, 1e5])
    lower, upper = np.array([1e4, 1e2, 1.0]), np.array([1e7, 1e6, 1e5])

    def cost_of(net, v):
        return lmopt.evaluate(s.config, net, v).cost

    cost = cost_of(l3, values)
    flag = reduces_to_flag(l3, values, lower, upper, np.array([1, 2]), cost, cost_of, s.networks)
    assert flag is not None and flag.message.startswith("L3 reduces to L1 (k_y || c_s)")
    # a large inerter in series with a damper: the damper alone, to 0.1 %
    l1_cost = cost_of(nets["L1"], np.array([ky, 3.0e3]))
    assert abs(l1_cost - cost) <= 1e-3 * cost
    assert f"{l1_cost:.6g}" in flag.message
    # not at a bound: no flag
    assert (
        reduces_to_flag(
            l3, np.array([ky, 3e3, 1e3]), lower, upper, np.array([1, 2]), cost, cost_of, s.networks
        )
        is None
    )


def test_optimum_at_lower_damper_bound_reduces_to_the_spring(tmp_path):
    def edit(d):
        d["networks"] = ["L1"]
        d["optimisation"]["local"] = {"algorithm": "LN_BOBYQA", "max_evaluations": 60}

    res = lmopt.optimise(_config(tmp_path, edit), tmp_path / "out", quick=True)
    (rec,) = res.networks
    kinds = [f["flag"] for f in rec["flags"]]
    assert kinds == ["at_bound", "reduces_to"], rec["flags"]
    # the spring alone, by an independent Lyapunov solve, is the cost in the message
    assert f"{_h2_x1_spring_only(ky):.6g}" in rec["flags"][1]["message"]
    stored = res.read().networks["L1"]
    assert list(stored.extra["flags"]) == kinds
    ranked = res.ranking()[0]
    assert [f["flag"] for f in ranked["flags"]] == kinds


def test_search_starts_at_the_baseline_so_never_worse(tmp_path):
    def edit(d):
        d["networks"] = ["L1"]
        d["baseline"] = {"network": "L1", "values": {"c_s": 2.0e4}}
        d["optimisation"]["global"] = {"algorithm": "GN_DIRECT_L", "max_evaluations": 2}
        d["optimisation"]["local"] = "none"

    res = lmopt.optimise(_config(tmp_path, edit), tmp_path / "out")
    net = res.read().networks["L1"]
    np.testing.assert_allclose(net.history_values[1], net.baseline_values, rtol=1e-14)
    assert net.best_cost <= net.baseline_cost
    assert net.history_cost[1] == pytest.approx(net.baseline_cost, rel=1e-12)
    assert "worse_than_baseline" not in [str(k) for k in net.extra["flags"]]


def test_worse_than_baseline_flag():
    assert worse_than_baseline_flag(1.0, 1.0005, True) is None
    assert worse_than_baseline_flag(1.0005, 1.0, False) is None  # within the tie tolerance
    flag = worse_than_baseline_flag(1.1, 1.0, False)
    assert flag is not None and "cannot reach" in flag.message


def _net(name: str, cost: float) -> NetworkResult:
    return NetworkResult(
        name=name,
        expression="k || c",
        cost_name="rms",
        cost_unit="m",
        status="converged",
        message="",
        element_names=["k", "c"],
        units=["N/m", "Ns/m"],
        lower=np.array([1.0, 1.0]),
        upper=np.array([1e6, 1e6]),
        best_values=np.array([10.0, 10.0]),
        best_cost=cost,
        baseline_values=np.array([10.0, 10.0]),
        baseline_element_names=["k", "c"],
        baseline_network="L1",
        baseline_cost=1.0,
        improvement_pct=100.0 * (1.0 - cost),
        n_evaluations=1,
        wall_s=0.0,
        seed=0,
        stages=[],
        history_values=np.array([[10.0, 10.0]]),
        history_cost=np.array([cost]),
        history_feasible=np.array([True]),
        frequency_hz=np.array([1.0]),
        response_baseline=np.array([1.0 + 0j]),
        response_optimum=np.array([1.0 + 0j]),
        poles=np.array([-1.0 + 0j]),
    )


def test_ties_share_a_rank_and_are_flagged():
    results = ResultsFile(
        path="t.h5",
        format_version=1,
        lmopt_version="0",
        created_utc="",
        command_line="",
        config_sha256="0" * 64,
        seed=0,
        versions={},
        config_text="",
        networks={n.name: n for n in (_net("A", 0.5), _net("B", 0.50049), _net("C", 0.6))},
    )
    records = rank_records([results])
    assert [(r["network"], r["rank"]) for r in records] == [("A", 1), ("B", 1), ("C", 3)]
    assert [f["flag"] for f in records[0]["flags"]] == ["tie"]
    assert "B" in records[0]["flags"][0]["message"]
    assert records[2]["flags"] == []
    table = format_ranking(records, "table")
    assert "A: tie: cost within 0.1 % of B" in table
    assert format_ranking(records, "csv", ["network", "flags"]).splitlines()[1] == "t.h5,A,tie"


def test_columns_split_at_top_level_commas():
    from lmopt.optimisation.ranking_format import split_columns

    assert split_columns("rank, report:track_wear(gamma_x1,gamma_y1),flags") == [
        "rank",
        "report:track_wear(gamma_x1,gamma_y1)",
        "flags",
    ]


# ----------------------------------------------------------------------------- realism (issue 23.4)


def test_device_mass_is_the_reduced_mass_of_the_two_masses():
    from lmopt.optimisation.flags import device_mass

    m1, m2 = M0[0, 0], M0[1, 1]
    assert device_mass(M0, V1) == pytest.approx(m1 * m2 / (m1 + m2), rel=1e-12)


def test_a_one_kg_inerter_beside_a_stiff_spring_is_negligible(nets):
    from lmopt.optimisation.flags import negligible_flags

    net = nets["L3"]  # k_y || (c_s -- b_s)
    values = net.values_vector({"k_y": 6e6, "c_s": 1e6, "b_s": 1.2})
    flags = negligible_flags(net, values, (0.1, 20.0), mass_kg=700.0)
    # by hand: removing b_s removes the branch 1 / (1/c + 1/(b s)); relative to |Y| over the band
    f = np.geomspace(0.1, 20.0, 200)
    s = 2j * np.pi * f
    branch = 1.0 / (1.0 / 1e6 + 1.0 / (1.2 * s))
    change = np.max(np.abs(branch) / np.abs(6e6 / s + branch))
    assert [f.kind for f in flags] == ["negligible"]
    msg = flags[0].message
    assert msg.startswith("b_s = 1.2 kg is too small to matter (the device moves 700 kg")
    assert f"at most {100 * change:.2g} %" in msg and "acts as 'k_y'" in msg
    # a large damper in series with the tiny inerter is not "too small", though opening it
    # would remove the branch too; a damper that does something is not flagged
    assert not negligible_flags(net, net.values_vector({"k_y": 6e6, "c_s": 1e4, "b_s": 500.0}),
                                (0.1, 20.0))  # fmt: skip


def test_a_series_spring_rigid_within_the_band_is_negligible(nets):
    from lmopt.optimisation.flags import negligible_flags

    net = nets["L4"]  # k_y || (k_s -- (c_s || b_s))
    values = net.values_vector({"k_y": 6e6, "k_s": 1e9, "c_s": 3e4, "b_s": 10.0})
    flags = negligible_flags(net, values, (0.1, 20.0))
    assert [f.message.split(" = ")[0] for f in flags] == ["k_s"]
    assert "too large to matter (rigid within the band)" in flags[0].message
    assert "acts as 'k_y || c_s || b_s'" in flags[0].message


def test_device_modes_outside_the_band(nets):
    from lmopt.optimisation.flags import device_mode_flags

    # L4 with a 1 kg inerter: b s^2 + c s + k_s = 0, |p| = sqrt(k_s / b) = 4000 rad/s
    net = nets["L4"]
    values = net.values_vector({"k_y": 6e6, "k_s": 1.6e7, "c_s": 105.0, "b_s": 1.0})
    (flag,) = device_mode_flags(net, values, (0.1, 20.0))
    assert f"mode at {4000 / (2 * np.pi):.4g} Hz" in flag.message and "above" in flag.message
    # L5: roots of b s^2 + c s + k: about -k/c = -0.1 (below) and -c/b = -1e6 (above)
    net = nets["L5"]
    values = net.values_vector({"k_y": 6e6, "c_s": 1e6, "k_s": 1e5, "b_s": 1.0})
    roots = np.sort(np.abs(np.roots([1.0, 1e6, 1e5])))
    msgs = [f.message for f in device_mode_flags(net, values, (0.1, 20.0))]
    assert len(msgs) == 2
    assert any(f"{roots[0] / (2 * np.pi):.4g} Hz" in m and "below" in m for m in msgs)
    assert any(f"{roots[1] / (2 * np.pi):.4g} Hz" in m and "above" in m for m in msgs)
    # inside the band: nothing (sqrt(k_s / b) = 2 pi x 5 Hz)
    values = net.values_vector({"k_y": 6e6, "c_s": 1e4, "k_s": (2 * np.pi * 5) ** 2 * 300,
                                "b_s": 300.0})  # fmt: skip
    assert all("mode at" not in f.message for f in device_mode_flags(net, values, (0.1, 20.0)))
